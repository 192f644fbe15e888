// Stage 11, render: the 2-D side (OpenCV), internal to the library. Pixels come from GL
// bottom-up RGBA and leave as top-down RGB Images; captions, insets and markers are drawn
// here. Not installed, not part of the API.
#pragma once

#include "render/render.hpp"

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace quadgrasp::render_detail {

using Rgb = std::array<std::uint8_t, 3>;

/// GL's RGBA framebuffer (first row = image bottom) of w*ss x h*ss pixels -> a w x h RGB
/// Image, top row first, averaged over ss x ss blocks.
Image from_gl(const std::vector<std::uint8_t>& rgba, int w, int h, int ss);

/// Caption font scale for a view of this width (options.font_scale when > 0).
double font_scale_for(int width, double requested);
/// `lines` word-wrapped to the width, in a strip under `view`; at least min_lines lines tall.
Image add_caption(const Image& view, const std::vector<std::string>& lines, double font_scale,
                  const Rgb& background, int min_lines = 0);
/// Number of wrapped lines the caption would take.
int caption_line_count(const std::vector<std::string>& lines, int width, double font_scale);
/// Text centred at (cx, cy) pixels, on a translucent white box.
void draw_centered_text(Image& image, const std::string& text, double cx, double cy,
                        double font_scale, const Rgb& color);
/// Filled disc with a dark outline (anti-aliased).
void draw_dot(Image& image, double x, double y, double radius, const Rgb& fill);

struct PadInset {
  const PressureGrid* grid = nullptr;  // may be empty (nx == 0): drawn as "no contact"
  Rgb frame;                           // the pad's colour
  std::string label;
};
/// The pads' pressure grids as heat maps (pressure_color over 0 .. p_max, light grey where
/// there is no contact) stacked in the column [x0, x0 + column_width) of the image, each
/// inset_w x inset_h, labelled, with the p_max value below (kPa). The column is first filled
/// with `background`.
void draw_pressure_insets(Image& image, int x0, int column_width, int inset_w, int inset_h,
                          const std::vector<PadInset>& pads, double p_max, double font_scale,
                          const Rgb& background);

/// Images side by side, tops aligned, shorter ones padded below with `pad`, `gap` pixels of
/// `gap_color` between them.
Image hstack_images(const std::vector<Image>& images, const Rgb& pad, int gap, const Rgb& gap_color);

}  // namespace quadgrasp::render_detail
