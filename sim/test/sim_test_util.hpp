// Shared by the simulator's tests: a cylinder standing at the PA10's default placement and a
// side grasp of it at half height, approached horizontally from the arm.
#pragma once

#include "mesh/mesh.hpp"
#include "testing/shapes.hpp"
#include "trial.hpp"

#include <Eigen/Geometry>

namespace quadgrasp::sim::testutil {

inline Mesh cylinder(double r, double h, int segments = 64) {
  testing::Soup s = testing::revolution({{0.0, 0.0}, {r, 0.0}, {r, h}, {0.0, h}}, segments);
  return build_mesh(s.vertices, s.triangles, "test cylinder");
}

/// Side grasp at height z of an object of radius r standing on O's z = 0, approach along +x of
/// W (away from the arm), closing along +y of W; G's x is then -z of W.
inline TrialRequest side_grasp(const Mesh& mesh, double r, double z, double mass_kg) {
  TrialRequest q;
  q.mesh = &mesh;
  q.X_WO = pa10_default().default_placement.X_WO;
  q.table_top_z = pa10_default().default_placement.table_top_z;
  Eigen::Matrix3d R;
  R.col(2) = Eigen::Vector3d::UnitX();   // approach
  R.col(1) = Eigen::Vector3d::UnitY();   // closing
  R.col(0) = R.col(1).cross(R.col(2));   // = -z
  q.X_OG = Eigen::Isometry3d::Identity();
  q.X_OG.linear() = R;
  q.X_OG.translation() = Eigen::Vector3d(0, 0, z);
  q.opening_m = 2 * r + 0.010;
  q.contact_width_m = 2 * r;
  q.mass_kg = mass_kg;
  q.friction_mu = 0.5;
  return q;
}

}  // namespace quadgrasp::sim::testutil
