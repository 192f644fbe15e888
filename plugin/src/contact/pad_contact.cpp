// Stage 7a: the pad's pressure from a height field sampled on a grid over the pad.
//
// Gaps g are sampled at the (n+1)^2 grid nodes (rays along n from the pad plane). First touch
// g_min is the smallest node gap, refined by a quadratic fit through the 3x3 nodes around it
// (so a minimum between nodes is not missed by O(h^2)). The signed penetration
// delta = d - (g - g_min) is interpolated linearly on four triangles per cell (corners and
// the cell centre, whose value is the corners' mean), and s = k max(delta, 0) is integrated
// exactly for that piecewise-linear field: area, force, first moments and int s^2 are exact
// per (clipped) triangle, so the contact boundary is resolved to O(h^2), not O(h). The moment
// int r s uses each cell's own pressure centroid (exact for r linear over the cell).
// Contact regions are the components of the positive nodes connected through the
// triangulation (4-neighbours, and diagonal corners when the cell centre is positive): exactly
// the components of the interpolated contact.
#include "contact/contact.hpp"
#include "contact/validate.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace quadgrasp {

using contact_detail::require_finite;
using contact_detail::require_unit;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void validate_frame(const PadFrame& f) {
  require_finite("PadFrame.origin", f.origin);
  require_unit("PadFrame.n", f.n);
  require_unit("PadFrame.u", f.u);
  require_unit("PadFrame.v", f.v);
  const double un = f.u.dot(f.n), vn = f.v.dot(f.n), uv = f.u.dot(f.v);
  if (!(std::abs(un) <= 1e-6 && std::abs(vn) <= 1e-6 && std::abs(uv) <= 1e-6))
    throw std::invalid_argument(
        "PadFrame.u, v, n must be orthogonal, got u.n = " + contact_detail::fmt(un) +
        ", v.n = " + contact_detail::fmt(vn) + ", u.v = " + contact_detail::fmt(uv));
}

void validate_all(const PadFrame& frame, const PadSpec& pad, const ContactOptions& options) {
  contact_detail::validate_pad_and_options(pad, options);
  validate_frame(frame);
}

void validate_quadric(const std::string& name, const Quadric& q) {
  if (!q.A.allFinite() || !q.b.allFinite() || !std::isfinite(q.c))
    throw std::invalid_argument(name + " has non-finite coefficients");
}

struct GridGeom {
  int n;
  double w, l, hx, hy;
  GridGeom(const PadSpec& pad, int cells)
      : n(cells), w(pad.width), l(pad.length), hx(pad.width / cells), hy(pad.length / cells) {}
  double x(int i) const { return -w / 2 + i * hx; }
  double y(int j) const { return -l / 2 + j * hy; }
  int nodes() const { return (n + 1) * (n + 1); }
  int id(int i, int j) const { return j * (n + 1) + i; }
};

// Stable roots of A t^2 + B t + C = 0 (A = 0: the linear case). Returns how many.
int quadratic_roots(double A, double B, double C, double t[2]) {
  if (A == 0.0) {
    if (B == 0.0) return 0;
    t[0] = -C / B;
    return 1;
  }
  const double disc = B * B - 4.0 * A * C;
  if (disc < 0.0) return 0;
  const double q = -0.5 * (B + std::copysign(std::sqrt(disc), B));
  if (q == 0.0) {  // B = 0 and C = 0: double root at 0
    t[0] = 0.0;
    return 1;
  }
  t[0] = q / A;
  t[1] = C / q;
  return 2;
}

