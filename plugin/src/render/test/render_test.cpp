// The renderer (stage 11): an OSMesa context is created; a sphere is drawn as a disc of the
// area its orthographic projection predicts, inside its projected bounding box; every cluster
// facing the camera shows in its own hue and the ones facing away do not; a planned snowman's
// constriction grasp shows the red and blue pads where the pads project, the pressure centres
// and viridis pressure insets, with the camera perpendicular to the closing axis; the camera
// turns away from a wall that hides the pads; a contact sheet without a constriction grasp
// says so in its third panel; a fixed camera reproduces the automatic view; PNG bytes decode
// (OpenCV) to the same pixels; bad input throws RenderError with a message that says what is
// wrong.
#include "render/render.hpp"

#include "testing/shapes.hpp"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <functional>
#include <regex>
#include <set>

namespace quadgrasp {
namespace {

constexpr double kPi = 3.14159265358979323846;
using Rgb = std::array<std::uint8_t, 3>;

Mesh make_mesh(const testing::Soup& s, const std::string& name) { return build_mesh(s.vertices, s.triangles, name); }

bool is_background(const Rgb& c) { return c[0] > 250 && c[1] > 250 && c[2] > 250; }

// Hue (deg) and saturation of an RGB colour.
std::pair<double, double> hue_sat(const Rgb& c) {
  const double r = c[0] / 255.0, g = c[1] / 255.0, b = c[2] / 255.0;
  const double mx = std::max({r, g, b}), mn = std::min({r, g, b}), d = mx - mn;
  if (mx <= 0 || d <= 1e-9) return {0, 0};
  double h;
  if (mx == r) h = std::fmod((g - b) / d, 6.0);
  else if (mx == g) h = (b - r) / d + 2;
  else h = (r - g) / d + 4;
  h *= 60;
  if (h < 0) h += 360;
  return {h, d / mx};
}
double hue_distance(double a, double b) {
  const double d = std::abs(a - b);
  return std::min(d, 360 - d);
}

bool reddish(const Rgb& c) { return c[0] > 60 && c[0] > 2.5 * c[1] && c[0] > 2.5 * c[2]; }
bool bluish(const Rgb& c) { return c[2] > 60 && c[2] > 2.0 * c[0] && c[2] > 1.5 * c[1]; }
bool yellowish(const Rgb& c) { return c[0] > 200 && c[1] > 180 && c[2] < 90; }
bool viridis_like(const Rgb& c) {
  // Within 12 (per channel) of the map between t = 0.25 and 0.9: blues, teals and greens that
  // neither the grey object, the pads, the dots nor the captions use.
  for (int k = 25; k <= 90; ++k) {
    const Rgb v = pressure_color(k / 100.0);
    if (std::abs(c[0] - v[0]) <= 12 && std::abs(c[1] - v[1]) <= 12 && std::abs(c[2] - v[2]) <= 12) return true;
  }
  return false;
}

// Pixels of the 3-D view (the rows above the caption) satisfying `pred`.
int count_in(const Image& im, int x0, int y0, int x1, int y1, const std::function<bool(const Rgb&)>& pred) {
  int n = 0;
  for (int y = std::max(0, y0); y < std::min(im.height, y1); ++y)
    for (int x = std::max(0, x0); x < std::min(im.width, x1); ++x) n += pred(im.pixel(x, y));
  return n;
}

// A snowman (radii 0.04 and 0.03, centres 0.06 apart, standing on z = 0) and its plan, once.
struct Snowman {
  Mesh mesh;
  PlanResult plan;
  GripperModel gripper = default_gripper();
};
const Snowman& snowman() {
  static const Snowman s = [] {
    Snowman r;
    r.mesh = make_mesh(testing::snowman(0.04, 0.03, 0.06, 24, 0.04), "snowman");
    Planner planner;
    PlanRequest req;
    req.mesh = &r.mesh;
    req.settings.error_levels = {1e-3};
    r.plan = planner.plan(req);
    return r;
  }();
  return s;
}

TEST(Render, ContextIsCreated) {
  Renderer r;
  r.ensure_context();
  EXPECT_NE(r.gl_version(), "");
  EXPECT_NE(r.gl_renderer(), "");
  // OSMesa's GL exports really draw: a context that resolved gl* to another libGL would give
  // a null GL_VERSION (and RenderError).
  EXPECT_TRUE(std::regex_search(r.gl_version(), std::regex("^[0-9]+\\.[0-9]+"))) << r.gl_version();
}

TEST(Render, SphereFillsItsProjectedDisc) {
  const double R = 0.05;
  testing::Soup s = testing::sphere(R, 4000);
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = Eigen::Vector3d(0.1, -0.2, 0.3);
  s.transform(X);
  const Mesh mesh = make_mesh(s, "sphere");
  RenderOptions o;
  o.width = 320;
  o.height = 240;
  Renderer r(o);
  const Image im = r.render_clusters(mesh, std::vector<int>(mesh.num_faces(), 0), "a sphere");
  ASSERT_EQ(im.width, 320);
  ASSERT_GT(im.height, 240);  // the caption strip
  const Camera& cam = r.last_stats().camera;
  EXPECT_EQ(cam.width, 320);
  EXPECT_EQ(cam.height, 240);
  // The projected bounding box of the mesh.
  double x0 = 1e9, x1 = -1e9, y0 = 1e9, y1 = -1e9;
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d p((k & 1) ? mesh.report.bbox_max.x() : mesh.report.bbox_min.x(),
                            (k & 2) ? mesh.report.bbox_max.y() : mesh.report.bbox_min.y(),
                            (k & 4) ? mesh.report.bbox_max.z() : mesh.report.bbox_min.z());
    const Eigen::Vector2d q = cam.project(p);
    x0 = std::min(x0, q.x()), x1 = std::max(x1, q.x()), y0 = std::min(y0, q.y()), y1 = std::max(y1, q.y());
  }
  int inside = 0, outside = 0;
  for (int y = 0; y < 240; ++y)
    for (int x = 0; x < 320; ++x) {
      if (is_background(im.pixel(x, y))) continue;
      const bool in = x + 1 >= x0 - 1 && x <= x1 + 1 && y + 1 >= y0 - 1 && y <= y1 + 1;
      (in ? inside : outside)++;
    }
  EXPECT_EQ(outside, 0);
  // An orthographic sphere is a disc of radius R in pixels (pixels per metre = w / 2 hw).
  const double ppm = cam.width / (2 * cam.half_width);
  EXPECT_NEAR(ppm, cam.height / (2 * cam.half_height), 1e-9);  // square pixels
  const double disc = kPi * std::pow(R * ppm, 2);
  EXPECT_GT(disc, 0.2 * 320 * 240);  // framed, not a speck
  EXPECT_NEAR(inside, disc, 0.04 * disc);
  // Its centre projects to the disc's centre.
  double cx = 0, cy = 0;
  int n = 0;
  for (int y = 0; y < 240; ++y)
    for (int x = 0; x < 320; ++x)
      if (!is_background(im.pixel(x, y))) cx += x + 0.5, cy += y + 0.5, ++n;
  const Eigen::Vector2d c = cam.project(X.translation());
  EXPECT_NEAR(cx / n, c.x(), 1.0);
  EXPECT_NEAR(cy / n, c.y(), 1.0);
  // The caption strip has text in it (dark pixels), the view's shading is not flat.
  EXPECT_GT(count_in(im, 0, 240, 320, im.height, [](const Rgb& p) { return p[0] < 100; }), 20);
  std::set<int> greys;
  for (int y = 0; y < 240; ++y)
    for (int x = 0; x < 320; ++x)
      if (!is_background(im.pixel(x, y))) greys.insert(im.pixel(x, y)[1] / 8);
  EXPECT_GE(greys.size(), 8u);
}

TEST(Render, ImageIsUprightAndProjectsLikeItsCamera) {
  // A snowman (head cluster 1 above body cluster 0): each cluster's pixels are centred where
  // its sphere's centre projects (GL's bottom-up rows flipped, the camera's mapping right).
  const Mesh mesh = make_mesh(testing::snowman(0.04, 0.03, 0.06, 24, 0.04), "snowman");
  const double neck_z = 0.04 + testing::snowman_neck(0.04, 0.03, 0.06).first;
  std::vector<int> label(mesh.num_faces());
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    const Eigen::Vector3i& t = mesh.triangles[f];
    label[f] = (mesh.vertices[t[0]] + mesh.vertices[t[1]] + mesh.vertices[t[2]]).z() / 3 > neck_z ? 1 : 0;
  }
  Renderer r(RenderOptions{200, 300});
  const Image im = r.render_clusters(mesh, label, "");
  const Camera& cam = r.last_stats().camera;
  EXPECT_NEAR(cam.elevation_deg(), 20.0, 1e-9);
  for (int k = 0; k < 2; ++k) {
    const double h = hue_sat(cluster_color(k)).first;
    double cx = 0, cy = 0;
    int n = 0;
    for (int y = 0; y < 300; ++y)
      for (int x = 0; x < 200; ++x) {
        const auto [ph, ps] = hue_sat(im.pixel(x, y));
        if (ps > 0.3 && hue_distance(ph, h) < 4) cx += x + 0.5, cy += y + 0.5, ++n;
      }
    ASSERT_GT(n, 500) << k;
    const Eigen::Vector2d c = cam.project(Eigen::Vector3d(0, 0, k == 0 ? 0.04 : 0.10));
    // The visible part of a sphere cut by the neck is centred near its centre's projection.
    EXPECT_NEAR(cx / n, c.x(), 2.0) << k;
    EXPECT_NEAR(cy / n, c.y(), 0.25 * (k == 0 ? 0.04 : 0.03) * cam.height / (2 * cam.half_height)) << k;
  }
}

