// Grasp candidates (section IV): counts per surface type (24/24/8/16), distinct and
// orthonormal gripper frames, grasp points and widths where the geometry puts them, and
// contact points outside a bounded surface flagged.
#include "candidates/candidates.hpp"

#include "clustering/approximate.hpp"
#include "clustering/cluster.hpp"
#include "mesh/mesh.hpp"
#include "testing/shapes.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

namespace quadgrasp {
namespace {

constexpr double kPi = 3.14159265358979323846;

Mesh to_mesh(const testing::Soup& s, const std::string& name) {
  return build_mesh(s.vertices, s.triangles, name);
}

struct Planned {
  Mesh mesh;
  Approximation ap;
  SurfaceSet set;
  std::vector<Candidate> cands;
};

Planned plan(Mesh mesh, double level = 1e-3) {
  Planned p{std::move(mesh), {}, {}, {}};
  const MergeTree tree = build_merge_tree(p.mesh);
  p.ap = approximate(p.mesh, tree, level);
  p.set = bound_surfaces(p.mesh, p.ap);
  p.cands = generate_candidates(p.set);
  return p;
}

void expect_frames_valid(const std::vector<Candidate>& cands) {
  for (const Candidate& c : cands) {
    const Eigen::Matrix3d R = c.X_OG.linear();
    EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-9);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-9);
    EXPECT_LT((c.approach() - R.col(2)).norm(), 1e-15);
    EXPECT_LT((c.closing() - R.col(1)).norm(), 1e-15);
    EXPECT_LT(c.pattern, pattern_count(c.surface));
  }
}

int count(const std::vector<Candidate>& cands, GraspSurface s) {
  int n = 0;
  for (const auto& c : cands) n += c.surface == s;
  return n;
}

TEST(GripperFrame, IsRightHandedWithApproachAndClosing) {
  const Eigen::Isometry3d X =
      gripper_frame(Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(0, 0, -2), Eigen::Vector3d(1, 0, 0.3));
  EXPECT_LT((X.linear().col(2) - Eigen::Vector3d(0, 0, -1)).norm(), 1e-15);
  EXPECT_LT((X.linear().col(1) - Eigen::Vector3d(1, 0, 0)).norm(), 1e-15);  // orthogonalised
  EXPECT_NEAR(X.linear().determinant(), 1.0, 1e-12);
  EXPECT_LT((X.translation() - Eigen::Vector3d(1, 2, 3)).norm(), 1e-15);
  try {
    gripper_frame(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX(), Eigen::Vector3d(2, 0, 0));
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("parallel"), std::string::npos);
  }
  EXPECT_THROW(gripper_frame(Eigen::Vector3d(NAN, 0, 0), Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY()),
               std::invalid_argument);
  EXPECT_THROW(gripper_frame(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY()),
               std::invalid_argument);
}

TEST(Candidates, SphereGets24DistinctEllipsoidGraspsThroughItsCentre) {
  const double r = 0.03;
  Planned p = plan(to_mesh(testing::sphere(r, 2000), "sphere"));
  ASSERT_EQ(p.ap.clusters.size(), 1u);
  ASSERT_EQ(p.cands.size(), 24u);
  expect_frames_valid(p.cands);
  std::set<std::pair<int, int>> seen;  // (approach axis*sign, closing axis*sign) as codes
  const Eigen::Matrix3d& R = p.set.surfaces[0].form.axes;
  for (const Candidate& c : p.cands) {
    EXPECT_EQ(c.surface, GraspSurface::kEllipsoid);
    EXPECT_LT(c.position().norm(), 1e-4);
    EXPECT_NEAR(c.width, 2 * r, 5e-4);  // fitted to the inscribed tessellation
    EXPECT_TRUE(c.on_surface) << c.reason;
    auto code = [&](const Eigen::Vector3d& v) {
      for (int i = 0; i < 3; ++i) {
        const double d = v.dot(R.col(i));
        if (std::abs(std::abs(d) - 1) < 1e-9) return (i + 1) * (d > 0 ? 1 : -1);
      }
      return 0;
    };
    const int a = code(c.approach()), k = code(c.closing());
    EXPECT_NE(a, 0);
    EXPECT_NE(k, 0);
    EXPECT_NE(std::abs(a), std::abs(k));
    seen.insert({a, k});
  }
  EXPECT_EQ(seen.size(), 24u);
}

