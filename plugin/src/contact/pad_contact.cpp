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
// Speed: the work per call is one ray-quadric intersection per node and a few dozen flops per
// cell. The rays go a block of rows at a time through loops that the compiler vectorises (two
// nodes at a time with SSE2: every value computed, then selected, without branches; for that
// this file is compiled without errno for sqrt and without floating-point traps, which changes
// no value); the reductions (first touch, a block's range of roots) use SSE2 directly. A
// patch's bounds are tested as linear forms along the rays with a margin far above their
// rounding error, and left to patch_contains only within it; a block of nodes well inside its
// patch tests nothing per node, and a farther root is tested only where it may be taken. The
// cells go a stretch of whole cells at a time (closed form, vectorised) and those on the
// contact's boundary by their sign pattern (a template per pattern: straight-line code).
// Nothing is allocated per node or cell (scratch buffers are reused per thread and never
// shrink); the regions' union-find runs over runs of contact nodes, not over nodes; a passing
// input check builds no string (the planner's hand fit makes tens of thousands of small
// calls). Each value is computed with the same operations in the same order as the plain
// node-by-node formulation (test/pad_contact_reference_test.cpp), so the results are bit for
// bit those of it (only e_n, which nothing else uses, and the region areas are summed in
// another order).
#include "contact/contact.hpp"
#include "contact/validate.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <utility>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace quadgrasp {

using contact_detail::require_finite;
using contact_detail::require_unit;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// Reductions over all the nodes, with SSE2 four values at a time in two pairs of lanes (a
// minimum or a maximum is exact in any order; GCC vectorises no such reduction itself without
// -ffinite-math-only; two pairs, as one would wait on its own latency at every step).
#if defined(__SSE2__)
inline __m128d select(__m128d mask, __m128d a, __m128d b) {  // mask ? a : b, per lane
  return _mm_or_pd(_mm_and_pd(mask, a), _mm_andnot_pd(mask, b));
}
inline double lane_min(__m128d a, __m128d b) {
  const __m128d m = _mm_min_pd(a, b);
  return std::min(_mm_cvtsd_f64(m), _mm_cvtsd_f64(_mm_unpackhi_pd(m, m)));
}
inline double lane_max(__m128d a, __m128d b) {
  const __m128d m = _mm_max_pd(a, b);
  return std::max(_mm_cvtsd_f64(m), _mm_cvtsd_f64(_mm_unpackhi_pd(m, m)));
}
#endif

// The least and the largest of the v[i] >= 0 (NaN and negative values are passed over; lo >
// hi when there is none).
void range_ahead(const double* v, int n, double& lo, double& hi) {
  int i = 0;
  lo = kInf;
  hi = -kInf;
#if defined(__SSE2__)
  const __m128d zero = _mm_setzero_pd(), inf = _mm_set1_pd(kInf), minf = _mm_set1_pd(-kInf);
  __m128d lo0 = inf, lo1 = inf, hi0 = minf, hi1 = minf;
  for (; i + 4 <= n; i += 4) {
    const __m128d x0 = _mm_loadu_pd(v + i), x1 = _mm_loadu_pd(v + i + 2);
    const __m128d ahead0 = _mm_cmpge_pd(x0, zero), ahead1 = _mm_cmpge_pd(x1, zero);
    lo0 = _mm_min_pd(select(ahead0, x0, inf), lo0);
    lo1 = _mm_min_pd(select(ahead1, x1, inf), lo1);
    hi0 = _mm_max_pd(select(ahead0, x0, minf), hi0);
    hi1 = _mm_max_pd(select(ahead1, x1, minf), hi1);
  }
  lo = lane_min(lo0, lo1);
  hi = lane_max(hi0, hi1);
#endif
  for (; i < n; ++i)
    if (v[i] >= 0.0) {
      lo = std::min(lo, v[i]);
      hi = std::max(hi, v[i]);
    }
}

// The least of the v[i], none of which is NaN.
double least(const double* v, int n) {
  int i = 0;
  double m = kInf;
#if defined(__SSE2__)
  __m128d m0 = _mm_set1_pd(kInf), m1 = m0;
  for (; i + 4 <= n; i += 4) {
    m0 = _mm_min_pd(_mm_loadu_pd(v + i), m0);
    m1 = _mm_min_pd(_mm_loadu_pd(v + i + 2), m1);
  }
  m = lane_min(m0, m1);
#endif
  for (; i < n; ++i) m = std::min(m, v[i]);
  return m;
}

