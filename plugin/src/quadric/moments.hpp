// Stage 2a, quadric moments: the integrals over a surface of every monomial x^a y^b z^c with
// a+b+c <= 4, taken about a reference point. They are all a Taubin fit (1) needs, they are
// integrated exactly over each flat triangle (a quadrature rule exact for degree 4), and they are
// additive: the moments of a merged cluster are the sum of its parts' moments, shifted to a
// common reference point, so a merge never revisits its triangles.
#pragma once

#include <Eigen/Core>

#include <array>

namespace quadgrasp {

/// Number of monomials of degree <= 4 in three variables.
inline constexpr int kNumMoments = 35;

/// Index of the monomial x^a y^b z^c (a+b+c <= 4) in Moments::m.
int moment_index(int a, int b, int c);

struct Moments {
  /// Reference point the moments are taken about (world frame, metres).
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  /// m[moment_index(a,b,c)] = integral over the surface of (x-ox)^a (y-oy)^b (z-oz)^c dA.
  /// m[0] is the area (or, for point sets, the sum of the weights).
  std::array<double, kNumMoments> m{};

  double area() const { return m[0]; }
  /// Area-weighted centroid (world frame). Requires area() > 0.
  Eigen::Vector3d centroid() const;
  /// Mean squared distance of the surface from its centroid (metres^2).
  double mean_sq_radius() const;

  /// The same moments about another reference point (exact binomial shift).
  Moments shifted(const Eigen::Vector3d& new_origin) const;

  /// Exact moments of the flat triangle (a, b, c), about its centroid.
  static Moments triangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                          const Eigen::Vector3d& c);
  /// A point with weight w, about the point itself.
  static Moments point(const Eigen::Vector3d& p, double w = 1.0);
};

/// Moments of the union of two disjoint surfaces, about their common centroid.
Moments merge(const Moments& a, const Moments& b);
/// The same union about a's origin (one shift instead of two; for quick evaluations).
Moments merge_about_first(const Moments& a, const Moments& b);

}  // namespace quadgrasp