TEST(Render, EveryClusterFacingTheCameraShowsInItsOwnHue) {
  // A sphere's equatorial band (|z| < R/2) cut into 8 sectors about z (cluster k: azimuth in
  // [k, k+1) * 45 deg); both caps are cluster 8 (otherwise every sector would show near the
  // top pole).
  const double R = 0.05;
  const Mesh mesh = make_mesh(testing::sphere(R, 6000), "sphere");
  const int kSectors = 8;
  std::vector<int> label(mesh.num_faces());
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    const Eigen::Vector3i& t = mesh.triangles[f];
    const Eigen::Vector3d c = (mesh.vertices[t[0]] + mesh.vertices[t[1]] + mesh.vertices[t[2]]) / 3;
    double a = std::atan2(c.y(), c.x());
    if (a < 0) a += 2 * kPi;
    label[f] = std::abs(c.z()) < 0.5 * R ? std::min(kSectors - 1, static_cast<int>(a / (2 * kPi / kSectors))) : kSectors;
  }
  Renderer r(RenderOptions{320, 240});
  const Image im = r.render_clusters(mesh, label, "");
  const Camera& cam = r.last_stats().camera;
  // Hues of the labels are pairwise distinct (>= 10 deg apart).
  for (int a = 0; a <= kSectors; ++a)
    for (int b = a + 1; b <= kSectors; ++b)
      EXPECT_GT(hue_distance(hue_sat(cluster_color(a)).first, hue_sat(cluster_color(b)).first), 10) << a << " " << b;
  int facing = 0, shown = 0;
  for (int k = 0; k < kSectors; ++k) {
    const double mid = (k + 0.5) * 2 * kPi / kSectors;
    const Eigen::Vector3d n(std::cos(mid), std::sin(mid), 0);
    const double h = hue_sat(cluster_color(k)).first;
    const int px = count_in(im, 0, 0, 320, 240, [&](const Rgb& p) {
      const auto [ph, ps] = hue_sat(p);
      return ps > 0.3 && hue_distance(ph, h) < 4;
    });
    const double facing_dot = n.dot(cam.direction);
    if (facing_dot > 0.3) {
      ++facing;
      EXPECT_GT(px, 200) << "sector " << k << " faces the camera (" << facing_dot << ") but is not drawn";
    }
    if (facing_dot < -0.75) {
      EXPECT_LT(px, 10) << "sector " << k << " faces away but shows";
    }
    shown += px > 200;
  }
  EXPECT_GE(facing, 3);
  EXPECT_GE(shown, facing);
}

