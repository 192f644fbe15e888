// Analytic test shapes shared by the unit tests and the benchmark (not part of the library's
// API): triangulated surfaces of revolution and parametric quadric patches, random rigid poses.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <functional>
#include <random>
#include <utility>
#include <vector>

namespace quadgrasp::testing {

struct Soup {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
  void transform(const Eigen::Isometry3d& X);
  void append(const Soup& other);
};

/// Closed surface of revolution about z from a profile (r_i, z_i), i = 0..n-1, bottom to top.
/// Profile points with r == 0 become poles; otherwise a flat cap closes the end (a fan from a
/// centre vertex). Triangles face outwards.
Soup revolution(const std::vector<std::pair<double, double>>& profile, int segments);

/// A grid over (u, v) in [u0,u1] x [v0,v1] mapped by `f`; `wrap_v` closes v periodically.
Soup parametric(const std::function<Eigen::Vector3d(double, double)>& f, double u0, double u1,
                int nu, double v0, double v1, int nv, bool wrap_v);

/// Sphere as a closed surface of revolution with about `triangles` triangles.
Soup sphere(double radius, int triangles);
/// Closed bottle of revolution with exactly flat bottom and top, about `triangles` triangles:
/// body radius 0.035 m, shoulder, neck 0.014 m, height 0.22 m.
Soup flat_bottle(int triangles);

/// Two overlapping spheres as one closed surface of revolution about z (a snowman): the lower
/// of radius r1 centred at z = base_z, the upper of radius r2 centred d above it; `rings`
/// profile segments per sphere, 2 * rings around. The neck (where they meet) is at
/// base_z + snowman_neck(r1, r2, d).first with radius .second.
Soup snowman(double r1, double r2, double d, int rings, double base_z = 0.0);
std::pair<double, double> snowman_neck(double r1, double r2, double d);

Eigen::Isometry3d random_pose(std::mt19937_64& rng, double max_offset = 0.1);
double uniform(std::mt19937_64& rng, double lo, double hi);

}  // namespace quadgrasp::testing
