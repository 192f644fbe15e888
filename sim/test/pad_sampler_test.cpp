// The Winkler pad sampler against analytic penetrations: a flat face, a cylinder, no contact.
#include "pad_sampler.hpp"
#include "sim_test_util.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace quadgrasp::sim {
namespace {

Mesh box(double hx, double hy, double hz) {
  std::vector<Eigen::Vector3d> v;
  for (int i = 0; i < 8; ++i) v.emplace_back(i & 1 ? hx : -hx, i & 2 ? hy : -hy, i & 4 ? hz : -hz);
  const std::vector<Eigen::Vector3i> t = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                                          {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  return build_mesh(v, t, "box");
}

// Pad facing -x (towards the object) with its face at x = x_face, outside the box's +x side.
Eigen::Isometry3d pad_facing_minus_x(double x_face) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear().col(2) = -Eigen::Vector3d::UnitX();
  X.linear().col(0) = Eigen::Vector3d::UnitY();
  X.linear().col(1) = X.linear().col(2).cross(X.linear().col(0));
  X.translation() = Eigen::Vector3d(x_face, 0, 0);
  return X;
}

TEST(PadSampler, FlatFacePressedUniformly) {
  const Mesh b = box(0.05, 0.05, 0.05);
  ASSERT_TRUE(b.report.closed());
  PadSampler s(b);
  std::vector<PadSample> out;
  // Face 1.5 mm inside the box's +x face: every cell 1.5 mm deep.
  EXPECT_EQ(s.sample(pad_facing_minus_x(0.0485), 0.02, 0.03, 0.005, 4, 6, &out), 24);
  for (const PadSample& p : out) {
    EXPECT_NEAR(p.depth, 0.0015, 1e-12);
    EXPECT_NEAR(p.p_O.x(), 0.05, 1e-12);
  }
  // 1 mm clear of the face: nothing.
  EXPECT_EQ(s.sample(pad_facing_minus_x(0.051), 0.02, 0.03, 0.005, 4, 6, &out), 0);
  // Deeper than the soft layer: the rigid finger's business, not the pad's.
  EXPECT_EQ(s.sample(pad_facing_minus_x(0.044), 0.02, 0.03, 0.005, 4, 6, &out), 0);
  // Facing away from the object (the box's back faces are culled): nothing.
  Eigen::Isometry3d away = pad_facing_minus_x(0.0485);
  away.linear().col(2) *= -1;
  away.linear().col(0) *= -1;
  EXPECT_EQ(s.sample(away, 0.02, 0.03, 0.005, 4, 6, &out), 0);
}

TEST(PadSampler, CylinderDepthIsTheCircularProfile) {
  // Cylinder about z of radius R; the pad faces -x, its width along y (across the axis), its
  // length along z; pressed d0 past first touch: depth(y) = d0 - (R - sqrt(R^2 - y^2)).
  const double R = 0.03, d0 = 0.002;
  const Mesh c = testutil::cylinder(R, 0.12, 2048);
  PadSampler s(c);
  Eigen::Isometry3d X = pad_facing_minus_x(R - d0);
  X.translation().z() = 0.06;
  std::vector<PadSample> out;
  const int n = s.sample(X, 0.02, 0.03, 0.005, 9, 6, &out);
  const double half = std::sqrt(2 * R * d0 - d0 * d0);
  int expected = 0;
  for (int i = 0; i < 9; ++i)
    if (std::abs(-0.01 + (i + 0.5) * 0.02 / 9) < half) expected += 6;
  EXPECT_EQ(n, expected);
  for (const PadSample& p : out) {
    const double y = p.uv.x();
    const double exact = d0 - (R - std::sqrt(R * R - y * y));
    EXPECT_NEAR(p.depth, exact, 2e-6) << y;  // the 2048-gon is within R(1-cos(pi/2048)) = 3.5e-8 m
  }
}

TEST(PadSampler, BoxQueryIsConservativeAndPrunes) {
  const Mesh b = box(0.05, 0.05, 0.05);
  PadSampler s(b);
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = Eigen::Vector3d(0.06, 0, 0);
  EXPECT_FALSE(s.may_touch_box(X, Eigen::Vector3d(0.005, 0.01, 0.01), 1e-3));
  EXPECT_TRUE(s.may_touch_box(X, Eigen::Vector3d(0.0105, 0.01, 0.01), 1e-3));
  // Rotated 45 deg about z, 16.5 mm off the box's vertical edge along the diagonal, 15 mm thick
  // along it and 30 mm wide across it: its bounds along O's axes overlap the box, its own axes
  // separate it.
  X.linear() = Eigen::AngleAxisd(M_PI / 4, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const double a = 0.0165 / std::sqrt(2.0);
  X.translation() = Eigen::Vector3d(0.05 + a, 0.05 + a, 0);
  EXPECT_FALSE(s.may_touch_box(X, Eigen::Vector3d(0.015, 0.03, 0.01), 1e-4));
  EXPECT_TRUE(s.may_touch_box(X, Eigen::Vector3d(0.017, 0.03, 0.01), 1e-4));
}

}  // namespace
}  // namespace quadgrasp::sim