// f(o0 + x u + y v + t n) as a polynomial in t with coefficients polynomial in (x, y).
struct QuadricOnPad {
  double qa, qb0, qbx, qby, c0, cx, cy, cxx, cxy, cyy;
  QuadricOnPad(const Quadric& q, const Eigen::Vector3d& o0, const PadFrame& f) {
    const Eigen::Vector3d An = q.A * f.n, Au = q.A * f.u, Av = q.A * f.v;
    const Eigen::Vector3d grad0 = q.gradient(o0);
    qa = f.n.dot(An);
    qb0 = grad0.dot(f.n);
    qbx = 2.0 * f.u.dot(An);
    qby = 2.0 * f.v.dot(An);
    c0 = q.value(o0);
    cx = grad0.dot(f.u);
    cy = grad0.dot(f.v);
    cxx = f.u.dot(Au);
    cxy = 2.0 * f.u.dot(Av);
    cyy = f.v.dot(Av);
  }
  int roots(double x, double y, double t[2]) const {
    const double B = qb0 + qbx * x + qby * y;
    const double C = c0 + cx * x + cy * y + cxx * x * x + cxy * x * y + cyy * y * y;
    return quadratic_roots(qa, B, C, t);
  }
};

struct Acc {
  double area = 0, force = 0, fx = 0, fy = 0, fss = 0;
};

// Exact integrals of a linear s >= 0 over a triangle (x, y relative to the cell centre).
inline void add_triangle(Acc& a, const double x[3], const double y[3], const double s[3]) {
  const double area =
      0.5 * std::abs((x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0]));
  const double S = s[0] + s[1] + s[2];
  a.area += area;
  a.force += area * S / 3.0;
  a.fx += area / 12.0 * (s[0] * x[0] + s[1] * x[1] + s[2] * x[2] + S * (x[0] + x[1] + x[2]));
  a.fy += area / 12.0 * (s[0] * y[0] + s[1] * y[1] + s[2] * y[2] + S * (y[0] + y[1] + y[2]));
  a.fss += area / 12.0 * (s[0] * s[0] + s[1] * s[1] + s[2] * s[2] + S * S);
}

// The positive part of a linear signed field over a triangle.
inline void add_clipped(Acc& a, const double x[3], const double y[3], const double s[3]) {
  int pos[3], neg[3], np = 0, nn = 0;
  for (int i = 0; i < 3; ++i) (s[i] > 0.0 ? pos[np++] : neg[nn++]) = i;
  if (np == 0) return;
  if (np == 3) {
    add_triangle(a, x, y, s);
    return;
  }
  auto cut = [&](int i, int j, double& cx, double& cy) {  // zero crossing on edge i-j
    const double t = s[i] / (s[i] - s[j]);
    cx = x[i] + t * (x[j] - x[i]);
    cy = y[i] + t * (y[j] - y[i]);
  };
  if (np == 1) {
    const int p = pos[0];
    double tx[3], ty[3], ts[3] = {s[p], 0.0, 0.0};
    tx[0] = x[p];
    ty[0] = y[p];
    cut(p, neg[0], tx[1], ty[1]);
    cut(p, neg[1], tx[2], ty[2]);
    add_triangle(a, tx, ty, ts);
    return;
  }
  // Two positive (p, q), one not (m): the quad p, q, cut(q, m), cut(p, m).
  const int p = pos[0], q = pos[1], m = neg[0];
  double qmx, qmy, pmx, pmy;
  cut(q, m, qmx, qmy);
  cut(p, m, pmx, pmy);
  {
    const double tx[3] = {x[p], x[q], qmx}, ty[3] = {y[p], y[q], qmy}, ts[3] = {s[p], s[q], 0.0};
    add_triangle(a, tx, ty, ts);
  }
  {
    const double tx[3] = {x[p], qmx, pmx}, ty[3] = {y[p], qmy, pmy}, ts[3] = {s[p], 0.0, 0.0};
    add_triangle(a, tx, ty, ts);
  }
}

int find_root(std::vector<int>& parent, int k) {
  while (parent[k] != k) {
    parent[k] = parent[parent[k]];
    k = parent[k];
  }
  return k;
}

void unite(std::vector<int>& parent, int a, int b) {
  a = find_root(parent, a);
  b = find_root(parent, b);
  if (a != b) parent[std::max(a, b)] = std::min(a, b);
}

