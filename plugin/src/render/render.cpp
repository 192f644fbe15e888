// Stage 11, render: the GL side (OSMesa context, geometry batches, cameras, the view choice).
#include "render/render.hpp"

#include "render/image_ops.hpp"

#include <GL/osmesa.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <initializer_list>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <utility>

namespace quadgrasp {

using render_detail::Rgb;

namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

constexpr double kPi = 3.14159265358979323846;
constexpr int kMaxSize = 4096;

// Colours (docs/method.md section 11).
constexpr float kObjectGrey[3] = {0.84f, 0.84f, 0.86f};
constexpr float kPadRgb[2][3] = {{0.90f, 0.08f, 0.08f}, {0.08f, 0.25f, 0.95f}};
constexpr float kFingerRgba[4] = {0.18f, 0.18f, 0.20f, 0.45f};
constexpr float kPalmRgba[4] = {0.22f, 0.22f, 0.25f, 0.25f};
constexpr float kOutline[4] = {0.08f, 0.08f, 0.10f, 0.85f};
constexpr Rgb kCentreDot = {255, 225, 0};
constexpr Rgb kMessageRed = {178, 34, 34};

Rgb to_rgb(const float c[3]) {
  return {static_cast<std::uint8_t>(std::lround(255 * c[0])), static_cast<std::uint8_t>(std::lround(255 * c[1])),
          static_cast<std::uint8_t>(std::lround(255 * c[2]))};
}

std::string fmt(double v, int prec) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

// ---- geometry ----

// Triangles with per-corner position (relative to the batch origin), normal and RGBA colour.
struct TriBatch {
  std::vector<float> pos, nrm;
  std::vector<std::uint8_t> col;
  bool translucent = false;
  double sort_key = 0;  // distance along the view (translucent ones drawn far to near)
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  void add(const Eigen::Vector3d& p, const Eigen::Vector3d& n, const std::uint8_t c[4]) {
    pos.insert(pos.end(), {float(p.x()), float(p.y()), float(p.z())});
    nrm.insert(nrm.end(), {float(n.x()), float(n.y()), float(n.z())});
    col.insert(col.end(), {c[0], c[1], c[2], c[3]});
  }
  int count() const { return static_cast<int>(pos.size() / 3); }
};
struct LineBatch {
  std::vector<float> pos;
  float rgba[4] = {0, 0, 0, 1};
  void add(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    pos.insert(pos.end(), {float(a.x()), float(a.y()), float(a.z()), float(b.x()), float(b.y()), float(b.z())});
  }
};

void rgba8(const float c[3], float a, std::uint8_t out[4]) {
  for (int i = 0; i < 3; ++i) out[i] = static_cast<std::uint8_t>(std::lround(255 * std::clamp(c[i], 0.f, 1.f)));
  out[3] = static_cast<std::uint8_t>(std::lround(255 * std::clamp(a, 0.f, 1.f)));
}

void check_mesh(const Mesh& mesh, const char* what) {
  if (mesh.num_faces() == 0 || mesh.vertices.empty())
    throw RenderError(std::string(what) + ": the mesh has no triangles (empty mesh)");
  const int nv = static_cast<int>(mesh.vertices.size());
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i)
    if (!mesh.vertices[i].allFinite())
      throw RenderError(std::string(what) + ": vertex " + std::to_string(i) + " is not finite");
  for (std::size_t f = 0; f < mesh.triangles.size(); ++f)
    for (int k = 0; k < 3; ++k)
      if (mesh.triangles[f][k] < 0 || mesh.triangles[f][k] >= nv)
        throw RenderError(std::string(what) + ": triangle " + std::to_string(f) + " has vertex index " +
                          std::to_string(mesh.triangles[f][k]) + ", the mesh has " + std::to_string(nv) + " vertices");
}

// The mesh as a batch: one colour per face; smooth normals (area-weighted, computed here so a
// bare Mesh works too) except across creases over 40 deg, where the face normal is used.
TriBatch mesh_batch(const Mesh& mesh, const std::vector<std::array<std::uint8_t, 3>>* face_rgb,
                    const Eigen::Vector3d& origin) {
  const std::size_t nf = mesh.num_faces();
  std::vector<Eigen::Vector3d> fn(nf), vn(mesh.vertices.size(), Eigen::Vector3d::Zero());
  for (std::size_t f = 0; f < nf; ++f) {
    const Eigen::Vector3i& t = mesh.triangles[f];
    const Eigen::Vector3d c = (mesh.vertices[t[1]] - mesh.vertices[t[0]]).cross(mesh.vertices[t[2]] - mesh.vertices[t[0]]);
    for (int k = 0; k < 3; ++k) vn[t[k]] += c;  // area-weighted
    const double n = c.norm();
    fn[f] = n > 0 ? Eigen::Vector3d(c / n) : Eigen::Vector3d::UnitZ();
  }
  for (auto& n : vn) {
    const double l = n.norm();
    if (l > 0) n /= l;
  }
  const double crease = std::cos(40.0 * kPi / 180.0);
  TriBatch b;
  b.pos.reserve(nf * 9);
  b.nrm.reserve(nf * 9);
  b.col.reserve(nf * 12);
  std::uint8_t grey[4];
  rgba8(kObjectGrey, 1.f, grey);
  for (std::size_t f = 0; f < nf; ++f) {
    std::uint8_t c[4] = {grey[0], grey[1], grey[2], 255};
    if (face_rgb) {
      const auto& rgb = (*face_rgb)[f];
      c[0] = rgb[0], c[1] = rgb[1], c[2] = rgb[2];
    }
    const Eigen::Vector3i& t = mesh.triangles[f];
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d& n = vn[t[k]].dot(fn[f]) >= crease ? vn[t[k]] : fn[f];
      b.add(mesh.vertices[t[k]] - origin, n, c);
    }
  }
  return b;
}

