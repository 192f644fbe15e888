// The wrist-tilt disturbance (Disturbance::kTilt, bus DISTURB_TILT): after HOLD the kinematic arm
// turns the gripper about G's own x axis through G's origin (IK along the way), the angle ramped at
// disturb_rate, until the object slips relative to G, drops, or the ramp ends (disturb_max, or
// where the arm's IK path ends). max_disturbance_sustained = the tilt (rad) at the last step
// before the onset of slip (1 mm / 1 deg since the ramp began), as for the torque ramp.
//
// Which grasps gravity loads: G's x = y (closing) x z (approach). For a horizontal approach (every
// bundled constriction candidate, and testutil::side_grasp) x is vertical, so the tilt is a turn
// about the vertical through the grasp point: the weight's direction in G does not change and
// the grasp is not loaded more (TiltOfAHorizontalGraspIsAYaw). A top-down grasp has x
// horizontal: the tilt swings the object out like a pendulum, and gravity loads the grasp with a
// torque m g d sin(angle) about G's x (d = grasp point to centre of mass) and a growing share of
// the weight along the closing axis (HeavierObjectSlipsAtASmallerTilt).
#include "mesh/mesh.hpp"
#include "planner/planner.hpp"
#include "sim_test_util.hpp"
#include "trial.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