// The smallest node gap, refined by a quadratic through the 3x3 nodes around it. A neighbour
// more than `jump` above the minimum (a miss, a far-side hit, a crease) is not smooth data:
// no refinement along that axis.
double refined_min_gap(const std::vector<double>& g, const GridGeom& G, int kmin, double jump) {
  const int i = kmin % (G.n + 1), j = kmin / (G.n + 1);
  const double g0 = g[kmin];
  auto at = [&](int a, int b) { return g[G.id(a, b)]; };
  auto smooth = [&](double x) { return std::isfinite(x) && x - g0 <= jump; };
  const bool in_x = i > 0 && i < G.n && smooth(at(i - 1, j)) && smooth(at(i + 1, j));
  const bool in_y = j > 0 && j < G.n && smooth(at(i, j - 1)) && smooth(at(i, j + 1));
  double gx = 0, hxx = 0, gy = 0, hyy = 0;
  if (in_x) {
    gx = (at(i + 1, j) - at(i - 1, j)) / (2 * G.hx);
    hxx = (at(i + 1, j) - 2 * g0 + at(i - 1, j)) / (G.hx * G.hx);
  }
  if (in_y) {
    gy = (at(i, j + 1) - at(i, j - 1)) / (2 * G.hy);
    hyy = (at(i, j + 1) - 2 * g0 + at(i, j - 1)) / (G.hy * G.hy);
  }
  if (in_x && in_y) {
    const double c1 = at(i + 1, j + 1), c2 = at(i + 1, j - 1), c3 = at(i - 1, j + 1),
                 c4 = at(i - 1, j - 1);
    if (smooth(c1) && smooth(c2) && smooth(c3) && smooth(c4)) {
      const double hxy = (c1 - c2 - c3 + c4) / (4 * G.hx * G.hy);
      const double det = hxx * hyy - hxy * hxy;
      if (hxx > 0 && det > 0) {
        const double dx = -(hyy * gx - hxy * gy) / det;
        const double dy = -(-hxy * gx + hxx * gy) / det;
        if (std::abs(dx) <= G.hx && std::abs(dy) <= G.hy)
          return g0 - std::max(0.0, -0.5 * (gx * dx + gy * dy));
      }
    }
  }
  double drop = 0.0;
  if (in_x && hxx > 0) drop += gx * gx / (2 * hxx);
  if (in_y && hyy > 0) drop += gy * gy / (2 * hyy);
  return g0 - drop;
}

