// Stage 11, render: the OpenCV side (read-back conversion, captions, insets, PNG).
#include "render/image_ops.hpp"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace quadgrasp {
namespace render_detail {
namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

// An Image's pixels as a cv::Mat header (no copy), RGB order.
cv::Mat as_mat(Image& im) { return cv::Mat(im.height, im.width, CV_8UC3, im.rgb.data()); }
cv::Mat as_mat(const Image& im) {
  return cv::Mat(im.height, im.width, CV_8UC3, const_cast<std::uint8_t*>(im.rgb.data()));
}
Image from_mat(const cv::Mat& m) {
  Image im;
  im.width = m.cols;
  im.height = m.rows;
  im.rgb.resize(static_cast<std::size_t>(m.cols) * m.rows * 3);
  cv::Mat dst(m.rows, m.cols, CV_8UC3, im.rgb.data());
  m.copyTo(dst);
  return im;
}
cv::Scalar sc(const Rgb& c) { return cv::Scalar(c[0], c[1], c[2]); }

int line_height(double scale) {
  int base = 0;
  const cv::Size s = cv::getTextSize("Ag|", kFont, scale, 1, &base);
  return s.height + base + std::max(2, static_cast<int>(std::lround(5 * scale)));
}

std::vector<std::string> wrap(const std::string& text, int width, double scale) {
  std::vector<std::string> out;
  std::istringstream in(text);
  std::string word, cur;
  auto fits = [&](const std::string& s) {
    int base = 0;
    return cv::getTextSize(s, kFont, scale, 1, &base).width <= width;
  };
  while (in >> word) {
    const std::string next = cur.empty() ? word : cur + " " + word;
    if (cur.empty() || fits(next)) {
      cur = next;
    } else {
      out.push_back(cur);
      cur = word;
    }
  }
  if (!cur.empty()) out.push_back(cur);
  return out;
}

std::vector<std::string> wrap_all(const std::vector<std::string>& lines, int width, double scale) {
  std::vector<std::string> out;
  for (const std::string& l : lines)
    for (std::string& w : wrap(l, width, scale)) out.push_back(std::move(w));
  return out;
}

}  // namespace

Image from_gl(const std::vector<std::uint8_t>& rgba, int w, int h, int ss) {
  const cv::Mat src(h * ss, w * ss, CV_8UC4, const_cast<std::uint8_t*>(rgba.data()));
  cv::Mat rgb, flipped, small;
  cv::cvtColor(src, rgb, cv::COLOR_RGBA2RGB);
  cv::flip(rgb, flipped, 0);  // GL's first row is the image bottom
  if (ss > 1) cv::resize(flipped, small, cv::Size(w, h), 0, 0, cv::INTER_AREA);
  else small = flipped;
  return from_mat(small);
}

double font_scale_for(int width, double requested) {
  if (requested > 0) return requested;
  return std::clamp(width / 800.0, 0.33, 0.6);
}

int caption_line_count(const std::vector<std::string>& lines, int width, double font_scale) {
  const int margin = std::max(3, width / 80);
  return static_cast<int>(wrap_all(lines, width - 2 * margin, font_scale).size());
}

Image add_caption(const Image& view, const std::vector<std::string>& lines, double font_scale,
                  const Rgb& background, int min_lines) {
  const int margin = std::max(3, view.width / 80);
  const std::vector<std::string> wrapped = wrap_all(lines, view.width - 2 * margin, font_scale);
  const int n = std::max<int>(static_cast<int>(wrapped.size()), min_lines);
  if (n == 0) return view;
  const int lh = line_height(font_scale);
  const int strip = n * lh + 2 * margin / 2 + 2;
  cv::Mat out(view.height + strip, view.width, CV_8UC3, sc(background));
  as_mat(view).copyTo(out(cv::Rect(0, 0, view.width, view.height)));
  int base = 0;
  const int asc = cv::getTextSize("Ag", kFont, font_scale, 1, &base).height;
  for (std::size_t i = 0; i < wrapped.size(); ++i) {
    const cv::Size s = cv::getTextSize(wrapped[i], kFont, font_scale, 1, &base);
    const int x = std::max(margin, (view.width - s.width) / 2);
    const int y = view.height + margin / 2 + 1 + static_cast<int>(i) * lh + asc + 1;
    cv::putText(out, wrapped[i], cv::Point(x, y), kFont, font_scale, cv::Scalar(25, 25, 25), 1,
                cv::LINE_AA);
  }
  return from_mat(out);
}