// An oriented box (centre, axes as columns, half sizes) as 12 outward CCW triangles and 12 edges.
void box_geometry(const Eigen::Vector3d& c, const Eigen::Matrix3d& R, const Eigen::Vector3d& half,
                  const std::uint8_t rgba[4], TriBatch& tris, LineBatch* lines, const Eigen::Vector3d& origin) {
  auto corner = [&](int sx, int sy, int sz) {
    return Eigen::Vector3d(c + R * Eigen::Vector3d(sx * half.x(), sy * half.y(), sz * half.z()) - origin);
  };
  for (int axis = 0; axis < 3; ++axis) {
    for (int s = -1; s <= 1; s += 2) {
      const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
      // Corners in the face's (a1, a2) plane, counter-clockwise seen from outside (s along axis).
      int q[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
      Eigen::Vector3d p[4];
      for (int k = 0; k < 4; ++k) {
        int v[3];
        v[axis] = s;
        v[a1] = q[k][0];
        v[a2] = q[k][1] * s;  // flip the winding on the negative face
        p[k] = corner(v[0], v[1], v[2]);
      }
      Eigen::Vector3d n = R.col(axis) * s;
      const int order[6] = {0, 1, 2, 0, 2, 3};
      // Make sure the winding is CCW about n.
      const bool ccw = (p[1] - p[0]).cross(p[2] - p[0]).dot(n) > 0;
      for (int k = 0; k < 6; ++k) tris.add(p[ccw ? order[k] : order[5 - k]], n, rgba);
    }
  }
  if (lines) {
    for (int sx = -1; sx <= 1; sx += 2)
      for (int sy = -1; sy <= 1; sy += 2) {
        lines->add(corner(sx, sy, -1), corner(sx, sy, 1));
        lines->add(corner(sx, -1, sy), corner(sx, 1, sy));
        lines->add(corner(-1, sx, sy), corner(1, sx, sy));
      }
  }
}

// ---- cameras ----

Eigen::Vector3d screen_up(const Eigen::Vector3d& d, const Eigen::Vector3d& fallback) {
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ() - d.z() * d;
  if (up.norm() > 0.15) return up.normalized();
  up = fallback - fallback.dot(d) * d;
  if (up.norm() < 1e-9) up = d.unitOrthogonal();
  return up.normalized();
}

// Frame `pts` for view direction d and screen up: the points' projection is centred in the
// pixel rectangle [x0, x1) x [0, h) of a w x h view and fills `fill` of it.
Camera frame_points(const std::vector<Eigen::Vector3d>& pts, const Eigen::Vector3d& d, const Eigen::Vector3d& up,
                    int w, int h, int x0, int x1, double fill = 0.92) {
  Camera cam;
  cam.direction = d.normalized();
  cam.up = (up - up.dot(cam.direction) * cam.direction).normalized();
  cam.width = w;
  cam.height = h;
  const Eigen::Vector3d r = cam.right();
  double amin = INFINITY, amax = -INFINITY, bmin = INFINITY, bmax = -INFINITY;
  for (const auto& p : pts) {
    const double a = p.dot(r), b = p.dot(cam.up);
    amin = std::min(amin, a), amax = std::max(amax, a);
    bmin = std::min(bmin, b), bmax = std::max(bmax, b);
  }
  const double span_a = std::max(amax - amin, 1e-6), span_b = std::max(bmax - bmin, 1e-6);
  const double rw = std::max(1, x1 - x0), rh = h;
  const double s = fill * std::min(rw / span_a, rh / span_b);  // pixels per metre
  cam.half_width = 0.5 * w / s;
  cam.half_height = 0.5 * h / s;
  // The content's centre at the rectangle's centre.
  const double ca = 0.5 * (amin + amax), cb = 0.5 * (bmin + bmax);
  const double dx = (0.5 * (x0 + x1) - 0.5 * w) / s;  // metres the content sits right of centre
  double depth_mid = 0;
  for (const auto& p : pts) depth_mid += p.dot(cam.direction);
  depth_mid /= std::max<std::size_t>(1, pts.size());
  cam.target = (ca - dx) * r + cb * cam.up + depth_mid * cam.direction;
  return cam;
}

Camera three_quarter_camera(const std::vector<Eigen::Vector3d>& pts, int w, int h) {
  const double e = 20.0 * kPi / 180.0, a = -60.0 * kPi / 180.0;
  const Eigen::Vector3d d(std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), std::sin(e));
  return frame_points(pts, d, screen_up(d, Eigen::Vector3d::UnitX()), w, h, 0, w);
}

// The scene's extent: a bounding sphere for the depth range.
struct Bounds {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  double radius = 1e-3;
};
Bounds bounds_of(const std::vector<Eigen::Vector3d>& pts) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
  for (const auto& p : pts) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  Bounds b;
  b.centre = 0.5 * (lo + hi);
  b.radius = std::max(0.5 * (hi - lo).norm(), 1e-4);
  return b;
}

// Gripper geometry for a candidate: the boxes at the contact width, in O.
struct GripperParts {
  std::vector<GripperBox> boxes;  // in G
  Eigen::Isometry3d X_OG = Eigen::Isometry3d::Identity();
  double opening = 0;
};

GripperParts gripper_parts(const PlanCandidate& c, const GripperModel& g) {
  if (!(c.contact_width > 0) || !std::isfinite(c.contact_width))
    throw RenderError("render_candidate: candidate #" + std::to_string(c.id) + " has no contact width (" +
                      fmt(c.contact_width, 6) + " m); only candidates that reached the contact stage can be drawn");
  if (!c.X_OG.matrix().allFinite()) throw RenderError("render_candidate: candidate #" + std::to_string(c.id) + " has a non-finite pose");
  GripperParts p;
  p.X_OG = c.X_OG;
  p.opening = std::clamp(c.contact_width, g.stroke.min_opening_m, g.stroke.max_opening_m);
  try {
    p.boxes = gripper_boxes(g, p.opening);
  } catch (const std::exception& e) {
    throw RenderError(std::string("render_candidate: ") + e.what());
  }
  return p;
}