PadContact integrate_gaps(const std::vector<double>& gaps, const PadFrame& frame,
                          const PadSpec& pad, const ContactOptions& options) {
  const GridGeom G(pad, options.grid);
  const int n = G.n, n1 = n + 1;
  const double d = options.depth, k = options.stiffness;

  PadContact out;
  out.normal_O = frame.n;
  out.grid.nx = out.grid.ny = n;
  out.grid.width = pad.width;
  out.grid.length = pad.length;
  out.grid.pressure.assign(G.nodes(), 0.0);

  int kmin = -1;
  for (int q = 0; q < G.nodes(); ++q) {
    if (!std::isfinite(gaps[q])) {
      ++out.misses;
      continue;
    }
    if (kmin < 0 || gaps[q] < gaps[kmin]) kmin = q;
  }
  if (kmin < 0) return out;
  const double g_min = refined_min_gap(gaps, G, kmin, d);
  out.gap_min = g_min;

  // Signed pressure at the nodes (a miss counts as delta = -d: the contact ends between).
  // Scratch reused across calls (one thread_local lookup, then plain references).
  struct Workspace {
    std::vector<double> sigma, region_area, cell_f, cell_x, cell_y, by_root;
    std::vector<int> parent;
  };
  thread_local Workspace tls;
  Workspace& ws = tls;
  std::vector<double>& sigma = ws.sigma;
  std::vector<int>& parent = ws.parent;
  std::vector<double>& region_area = ws.region_area;
  std::vector<double>& cell_f = ws.cell_f;
  std::vector<double>& cell_x = ws.cell_x;
  std::vector<double>& cell_y = ws.cell_y;
  sigma.resize(G.nodes());
  parent.resize(G.nodes());
  region_area.assign(G.nodes(), 0.0);
  cell_f.clear();
  cell_x.clear();
  cell_y.clear();
  int ilo = n, ihi = 0, jlo = n, jhi = 0;  // bounding box of the positive nodes
  for (int q = 0; q < G.nodes(); ++q) {
    sigma[q] = std::isfinite(gaps[q]) ? k * (d - (gaps[q] - g_min)) : -k * d;
    out.grid.pressure[q] = std::max(0.0, sigma[q]);
    parent[q] = q;
    if (sigma[q] > 0) {
      const int i = q % n1, j = q / n1;
      ilo = std::min(ilo, i);
      ihi = std::max(ihi, i);
      jlo = std::min(jlo, j);
      jhi = std::max(jhi, j);
    }
  }
  if (ilo > ihi) return out;
  // Only cells touching a positive node can carry pressure.
  const int ci0 = std::max(0, ilo - 1), ci1 = std::min(n - 1, ihi);
  const int cj0 = std::max(0, jlo - 1), cj1 = std::min(n - 1, jhi);
  for (int j = jlo; j <= jhi; ++j)
    for (int i = ilo; i <= ihi; ++i) {
      const int q = G.id(i, j);
      if (sigma[q] <= 0) continue;
      if (i < n && sigma[q + 1] > 0) unite(parent, q, q + 1);
      if (j < n && sigma[q + n1] > 0) unite(parent, q, q + n1);
    }

  Acc total;
  const double X = G.hx / 2, Y = G.hy / 2, cell_area = G.hx * G.hy;
  // Corners in the order 00, 10, 11, 01 (counter-clockwise), relative to the cell centre.
  const double cxr[4] = {-X, X, X, -X}, cyr[4] = {-Y, -Y, Y, Y};
  for (int j = cj0; j <= cj1; ++j)
    for (int i = ci0; i <= ci1; ++i) {
      const int id[4] = {G.id(i, j), G.id(i + 1, j), G.id(i + 1, j + 1), G.id(i, j + 1)};
      const double s[4] = {sigma[id[0]], sigma[id[1]], sigma[id[2]], sigma[id[3]]};
      const double smax = std::max(std::max(s[0], s[1]), std::max(s[2], s[3]));
      if (smax <= 0) continue;
      const double sc = 0.25 * (s[0] + s[1] + s[2] + s[3]);
      Acc cell;
      if (std::min(std::min(s[0], s[1]), std::min(s[2], s[3])) > 0) {
        // Whole cell in contact: the four-triangle integrals in closed form.
        const double sum = s[0] + s[1] + s[2] + s[3];
        cell.area = cell_area;
        cell.force = cell_area * sum / 4;
        cell.fx = X * X * Y / 3 * (s[1] + s[2] - s[0] - s[3]);
        cell.fy = X * Y * Y / 3 * (s[2] + s[3] - s[0] - s[1]);
        double sq = 4 * sc * sc, tri = 0;
        for (int c = 0; c < 4; ++c) {
          sq += 2 * s[c] * s[c];
          const double t = s[c] + s[(c + 1) % 4] + sc;
          tri += t * t;
        }
        cell.fss = cell_area / 48 * (sq + tri);
        region_area[find_root(parent, id[0])] += cell.area;
      } else {
        int any_pos = -1;
        for (int c = 0; c < 4; ++c)
          if (s[c] > 0) any_pos = id[c];
        if (sc > 0)
          for (int c = 0; c < 4; ++c)
            if (s[c] > 0) unite(parent, id[c], any_pos);
        for (int c = 0; c < 4; ++c) {
          const int c2 = (c + 1) % 4;
          const double tx[3] = {cxr[c], cxr[c2], 0.0}, ty[3] = {cyr[c], cyr[c2], 0.0};
          const double ts[3] = {s[c], s[c2], sc};
          const double before = cell.area;
          add_clipped(cell, tx, ty, ts);
          const double added = cell.area - before;
          if (added > 0) {
            const int owner = s[c] > 0 ? id[c] : (s[c2] > 0 ? id[c2] : any_pos);
            region_area[find_root(parent, owner)] += added;
          }
        }
      }
      if (cell.force <= 0) continue;
      const double xc = G.x(i) + X, yc = G.y(j) + Y;
      total.area += cell.area;
      total.force += cell.force;
      total.fx += cell.fx + xc * cell.force;
      total.fy += cell.fy + yc * cell.force;
      total.fss += cell.fss;
      cell_f.push_back(cell.force);
      cell_x.push_back(xc + cell.fx / cell.force);
      cell_y.push_back(yc + cell.fy / cell.force);
    }
  if (!(total.force > 0)) return out;

  out.status = ContactStatus::kOk;
  out.area = total.area;
  out.force = total.force;
  out.centroid_P = Eigen::Vector2d(total.fx / total.force, total.fy / total.force);
  double moment = 0.0;
  const double cx = out.centroid_P.x(), cy = out.centroid_P.y();
  for (std::size_t c = 0; c < cell_f.size(); ++c) {
    const double dx = cell_x[c] - cx, dy = cell_y[c] - cy;
    moment += cell_f[c] * std::sqrt(dx * dx + dy * dy);
  }
  out.e_n = moment / total.force;
  // Pressure-weighted mean gap: g = g_min + d - s / k on the contact.
  const double z = g_min + d - total.fss / (k * total.force);
  out.centroid_O = frame.origin + out.centroid_P.x() * frame.u + out.centroid_P.y() * frame.v +
                   z * frame.n;
  // Region areas were added to the root at the time; re-collect by final roots.
  std::vector<double>& by_root = ws.by_root;
  by_root.assign(G.nodes(), 0.0);
  for (int q = 0; q < G.nodes(); ++q)
    if (region_area[q] > 0) by_root[find_root(parent, q)] += region_area[q];
  for (int q = 0; q < G.nodes(); ++q)
    if (by_root[q] > 0) out.region_areas.push_back(by_root[q]);
  std::sort(out.region_areas.begin(), out.region_areas.end(), std::greater<double>());
  out.regions = static_cast<int>(out.region_areas.size());
  return out;
}

}  // namespace

