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
//
// Speed: the work per call is one ray-quadric intersection per node (a row at a time, without
// branches) and a few dozen flops per cell; nothing is allocated per node or cell (scratch
// buffers are reused per thread); the regions' union-find runs over runs of contact nodes, not
// over nodes; a passing input check builds no string (the planner's hand fit makes tens of
// thousands of small calls). Each value is computed with the same operations in the same order
// as the plain node-by-node formulation, so the results are bit for bit those of it (only the
// region areas are summed in another order).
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

void validate_quadric(const char* name, const Quadric& q) {
  if (!q.A.allFinite() || !q.b.allFinite() || !std::isfinite(q.c))
    throw std::invalid_argument(std::string(name) + " has non-finite coefficients");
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
  double B(double x, double y) const { return qb0 + qbx * x + qby * y; }
  double C(double x, double y) const {
    return c0 + cx * x + cy * y + cxx * x * x + cxy * x * y + cyy * y * y;
  }
  // The roots along all the rays of grid row j: t0[i], t1[i] for node (i, j), NaN where there
  // is none. Stable formulas: q = -(B + sign(B) sqrt(B^2 - 4 A C)) / 2, t0 = q / A, t1 = C / q;
  // for A = 0 (e.g. a cylinder seen along its axis) the linear root -C / B. The whole row at
  // once and without branches (every value computed, then selected), so that the nodes'
  // square roots and divisions overlap rather than each waiting for the previous one and for
  // a mispredicted branch.
  // (Local copies of *this and G: the stores to t0, t1 could alias them for all the compiler
  // knows, and it would reload every coefficient for every node.)
  void row_roots(const GridGeom& grid, int j, double* t0, double* t1) const {
    const QuadricOnPad poly = *this;
    const GridGeom G = grid;
    const double y = G.y(j);
    if (poly.qa == 0.0) {
      for (int i = 0; i <= G.n; ++i) {
        const double x = G.x(i), b = poly.B(x, y);
        t0[i] = b != 0.0 ? -poly.C(x, y) / b : kNaN;
        t1[i] = kNaN;
      }
      return;
    }
    const double a = poly.qa;
    for (int i = 0; i <= G.n; ++i) {
      const double x = G.x(i), b = poly.B(x, y), c = poly.C(x, y);
      const double disc = b * b - 4.0 * a * c;
      const bool real = disc >= 0.0;
      const double q = -0.5 * (b + std::copysign(std::sqrt(real ? disc : 0.0), b));
      // q = 0 (b = c = 0): r0 = 0, the double root; r1 = 0 / 0, NaN (no second root).
      const double r0 = q / a, r1 = c / q;
      t0[i] = real ? r0 : kNaN;
      t1[i] = real ? r1 : kNaN;
    }
  }
};

// The nearer of two roots that is >= 0 (NaN when neither is), as "keep the first root
// t >= 0, then the second if it is nearer" would pick it.
inline double nearest_ahead(double t0, double t1) {
  const double best = t0 >= 0.0 ? t0 : kNaN;
  return t1 >= 0.0 && !(t1 >= best) ? t1 : best;
}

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

int find_root(int* parent, int k) {
  while (parent[k] != k) {
    parent[k] = parent[parent[k]];
    k = parent[k];
  }
  return k;
}

void unite(int* parent, int a, int b) {
  a = find_root(parent, a);
  b = find_root(parent, b);
  if (a != b) parent[std::max(a, b)] = std::min(a, b);
}