void draw_centered_text(Image& image, const std::string& text, double cx, double cy,
                        double font_scale, const Rgb& color) {
  cv::Mat m = as_mat(image);
  int base = 0;
  const int th = std::max(1, static_cast<int>(std::lround(font_scale * 2)));
  const cv::Size s = cv::getTextSize(text, kFont, font_scale, th, &base);
  const cv::Point org(static_cast<int>(cx - s.width / 2.0), static_cast<int>(cy + s.height / 2.0));
  const int pad = std::max(2, s.height / 3);
  cv::Rect box(org.x - pad, org.y - s.height - pad, s.width + 2 * pad, s.height + base + 2 * pad);
  box &= cv::Rect(0, 0, m.cols, m.rows);
  if (box.area() > 0) {
    cv::Mat roi = m(box);
    cv::Mat white(roi.size(), roi.type(), cv::Scalar(255, 255, 255));
    cv::addWeighted(roi, 0.3, white, 0.7, 0.0, roi);
  }
  cv::putText(m, text, org, kFont, font_scale, sc(color), th, cv::LINE_AA);
}

void draw_dot(Image& image, double x, double y, double radius, const Rgb& fill) {
  cv::Mat m = as_mat(image);
  constexpr int kShift = 4;  // sub-pixel centres
  const cv::Point c(static_cast<int>(std::lround(x * 16)), static_cast<int>(std::lround(y * 16)));
  const int r = static_cast<int>(std::lround(radius * 16));
  cv::circle(m, c, r, sc(fill), cv::FILLED, cv::LINE_AA, kShift);
  cv::circle(m, c, r, cv::Scalar(0, 0, 0), 1, cv::LINE_AA, kShift);
}

void draw_pressure_insets(Image& image, int x0, int column_width, int inset_w, int inset_h,
                          const std::vector<PadInset>& pads, double p_max, double font_scale,
                          const Rgb& background) {
  cv::Mat m = as_mat(image);
  // A clean column (the palm may reach into it), a thin rule on its left.
  const cv::Rect col(x0, 0, std::min(column_width, m.cols - x0), m.rows);
  if (col.width > 0) {
    m(col).setTo(sc(background));
    cv::line(m, cv::Point(x0, 0), cv::Point(x0, m.rows - 1), cv::Scalar(225, 225, 225));
  }
  const double fs = font_scale * 0.85;
  const int lh = line_height(fs);
  int base = 0;
  const int asc = cv::getTextSize("Ag", kFont, fs, 1, &base).height;
  const int ix = x0 + (column_width - inset_w) / 2;
  int y = std::max(2, lh / 3);
  for (const PadInset& p : pads) {
    const cv::Size s = cv::getTextSize(p.label, kFont, fs, 1, &base);
    cv::putText(m, p.label, cv::Point(x0 + (column_width - s.width) / 2, y + asc), kFont, fs,
                cv::Scalar(25, 25, 25), 1, cv::LINE_AA);
    y += lh;
    const cv::Rect r(ix, y, inset_w, inset_h);
    if ((r & cv::Rect(0, 0, m.cols, m.rows)) != r) break;
    cv::Mat roi = m(r);
    roi.setTo(cv::Scalar(225, 225, 225));
    if (p.grid && p.grid->nx > 0 && p.grid->ny > 0 && p_max > 0) {
      const int nx = p.grid->nx, ny = p.grid->ny;
      // Node values, v (the pad length, towards the fingertip) up, u to the right.
      cv::Mat g(ny + 1, nx + 1, CV_32F);
      for (int j = 0; j <= ny; ++j)
        for (int i = 0; i <= nx; ++i) g.at<float>(ny - j, i) = static_cast<float>(p.grid->at(i, j) / p_max);
      cv::Mat up;
      cv::resize(g, up, r.size(), 0, 0, cv::INTER_LINEAR);
      for (int yy = 0; yy < up.rows; ++yy)
        for (int xx = 0; xx < up.cols; ++xx) {
          const float t = up.at<float>(yy, xx);
          if (t > 1e-4f) {
            const Rgb c = pressure_color(t);
            roi.at<cv::Vec3b>(yy, xx) = cv::Vec3b(c[0], c[1], c[2]);
          }
        }
    }
    cv::rectangle(m, cv::Rect(r.x - 2, r.y - 2, r.width + 4, r.height + 4), sc(p.frame), 2);
    y += inset_h + lh / 2 + 2;
  }
  // The scale: a small bar 0 .. p_max.
  const int bar_h = std::max(4, lh / 2);
  const cv::Rect bar(ix, y, inset_w, bar_h);
  if ((bar & cv::Rect(0, 0, m.cols, m.rows)) == bar) {
    for (int xx = 0; xx < bar.width; ++xx) {
      const Rgb c = pressure_color(bar.width > 1 ? xx / double(bar.width - 1) : 1.0);
      cv::line(m, cv::Point(bar.x + xx, bar.y), cv::Point(bar.x + xx, bar.y + bar.height - 1),
               cv::Scalar(c[0], c[1], c[2]));
    }
    y += bar_h + asc + 3;
    char b[48];
    std::snprintf(b, sizeof b, "0-%.0f kPa", p_max / 1000.0);
    const cv::Size s = cv::getTextSize(b, kFont, fs, 1, &base);
    cv::putText(m, b, cv::Point(x0 + std::max(0, (column_width - s.width) / 2), y), kFont, fs,
                cv::Scalar(25, 25, 25), 1, cv::LINE_AA);
  }
}

