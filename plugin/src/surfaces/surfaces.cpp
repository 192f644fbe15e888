#include "surfaces/surfaces.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include <stdexcept>

namespace quadgrasp {

namespace {

constexpr double kPi = 3.14159265358979323846;

// Two unit vectors completing `n` to a right-handed orthonormal frame.
void plane_basis(const Eigen::Vector3d& n, Eigen::Vector3d& e1, Eigen::Vector3d& e2) {
  const Eigen::Vector3d t = std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  e1 = n.cross(t).normalized();
  e2 = n.cross(e1);
}

std::string fmt(double v) {
  std::ostringstream s;
  s.precision(4);
  s << v;
  return s.str();
}

}  // namespace

Section plane_section(const Quadric& quadric, const Eigen::Vector3d& point,
                      const Eigen::Vector3d& normal) {
  Section out;
  if (!point.allFinite() || !normal.allFinite() || normal.norm() < 1e-12) return out;
  const Eigen::Vector3d n = normal.normalized();
  Eigen::Vector3d e1, e2;
  plane_basis(n, e1, e2);
  Eigen::Matrix<double, 3, 2> E;
  E << e1, e2;
  // f(point + E s) = s' A2 s + b2' s + c2.
  const Eigen::Matrix2d A2 = E.transpose() * quadric.A * E;
  const Eigen::Vector2d b2 = E.transpose() * quadric.gradient(point);
  const double c2 = quadric.value(point);
  const double det = A2.determinant();
  const double scale = A2.norm();
  if (!(scale > 0) || std::abs(det) < 1e-12 * scale * scale) return out;  // parabola or lines
  const Eigen::Vector2d s0 = -0.5 * A2.inverse() * b2;
  const double c0 = c2 + 0.5 * b2.dot(s0);  // f at the conic's centre
  if (c0 == 0.0 || !std::isfinite(c0)) return out;
  const Eigen::Matrix2d Q = A2 / (-c0);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(Q);
  // Descending: q'_x >= q'_y.
  out.qx = es.eigenvalues()(1);
  out.qy = es.eigenvalues()(0);
  out.center = point + E * s0;
  out.axis1 = E * es.eigenvectors().col(1);
  out.axis2 = E * es.eigenvectors().col(0);
  out.ellipse = out.qx > 0 && out.qy > 0;
  if (out.ellipse) {
    out.r1 = 1.0 / std::sqrt(out.qx);
    out.r2 = 1.0 / std::sqrt(out.qy);
    out.area = kPi * out.r1 * out.r2;
  }
  return out;
}

int SurfaceSet::constrictions() const {
  return static_cast<int>(std::count_if(boundaries.begin(), boundaries.end(),
                                        [](const Boundary& b) { return b.constriction; }));
}

SurfaceSet bound_surfaces(const Mesh& mesh, const Approximation& approx,
                          const SurfaceOptions& options) {
  if (!(options.finger_width > 0) || !std::isfinite(options.finger_width))
    throw std::invalid_argument("bound_surfaces: finger_width must be > 0 and finite, got " +
                                fmt(options.finger_width));
  if (!(options.min_coverage >= 0 && options.min_coverage <= 1))
    throw std::invalid_argument("bound_surfaces: min_coverage must be in [0, 1], got " +
                                fmt(options.min_coverage));
  if (!(options.max_planarity > 0) || !std::isfinite(options.max_planarity))
    throw std::invalid_argument("bound_surfaces: max_planarity must be > 0, got " +
                                fmt(options.max_planarity));
  if (approx.cut.face_cluster.size() != mesh.num_faces())
    throw std::invalid_argument("bound_surfaces: the approximation has " +
                                std::to_string(approx.cut.face_cluster.size()) +
                                " faces, the mesh " + std::to_string(mesh.num_faces()));

  SurfaceSet out;
  const int nc = static_cast<int>(approx.clusters.size());
  out.surfaces.resize(nc);
  for (int i = 0; i < nc; ++i) {
    const ClusterSurface& cs = approx.clusters[i];
    BoundedSurface& s = out.surfaces[i];
    s.cluster = i;
    s.node = cs.node;
    s.type = cs.form.type;
    s.form = cs.form;
    s.area = cs.area;
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    double w = 0;
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
    for (int f : cs.faces) {
      const Eigen::Vector3i& t = mesh.triangles[f];
      c += mesh.face_areas[f] *
           (mesh.vertices[t[0]] + mesh.vertices[t[1]] + mesh.vertices[t[2]]) / 3.0;
      w += mesh.face_areas[f];
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3d x = cs.form.axes.transpose() * (mesh.vertices[t[k]] - cs.form.center);
        lo = lo.cwiseMin(x);
        hi = hi.cwiseMax(x);
      }
    }
    s.centroid = w > 0 ? Eigen::Vector3d(c / w) : cs.form.center;
    if (cs.faces.empty()) lo = hi = Eigen::Vector3d::Zero();
    s.lo = lo;
    s.hi = hi;
    if (s.type == QuadricType::kEllipticCylinder) {
      s.length = hi.z() - lo.z();
      s.middle = cs.form.center + cs.form.axes.col(2) * (0.5 * (lo.z() + hi.z()));
    }
    if (s.type == QuadricType::kOneSheetHyperboloid) {
      s.waist_inside = lo.z() < 0.0 && hi.z() > 0.0;
      s.waist_center = cs.form.center;
      s.waist_r1 = cs.form.radii(0);
      s.waist_r2 = cs.form.radii(1);
    }
  }