// The gripper's box corners in O for framing the view. The palm (0.21 m wide by default)
// counts only up to 25 mm beyond the fingers' outer faces along the closing axis, so that a
// small object is not drawn tiny; the rest of the palm may leave the picture.
std::vector<Eigen::Vector3d> framing_corners_O(const GripperParts& gp, const GripperModel& g) {
  const double y_out = 0.5 * gp.opening + g.pad.thickness_m + g.finger.thickness_m + 0.025;
  std::vector<Eigen::Vector3d> out;
  for (const GripperBox& b : gp.boxes)
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector3d s((k & 1) ? 1 : -1, (k & 2) ? 1 : -1, (k & 4) ? 1 : -1);
      Eigen::Vector3d p_G = b.X_GB * Eigen::Vector3d(0.5 * b.size.cwiseProduct(s));
      if (b.part == "palm") p_G.y() = std::clamp(p_G.y(), -y_out, y_out);
      out.push_back(gp.X_OG * p_G);
    }
  return out;
}

// Sample points on the pads' mid-thickness planes (in G), 5 x 7 per pad, pad 0 first.
std::vector<Eigen::Vector3d> pad_samples_G(const GripperModel& g, double opening) {
  std::vector<Eigen::Vector3d> pts;
  for (int s = -1; s <= 1; s += 2)
    for (int i = 0; i < 5; ++i)
      for (int j = 0; j < 7; ++j)
        pts.emplace_back(g.pad.width_m * (i / 4.0 - 0.5), s * (0.5 * opening + 0.5 * g.pad.thickness_m),
                         g.pad.length_m * (j / 6.0 - 0.5));
  return pts;
}

// Does the ray p + t d, t > 0, pass through the axis-aligned box [lo, hi]?
bool ray_hits_box(const Eigen::Vector3d& p, const Eigen::Vector3d& d, const Eigen::Vector3d& lo,
                  const Eigen::Vector3d& hi) {
  double tn = -INFINITY, tf = INFINITY;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(d[k]) < 1e-12) {
      if (p[k] < lo[k] || p[k] > hi[k]) return false;
      continue;
    }
    double t0 = (lo[k] - p[k]) / d[k], t1 = (hi[k] - p[k]) / d[k];
    if (t0 > t1) std::swap(t0, t1);
    tn = std::max(tn, t0), tf = std::min(tf, t1);
  }
  return tf >= std::max(tn, 0.0) && tf > 0;
}

// hidden[i] = 1 when a triangle of the mesh lies in front of point i (by more than `tol`)
// seen along -d from an orthographic eye far along d (r, u, d orthonormal): the ray
// p_i + t d, t > tol, meets the mesh. Vertices are projected once; a triangle is tested
// against the points only when its screen box overlaps theirs.
void hidden_by_mesh(const Mesh& mesh, const std::vector<Eigen::Vector3d>& pts, const Eigen::Vector3d& r,
                    const Eigen::Vector3d& u, const Eigen::Vector3d& d, double tol, std::vector<char>* hidden) {
  const std::size_t n = pts.size();
  hidden->assign(n, 0);
  std::vector<double> pa(n), pb(n), pt(n);
  double amin = INFINITY, amax = -INFINITY, bmin = INFINITY, bmax = -INFINITY;
  for (std::size_t i = 0; i < n; ++i) {
    pa[i] = pts[i].dot(r), pb[i] = pts[i].dot(u), pt[i] = pts[i].dot(d);
    amin = std::min(amin, pa[i]), amax = std::max(amax, pa[i]);
    bmin = std::min(bmin, pb[i]), bmax = std::max(bmax, pb[i]);
  }
  const std::size_t nv = mesh.vertices.size();
  std::vector<double> va(nv), vb(nv), vt(nv);
  for (std::size_t k = 0; k < nv; ++k) {
    const Eigen::Vector3d& v = mesh.vertices[k];
    va[k] = v.dot(r), vb[k] = v.dot(u), vt[k] = v.dot(d);
  }
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const int i0 = t[0], i1 = t[1], i2 = t[2];
    const double a0 = va[i0], a1 = va[i1], a2 = va[i2], b0 = vb[i0], b1 = vb[i1], b2 = vb[i2];
    if (std::max({a0, a1, a2}) < amin || std::min({a0, a1, a2}) > amax || std::max({b0, b1, b2}) < bmin ||
        std::min({b0, b1, b2}) > bmax)
      continue;
    const double den = (b1 - b2) * (a0 - a2) + (a2 - a1) * (b0 - b2);
    if (std::abs(den) < 1e-18) continue;  // seen edge-on
    const double tmax = std::max({vt[i0], vt[i1], vt[i2]});
    for (std::size_t i = 0; i < n; ++i) {
      if ((*hidden)[i] || tmax <= pt[i] + tol) continue;
      const double l0 = ((b1 - b2) * (pa[i] - a2) + (a2 - a1) * (pb[i] - b2)) / den;
      const double l1 = ((b2 - b0) * (pa[i] - a2) + (a0 - a2) * (pb[i] - b2)) / den;
      const double l2 = 1 - l0 - l1;
      if (l0 < 0 || l1 < 0 || l2 < 0) continue;
      if (l0 * vt[i0] + l1 * vt[i1] + l2 * vt[i2] > pt[i] + tol) (*hidden)[i] = 1;
    }
  }
}

}  // namespace

// ---- Camera ----

Eigen::Vector2d Camera::project(const Eigen::Vector3d& p_O) const {
  const Eigen::Vector3d q = p_O - target;
  const double a = q.dot(right()), b = q.dot(up);
  return {0.5 * width * (1.0 + a / half_width), 0.5 * height * (1.0 - b / half_height)};
}

double Camera::elevation_deg() const { return std::asin(std::clamp(direction.z(), -1.0, 1.0)) * 180.0 / kPi; }

// ---- colours and captions ----

