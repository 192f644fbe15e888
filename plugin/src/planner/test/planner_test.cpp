// The planner (stage 10): a snowman's neck is found and its constriction grasp outranks the
// convex ones; results are deterministic and the clustering is cached per mesh hash; the
// support plane excludes approaches from below and a finger that would hit the neighbouring
// surface is excluded (Fig. 3); bad requests throw with their messages; an object with no
// usable surface gives an empty plan with its reason; on the bundled tokkuri no valid candidate
// puts an arm link into the table (the floor check).
#include "planner/planner.hpp"

#include "testing/shapes.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <regex>
#include <string>
#include <vector>

namespace quadgrasp {
namespace {

Mesh snowman() {
  // Two overlapping spheres (radii 0.04 and 0.03, centres 0.06 apart) standing on z = 0.
  const testing::Soup s = testing::snowman(0.04, 0.03, 0.06, 24, 0.04);
  return build_mesh(s.vertices, s.triangles, "snowman");
}

PlannerSettings fast_settings() {
  PlannerSettings s;
  s.error_levels = {1e-3};
  return s;
}

TEST(Planner, SnowmanNeckConstrictionOutranksConvexGrasps) {
  const Mesh mesh = snowman();
  Planner planner;
  PlanRequest req;
  req.mesh = &mesh;
  req.settings = fast_settings();
  const PlanResult r = planner.plan(req);
  ASSERT_EQ(r.status, PlanStatus::kOk) << r.message;
  EXPECT_EQ(r.generated_by_type[4], 16);
  const PlanCandidate* cons = r.best(GraspSurface::kConstriction);
  const PlanCandidate* ell = r.best(GraspSurface::kEllipsoid);
  ASSERT_NE(cons, nullptr);
  ASSERT_NE(ell, nullptr);
  EXPECT_GT(cons->stability_index, ell->stability_index);
  EXPECT_LT(cons->rank, ell->rank);
  EXPECT_EQ(cons->stress_model, StressModel::kHyperbolicParaboloid);
  EXPECT_GE(cons->contact_condition, 1);
  EXPECT_TRUE(cons->handfit_converged);
  EXPECT_TRUE(cons->reachable);
  // The neck of the union is at z = r1 + zn.
  const double neck_z = 0.04 + (0.06 * 0.06 + 0.04 * 0.04 - 0.03 * 0.03) / 0.12;
  EXPECT_NEAR(cons->X_OG_initial.translation().z(), neck_z, 3e-3);
  // The hand fit balances the two ridges (body and head flare differently): the pads still
  // straddle the neck.
  EXPECT_NEAR(cons->X_OG.translation().z(), neck_z, 0.5 * req.settings.gripper.pad.width_m);
  for (const PadResult& p : cons->pads) {
    EXPECT_GT(p.area, 0);
    EXPECT_GT(p.e_n, 0);
    EXPECT_NEAR(p.max_torque, 0.5 * 1.0 * p.e_n, 1e-15);
  }
  EXPECT_NEAR(cons->mu_sum_e_n, 0.5 * (cons->pads[0].e_n + cons->pads[1].e_n), 1e-12);
  // Ranks are 1..valid, by score.
  int expect = 1;
  double prev = INFINITY;
  for (const PlanCandidate& c : r.candidates) {
    if (c.status != CandidateStatus::kValid) {
      EXPECT_EQ(c.rank, 0);
      EXPECT_FALSE(c.reason.empty());
      continue;
    }
    EXPECT_EQ(c.rank, expect++);
    EXPECT_LE(c.score, prev + 1e-9);
    prev = c.score;
  }
  EXPECT_EQ(expect - 1, r.valid);
  int excluded = 0;
  for (int n : r.excluded_by_status) excluded += n;
  EXPECT_EQ(excluded + r.valid, r.generated);
  EXPECT_EQ(static_cast<int>(r.candidates.size()), r.generated);  // nothing dropped
}

TEST(Planner, StressMethodsAgreeOnASphereWithItsExactContact) {
  // R = 20 mm pressed 2 mm: the exact contact is the circle r0 = sqrt(2 R d - d^2) = 8.7 mm
  // (inside the 20 x 30 mm pad) with penetration d - R + sqrt(R^2 - r^2); the local paraboloid
  // model (Table II, eq. 9) approximates it with a = sqrt(2 R d) and e_n = 8a/15 (eq. 10).
  const double R = 0.02, d = 0.002;
  const double r0 = std::sqrt(2 * R * d - d * d);
  double m1 = 0, m0 = 0;  // int r delta dA and int delta dA, Simpson in r
  const int n = 20000;
  for (int i = 0; i <= n; ++i) {
    const double r = r0 * i / n, w = (i == 0 || i == n) ? 1 : (i % 2 ? 4 : 2);
    const double delta = d - R + std::sqrt(R * R - r * r);
    m1 += w * r * delta * r;
    m0 += w * delta * r;
  }
  const double en_exact = m1 / m0, a = std::sqrt(2 * R * d);
  const testing::Soup s = testing::sphere(R, 4000);
  const Mesh mesh = build_mesh(s.vertices, s.triangles, "sphere");
  Planner planner;
  PlanRequest req;
  req.mesh = &mesh;
  req.settings = fast_settings();
  req.settings.support_plane = false;
  req.settings.check_reach = false;
  double e[3];
  const StressMethod methods[3] = {StressMethod::kAuto, StressMethod::kClosedForm, StressMethod::kNumericMesh};
  for (int m = 0; m < 3; ++m) {
    req.settings.stress_method = methods[m];
    const PlanResult r = planner.plan(req);
    const PlanCandidate* c = r.best(GraspSurface::kEllipsoid);
    ASSERT_NE(c, nullptr) << r.message;
    EXPECT_EQ(c->stress_model, StressModel::kParaboloid);
    e[m] = c->pads[0].e_n;
    EXPECT_NEAR(c->pads[0].kappa_u * R, 1.0, 0.01);
    EXPECT_NEAR(c->pads[0].kappa_v * R, 1.0, 0.01);
    if (m != 1) {
      EXPECT_NEAR(c->pads[0].area, 3.14159265358979 * r0 * r0, 0.02 * 3.14159265358979 * r0 * r0) << m;
    }
  }
  EXPECT_NEAR(e[0], en_exact, 0.005 * en_exact);          // pad grid on the fitted quadric
  EXPECT_NEAR(e[1], 8 * a / 15, 0.005 * 8 * a / 15);      // the paraboloid model's closed form
  EXPECT_NEAR(e[1], en_exact, 0.03 * en_exact);           // ... which is 2 % above the sphere's
  EXPECT_NEAR(e[2], en_exact, 0.01 * en_exact);           // the mesh itself
}

TEST(Planner, TableExcludesApproachesFromBelow) {
  const Mesh mesh = snowman();
  Planner planner;
  PlanRequest req;
  req.mesh = &mesh;
  req.settings = fast_settings();
  const PlanResult r = planner.plan(req);
  int from_below = 0;
  for (const PlanCandidate& c : r.candidates) {
    if (c.X_OG_initial.linear().col(2).z() > 0.99 && c.X_OG_initial.translation().z() < 0.06) {
      ++from_below;  // approach +z in O: the palm below the object, under the table
      EXPECT_EQ(c.status, CandidateStatus::kCollision) << c.reason;
      EXPECT_TRUE(c.collision_flags & 2) << c.reason;
    }
  }
  EXPECT_GT(from_below, 0);
  // Without the table they are not excluded for the support.
  req.settings.support_plane = false;
  const PlanResult r2 = planner.plan(req);
  for (const PlanCandidate& c : r2.candidates) EXPECT_FALSE(c.collision_flags & 2);
}

TEST(Planner, FingerHittingTheNeighbouringSurfaceIsExcluded) {
  // Grasping the head sideways, closing along z (pads above and below the head): the lower
  // pad and finger must pass through the body. Fig. 3's case.
  const Mesh mesh = snowman();
  Planner planner;
  PlanRequest req;
  req.mesh = &mesh;
  req.settings = fast_settings();
  req.settings.support_plane = false;
  const PlanResult r = planner.plan(req);
  int hit = 0;
  for (const PlanCandidate& c : r.candidates) {
    if (c.surface != GraspSurface::kEllipsoid) continue;
    const bool head = c.X_OG_initial.translation().z() > 0.08;
    const bool vertical_closing = std::abs(c.X_OG_initial.linear().col(1).z()) > 0.99;
    if (head && vertical_closing && c.status == CandidateStatus::kCollision && (c.collision_flags & 1)) ++hit;
  }
  EXPECT_GT(hit, 0);
}

TEST(Planner, DeterministicAndCachedPerMeshHash) {
  const Mesh mesh = snowman();
  Planner planner;
  PlanRequest req;
  req.mesh = &mesh;
  req.settings = fast_settings();
  const PlanResult a = planner.plan(req);
  EXPECT_FALSE(a.cached);
  EXPECT_EQ(planner.cache_size(), 1u);
  const PlanResult b = planner.plan(req);
  EXPECT_TRUE(b.cached);
  EXPECT_EQ(a.mesh_hash, b.mesh_hash);
  ASSERT_EQ(a.candidates.size(), b.candidates.size());
  for (std::size_t i = 0; i < a.candidates.size(); ++i) {
    EXPECT_EQ(a.candidates[i].id, b.candidates[i].id);
    EXPECT_EQ(a.candidates[i].status, b.candidates[i].status);
    EXPECT_EQ(a.candidates[i].stability_index, b.candidates[i].stability_index);
    EXPECT_EQ(a.candidates[i].X_OG.matrix(), b.candidates[i].X_OG.matrix());
    EXPECT_EQ(a.candidates[i].ik_joints, b.candidates[i].ik_joints);
  }
  req.no_cache = true;
  const PlanResult c = planner.plan(req);
  EXPECT_FALSE(c.cached);
  ASSERT_EQ(c.candidates.size(), a.candidates.size());
  EXPECT_EQ(c.candidates[0].stability_index, a.candidates[0].stability_index);
  // A different mesh is another entry.
  testing::Soup s = testing::sphere(0.03, 1500);
  const Mesh other = build_mesh(s.vertices, s.triangles, "sphere");
  req.mesh = &other;
  req.no_cache = false;
  planner.plan(req);
  EXPECT_EQ(planner.cache_size(), 2u);
  EXPECT_NE(mesh_hash(other), mesh_hash(mesh));
}

TEST(Planner, MaxCandidatesAndSurfaceTypeFilter) {
  const Mesh mesh = snowman();
  Planner planner;
  PlanRequest req;
  req.mesh = &mesh;
  req.settings = fast_settings();
  req.settings.surface_types = 1 << static_cast<int>(GraspSurface::kConstriction);
  req.settings.max_candidates = 3;
  const PlanResult r = planner.plan(req);
  EXPECT_EQ(r.generated, 16);
  ASSERT_EQ(r.candidates.size(), 3u);
  for (const auto& c : r.candidates) EXPECT_EQ(c.surface, GraspSurface::kConstriction);
}

void expect_plan_error(const PlanRequest& req, const std::string& needle) {
  Planner planner;
  try {
    planner.plan(req);
    FAIL() << "no PlanError for " << needle;
  } catch (const PlanError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(Planner, BadRequestsThrowWithTheirMessages) {
  const Mesh mesh = snowman();
  PlanRequest req;
  req.mesh = &mesh;
  req.settings = fast_settings();
  PlanRequest r = req;
  r.settings.friction_mu = -0.1;
  expect_plan_error(r, "friction_mu must be in [0, 5], got -0.1");
  r = req;
  r.settings.gripper.pad.width_m = 0;
  expect_plan_error(r, "pad.width_m");
  r = req;
  r.settings.gripper.stroke.max_opening_m = 0;  // a gripper that cannot open
  expect_plan_error(r, "stroke");
  r = req;
  r.settings.X_WO.translation().x() = NAN;
  expect_plan_error(r, "placement X_WO is not finite");
  r = req;
  r.settings.pad_depth = 0;
  expect_plan_error(r, "pad_depth");
  r = req;
  r.settings.error_levels = {};
  expect_plan_error(r, "error_levels is empty");
  const Mesh empty;
  r = req;
  r.mesh = &empty;
  expect_plan_error(r, "mesh is empty");
  r = req;
  r.mesh = nullptr;
  expect_plan_error(r, "no mesh");
}

// The bundled tokkuri at the default placement, as quadgrasp_plan stands it (lowest point on
// the table top), default settings. Its low side grasps with a horizontal approach put the
// wrist (arm link 6, a 55 mm capsule along the approach) into the table, which the simulator
// found; with the floor check none of them is valid, and each is excluded as unreachable
// naming the link and the pose.
TEST(Planner, TokkuriValidCandidatesKeepTheArmAboveTheTable) {
  const Mesh loaded = load_mesh(std::string(QG_SOURCE_DIR) + "/models/objects/tokkuri.ply");
  std::vector<Eigen::Vector3d> v = loaded.vertices;
  double zmin = INFINITY;
  for (const auto& p : v) zmin = std::min(zmin, p.z());
  for (auto& p : v) p.z() -= zmin;
  const Mesh mesh = build_mesh(std::move(v), loaded.triangles, "tokkuri");
  Planner planner;
  PlanRequest req;
  req.mesh = &mesh;
  const PlannerSettings& S = req.settings;
  const PlanResult r = planner.plan(req);
  ASSERT_EQ(r.status, PlanStatus::kOk) << r.message;
  ASSERT_GT(r.valid, 0);
  const double table = S.support_plane_height;
  int valid = 0, floor_refused = 0;
  for (const PlanCandidate& c : r.candidates) {
    if (c.status == CandidateStatus::kValid) {
      ++valid;
      ASSERT_TRUE(c.reach_checked && c.reachable);
      const ArmClearance g = arm_table_clearance(S.arm, c.ik_joints, table);
      const ArmClearance pre = arm_table_clearance(S.arm, c.pregrasp_joints, table);
      EXPECT_GE(g.clearance_m, 0.0) << "#" << c.id << ": link " << g.link;
      EXPECT_GE(pre.clearance_m, 0.0) << "#" << c.id << ": link " << pre.link;
      EXPECT_EQ(c.arm_clearance, std::min(g.clearance_m, pre.clearance_m)) << c.id;
      // The pre-grasp configuration is the grasp pose moved back along -z of G.
      const Eigen::Isometry3d X_WG = S.X_WO * c.X_OG;
      const Eigen::Isometry3d X_pre = forward_kinematics(S.arm, c.pregrasp_joints) * S.gripper.X_FG();
      EXPECT_LT((X_pre.translation() - (X_WG * Eigen::Vector3d(0, 0, -S.gripper.approach.distance_m))).norm(), 2e-4)
          << c.id;
      // A grasp point less than link 6's radius above the table with a horizontal approach
      // cannot be valid (the wrist lies along the approach at the grasp height).
      const double h = X_WG.translation().z() - table;
      if (std::abs(X_WG.linear().col(2).z()) < 0.05) {
        EXPECT_GE(h, S.arm.link_radius_m[5] - 1e-3) << c.id;
      }
    } else if (c.status == CandidateStatus::kUnreachable && c.reason.find("into the table") != std::string::npos) {
      ++floor_refused;
      EXPECT_TRUE(std::regex_search(c.reason, std::regex("^PA10 at the (grasp pose|pre-grasp pose \\(100 mm back "
                                                         "along the approach\\)): arm link [3-7] would be [0-9.]+ mm "
                                                         "into the table \\(floor z 0\\.100 m\\)")))
          << c.reason;
      EXPECT_LT(c.arm_clearance, 0.0) << c.id;
      EXPECT_FALSE(c.reachable);
    }
  }
  EXPECT_EQ(valid, r.valid);
  EXPECT_GT(floor_refused, 0);  // the low side grasps, valid before the floor check
  EXPECT_EQ(static_cast<int>(r.candidates.size()), r.generated);  // nothing dropped
  RecordProperty("valid", r.valid);
  RecordProperty("floor_refused", floor_refused);
  // Without the table the same grasps are not refused for it.
  req.settings.support_plane = false;
  const PlanResult nt = planner.plan(req);
  for (const PlanCandidate& c : nt.candidates) {
    EXPECT_EQ(c.reason.find("into the table"), std::string::npos) << c.reason;
    EXPECT_EQ(c.arm_clearance, INFINITY);
  }
}

TEST(Planner, NoUsableSurfaceIsAnEmptyPlanWithItsReason) {
  // A cube: six planes, nothing graspable by the paper's types.
  std::vector<Eigen::Vector3d> v;
  for (int i = 0; i < 8; ++i) v.emplace_back(i & 1 ? 0.05 : 0, i & 2 ? 0.05 : 0, i & 4 ? 0.05 : 0);
  const std::vector<Eigen::Vector3i> t = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                                          {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  const Mesh cube = build_mesh(v, t, "cube");
  Planner planner;
  PlanRequest req;
  req.mesh = &cube;
  req.settings = fast_settings();
  const PlanResult r = planner.plan(req);
  EXPECT_EQ(r.status, PlanStatus::kNoUsableSurface);
  EXPECT_TRUE(r.candidates.empty());
  EXPECT_NE(r.message.find("no ellipsoid"), std::string::npos) << r.message;
}

}  // namespace
}  // namespace quadgrasp
