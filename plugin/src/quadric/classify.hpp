// Stage 2c, canonical form and classification (paper eq. (2) and Table I).
// In: a fitted Quadric with the centroid and extent of the surface it was fitted to.
// Out: the canonical form q_x x^2 + q_y y^2 + q_z z^2 = 1 about a centre along principal axes,
// and the surface type.
//
// "= 0" is decided relative to the cluster's extent L (its RMS radius), not in absolute units:
// with the quadric scaled so that |grad f| ~ 1 on the surface, each Hessian eigenvalue lambda_i is
// half the surface's normal curvature along that axis; the axis counts as flat when
// |lambda_i| * L < flat_tolerance, i.e. when the radius of curvature along it exceeds
// L / (2 flat_tolerance) (by default 20 extents). See docs/method.md.
#pragma once

#include "quadric/fit.hpp"

#include <Eigen/Core>

#include <string>

namespace quadgrasp {

enum class QuadricType {
  kEllipsoid,
  kEllipticCylinder,
  kOneSheetHyperboloid,
  kTwoSheetHyperboloid,
  kHyperbolicCylinder,
  kParaboloid,  // elliptic or hyperbolic paraboloid, parabolic cylinder
  kCone,
  kPlane,       // one plane, or a pair of parallel planes
  kImaginary,   // no real points near the cluster (e.g. q all negative)
};

/// Lower-case name: "ellipsoid", "elliptic_cylinder", "one_sheet_hyperboloid", ...
const char* to_string(QuadricType t);
/// True for the three types the planner grasps (Table I): ellipsoid, elliptic cylinder,
/// one-sheet hyperboloid.
bool is_graspable_type(QuadricType t);

struct ClassifyOptions {
  /// Axis is flat when |lambda_i| * L < flat_tolerance (see header comment).
  double flat_tolerance = 0.025;
  /// A flat axis along which the gradient has a mean component above this (relative to the
  /// mean gradient, which is 1) makes a paraboloid, not a cylinder.
  double linear_tolerance = 0.1;
  /// A centred quadric with sqrt(|k| / max|lambda|) below cone_tolerance * L is a cone (its
  /// waist or vertex is far smaller than the cluster).
  double cone_tolerance = 0.05;
};

struct CanonicalForm {
  QuadricType type = QuadricType::kImaginary;
  /// Centre (world, m). For a cylinder, the point of its axis nearest to the centroid.
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  /// Columns are the principal axes x', y', z' (world frame, right-handed). Ordering: the
  /// distinguished axis last (a cylinder's generatrix, a one-sheet hyperboloid's axis, the
  /// two-sheet hyperboloid's axis), the others by decreasing q (smallest radius first).
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();
  /// q_x, q_y, q_z of eq. (2) in 1/m^2 (0 for a flat axis). Meaningless for paraboloid/plane.
  Eigen::Vector3d q = Eigen::Vector3d::Zero();
  /// Semi-axis lengths 1/sqrt(|q|) in m (infinity along a flat axis).
  Eigen::Vector3d radii = Eigen::Vector3d::Zero();
  /// Normal curvature scale per axis, |lambda_i| * L (dimensionless), in `axes` order.
  Eigen::Vector3d curvature = Eigen::Vector3d::Zero();
};

/// Canonical form of eq. (2) and the Table I type of a fitted surface. Never throws.
CanonicalForm canonical_form(const Quadric& quadric, const Eigen::Vector3d& centroid,
                             double extent, const ClassifyOptions& options = {});

/// Convenience: canonical_form(fit.quadric, fit.centroid, fit.extent, options).
CanonicalForm canonical_form(const FitResult& fit, const ClassifyOptions& options = {});

}  // namespace quadgrasp