std::array<std::uint8_t, 3> cluster_color(int k) {
  if (k < 0) return {150, 150, 150};
  const double h = std::fmod(k * 137.50776405, 360.0) / 60.0, s = 0.65, v = 0.95;
  const int i = static_cast<int>(h) % 6;
  const double f = h - std::floor(h), p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  double r, g, b;
  switch (i) {
    case 0: r = v, g = t, b = p; break;
    case 1: r = q, g = v, b = p; break;
    case 2: r = p, g = v, b = t; break;
    case 3: r = p, g = q, b = v; break;
    case 4: r = t, g = p, b = v; break;
    default: r = v, g = p, b = q; break;
  }
  return {static_cast<std::uint8_t>(std::lround(255 * r)), static_cast<std::uint8_t>(std::lround(255 * g)),
          static_cast<std::uint8_t>(std::lround(255 * b))};
}

std::array<std::uint8_t, 3> pressure_color(double t) {
  // Viridis at 9 stops (matplotlib's table), linear in between.
  static const double kStops[9][3] = {{68, 1, 84},    {71, 44, 122},  {59, 81, 139},
                                      {44, 113, 142}, {33, 144, 141}, {39, 173, 129},
                                      {92, 200, 99},  {170, 220, 50}, {253, 231, 37}};
  if (!std::isfinite(t)) t = 0;
  t = std::clamp(t, 0.0, 1.0) * 8.0;
  const int i = std::min(7, static_cast<int>(t));
  const double f = t - i;
  std::array<std::uint8_t, 3> c{};
  for (int k = 0; k < 3; ++k)
    c[k] = static_cast<std::uint8_t>(std::lround(kStops[i][k] + f * (kStops[i + 1][k] - kStops[i][k])));
  return c;
}

std::string candidate_caption(const PlanCandidate& c) {
  std::ostringstream s;
  s << to_string(c.surface);
  if (c.contact_condition) s << ", CC" << c.contact_condition;
  if (c.status == CandidateStatus::kValid) s << " (rank " << c.rank << ")";
  else s << " (" << to_string(c.status) << ")";
  s << " | area " << fmt(c.pads[0].area * 1e4, 2) << "/" << fmt(c.pads[1].area * 1e4, 2) << " cm2 | e_n "
    << fmt(c.pads[0].e_n * 1e3, 2) << "/" << fmt(c.pads[1].e_n * 1e3, 2) << " mm | index "
    << fmt(c.stability_index * 1e3, 2) << " mm";
  return s.str();
}

namespace {
const PlanCandidate* best_of(const PlanResult& plan, bool constriction) {
  const PlanCandidate* best = nullptr;
  for (const PlanCandidate& c : plan.candidates) {
    if (c.status != CandidateStatus::kValid || is_constriction(c.surface) != constriction) continue;
    if (!best || c.rank < best->rank) best = &c;
  }
  return best;
}
}  // namespace

const PlanCandidate* best_convex(const PlanResult& plan) { return best_of(plan, false); }
const PlanCandidate* best_constriction(const PlanResult& plan) { return best_of(plan, true); }

// ---- Renderer ----

struct Renderer::Impl {
  RenderOptions opt;
  OSMesaContext ctx = nullptr;
  std::vector<std::uint8_t> buffer;  // RGBA, GL layout
  int buf_w = 0, buf_h = 0;
  int max_w = 0, max_h = 0;
  RenderStats stats;
  std::string renderer, version;
  double pending_context_ms = 0;

  ~Impl() {
    if (ctx) OSMesaDestroyContext(ctx);
  }

  void create() {
    if (ctx) return;
    const auto t0 = Clock::now();
    const int attribs[] = {OSMESA_FORMAT, OSMESA_RGBA, OSMESA_DEPTH_BITS, 24, OSMESA_STENCIL_BITS, 0,
                           OSMESA_ACCUM_BITS, 0, OSMESA_PROFILE, OSMESA_COMPAT_PROFILE, 0};
    ctx = OSMesaCreateContextAttribs(attribs, nullptr);
    if (!ctx) ctx = OSMesaCreateContextExt(OSMESA_RGBA, 24, 0, 0, nullptr);
    if (!ctx)
      throw RenderError(
          "Renderer: OSMesa could not create an RGBA context with a 24-bit depth buffer (Mesa's libOSMesa "
          "with llvmpipe is needed; link -lOSMesa only, never libGL)");
    make_current(16, 16);
    const GLubyte* r = glGetString(GL_RENDERER);
    const GLubyte* v = glGetString(GL_VERSION);
    if (!r || !v) {
      OSMesaDestroyContext(ctx);
      ctx = nullptr;
      throw RenderError(
          "Renderer: the OSMesa context has no GL_VERSION (the gl* symbols resolve to another libGL: link "
          "-lOSMesa only)");
    }
    renderer = reinterpret_cast<const char*>(r);
    version = reinterpret_cast<const char*>(v);
    OSMesaGetIntegerv(OSMESA_MAX_WIDTH, &max_w);
    OSMesaGetIntegerv(OSMESA_MAX_HEIGHT, &max_h);
    pending_context_ms = ms_since(t0);
  }

  // Make the context current on this thread with a framebuffer of at least w x h.
  void make_current(int w, int h) {
    if (max_w > 0 && (w > max_w || h > max_h))
      throw RenderError("Renderer: a " + std::to_string(w) + "x" + std::to_string(h) +
                        " framebuffer exceeds OSMesa's maximum " + std::to_string(max_w) + "x" + std::to_string(max_h));
    if (w > buf_w || h > buf_h) {
      buf_w = std::max(w, buf_w);
      buf_h = std::max(h, buf_h);
      buffer.assign(static_cast<std::size_t>(buf_w) * buf_h * 4, 0);
    }
    if (!OSMesaMakeCurrent(ctx, buffer.data(), GL_UNSIGNED_BYTE, buf_w, buf_h))
      throw RenderError("Renderer: OSMesaMakeCurrent failed for a " + std::to_string(buf_w) + "x" +
                        std::to_string(buf_h) + " RGBA framebuffer");
  }

  void begin() {
    create();
    make_current(opt.width * opt.supersample, opt.height * opt.supersample);
    stats = RenderStats{};
    stats.context_ms = pending_context_ms;
    pending_context_ms = 0;
  }