TEST(Render, SnowmanConstrictionGraspShowsThePinch) {
  const Snowman& s = snowman();
  ASSERT_EQ(s.plan.status, PlanStatus::kOk) << s.plan.message;
  const PlanCandidate* c = best_constriction(s.plan);
  ASSERT_NE(c, nullptr);
  RenderOptions o;
  o.width = 480;
  o.height = 360;
  Renderer r(o);
  const Image im = r.render_candidate(s.mesh, *c, s.gripper, "snowman neck");
  const RenderStats& st = r.last_stats();
  const Camera& cam = st.camera;
  const Eigen::Matrix3d R = c->X_OG.linear();
  // Perpendicular to the closing axis: the pinch in silhouette.
  EXPECT_NEAR(cam.direction.dot(R.col(1)), 0.0, 1e-9);
  EXPECT_EQ(st.views_tested, 24);
  EXPECT_LT(st.hidden_fraction, 0.2);
  EXPECT_GT(st.render_ms, 0.0);
  // Pad i (0 red, 1 blue) around where its centre projects.
  const double w = c->contact_width, t = s.gripper.pad.thickness_m;
  const double ppm = cam.width / (2 * cam.half_width);
  const int win = static_cast<int>(std::ceil(0.5 * t * ppm)) + 3;
  for (int i = 0; i < 2; ++i) {
    const double sgn = i == 0 ? -1 : 1;
    const Eigen::Vector2d q = cam.project(c->X_OG * Eigen::Vector3d(0, sgn * (0.5 * w + 0.5 * t), 0));
    const auto pred = i == 0 ? reddish : bluish;
    const auto other = i == 0 ? bluish : reddish;
    const int x = static_cast<int>(q.x()), y = static_cast<int>(q.y());
    EXPECT_GT(count_in(im, x - win, y - win, x + win + 1, y + win + 1, pred), 10) << "pad " << i << " at " << q.transpose();
    EXPECT_EQ(count_in(im, x - win, y - win, x + win + 1, y + win + 1, other), 0) << "pad " << i;
    // The pressure centre's yellow dot.
    const Eigen::Vector2d pc = cam.project(c->pads[i].point);
    EXPECT_GT(count_in(im, int(pc.x()) - 3, int(pc.y()) - 3, int(pc.x()) + 4, int(pc.y()) + 4, yellowish), 3)
        << "pressure centre " << i;
  }
  // The pads sit on either side of the grasp point, and the gripper (pads) is near it.
  const Eigen::Vector2d g = cam.project(c->X_OG.translation());
  const int reach = static_cast<int>((0.5 * w + t) * ppm) + 4;
  EXPECT_GT(count_in(im, int(g.x()) - reach, int(g.y()) - reach, int(g.x()) + reach, int(g.y()) + reach, reddish), 30);
  EXPECT_GT(count_in(im, int(g.x()) - reach, int(g.y()) - reach, int(g.x()) + reach, int(g.y()) + reach, bluish), 30);
  // Everything of the object is inside the view, left of the inset column.
  const int column_x = st.inset_x;
  EXPECT_GT(column_x, o.width / 2);
  EXPECT_LT(column_x, o.width);
  for (const auto& v : s.mesh.vertices) {
    const Eigen::Vector2d q = cam.project(v);
    EXPECT_TRUE(q.x() >= 0 && q.x() < column_x && q.y() >= 0 && q.y() < o.height) << q.transpose();
  }
  // Pressure insets: viridis pixels at the right, none in the 3-D view.
  const int insets = count_in(im, column_x, 0, o.width, o.height, viridis_like);
  EXPECT_GT(insets, 400);
  EXPECT_LT(count_in(im, 0, 0, column_x - 1, o.height, viridis_like), 20);
  // Without insets there is no pressure colour at all.
  RenderOptions plain = o;
  plain.pressure_insets = false;
  Renderer r2(plain);
  const Image im2 = r2.render_candidate(s.mesh, *c, s.gripper, "");
  EXPECT_LT(count_in(im2, 0, 0, o.width, o.height, viridis_like), 20);
}

