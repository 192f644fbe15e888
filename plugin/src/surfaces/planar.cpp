#include "surfaces/planar.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

namespace quadgrasp {

namespace {

bool finite_positive(double v) { return std::isfinite(v) && v > 0; }

Eigen::Vector3d face_centroid(const Mesh& m, int f) {
  const auto& t = m.triangles[f];
  return (m.vertices[t[0]] + m.vertices[t[1]] + m.vertices[t[2]]) / 3.0;
}

// A deterministic sign: the component of largest magnitude positive.
Eigen::Vector3d canonical_sign(Eigen::Vector3d a) {
  int k = 0;
  for (int i = 1; i < 3; ++i)
    if (std::abs(a(i)) > std::abs(a(k)) + 1e-12) k = i;
  return a(k) < 0 ? Eigen::Vector3d(-a) : a;
}

// Cells of `fp` whose centres lie inside the projection of one of `faces`.
std::vector<std::uint8_t> rasterize(const Mesh& m, const std::vector<int>& faces, const PlanarFootprint& fp) {
  std::vector<std::uint8_t> bits(static_cast<std::size_t>(fp.nu) * fp.nv, 0);
  for (int f : faces) {
    Eigen::Vector2d p[3];
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d d = m.vertices[m.triangles[f][k]] - fp.origin;
      p[k] = Eigen::Vector2d(d.dot(fp.u), d.dot(fp.v)) / fp.cell;
    }
    const double area2 = (p[1] - p[0]).x() * (p[2] - p[0]).y() - (p[1] - p[0]).y() * (p[2] - p[0]).x();
    if (!(std::abs(area2) > 1e-12)) continue;
    const double sgn = area2 > 0 ? 1.0 : -1.0;
    const int i0 = std::max(0, static_cast<int>(std::floor(std::min({p[0].x(), p[1].x(), p[2].x()}) - 0.5)));
    const int i1 = std::min(fp.nu - 1, static_cast<int>(std::ceil(std::max({p[0].x(), p[1].x(), p[2].x()}) - 0.5)));
    const int j0 = std::max(0, static_cast<int>(std::floor(std::min({p[0].y(), p[1].y(), p[2].y()}) - 0.5)));
    const int j1 = std::min(fp.nv - 1, static_cast<int>(std::ceil(std::max({p[0].y(), p[1].y(), p[2].y()}) - 0.5)));
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) {
        const Eigen::Vector2d c(i + 0.5, j + 0.5);
        bool inside = true;
        for (int k = 0; k < 3 && inside; ++k) {
          const Eigen::Vector2d e = p[(k + 1) % 3] - p[k], w = c - p[k];
          inside = sgn * (e.x() * w.y() - e.y() * w.x()) >= -1e-9;
        }
        if (inside) bits[static_cast<std::size_t>(j) * fp.nu + i] = 1;
      }
  }
  return bits;
}

// A region's normal, centroid and area from its faces (sorted).
PlanarRegion summarize(const Mesh& mesh, std::vector<int> faces) {
  PlanarRegion r;
  std::sort(faces.begin(), faces.end());
  Eigen::Vector3d ns = Eigen::Vector3d::Zero(), ps = Eigen::Vector3d::Zero();
  for (int f : faces) {
    r.area += mesh.face_areas[f];
    ns += mesh.face_areas[f] * mesh.face_normals[f];
    ps += mesh.face_areas[f] * face_centroid(mesh, f);
  }
  if (r.area > 0 && ns.norm() > 0) {
    r.normal = ns.normalized();
    r.point = ps / r.area;
  }
  r.faces = std::move(faces);
  return r;
}

// Morphological closing of a bitmap by a square of half-size k cells: gaps narrower than about
// 2k cells (the grooves between a cube's pieces) are filled; the outline is kept (the bitmap
// has a margin of empty cells wider than k).
std::vector<std::uint8_t> close_bits(const std::vector<std::uint8_t>& b, int nu, int nv, int k) {
  if (k <= 0) return b;
  const auto pass = [&](const std::vector<std::uint8_t>& in, bool dilate) {
    std::vector<std::uint8_t> tmp(in.size()), out(in.size());
    for (int j = 0; j < nv; ++j)  // along u
      for (int i = 0; i < nu; ++i) {
        bool v = !dilate;
        for (int d = -k; d <= k; ++d) {
          const int ii = i + d;
          const bool x = ii >= 0 && ii < nu ? in[static_cast<std::size_t>(j) * nu + ii] : false;
          v = dilate ? (v || x) : (v && x);
        }
        tmp[static_cast<std::size_t>(j) * nu + i] = v;
      }
    for (int j = 0; j < nv; ++j)  // along v
      for (int i = 0; i < nu; ++i) {
        bool v = !dilate;
        for (int d = -k; d <= k; ++d) {
          const int jj = j + d;
          const bool x = jj >= 0 && jj < nv ? tmp[static_cast<std::size_t>(jj) * nu + i] : false;
          v = dilate ? (v || x) : (v && x);
        }
        out[static_cast<std::size_t>(j) * nu + i] = v;
      }
    return out;
  };
  return pass(pass(b, true), false);
}

}  // namespace