  // Load the projection and modelview for `cam`, vertices given relative to `origin`; depth
  // range from the scene bounds. Returns (near, far) as distances from the eye.
  std::pair<double, double> load_camera(const Camera& cam, const Eigen::Vector3d& origin, const Bounds& b,
                                        int vw, int vh) {
    glViewport(0, 0, vw, vh);
    const Eigen::Vector3d d = cam.direction, up = cam.up, r = cam.right();
    // The eye 2 radii in front of the scene's centre, along d, through the target's line.
    const double along = (b.centre - cam.target).dot(d) + 2.0 * b.radius;
    const Eigen::Vector3d eye = cam.target + along * d;
    const double near_d = 0.98 * b.radius, far_d = 3.02 * b.radius;
    glMatrixMode(GL_PROJECTION);
    glLoadIdentity();
    glOrtho(-cam.half_width, cam.half_width, -cam.half_height, cam.half_height, near_d, far_d);
    glMatrixMode(GL_MODELVIEW);
    Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
    M.block<1, 3>(0, 0) = r.transpose();
    M.block<1, 3>(1, 0) = up.transpose();
    M.block<1, 3>(2, 0) = d.transpose();
    const Eigen::Matrix3d Rv = M.block<3, 3>(0, 0);
    M.block<3, 1>(0, 3) = Rv * (origin - eye);
    glLoadMatrixd(M.data());  // column-major, as GL wants
    last_eye = eye;
    return {near_d, far_d};
  }
  Eigen::Vector3d last_eye = Eigen::Vector3d::Zero();