TEST(Render, CameraTurnsAwayFromAWallThatHidesThePads) {
  // A sphere of radius 3 cm pinched along y at its equator (pads at y = +-3 cm), approach +z;
  // the candidate views are d = cos(th) x + sin(th) z. A wall at x = +wall_x hides the pads
  // from every view with d.x > 0 (and a wall at -x from d.x < 0).
  PlanCandidate c;
  c.id = 1;
  c.surface = GraspSurface::kEllipsoid;
  c.status = CandidateStatus::kValid;
  c.rank = 1;
  c.contact_width = 0.06;
  c.opening = 0.07;
  c.X_OG = Eigen::Isometry3d::Identity();
  const GripperModel g = default_gripper();
  for (double side : {1.0, -1.0}) {
    testing::Soup s = testing::sphere(0.03, 2000);
    testing::Soup wall = testing::revolution({{0.0, -0.15}, {0.15, -0.15}, {0.15, 0.15}, {0.0, 0.15}}, 32);
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.linear() = Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitY()).toRotationMatrix() *
                 Eigen::Vector3d(1, 1, 0.02 / 0.3).asDiagonal();  // a flat disc, 2 cm thick
    X.translation() = Eigen::Vector3d(side * 0.07, 0, 0);
    for (auto& v : wall.vertices) v = X * v;
    s.append(wall);
    const Mesh mesh = make_mesh(s, "sphere and wall");
    Renderer r(RenderOptions{320, 240});
    const Camera cam = r.choose_candidate_view(mesh, c, g);
    EXPECT_NEAR(cam.direction.y(), 0.0, 1e-9);
    EXPECT_LT(side * cam.direction.x(), -0.2) << "wall at x = " << side * 0.07 << ", view " << cam.direction.transpose();
    EXPECT_LT(r.last_stats().hidden_fraction, 0.1);
  }
  // Without a wall: both sides are clear and the view looks down about 20 deg.
  const Mesh ball = make_mesh(testing::sphere(0.03, 2000), "sphere");
  Renderer r(RenderOptions{320, 240});
  const Camera cam = r.choose_candidate_view(ball, c, g);
  // The 15-deg steps from 0 to 30 see the ball equally well: the preference for 20 deg picks 15.
  EXPECT_NEAR(cam.elevation_deg(), 15.0, 1e-6);
}

