// Bounded surfaces and constrictions (section IV-D): plane sections (eq. 4) against closed
// forms; a snowman's neck is a constriction with its CCP (eq. 3) at the neck; a capsule's
// cap/body seams and a bottle's flat ends are not; cylinder and hyperboloid bounds.
#include "surfaces/surfaces.hpp"

#include "clustering/approximate.hpp"
#include "clustering/cluster.hpp"
#include "mesh/mesh.hpp"
#include "testing/shapes.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <tuple>

namespace quadgrasp {
namespace {

constexpr double kPi = 3.14159265358979323846;

Quadric axis_quadric(double qx, double qy, double qz) {
  Quadric q;
  q.A = Eigen::Vector3d(qx, qy, qz).asDiagonal();
  q.c = -1.0;
  return q;
}

TEST(PlaneSection, SphereCutByAPlaneIsACircleOfTheRightRadius) {
  const double r = 0.04;
  const Quadric q = axis_quadric(1 / (r * r), 1 / (r * r), 1 / (r * r));
  std::mt19937_64 rng(3);
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector3d n = Eigen::Vector3d(testing::uniform(rng, -1, 1), testing::uniform(rng, -1, 1),
                                              testing::uniform(rng, -1, 1)).normalized();
    const double h = testing::uniform(rng, -0.035, 0.035);
    // Any point of the plane: the foot of h*n plus an in-plane offset.
    const Eigen::Vector3d t = n.cross(Eigen::Vector3d::UnitZ()).normalized();
    const Section s = plane_section(q, h * n + 0.01 * t, n);
    ASSERT_TRUE(s.ellipse);
    EXPECT_NEAR(s.r1, std::sqrt(r * r - h * h), 1e-12);
    EXPECT_NEAR(s.r2, std::sqrt(r * r - h * h), 1e-12);
    EXPECT_NEAR(s.area, kPi * (r * r - h * h), 1e-14);
    EXPECT_LT((s.center - h * n).norm(), 1e-12);
  }
  // A plane that misses the sphere: no real section.
  EXPECT_FALSE(plane_section(q, Eigen::Vector3d(0, 0, 0.05), Eigen::Vector3d::UnitZ()).ellipse);
}

TEST(PlaneSection, HyperboloidWaistGrowsAwayFromTheCentre) {
  const double a = 0.02, b = 0.03, c = 0.05;
  const Quadric q = axis_quadric(1 / (a * a), 1 / (b * b), -1 / (c * c));
  for (double h : {0.0, 0.01, -0.02, 0.04}) {
    const Section s = plane_section(q, Eigen::Vector3d(0.003, -0.002, h), Eigen::Vector3d::UnitZ());
    ASSERT_TRUE(s.ellipse);
    const double f = std::sqrt(1 + h * h / (c * c));
    EXPECT_NEAR(s.r1, a * f, 1e-12);
    EXPECT_NEAR(s.r2, b * f, 1e-12);
    EXPECT_NEAR(std::abs(s.axis1.x()), 1.0, 1e-9);  // the smaller semi-axis first
  }
  // Along the axis the section is a hyperbola.
  EXPECT_FALSE(plane_section(q, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX()).ellipse);
  // Elliptic cylinder cut across its axis at an angle: semi-axes r and r / cos(theta).
  const Quadric cyl = axis_quadric(1 / (a * a), 1 / (a * a), 0);
  const double th = 0.4;
  const Section s = plane_section(cyl, Eigen::Vector3d(0, 0, 0.1),
                                  Eigen::Vector3d(std::sin(th), 0, std::cos(th)));
  ASSERT_TRUE(s.ellipse);
  EXPECT_NEAR(s.r1, a, 1e-12);
  EXPECT_NEAR(s.r2, a / std::cos(th), 1e-12);
}

Mesh to_mesh(const testing::Soup& s, const std::string& name) {
  return build_mesh(s.vertices, s.triangles, name);
}

// Two overlapping spheres (radii 0.05 and 0.035, centres 0.075 apart) as one closed surface.
Mesh snowman(int rings, double* neck_z, double* neck_r) {
  std::tie(*neck_z, *neck_r) = testing::snowman_neck(0.05, 0.035, 0.075);
  return to_mesh(testing::snowman(0.05, 0.035, 0.075, rings), "snowman");
}

// A capsule: cylinder of radius r and length l with hemispherical caps.
Mesh capsule(double r, double l, int rings) {
  std::vector<std::pair<double, double>> prof;
  for (int i = 0; i <= rings; ++i) {
    const double phi = 0.5 * kPi * i / rings;
    prof.emplace_back(i == 0 ? 0.0 : r * std::sin(phi), -r * std::cos(phi));
  }
  for (int i = 1; i < 2 * rings; ++i) prof.emplace_back(r, l * i / (2.0 * rings));
  for (int i = rings; i >= 0; --i) {
    const double phi = 0.5 * kPi * i / rings;
    prof.emplace_back(i == 0 ? 0.0 : r * std::sin(phi), l + r * std::cos(phi));
  }
  return to_mesh(testing::revolution(prof, 2 * rings), "capsule");
}

TEST(BoundSurfaces, SnowmanNeckIsAConstrictionWithItsCcpAtTheNeck) {
  double zn, rn;
  const Mesh mesh = snowman(24, &zn, &rn);
  const MergeTree tree = build_merge_tree(mesh);
  const Approximation ap = approximate(mesh, tree, 1e-3);
  ASSERT_EQ(ap.clusters.size(), 2u);
  const SurfaceSet set = bound_surfaces(mesh, ap);
  ASSERT_EQ(set.boundaries.size(), 1u);
  const Boundary& b = set.boundaries[0];
  EXPECT_TRUE(b.ring) << b.reason;
  EXPECT_TRUE(b.ellipse) << b.reason;
  EXPECT_TRUE(b.constriction) << b.reason;
  EXPECT_EQ(set.constrictions(), 1);
  // CCP: normal along z (pointing from cluster a's side to b's), through the neck.
  EXPECT_GT(std::abs(b.ccp_normal.z()), 0.999);
  EXPECT_NEAR(b.ccp_point.z(), zn, 2e-3);
  EXPECT_NEAR(b.ccp_point.head<2>().norm(), 0.0, 3e-3);  // the cut's boundary zig-zags
  const double za = set.surfaces[b.cluster_a].centroid.z(), zb = set.surfaces[b.cluster_b].centroid.z();
  EXPECT_GT((zb - za) * b.ccp_normal.z(), 0.0);
  // Both sections are near the neck circle, and both grow half a finger width away.
  for (const Section* s : {&b.section_a, &b.section_b}) {
    EXPECT_NEAR(s->r1, rn, 0.003);
    EXPECT_NEAR(s->r2, rn, 0.003);
  }
  EXPECT_GT(b.shifted_a.area, b.section_a.area);
  EXPECT_GT(b.shifted_b.area, b.section_b.area);
  EXPECT_GT(b.coverage, 0.99);
  EXPECT_LT(b.planarity, 0.08);
}

TEST(BoundSurfaces, CapsuleSeamsAreNotConstrictions) {
  const Mesh mesh = capsule(0.03, 0.08, 16);
  const MergeTree tree = build_merge_tree(mesh);
  const Approximation ap = approximate(mesh, tree, 1e-3);
  const SurfaceSet set = bound_surfaces(mesh, ap);
  ASSERT_GE(set.boundaries.size(), 1u);
  EXPECT_EQ(set.constrictions(), 0);
  for (const Boundary& b : set.boundaries) EXPECT_FALSE(b.reason.empty());
  // The body is a cylinder of length ~0.08 with its middle at z = 0.04.
  bool found = false;
  for (const BoundedSurface& s : set.surfaces) {
    if (s.type != QuadricType::kEllipticCylinder) continue;
    found = true;
    EXPECT_GT(s.length, 0.08);  // takes in a band of each cap
    EXPECT_LT(s.length, 0.08 + 0.03);
    EXPECT_NEAR(s.middle.z(), 0.04, 0.004);
    EXPECT_NEAR(s.form.radii(0), 0.03, 5e-4);
  }
  EXPECT_TRUE(found);
}

TEST(BoundSurfaces, WaistedBottleHyperboloidHasItsWaistInside) {
  // r(z) = a sqrt(1 + (z - z0)^2 / c^2) between two flat ends: one-sheet hyperboloid side.
  const double a = 0.025, c = 0.06, z0 = 0.05;
  std::vector<std::pair<double, double>> prof;
  for (int i = 0; i <= 40; ++i) {
    const double z = 0.1 * i / 40;
    prof.emplace_back(a * std::sqrt(1 + (z - z0) * (z - z0) / (c * c)), z);
  }
  const Mesh mesh = to_mesh(testing::revolution(prof, 64), "waisted");
  const MergeTree tree = build_merge_tree(mesh);
  const Approximation ap = approximate(mesh, tree, 1e-3);
  const SurfaceSet set = bound_surfaces(mesh, ap);
  int hyp = 0;
  for (const BoundedSurface& s : set.surfaces) {
    if (s.type != QuadricType::kOneSheetHyperboloid) continue;
    ++hyp;
    EXPECT_TRUE(s.waist_inside);
    EXPECT_NEAR(s.waist_center.z(), z0, 1e-3);
    EXPECT_NEAR(s.waist_r1, a, 5e-4);
    EXPECT_NEAR(s.waist_r2, a, 5e-4);
  }
  EXPECT_EQ(hyp, 1);
  // The flat ends meet the side in rings, but a plane's section is no ellipse.
  for (const Boundary& b : set.boundaries) {
    EXPECT_FALSE(b.constriction);
    EXPECT_NE(b.reason.find("not an ellipse"), std::string::npos) << b.reason;
  }
}

TEST(BoundSurfaces, BadOptionsAreRefused) {
  double zn, rn;
  const Mesh mesh = snowman(8, &zn, &rn);
  const MergeTree tree = build_merge_tree(mesh);
  const Approximation ap = approximate(mesh, tree, 1e-3);
  SurfaceOptions o;
  o.finger_width = 0;
  try {
    bound_surfaces(mesh, ap, o);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("finger_width must be > 0"), std::string::npos) << e.what();
  }
  o = {};
  o.min_coverage = 2;
  EXPECT_THROW(bound_surfaces(mesh, ap, o), std::invalid_argument);
  const Mesh other = capsule(0.03, 0.05, 6);
  EXPECT_THROW(bound_surfaces(other, ap), std::invalid_argument);
}

}  // namespace
}  // namespace quadgrasp