  void setup_state(bool lighting) {
    const auto& bg = opt.background;
    glClearColor(bg[0] / 255.f, bg[1] / 255.f, bg[2] / 255.f, 1.f);
    glClearDepth(1.0);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LEQUAL);
    glDepthMask(GL_TRUE);
    glDisable(GL_BLEND);
    glDisable(GL_CULL_FACE);
    glShadeModel(GL_SMOOTH);
    if (lighting) {
      glEnable(GL_LIGHTING);
      glEnable(GL_LIGHT0);
      glEnable(GL_NORMALIZE);
      glLightModeli(GL_LIGHT_MODEL_TWO_SIDE, GL_TRUE);
      const GLfloat amb[4] = {0.36f, 0.36f, 0.36f, 1.f};
      glLightModelfv(GL_LIGHT_MODEL_AMBIENT, amb);
      glPushMatrix();
      glLoadIdentity();  // the light in eye space: from the upper left, in front
      const GLfloat dir[4] = {-0.35f, 0.55f, 0.76f, 0.f};
      const GLfloat dif[4] = {0.68f, 0.68f, 0.68f, 1.f};
      const GLfloat zero[4] = {0, 0, 0, 1};
      glLightfv(GL_LIGHT0, GL_POSITION, dir);
      glLightfv(GL_LIGHT0, GL_DIFFUSE, dif);
      glLightfv(GL_LIGHT0, GL_SPECULAR, zero);
      glLightfv(GL_LIGHT0, GL_AMBIENT, zero);
      glPopMatrix();
      glEnable(GL_COLOR_MATERIAL);
      glColorMaterial(GL_FRONT_AND_BACK, GL_AMBIENT_AND_DIFFUSE);
      glMaterialfv(GL_FRONT_AND_BACK, GL_SPECULAR, zero);
    } else {
      glDisable(GL_LIGHTING);
    }
  }

  void draw(const TriBatch& b) {
    if (b.count() == 0) return;
    glEnableClientState(GL_VERTEX_ARRAY);
    glEnableClientState(GL_NORMAL_ARRAY);
    glEnableClientState(GL_COLOR_ARRAY);
    glVertexPointer(3, GL_FLOAT, 0, b.pos.data());
    glNormalPointer(GL_FLOAT, 0, b.nrm.data());
    glColorPointer(4, GL_UNSIGNED_BYTE, 0, b.col.data());
    glDrawArrays(GL_TRIANGLES, 0, b.count());
    glDisableClientState(GL_COLOR_ARRAY);
    glDisableClientState(GL_NORMAL_ARRAY);
    glDisableClientState(GL_VERTEX_ARRAY);
  }
  void draw(const LineBatch& l, float width) {
    if (l.pos.empty()) return;
    glDisable(GL_LIGHTING);
    glLineWidth(width);
    glColor4fv(l.rgba);
    glEnableClientState(GL_VERTEX_ARRAY);
    glVertexPointer(3, GL_FLOAT, 0, l.pos.data());
    glDrawArrays(GL_LINES, 0, static_cast<int>(l.pos.size() / 3));
    glDisableClientState(GL_VERTEX_ARRAY);
    glEnable(GL_LIGHTING);
  }

  // Opaque batches, then translucent ones far to near (no depth writes, back faces culled),
  // then lines; read back into an Image of opt.width x opt.height.
  Image draw_scene(const Camera& cam, const Eigen::Vector3d& origin, const Bounds& b, const std::vector<TriBatch*>& opaque,
                   std::vector<TriBatch*> translucent, const std::vector<LineBatch*>& lines) {
    const int ss = opt.supersample;
    const int vw = opt.width * ss, vh = opt.height * ss;
    setup_state(true);
    load_camera(cam, origin, b, vw, vh);
    glEnable(GL_POLYGON_OFFSET_FILL);
    glPolygonOffset(1.f, 1.f);
    for (TriBatch* t : opaque) draw(*t);
    if (!translucent.empty()) {
      for (TriBatch* t : translucent) t->sort_key = (t->centre - last_eye).norm();
      std::sort(translucent.begin(), translucent.end(),
                [](const TriBatch* x, const TriBatch* y) { return x->sort_key > y->sort_key; });
      glEnable(GL_BLEND);
      glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
      glDepthMask(GL_FALSE);
      glEnable(GL_CULL_FACE);
      glCullFace(GL_BACK);
      glFrontFace(GL_CCW);
      for (TriBatch* t : translucent) draw(*t);
      glDisable(GL_CULL_FACE);
    }
    glDisable(GL_POLYGON_OFFSET_FILL);
    glEnable(GL_BLEND);
    glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
    glEnable(GL_LINE_SMOOTH);
    for (LineBatch* l : lines) draw(*l, 1.2f * ss);
    glDisable(GL_LINE_SMOOTH);
    glDepthMask(GL_TRUE);
    glFinish();
    // The framebuffer may be wider than the viewport: copy the viewport's rows.
    std::vector<std::uint8_t> px(static_cast<std::size_t>(vw) * vh * 4);
    for (int y = 0; y < vh; ++y)
      std::copy_n(buffer.begin() + static_cast<std::ptrdiff_t>(y) * buf_w * 4, static_cast<std::size_t>(vw) * 4,
                  px.begin() + static_cast<std::ptrdiff_t>(y) * vw * 4);
    return render_detail::from_gl(px, opt.width, opt.height, ss);
  }

  double font() const { return render_detail::font_scale_for(opt.width, opt.font_scale); }

  // ---- scenes ----

  Image clusters(const Mesh& mesh, const std::vector<std::array<std::uint8_t, 3>>& rgb, const Camera* fixed,
                 const std::string& caption, const std::string& message, int min_lines) {
    const auto t0 = Clock::now();
    begin();
    const Bounds b = bounds_of(mesh.vertices);
    TriBatch obj = mesh_batch(mesh, rgb.empty() ? nullptr : &rgb, b.centre);
    const Camera cam = fixed ? *fixed : three_quarter_camera(mesh.vertices, opt.width, opt.height);
    Image view = draw_scene(cam, b.centre, b, {&obj}, {}, {});
    if (!message.empty())
      render_detail::draw_centered_text(view, message, 0.5 * view.width, 0.5 * view.height, 1.35 * font(), kMessageRed);
    std::vector<std::string> lines;
    if (!caption.empty()) lines.push_back(caption);
    Image out = render_detail::add_caption(view, lines, font(), opt.background, min_lines);
    stats.camera = cam;
    stats.inset_x = opt.width;
    stats.render_ms = ms_since(t0) - stats.context_ms;
    return out;
  }

  int inset_column(int* iw, int* ih, const GripperModel& g) const {
    if (!opt.pressure_insets) return 0;
    *ih = std::max(12, static_cast<int>(std::lround(0.27 * opt.height)));
    *iw = std::max(8, static_cast<int>(std::lround(*ih * g.pad.width_m / g.pad.length_m)));
    const int widest = static_cast<int>(0.14 * opt.width);
    if (*iw > widest) {
      *ih = static_cast<int>(std::lround(*ih * double(widest) / *iw));
      *iw = widest;
    }
    const int margin = std::max(4, opt.width / 50);
    return *iw + 2 * margin + 8;
  }

  // The view for a candidate: direction perpendicular to the closing axis y_G,
  // d(theta) = cos(theta) x_G + sin(theta) z_G, the theta (24 steps of 15 deg) where the
  // fewest pad sample points are hidden by the object (an exact orthographic ray cast against
  // the mesh: hidden_by_mesh) or behind the palm (half), with a penalty when the palm covers
  // the grasp point and a mild preference for looking down 20 deg. Screen up: O's z, or
  // (looking straight down) so that the palm is at the top.
  Camera choose_view(const Mesh& mesh, const GripperParts& gp, const GripperModel& g,
                     const std::vector<Eigen::Vector3d>& frame_pts, int x1, double* hidden_out, int* tested) const {
    const Eigen::Matrix3d R = gp.X_OG.linear();
    const Eigen::Vector3d xg = R.col(0), zg = R.col(2);  // d _|_ the closing axis R.col(1)
    const std::vector<Eigen::Vector3d> samples_G = pad_samples_G(g, gp.opening);
    std::vector<Eigen::Vector3d> samples_O;
    for (const auto& p : samples_G) samples_O.push_back(gp.X_OG * p);
    const GripperBox& palm = gp.boxes[0];
    const Eigen::Vector3d plo = palm.X_GB.translation() - 0.5 * palm.size, phi = palm.X_GB.translation() + 0.5 * palm.size;
    constexpr int kSteps = 24;
    double best_score = -INFINITY, best_hidden = 1;
    Camera best;
    std::vector<char> hidden;
    for (int step = 0; step < kSteps; ++step) {
      const double theta = 2 * kPi * step / kSteps;
      const Eigen::Vector3d d = (std::cos(theta) * xg + std::sin(theta) * zg).normalized();
      const Camera cam = frame_points(frame_pts, d, screen_up(d, -zg), opt.width, opt.height, 0, x1);
      hidden_by_mesh(mesh, samples_O, cam.right(), cam.up, d, 5e-4, &hidden);
      const Eigen::Vector3d d_G = R.transpose() * d;
      double vis = 0;
      int n_hidden = 0;
      for (std::size_t i = 0; i < samples_O.size(); ++i) {
        if (hidden[i]) ++n_hidden;
        else vis += ray_hits_box(samples_G[i], d_G, plo, phi) ? 0.5 : 1.0;
      }
      vis /= static_cast<double>(samples_O.size());
      if (ray_hits_box(Eigen::Vector3d::Zero(), d_G, plo, phi)) vis -= 0.3;  // the palm covers the grasp point
      const double score = vis - 0.004 * std::abs(cam.elevation_deg() - 20.0);
      if (score > best_score + 1e-9) {
        best_score = score;
        best = cam;
        best_hidden = n_hidden / static_cast<double>(samples_O.size());
      }
    }
    if (hidden_out) *hidden_out = best_hidden;
    if (tested) *tested = kSteps;
    return best;
  }

  struct CandidateScene {
    GripperParts gp;
    Bounds bounds;
    std::vector<Eigen::Vector3d> frame_pts;
    TriBatch object;
    int x1 = 0, iw = 0, ih = 0, column = 0;
  };
  CandidateScene candidate_scene(const Mesh& mesh, const PlanCandidate& c, const GripperModel& g) {
    check_mesh(mesh, "render_candidate");
    CandidateScene s;
    s.gp = gripper_parts(c, g);
    s.frame_pts = mesh.vertices;
    for (const auto& p : framing_corners_O(s.gp, g)) s.frame_pts.push_back(p);
    // The depth range holds the whole gripper (the unclipped palm too).
    std::vector<Eigen::Vector3d> all = mesh.vertices;
    for (const GripperBox& b : s.gp.boxes)
      for (int k = 0; k < 8; ++k) {
        const Eigen::Vector3d sg((k & 1) ? 1 : -1, (k & 2) ? 1 : -1, (k & 4) ? 1 : -1);
        all.push_back(s.gp.X_OG * (b.X_GB * Eigen::Vector3d(0.5 * b.size.cwiseProduct(sg))));
      }
    s.bounds = bounds_of(all);
    s.object = mesh_batch(mesh, nullptr, s.bounds.centre);
    s.column = inset_column(&s.iw, &s.ih, g);
    s.x1 = opt.width - s.column;
    return s;
  }

  Image candidate(const Mesh& mesh, const PlanCandidate& c, const GripperModel& g, const std::string& caption,
                  int min_lines) {
    const auto t0 = Clock::now();
    CandidateScene s = candidate_scene(mesh, c, g);
    begin();
    double hidden = 0;
    int tested = 0;
    const Camera cam = choose_view(mesh, s.gp, g, s.frame_pts, s.x1, &hidden, &tested);
    // The gripper.
    TriBatch pads;
    std::vector<TriBatch> boxes;
    LineBatch outline;
    std::copy(std::begin(kOutline), std::end(kOutline), outline.rgba);
    const Eigen::Matrix3d R = s.gp.X_OG.linear();
    for (const GripperBox& bx : s.gp.boxes) {
      const Eigen::Vector3d centre = s.gp.X_OG * bx.X_GB.translation();
      std::uint8_t col[4];
      if (bx.part == "pad0" || bx.part == "pad1") {
        rgba8(kPadRgb[bx.part == "pad1"], 1.f, col);
        box_geometry(centre, R, 0.5 * bx.size, col, pads, &outline, s.bounds.centre);
      } else {
        const float* c4 = bx.part == "palm" ? kPalmRgba : kFingerRgba;
        rgba8(c4, c4[3], col);
        TriBatch t;
        t.translucent = true;
        t.centre = centre;
        box_geometry(centre, R, 0.5 * bx.size, col, t, &outline, s.bounds.centre);
        boxes.push_back(std::move(t));
      }
    }
    std::vector<TriBatch*> translucent;
    for (auto& t : boxes) translucent.push_back(&t);
    Image view = draw_scene(cam, s.bounds.centre, s.bounds, {&s.object, &pads}, translucent, {&outline});
    // Pressure centres on top.
    const double r_dot = std::max(2.0, opt.width / 140.0);
    for (const PadResult& p : c.pads)
      if (p.point.allFinite() && p.area > 0) {
        const Eigen::Vector2d q = cam.project(p.point);
        render_detail::draw_dot(view, q.x(), q.y(), r_dot, kCentreDot);
      }
    if (s.column > 0) {
      double p_max = 0;
      for (const PadResult& p : c.pads)
        for (double v : p.contact.grid.pressure) p_max = std::max(p_max, v);
      std::vector<render_detail::PadInset> insets;
      for (int i = 0; i < 2; ++i)
        insets.push_back({&c.pads[i].contact.grid, to_rgb(kPadRgb[i]), "pad " + std::to_string(i)});
      render_detail::draw_pressure_insets(view, s.x1, s.column, s.iw, s.ih, insets, p_max, font(), opt.background);
    }
    std::vector<std::string> lines;
    if (!caption.empty()) lines.push_back(caption);
    lines.push_back(candidate_caption(c));
    Image out = render_detail::add_caption(view, lines, font(), opt.background, min_lines);
    stats.camera = cam;
    stats.inset_x = s.x1;
    stats.hidden_fraction = hidden;
    stats.views_tested = tested;
    stats.render_ms = ms_since(t0) - stats.context_ms;
    return out;
  }
};