namespace quadgrasp::sim {
namespace {

const std::string kObjects = std::string(QG_SOURCE_DIR) + "/models/objects/";

void print(const char* what, const TrialResult& r) {
  std::printf("%s: %s\n  reason %s, held %d slipped %d dropped %d, tilt sustained %.4f rad, at end %.4f, limit %.4f, "
              "grip %.1f N, rtf %.1f\n",
              what, r.message.c_str(), to_string(r.failure_reason), r.held, r.slipped, r.dropped,
              r.max_disturbance_sustained, r.disturbance_at_end, r.disturbance_limit, r.grip_force_n,
              r.sim_time_s / r.wall_time_s);
}

/// A grasp from above (approach -z of W, closing +y of W, so G's x = -x of W, horizontal) at
/// height z of an object standing on O's z = 0.
TrialRequest top_grasp(const Mesh& m, double r, double z, double mass) {
  TrialRequest q = testutil::side_grasp(m, r, z, mass);
  Eigen::Matrix3d R;
  R.col(2) = -Eigen::Vector3d::UnitZ();
  R.col(1) = Eigen::Vector3d::UnitY();
  R.col(0) = R.col(1).cross(R.col(2));
  q.X_OG.linear() = R;
  q.settings.disturb = Disturbance::kTilt;
  q.settings.disturb_rate = 0;  // default: TrialSettings::kTiltDefaultRate
  return q;
}

TEST(Tilt, TurnsTheGripperAboutItsOwnXAxisThroughTheGraspPoint) {
  const Mesh m = testutil::cylinder(0.03, 0.12);
  TrialRequest q = top_grasp(m, 0.03, 0.10, 0.3);  // pads pressed 2 mm (84 N): a firm grasp
  q.settings.state_rate_hz = 250;                  // every step
  bool started = false;
  Eigen::Isometry3d X0 = Eigen::Isometry3d::Identity();
  double origin_dev = 0, axis_err = 0, first_t = -1, last_t = 0;
  TrialCallbacks cb;
  cb.on_state = [&](const TrialState& s) {
    if (s.phase != TrialPhase::kDisturb) return;
    if (!started) {
      X0 = s.X_WG;
      first_t = s.sim_time_s;
      started = true;
    }
    last_t = s.sim_time_s;
    const Eigen::Isometry3d d = X0.inverse() * s.X_WG;
    origin_dev = std::max(origin_dev, d.translation().norm());
    // The pose follows Rx(angle) up to one step of the ramp (the state is read after the step).
    const Eigen::Matrix3d Rx = Eigen::AngleAxisd(s.disturbance, Eigen::Vector3d::UnitX()).toRotationMatrix();
    axis_err = std::max(axis_err, Eigen::AngleAxisd(Rx.transpose() * d.linear()).angle());
  };
  const TrialResult r = run_trial(q, cb);
  print("cylinder from above, 0.3 kg", r);
  std::printf("  G origin moved %.3f mm, rotation off Rx(angle) by <= %.4f rad, disturb phase %.2f s\n", 1e3 * origin_dev,
              axis_err, last_t - first_t);
  ASSERT_EQ(r.failure_reason, FailureReason::kNone) << r.failure_message;
  ASSERT_TRUE(started);
  EXPECT_LT(origin_dev, 0.2e-3);  // linear joint interpolation between 1-degree IK waypoints
  EXPECT_LT(axis_err, 0.5 * 4 * 0.004 + 1e-3);
  // Default ramp: 0.5 rad/s (after 0.1 s of acceleration) to pi/2, then 0.5 s at pi/2.
  EXPECT_DOUBLE_EQ(r.disturbance_limit, TrialSettings::kTiltDefaultMax);
  EXPECT_NEAR(last_t - first_t, 0.05 + M_PI / 2 / 0.5 + 0.5, 0.02);
  EXPECT_TRUE(r.held);
  EXPECT_FALSE(r.slipped);
  EXPECT_FALSE(r.dropped);
  EXPECT_DOUBLE_EQ(r.max_disturbance_sustained, M_PI / 2);
  EXPECT_DOUBLE_EQ(r.disturbance_at_end, M_PI / 2);
  EXPECT_LT(r.slip_mm, 0.5);
  EXPECT_TRUE(r.disturbance_note.empty()) << r.disturbance_note;
  EXPECT_NE(r.message.find("rad"), std::string::npos) << r.message;
}

TEST(Tilt, HeavierObjectSlipsAtASmallerTilt) {
  // A 20 mm x 200 mm bar grasped from above 80 mm over its centre of mass, pads pressed 0.5 mm
  // (8 N, below the 100 N force limit, so the fingers hold their position). Measured: 0.3 kg
  // sustains 0.98 rad, 0.6 kg 0.26 rad, 0.8 kg slips past the limit after 0.14 rad.
  const Mesh m = testutil::cylinder(0.02, 0.20);
  auto trial = [&](double mass) {
    TrialRequest q = top_grasp(m, 0.02, 0.18, mass);
    q.settings.pad_depth_m = 0.0005;
    return run_trial(q);
  };
  const TrialResult light = trial(0.3), heavy = trial(0.6);
  print("bar 0.3 kg", light);
  print("bar 0.6 kg", heavy);
  ASSERT_TRUE(light.held && heavy.held);
  EXPECT_EQ(light.failure_reason, FailureReason::kNone);
  EXPECT_EQ(heavy.failure_reason, FailureReason::kNone);
  EXPECT_NEAR(light.grip_force_n, heavy.grip_force_n, 0.5);  // the same grasp
  EXPECT_GT(light.max_disturbance_sustained, 0.5);
  EXPECT_LT(light.max_disturbance_sustained, M_PI / 2);  // it does start to slip
  EXPECT_LT(heavy.max_disturbance_sustained, 0.6 * light.max_disturbance_sustained);
  EXPECT_GT(heavy.max_disturbance_sustained, 0.05);
}

TEST(Tilt, TiltOfAHorizontalGraspIsAYawAndIsDeterministic) {
  // The tokkuri at its neck (the planner's best constriction grasp, approached horizontally):
  // G's x is vertical, the tilt turns the gripper about the vertical through the grasp point,
  // and gravity's direction in G stays the same: the neck holds through the whole ramp at 268 g
  // and at 600 g (not "heavier slips earlier": nothing loads it more as the angle grows).
  Mesh mesh = load_mesh(kObjects + "tokkuri.ply");
  Planner planner;
  PlanRequest pr;
  pr.mesh = &mesh;
  const PlanResult plan = planner.plan(pr);
  const PlanCandidate* neck = nullptr;
  for (const PlanCandidate& c : plan.candidates)
    if (c.status == CandidateStatus::kValid &&
        (c.surface == GraspSurface::kHyperboloid || c.surface == GraspSurface::kConstriction)) {
      neck = &c;
      break;
    }
  ASSERT_NE(neck, nullptr);
  auto trial = [&](double mass) {
    TrialRequest q = request_from_candidate(mesh, *neck, pr.settings);
    q.mass_kg = mass;
    q.settings.disturb = Disturbance::kTilt;
    q.settings.disturb_rate = 0.5;
    return run_trial(q);
  };
  const Eigen::Vector3d x_W = (pr.settings.X_WO * neck->X_OG).linear().col(0);
  std::printf("tokkuri neck #%d: G's x in W = (%.3f, %.3f, %.3f)\n", neck->id, x_W.x(), x_W.y(), x_W.z());
  EXPECT_GT(std::abs(x_W.z()), 0.99);
  const TrialResult a = trial(0.268), b = trial(0.268), heavy = trial(0.6);
  print("tokkuri neck 268 g", a);
  print("tokkuri neck 600 g", heavy);
  ASSERT_EQ(a.failure_reason, FailureReason::kNone) << a.failure_message;
  EXPECT_TRUE(a.held);
  EXPECT_FALSE(a.slipped);
  EXPECT_DOUBLE_EQ(a.max_disturbance_sustained, M_PI / 2);
  EXPECT_LT(a.slip_mm, 0.5);
  EXPECT_TRUE(heavy.held);
  EXPECT_FALSE(heavy.slipped);
  EXPECT_DOUBLE_EQ(heavy.max_disturbance_sustained, M_PI / 2);
  // Deterministic: two runs identical.
  EXPECT_EQ(a.max_disturbance_sustained, b.max_disturbance_sustained);
  EXPECT_EQ(a.slip_mm, b.slip_mm);
  EXPECT_EQ(a.slip_deg, b.slip_deg);
  EXPECT_EQ(a.steps, b.steps);
  EXPECT_EQ(a.grip_force_n, b.grip_force_n);
  EXPECT_EQ(a.disturbance_at_end, b.disturbance_at_end);
}

TEST(Tilt, WhereTheArmRunsOutOfReachTheRampStopsWithANote) {
  // The cylinder moved 0.13 m out and 0.2 m to the side: the grasp from above is reachable, but
  // turning it about G's x (W's -x) takes the wrist out of reach after about 0.54 rad.
  const Mesh m = testutil::cylinder(0.03, 0.12);
  TrialRequest q = top_grasp(m, 0.03, 0.10, 0.3);
  q.X_WO.translation() += Eigen::Vector3d(0.13, 0.2, 0);
  q.settings.disturb_max = M_PI;
  const TrialResult r = run_trial(q);
  print("cylinder far out, tilt to pi", r);
  EXPECT_EQ(r.failure_reason, FailureReason::kNone) << r.failure_message;
  EXPECT_TRUE(r.held);
  EXPECT_GT(r.disturbance_limit, 0.1);
  EXPECT_LT(r.disturbance_limit, M_PI - 0.1);
  EXPECT_DOUBLE_EQ(r.disturbance_at_end, r.disturbance_limit);
  EXPECT_LE(r.max_disturbance_sustained, r.disturbance_limit);
  EXPECT_NE(r.disturbance_note.find("by the arm"), std::string::npos) << r.disturbance_note;
  EXPECT_NE(r.message.find(r.disturbance_note), std::string::npos) << r.message;
}

TEST(Tilt, StalledFingersLetTheObjectShiftAlongTheClosingAxis) {
  // A property of the gripper model, pinned here because it sets what a tilt measures at a low
  // force limit: the two finger sliders are independent, each pressing with its force limit.
  // When both stall on the object before their 2 mm target (here 10 N), nothing holds the
  // finger pair's common position: the first small sideways push (the start of the turn, then
  // the weight's growing share along the closing axis) moves object and fingers together along
  // G's y until one finger reaches its target travel, 1.4-1.5 mm here (measured at 0.05 rad). That counts as slip relative to G (1 mm
  // onset) although the object does not slide on the pads, and the grasp holds to pi/2.
  const Mesh m = testutil::cylinder(0.03, 0.12);
  TrialRequest q = top_grasp(m, 0.03, 0.10, 0.1);
  q.settings.grip_force_n = 10.0;
  q.settings.state_rate_hz = 25;
  double max_dy = 0, max_dxz = 0;
  bool started = false;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  TrialCallbacks cb;
  cb.on_state = [&](const TrialState& s) {
    if (s.phase != TrialPhase::kDisturb) return;
    const Eigen::Isometry3d X_GO = s.X_WG.inverse() * s.X_WO;
    if (!started) {
      p = X_GO.inverse().translation();
      started = true;
    }
    const Eigen::Vector3d d = X_GO * p;  // the grasp point's material point, in G
    max_dy = std::max(max_dy, std::abs(d.y()));
    max_dxz = std::max(max_dxz, std::hypot(d.x(), d.z()));
  };
  const TrialResult r = run_trial(q, cb);
  print("cylinder from above, 10 N, 0.1 kg", r);
  std::printf("  relative motion in G: |y| up to %.2f mm, in x-z up to %.2f mm\n", 1e3 * max_dy, 1e3 * max_dxz);
  ASSERT_EQ(r.failure_reason, FailureReason::kNone) << r.failure_message;
  EXPECT_TRUE(r.held);
  EXPECT_FALSE(r.slipped);
  EXPECT_DOUBLE_EQ(r.disturbance_at_end, M_PI / 2);
  EXPECT_LT(r.max_disturbance_sustained, 0.3);  // the onset rule fires on the shift
  EXPECT_GT(max_dy, 1.0e-3);
  EXPECT_LT(max_dy, 2.5e-3);
  EXPECT_LT(max_dxz, 0.5e-3);
}

}  // namespace
}  // namespace quadgrasp::sim
