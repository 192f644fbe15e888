// Width-profile constrictions (surfaces/profile.hpp) against surfaces of revolution whose radius
// r(z) is known in closed form: the profile is 2 r(z) to within the polygon's chord factor, and
// the constriction sits where r has its minimum, in any pose; shapes without a waist have none.
#include "surfaces/profile.hpp"
#include "testing/shapes.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>

namespace quadgrasp {
namespace {

constexpr int kSegments = 96;

// An hourglass: r(z) = 0.035 - 0.02 exp(-((z - 0.08) / 0.02)^2), z in [0, 0.16]; waist r = 0.015
// at z = 0.08.
double hourglass_r(double z) { return 0.035 - 0.02 * std::exp(-std::pow((z - 0.08) / 0.02, 2)); }

Mesh hourglass(const Eigen::Isometry3d& X = Eigen::Isometry3d::Identity()) {
  std::vector<std::pair<double, double>> prof;
  for (int i = 0; i <= 160; ++i) prof.emplace_back(hourglass_r(i * 1e-3), i * 1e-3);
  testing::Soup s = testing::revolution(prof, kSegments);
  s.transform(X);
  return build_mesh(s.vertices, s.triangles, "hourglass");
}

TEST(Profile, WidthIsTwiceTheRadiusOfRevolution) {
  const Mesh m = hourglass();
  const WidthProfile p = width_profile(m, Eigen::Vector3d::UnitZ());
  ASSERT_EQ(p.widths.size(), 8u);
  ASSERT_GT(p.widths[0].size(), 150u);
  const double chord = std::cos(M_PI / kSegments);  // a regular polygon's width lies in [2r cos, 2r]
  for (std::size_t d = 0; d < p.widths.size(); ++d)
    for (std::size_t k = 0; k < p.widths[d].size(); ++k) {
      const double z = p.h0 + k * p.step;
      // The mesh is linear between its 1 mm rings: the chord error 2 max|r''| h^2 / 8 = 2.5e-5 m
      // (r'' <= 100 /m at the waist) comes on top.
      const double r = hourglass_r(z);
      EXPECT_GE(p.widths[d][k], 2 * r * chord - 3e-5) << "d " << d << " z " << z;
      EXPECT_LE(p.widths[d][k], 2 * r + 3e-5) << "d " << d << " z " << z;
    }
}

void expect_waist(const std::vector<ProfileConstriction>& found, const Eigen::Isometry3d& X) {
  const Eigen::Vector3d axis = X.linear() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d centre = X * Eigen::Vector3d(0, 0, 0.08);
  ASSERT_EQ(found.size(), 2u);  // along the narrowest direction and across it
  EXPECT_LT(std::abs(found[0].closing.dot(found[1].closing)), 1e-9);
  for (const ProfileConstriction& c : found) {
    EXPECT_NEAR(c.axis.dot(axis), 1.0, 1e-12);
    EXPECT_NEAR(c.height, axis.dot(centre), 1.5e-3);
    // The polygon's chord factor, the rings' chord error (2.5e-5 m) and a slice 0.5 mm off the
    // waist (2 (r(0.0795) - r(0.08)) = 2.5e-5 m).
    EXPECT_NEAR(c.width, 0.030, 0.030 * (1 - std::cos(M_PI / kSegments)) + 6e-5);
    EXPECT_NEAR(c.closing.dot(axis), 0.0, 1e-12);
    EXPECT_NEAR(c.closing.norm(), 1.0, 1e-12);
    // The extreme points are on the waist ring, on opposite sides along the closing direction.
    for (const Eigen::Vector3d& q : {c.point0, c.point1}) {
      const Eigen::Vector3d rel = q - centre;
      const Eigen::Vector3d radial = rel - rel.dot(axis) * axis;
      EXPECT_NEAR(radial.norm(), 0.015, 2e-4);
    }
    EXPECT_NEAR((c.point1 - c.point0).dot(c.closing), c.width, 1e-12);
    EXPECT_LT((c.point0 - centre).dot(c.closing), 0.0);
    // Grown on both sides to need = max(w + 2 mm, 1.05 w), and no wider than the body.
    for (double grown : {c.below, c.above}) {
      EXPECT_GE(grown, std::max(c.width + 2e-3, 1.05 * c.width));
      EXPECT_LE(grown, std::max(c.width + 2e-3, 1.05 * c.width) + 1e-3);
    }
  }
}

TEST(Profile, HourglassWaist) {
  expect_waist(find_profile_constrictions(hourglass(), Eigen::Vector3d::UnitZ()), Eigen::Isometry3d::Identity());
}

TEST(Profile, HourglassWaistInAnyPose) {
  std::mt19937_64 rng(14);
  for (int i = 0; i < 5; ++i) {
    const Eigen::Isometry3d X = testing::random_pose(rng);
    SCOPED_TRACE(i);
    expect_waist(find_profile_constrictions(hourglass(X), X.linear() * Eigen::Vector3d::UnitZ()), X);
  }
}

TEST(Profile, SnowmanNeck) {
  const double r1 = 0.04, r2 = 0.03, d = 0.055;
  const auto [zn, rn] = testing::snowman_neck(r1, r2, d);
  const testing::Soup s = testing::snowman(r1, r2, d, 64);
  const Mesh m = build_mesh(s.vertices, s.triangles, "snowman");
  const auto found = find_profile_constrictions(m, Eigen::Vector3d::UnitZ());
  ASSERT_FALSE(found.empty());
  for (const ProfileConstriction& c : found) {
    EXPECT_NEAR(c.height, zn, 1.5e-3);
    EXPECT_NEAR(c.width, 2 * rn, 2e-3);
  }
}

TEST(Profile, NoWaistNoConstriction) {
  // A cylinder, a sphere, a cone and a bottle whose neck runs out at the top: nothing grows on
  // both sides of a minimum.
  const testing::Soup cyl = testing::revolution({{0.03, 0.0}, {0.03, 0.05}, {0.03, 0.1}}, 64);
  const testing::Soup cone = testing::revolution({{0.05, 0.0}, {0.01, 0.12}}, 64);
  for (const testing::Soup& s : {cyl, cone, testing::sphere(0.04, 4000), testing::flat_bottle(6000)}) {
    const Mesh m = build_mesh(s.vertices, s.triangles, "shape");
    EXPECT_TRUE(find_profile_constrictions(m, Eigen::Vector3d::UnitZ()).empty());
  }
}

TEST(Profile, LongStemIsOnePlateau) {
  // A wine glass: foot r 35 mm (0-3 mm), stem r 3.5 mm from 8 to 75 mm, bowl r 40 mm at 120 mm.
  const testing::Soup s = testing::revolution(
      {{0.0, 0.0}, {0.035, 0.0}, {0.035, 0.003}, {0.0035, 0.008}, {0.0035, 0.075}, {0.040, 0.12}, {0.0, 0.12}}, 64);
  const Mesh m = build_mesh(s.vertices, s.triangles, "glass");
  const auto found = find_profile_constrictions(m, Eigen::Vector3d::UnitZ());
  ASSERT_EQ(found.size(), 2u);
  for (const ProfileConstriction& c : found) {
    EXPECT_GT(c.height, 0.008);
    EXPECT_LT(c.height, 0.075);
    EXPECT_NEAR(c.width, 0.007, 2e-4);
  }
  // With no room for a plateau and a short window, the middle of the stem sees no growth.
  ProfileOptions o;
  o.max_plateau = 0;
  EXPECT_TRUE(find_profile_constrictions(m, Eigen::Vector3d::UnitZ(), o).empty());
}

TEST(Profile, ShallowGrooveIsReportedApartAndMeasuredFinely) {
  // A jar r 37.8 mm with a V groove 1.4 mm deep per side and 1.5 mm tall whose bottom (49.0 mm)
  // falls between the 1 mm slices (at 48.5 and 49.5 mm): no constriction (it grows by less than
  // x 1.05), reported as a groove with its true bottom and depth, less than the 2 mm press.
  const double R = 0.0378, depth = 0.0014, zb = 0.049;
  const testing::Soup s = testing::revolution(
      {{0.0, 0.0}, {R, 0.0}, {R, zb - 7.5e-4}, {R - depth, zb}, {R, zb + 7.5e-4}, {R, 0.07}, {0.0, 0.07}}, kSegments);
  const Mesh m = build_mesh(s.vertices, s.triangles, "jar");
  std::vector<ProfileConstriction> grooves;
  EXPECT_TRUE(find_profile_constrictions(m, Eigen::Vector3d::UnitZ(), {}, &grooves).empty());
  ASSERT_EQ(grooves.size(), 1u);
  const ProfileConstriction& g = grooves[0];
  const double chord = std::cos(M_PI / kSegments);
  EXPECT_NEAR(g.height, zb, 1.1e-4);  // a tenth of the step
  EXPECT_GE(g.width, 2 * (R - depth) * chord - 1e-5);
  EXPECT_LE(g.width, 2 * (R - depth) + 2 * 0.1e-3 * depth / 7.5e-4 + 1e-5);  // 0.1 mm off the bottom at most
  EXPECT_NEAR(g.depth, depth, R * (1 - chord) + 2e-4);
  // The same groove 3 mm deep is a constriction (75.6 / 69.6 > 1.05), and no groove.
  const testing::Soup s3 = testing::revolution(
      {{0.0, 0.0}, {R, 0.0}, {R, zb - 3e-3}, {R - 3e-3, zb}, {R, zb + 3e-3}, {R, 0.07}, {0.0, 0.07}}, kSegments);
  const Mesh m3 = build_mesh(s3.vertices, s3.triangles, "jar3");
  EXPECT_FALSE(find_profile_constrictions(m3, Eigen::Vector3d::UnitZ(), {}, &grooves).empty());
  EXPECT_TRUE(grooves.empty());
  // Under groove_min_depth, or at a press shallower than the groove, it is not reported.
  ProfileOptions o;
  o.groove_min_depth = 1.6e-3;
  find_profile_constrictions(m, Eigen::Vector3d::UnitZ(), o, &grooves);
  EXPECT_TRUE(grooves.empty());
  o = {};
  o.press_depth = 1e-3;
  find_profile_constrictions(m, Eigen::Vector3d::UnitZ(), o, &grooves);
  EXPECT_TRUE(grooves.empty());
}

TEST(Profile, WithinPressIsTheNeckLengthAPadCanReach) {
  // The wine glass's stem (7 mm) stays within 2 x 2 mm of its width from where the foot's flank
  // narrows to r 5.5 mm (z = 7.68 mm) to where the bowl's flank widens past it (77.47 mm).
  const testing::Soup s = testing::revolution(
      {{0.0, 0.0}, {0.035, 0.0}, {0.035, 0.003}, {0.0035, 0.008}, {0.0035, 0.075}, {0.040, 0.12}, {0.0, 0.12}}, 64);
  const Mesh m = build_mesh(s.vertices, s.triangles, "glass");
  const auto found = find_profile_constrictions(m, Eigen::Vector3d::UnitZ());
  ASSERT_FALSE(found.empty());
  EXPECT_NEAR(found[0].within_press, 0.07747 - 0.00768, 1.5e-3);
}

TEST(Profile, WiderThanMaxWidthIsNoConstriction) {
  ProfileOptions o;
  o.max_width = 0.025;  // the waist is 30 mm wide
  EXPECT_TRUE(find_profile_constrictions(hourglass(), Eigen::Vector3d::UnitZ(), o).empty());
}

TEST(Profile, BadInputThrows) {
  const Mesh m = hourglass();
  ProfileOptions o;
  o.step = 0;
  EXPECT_THROW(find_profile_constrictions(m, Eigen::Vector3d::UnitZ(), o), std::invalid_argument);
  o = {};
  o.directions = 0;
  EXPECT_THROW(find_profile_constrictions(m, Eigen::Vector3d::UnitZ(), o), std::invalid_argument);
  o = {};
  o.min_ratio = 0.5;
  EXPECT_THROW(width_profile(m, Eigen::Vector3d::UnitZ(), o), std::invalid_argument);
  EXPECT_THROW(find_profile_constrictions(m, Eigen::Vector3d::Zero()), std::invalid_argument);
  EXPECT_THROW(find_profile_constrictions(m, Eigen::Vector3d(NAN, 0, 1)), std::invalid_argument);
}

}  // namespace
}  // namespace quadgrasp