Renderer::Renderer(const RenderOptions& options) : impl_(std::make_unique<Impl>()) {
  auto bad = [](const std::string& m) { throw RenderError("RenderOptions: " + m); };
  if (options.width < 8 || options.width > kMaxSize || options.height < 8 || options.height > kMaxSize)
    bad("width and height must be 8 ..= " + std::to_string(kMaxSize) + " pixels, got " + std::to_string(options.width) +
        "x" + std::to_string(options.height));
  if (options.supersample < 1 || options.supersample > 4)
    bad("supersample must be 1 ..= 4, got " + std::to_string(options.supersample));
  if (!(options.font_scale >= 0) || !std::isfinite(options.font_scale))
    bad("font_scale must be >= 0 (0 = automatic), got " + fmt(options.font_scale, 3));
  impl_->opt = options;
}
Renderer::~Renderer() = default;
Renderer::Renderer(Renderer&&) noexcept = default;
Renderer& Renderer::operator=(Renderer&&) noexcept = default;

const RenderOptions& Renderer::options() const { return impl_->opt; }
void Renderer::ensure_context() {
  impl_->create();
  impl_->make_current(impl_->opt.width * impl_->opt.supersample, impl_->opt.height * impl_->opt.supersample);
}
std::string Renderer::gl_renderer() const { return impl_->renderer; }
std::string Renderer::gl_version() const { return impl_->version; }
const RenderStats& Renderer::last_stats() const { return impl_->stats; }

Image Renderer::render_clusters(const Mesh& mesh, const std::vector<int>& face_cluster, const std::string& caption) {
  check_mesh(mesh, "render_clusters");
  if (face_cluster.size() != mesh.num_faces())
    throw RenderError("render_clusters: face_cluster has " + std::to_string(face_cluster.size()) +
                      " labels, the mesh has " + std::to_string(mesh.num_faces()) + " faces");
  std::vector<std::array<std::uint8_t, 3>> rgb(face_cluster.size());
  for (std::size_t f = 0; f < rgb.size(); ++f) rgb[f] = cluster_color(face_cluster[f]);
  return impl_->clusters(mesh, rgb, nullptr, caption, "", 0);
}

