// The grid integration (pad_contact.cpp, whose rays and cells are computed many nodes at a
// time, with tests of a patch's bounds decided without patch_contains where that is beyond
// doubt) against a plain node-by-node formulation of the same method written here: per node
// the roots by the same polynomial in the node's coordinates and the nearest one ahead that
// QuadricPatch::contains accepts; per node the signed pressure; per cell the four triangles,
// clipped one by one; the regions by a union-find over the nodes. The results must be the
// same bit for bit (e_n and the region areas, which are summed in another order, to 1e-12).
// Random pads on random quadrics of every kind (CC2 saddles with two regions included), on
// one unbounded patch, on patches whose box cuts the pad (faces through nodes too), on two
// quadrics split by a plane (a constriction), pads pressed in deeper than the ray's backoff,
// roots too far to bound, and bounds that are not finite.
#include "contact/contact.hpp"
#include "testing/shapes.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace quadgrasp {
namespace {

using Eigen::Vector3d;
using testing::uniform;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// ---- The reference formulation ----

struct Grid {
  int n;
  double w, l, hx, hy;
  Grid(const PadSpec& pad, int cells)
      : n(cells), w(pad.width), l(pad.length), hx(pad.width / cells), hy(pad.length / cells) {}
  double x(int i) const { return -w / 2 + i * hx; }
  double y(int j) const { return -l / 2 + j * hy; }
  int id(int i, int j) const { return j * (n + 1) + i; }
};

// f(o0 + x u + y v + t n) = qa t^2 + B(x, y) t + C(x, y).
struct Poly {
  double qa, qb0, qbx, qby, c0, cx, cy, cxx, cxy, cyy;
  Poly(const Quadric& q, const Vector3d& o0, const PadFrame& f) {
    const Vector3d An = q.A * f.n, Au = q.A * f.u, Av = q.A * f.v;
    const Vector3d grad0 = q.gradient(o0);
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
  // The two roots along the ray of node (x, y), NaN where there is none.
  void roots(double x, double y, double& t0, double& t1) const {
    const double b = qb0 + qbx * x + qby * y;
    const double c = c0 + cx * x + cy * y + cxx * x * x + cxy * x * y + cyy * y * y;
    t0 = t1 = kNaN;
    if (qa == 0.0) {
      if (b != 0.0) t0 = -c / b;
      return;
    }
    const double disc = b * b - 4.0 * qa * c;
    if (!(disc >= 0.0)) return;
    const double h = -0.5 * (b + std::copysign(std::sqrt(disc), b));
    t0 = h / qa;
    t1 = c / h;
  }
};

std::vector<double> ref_gaps_patches(const std::vector<QuadricPatch>& patches, const PadFrame& f,
                                     const PadSpec& pad, const ContactOptions& o) {
  const Grid G(pad, o.grid);
  const Vector3d o0 = f.origin - o.backoff * f.n;
  std::vector<Poly> polys;
  for (const QuadricPatch& p : patches) polys.emplace_back(p.quadric, o0, f);
  std::vector<double> gaps((G.n + 1) * (G.n + 1));
  for (int j = 0; j <= G.n; ++j)
    for (int i = 0; i <= G.n; ++i) {
      const double x = G.x(i), y = G.y(j);
      const Vector3d origin = o0 + x * f.u + y * f.v;
      double best = kNaN;
      for (std::size_t k = 0; k < patches.size(); ++k) {
        double near, far;
        polys[k].roots(x, y, near, far);
        if (far < near) std::swap(near, far);
        for (const double t : {near, far})
          if (t >= 0.0 && !(t >= best) && patches[k].contains(origin + t * f.n)) {
            best = t;
            break;
          }
      }
      gaps[G.id(i, j)] = best - o.backoff;
    }
  return gaps;
}

std::vector<double> ref_gaps_quadric(const Quadric& q, const PadFrame& f, const PadSpec& pad,
                                     const ContactOptions& o) {
  const Grid G(pad, o.grid);
  const Poly poly(q, f.origin - o.backoff * f.n, f);
  std::vector<double> gaps((G.n + 1) * (G.n + 1));
  for (int j = 0; j <= G.n; ++j)
    for (int i = 0; i <= G.n; ++i) {
      double t0, t1;
      poly.roots(G.x(i), G.y(j), t0, t1);
      double best = t0 >= 0.0 ? t0 : kNaN;  // the first root ahead, the second if nearer
      if (t1 >= 0.0 && !(t1 >= best)) best = t1;
      gaps[G.id(i, j)] = best - o.backoff;
    }
  return gaps;
}

std::vector<double> ref_gaps_constriction(const Constriction& c, const PadFrame& f,
                                          const PadSpec& pad, const ContactOptions& o) {
  const Grid G(pad, o.grid);
  const Vector3d o0 = f.origin - o.backoff * f.n;
  const Poly p1(c.first, o0, f), p2(c.second, o0, f);
  const Vector3d& m = c.plane_normal;
  const double s0 = m.dot(o0 - c.plane_point), sx = m.dot(f.u), sy = m.dot(f.v), sn = m.dot(f.n);
  std::vector<double> gaps((G.n + 1) * (G.n + 1));
  for (int j = 0; j <= G.n; ++j)
    for (int i = 0; i <= G.n; ++i) {
      double r[2][2];
      p1.roots(G.x(i), G.y(j), r[0][0], r[0][1]);
      p2.roots(G.x(i), G.y(j), r[1][0], r[1][1]);
      const double side0 = s0 + sx * G.x(i) + sy * G.y(j);
      double best = kNaN;
      for (int which = 0; which < 2; ++which)
        for (int k = 0; k < 2; ++k) {
          const double t = r[which][k];
          if (!(t >= 0.0) || t >= best) continue;
          if ((side0 + sn * t <= 0.0) == (which == 0)) best = t;
        }
      gaps[G.id(i, j)] = best - o.backoff;
    }
  return gaps;
}

struct Acc {
  double area = 0, force = 0, fx = 0, fy = 0, fss = 0;
};

void add_triangle(Acc& a, const double x[3], const double y[3], const double s[3]) {
  const double area =
      0.5 * std::abs((x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0]));
  const double S = s[0] + s[1] + s[2];
  a.area += area;
  a.force += area * S / 3.0;
  a.fx += area / 12.0 * (s[0] * x[0] + s[1] * x[1] + s[2] * x[2] + S * (x[0] + x[1] + x[2]));
  a.fy += area / 12.0 * (s[0] * y[0] + s[1] * y[1] + s[2] * y[2] + S * (y[0] + y[1] + y[2]));
  a.fss += area / 12.0 * (s[0] * s[0] + s[1] * s[1] + s[2] * s[2] + S * S);
}

void add_clipped(Acc& a, const double x[3], const double y[3], const double s[3]) {
  int pos[3], neg[3], np = 0, nn = 0;
  for (int i = 0; i < 3; ++i) (s[i] > 0.0 ? pos[np++] : neg[nn++]) = i;
  if (np == 0) return;
  if (np == 3) return add_triangle(a, x, y, s);
  auto cut = [&](int i, int j, double& cx, double& cy) {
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
    return add_triangle(a, tx, ty, ts);
  }
  const int p = pos[0], q = pos[1], m = neg[0];
  double qmx, qmy, pmx, pmy;
  cut(q, m, qmx, qmy);
  cut(p, m, pmx, pmy);
  const double tx1[3] = {x[p], x[q], qmx}, ty1[3] = {y[p], y[q], qmy}, ts1[3] = {s[p], s[q], 0.0};
  add_triangle(a, tx1, ty1, ts1);
  const double tx2[3] = {x[p], qmx, pmx}, ty2[3] = {y[p], qmy, pmy}, ts2[3] = {s[p], 0.0, 0.0};
  add_triangle(a, tx2, ty2, ts2);
}

double refined_min_gap(const std::vector<double>& g, const Grid& G, int kmin, double jump) {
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

struct Nodes {  // union-find over the grid's nodes
  std::vector<int> parent;
  explicit Nodes(int count) : parent(count) {
    for (int k = 0; k < count; ++k) parent[k] = k;
  }
  int find(int k) {
    while (parent[k] != k) k = parent[k] = parent[parent[k]];
    return k;
  }
  void unite(int a, int b) { parent[find(a)] = find(b); }
};

PadContact ref_integrate(const std::vector<double>& gaps, const PadFrame& frame,
                         const PadSpec& pad, const ContactOptions& o) {
  const Grid G(pad, o.grid);
  const int n = G.n, n1 = n + 1, N = n1 * n1;
  const double d = o.depth, k = o.stiffness;
  PadContact out;
  out.normal_O = frame.n;
  out.grid.nx = out.grid.ny = n;
  out.grid.width = pad.width;
  out.grid.length = pad.length;
  out.grid.pressure.assign(N, 0.0);
  int kmin = -1;
  for (int q = 0; q < N; ++q) {
    if (!std::isfinite(gaps[q])) {
      ++out.misses;
      continue;
    }
    if (kmin < 0 || gaps[q] < gaps[kmin]) kmin = q;
  }
  if (kmin < 0) return out;
  const double g_min = refined_min_gap(gaps, G, kmin, d);
  out.gap_min = g_min;
  std::vector<double> sigma(N);
  Nodes regions(N);
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const int q = G.id(i, j);
      sigma[q] = std::isfinite(gaps[q]) ? k * (d - (gaps[q] - g_min)) : -k * d;
      if (sigma[q] > 0) out.grid.pressure[q] = sigma[q];
      if (!(sigma[q] > 0)) continue;
      if (i > 0 && sigma[q - 1] > 0) regions.unite(q, q - 1);
      if (j > 0 && sigma[q - n1] > 0) regions.unite(q, q - n1);
    }
  Acc total;
  std::vector<double> cell_f, cell_x, cell_y;
  std::vector<std::pair<int, double>> shares;  // contact area by node, for the regions
  const double X = G.hx / 2, Y = G.hy / 2, cell_area = G.hx * G.hy;
  const double cxr[4] = {-X, X, X, -X}, cyr[4] = {-Y, -Y, Y, Y};
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const int id[4] = {G.id(i, j), G.id(i + 1, j), G.id(i + 1, j + 1), G.id(i, j + 1)};
      const double s[4] = {sigma[id[0]], sigma[id[1]], sigma[id[2]], sigma[id[3]]};
      if (!(s[0] > 0 || s[1] > 0 || s[2] > 0 || s[3] > 0)) continue;
      const double sum = s[0] + s[1] + s[2] + s[3];
      const double sc = 0.25 * sum;
      Acc cell;
      if (s[0] > 0 && s[1] > 0 && s[2] > 0 && s[3] > 0) {
        cell.area = cell_area;
        cell.force = cell_area / 4 * sum;
        cell.fx = X * X * Y / 3 * (s[1] + s[2] - s[0] - s[3]);
        cell.fy = X * Y * Y / 3 * (s[2] + s[3] - s[0] - s[1]);
        const double t0 = s[0] + s[1] + sc, t1 = s[1] + s[2] + sc, t2 = s[2] + s[3] + sc,
                     t3 = s[3] + s[0] + sc;
        const double sq = 4 * sc * sc + 2 * s[0] * s[0] + 2 * s[1] * s[1] + 2 * s[2] * s[2] +
                          2 * s[3] * s[3];
        cell.fss = cell_area / 48 * (sq + (t0 * t0 + t1 * t1 + t2 * t2 + t3 * t3));
        shares.emplace_back(id[0], cell_area);
      } else {
        int any_pos = -1;
        for (int c = 0; c < 4; ++c)
          if (s[c] > 0) any_pos = id[c];
        if (sc > 0)
          for (int c = 0; c < 4; ++c)
            if (s[c] > 0) regions.unite(id[c], any_pos);
        for (int c = 0; c < 4; ++c) {
          const int c2 = (c + 1) % 4;
          const double tx[3] = {cxr[c], cxr[c2], 0.0}, ty[3] = {cyr[c], cyr[c2], 0.0};
          const double ts[3] = {s[c], s[c2], sc};
          const double before = cell.area;
          add_clipped(cell, tx, ty, ts);
          const double added = cell.area - before;
          const int owner = s[c] > 0 ? id[c] : s[c2] > 0 ? id[c2] : any_pos;
          if (added > 0) shares.emplace_back(owner, added);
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
  for (std::size_t c = 0; c < cell_f.size(); ++c) {
    const double dx = cell_x[c] - out.centroid_P.x(), dy = cell_y[c] - out.centroid_P.y();
    moment += cell_f[c] * std::sqrt(dx * dx + dy * dy);
  }
  out.e_n = moment / total.force;
  const double z = g_min + d - total.fss / (k * total.force);
  out.centroid_O = frame.origin + out.centroid_P.x() * frame.u + out.centroid_P.y() * frame.v +
                   z * frame.n;
  std::vector<double> area(N, 0.0);
  for (const auto& [node, a] : shares) area[regions.find(node)] += a;
  for (int q = 0; q < N; ++q)
    if (area[q] > 0) out.region_areas.push_back(area[q]);
  std::sort(out.region_areas.begin(), out.region_areas.end(), std::greater<double>());
  out.regions = static_cast<int>(out.region_areas.size());
  return out;
}

// ---- Comparison ----

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// Every output field bit for bit (e_n and the region areas to 1e-12); returns the count of
// mismatches.
int compare(const PadContact& got, const PadContact& want, const std::string& what) {
  int bad = 0;
  auto check = [&](bool ok, const char* field) {
    if (!ok) {
      ADD_FAILURE() << what << ": " << field << " differs";
      ++bad;
    }
  };
  check(got.status == want.status, "status");
  check(same_bits(got.area, want.area), "area");
  check(same_bits(got.force, want.force), "force");
  // e_n: the same cells' sum, but in four lanes and without the per-cell centroid (see
  // integrate_gaps), so to rounding rather than bit for bit: 1e-12 of the pad's size (an e_n
  // near 0, a symmetric contact, is a difference of nearly equal moments).
  check(std::abs(got.e_n - want.e_n) <= 1e-12 * (want.grid.width + want.grid.length), "e_n");
  check(same_bits(got.gap_min, want.gap_min), "gap_min");
  for (int a = 0; a < 2; ++a) check(same_bits(got.centroid_P[a], want.centroid_P[a]), "centroid_P");
  for (int a = 0; a < 3; ++a) {
    check(same_bits(got.centroid_O[a], want.centroid_O[a]), "centroid_O");
    check(same_bits(got.normal_O[a], want.normal_O[a]), "normal_O");
  }
  check(got.misses == want.misses, "misses");
  check(got.regions == want.regions, "regions");
  check(got.grid.nx == want.grid.nx && got.grid.ny == want.grid.ny, "grid size");
  check(got.grid.pressure.size() == want.grid.pressure.size(), "pressure size");
  if (got.grid.pressure.size() == want.grid.pressure.size())
    for (std::size_t q = 0; q < got.grid.pressure.size(); ++q)
      if (!same_bits(got.grid.pressure[q], want.grid.pressure[q])) {
        check(false, "pressure");
        break;
      }
  check(got.region_areas.size() == want.region_areas.size(), "region_areas size");
  if (got.region_areas.size() == want.region_areas.size())
    for (std::size_t r = 0; r < got.region_areas.size(); ++r)
      check(std::abs(got.region_areas[r] - want.region_areas[r]) <= 1e-12 * want.region_areas[r],
            "region area");
  return bad;
}

// ---- Random cases ----

Quadric transformed(const Quadric& q, const Eigen::Isometry3d& X) {  // f(X^-1 p)
  const Eigen::Matrix3d R = X.linear();
  const Vector3d t = X.translation();
  Quadric o;
  o.A = R * q.A * R.transpose();
  const Vector3d Rb = R * q.b;
  o.b = -2 * o.A * t + Rb;
  o.c = t.dot(o.A * t) - Rb.dot(t) + q.c;
  return o;
}

// A quadric of one of the kinds, in its canonical pose: the surface passes through the origin
// with its normal along -z there (the pad, below, looks up +z).
Quadric canonical(int kind, std::mt19937_64& rng) {
  Quadric q;
  const double r1 = uniform(rng, 0.01, 0.08), r2 = uniform(rng, 0.01, 0.08);
  switch (kind) {
    case 0:  // sphere / ellipsoid: centre above the origin
      q.A.diagonal() << 1 / (r1 * r1), 1 / (r2 * r2), 1 / (r1 * r1);
      q.b = Vector3d(0, 0, -2 * r1 / (r1 * r1));
      break;
    case 1:  // cylinder along y
      q.A.diagonal() << 1 / (r1 * r1), 0, 1 / (r1 * r1);
      q.b = Vector3d(0, 0, -2 / r1);
      break;
    case 2:  // paraboloid z = x^2 / 2r1 + y^2 / 2r2
      q.A.diagonal() << 0.5 / r1, 0.5 / r2, 0;
      q.b = Vector3d(0, 0, -1);
      break;
    case 3:  // saddle z = x^2 / 2r1 - y^2 / 2r2 (CC2: two regions when pressed)
      q.A.diagonal() << 0.5 / r1, -0.5 / r2, 0;
      q.b = Vector3d(0, 0, -1);
      break;
    case 4:  // hyperboloid of one sheet around y (a neck), its waist at the origin
      q.A.diagonal() << 1 / (r1 * r1), -1 / (r2 * r2), 1 / (r1 * r1);
      q.b = Vector3d(0, 0, -2 / r1);
      break;
    case 5:  // plane z = 0 (no t^2 term along most rays: the linear root)
      q.b = Vector3d(0, 0, -1);
      break;
    case 6: {  // cone x^2 + (z - r1)^2 = 0.2 (y - y0)^2 around y, through the origin
      const double y0 = r1 / std::sqrt(0.2);
      q.A.diagonal() << 1, -0.2, 1;
      q.b = Vector3d(0, 0.4 * y0, -2 * r1);
      q.c = r1 * r1 - 0.2 * y0 * y0;
      break;
    }
    default: {  // random symmetric A through the origin with gradient -z there
      Eigen::Matrix3d M = Eigen::Matrix3d::Random() * uniform(rng, 1, 60);
      q.A = 0.5 * (M + M.transpose());
      q.b = Vector3d(0, 0, -1);
      break;
    }
  }
  return q;
}

struct Case {
  PadFrame frame;
  PadSpec pad;
  ContactOptions options;
};

// A pad below the origin looking up, tilted, pressed or not yet touching, moved with the
// quadric by X.
Case random_case(std::mt19937_64& rng, const Eigen::Isometry3d& X) {
  Case c;
  c.pad = {uniform(rng, 0.006, 0.03), uniform(rng, 0.006, 0.05)};
  const int grids[] = {2, 3, 6, 7, 24, 32, 32, 32, 40};
  c.options.grid = grids[rng() % 9];
  c.options.depth = uniform(rng, 0.0005, 0.004);
  c.options.backoff = rng() % 5 == 0 ? uniform(rng, 0.0, 0.002) : 0.02;
  const Eigen::Matrix3d tilt =
      (Eigen::AngleAxisd(uniform(rng, -0.4, 0.4), Vector3d::UnitX()) *
       Eigen::AngleAxisd(uniform(rng, -0.4, 0.4), Vector3d::UnitY()) *
       Eigen::AngleAxisd(uniform(rng, -3.2, 3.2), Vector3d::UnitZ()))
          .toRotationMatrix();
  const Vector3d origin(uniform(rng, -0.005, 0.005), uniform(rng, -0.005, 0.005),
                        -uniform(rng, -0.006, 0.004));  // up to 6 mm inside
  c.frame = {X * origin, X.linear() * tilt.col(0), X.linear() * tilt.col(1),
             X.linear() * tilt.col(2)};
  return c;
}

// A box around the contact, in axes turned from the pad's, that may cut the pad, with faces
// through grid nodes on request (axes along the pad's u, v and the box's lo/hi at nodes).
QuadricPatch boxed(const Quadric& q, std::mt19937_64& rng, const Eigen::Isometry3d& X,
                   const Case& c, bool through_nodes) {
  QuadricPatch p;
  p.quadric = q;
  if (through_nodes) {
    p.center = c.frame.origin;
    p.axes.col(0) = c.frame.u;
    p.axes.col(1) = c.frame.v;
    p.axes.col(2) = c.frame.n;
    const double hx = c.pad.width / c.options.grid, hy = c.pad.length / c.options.grid;
    const int i = static_cast<int>(rng() % (c.options.grid + 1)),
              j = static_cast<int>(rng() % (c.options.grid + 1));
    p.lo = Vector3d(-c.pad.width / 2 + i * hx, -1, -1);
    p.hi = Vector3d(1, -c.pad.length / 2 + j * hy, 1);
    return p;
  }
  const Eigen::Matrix3d R =
      (Eigen::AngleAxisd(uniform(rng, -3.2, 3.2), Vector3d::UnitZ()) *
       Eigen::AngleAxisd(uniform(rng, -0.5, 0.5), Vector3d::UnitX()))
          .toRotationMatrix();
  p.center = X * Vector3d(uniform(rng, -0.01, 0.01), uniform(rng, -0.01, 0.01),
                          uniform(rng, -0.002, 0.004));
  p.axes = X.linear() * R;
  p.lo = -Vector3d(uniform(rng, 0.002, 0.02), uniform(rng, 0.002, 0.03), uniform(rng, 0.001, 0.01));
  p.hi = Vector3d(uniform(rng, 0.002, 0.02), uniform(rng, 0.002, 0.03), uniform(rng, 0.001, 0.01));
  return p;
}

TEST(PadContactReference, PatchesMatchTheNodeByNodeFormulationBitForBit) {
  std::mt19937_64 rng(20240611);
  int cases = 0, contacts = 0, two_regions = 0, bad = 0;
  for (int it = 0; it < 1500 && bad < 20; ++it) {
    const Eigen::Isometry3d X = testing::random_pose(rng, 0.2);
    const Quadric q1 = transformed(canonical(static_cast<int>(rng() % 8), rng), X);
    const Case c = random_case(rng, X);
    std::vector<QuadricPatch> patches;
    const int layout = static_cast<int>(rng() % 6);
    if (layout == 0) {  // one unbounded patch
      patches.push_back({});
      patches[0].quadric = q1;
    } else if (layout <= 2) {  // one bounded patch, its box cutting the pad or not
      patches.push_back(boxed(q1, rng, X, c, layout == 2));
    } else {  // two quadrics split by a plane through the pad (a constriction), boxed or not
      const Quadric q2 = transformed(canonical(static_cast<int>(rng() % 8), rng), X);
      const Vector3d m = X.linear() *
                         Eigen::AngleAxisd(uniform(rng, -3.2, 3.2), Vector3d::UnitZ()) *
                         Vector3d(1, 0, uniform(rng, -0.3, 0.3)).normalized();
      const Vector3d point =
          X * Vector3d(uniform(rng, -0.004, 0.004), uniform(rng, -0.004, 0.004), 0);
      for (int k = 0; k < 2; ++k) {
        QuadricPatch p =
            layout == 3 ? QuadricPatch{} : boxed(k == 0 ? q1 : q2, rng, X, c, layout == 5);
        p.quadric = k == 0 ? q1 : q2;
        p.has_plane = true;
        p.plane_point = point;
        p.plane_normal = k == 0 ? m : Vector3d(-m);
        patches.push_back(p);
      }
    }
    const std::string what = "case " + std::to_string(it) + " layout " + std::to_string(layout) +
                             " grid " + std::to_string(c.options.grid);
    const PadContact got = contact_from_patches(patches, c.frame, c.pad, c.options);
    const PadContact want = ref_integrate(ref_gaps_patches(patches, c.frame, c.pad, c.options),
                                          c.frame, c.pad, c.options);
    bad += compare(got, want, what);
    ++cases;
    contacts += want.status == ContactStatus::kOk;
    two_regions += want.regions >= 2;
  }
  std::printf("  %d cases, %d with contact, %d with two or more regions\n", cases, contacts,
              two_regions);
  EXPECT_GT(contacts, cases / 3);
  EXPECT_GT(two_regions, 20);
}

TEST(PadContactReference, QuadricConstrictionAndGapsMatchTheNodeByNodeFormulation) {
  std::mt19937_64 rng(7);
  int bad = 0;
  for (int it = 0; it < 600 && bad < 20; ++it) {
    const Eigen::Isometry3d X = testing::random_pose(rng, 0.2);
    const Quadric q1 = transformed(canonical(static_cast<int>(rng() % 8), rng), X);
    const Quadric q2 = transformed(canonical(static_cast<int>(rng() % 8), rng), X);
    const Case c = random_case(rng, X);
    const std::string what = "case " + std::to_string(it);
    bad += compare(contact_from_quadric(q1, c.frame, c.pad, c.options),
                   ref_integrate(ref_gaps_quadric(q1, c.frame, c.pad, c.options), c.frame, c.pad,
                                 c.options),
                   what + " quadric");
    Constriction k;
    k.first = q1;
    k.second = q2;
    k.plane_point = X * Vector3d(uniform(rng, -0.004, 0.004), 0, 0);
    k.plane_normal = X.linear() * Vector3d(1, uniform(rng, -0.3, 0.3), 0).normalized();
    bad += compare(contact_from_constriction(k, c.frame, c.pad, c.options),
                   ref_integrate(ref_gaps_constriction(k, c.frame, c.pad, c.options), c.frame,
                                 c.pad, c.options),
                   what + " constriction");
    // Gaps given directly, with misses and infinities among them.
    std::vector<double> gaps = ref_gaps_quadric(q1, c.frame, c.pad, c.options);
    for (double& g : gaps) {
      const unsigned r = static_cast<unsigned>(rng() % 40);
      if (r == 0) g = kNaN;
      if (r == 1) g = std::numeric_limits<double>::infinity();
      if (r == 2) g = -std::numeric_limits<double>::infinity();
    }
    bad += compare(contact_from_gaps(gaps, c.frame, c.pad, c.options),
                   ref_integrate(gaps, c.frame, c.pad, c.options), what + " gaps");
  }
}

TEST(PadContactReference, BoundsNotDecidedCheaplyGoToPatchContains) {
  // Bounds that are not finite (a NaN axis, infinite lo/hi), huge axes, and a far-away surface
  // (roots beyond 1e200): every such root is tested by QuadricPatch::contains itself.
  std::mt19937_64 rng(3);
  int bad = 0;
  for (int it = 0; it < 200 && bad < 20; ++it) {
    const Eigen::Isometry3d X = testing::random_pose(rng, 0.2);
    const Quadric q = transformed(canonical(static_cast<int>(rng() % 8), rng), X);
    const Case c = random_case(rng, X);
    QuadricPatch p = boxed(q, rng, X, c, false);
    switch (it % 5) {
      case 0: p.axes(1, 2) = kNaN; break;
      case 1: p.lo.x() = -std::numeric_limits<double>::infinity(); p.hi.y() = kNaN; break;
      case 2: p.axes *= 1e120; break;
      case 3: p.hi.z() = -std::numeric_limits<double>::infinity(); break;
      default: {  // a plane 1e250 m ahead, off the patch's box or not
        p.quadric = Quadric{};
        p.quadric.b = -c.frame.n;
        p.quadric.c = c.frame.n.dot(c.frame.origin) + 1e250;
        if (it % 2) p.hi = Vector3d::Constant(1e300);
        break;
      }
    }
    const std::vector<QuadricPatch> patches = {p};
    bad += compare(contact_from_patches(patches, c.frame, c.pad, c.options),
                   ref_integrate(ref_gaps_patches(patches, c.frame, c.pad, c.options), c.frame,
                                 c.pad, c.options),
                   "case " + std::to_string(it));
  }
}

}  // namespace
}  // namespace quadgrasp