Image hstack_images(const std::vector<Image>& images, const Rgb& pad, int gap, const Rgb& gap_color) {
  int w = 0, h = 0;
  for (const Image& im : images) {
    w += im.width;
    h = std::max(h, im.height);
  }
  w += gap * static_cast<int>(images.size() > 0 ? images.size() - 1 : 0);
  cv::Mat out(h, w, CV_8UC3, sc(pad));
  int x = 0;
  for (std::size_t k = 0; k < images.size(); ++k) {
    if (k > 0 && gap > 0) {
      out(cv::Rect(x, 0, gap, h)).setTo(sc(gap_color));
      x += gap;
    }
    as_mat(images[k]).copyTo(out(cv::Rect(x, 0, images[k].width, images[k].height)));
    x += images[k].width;
  }
  return from_mat(out);
}

}  // namespace render_detail

namespace {
void check_image(const Image& image, const char* what) {
  if (image.empty())
    throw RenderError(std::string(what) + ": the image is empty (" + std::to_string(image.width) + "x" +
                      std::to_string(image.height) + ")");
  if (image.rgb.size() != static_cast<std::size_t>(image.width) * image.height * 3)
    throw RenderError(std::string(what) + ": " + std::to_string(image.width) + "x" + std::to_string(image.height) +
                      " RGB needs " + std::to_string(static_cast<std::size_t>(image.width) * image.height * 3) +
                      " bytes, got " + std::to_string(image.rgb.size()));
}
}  // namespace

std::vector<std::uint8_t> encode_png(const Image& image, int compression) {
  check_image(image, "encode_png");
  if (compression < 0 || compression > 9)
    throw RenderError("encode_png: compression must be 0 ..= 9, got " + std::to_string(compression));
  cv::Mat bgr;
  cv::cvtColor(render_detail::as_mat(image), bgr, cv::COLOR_RGB2BGR);
  std::vector<std::uint8_t> out;
  if (!cv::imencode(".png", bgr, out, {cv::IMWRITE_PNG_COMPRESSION, compression}))
    throw RenderError("encode_png: OpenCV could not encode the image as PNG");
  return out;
}

Image decode_png(const std::vector<std::uint8_t>& bytes) {
  if (bytes.empty()) throw RenderError("decode_png: no bytes");
  const cv::Mat bgr = cv::imdecode(bytes, cv::IMREAD_COLOR);
  if (bgr.empty())
    throw RenderError("decode_png: the " + std::to_string(bytes.size()) + " bytes are not an image OpenCV can read");
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return render_detail::from_mat(rgb);
}

void write_png(const std::string& path, const Image& image) {
  const std::vector<std::uint8_t> png = encode_png(image);
  std::ofstream f(path, std::ios::binary);
  if (!f || !f.write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size())))
    throw RenderError("write_png: cannot write " + path);
}

Image hstack(const std::vector<Image>& images, std::array<std::uint8_t, 3> background, int gap,
             std::array<std::uint8_t, 3> gap_color) {
  if (images.empty()) throw RenderError("hstack: no images");
  for (const Image& im : images) check_image(im, "hstack");
  if (gap < 0) throw RenderError("hstack: gap must be >= 0, got " + std::to_string(gap));
  return render_detail::hstack_images(images, background, gap, gap_color);
}

}  // namespace quadgrasp