Image Renderer::render_mesh(const Mesh& mesh, const std::vector<std::array<std::uint8_t, 3>>& face_rgb,
                            const Camera& camera, const std::string& caption) {
  check_mesh(mesh, "render_mesh");
  if (face_rgb.size() != mesh.num_faces())
    throw RenderError("render_mesh: face_rgb has " + std::to_string(face_rgb.size()) + " colours, the mesh has " +
                      std::to_string(mesh.num_faces()) + " faces");
  if (!(camera.half_width > 0) || !(camera.half_height > 0) || !camera.direction.allFinite() ||
      !camera.up.allFinite() || !camera.target.allFinite() || std::abs(camera.direction.norm() - 1) > 1e-6 ||
      std::abs(camera.up.norm() - 1) > 1e-6 || std::abs(camera.up.dot(camera.direction)) > 1e-6)
    throw RenderError("render_mesh: the camera needs unit, perpendicular direction and up and positive half extents");
  Camera cam = camera;
  cam.width = impl_->opt.width;
  cam.height = impl_->opt.height;
  return impl_->clusters(mesh, face_rgb, &cam, caption, "", 0);
}

Image Renderer::render_candidate(const Mesh& mesh, const PlanCandidate& candidate, const GripperModel& gripper,
                                 const std::string& caption) {
  return impl_->candidate(mesh, candidate, gripper, caption, 0);
}

Image Renderer::render_message(const Mesh& mesh, const std::string& message, const std::string& caption) {
  check_mesh(mesh, "render_message");
  return impl_->clusters(mesh, {}, nullptr, caption, message, 0);
}

Camera Renderer::choose_candidate_view(const Mesh& mesh, const PlanCandidate& candidate, const GripperModel& gripper) {
  Impl::CandidateScene s = impl_->candidate_scene(mesh, candidate, gripper);
  impl_->stats = RenderStats{};  // no drawing: no GL context needed
  double hidden = 0;
  int tested = 0;
  const Camera cam = impl_->choose_view(mesh, s.gp, gripper, s.frame_pts, s.x1, &hidden, &tested);
  impl_->stats.camera = cam;
  impl_->stats.hidden_fraction = hidden;
  impl_->stats.views_tested = tested;
  return cam;
}

Image Renderer::contact_sheet(const Mesh& mesh, const std::vector<int>& face_cluster, const PlanResult& plan,
                              const GripperModel& gripper, const std::string& name, const std::string& cluster_note) {
  const auto t0 = Clock::now();
  check_mesh(mesh, "contact_sheet");
  if (face_cluster.size() != mesh.num_faces())
    throw RenderError("contact_sheet: face_cluster has " + std::to_string(face_cluster.size()) +
                      " labels, the mesh has " + std::to_string(mesh.num_faces()) + " faces");
  const std::string prefix = name.empty() ? "" : name + ": ";
  std::vector<int> labels(face_cluster);
  std::sort(labels.begin(), labels.end());
  labels.erase(std::unique(labels.begin(), labels.end()), labels.end());
  const int nclusters = static_cast<int>(std::count_if(labels.begin(), labels.end(), [](int k) { return k >= 0; }));
  // Captions first, so that every panel gets the same strip height.
  struct Panel {
    const PlanCandidate* c;
    std::string title;
    std::string missing;
    std::string why;  // the second caption line when there is no valid grasp
  };
  const PlanCandidate* cv = best_convex(plan);
  const PlanCandidate* cc = best_constriction(plan);
  auto why = [&](std::initializer_list<GraspSurface> types, const char* kinds) {
    int gen = 0;
    for (GraspSurface t : types) gen += plan.generated_by_type[static_cast<int>(t)];
    return gen == 0 ? std::string("no ") + kinds + " candidate generated"
                    : std::to_string(gen) + " " + kinds + " candidates generated, none valid";
  };
  const std::string cl_title = prefix + "clusters (" + std::to_string(nclusters) + ")" +
                               (cluster_note.empty() ? "" : ", " + cluster_note);
  using GS = GraspSurface;
  Panel panels[2] = {{cv, prefix + "best convex grasp", "no valid convex grasp",
                      why({GS::kEllipsoid, GS::kCylinder, GS::kPlanar}, "ellipsoid/cylinder/planar")},
                     {cc, prefix + "best constriction grasp", "no valid constriction grasp",
                      why({GS::kHyperboloid, GS::kConstriction, GS::kProfile}, "hyperboloid/constriction/profile")}};
  const double fs = impl_->font();
  const int w = impl_->opt.width;
  int lines = render_detail::caption_line_count({cl_title}, w, fs);
  for (const Panel& p : panels) {
    std::vector<std::string> l = {p.title};
    l.push_back(p.c ? candidate_caption(*p.c) : p.why);
    lines = std::max(lines, render_detail::caption_line_count(l, w, fs));
  }
  std::vector<Image> images;
  std::vector<std::array<std::uint8_t, 3>> rgb(face_cluster.size());
  for (std::size_t f = 0; f < rgb.size(); ++f) rgb[f] = cluster_color(face_cluster[f]);
  images.push_back(impl_->clusters(mesh, rgb, nullptr, cl_title, "", lines));
  const double context_ms = impl_->stats.context_ms;  // only the first panel can create it
  for (const Panel& p : panels) {
    if (p.c) {
      images.push_back(impl_->candidate(mesh, *p.c, gripper, p.title, lines));
    } else {
      // The message panel: the object grey, the message, and why in the caption.
      const Image v = impl_->clusters(mesh, {}, nullptr, "", p.missing, 0);  // no caption yet
      images.push_back(render_detail::add_caption(v, {p.title, p.why}, fs, impl_->opt.background, lines));
    }
  }
  Image sheet = render_detail::hstack_images(images, impl_->opt.background, 2, {200, 200, 200});
  impl_->stats.context_ms = context_ms;
  impl_->stats.render_ms = ms_since(t0) - context_ms;
  return sheet;
}

}  // namespace quadgrasp