bool PlanarFootprint::covers(const Eigen::Vector3d& center, const Eigen::Vector3d& ax, double hx,
                             const Eigen::Vector3d& ay, double hy) const {
  if (nu == 0 || nv == 0) return false;
  // A set cell's centre is inside a region, so a point in it is within cell / sqrt(2) of the
  // region: the rectangle grown by more than that is tested, so that the true one lies on it.
  hx += 0.75 * cell;
  hy += 0.75 * cell;
  const int mx = std::max(1, static_cast<int>(std::ceil(2 * hx / cell))), my = std::max(1, static_cast<int>(std::ceil(2 * hy / cell)));
  for (int b = 0; b <= my; ++b)
    for (int a = 0; a <= mx; ++a) {
      const Eigen::Vector3d p = center + (-hx + 2 * hx * a / mx) * ax + (-hy + 2 * hy * b / my) * ay - origin;
      const int i = static_cast<int>(std::floor(p.dot(u) / cell)), j = static_cast<int>(std::floor(p.dot(v) / cell));
      if (!at(i, j)) return false;
    }
  return true;
}

double PlanarFootprint::area() const {
  return static_cast<double>(std::count(bits.begin(), bits.end(), std::uint8_t{1})) * cell * cell;
}

Eigen::Vector3d PlanarFootprint::centroid() const {
  double si = 0, sj = 0, n = 0;
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i)
      if (bits[static_cast<std::size_t>(j) * nu + i]) {
        si += i + 0.5;
        sj += j + 0.5;
        n += 1;
      }
  if (n == 0) return origin;
  return origin + (si / n) * cell * u + (sj / n) * cell * v;
}

std::vector<PlanarRegion> find_planar_regions(const Mesh& mesh, const PlanarOptions& o) {
  if (!finite_positive(o.max_normal_angle) || !finite_positive(o.max_offset) || !(o.min_area >= 0) ||
      !finite_positive(o.max_pair_angle) || !finite_positive(o.cell) || o.max_cells < 8 || !(o.gap_fill >= 0))
    throw std::invalid_argument("planar options: angles, offset and cell must be positive, max_cells >= 8");
  const int nf = static_cast<int>(mesh.num_faces());
  std::vector<std::vector<int>> nb(nf);
  for (const auto& [a, b] : mesh.face_pairs) {
    nb[a].push_back(b);
    nb[b].push_back(a);
  }
  std::vector<int> order(nf);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return mesh.face_areas[a] > mesh.face_areas[b]; });
  const double cos_max = std::cos(o.max_normal_angle);
  std::vector<char> used(nf, 0);
  std::vector<PlanarRegion> grown;
  std::vector<int> queue;
  for (int seed : order) {
    if (used[seed]) continue;
    const Eigen::Vector3d n0 = mesh.face_normals[seed], p0 = face_centroid(mesh, seed);
    queue.assign(1, seed);
    used[seed] = 1;
    for (std::size_t q = 0; q < queue.size(); ++q)
      for (int g : nb[queue[q]]) {
        if (used[g] || mesh.face_normals[g].dot(n0) < cos_max) continue;
        bool flat = true;
        for (int k = 0; k < 3 && flat; ++k) flat = std::abs((mesh.vertices[mesh.triangles[g][k]] - p0).dot(n0)) <= o.max_offset;
        if (!flat) continue;
        used[g] = 1;
        queue.push_back(g);
      }
    grown.push_back(summarize(mesh, queue));
  }
  // Coplanar patches that do not touch (the stickers of a cube's face, a label's pieces) are one
  // flat face: merged, largest first, into the first region whose plane they lie on.
  std::stable_sort(grown.begin(), grown.end(), [](const PlanarRegion& l, const PlanarRegion& r) { return l.area > r.area; });
  std::vector<std::vector<int>> groups;
  std::vector<PlanarRegion> heads;
  for (PlanarRegion& r : grown) {
    std::size_t g = 0;
    for (; g < heads.size(); ++g)
      if (heads[g].normal.dot(r.normal) >= cos_max && std::abs((r.point - heads[g].point).dot(heads[g].normal)) <= o.max_offset)
        break;
    if (g == heads.size()) {
      heads.push_back(r);
      groups.push_back(r.faces);
    } else {
      groups[g].insert(groups[g].end(), r.faces.begin(), r.faces.end());
    }
  }
  std::vector<PlanarRegion> out;
  for (auto& faces : groups) {
    PlanarRegion r = summarize(mesh, faces);
    if (r.area >= o.min_area) out.push_back(std::move(r));
  }
  std::stable_sort(out.begin(), out.end(), [](const PlanarRegion& l, const PlanarRegion& r) { return l.area > r.area; });
  return out;
}