TEST(Candidates, CapsuleGetsCylinderGraspsAtTheMiddleAndQuarterLengths) {
  // Cylinder r = 0.03, length 0.08 between z = 0 and 0.08, hemispherical caps.
  const double r = 0.03, l = 0.08;
  std::vector<std::pair<double, double>> prof;
  const int rings = 16;
  for (int i = 0; i <= rings; ++i) {
    const double phi = 0.5 * kPi * i / rings;
    prof.emplace_back(i == 0 ? 0.0 : r * std::sin(phi), -r * std::cos(phi));
  }
  for (int i = 1; i < 2 * rings; ++i) prof.emplace_back(r, l * i / (2.0 * rings));
  for (int i = rings; i >= 0; --i) {
    const double phi = 0.5 * kPi * i / rings;
    prof.emplace_back(i == 0 ? 0.0 : r * std::sin(phi), l + r * std::cos(phi));
  }
  Planned p = plan(to_mesh(testing::revolution(prof, 32), "capsule"));
  expect_frames_valid(p.cands);
  ASSERT_EQ(count(p.cands, GraspSurface::kCylinder), 24);
  std::multiset<long> heights;
  for (const Candidate& c : p.cands) {
    if (c.surface == GraspSurface::kCylinder) {
      heights.insert(std::lround(c.position().z() * 1e3));
      EXPECT_LT(c.position().head<2>().norm(), 1e-3);
      EXPECT_NEAR(c.width, 2 * r, 1e-3);
      EXPECT_TRUE(c.on_surface) << c.reason;
      // Approach and closing across the generatrix; the pads' width (x) along it.
      EXPECT_LT(std::abs(c.approach().z()), 2e-3);
      EXPECT_LT(std::abs(c.closing().z()), 2e-3);
      EXPECT_GT(std::abs(c.X_OG.linear().col(0).z()), 1 - 1e-5);
    } else if (c.surface == GraspSurface::kEllipsoid) {
      // A cap reaches its contact points across the axis, not along it.
      const bool along_axis = std::abs(c.closing().z()) > 0.9;
      EXPECT_EQ(c.on_surface, !along_axis) << c.reason;
      if (along_axis) {
        EXPECT_NE(c.reason.find("does not reach"), std::string::npos);
      }
    }
  }
  // Eight each at the middle and +-l/4, l the bounded cylinder's length (the cylinder cluster
  // takes in a band of each cap, where sphere and cylinder agree within the level).
  double length = 0;
  for (const BoundedSurface& s : p.set.surfaces)
    if (s.type == QuadricType::kEllipticCylinder) length = s.length;
  EXPECT_GT(length, l);
  EXPECT_LT(length, l + r);
  std::vector<long> hs(heights.begin(), heights.end());  // mm, ascending
  ASSERT_EQ(hs.size(), 24u);
  EXPECT_NEAR(hs[8], 40, 2);
  EXPECT_EQ(hs[0], hs[7]);
  EXPECT_EQ(hs[8], hs[15]);
  EXPECT_EQ(hs[16], hs[23]);
  EXPECT_NEAR(hs[8] - hs[0], length / 4 * 1e3, 1.01);
  EXPECT_NEAR(hs[16] - hs[8], length / 4 * 1e3, 1.01);
}

TEST(Candidates, WaistedBottleGets8HyperboloidGraspsAtTheWaist) {
  const double a = 0.025, c = 0.06, z0 = 0.05;
  std::vector<std::pair<double, double>> prof;
  for (int i = 0; i <= 40; ++i) {
    const double z = 0.1 * i / 40;
    prof.emplace_back(a * std::sqrt(1 + (z - z0) * (z - z0) / (c * c)), z);
  }
  Planned p = plan(to_mesh(testing::revolution(prof, 64), "waisted"));
  expect_frames_valid(p.cands);
  ASSERT_EQ(count(p.cands, GraspSurface::kHyperboloid), 8);
  for (const Candidate& k : p.cands) {
    if (k.surface != GraspSurface::kHyperboloid) continue;
    EXPECT_NEAR(k.position().z(), z0, 1e-3);
    EXPECT_NEAR(k.width, 2 * a, 1e-3);
    EXPECT_GT(std::abs(k.X_OG.linear().col(0).z()), 1 - 1e-6);
  }
}

TEST(Candidates, SnowmanNeckGets16ConstrictionGrasps) {
  const auto [zn, rn] = testing::snowman_neck(0.05, 0.035, 0.075);
  Planned p = plan(to_mesh(testing::snowman(0.05, 0.035, 0.075, 24), "snowman"));
  expect_frames_valid(p.cands);
  ASSERT_EQ(count(p.cands, GraspSurface::kConstriction), 16);
  ASSERT_EQ(count(p.cands, GraspSurface::kEllipsoid), 48);
  std::set<int> patterns;
  for (const Candidate& c : p.cands) {
    if (c.surface != GraspSurface::kConstriction) continue;
    patterns.insert(c.pattern);
    ASSERT_EQ(c.clusters.size(), 2u);
    EXPECT_EQ(c.boundary, 0);
    EXPECT_NEAR(c.position().z(), zn, 2e-3);
    EXPECT_NEAR(c.width, 2 * rn, 6e-3);
    EXPECT_GT(std::abs(c.X_OG.linear().col(0).z()), 0.999);  // pads straddle the CCP
  }
  EXPECT_EQ(patterns.size(), 16u);
}

}  // namespace
}  // namespace quadgrasp