TEST(Render, ContactSheetSaysWhenAKindHasNoValidGrasp) {
  const Snowman& s = snowman();
  ASSERT_NE(best_convex(s.plan), nullptr);
  ASSERT_NE(best_constriction(s.plan), nullptr);
  // Only the convex candidates.
  PlanResult convex_only = s.plan;
  convex_only.candidates.erase(std::remove_if(convex_only.candidates.begin(), convex_only.candidates.end(),
                                              [](const PlanCandidate& c) { return is_constriction(c.surface); }),
                               convex_only.candidates.end());
  ASSERT_EQ(best_constriction(convex_only), nullptr);
  std::vector<int> labels(s.mesh.num_faces(), 0);
  for (std::size_t f = 0; f < labels.size(); ++f) {
    const Eigen::Vector3i& t = s.mesh.triangles[f];
    labels[f] = s.mesh.vertices[t[0]].z() > 0.08 ? 1 : 0;
  }
  const int W = 240, H = 180;
  Renderer r(RenderOptions{W, H});
  const Image full = r.contact_sheet(s.mesh, labels, s.plan, s.gripper, "snowman", "test");
  const Image part = r.contact_sheet(s.mesh, labels, convex_only, s.gripper, "snowman", "test");
  ASSERT_EQ(full.width, 3 * W + 2 * 2);
  ASSERT_EQ(part.width, full.width);
  EXPECT_GT(full.height, H);
  auto message_red = [](const Rgb& p) { return p[0] > 140 && p[1] < 80 && p[2] < 80; };
  auto panel = [&](const Image& im, int k, const std::function<bool(const Rgb&)>& pred) {
    return count_in(im, k * (W + 2), 0, k * (W + 2) + W, H, pred);
  };
  // Panel 3: the constriction grasp (blue pad) in the full sheet; the message (red text, no
  // blue pad) in the other. Panels 1 and 2 are the same in both.
  EXPECT_GT(panel(full, 2, bluish), 20);
  EXPECT_EQ(panel(part, 2, bluish), 0);
  EXPECT_GT(panel(part, 2, message_red), 50);
  EXPECT_GT(panel(part, 2, [](const Rgb& p) { return p[0] > 150 && std::abs(p[0] - p[1]) < 12 && std::abs(p[1] - p[2]) < 12 && p[0] < 245; }), 500)
      << "the object is drawn grey behind the message";
  for (int k = 0; k < 2; ++k)
    for (int y = 0; y < H; y += 3)
      for (int x = k * (W + 2); x < k * (W + 2) + W; x += 3) ASSERT_EQ(full.pixel(x, y), part.pixel(x, y)) << k;
  // Cluster panel: both labels' hues.
  for (int k = 0; k < 2; ++k) {
    const double h = hue_sat(cluster_color(k)).first;
    EXPECT_GT(panel(full, 0, [&](const Rgb& p) {
                const auto [ph, ps] = hue_sat(p);
                return ps > 0.3 && hue_distance(ph, h) < 4;
              }),
              200);
  }
}