PadContact contact_from_gaps(const std::vector<double>& gaps, const PadFrame& frame,
                             const PadSpec& pad, const ContactOptions& options) {
  validate_all(frame, pad, options);
  const GridGeom G(pad, options.grid);
  if (static_cast<int>(gaps.size()) != G.nodes())
    throw std::invalid_argument("contact_from_gaps: gaps must have (grid+1)^2 = " +
                                std::to_string(G.nodes()) + " entries, got " +
                                std::to_string(gaps.size()));
  return integrate_gaps(gaps, frame, pad, options);
}

PadContact contact_from_quadric(const Quadric& quadric, const PadFrame& frame,
                                const PadSpec& pad, const ContactOptions& options) {
  validate_all(frame, pad, options);
  validate_quadric("contact_from_quadric: quadric", quadric);
  const GridGeom G(pad, options.grid);
  const Eigen::Vector3d o0 = frame.origin - options.backoff * frame.n;
  const QuadricOnPad q(quadric, o0, frame);
  thread_local std::vector<double> gaps;
  gaps.assign(G.nodes(), kNaN);
  for (int j = 0; j <= G.n; ++j)
    for (int i = 0; i <= G.n; ++i) {
      double t[2];
      const int nr = q.roots(G.x(i), G.y(j), t);
      double best = kNaN;
      for (int r = 0; r < nr; ++r)
        if (t[r] >= 0.0 && !(t[r] >= best)) best = t[r];
      gaps[G.id(i, j)] = best - options.backoff;
    }
  return integrate_gaps(gaps, frame, pad, options);
}

