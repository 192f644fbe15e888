#include "quadric/classify.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>

namespace quadgrasp {

const char* to_string(QuadricType t) {
  switch (t) {
    case QuadricType::kEllipsoid: return "ellipsoid";
    case QuadricType::kEllipticCylinder: return "elliptic_cylinder";
    case QuadricType::kOneSheetHyperboloid: return "one_sheet_hyperboloid";
    case QuadricType::kTwoSheetHyperboloid: return "two_sheet_hyperboloid";
    case QuadricType::kHyperbolicCylinder: return "hyperbolic_cylinder";
    case QuadricType::kParaboloid: return "paraboloid";
    case QuadricType::kCone: return "cone";
    case QuadricType::kPlane: return "plane";
    case QuadricType::kImaginary: return "imaginary";
  }
  return "unknown";
}

bool is_graspable_type(QuadricType t) {
  return t == QuadricType::kEllipsoid || t == QuadricType::kEllipticCylinder ||
         t == QuadricType::kOneSheetHyperboloid;
}

CanonicalForm canonical_form(const FitResult& fit, const ClassifyOptions& options) {
  return canonical_form(fit.quadric, fit.centroid, fit.extent, options);
}

CanonicalForm canonical_form(const Quadric& quadric, const Eigen::Vector3d& centroid,
                             double extent, const ClassifyOptions& opt) {
  CanonicalForm out;
  const double L = extent;
  if (!(L > 0) || !quadric.A.allFinite() || !quadric.b.allFinite() || !std::isfinite(quadric.c))
    return out;
  // Work about the centroid: f(o + v) = v^T A v + g.v + f0, with g = grad f(o).
  const Eigen::Vector3d& o = centroid;
  const Eigen::Vector3d g = quadric.gradient(o);
  const double f0 = quadric.value(o);
  // Normalise so the gradient scale on the surface is ~1: the fit already is (mean |grad|^2 = 1),
  // but a quadric built by hand may not be; use the RMS of |grad f| over the ball of radius L
  // around o, which for f = v^T A v + g.v + f0 is |g|^2 + 4 L^2 ||A||_F^2 / 3 (mean over the
  // sphere of radius L, a standard moment identity). This keeps the tolerances scale-free.
  const double gscale = std::sqrt(g.squaredNorm() + 4.0 * L * L * quadric.A.squaredNorm() / 3.0);
  if (!(gscale > 0)) return out;
  const Eigen::Matrix3d A = quadric.A / gscale;
  const Eigen::Vector3d b = g / gscale;
  const double c = f0 / gscale;

  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(A);
  const Eigen::Vector3d lam = es.eigenvalues();
  const Eigen::Matrix3d R = es.eigenvectors();
  const Eigen::Vector3d beta = R.transpose() * b;
  bool flat[3];
  int nflat = 0;
  for (int i = 0; i < 3; ++i) {
    flat[i] = std::abs(lam(i)) * L < opt.flat_tolerance;
    nflat += flat[i];
  }
  // Complete the square along the curved axes; the centre sits at the centroid along flat axes.
  Eigen::Vector3d u0 = Eigen::Vector3d::Zero();
  double k = -c;
  bool linear_along_flat = false;
  for (int i = 0; i < 3; ++i) {
    if (flat[i]) {
      // Mean gradient is ~1 (in these units); a gradient component along a flat axis that is a
      // sizeable part of it means the surface climbs along that axis: a paraboloid or plane.
      if (std::abs(beta(i)) > opt.linear_tolerance) linear_along_flat = true;
      continue;
    }
    u0(i) = -beta(i) / (2 * lam(i));
    k += lam(i) * u0(i) * u0(i);
  }
  Eigen::Vector3d q = Eigen::Vector3d::Zero();
  double maxlam = lam.cwiseAbs().maxCoeff();
  const bool cone_like = nflat == 0 && std::sqrt(std::abs(k) / std::max(maxlam, 1e-300)) <
                                           opt.cone_tolerance * L;
  for (int i = 0; i < 3; ++i)
    if (!flat[i] && k != 0) q(i) = lam(i) / k;

  int npos = 0, nneg = 0;
  for (int i = 0; i < 3; ++i)
    if (!flat[i]) (q(i) > 0 ? npos : nneg)++;

  QuadricType type;
  if (nflat == 3) {
    type = QuadricType::kPlane;
  } else if (linear_along_flat) {
    type = QuadricType::kParaboloid;
  } else if (nflat == 2) {
    type = QuadricType::kPlane;  // parallel plane pair, or no real points
  } else if (nflat == 1) {
    if (k == 0) type = QuadricType::kPlane;  // two intersecting planes
    else if (npos == 2) type = QuadricType::kEllipticCylinder;
    else if (npos == 1) type = QuadricType::kHyperbolicCylinder;
    else type = QuadricType::kImaginary;
  } else if (cone_like) {
    type = QuadricType::kCone;
  } else if (npos == 3) {
    type = QuadricType::kEllipsoid;
  } else if (npos == 2) {
    type = QuadricType::kOneSheetHyperboloid;
  } else if (npos == 1) {
    type = QuadricType::kTwoSheetHyperboloid;
  } else {
    type = QuadricType::kImaginary;
  }

  // Axis order: distinguished axis last, the rest by decreasing q.
  int order[3] = {0, 1, 2};
  auto special = [&](int i) {
    switch (type) {
      case QuadricType::kEllipticCylinder:
      case QuadricType::kHyperbolicCylinder: return flat[i];
      case QuadricType::kOneSheetHyperboloid: return !flat[i] && q(i) < 0;
      case QuadricType::kTwoSheetHyperboloid: return !flat[i] && q(i) > 0;
      default: return false;
    }
  };
  std::stable_sort(order, order + 3, [&](int i, int j) {
    if (special(i) != special(j)) return !special(i);
    return q(i) > q(j);
  });
  Eigen::Matrix3d axes;
  for (int j = 0; j < 3; ++j) {
    axes.col(j) = R.col(order[j]);
    out.q(j) = q(order[j]);
    out.curvature(j) = std::abs(lam(order[j])) * L;
    out.radii(j) = out.q(j) != 0 ? 1.0 / std::sqrt(std::abs(out.q(j)))
                                 : std::numeric_limits<double>::infinity();
  }
  if (axes.determinant() < 0) axes.col(2) = -axes.col(2);
  out.axes = axes;
  out.center = o + R * u0;
  out.type = type;
  return out;
}

}  // namespace quadgrasp
