// Stage 2b, quadric fit: the Taubin least-squares fit of eq. (1) from a cluster's Moments.
// In: Moments (triangles integrated exactly, or weighted points). Out: a Quadric in the world
// frame, scaled so that its gradient has unit mean square over the fitted surface, and the
// Taubin estimate of the mean squared point-to-surface distance.
//
// Taubin's method (paper ref. [17]) minimises  a^T M a / a^T N a  with M = mean of p p^T and
// N = mean of (grad p)(grad p)^T over the surface, p = [x^2 y^2 z^2 xy yz zx x y z 1]. Both are
// built from the moments (degree <= 4), in coordinates centred on the cluster's centroid and
// scaled by its RMS radius, so that the fit is well conditioned at every cluster size. The
// smallest generalised eigenvalue is, to first order, the mean squared distance (in those units).
#pragma once

#include "quadric/moments.hpp"

#include <Eigen/Core>

#include <array>

namespace quadgrasp {

/// f(x) = x^T A x + b^T x + c. The paper's eq. (1) coefficients are coefficients().
struct Quadric {
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();  // symmetric
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  double c = 0.0;

  /// [a0..a9] of eq. (1): x^2, y^2, z^2, xy, yz, zx, x, y, z, 1.
  std::array<double, 10> coefficients() const;
  static Quadric from_coefficients(const std::array<double, 10>& a);

  double value(const Eigen::Vector3d& x) const { return x.dot(A * x) + b.dot(x) + c; }
  Eigen::Vector3d gradient(const Eigen::Vector3d& x) const { return 2.0 * A * x + b; }
  /// First-order (Sampson) distance |f| / |grad f|.
  double sampson_distance(const Eigen::Vector3d& x) const;
  /// Distance to the surface along the gradient line through x: the smallest |t| with
  /// f(x + t g/|g|) = 0 (exact for the quadric's restriction to that line); falls back to the
  /// Sampson distance when that line misses the surface.
  double distance(const Eigen::Vector3d& x) const;
};

/// The Taubin solution vector (coefficients of x^2 y^2 z^2 xy yz zx x y z, the constant
/// eliminated) in the fit's scaled frame u = (x - origin) / scale. Used to warm-start the next
/// fit of a grown cluster; it never changes a result, only how fast it is found.
struct TaubinVector {
  bool valid = false;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  double scale = 0.0;
  std::array<double, 9> b{};
};

struct FitOptions {
  /// Relative ridge added to both Taubin matrices: resolves the 0/0 directions that planar or
  /// two-plane clusters have (e.g. f = z^2 on the plane z = 0) towards "bad fit".
  double ridge = 1e-12;
  /// Compute the quadric (eigenvector) too; false gives the error only (faster).
  bool want_quadric = true;
  /// Error-only fits use a certified inverse iteration: the returned mean squared distance is
  /// within a relative 1e-4 of the exact smallest eigenvalue (it falls back to the full
  /// solver when it cannot certify that); near zero, the ridge leaves an absolute noise below
  /// 1e-4 x extent on rms_distance. It starts from this vector (see TaubinVector).
  const TaubinVector* warm_start = nullptr;
  /// Error-only fits: receives the solution vector when the fast path found it.
  TaubinVector* vector_out = nullptr;
  /// Error-only fits: false skips the certified iteration and uses its fallback (Eigen's
  /// symmetric eigen-solver on the reduced pencil) directly. For tests.
  bool certified_iteration = true;
};

struct FitResult {
  bool ok = false;                 // false when the moments are degenerate (no area, a point)
  Quadric quadric;                 // world frame, metres; mean |grad f|^2 = 1 over the surface
  double mean_sq_distance = 0.0;   // Taubin estimate, m^2
  double rms_distance = 0.0;       // sqrt of the above, m (the clustering's error measure)
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  double extent = 0.0;             // RMS radius of the surface about its centroid, m
};

/// The Taubin fit of eq. (1). Never throws; degenerate input gives ok = false.
FitResult fit_taubin(const Moments& moments, const FitOptions& options = {});

}  // namespace quadgrasp