PadContact contact_from_constriction(const Constriction& c, const PadFrame& frame,
                                     const PadSpec& pad, const ContactOptions& options) {
  validate_all(frame, pad, options);
  validate_quadric("contact_from_constriction: first", c.first);
  validate_quadric("contact_from_constriction: second", c.second);
  require_finite("Constriction.plane_point", c.plane_point);
  require_unit("Constriction.plane_normal", c.plane_normal);
  const GridGeom G(pad, options.grid);
  const Eigen::Vector3d o0 = frame.origin - options.backoff * frame.n;
  const QuadricOnPad q1(c.first, o0, frame), q2(c.second, o0, frame);
  // Side of the cutting plane along the ray: s0 + sx x + sy y + sn t.
  const Eigen::Vector3d& m = c.plane_normal;
  const double s0 = m.dot(o0 - c.plane_point), sx = m.dot(frame.u), sy = m.dot(frame.v),
               sn = m.dot(frame.n);
  thread_local std::vector<double> gaps;
  gaps.assign(G.nodes(), kNaN);
  for (int j = 0; j <= G.n; ++j)
    for (int i = 0; i <= G.n; ++i) {
      const double x = G.x(i), y = G.y(j);
      const double side0 = s0 + sx * x + sy * y;
      double best = kNaN;
      for (int which = 0; which < 2; ++which) {
        double t[2];
        const int nr = (which == 0 ? q1 : q2).roots(x, y, t);
        for (int r = 0; r < nr; ++r) {
          if (!(t[r] >= 0.0) || t[r] >= best) continue;
          const bool first_side = side0 + sn * t[r] <= 0.0;
          if (first_side == (which == 0)) best = t[r];
        }
      }
      gaps[G.id(i, j)] = best - options.backoff;
    }
  return integrate_gaps(gaps, frame, pad, options);
}

bool QuadricPatch::contains(const Eigen::Vector3d& x) const {
  const Eigen::Vector3d c = axes.transpose() * (x - center);
  if ((c - lo).minCoeff() < 0.0 || (hi - c).minCoeff() < 0.0) return false;
  return !has_plane || plane_normal.dot(x - plane_point) <= 0.0;
}

PadContact contact_from_patches(const std::vector<QuadricPatch>& patches, const PadFrame& frame,
                                const PadSpec& pad, const ContactOptions& options) {
  validate_all(frame, pad, options);
  if (patches.empty()) throw std::invalid_argument("contact_from_patches: no patches");
  for (const QuadricPatch& p : patches) {
    validate_quadric("contact_from_patches: quadric", p.quadric);
    require_finite("QuadricPatch.center", p.center);
    if (p.has_plane) {
      require_finite("QuadricPatch.plane_point", p.plane_point);
      require_unit("QuadricPatch.plane_normal", p.plane_normal);
    }
  }
  const GridGeom G(pad, options.grid);
  const Eigen::Vector3d o0 = frame.origin - options.backoff * frame.n;
  std::vector<QuadricOnPad> qs;
  qs.reserve(patches.size());
  for (const QuadricPatch& p : patches) qs.emplace_back(p.quadric, o0, frame);
  thread_local std::vector<double> gaps;
  gaps.assign(G.nodes(), kNaN);
  for (int j = 0; j <= G.n; ++j)
    for (int i = 0; i <= G.n; ++i) {
      const double x = G.x(i), y = G.y(j);
      const Eigen::Vector3d o = o0 + x * frame.u + y * frame.v;
      double best = kNaN;
      for (std::size_t k = 0; k < qs.size(); ++k) {
        double t[2];
        const int nr = qs[k].roots(x, y, t);
        for (int r = 0; r < nr; ++r) {
          if (!(t[r] >= 0.0) || t[r] >= best) continue;
          if (patches[k].contains(o + t[r] * frame.n)) best = t[r];
        }
      }
      gaps[G.id(i, j)] = best - options.backoff;
    }
  return integrate_gaps(gaps, frame, pad, options);
}

