// Tests for stage 6, collision: a pinched sphere with and without the target exclusion and the
// pad allowance; Fig. 3 (a finger running into a neighbouring surface); a support plane that
// blocks an approach from below; the approach sweep (exact and stepped); clearance against
// closed-form distances; bad input; concurrent queries and the complement cache.
#include "collision/collision.hpp"

#include "testing/shapes.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <thread>
#include <vector>

namespace quadgrasp {
namespace {

using Eigen::Isometry3d;
using Eigen::Vector3d;

::testing::AssertionResult Contains(const std::string& text, const std::string& part) {
  if (text.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "\"" << text << "\" does not contain \"" << part << "\"";
}

std::string invalid_argument_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  ADD_FAILURE() << "no std::invalid_argument thrown";
  return "";
}

Mesh to_mesh(const testing::Soup& s) { return build_mesh(s.vertices, s.triangles, "test shape"); }

// Gripper pose in O from its approach (z) and closing (y) directions and its origin.
Isometry3d gripper_pose(const Vector3d& z, const Vector3d& y, const Vector3d& origin) {
  Isometry3d X = Isometry3d::Identity();
  X.linear().col(0) = y.cross(z);
  X.linear().col(1) = y;
  X.linear().col(2) = z;
  X.translation() = origin;
  return X;
}

// Faces all of whose vertices satisfy pred.
std::vector<int> faces_where(const Mesh& m, const std::function<bool(const Vector3d&)>& pred) {
  std::vector<int> out;
  for (int f = 0; f < static_cast<int>(m.num_faces()); ++f) {
    const auto& t = m.triangles[f];
    if (pred(m.vertices[t[0]]) && pred(m.vertices[t[1]]) && pred(m.vertices[t[2]]))
      out.push_back(f);
  }
  return out;
}

// An axis-aligned closed box mesh (12 triangles, outward).
testing::Soup box_soup(const Vector3d& lo, const Vector3d& hi) {
  testing::Soup s;
  for (int c = 0; c < 8; ++c)
    s.vertices.emplace_back((c & 1) ? hi.x() : lo.x(), (c & 2) ? hi.y() : lo.y(),
                            (c & 4) ? hi.z() : lo.z());
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    s.triangles.emplace_back(q[0], q[1], q[2]);
    s.triangles.emplace_back(q[0], q[2], q[3]);
  }
  return s;
}

constexpr double kR = 0.025;          // sphere radius
constexpr double kPress = 0.002;      // the paper's 2 mm press
const double kPinch = 2 * kR - 2 * kPress;
const Vector3d kDown(0, 0, -1), kUp(0, 0, 1), kY(0, 1, 0);

class SphereTest : public ::testing::Test {
 protected:
  // A UV sphere about O's z: rings 22, segments 44, so (0, +-R, 0) are vertices.
  SphereTest() : mesh_(to_mesh(testing::sphere(kR, 2000))) {}
  // The faces under both pads of a pinch along y: the caps |y| > 0.02.
  std::vector<int> caps() const {
    return faces_where(mesh_, [](const Vector3d& p) { return std::abs(p.y()) > 0.02; });
  }
  GripperModel g_ = default_gripper();
  Mesh mesh_;
};

TEST_F(SphereTest, PinchWithTargetExcludedDoesNotCollide) {
  const CollisionScene scene(mesh_);
  const Isometry3d X_OG = gripper_pose(kDown, kY, Vector3d::Zero());
  const std::vector<int> target = caps();
  ASSERT_GT(target.size(), 20u);

  const CollisionResult free = scene.check(g_, X_OG, kPinch, target);
  EXPECT_FALSE(free.collides);
  EXPECT_EQ(free.flags, 0);
  EXPECT_EQ(free.part, "");
  EXPECT_EQ(free.object_triangles_hit, 0);
  EXPECT_TRUE(std::isnan(free.clearance_m));

  // Same pose, nothing excluded: the pads press 2 mm into the sphere.
  const CollisionResult hit = scene.check(g_, X_OG, kPinch, {});
  EXPECT_TRUE(hit.collides);
  EXPECT_EQ(hit.flags, kCollisionObject);
  EXPECT_EQ(hit.part, "pad0");
  EXPECT_GT(hit.object_triangles_hit, 0);
  // Only the pressed caps are hit.
  EXPECT_LE(hit.object_triangles_hit, static_cast<int>(target.size()));

  // Pads alone are the culprits.
  CollisionRequest no_pads;
  no_pads.check_pads = false;
  EXPECT_FALSE(scene.check(g_, X_OG, kPinch, {}, no_pads).collides);
}

TEST_F(SphereTest, PadAllowanceCoversThePress) {
  const CollisionScene scene(mesh_);
  const Isometry3d X_OG = gripper_pose(kDown, kY, Vector3d::Zero());
  // A target smaller than the pressed region: only faces entirely beyond |y| = 0.024.
  const std::vector<int> narrow =
      faces_where(mesh_, [](const Vector3d& p) { return std::abs(p.y()) >= 0.024; });
  ASSERT_FALSE(narrow.empty());
  const CollisionResult rim = scene.check(g_, X_OG, kPinch, narrow);
  EXPECT_EQ(rim.flags, kCollisionObject);  // the pads also press the faces around the target
  // The same answer once the target set's complement is cached (built by a clearance query).
  ASSERT_EQ(scene.cached_target_sets(), 0u);
  CollisionRequest clr;
  clr.compute_clearance = true;
  const CollisionResult rim2 = scene.check(g_, X_OG, kPinch, narrow, clr);
  ASSERT_EQ(scene.cached_target_sets(), 1u);
  const CollisionResult rim3 = scene.check(g_, X_OG, kPinch, narrow);
  for (const CollisionResult* r : {&rim2, &rim3}) {
    EXPECT_EQ(r->flags, rim.flags);
    EXPECT_EQ(r->part, rim.part);
    EXPECT_EQ(r->object_triangles_hit, rim.object_triangles_hit);
  }
  EXPECT_EQ(rim2.clearance_m, 0.0);
  CollisionRequest allow;
  allow.pad_allowance_m = kPress + 0.0005;
  EXPECT_FALSE(scene.check(g_, X_OG, kPinch, narrow, allow).collides);
  EXPECT_FALSE(scene.check(g_, X_OG, kPinch, caps(), allow).collides);
  // Less than the press is not enough without the target.
  allow.pad_allowance_m = 0.001;
  EXPECT_TRUE(scene.check(g_, X_OG, kPinch, {}, allow).collides);
}

TEST(Fig3, FingerHitsTheNeighbouringSurface) {
  // Two stacked spheres: the lower one (R 25 mm at O) is pinched from above; the fingers run up
  // past its top, where the upper one (R 32 mm at z = 45 mm) is wider than the pinch.
  testing::Soup s = testing::sphere(kR, 2000);
  testing::Soup upper = testing::sphere(0.032, 2000);
  upper.transform(Isometry3d(Eigen::Translation3d(0, 0, 0.045)));
  s.append(upper);
  const Mesh mesh = to_mesh(s);
  const int lower_shell = mesh.shell_of_face[0];  // the lower sphere's triangles come first
  std::vector<int> target;
  for (int f = 0; f < static_cast<int>(mesh.num_faces()); ++f) {
    if (mesh.shell_of_face[f] != lower_shell) continue;
    const auto& t = mesh.triangles[f];
    bool under_pad = true;
    for (int i = 0; i < 3; ++i) under_pad = under_pad && std::abs(mesh.vertices[t[i]].y()) > 0.02;
    if (under_pad) target.push_back(f);
  }
  ASSERT_FALSE(target.empty());

  const CollisionScene scene(mesh);
  const GripperModel g = default_gripper();
  const Isometry3d X_OG = gripper_pose(kDown, kY, Vector3d::Zero());
  const CollisionResult r = scene.check(g, X_OG, kPinch, target);
  EXPECT_EQ(r.flags, kCollisionObject);
  EXPECT_EQ(r.part, "finger0");
  EXPECT_GT(r.object_triangles_hit, 0);

  // The palm and the pads are clear of the upper sphere; the lower sphere alone is fine.
  CollisionRequest no_fingers;
  no_fingers.check_fingers = false;
  EXPECT_FALSE(scene.check(g, X_OG, kPinch, target, no_fingers).collides);
  const Mesh lower = to_mesh(testing::sphere(kR, 2000));
  const CollisionScene lower_only(lower);
  const auto lower_caps = faces_where(lower, [](const Vector3d& p) { return std::abs(p.y()) > 0.02; });
  EXPECT_FALSE(lower_only.check(g, X_OG, kPinch, lower_caps).collides);
}

TEST_F(SphereTest, SupportPlaneBlocksAnApproachFromBelow) {
  const SupportPlane table{Vector3d(0, 0, -kR), Vector3d::UnitZ()};  // the sphere's bottom
  const CollisionScene scene(mesh_, table);
  const std::vector<int> target = caps();

  const CollisionResult below = scene.check(g_, gripper_pose(kUp, kY, Vector3d::Zero()), kPinch,
                                            target);
  EXPECT_EQ(below.flags, kCollisionSupport);
  EXPECT_EQ(below.part, "palm");
  EXPECT_EQ(below.object_triangles_hit, 0);

  const CollisionResult above = scene.check(g_, gripper_pose(kDown, kY, Vector3d::Zero()),
                                            kPinch, target);
  EXPECT_EQ(above.flags, 0);

  CollisionRequest no_support;
  no_support.check_support = false;
  EXPECT_FALSE(
      scene.check(g_, gripper_pose(kUp, kY, Vector3d::Zero()), kPinch, target, no_support)
          .collides);
}

TEST_F(SphereTest, ApproachPathThroughTheObject) {
  const CollisionScene scene(mesh_);
  // Approaching along +x; at the final pose the palm (G z in [-0.14, -0.08]) is at O x in
  // [0.06, 0.12], clear of the sphere; 0.1 m back it is at [-0.04, 0.02], through it.
  const Isometry3d X_OG = gripper_pose(Vector3d::UnitX(), kY, Vector3d(0.2, 0, 0));
  EXPECT_EQ(scene.check(g_, X_OG, 0.05, {}).flags, 0);
  CollisionRequest req;
  req.check_approach = true;
  const CollisionResult swept = scene.check(g_, X_OG, 0.05, {}, req);
  EXPECT_EQ(swept.flags, kCollisionApproach);
  EXPECT_EQ(swept.part, "palm");
  EXPECT_EQ(swept.object_triangles_hit, 0);  // counted at the final pose only
  req.approach_steps = 10;
  EXPECT_EQ(scene.check(g_, X_OG, 0.05, {}, req).flags, kCollisionApproach);
  // Final pose 0.3 m out: the whole path is clear.
  req.approach_steps = 0;
  EXPECT_EQ(scene.check(g_, gripper_pose(Vector3d::UnitX(), kY, Vector3d(0.3, 0, 0)), 0.05, {},
                        req).flags,
            0);
}

TEST(Approach, ExactSweepCatchesAThinWallThatCoarseStepsMiss) {
  // A 1 mm wall between the fingers, 0.16 m behind the final grasp point along the approach:
  // the palm is in front of it at the final pose and behind it at the pre-grasp pose.
  const double o = 0.3;
  const CollisionScene scene(
      to_mesh(box_soup(Vector3d(o - 0.1605, -0.01, -0.01), Vector3d(o - 0.1595, 0.01, 0.01))));
  const GripperModel g = default_gripper();
  const Isometry3d X_OG = gripper_pose(Vector3d::UnitX(), kY, Vector3d(o, 0, 0));
  CollisionRequest req;
  req.check_approach = true;
  EXPECT_EQ(scene.check(g, X_OG, 0.1, {}, req).flags, kCollisionApproach);
  req.approach_steps = 1;  // pre-grasp and final only
  EXPECT_EQ(scene.check(g, X_OG, 0.1, {}, req).flags, 0);
  req.approach_steps = 4;  // 25 mm steps: the 60 mm palm covers the wall at one of them
  EXPECT_EQ(scene.check(g, X_OG, 0.1, {}, req).flags, kCollisionApproach);
}

TEST_F(SphereTest, ClearanceMatchesClosedForm) {
  CollisionRequest req;
  req.compute_clearance = true;
  {
    // Wide open over the sphere: the pad faces (|y| = 0.05) are 0.025 from the sphere's
    // vertices (0, +-R, 0); the palm is 0.055 away, the fingers further.
    const CollisionScene scene(mesh_);
    const CollisionResult r =
        scene.check(g_, gripper_pose(kDown, kY, Vector3d::Zero()), 0.10, {}, req);
    EXPECT_FALSE(r.collides);
    EXPECT_NEAR(r.clearance_m, 0.05 - kR, 1e-6);
    EXPECT_EQ(r.clearance_part, "pad0");
    CollisionRequest palm_only = req;
    palm_only.check_fingers = palm_only.check_pads = false;
    EXPECT_NEAR(scene.check(g_, gripper_pose(kDown, kY, Vector3d::Zero()), 0.10, {}, palm_only)
                    .clearance_m,
                0.08 - kR, 1e-6);
  }
  {
    // With the table at the sphere's bottom: the finger tips (G z = 0.02) are 5 mm above it;
    // raised by 10 mm, 15 mm, and the pads are still 0.025 from the sphere.
    const CollisionScene scene(mesh_, SupportPlane{Vector3d(0, 0, -kR), Vector3d::UnitZ()});
    CollisionResult r = scene.check(g_, gripper_pose(kDown, kY, Vector3d::Zero()), 0.10, {}, req);
    EXPECT_NEAR(r.clearance_m, 0.005, 1e-12);
    EXPECT_EQ(r.clearance_part, "finger0");
    r = scene.check(g_, gripper_pose(kDown, kY, Vector3d(0, 0, 0.01)), 0.10, {}, req);
    EXPECT_NEAR(r.clearance_m, 0.015, 1e-12);
    // Raised by 30 mm: the pads' lower edges (O z = 0.015, |y| = 0.05) are nearest, at
    // hypot(0.05, 0.015) - R from the sphere, up to its faceting (chords sag <= 0.07 mm).
    r = scene.check(g_, gripper_pose(kDown, kY, Vector3d(0, 0, 0.03)), 0.10, {}, req);
    EXPECT_NEAR(r.clearance_m, std::hypot(0.05, 0.015) - kR, 1e-4);
    EXPECT_EQ(r.clearance_part, "pad0");
    // Colliding: 0 for the object, the signed depth for the table (the palm's lowest corner
    // at G z = -0.14 is 0.115 below the table when approaching from below).
    r = scene.check(g_, gripper_pose(kDown, kY, Vector3d::Zero()), kPinch, {}, req);
    EXPECT_EQ(r.clearance_m, 0.0);
    r = scene.check(g_, gripper_pose(kUp, kY, Vector3d::Zero()), kPinch, caps(), req);
    EXPECT_NEAR(r.clearance_m, -0.115, 1e-12);
    EXPECT_EQ(r.clearance_part, "palm");
  }
}

TEST_F(SphereTest, ClearanceIgnoresTheTarget) {
  const CollisionScene scene(mesh_);
  CollisionRequest req;
  req.compute_clearance = true;
  const Isometry3d X_OG = gripper_pose(kDown, kY, Vector3d::Zero());
  // The pinch with the caps excluded: positive, and less than the caps' rim can be away
  // (pad face at 0.023, complement vertices at |y| <= 0.0232 within the pad's reach).
  const CollisionResult r = scene.check(g_, X_OG, kPinch, caps(), req);
  EXPECT_FALSE(r.collides);
  EXPECT_GT(r.clearance_m, 0.0);
  EXPECT_LT(r.clearance_m, 0.005);
  // Everything excluded and no table: nothing to measure against.
  std::vector<int> all(mesh_.num_faces());
  for (int f = 0; f < static_cast<int>(all.size()); ++f) all[f] = f;
  EXPECT_EQ(scene.check(g_, X_OG, kPinch, all, req).clearance_m,
            std::numeric_limits<double>::infinity());
}

TEST_F(SphereTest, BadInputThrows) {
  const CollisionScene scene(mesh_);
  const Isometry3d X_OG = gripper_pose(kDown, kY, Vector3d::Zero());
  Isometry3d nan_pose = X_OG;
  nan_pose.translation().x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(Contains(invalid_argument_of([&] { scene.check(g_, nan_pose, kPinch, {}); }),
                       "X_OG is not finite"));
  Isometry3d scaled = X_OG;
  scaled.linear() *= 1.1;
  EXPECT_TRUE(Contains(invalid_argument_of([&] { scene.check(g_, scaled, kPinch, {}); }),
                       "X_OG is not a rigid transform"));
  EXPECT_TRUE(Contains(invalid_argument_of([&] { scene.check(g_, X_OG, 0.17, {}); }),
                       "opening 0.17 m is outside the stroke [0, 0.15] m"));
  EXPECT_TRUE(Contains(invalid_argument_of([&] { scene.check(g_, X_OG, kPinch, {5, 3}); }),
                       "target_faces must be strictly increasing, but target_faces[1] = 3 "
                       "follows 5"));
  EXPECT_TRUE(Contains(invalid_argument_of([&] { scene.check(g_, X_OG, kPinch, {3, 3}); }),
                       "strictly increasing"));
  const int nf = static_cast<int>(mesh_.num_faces());
  EXPECT_TRUE(Contains(invalid_argument_of([&] { scene.check(g_, X_OG, kPinch, {1, nf}); }),
                       "target_faces[1] = " + std::to_string(nf) + " is out of range [0, " +
                           std::to_string(nf) + ")"));
  EXPECT_TRUE(Contains(invalid_argument_of([&] { scene.check(g_, X_OG, kPinch, {-1}); }),
                       "target_faces[0] = -1 is out of range"));
  CollisionRequest req;
  req.pad_allowance_m = 0.005;
  EXPECT_TRUE(Contains(invalid_argument_of([&] { scene.check(g_, X_OG, kPinch, {}, req); }),
                       "pad_allowance_m must be in [0, 0.005) (the pad thickness), got 0.005"));
  req.pad_allowance_m = -0.001;
  EXPECT_THROW(scene.check(g_, X_OG, kPinch, {}, req), std::invalid_argument);
  req = {};
  req.check_approach = true;
  req.approach_steps = -1;
  EXPECT_TRUE(Contains(invalid_argument_of([&] { scene.check(g_, X_OG, kPinch, {}, req); }),
                       "approach_steps must be >= 0, got -1"));
  GripperModel bad = g_;
  bad.pad.width_m = 0;
  EXPECT_THROW(scene.check(bad, X_OG, kPinch, {}), GripperError);

  EXPECT_TRUE(Contains(invalid_argument_of([&] {
                         CollisionScene s(mesh_, SupportPlane{Vector3d::Zero(), Vector3d(0, 0, 2)});
                       }),
                       "support plane normal must be a unit vector, got norm 2"));
  EXPECT_TRUE(Contains(invalid_argument_of([&] {
                         CollisionScene s(mesh_, SupportPlane{Vector3d(0, 0, NAN), kUp});
                       }),
                       "support plane point and normal must be finite"));
  EXPECT_TRUE(Contains(invalid_argument_of([&] { CollisionScene s{Mesh{}}; }),
                       "the mesh has no triangles"));
}

TEST_F(SphereTest, ConcurrentQueriesMatchSerial) {
  const CollisionScene scene(mesh_, SupportPlane{Vector3d(0, 0, -kR), kUp});
  std::mt19937_64 rng(7);
  struct Query {
    Isometry3d X_OG;
    double opening;
    std::vector<int> target;
  };
  std::vector<Query> queries;
  const std::vector<int> target = caps();
  for (int i = 0; i < 40; ++i) {
    Query q{testing::random_pose(rng, 0.06), testing::uniform(rng, 0.0, 0.1), {}};
    // Several target sets, so that the threads build complements concurrently.
    for (int f : target)
      if (f % 5 == i % 5) q.target.push_back(f);
    queries.push_back(q);
  }
  CollisionRequest req;
  req.compute_clearance = true;
  req.check_approach = true;
  std::vector<CollisionResult> serial, parallel(queries.size());
  for (const Query& q : queries) serial.push_back(scene.check(default_gripper(), q.X_OG, q.opening, q.target, req));
  int colliding = 0;
  for (const auto& r : serial) colliding += r.collides;
  EXPECT_GT(colliding, 0);
  EXPECT_LT(colliding, static_cast<int>(serial.size()));
  scene.clear_cache();
  auto work = [&](int start) {
    for (std::size_t i = start; i < queries.size(); i += 2)
      parallel[i] = scene.check(default_gripper(), queries[i].X_OG, queries[i].opening,
                                queries[i].target, req);
  };
  std::thread a(work, 0), b(work, 1);
  a.join();
  b.join();
  for (std::size_t i = 0; i < queries.size(); ++i) {
    EXPECT_EQ(parallel[i].flags, serial[i].flags) << i;
    EXPECT_EQ(parallel[i].part, serial[i].part) << i;
    EXPECT_EQ(parallel[i].object_triangles_hit, serial[i].object_triangles_hit) << i;
    EXPECT_EQ(parallel[i].clearance_m, serial[i].clearance_m) << i;
  }
  EXPECT_EQ(scene.cached_target_sets(), 5u);
}

TEST_F(SphereTest, ComplementCacheIsBounded) {
  const CollisionScene scene(mesh_);
  CollisionRequest req;
  req.compute_clearance = true;
  const Isometry3d X_OG = gripper_pose(kDown, kY, Vector3d(0, 0, 0.2));
  for (int i = 0; i < 70; ++i) scene.check(g_, X_OG, 0.05, {i}, req);
  EXPECT_EQ(scene.cached_target_sets(), CollisionScene::kMaxCachedTargetSets);
  scene.check(g_, X_OG, 0.05, {69}, req);  // cached: no growth
  EXPECT_EQ(scene.cached_target_sets(), CollisionScene::kMaxCachedTargetSets);
  scene.check(g_, X_OG, 0.05, {}, CollisionRequest{});  // no clearance: no complement
  EXPECT_EQ(scene.cached_target_sets(), CollisionScene::kMaxCachedTargetSets);
  scene.clear_cache();
  EXPECT_EQ(scene.cached_target_sets(), 0u);
  CollisionRequest build;
  build.build_complement = true;
  scene.check(g_, X_OG, 0.05, {1, 2}, build);
  EXPECT_EQ(scene.cached_target_sets(), 1u);
}

}  // namespace
}  // namespace quadgrasp