std::vector<PlanarPair> find_planar_pairs(const Mesh& mesh, const std::vector<PlanarRegion>& regions,
                                          double max_width, const PlanarOptions& o) {
  if (!finite_positive(max_width)) throw std::invalid_argument("planar pairs: max_width must be positive");
  const double cos_pair = std::cos(o.max_pair_angle);
  std::vector<PlanarPair> out;
  for (std::size_t a = 0; a < regions.size(); ++a)
    for (std::size_t b = a + 1; b < regions.size(); ++b) {
      const PlanarRegion &ra = regions[a], &rb = regions[b];
      const double c = ra.normal.dot(rb.normal);
      if (c > -cos_pair) continue;
      Eigen::Vector3d n = (ra.normal - rb.normal).normalized();
      double w = (ra.point - rb.point).dot(n);
      const bool outward = w > 0;
      if (!outward) {
        n = -n;
        w = -w;
      }
      if (!(w > 1e-6) || w > max_width) continue;
      PlanarPair p;
      p.region_a = static_cast<int>(a);
      p.region_b = static_cast<int>(b);
      p.normal = n;
      p.point_a = ra.point;
      p.point_b = rb.point;
      p.width = w;
      p.angle = std::acos(std::clamp(-c, -1.0, 1.0));
      p.outward = outward;
      // The mid-plane frame: u the principal in-plane direction of the larger region's vertices.
      const PlanarRegion& big = ra.area >= rb.area ? ra : rb;
      const Eigen::Vector3d mid = 0.5 * (ra.point + rb.point);
      Eigen::Vector3d t = std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
      const Eigen::Vector3d e1 = (t - t.dot(n) * n).normalized(), e2 = n.cross(e1);
      Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
      double wsum = 0;
      for (int f : big.faces) {  // the exact second moment of each triangle's area
        Eigen::Vector2d q[3], sum = Eigen::Vector2d::Zero();
        for (int k = 0; k < 3; ++k) {
          const Eigen::Vector3d d = mesh.vertices[mesh.triangles[f][k]] - mid;
          q[k] = Eigen::Vector2d(d.dot(e1), d.dot(e2));
          sum += q[k];
        }
        Eigen::Matrix2d m = sum * sum.transpose();
        for (int k = 0; k < 3; ++k) m += q[k] * q[k].transpose();
        cov += mesh.face_areas[f] / 12.0 * m;
        wsum += mesh.face_areas[f];
      }
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(cov / std::max(wsum, 1e-300));
      const Eigen::Vector2d pv = es.eigenvectors().col(1);
      p.overlap.u = canonical_sign((pv.x() * e1 + pv.y() * e2).normalized());
      p.overlap.v = n.cross(p.overlap.u);
      // The intersection of the two regions' extents in (u, v).
      double lo[2] = {-INFINITY, -INFINITY}, hi[2] = {INFINITY, INFINITY};
      for (const PlanarRegion* r : {&ra, &rb}) {
        double rl[2] = {INFINITY, INFINITY}, rh[2] = {-INFINITY, -INFINITY};
        for (int f : r->faces)
          for (int k = 0; k < 3; ++k) {
            const Eigen::Vector3d d = mesh.vertices[mesh.triangles[f][k]] - mid;
            const double q[2] = {d.dot(p.overlap.u), d.dot(p.overlap.v)};
            for (int s = 0; s < 2; ++s) {
              rl[s] = std::min(rl[s], q[s]);
              rh[s] = std::max(rh[s], q[s]);
            }
          }
        for (int s = 0; s < 2; ++s) {
          lo[s] = std::max(lo[s], rl[s]);
          hi[s] = std::min(hi[s], rh[s]);
        }
      }
      if (!(hi[0] > lo[0]) || !(hi[1] > lo[1])) continue;
      double cell = o.cell;
      cell = std::max({cell, (hi[0] - lo[0]) / o.max_cells, (hi[1] - lo[1]) / o.max_cells});
      const int k = static_cast<int>(std::floor(o.gap_fill / cell));
      // A margin of k + 1 empty cells round the extent, so that the closing never meets the edge.
      p.overlap.cell = cell;
      p.overlap.nu = static_cast<int>(std::ceil((hi[0] - lo[0]) / cell)) + 2 * (k + 1);
      p.overlap.nv = static_cast<int>(std::ceil((hi[1] - lo[1]) / cell)) + 2 * (k + 1);
      p.overlap.origin = mid + (lo[0] - (k + 1) * cell) * p.overlap.u + (lo[1] - (k + 1) * cell) * p.overlap.v;
      const std::vector<std::uint8_t> A = close_bits(rasterize(mesh, ra.faces, p.overlap), p.overlap.nu, p.overlap.nv, k),
                                      B = close_bits(rasterize(mesh, rb.faces, p.overlap), p.overlap.nu, p.overlap.nv, k);
      p.overlap.bits.resize(A.size());
      bool any = false;
      for (std::size_t q = 0; q < A.size(); ++q) any |= (p.overlap.bits[q] = A[q] & B[q]) != 0;
      if (!any) continue;
      out.push_back(std::move(p));
    }
  return out;
}

}  // namespace quadgrasp