// The first of the smallest finite g[i] (-1 if none), and how many g[i] are not finite. With
// SSE2 each lane keeps the first index of its smallest value (indices 4k, 4k + 1, ...).
int first_min_finite(const double* g, int n, int& non_finite) {
  int i = 0, finite = 0, first = -1;
  double m = kInf;
#if defined(__SSE2__)
  const __m128d inf = _mm_set1_pd(kInf), sign = _mm_set1_pd(-0.0), four = _mm_set1_pd(4.0);
  __m128d m0 = inf, m1 = inf, first0 = _mm_set1_pd(-1.0), first1 = first0;
  __m128d at0 = _mm_set_pd(1.0, 0.0), at1 = _mm_set_pd(3.0, 2.0);
  __m128i count = _mm_setzero_si128();  // per lane: finite values seen
  for (; i + 4 <= n; i += 4) {
    const __m128d x0 = _mm_loadu_pd(g + i), x1 = _mm_loadu_pd(g + i + 2);
    const __m128d fin0 = _mm_cmplt_pd(_mm_andnot_pd(sign, x0), inf);  // |x| < inf (NaN: no)
    const __m128d fin1 = _mm_cmplt_pd(_mm_andnot_pd(sign, x1), inf);
    const __m128d less0 = _mm_and_pd(fin0, _mm_cmplt_pd(x0, m0));
    const __m128d less1 = _mm_and_pd(fin1, _mm_cmplt_pd(x1, m1));
    m0 = select(less0, x0, m0);
    m1 = select(less1, x1, m1);
    first0 = select(less0, at0, first0);
    first1 = select(less1, at1, first1);
    at0 = _mm_add_pd(at0, four);
    at1 = _mm_add_pd(at1, four);
    count = _mm_sub_epi64(count, _mm_castpd_si128(fin0));  // all-ones is -1
    count = _mm_sub_epi64(count, _mm_castpd_si128(fin1));
  }
  alignas(16) double lm[4], lf[4];
  alignas(16) long long c[2];
  _mm_store_pd(lm, m0);
  _mm_store_pd(lm + 2, m1);
  _mm_store_pd(lf, first0);
  _mm_store_pd(lf + 2, first1);
  _mm_store_si128(reinterpret_cast<__m128i*>(c), count);
  finite = static_cast<int>(c[0] + c[1]);
  for (int lane = 0; lane < 4; ++lane) {  // the smallest value; of equal ones the first index
    if (lf[lane] < 0) continue;
    const int k = static_cast<int>(lf[lane]);
    if (first < 0 || lm[lane] < m || (lm[lane] == m && k < first)) {
      m = lm[lane];
      first = k;
    }
  }
#endif
  for (; i < n; ++i)
    if (std::isfinite(g[i])) {
      ++finite;
      if (first < 0 || g[i] < m) {
        m = g[i];
        first = i;
      }
    }
  non_finite = n - finite;
  return first;
}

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
  // The roots along the rays of nodes (x[q], y[q]), q < count: t0[q], t1[q], NaN where there
  // is none. Stable formulas: q = -(B + sign(B) sqrt(B^2 - 4 A C)) / 2, t0 = q / A, t1 = C / q;
  // for A = 0 (e.g. a cylinder seen along its axis) the linear root -C / B. All the nodes at
  // once and without branches (every value computed, then selected: two nodes at a time), so
  // that the nodes' square roots and divisions overlap rather than each waiting for the
  // previous one and for a mispredicted branch.
  // Ordered: the nearer root in t0 (as "swap t0, t1 if t1 < t0" after it would).
  // (A local copy of *this: the stores to t0, t1 could alias it for all the compiler knows,
  // and it would reload every coefficient for every node.)
  template <bool Ordered = false>
  void roots(const double* x, const double* y, int count, double* t0, double* t1) const {
    const QuadricOnPad poly = *this;
    if (poly.qa == 0.0) {
      for (int q = 0; q < count; ++q) {
        const double b = poly.B(x[q], y[q]), c = poly.C(x[q], y[q]);
        t0[q] = b != 0.0 ? -c / b : kNaN;
        t1[q] = kNaN;
      }
      return;
    }
    const double a = poly.qa;
    for (int q = 0; q < count; ++q) {
      const double b = poly.B(x[q], y[q]), c = poly.C(x[q], y[q]);
      const double disc = b * b - 4.0 * a * c;
      const bool real = disc >= 0.0;
      const double h = -0.5 * (b + std::copysign(std::sqrt(real ? disc : 0.0), b));
      // h = 0 (b = c = 0): r0 = 0, the double root; r1 = 0 / 0, NaN (no second root).
      const double r0 = h / a, r1 = c / h;
      if constexpr (Ordered) {
        const double lo = r1 < r0 ? r1 : r0, hi = r1 < r0 ? r0 : r1;
        t0[q] = real ? lo : kNaN;
        t1[q] = real ? hi : kNaN;
      } else {
        t0[q] = real ? r0 : kNaN;
        t1[q] = real ? r1 : kNaN;
      }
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
[[gnu::always_inline]] inline void add_triangle(Acc& a, const double x[3], const double y[3],
                                                const double s[3]) {
  const double area =
      0.5 * std::abs((x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0]));
  const double S = s[0] + s[1] + s[2];
  a.area += area;
  a.force += area * S / 3.0;
  a.fx += area / 12.0 * (s[0] * x[0] + s[1] * x[1] + s[2] * x[2] + S * (x[0] + x[1] + x[2]));
  a.fy += area / 12.0 * (s[0] * y[0] + s[1] * y[1] + s[2] * y[2] + S * (y[0] + y[1] + y[2]));
  a.fss += area / 12.0 * (s[0] * s[0] + s[1] * s[1] + s[2] * s[2] + S * S);
}

// The positive part of a linear signed field over a triangle, for its sign pattern Pos (bit v:
// s[v] > 0) known at compile time: each case is straight-line code.
template <unsigned Pos>
[[gnu::always_inline]] inline void add_clipped(Acc& a, const double x[3], const double y[3],
                                               const double s[3]) {
  constexpr int np = (Pos & 1) + (Pos >> 1 & 1) + (Pos >> 2 & 1);
  auto cut = [&](int i, int j, double& cx, double& cy) {  // zero crossing on edge i-j
    const double t = s[i] / (s[i] - s[j]);
    cx = x[i] + t * (x[j] - x[i]);
    cy = y[i] + t * (y[j] - y[i]);
  };
  if constexpr (np == 3) {
    add_triangle(a, x, y, s);
  } else if constexpr (np == 1) {
    // One positive vertex p (the negative ones m0 < m1): the triangle p, cut(p, m0), cut(p, m1).
    constexpr int p = Pos & 1 ? 0 : Pos & 2 ? 1 : 2;
    constexpr int m0 = p == 0 ? 1 : 0, m1 = p == 2 ? 1 : 2;
    double tx[3], ty[3], ts[3] = {s[p], 0.0, 0.0};
    tx[0] = x[p];
    ty[0] = y[p];
    cut(p, m0, tx[1], ty[1]);
    cut(p, m1, tx[2], ty[2]);
    add_triangle(a, tx, ty, ts);
  } else if constexpr (np == 2) {
    // Two positive (p < q), one not (m): the quad p, q, cut(q, m), cut(p, m).
    constexpr int m = !(Pos & 1) ? 0 : !(Pos & 2) ? 1 : 2;
    constexpr int p = m == 0 ? 1 : 0, q = m == 2 ? 1 : 2;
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

// A cell partly in contact, for its signs Mask (bit c: corner c > 0, bit 4: the centre > 0)
// known at compile time. Corners in the order 00, 10, 11, 01 (counter-clockwise, relative to
// the centre); s their values, lab their run labels (used for the positive ones). Triangle C
// (corner C, corner C + 1, centre), clipped; the contact area it adds goes to the run of its
// first positive corner, else of the cell's last positive one.
template <unsigned Mask, int C>
[[gnu::always_inline]] inline void clipped_triangle(const double s[4], double sc, double X,
                                                    double Y, const int lab[4], int any_pos,
                                                    Acc& cell, double* part_area) {
  constexpr int C2 = (C + 1) % 4;
  constexpr unsigned Pos = (Mask >> C & 1) | (Mask >> C2 & 1) << 1 | (Mask >> 4 & 1) << 2;
  if constexpr (Pos != 0) {
    const double cxr[4] = {-X, X, X, -X}, cyr[4] = {-Y, -Y, Y, Y};
    const double tx[3] = {cxr[C], cxr[C2], 0.0}, ty[3] = {cyr[C], cyr[C2], 0.0};
    const double ts[3] = {s[C], s[C2], sc};
    const double before = cell.area;
    add_clipped<Pos>(cell, tx, ty, ts);
    const double added = cell.area - before;  // >= 0: adding 0 changes no sum
    part_area[Mask >> C & 1 ? lab[C] : Mask >> C2 & 1 ? lab[C2] : any_pos] += added;
  }
}

// The cell's integrals (area, force, first moments about the cell centre, int s^2) and its
// share of the regions' areas; with a positive centre its positive corners are joined
// through it. All inlined on local copies: the triangles' divisions overlap, the sums stay in
// registers, and the cell's signs decide nothing at run time.
template <unsigned Mask>
Acc clipped_cell(const double* corners, double sc, double X, double Y, const int* labels,
                 int* parent, double* part_area) {
  const double s[4] = {corners[0], corners[1], corners[2], corners[3]};
  const int lab[4] = {labels[0], labels[1], labels[2], labels[3]};
  constexpr int last = Mask & 8 ? 3 : Mask & 4 ? 2 : Mask & 2 ? 1 : 0;  // a positive corner
  const int any_pos = lab[last];
  if constexpr ((Mask & 16) != 0)
    for (int c = 0; c < last; ++c)
      if (Mask >> c & 1) unite(parent, lab[c], any_pos);
  Acc cell;
  clipped_triangle<Mask, 0>(s, sc, X, Y, lab, any_pos, cell, part_area);
  clipped_triangle<Mask, 1>(s, sc, X, Y, lab, any_pos, cell, part_area);
  clipped_triangle<Mask, 2>(s, sc, X, Y, lab, any_pos, cell, part_area);
  clipped_triangle<Mask, 3>(s, sc, X, Y, lab, any_pos, cell, part_area);
  return cell;
}

// clipped_cell by the cell's signs: one indirect call per cell instead of a mispredicted
// branch or two per triangle and per corner.
using ClippedCell = Acc (*)(const double*, double, double, double, const int*, int*, double*);
template <std::size_t... M>
constexpr std::array<ClippedCell, sizeof...(M)> clipped_cells(std::index_sequence<M...>) {
  return {{&clipped_cell<M>...}};
}
constexpr std::array<ClippedCell, 32> kClippedCell = clipped_cells(std::make_index_sequence<32>());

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

// Roots farther than this are left to patch_contains (no overflow in the forms below).
constexpr double kTooFar = 1e200;

// Rows of nodes per block of the patches' ray loops.
constexpr int kBlockRows = 8;

// Faces of a patch's bounds (below) as slack = p0 + px x + py y + pt t, positive inside.
struct Faces {
  int count = 0;
  double p0[7], px[7], py[7], pt[7];
};

// The roots t[q] of a patch at the nodes (x[q], y[q]) against F faces: v[q] = t (ahead, on
// the patch), +inf (not ahead, or off the patch) or -1 (a face within the margin). (A
// template per face count, and loads before selects, a comparison per select: the loop is
// vectorised.)
template <int F>
void test_roots(const Faces& faces, double mu0, double mu1, const double* x, const double* y,
                const double* t, double* v, int N) {
  double p0[F + 1], px[F + 1], py[F + 1], pt[F + 1];  // (local copies: not reloaded per node)
  for (int c = 0; c < F; ++c) {
    p0[c] = faces.p0[c];
    px[c] = faces.px[c];
    py[c] = faces.py[c];
    pt[c] = faces.pt[c];
  }
  for (int q = 0; q < N; ++q) {
    const double tq = t[q], xq = x[q], yq = y[q];
    double sl = kInf;  // the least slack
#pragma GCC unroll 8
    for (int c = 0; c < F; ++c) {
      const double s = p0[c] + px[c] * xq + py[c] * yq + pt[c] * tq;
      sl = s < sl ? s : sl;
    }
    const double m = tq <= kTooFar ? mu0 + mu1 * tq : kNaN;
    const double off = sl < -m ? kInf : -1.0;
    const double on_or_off = sl > m ? tq : off;
    v[q] = tq >= 0.0 ? on_or_off : kInf;
  }
}

using TestRoots = void (*)(const Faces&, double, double, const double*, const double*,
                          const double*, double*, int);
constexpr TestRoots kTestRoots[8] = {test_roots<0>, test_roots<1>, test_roots<2>, test_roots<3>,
                                     test_roots<4>, test_roots<5>, test_roots<6>, test_roots<7>};

// The same for the roots of t that a patch's bounds cannot reject (kAllOn): t if ahead.
void roots_ahead(const double* t, double* v, int N) {
  for (int q = 0; q < N; ++q) {
    const double tq = t[q];
    v[q] = tq >= 0.0 ? tq : kInf;
  }
}

// A patch's bounds (patch_contains) along the pad's rays o0 + x u + y v + t n, as linear forms
// that are positive inside: slack = p0 + px x + py y + pt t for each of the box's six faces
// (c_k - lo_k, hi_k - c_k with c = axes^T (p - center)) and for the plane (-m . (p - point)).
// A slack's terms are at most amax (scale + 2 t) in size (amax: the largest entry of the axes
// and the plane's normal, at least 1; scale: the 1-norms of o0, the centre, the plane's point,
// and the pad's size), and both its evaluation here and patch_contains's own are within a few
// dozen rounding errors of that of the exact value; margin(t) = 1e-12 amax (scale + 4 t) is
// over a hundred times the sum. Beyond the margin the slack's sign is patch_contains's answer;
// within it (a root on a face to about 1e-12 m), or for bounds that are not finite, or huge,
// patch_contains itself is asked.
// A face whose slack exceeds the margin over a whole block of nodes, for every root t >= 0 in
// it, is not evaluated per node: a patch that the pad lies well inside costs nothing.
struct PatchBounds {
  int forms = 0;
  double p0[7], px[7], py[7], pt[7];
  double mu0 = kNaN, mu1 = 0.0;  // NaN: every root is left to patch_contains
  double x_lo = 0.0, x_hi = 0.0;  // the nodes' extent along u

  PatchBounds(const QuadricPatch& p, const Eigen::Vector3d& o0, const PadFrame& f,
              const GridGeom& G) {
    const Eigen::Vector3d r = o0 - p.center;
    double amax = 1.0, scale = 1.0 + r.cwiseAbs().sum() + p.center.cwiseAbs().sum() +
                               o0.cwiseAbs().sum() + 2.0 * (G.w + G.l);
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d a = p.axes.col(k);
      const double a0 = a.dot(r), au = a.dot(f.u), av = a.dot(f.v), an = a.dot(f.n);
      add(a0 - p.lo[k], au, av, an);
      add(p.hi[k] - a0, -au, -av, -an);
      amax = std::max(amax, a.cwiseAbs().maxCoeff());
    }
    if (p.has_plane) {
      const Eigen::Vector3d& m = p.plane_normal;
      add(-m.dot(o0 - p.plane_point), -m.dot(f.u), -m.dot(f.v), -m.dot(f.n));
      amax = std::max(amax, m.cwiseAbs().maxCoeff());
      scale += p.plane_point.cwiseAbs().sum();
    }
    bool fast = amax <= 1e100 && scale <= 1e100;
    for (int c = 0; c < forms; ++c)
      fast = fast && !std::isnan(p0[c]) && std::isfinite(px[c]) && std::isfinite(py[c]) &&
             std::isfinite(pt[c]);
    if (!fast) {
      forms = 0;
      return;
    }
    mu0 = 1e-12 * amax * scale;
    mu1 = 4e-12 * amax;
    x_lo = G.x(0);
    x_hi = G.x(G.n);
  }

  void add(double a, double b, double c, double d) {
    p0[forms] = a;
    px[forms] = b;
    py[forms] = c;
    pt[forms] = d;
    ++forms;
  }

  // The faces that may be within the margin of a root t[q] >= 0 at some node (each face's
  // slack bounded over the nodes' extent and the roots' range): kPerNode with them in
  // `near` (perhaps none, where the margin itself is undefined: bounds left to
  // patch_contains, or a root too far), else no root ahead or every one on the patch.
  enum Test { kNoneAhead, kAllOn, kPerNode };
  Test faces(const double* x, const double* y, const double* t, int N, Faces& near) const {
    double t_lo, t_hi;
    range_ahead(t, N, t_lo, t_hi);
    if (!(t_lo <= t_hi)) return kNoneAhead;
    const double y_lo = y[0], y_hi = y[N - 1];  // (the nodes in rows: y grows, x repeats)
    const double m = mu0 + mu1 * std::min(t_hi, kTooFar);
    near.count = 0;
    for (int c = 0; c < forms; ++c) {
      const double a = p0[c], bx = px[c], by = py[c], bt = pt[c];
      const double least = a + std::min(bx * x_lo, bx * x_hi) + std::min(by * y_lo, by * y_hi) +
                           std::min(bt * t_lo, bt * std::min(t_hi, kTooFar));
      if (least > m) continue;
      near.p0[near.count] = a;
      near.px[near.count] = bx;
      near.py[near.count] = by;
      near.pt[near.count] = bt;
      ++near.count;
    }
    return near.count == 0 && m == m && t_hi <= kTooFar ? kAllOn : kPerNode;
  }
};

// The nodes' x = G.x(i) over a block of kBlockRows rows (the same for every block), for a
// grid and pad size.
struct BlockX {
  int n = -1;
  double w = 0.0, l = 0.0;
  std::vector<double> x;
};

// Scratch buffers, reused across calls on one thread. A public entry point fetches them once
// and passes them down by reference: in a shared library every access to a thread_local is a
// __tls_get_addr call, and GCC re-derived the address inside the cell loop (at each push_back),
// which an opaque reference returned by a non-inlined function prevents.
// Per vertex, once per call: its pad coordinates and outcode (which sides of the column it lies
// beyond), kept in the workspace under a call stamp so that a vertex shared by several
// triangles is transformed once.
struct VertexCache {
  std::vector<Eigen::Vector3d> p;
  std::vector<unsigned char> code;
  std::vector<std::uint32_t> stamp;
  std::uint32_t now = 0;
  void start(std::size_t n) {
    if (stamp.size() < n) {
      p.resize(n);
      code.resize(n);
      stamp.assign(n, 0);
    }
    if (++now == 0) {  // wrapped: forget every stamp
      std::fill(stamp.begin(), stamp.end(), 0);
      now = 1;
    }
  }
};

struct Workspace {
  std::vector<double> gaps;                      // the node gaps, then their signed pressure
  std::vector<double> roots;                     // a block's roots and their tests
  BlockX block_x[2];                             // the last two grids' (hand fit, evaluation)
  int block_x_next = 0;                          // the one to replace
  std::vector<double> block_y;                   // a block's nodes' y
  std::vector<double> cell_f, cell_x, cell_y;    // per contact cell: force, first moments
  std::vector<int> parent;                       // union-find over the runs
  std::vector<int> run_lo, run_hi;               // per run: its first and last column
  std::vector<int> row_runs;                     // per row of nodes: its first run
  std::vector<double> full;                      // a stretch of whole cells' moments, int s^2
  std::vector<int> full_cells;                   // per run
  std::vector<double> part_area;                 // per run, then per component
  std::vector<QuadricOnPad> patch_rays;          // contact_from_patches' quadrics
  std::vector<PatchBounds> patch_bounds;         // and their bounds
  std::vector<int> column;                       // contact_from_mesh(index): the triangles read
  VertexCache vertices;                          // contact_from_mesh: per vertex, in pad coordinates
};

[[gnu::noinline]] Workspace& workspace() {
  thread_local Workspace ws;
  return ws;
}

// v's first n elements, growing it when it is shorter but never shrinking it: a call on a
// smaller grid (the hand fit's) does not make the next larger one zero its buffers again.
template <class T>
T* scratch(std::vector<T>& v, std::size_t n) {
  if (v.size() < n) v.resize(n);
  return v.data();
}

// The nodes a block of rows at a time, in the layout of the gaps: f(q0, m, x, y) for nodes
// q0 .. q0 + m - 1 with their pad coordinates x[q] = G.x(i), y[q] = G.y(j) (x kept for the
// last two grids and pad sizes: the planner evaluates one pad over and over, with the hand
// fit's grid and its own; y filled per block: a few kilobytes, not two arrays over the grid).
template <class F>
void for_blocks(Workspace& ws, const GridGeom& G, F&& f) {
  const int n1 = G.n + 1, block = kBlockRows * n1, N = G.nodes();
  BlockX* bx = nullptr;
  for (BlockX& c : ws.block_x)
    if (c.n == G.n && c.w == G.w && c.l == G.l) bx = &c;
  if (!bx) {
    bx = &ws.block_x[ws.block_x_next];
    ws.block_x_next ^= 1;
    bx->x.resize(block);
    for (int r = 0; r < kBlockRows; ++r)
      for (int i = 0; i <= G.n; ++i) bx->x[r * n1 + i] = G.x(i);
    bx->n = G.n;
    bx->w = G.w;
    bx->l = G.l;
  }
  double* const y = scratch(ws.block_y, block);
  for (int q0 = 0; q0 < N; q0 += block) {
    const int m = std::min(block, N - q0);
    for (int r = 0; r * n1 < m; ++r) std::fill_n(y + r * n1, n1, G.y(q0 / n1 + r));
    f(q0, m, bx->x.data(), y);
  }
}

// The four-triangle integrals of whole cells in contact in closed form, for the cells i0..i1
// of a row (s0, s3: its rows of nodes below and above): force, first moments about the pad
// centre, int s^2, and the pressure centroid; two cells at a time (the outputs restrict: the
// compiler could not otherwise tell that they do not overlap the nodes).
struct WholeCells {
  double kforce, kfx, kfy, kfss;  // cell area / 4, X^2 Y / 3, X Y^2 / 3, cell area / 48
  double X, yc;                   // half the cell width; the row's cell centre y
};

void whole_cells(const GridGeom G, const double* __restrict s0, const double* __restrict s3,
                 int i0, int i1, const WholeCells k, double* __restrict force,
                 double* __restrict mx, double* __restrict my, double* __restrict fss) {
  for (int i = i0; i <= i1; ++i) {
    // Corners 00, 10, 11, 01 (counter-clockwise): s[0] .. s[3] of the partial cells.
    const double a = s0[i], b = s0[i + 1], c = s3[i + 1], e = s3[i];
    const double sum = a + b + c + e;
    const double sc = 0.25 * sum;
    const double f = k.kforce * sum;
    const double fx = k.kfx * (b + c - a - e);  // about the cell centre
    const double fy = k.kfy * (c + e - a - b);
    const double t0 = a + b + sc, t1 = b + c + sc, t2 = c + e + sc, t3 = e + a + sc;
    const double sq = 4 * sc * sc + 2 * a * a + 2 * b * b + 2 * c * c + 2 * e * e;
    const double xc = G.x(i) + k.X;
    const int o = i - i0;
    force[o] = f;
    mx[o] = fx + xc * f;
    my[o] = fy + k.yc * f;
    fss[o] = k.kfss * (sq + (t0 * t0 + t1 * t1 + t2 * t2 + t3 * t3));
  }
}

// The integration of the node gaps (see the file comment). `gaps` has (n+1)^2 entries; they are
// overwritten with the signed pressure.
PadContact integrate_gaps(double* gaps, const PadFrame& frame, const PadSpec& pad,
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

  // First touch: the first of the smallest finite gaps.
  const int kmin = first_min_finite(gaps, N, out.misses);
  if (kmin < 0) return out;
  const double g_min = refined_min_gap(gaps, G, kmin, d);
  out.gap_min = g_min;

  // Signed pressure at the nodes (a miss counts as delta = -d: the contact ends between), in
  // place of the gaps.
  double* const sigma = gaps;
  double* const pressure = out.grid.pressure.data();
  const double s_miss = -k * d;
  for (int q = 0; q < N; ++q) {
    const double g = gaps[q];
    const double s = std::isfinite(g) ? k * (d - (g - g_min)) : s_miss;
    sigma[q] = s;
    pressure[q] = s > 0 ? s : 0.0;
  }

  // Regions: the positive nodes of a row form runs, labelled 0, 1, ... in row-major order;
  // runs of adjacent rows that share a column are joined (4-connectivity) here, and the
  // diagonal corners of cells with a positive centre in the cell loop. The union-find is over
  // the few runs, not over every node.
  std::vector<int>& parent = ws.parent;
  std::vector<int>& run_lo = ws.run_lo;
  std::vector<int>& run_hi = ws.run_hi;
  parent.clear();
  run_lo.clear();
  run_hi.clear();
  int* const row_runs = scratch(ws.row_runs, n + 3);  // row j's: row_runs[j] .. row_runs[j + 1]
  int ilo = n, ihi = 0, jlo = n, jhi = 0;  // bounding box of the positive nodes
  for (int j = 0, above = 0; j <= n; ++j) {  // above: the first run of row j - 1
    const double* const s = sigma + G.id(0, j);
    const int first = static_cast<int>(parent.size());
    row_runs[j] = first;
    for (int i = 0; i <= n;) {
      if (!(s[i] > 0)) {
        ++i;
        continue;
      }
      const int run = static_cast<int>(parent.size()), i0 = i;
      while (i <= n && s[i] > 0) ++i;
      parent.push_back(run);
      run_lo.push_back(i0);
      run_hi.push_back(i - 1);
      ilo = std::min(ilo, i0);
      ihi = std::max(ihi, i - 1);
      jlo = std::min(jlo, j);
      jhi = j;
    }
    const int last = static_cast<int>(parent.size());
    for (int a = above, b = first; a < first && b < last;) {  // runs in column order
      if (run_hi[a] < run_lo[b]) {
        ++a;
      } else if (run_hi[b] < run_lo[a]) {
        ++b;
      } else {
        unite(parent.data(), a, b);
        ++(run_hi[a] < run_hi[b] ? a : b);
      }
    }
    above = first;
  }
  row_runs[n + 1] = row_runs[n + 2] = static_cast<int>(parent.size());
  if (ilo > ihi) return out;
  const int runs = static_cast<int>(parent.size());
  int* const full_cells = scratch(ws.full_cells, runs);  // whole cells, by corner 00's label
  double* const part_area = scratch(ws.part_area, runs);  // the others' area, by owning label
  std::fill_n(full_cells, runs, 0);
  std::fill_n(part_area, runs, 0.0);

  // Only cells touching a positive node can carry pressure.
  const int ci0 = std::max(0, ilo - 1), ci1 = std::min(n - 1, ihi);
  const int cj0 = std::max(0, jlo - 1), cj1 = std::min(n - 1, jhi);
  const int row_cells = ci1 - ci0 + 1;
  const std::size_t max_cells = static_cast<std::size_t>(row_cells) * (cj1 - cj0 + 1);
  double* const cell_f = scratch(ws.cell_f, max_cells);
  double* const cell_x = scratch(ws.cell_x, max_cells);
  double* const cell_y = scratch(ws.cell_y, max_cells);
  // A stretch of whole cells in contact (whole_cells): their first moments and int s^2.
  double* const full_fss = scratch(ws.full, static_cast<std::size_t>(row_cells));
  std::size_t cells = 0;

  Acc total;
  const double X = G.hx / 2, Y = G.hy / 2, cell_area = G.hx * G.hy;
  WholeCells whole;  // the closed-form factors of a whole cell in contact
  whole.kforce = cell_area / 4;
  whole.kfx = X * X * Y / 3;
  whole.kfy = X * Y * Y / 3;
  whole.kfss = cell_area / 48;
  whole.X = X;
  // Cells row by row, in order. The whole cells in contact are the stretches where a run of
  // the row of nodes below overlaps one of the row above by two nodes or more (found by
  // walking both rows' runs); the other cells touch a node that is not positive.
  for (int j = cj0; j <= cj1; ++j) {
    const double yc = G.y(j) + Y;
    whole.yc = yc;
    const double* const s0 = sigma + G.id(0, j);  // corners 00, 10 at i, i + 1; 01, 11 above
    const double* const s3 = s0 + n1;
    int a = row_runs[j], b = row_runs[j + 1];
    const int a_end = row_runs[j + 1], b_end = row_runs[j + 2];
    // The run of a positive node of this row (below) or the next (above), for the cells not
    // wholly in contact, in column order.
    int below = row_runs[j], above = row_runs[j + 1];
    auto run_of = [&](int& run, int i) {
      while (run_hi[run] < i) ++run;
      return run;
    };
    for (int i = ci0;;) {
      int f0 = ci1 + 1, f1 = ci1, run = -1;  // the next stretch of whole cells, f0 .. f1
      while (a < a_end && b < b_end) {
        const int lo = std::max(run_lo[a], run_lo[b]), hi = std::min(run_hi[a], run_hi[b]);
        const int ra = a;
        ++(run_hi[a] < run_hi[b] ? a : b);
        if (hi > lo) {
          f0 = lo;
          f1 = hi - 1;
          run = ra;
          break;
        }
      }
      for (; i < f0; ++i) {  // cells not wholly in contact
        const double s[4] = {s0[i], s0[i + 1], s3[i + 1], s3[i]};
        const double smax = std::max(std::max(s[0], s[1]), std::max(s[2], s[3]));
        if (smax <= 0) continue;
        const int lab[4] = {s[0] > 0 ? run_of(below, i) : -1, s[1] > 0 ? run_of(below, i + 1) : -1,
                            s[2] > 0 ? run_of(above, i + 1) : -1, s[3] > 0 ? run_of(above, i) : -1};
        const double sc = 0.25 * (s[0] + s[1] + s[2] + s[3]);
        const unsigned mask = (s[0] > 0) | (s[1] > 0) << 1 | (s[2] > 0) << 2 | (s[3] > 0) << 3 |
                              (sc > 0) << 4;
        const Acc cell = kClippedCell[mask](s, sc, X, Y, lab, parent.data(), part_area);
        if (cell.force <= 0) continue;
        const double xc = G.x(i) + X;
        const double mx = cell.fx + xc * cell.force, my = cell.fy + yc * cell.force;
        total.area += cell.area;
        total.force += cell.force;
        total.fx += mx;  // first moments about the pad centre
        total.fy += my;
        total.fss += cell.fss;
        cell_f[cells] = cell.force;
        cell_x[cells] = mx;
        cell_y[cells] = my;
        ++cells;
      }
      if (run < 0) break;
      // Whole cells f0 .. f1 in contact: the four-triangle integrals in closed form (force
      // and first moments straight into the cells' list, kept where the force is > 0).
      const std::size_t first = cells;
      whole_cells(G, s0, s3, f0, f1, whole, cell_f + first, cell_x + first, cell_y + first,
                  full_fss);
      full_cells[run] += f1 - f0 + 1;  // corner 00 of each is in the run below
      for (int c = 0; c <= f1 - f0; ++c) {
        const double f = cell_f[first + c];
        if (f <= 0) continue;
        total.area += cell_area;
        total.force += f;
        total.fx += cell_x[first + c];
        total.fy += cell_y[first + c];
        total.fss += full_fss[c];
        cell_f[cells] = f;
        cell_x[cells] = cell_x[first + c];
        cell_y[cells] = cell_y[first + c];
        ++cells;
      }
      i = f1 + 1;
    }
  }
  if (!(total.force > 0)) return out;

  out.status = ContactStatus::kOk;
  out.area = total.area;
  out.force = total.force;
  out.centroid_P = Eigen::Vector2d(total.fx / total.force, total.fy / total.force);
  // int r s = sum over the cells of f_c |p_c - centroid| = |m_c - f_c centroid| with m_c the
  // cell's first moments: no division per cell. Summed in four lanes, (0 + 1) + (2 + 3), so that
  // the additions do not wait on each other (e_n's last bits are thus not those of a sum in cell
  // order; it enters nothing else here).
  const double cx = out.centroid_P.x(), cy = out.centroid_P.y();
  double lane[4] = {0.0, 0.0, 0.0, 0.0};
  std::size_t c = 0;
  for (; c + 4 <= cells; c += 4)
    for (int l = 0; l < 4; ++l) {
      const double dx = cell_x[c + l] - cx * cell_f[c + l], dy = cell_y[c + l] - cy * cell_f[c + l];
      lane[l] += std::sqrt(dx * dx + dy * dy);
    }
  for (; c < cells; ++c) {
    const double dx = cell_x[c] - cx * cell_f[c], dy = cell_y[c] - cy * cell_f[c];
    lane[0] += std::sqrt(dx * dx + dy * dy);
  }
  out.e_n = ((lane[0] + lane[1]) + (lane[2] + lane[3])) / total.force;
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
  Workspace& ws = workspace();
  double* const copy = scratch(ws.gaps, gaps.size());
  std::copy(gaps.begin(), gaps.end(), copy);
  return integrate_gaps(copy, frame, pad, options, ws);
}

PadContact contact_from_quadric(const Quadric& quadric, const PadFrame& frame,
                                const PadSpec& pad, const ContactOptions& options) {
  validate_all(frame, pad, options);
  validate_quadric("contact_from_quadric: quadric", quadric);
  Workspace& ws = workspace();
  const GridGeom G(pad, options.grid);
  const int N = G.nodes();
  const double backoff = options.backoff;
  const QuadricOnPad q(quadric, frame.origin - backoff * frame.n, frame);
  double* const gaps = scratch(ws.gaps, N);
  double* const t0 = scratch(ws.roots, 2 * kBlockRows * (G.n + 1));
  double* const t1 = t0 + kBlockRows * (G.n + 1);
  for_blocks(ws, G, [&](int q0, int m, const double* x, const double* y) {
    q.roots(x, y, m, t0, t1);
    for (int k = 0; k < m; ++k) gaps[q0 + k] = nearest_ahead(t0[k], t1[k]) - backoff;
  });
  return integrate_gaps(gaps, frame, pad, options, ws);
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
  const int N = G.nodes();
  const Eigen::Vector3d o0 = frame.origin - options.backoff * frame.n;
  const QuadricOnPad q1(c.first, o0, frame), q2(c.second, o0, frame);
  // Side of the cutting plane along the ray: s0 + sx x + sy y + sn t.
  const Eigen::Vector3d& m = c.plane_normal;
  const double s0 = m.dot(o0 - c.plane_point), sx = m.dot(frame.u), sy = m.dot(frame.v),
               sn = m.dot(frame.n);
  double* const gaps = scratch(ws.gaps, N);
  const int block = kBlockRows * (G.n + 1);
  double* const r1 = scratch(ws.roots, 4 * block);  // quadric 1's two roots per node, then 2's
  double* const r2 = r1 + 2 * block;
  for_blocks(ws, G, [&](int q0, int nodes, const double* x, const double* y) {
    q1.roots(x, y, nodes, r1, r1 + block);
    q2.roots(x, y, nodes, r2, r2 + block);
    for (int k = 0; k < nodes; ++k) {
      // The nearest root t >= 0 that lies on its own quadric's side of the plane.
      const double side0 = s0 + sx * x[k] + sy * y[k];
      double best = kNaN;
      for (int which = 0; which < 2; ++which)
        for (int r = 0; r < 2; ++r) {
          const double t = (which == 0 ? r1 : r2)[r * block + k];
          if (!(t >= 0.0) || t >= best) continue;
          const bool first_side = side0 + sn * t <= 0.0;
          if (first_side == (which == 0)) best = t;
        }
      gaps[q0 + k] = best - options.backoff;
    }
  });
  return integrate_gaps(gaps, frame, pad, options, ws);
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
  const int N = G.nodes(), np = static_cast<int>(patches.size());
  const double backoff = options.backoff;
  const Eigen::Vector3d o0 = frame.origin - backoff * frame.n;
  std::vector<QuadricOnPad>& qs = ws.patch_rays;
  std::vector<PatchBounds>& bounds = ws.patch_bounds;
  qs.clear();
  bounds.clear();
  for (const QuadricPatch& p : patches) {
    qs.emplace_back(p.quadric, o0, frame);
    bounds.emplace_back(p, o0, frame, G);
  }
  double* const gaps = scratch(ws.gaps, N);
  // A few rows of nodes at a time (their buffers stay in the first-level cache; a face of a
  // patch's box is tested only in the blocks it may cut): per patch its roots at the block's
  // nodes, the nearer first; the best root so far at each node (+inf: none; -1: a root within
  // the margin of a bound of its patch); the farther roots where they are needed.
  const int block = kBlockRows * (G.n + 1);
  double* const roots = scratch(ws.roots, static_cast<std::size_t>(4 * np + 2) * block);
  auto near_of = [&](int k) { return roots + static_cast<std::size_t>(2 * k) * block; };
  double* const best = near_of(np);
  double* const far_needed = best + block;
  double* const tests = far_needed + block;
  for_blocks(ws, G, [&](int q0, int m, const double* x, const double* y) {
    double* const gap = gaps + q0;
    for (int k = 0; k < np; ++k) qs[k].roots<true>(x, y, m, near_of(k), near_of(k) + block);
    Faces faces;
    if (np == 1) {
      // One patch that every root ahead here lies on beyond doubt (the common case: a pad
      // well inside its surface): the nearer root if it is ahead, else the farther one.
      const double* const near = near_of(0);
      const double* const far = near + block;
      const PatchBounds& b = bounds[0];
      if (b.faces(x, y, near, m, faces) != PatchBounds::kPerNode &&
          b.faces(x, y, far, m, faces) != PatchBounds::kPerNode) {
        for (int q = 0; q < m; ++q) {
          const double tn = near[q], tf = far[q];
          const double g_far = tf >= 0.0 ? tf - backoff : kNaN;
          gap[q] = tn >= 0.0 ? tn - backoff : g_far;
        }
        return;
      }
    }
    // The nearest root t >= 0 on any patch that lies on that patch: per patch the nearer root
    // when it is ahead and on the patch, else the farther one when it is. Each root tested
    // gives t (ahead, on the patch), +inf (not ahead, or off it) or -1 (within the margin):
    // first the nearer roots of every patch (on_near), then the farther ones of a patch where
    // its nearer one is not taken and no patch's nearer root taken is nearer (on_far: +inf
    // elsewhere; in a constriction few are left: blocks of nodes without any are skipped).
    auto on_near = [&](int k) { return tests + static_cast<std::size_t>(2 * k) * block; };
    auto on_far = [&](int k) { return on_near(k) + block; };
    auto test = [&](const PatchBounds& b, const double* t, double* v) {
      switch (b.faces(x, y, t, m, faces)) {
        case PatchBounds::kNoneAhead:
          std::fill_n(v, m, kInf);
          break;
        case PatchBounds::kAllOn:
          roots_ahead(t, v, m);
          break;
        case PatchBounds::kPerNode:
          kTestRoots[faces.count](faces, b.mu0, b.mu1, x, y, t, v, m);
          break;
      }
    };
    for (int k = 0; k < np; ++k) test(bounds[k], near_of(k), on_near(k));
    std::copy_n(on_near(0), m, best);  // the least taken nearer root
    for (int k = 1; k < np; ++k) {
      const double* const v = on_near(k);
      for (int q = 0; q < m; ++q) {
        const double vq = v[q], b0 = best[q];
        best[q] = vq < b0 ? vq : b0;
      }
    }
    for (int k = 0; k < np; ++k) {
      const double* const far = near_of(k) + block;
      const double* const v = on_near(k);
      for (int q = 0; q < m; ++q) {  // (loads first, a comparison per select: vectorised)
        const double vq = v[q], f = far[q], b0 = best[q];
        const double needed = vq >= kInf ? f : kNaN;
        far_needed[q] = f > b0 ? kNaN : needed;
      }
      test(bounds[k], far_needed, on_far(k));
    }
    // In the order of the plain formulation, so that of two roots equal (+0 and -0) the same
    // is kept: patch by patch, the nearer root, then the farther one.
    std::fill_n(best, m, kInf);
    for (int k = 0; k < np; ++k) {
      const double* const vn = on_near(k);
      const double* const vf = on_far(k);
      for (int q = 0; q < m; ++q) {
        const double a = vn[q], c = vf[q], b0 = best[q];
        const double b1 = a < b0 ? a : b0;
        best[q] = c < b1 ? c : b1;  // -1 stays: no root is < 0
      }
    }
    for (int q = 0; q < m; ++q) {
      const double t = best[q];
      gap[q] = t < kInf ? t - backoff : kNaN;
    }
    // A root within the margin of a bound: that node as patch_contains decides it.
    for (int q = least(best, m) < 0.0 ? 0 : m; q < m; ++q) {
      if (!(best[q] < 0.0)) continue;
      const Eigen::Vector3d o = o0 + x[q] * frame.u + y[q] * frame.v;
      double t_best = kNaN;
      for (int k = 0; k < np; ++k)
        for (const double t : {near_of(k)[q], near_of(k)[block + q]})
          if (t >= 0.0 && !(t >= t_best) && patch_contains(patches[k], o + t * frame.n)) {
            t_best = t;
            break;
          }
      gap[q] = t_best - backoff;
    }
  });
  return integrate_gaps(gaps, frame, pad, options, ws);
}

namespace {

// The mesh pressed by the pad: per triangle of `tris` its vertices in pad
// coordinates (x along u, y along v, z along n from the origin), the bounding-box test against
// the footprint column, then Moller-Trumbore at the grid nodes it covers.
void mesh_gaps(const Mesh& mesh, const std::vector<int>& tris, const PadFrame& frame, const GridGeom& G, double zmin,
               double* gaps, VertexCache& vc) {
  const double eps = 1e-12;
  vc.start(mesh.vertices.size());
  auto vertex = [&](int i) -> const Eigen::Vector3d& {
    if (vc.stamp[i] != vc.now) {
      const Eigen::Vector3d r = mesh.vertices[i] - frame.origin;
      const Eigen::Vector3d q(r.dot(frame.u), r.dot(frame.v), r.dot(frame.n));
      vc.p[i] = q;
      vc.code[i] = static_cast<unsigned char>((q.x() < -G.w / 2 ? 1u : 0u) | (q.x() > G.w / 2 ? 2u : 0u) |
                                              (q.y() < -G.l / 2 ? 4u : 0u) | (q.y() > G.l / 2 ? 8u : 0u) |
                                              (q.z() < zmin ? 16u : 0u));
      vc.stamp[i] = vc.now;
    }
    return vc.p[i];
  };
  for (const int f : tris) {
    const Eigen::Vector3i& tri = mesh.triangles[f];
    const Eigen::Vector3d& p0 = vertex(tri[0]);
    const Eigen::Vector3d& p1 = vertex(tri[1]);
    const Eigen::Vector3d& p2 = vertex(tri[2]);
    if (vc.code[tri[0]] & vc.code[tri[1]] & vc.code[tri[2]]) continue;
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
}


}  // namespace

// Both calls: the gaps of the listed triangles, then the integration.
static PadContact contact_from_triangles(const Mesh& mesh, const std::vector<int>& tris, const PadFrame& frame,
                                  const PadSpec& pad, const ContactOptions& options, Workspace& ws) {
  const GridGeom G(pad, options.grid);
  double* const gaps = scratch(ws.gaps, G.nodes());
  std::fill_n(gaps, G.nodes(), kNaN);
  mesh_gaps(mesh, tris, frame, G, -options.backoff, gaps, ws.vertices);
  return integrate_gaps(gaps, frame, pad, options, ws);
}

PadContact contact_from_mesh(const Mesh& mesh, const PadFrame& frame, const PadSpec& pad,
                             const ContactOptions& options) {
  validate_all(frame, pad, options);
  Workspace& ws = workspace();
  ws.column.resize(mesh.triangles.size());
  std::iota(ws.column.begin(), ws.column.end(), 0);  // every triangle
  return contact_from_triangles(mesh, ws.column, frame, pad, options, ws);
}

MeshContactIndex::MeshContactIndex(const Mesh& mesh) : mesh_(&mesh) {
  const int n = static_cast<int>(mesh.triangles.size());
  std::vector<Eigen::Vector3d> tlo(n), thi(n);
  order_.resize(n);
  for (int t = 0; t < n; ++t) {
    const Eigen::Vector3i& tri = mesh.triangles[t];
    tlo[t] = mesh.vertices[tri[0]].cwiseMin(mesh.vertices[tri[1]]).cwiseMin(mesh.vertices[tri[2]]);
    thi[t] = mesh.vertices[tri[0]].cwiseMax(mesh.vertices[tri[1]]).cwiseMax(mesh.vertices[tri[2]]);
    order_[t] = t;
  }
  nodes_.reserve(n / 2 + 2);
  if (n > 0) build(0, n, tlo, thi);
}

int MeshContactIndex::build(int first, int count, std::vector<Eigen::Vector3d>& tlo,
                            std::vector<Eigen::Vector3d>& thi) {
  const int id = static_cast<int>(nodes_.size());
  nodes_.push_back(Node{});
  Eigen::Vector3d lo = tlo[order_[first]], hi = thi[order_[first]];
  for (int k = first + 1; k < first + count; ++k) {
    lo = lo.cwiseMin(tlo[order_[k]]);
    hi = hi.cwiseMax(thi[order_[k]]);
  }
  nodes_[id].lo = lo;
  nodes_[id].hi = hi;
  if (count <= 8) {
    nodes_[id].first = first;
    nodes_[id].count = count;
    return id;
  }
  int axis = 0;
  (hi - lo).maxCoeff(&axis);
  const int mid = first + count / 2;
  std::nth_element(order_.begin() + first, order_.begin() + mid, order_.begin() + first + count, [&](int a, int b) {
    const double ca = tlo[a][axis] + thi[a][axis], cb = tlo[b][axis] + thi[b][axis];
    return ca < cb || (ca == cb && a < b);
  });
  const int left = build(first, mid - first, tlo, thi);
  const int right = build(mid, first + count - mid, tlo, thi);
  nodes_[id].left = left;
  nodes_[id].right = right;
  return id;
}

void MeshContactIndex::column(const PadFrame& frame, double hw, double hl, double zmin, std::vector<int>* out) const {
  // (In the tree's order: the nearest hit does not depend on it.)
  if (nodes_.empty()) return;
  int stack[128];  // a depth-first walk holds at most depth + 1 nodes; a median split of 2^31 triangles is 29 deep
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& nd = nodes_[stack[--top]];
    // The box in pad coordinates: its centre and half extents along u, v, n (a box of the
    // same corners' bounds); outside the column when beyond one of its sides.
    const Eigen::Vector3d c = 0.5 * (nd.lo + nd.hi) - frame.origin, h = 0.5 * (nd.hi - nd.lo);
    const double cx = c.dot(frame.u), cy = c.dot(frame.v), cz = c.dot(frame.n);
    const double ex = h.dot(frame.u.cwiseAbs()), ey = h.dot(frame.v.cwiseAbs()), ez = h.dot(frame.n.cwiseAbs());
    // (with a margin for rounding: the per-triangle test decides exactly)
    const double m = 1e-9 * (1.0 + h.norm() + c.norm());
    if (cx - ex > hw + m || cx + ex < -hw - m || cy - ey > hl + m || cy + ey < -hl - m || cz + ez < zmin - m)
      continue;
    if (nd.left < 0) {
      out->insert(out->end(), order_.begin() + nd.first, order_.begin() + nd.first + nd.count);
    } else {
      stack[top++] = nd.right;
      stack[top++] = nd.left;
    }
  }
}

PadContact contact_from_mesh(const MeshContactIndex& index, const PadFrame& frame, const PadSpec& pad,
                             const ContactOptions& options) {
  validate_all(frame, pad, options);
  Workspace& ws = workspace();
  ws.column.clear();
  index.column(frame, pad.width / 2, pad.length / 2, -options.backoff, &ws.column);
  return contact_from_triangles(index.mesh(), ws.column, frame, pad, options, ws);
}

}  // namespace quadgrasp