// The smallest node gap, refined by a quadratic through the 3x3 nodes around it. A neighbour
// more than `jump` above the minimum (a miss, a far-side hit, a crease) is not smooth data:
// no refinement along that axis.
double refined_min_gap(const double* g, const GridGeom& G, int kmin, double jump) {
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

// QuadricPatch::contains, inline for the ray loop (the member is an exported function, which
// GCC does not inline in a shared library).
inline bool patch_contains(const QuadricPatch& p, const Eigen::Vector3d& x) {
  const Eigen::Vector3d c = p.axes.transpose() * (x - p.center);
  if ((c - p.lo).minCoeff() < 0.0 || (p.hi - c).minCoeff() < 0.0) return false;
  return !p.has_plane || p.plane_normal.dot(x - p.plane_point) <= 0.0;
}

// Scratch buffers, reused across calls on one thread. A public entry point fetches them once
// and passes them down by reference: in a shared library every access to a thread_local is a
// __tls_get_addr call, and GCC re-derived the address inside the cell loop (at each push_back),
// which an opaque reference returned by a non-inlined function prevents.
struct Workspace {
  std::vector<double> gaps, roots, sigma;
  std::vector<double> cell_f, cell_x, cell_y;    // per contact cell: force, pressure centroid
  std::vector<int> label, parent;                // nodes' run labels; union-find over runs
  std::vector<int> full_cells;                   // per run
  std::vector<double> part_area;                 // per run, then per component
  std::vector<QuadricOnPad> patch_rays;          // contact_from_patches' quadrics
  std::vector<Eigen::Vector3d> pv;               // mesh vertices in pad coordinates
  std::vector<unsigned char> outcode;            // mesh vertices: outside which footprint sides
};

[[gnu::noinline]] Workspace& workspace() {
  thread_local Workspace ws;
  return ws;
}

// The integration of the node gaps (see the file comment). `gaps` has (n+1)^2 entries.
PadContact integrate_gaps(const double* gaps, const PadFrame& frame, const PadSpec& pad,
                          const ContactOptions& options, Workspace& ws) {
  const GridGeom G(pad, options.grid);
  const int n = G.n, n1 = n + 1, N = G.nodes();
  const double d = options.depth, k = options.stiffness;

  PadContact out;
  out.normal_O = frame.n;
  out.grid.nx = out.grid.ny = n;
  out.grid.width = pad.width;
  out.grid.length = pad.length;
  out.grid.pressure.assign(N, 0.0);

  // First touch: the first of the smallest finite gaps. The running minimum is kept as a
  // value (not re-read through its index, a load on the loop's critical path).
  int kmin = -1;
  double gap_best = std::numeric_limits<double>::infinity();
  for (int q = 0; q < N; ++q) {
    const double g = gaps[q];
    const bool hit = std::isfinite(g);
    out.misses += !hit;
    if (hit && g < gap_best) {
      gap_best = g;
      kmin = q;
    }
  }
  if (kmin < 0) return out;
  const double g_min = refined_min_gap(gaps, G, kmin, d);
  out.gap_min = g_min;

  // Signed pressure at the nodes (a miss counts as delta = -d: the contact ends between).
  // Regions: the positive nodes of a row form runs, labelled 0, 1, ... in row-major order
  // (label[q] = -1 off the contact); runs that share a column in adjacent rows are joined
  // (4-connectivity) here, and the diagonal corners of cells with a positive centre in the
  // cell loop. The union-find is over the few runs, not over every node.
  ws.sigma.resize(N);
  ws.label.resize(N);
  ws.parent.clear();
  double* const sigma = ws.sigma.data();
  double* const pressure = out.grid.pressure.data();
  int* const label = ws.label.data();
  std::vector<int>& parent = ws.parent;
  int ilo = n, ihi = 0, jlo = n, jhi = 0;  // bounding box of the positive nodes
  for (int j = 0; j <= n; ++j) {
    int run = -1, joined = -1;  // the current run's label; the run above it last joined to
    for (int i = 0, q = G.id(0, j); i <= n; ++i, ++q) {
      const double s = std::isfinite(gaps[q]) ? k * (d - (gaps[q] - g_min)) : -k * d;
      sigma[q] = s;
      if (!(s > 0)) {
        label[q] = run = -1;
        continue;
      }
      pressure[q] = s;
      if (run < 0) {  // a run starts
        run = static_cast<int>(parent.size());
        parent.push_back(run);
        joined = -1;
        ilo = std::min(ilo, i);
        jlo = std::min(jlo, j);
        jhi = j;
      }
      label[q] = run;
      ihi = std::max(ihi, i);
      const int above = j > 0 ? label[q - n1] : -1;
      if (above >= 0 && above != joined) {
        unite(parent.data(), run, above);
        joined = above;
      }
    }
  }
  if (ilo > ihi) return out;
  const int runs = static_cast<int>(parent.size());
  ws.full_cells.assign(runs, 0);   // whole cells in contact, by the label of corner 00
  ws.part_area.assign(runs, 0.0);  // contact area of the other cells, by owning label
  int* const full_cells = ws.full_cells.data();
  double* const part_area = ws.part_area.data();

  // Only cells touching a positive node can carry pressure.
  const int ci0 = std::max(0, ilo - 1), ci1 = std::min(n - 1, ihi);
  const int cj0 = std::max(0, jlo - 1), cj1 = std::min(n - 1, jhi);
  const std::size_t max_cells = static_cast<std::size_t>(ci1 - ci0 + 1) * (cj1 - cj0 + 1);
  ws.cell_f.resize(max_cells);
  ws.cell_x.resize(max_cells);
  ws.cell_y.resize(max_cells);
  double* const cell_f = ws.cell_f.data();
  double* const cell_x = ws.cell_x.data();
  double* const cell_y = ws.cell_y.data();
  std::size_t cells = 0;

  Acc total;
  const double X = G.hx / 2, Y = G.hy / 2, cell_area = G.hx * G.hy;
  // The four-triangle integrals of a whole cell in contact: closed-form factors.
  const double kforce = cell_area / 4, kfx = X * X * Y / 3, kfy = X * Y * Y / 3,
               kfss = cell_area / 48;
  // Corners in the order 00, 10, 11, 01 (counter-clockwise), relative to the cell centre.
  const double cxr[4] = {-X, X, X, -X}, cyr[4] = {-Y, -Y, Y, Y};
  for (int j = cj0; j <= cj1; ++j) {
    const double yc = G.y(j) + Y;
    for (int i = ci0; i <= ci1; ++i) {
      const int id0 = G.id(i, j);
      const int id[4] = {id0, id0 + 1, id0 + 1 + n1, id0 + n1};
      const double s[4] = {sigma[id[0]], sigma[id[1]], sigma[id[2]], sigma[id[3]]};
      const double smax = std::max(std::max(s[0], s[1]), std::max(s[2], s[3]));
      if (smax <= 0) continue;
      const double sum = s[0] + s[1] + s[2] + s[3];
      const double sc = 0.25 * sum;
      Acc cell;
      if (std::min(std::min(s[0], s[1]), std::min(s[2], s[3])) > 0) {
        // Whole cell in contact: the four-triangle integrals in closed form.
        cell.area = cell_area;
        cell.force = kforce * sum;
        cell.fx = kfx * (s[1] + s[2] - s[0] - s[3]);
        cell.fy = kfy * (s[2] + s[3] - s[0] - s[1]);
        const double t0 = s[0] + s[1] + sc, t1 = s[1] + s[2] + sc, t2 = s[2] + s[3] + sc,
                     t3 = s[3] + s[0] + sc;
        const double sq = 4 * sc * sc + 2 * s[0] * s[0] + 2 * s[1] * s[1] + 2 * s[2] * s[2] +
                          2 * s[3] * s[3];
        cell.fss = kfss * (sq + (t0 * t0 + t1 * t1 + t2 * t2 + t3 * t3));
        ++full_cells[label[id0]];
      } else {
        int any_pos = -1;  // the label of a positive corner
        for (int c = 0; c < 4; ++c)
          if (s[c] > 0) any_pos = label[id[c]];
        if (sc > 0)  // positive centre: the cell's positive corners are joined through it
          for (int c = 0; c < 4; ++c)
            if (s[c] > 0) unite(parent.data(), label[id[c]], any_pos);
        for (int c = 0; c < 4; ++c) {
          const int c2 = (c + 1) % 4;
          const double tx[3] = {cxr[c], cxr[c2], 0.0}, ty[3] = {cyr[c], cyr[c2], 0.0};
          const double ts[3] = {s[c], s[c2], sc};
          const double before = cell.area;
          add_clipped(cell, tx, ty, ts);
          const double added = cell.area - before;
          if (added > 0)
            part_area[s[c] > 0 ? label[id[c]] : (s[c2] > 0 ? label[id[c2]] : any_pos)] += added;
        }
      }
      if (cell.force <= 0) continue;
      const double xc = G.x(i) + X;
      const double fx = cell.fx + xc * cell.force, fy = cell.fy + yc * cell.force;
      total.area += cell.area;
      total.force += cell.force;
      total.fx += fx;
      total.fy += fy;
      total.fss += cell.fss;
      cell_f[cells] = cell.force;
      cell_x[cells] = xc + cell.fx / cell.force;  // the cell's pressure centroid
      cell_y[cells] = yc + cell.fy / cell.force;
      ++cells;
    }
  }
  if (!(total.force > 0)) return out;

  out.status = ContactStatus::kOk;
  out.area = total.area;
  out.force = total.force;
  out.centroid_P = Eigen::Vector2d(total.fx / total.force, total.fy / total.force);
  double moment = 0.0;
  const double cx = out.centroid_P.x(), cy = out.centroid_P.y();
  for (std::size_t c = 0; c < cells; ++c) {
    const double dx = cell_x[c] - cx, dy = cell_y[c] - cy;
    moment += cell_f[c] * std::sqrt(dx * dx + dy * dy);
  }
  out.e_n = moment / total.force;
  // Pressure-weighted mean gap: g = g_min + d - s / k on the contact.
  const double z = g_min + d - total.fss / (k * total.force);
  out.centroid_O = frame.origin + out.centroid_P.x() * frame.u + out.centroid_P.y() * frame.v +
                   z * frame.n;
  // Region areas: the runs' areas summed by component (a root is its component's smallest
  // label, so it comes before the runs joined to it).
  for (int r = 0; r < runs; ++r) {
    const double a = full_cells[r] * cell_area + part_area[r];
    const int root = find_root(parent.data(), r);
    part_area[r] = 0.0;
    part_area[root] += a;
  }
  for (int r = 0; r < runs; ++r)
    if (part_area[r] > 0) out.region_areas.push_back(part_area[r]);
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
  return integrate_gaps(gaps.data(), frame, pad, options, workspace());
}

PadContact contact_from_quadric(const Quadric& quadric, const PadFrame& frame,
                                const PadSpec& pad, const ContactOptions& options) {
  validate_all(frame, pad, options);
  validate_quadric("contact_from_quadric: quadric", quadric);
  Workspace& ws = workspace();
  const GridGeom G(pad, options.grid);
  const int n1 = G.n + 1;
  const QuadricOnPad q(quadric, frame.origin - options.backoff * frame.n, frame);
  ws.gaps.resize(G.nodes());
  ws.roots.resize(2 * n1);
  double* const t0 = ws.roots.data();
  double* const t1 = t0 + n1;
  for (int j = 0; j <= G.n; ++j) {
    q.row_roots(G, j, t0, t1);
    double* const row = ws.gaps.data() + G.id(0, j);
    for (int i = 0; i <= G.n; ++i) row[i] = nearest_ahead(t0[i], t1[i]) - options.backoff;
  }
  return integrate_gaps(ws.gaps.data(), frame, pad, options, ws);
}

PadContact contact_from_constriction(const Constriction& c, const PadFrame& frame,
                                     const PadSpec& pad, const ContactOptions& options) {
  validate_all(frame, pad, options);
  validate_quadric("contact_from_constriction: first", c.first);
  validate_quadric("contact_from_constriction: second", c.second);
  require_finite("Constriction.plane_point", c.plane_point);
  require_unit("Constriction.plane_normal", c.plane_normal);
  Workspace& ws = workspace();
  const GridGeom G(pad, options.grid);
  const Eigen::Vector3d o0 = frame.origin - options.backoff * frame.n;
  const QuadricOnPad q1(c.first, o0, frame), q2(c.second, o0, frame);
  // Side of the cutting plane along the ray: s0 + sx x + sy y + sn t.
  const Eigen::Vector3d& m = c.plane_normal;
  const double s0 = m.dot(o0 - c.plane_point), sx = m.dot(frame.u), sy = m.dot(frame.v),
               sn = m.dot(frame.n);
  const int n1 = G.n + 1;
  ws.gaps.resize(G.nodes());
  ws.roots.resize(4 * n1);
  double* const r1 = ws.roots.data();  // quadric 1's two roots per node of the row, then 2's
  double* const r2 = r1 + 2 * n1;
  for (int j = 0; j <= G.n; ++j) {
    q1.row_roots(G, j, r1, r1 + n1);
    q2.row_roots(G, j, r2, r2 + n1);
    double* const row = ws.gaps.data() + G.id(0, j);
    for (int i = 0; i <= G.n; ++i) {
      // The nearest root t >= 0 that lies on its own quadric's side of the plane.
      const double side0 = s0 + sx * G.x(i) + sy * G.y(j);
      double best = kNaN;
      for (int which = 0; which < 2; ++which)
        for (int r = 0; r < 2; ++r) {
          const double t = (which == 0 ? r1 : r2)[r * n1 + i];
          if (!(t >= 0.0) || t >= best) continue;
          const bool first_side = side0 + sn * t <= 0.0;
          if (first_side == (which == 0)) best = t;
        }
      row[i] = best - options.backoff;
    }
  }
  return integrate_gaps(ws.gaps.data(), frame, pad, options, ws);
}

bool QuadricPatch::contains(const Eigen::Vector3d& x) const { return patch_contains(*this, x); }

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
  Workspace& ws = workspace();
  const GridGeom G(pad, options.grid);
  const Eigen::Vector3d o0 = frame.origin - options.backoff * frame.n;
  std::vector<QuadricOnPad>& qs = ws.patch_rays;
  qs.clear();
  for (const QuadricPatch& p : patches) qs.emplace_back(p.quadric, o0, frame);
  const int n1 = G.n + 1, np = static_cast<int>(patches.size());
  ws.gaps.resize(G.nodes());
  ws.roots.resize(2 * n1 * np);  // per patch: its two roots per node of the row
  double* const roots = ws.roots.data();
  for (int j = 0; j <= G.n; ++j) {
    for (int k = 0; k < np; ++k)
      qs[k].row_roots(G, j, roots + 2 * n1 * k, roots + 2 * n1 * k + n1);
    const double y = G.y(j);
    double* const row = ws.gaps.data() + G.id(0, j);
    for (int i = 0; i <= G.n; ++i) {
      // The nearest root t >= 0 on any patch that lies on that patch. Per patch the nearer
      // root is tried first, and the farther one only when the nearer is not taken: the same
      // minimum as trying both, with fewer membership tests.
      const double x = G.x(i);
      const Eigen::Vector3d o = o0 + x * frame.u + y * frame.v;
      double best = kNaN;
      for (int k = 0; k < np; ++k) {
        double near = roots[2 * n1 * k + i], far = roots[2 * n1 * k + n1 + i];
        if (far < near) std::swap(near, far);
        for (const double t : {near, far})
          if (t >= 0.0 && !(t >= best) && patch_contains(patches[k], o + t * frame.n)) {
            best = t;
            break;
          }
      }
      row[i] = best - options.backoff;
    }
  }
  return integrate_gaps(ws.gaps.data(), frame, pad, options, ws);
}