  // Boundary vertices per adjacent cluster pair: the vertices of edges shared by faces of two
  // different clusters.
  std::map<std::pair<int, int>, std::vector<int>> shared;
  for (const auto& [f, g] : mesh.face_pairs) {
    int a = approx.cut.face_cluster[f], b = approx.cut.face_cluster[g];
    if (a == b) continue;
    if (a > b) std::swap(a, b);
    auto& v = shared[{a, b}];
    const Eigen::Vector3i &tf = mesh.triangles[f], &tg = mesh.triangles[g];
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        if (tf[i] == tg[j]) v.push_back(tf[i]);
  }

  for (auto& [key, verts] : shared) {
    std::sort(verts.begin(), verts.end());
    verts.erase(std::unique(verts.begin(), verts.end()), verts.end());
    Boundary bd;
    bd.cluster_a = key.first;
    bd.cluster_b = key.second;
    for (int v : verts) bd.points.push_back(mesh.vertices[v]);
    const int n = static_cast<int>(bd.points.size());
    const BoundedSurface &sa = out.surfaces[bd.cluster_a], &sb = out.surfaces[bd.cluster_b];
    if (n < options.min_boundary_points) {
      bd.reason = "boundary has " + std::to_string(n) + " points, fewer than " +
                  std::to_string(options.min_boundary_points);
      out.boundaries.push_back(std::move(bd));
      continue;
    }
    // Eq. (3): u = mean, nu = eigenvector of the smallest eigenvalue of the covariance.
    Eigen::Vector3d u = Eigen::Vector3d::Zero();
    for (const auto& p : bd.points) u += p;
    u /= n;
    Eigen::Matrix3d R = Eigen::Matrix3d::Zero();
    for (const auto& p : bd.points) R += (p - u) * (p - u).transpose();
    R /= n;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(R);
    Eigen::Vector3d nu = es.eigenvectors().col(0);
    if ((sb.centroid - sa.centroid).dot(nu) < 0) nu = -nu;
    bd.ccp_point = u;
    bd.ccp_normal = nu;
    bd.r1 = es.eigenvectors().col(2);
    bd.r2 = nu.cross(bd.r1);
    // Ring check: planarity and angular coverage about u.
    double sq = 0, rad = 0;
    std::array<bool, 36> bins{};
    for (const auto& p : bd.points) {
      const Eigen::Vector3d d = p - u;
      const double h = d.dot(nu);
      sq += h * h;
      const double x = d.dot(bd.r1), y = d.dot(bd.r2);
      rad += std::hypot(x, y);
      int k = static_cast<int>(std::floor((std::atan2(y, x) + kPi) / (2 * kPi) * 36.0));
      bins[std::clamp(k, 0, 35)] = true;
    }
    rad /= n;
    bd.planarity = rad > 0 ? std::sqrt(sq / n) / rad : INFINITY;
    bd.coverage = std::count(bins.begin(), bins.end(), true) / 36.0;
    bd.ring = bd.coverage >= options.min_coverage && bd.planarity <= options.max_planarity;

    // Eq. (4) and Fig. 6.
    const Quadric &qa = approx.clusters[bd.cluster_a].fit.quadric,
                  &qb = approx.clusters[bd.cluster_b].fit.quadric;
    bd.section_a = plane_section(qa, u, nu);
    bd.section_b = plane_section(qb, u, nu);
    const double half = 0.5 * options.finger_width;
    bd.shifted_a = plane_section(qa, u - half * nu, nu);
    bd.shifted_b = plane_section(qb, u + half * nu, nu);
    bd.ellipse = bd.section_a.ellipse && bd.section_b.ellipse;
    const double g = 1.0 + options.growth_tolerance;
    const bool grow_a = bd.shifted_a.ellipse && bd.shifted_a.area > bd.section_a.area * g;
    const bool grow_b = bd.shifted_b.ellipse && bd.shifted_b.area > bd.section_b.area * g;
    if (!bd.ring) {
      bd.reason = "boundary is not a ring (coverage " + fmt(bd.coverage) + ", planarity " +
                  fmt(bd.planarity) + ")";
    } else if (!bd.ellipse) {
      bd.reason = std::string("CCP section of cluster ") +
                  std::to_string(bd.section_a.ellipse ? bd.cluster_b : bd.cluster_a) +
                  " is not an ellipse (eq. 4)";
    } else if (!grow_a || !grow_b) {
      bd.reason = "not a constriction: section area " +
                  std::string(!grow_a ? "of cluster " + std::to_string(bd.cluster_a) + " " +
                                            fmt(bd.section_a.area * 1e4) + " -> " +
                                            fmt(bd.shifted_a.area * 1e4)
                                      : "of cluster " + std::to_string(bd.cluster_b) + " " +
                                            fmt(bd.section_b.area * 1e4) + " -> " +
                                            fmt(bd.shifted_b.area * 1e4)) +
                  " cm2 does not grow half a finger width into it";
    } else {
      bd.constriction = true;
    }
    out.boundaries.push_back(std::move(bd));
  }
  return out;
}

}  // namespace quadgrasp