PadContact contact_from_mesh(const Mesh& mesh, const PadFrame& frame, const PadSpec& pad,
                             const ContactOptions& options) {
  validate_all(frame, pad, options);
  const GridGeom G(pad, options.grid);
  // Vertices in pad coordinates (x along u, y along v, z along n = the gap).
  thread_local std::vector<Eigen::Vector3d> pv;
  pv.resize(mesh.vertices.size());
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3d r = mesh.vertices[i] - frame.origin;
    pv[i] = Eigen::Vector3d(r.dot(frame.u), r.dot(frame.v), r.dot(frame.n));
  }
  thread_local std::vector<double> gaps;
  gaps.assign(G.nodes(), kNaN);
  const double zmin = -options.backoff;
  const double eps = 1e-12;
  for (const Eigen::Vector3i& tri : mesh.triangles) {
    const Eigen::Vector3d& p0 = pv[tri[0]];
    const Eigen::Vector3d& p1 = pv[tri[1]];
    const Eigen::Vector3d& p2 = pv[tri[2]];
    // Pre-filter: the triangle's extent must overlap the pad's footprint column in front.
    if (std::max({p0.z(), p1.z(), p2.z()}) < zmin) continue;
    const double xlo = std::min({p0.x(), p1.x(), p2.x()}), xhi = std::max({p0.x(), p1.x(), p2.x()});
    const double ylo = std::min({p0.y(), p1.y(), p2.y()}), yhi = std::max({p0.y(), p1.y(), p2.y()});
    if (xhi < -G.w / 2 || xlo > G.w / 2 || yhi < -G.l / 2 || ylo > G.l / 2) continue;
    const int i0 = std::max(0, static_cast<int>(std::ceil((xlo + G.w / 2) / G.hx - 1e-9)));
    const int i1 = std::min(G.n, static_cast<int>(std::floor((xhi + G.w / 2) / G.hx + 1e-9)));
    const int j0 = std::max(0, static_cast<int>(std::ceil((ylo + G.l / 2) / G.hy - 1e-9)));
    const int j1 = std::min(G.n, static_cast<int>(std::floor((yhi + G.l / 2) / G.hy + 1e-9)));
    if (i0 > i1 || j0 > j1) continue;
    // Moller-Trumbore with the ray direction D = (0, 0, 1): pvec = D x e2, det = e1 . pvec.
    const Eigen::Vector3d e1 = p1 - p0, e2 = p2 - p0;
    const double det = e2.x() * e1.y() - e2.y() * e1.x();
    if (std::abs(det) <= 1e-14 * (e1.squaredNorm() + e2.squaredNorm())) continue;  // edge-on
    const double inv = 1.0 / det;
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) {
        const Eigen::Vector3d tvec(G.x(i) - p0.x(), G.y(j) - p0.y(), zmin - p0.z());
        const double bu = (tvec.y() * e2.x() - tvec.x() * e2.y()) * inv;  // tvec . pvec
        if (bu < -eps || bu > 1 + eps) continue;
        const Eigen::Vector3d qvec = tvec.cross(e1);
        const double bv = qvec.z() * inv;  // D . qvec
        if (bv < -eps || bu + bv > 1 + eps) continue;
        const double t = e2.dot(qvec) * inv;
        if (t < 0) continue;
        double& g = gaps[G.id(i, j)];
        const double gap = zmin + t;
        if (!(gap >= g)) g = gap;
      }
  }
  return integrate_gaps(gaps, frame, pad, options);
}

}  // namespace quadgrasp