PadContact contact_from_mesh(const Mesh& mesh, const PadFrame& frame, const PadSpec& pad,
                             const ContactOptions& options) {
  validate_all(frame, pad, options);
  Workspace& ws = workspace();
  const GridGeom G(pad, options.grid);
  const double zmin = -options.backoff;
  // Vertices in pad coordinates (x along u, y along v, z along n = the gap), and an outcode
  // per vertex: which sides of the pad's footprint column in front it lies beyond. A triangle
  // whose three vertices share a side cannot meet a ray (the bounding-box test, for a few
  // bit operations per triangle).
  enum : unsigned char { kBelowX = 1, kAboveX = 2, kBelowY = 4, kAboveY = 8, kBehind = 16 };
  const std::size_t nv = mesh.vertices.size();
  ws.pv.resize(nv);
  ws.outcode.resize(nv);
  Eigen::Vector3d* const pv = ws.pv.data();
  unsigned char* const outcode = ws.outcode.data();
  for (std::size_t i = 0; i < nv; ++i) {
    const Eigen::Vector3d r = mesh.vertices[i] - frame.origin;
    const Eigen::Vector3d p(r.dot(frame.u), r.dot(frame.v), r.dot(frame.n));
    pv[i] = p;
    outcode[i] = static_cast<unsigned char>(
        (p.x() < -G.w / 2 ? kBelowX : 0) | (p.x() > G.w / 2 ? kAboveX : 0) |
        (p.y() < -G.l / 2 ? kBelowY : 0) | (p.y() > G.l / 2 ? kAboveY : 0) |
        (p.z() < zmin ? kBehind : 0));
  }
  ws.gaps.assign(G.nodes(), kNaN);
  double* const gaps = ws.gaps.data();
  const double eps = 1e-12;
  for (const Eigen::Vector3i& tri : mesh.triangles) {
    if (outcode[tri[0]] & outcode[tri[1]] & outcode[tri[2]]) continue;
    const Eigen::Vector3d& p0 = pv[tri[0]];
    const Eigen::Vector3d& p1 = pv[tri[1]];
    const Eigen::Vector3d& p2 = pv[tri[2]];
    const double xlo = std::min({p0.x(), p1.x(), p2.x()}), xhi = std::max({p0.x(), p1.x(), p2.x()});
    const double ylo = std::min({p0.y(), p1.y(), p2.y()}), yhi = std::max({p0.y(), p1.y(), p2.y()});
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
  return integrate_gaps(gaps, frame, pad, options, ws);
}

}  // namespace quadgrasp