TEST(Render, PngRoundTripsThroughOpenCV) {
  const Mesh mesh = make_mesh(testing::snowman(0.04, 0.03, 0.06, 16, 0.04), "snowman");
  std::vector<int> labels(mesh.num_faces());
  for (std::size_t f = 0; f < labels.size(); ++f) labels[f] = static_cast<int>(f % 5);
  Renderer r(RenderOptions{160, 120});
  const Image im = r.render_clusters(mesh, labels, "five clusters");
  const std::vector<std::uint8_t> png = encode_png(im);
  ASSERT_GT(png.size(), 8u);
  EXPECT_EQ(png[1], 'P');
  EXPECT_EQ(png[2], 'N');
  EXPECT_EQ(png[3], 'G');
  const cv::Mat bgr = cv::imdecode(png, cv::IMREAD_UNCHANGED);
  ASSERT_EQ(bgr.type(), CV_8UC3);
  ASSERT_EQ(bgr.cols, im.width);
  ASSERT_EQ(bgr.rows, im.height);
  int diff = 0;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) {
      const cv::Vec3b b = bgr.at<cv::Vec3b>(y, x);
      const Rgb p = im.pixel(x, y);
      diff += b[2] != p[0] || b[1] != p[1] || b[0] != p[2];
    }
  EXPECT_EQ(diff, 0);
  const Image back = decode_png(png);
  EXPECT_EQ(back.width, im.width);
  EXPECT_EQ(back.height, im.height);
  EXPECT_EQ(back.rgb, im.rgb);
  // Not all one colour (a blank image would also round-trip).
  std::set<Rgb> colours;
  for (int y = 0; y < 120; ++y)
    for (int x = 0; x < 160; ++x) colours.insert(im.pixel(x, y));
  EXPECT_GT(colours.size(), 50u);
}

template <class F>
void expect_render_error(F f, const std::string& pattern) {
  try {
    f();
    ADD_FAILURE() << "no RenderError; expected /" << pattern << "/";
  } catch (const RenderError& e) {
    EXPECT_TRUE(std::regex_search(e.what(), std::regex(pattern))) << e.what();
  }
}

TEST(Render, BadInputThrowsRenderErrorSayingWhat) {
  expect_render_error([] { Renderer r(RenderOptions{0, 480}); }, "width and height must be 8 \\.\\.= 4096 pixels, got 0x480");
  expect_render_error([] { Renderer r(RenderOptions{640, 100000}); }, "got 640x100000");
  expect_render_error([] { RenderOptions o; o.supersample = 0; Renderer r(o); }, "supersample must be 1 \\.\\.= 4, got 0");
  Renderer r(RenderOptions{64, 48});
  const Mesh empty;
  expect_render_error([&] { r.render_clusters(empty, {}, ""); }, "render_clusters: the mesh has no triangles");
  const Mesh ball = make_mesh(testing::sphere(0.03, 500), "sphere");
  expect_render_error([&] { r.render_clusters(ball, {0, 1, 2}, ""); },
                      "face_cluster has 3 labels, the mesh has " + std::to_string(ball.num_faces()) + " faces");
  Mesh bad = ball;
  bad.vertices[7].x() = std::nan("");
  expect_render_error([&] { r.render_clusters(bad, std::vector<int>(bad.num_faces(), 0), ""); }, "vertex 7 is not finite");
  PlanCandidate c;
  c.id = 12;
  expect_render_error([&] { r.render_candidate(ball, c, default_gripper(), ""); },
                      "candidate #12 has no contact width");
  c.contact_width = 0.06;
  expect_render_error([&] { r.render_candidate(empty, c, default_gripper(), ""); }, "render_candidate: the mesh has no triangles");
  expect_render_error([] { encode_png(Image{}); }, "encode_png: the image is empty");
  Image wrong;
  wrong.width = 4;
  wrong.height = 4;
  wrong.rgb.resize(10);
  expect_render_error([&] { encode_png(wrong); }, "4x4 RGB needs 48 bytes, got 10");
  expect_render_error([] { decode_png({1, 2, 3, 4}); }, "not an image");
  // The renderer stays usable after the errors.
  const Image ok = r.render_clusters(ball, std::vector<int>(ball.num_faces(), 0), "");
  EXPECT_EQ(ok.width, 64);
}

TEST(Render, FixedCameraAndMessageViews) {
  const Mesh mesh = make_mesh(testing::snowman(0.04, 0.03, 0.06, 16, 0.04), "snowman");
  std::vector<int> labels(mesh.num_faces());
  for (std::size_t f = 0; f < labels.size(); ++f) labels[f] = static_cast<int>(f % 3);
  Renderer r(RenderOptions{160, 120});
  const Image a = r.render_clusters(mesh, labels, "three");
  const Camera cam = r.last_stats().camera;
  // The same colours through render_mesh with that camera: the same picture.
  std::vector<std::array<std::uint8_t, 3>> rgb;
  for (int k : labels) rgb.push_back(cluster_color(k));
  const Image b = r.render_mesh(mesh, rgb, cam, "three");
  EXPECT_EQ(a.rgb, b.rgb);
  // Another camera (from below): a different picture.
  Camera below = cam;
  below.direction = -Eigen::Vector3d::UnitZ();
  below.up = Eigen::Vector3d::UnitY();
  const Image c = r.render_mesh(mesh, rgb, below, "three");
  EXPECT_NE(a.rgb, c.rgb);
  Camera skew = cam;
  skew.up = cam.direction;
  expect_render_error([&] { r.render_mesh(mesh, rgb, skew, ""); }, "unit, perpendicular direction and up");
  // A message view: the object grey and red text over it.
  const Image m = r.render_message(mesh, "none", "");
  EXPECT_GT(count_in(m, 0, 0, 160, 120, [](const Rgb& p) { return p[0] > 140 && p[1] < 80 && p[2] < 80; }), 10);
  for (int k = 1; k <= 2; ++k) {  // (cluster 0 is red like the text)
    const double h = hue_sat(cluster_color(k)).first;
    EXPECT_GT(count_in(a, 0, 0, 160, 120, [&](const Rgb& p) { return hue_sat(p).second > 0.3 && hue_distance(hue_sat(p).first, h) < 4; }), 50);
    EXPECT_EQ(count_in(m, 0, 0, 160, 120, [&](const Rgb& p) { return hue_sat(p).second > 0.3 && hue_distance(hue_sat(p).first, h) < 4; }), 0)
        << "no cluster colours in a message view";
  }
}

}  // namespace
}  // namespace quadgrasp
