// The wrist-tilt disturbance (Disturbance::kTilt, bus DISTURB_TILT): after HOLD the kinematic arm
// turns the gripper about G's closing axis y (the grasp axis) through G's origin, the point
// between the pads (IK along the way), the angle ramped at disturb_rate, until the object slips
// relative to G, drops, or the ramp ends (disturb_max, where the arm's IK path ends, or where the
// arm sweeps a rigid part into the object or the table). max_disturbance_sustained = the tilt
// (rad) at the last step before the onset of slip (1 mm / 1 deg since the ramp began), as for
// the torque ramp.
//
// What it loads: an object whose centre of mass hangs a distance d below the grasp axis (the
// tokkuri from its neck, a bar held above its middle) swings up with the gripper like a
// pendulum, and its weight twists the grasp about the grasp axis with m g d sin(angle): the
// torsional load the planner's stability index is about, applied by gravity. The weight's
// direction in G stays in the pads' plane (perpendicular to y), so the tilt does not push the
// object along the closing axis. The tilt at which the object starts to turn in the pads measures
// the torsional friction against gravity, and agrees with the torque ramp's result
// (OnsetTorqueAgreesWithTheTorqueRamp).
#include "mesh/solid.hpp"
#include "mesh/mesh.hpp"
#include "planner/planner.hpp"
#include "sim_test_util.hpp"
#include "trial.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace quadgrasp::sim {
namespace {

const std::string kObjects = std::string(QG_SOURCE_DIR) + "/models/objects/";
constexpr double kG = 9.81;  // physics.json's gravity

void print(const char* what, const TrialResult& r) {
  std::printf("%s: %s\n  reason %s, held %d slipped %d dropped %d, sustained %.4f, at end %.4f, limit %.4f, "
              "grip %.1f N, rtf %.1f\n",
              what, r.message.c_str(), to_string(r.failure_reason), r.held, r.slipped, r.dropped,
              r.max_disturbance_sustained, r.disturbance_at_end, r.disturbance_limit, r.grip_force_n,
              r.sim_time_s / r.wall_time_s);
}

TrialRequest as_tilt(TrialRequest q) {
  q.settings.disturb = Disturbance::kTilt;
  q.settings.disturb_rate = 0;  // default: TrialSettings::kTiltDefaultRate (0.5 rad/s)
  return q;
}

/// The centre of mass's distance from the grasp axis (G's y through G's origin), from the mesh's
/// mass properties: the lever arm of the weight about the axis.
double com_lever(const TrialRequest& q) {
  const MassProperties mp = mass_properties(*q.mesh, q.density_kg_m3, q.mass_kg);
  const Eigen::Vector3d c_G = q.X_OG.inverse() * mp.com;
  return std::hypot(c_G.x(), c_G.z());
}

/// The tokkuri and the planner's first valid constriction candidate (its neck), planned once.
struct Tokkuri {
  Mesh mesh;
  PlanRequest request;
  PlanResult plan;
  const PlanCandidate* neck = nullptr;
};
const Tokkuri& tokkuri() {
  static const Tokkuri* t = [] {
    auto* k = new Tokkuri;
    k->mesh = load_mesh(kObjects + "tokkuri.ply");
    k->request.mesh = &k->mesh;
    k->plan = Planner().plan(k->request);
    for (const PlanCandidate& c : k->plan.candidates)
      if (c.status == CandidateStatus::kValid &&
          (c.surface == GraspSurface::kHyperboloid || c.surface == GraspSurface::kConstriction)) {
        k->neck = &c;
        break;
      }
    return k;
  }();
  return *t;
}

/// The neck grasp with a force limit per finger; with `depth_m` the fingers close that far past
/// first touch unless the limit stops them first (the creased neck takes about 10 N at the
/// planned 2 mm).
TrialRequest neck_grasp(double mass, double grip_n, double depth_m = 0.0) {
  const Tokkuri& t = tokkuri();
  TrialRequest q = request_from_candidate(t.mesh, *t.neck, t.request.settings);
  q.mass_kg = mass;
  q.settings.grip_force_n = grip_n;
  if (depth_m > 0) q.settings.pad_depth_m = depth_m;
  return q;
}

TEST(Tilt, TurnsTheGripperAboutItsOwnClosingAxisThroughTheGraspPoint) {
  // A cylinder grasped from the side 40 mm above its centre of mass, pads pressed 2 mm (56 N):
  // a firm grasp that holds through the whole default ramp.
  const Mesh m = testutil::cylinder(0.03, 0.12);
  const TrialRequest q = as_tilt(testutil::side_grasp(m, 0.03, 0.10, 0.3));
  const double h = default_physics_config().time_step_s;
  const double rate = TrialSettings::kTiltDefaultRate;
  TrialRequest qs = q;
  qs.settings.state_rate_hz = 1.0 / h;  // every step
  bool started = false;
  Eigen::Isometry3d X0 = Eigen::Isometry3d::Identity();
  double origin_dev = 0, rot_err = 0, y_dev = 0, x_err = 0, z_err = 0, max_angle = 0, first_t = -1, last_t = 0;
  TrialCallbacks cb;
  cb.on_state = [&](const TrialState& s) {
    if (s.phase != TrialPhase::kDisturb) return;
    if (!started) {
      X0 = s.X_WG;
      first_t = s.sim_time_s;
      started = true;
    }
    last_t = s.sim_time_s;
    const Eigen::Isometry3d d = X0.inverse() * s.X_WG;  // G now, in G at the ramp's start
    origin_dev = std::max(origin_dev, d.translation().norm());
    // The pose follows Ry(+angle) up to one step of the ramp (the state is read after the step).
    const Eigen::Matrix3d Ry = Eigen::AngleAxisd(s.disturbance, Eigen::Vector3d::UnitY()).toRotationMatrix();
    rot_err = std::max(rot_err, Eigen::AngleAxisd(Ry.transpose() * d.linear()).angle());
    // Axis by axis: y stays put, x and z turn by the angle.
    auto angle = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return std::atan2(a.cross(b).norm(), a.dot(b)); };
    y_dev = std::max(y_dev, angle(d.linear().col(1), Eigen::Vector3d::UnitY()));
    x_err = std::max(x_err, std::abs(angle(d.linear().col(0), Eigen::Vector3d::UnitX()) - s.disturbance));
    z_err = std::max(z_err, std::abs(angle(d.linear().col(2), Eigen::Vector3d::UnitZ()) - s.disturbance));
    max_angle = std::max(max_angle, angle(d.linear().col(0), Eigen::Vector3d::UnitX()));
  };
  const TrialResult r = run_trial(qs, cb);
  print("cylinder side grasp, 0.3 kg", r);
  std::printf("  G origin moved %.3f mm; rotation off Ry(angle) <= %.4f rad; y axis moved <= %.4f rad; x, z turned "
              "by the angle within %.4f, %.4f rad (x up to %.3f rad); disturb phase %.2f s\n",
              1e3 * origin_dev, rot_err, y_dev, x_err, z_err, max_angle, last_t - first_t);
  ASSERT_EQ(r.failure_reason, FailureReason::kNone) << r.failure_message;
  ASSERT_TRUE(started);
  const double one_step = rate * h + 1e-3;  // the ramp's advance in one step, plus IK tolerance
  EXPECT_LT(origin_dev, 0.2e-3);            // linear joint interpolation between 1-degree IK waypoints
  EXPECT_LT(rot_err, one_step);
  EXPECT_LT(y_dev, 2e-3);
  EXPECT_LT(x_err, one_step);
  EXPECT_LT(z_err, one_step);
  EXPECT_NEAR(max_angle, M_PI / 2, one_step);
  // Default ramp: 0.5 rad/s (after 0.1 s of acceleration) to pi/2, then 0.5 s at pi/2.
  EXPECT_DOUBLE_EQ(r.disturbance_limit, TrialSettings::kTiltDefaultMax);
  EXPECT_NEAR(last_t - first_t, 0.05 + M_PI / 2 / 0.5 + 0.5, 0.02);
  // m g d = 0.3 * 9.81 * 0.04 = 0.118 N*m, well below what 56 N of grip resists (0.38 N*m,
  // torque ramp): held through.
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
  // The tokkuri hanging from its neck (the planner's constriction candidate), fingers limited to
  // 10 N: the same grasp and the same torsional friction, twice the weight. Measured: 268 g
  // starts to turn at 0.367 rad (21 deg), 600 g at 0.161 rad (9 deg). With one friction limit
  // T, sin(onset) = T / (m g d): the sines' ratio would be 268/600 = 0.447; measured 0.447.
  // (The smooth-necked tokkuri this model replaced gave 0.49: a heavier object's torque grows
  // twice as fast, and a faster ramp can overshoot the limit a little more before 1 deg of
  // turn; see OnsetTorqueAgreesWithTheTorqueRamp.)
  ASSERT_NE(tokkuri().neck, nullptr);
  const TrialResult light = run_trial(as_tilt(neck_grasp(0.268, 10.0)));
  const TrialResult heavy = run_trial(as_tilt(neck_grasp(0.6, 10.0)));
  print("tokkuri neck 268 g, 10 N", light);
  print("tokkuri neck 600 g, 10 N", heavy);
  ASSERT_EQ(light.failure_reason, FailureReason::kNone) << light.failure_message;
  ASSERT_EQ(heavy.failure_reason, FailureReason::kNone) << heavy.failure_message;
  ASSERT_TRUE(light.held && heavy.held);
  EXPECT_NEAR(light.grip_force_n, heavy.grip_force_n, 0.5);  // the same grasp
  EXPECT_TRUE(light.slipped);
  EXPECT_TRUE(heavy.slipped);
  EXPECT_GT(light.max_disturbance_sustained, 0.2);
  EXPECT_LT(light.max_disturbance_sustained, 1.0);
  EXPECT_GT(heavy.max_disturbance_sustained, 0.05);
  EXPECT_LT(heavy.max_disturbance_sustained, 0.6 * light.max_disturbance_sustained);
  const double sine_ratio = std::sin(heavy.max_disturbance_sustained) / std::sin(light.max_disturbance_sustained);
  std::printf("  sin(onset) heavy / light = %.3f (one friction limit: %.3f)\n", sine_ratio, 0.268 / 0.6);
  EXPECT_NEAR(sine_ratio, 0.268 / 0.6, 0.25 * 0.268 / 0.6);
}

TEST(Tilt, IsDeterministic) {
  // A bar held 80 mm above its centre of mass at 10 N, which slips part-way through the ramp.
  const Mesh m = testutil::cylinder(0.02, 0.20);
  TrialRequest q = as_tilt(testutil::side_grasp(m, 0.02, 0.18, 0.3));
  q.settings.grip_force_n = 10.0;
  const TrialResult a = run_trial(q), b = run_trial(q);
  print("bar 0.3 kg, 10 N", a);
  ASSERT_EQ(a.failure_reason, FailureReason::kNone) << a.failure_message;
  EXPECT_TRUE(a.slipped);
  EXPECT_EQ(a.max_disturbance_sustained, b.max_disturbance_sustained);
  EXPECT_EQ(a.disturbance_at_end, b.disturbance_at_end);
  EXPECT_EQ(a.slip_mm, b.slip_mm);
  EXPECT_EQ(a.slip_deg, b.slip_deg);
  EXPECT_EQ(a.steps, b.steps);
  EXPECT_EQ(a.grip_force_n, b.grip_force_n);
  EXPECT_EQ(a.slipped, b.slipped);
}

TEST(Tilt, OnsetTorqueAgreesWithTheTorqueRamp) {
  // The two probes measure the same torsional friction: the weight's torque at the tilt's onset
  // of slip, m g d sin(onset) (d from the mesh's mass properties), against the torque ramp's
  // max_disturbance_sustained for the same grasp at the same grip force. Agreement within 30 %.
  //
  // Measured (tilt 0.5 rad/s, torque ramp 0.2 N*m/s): tokkuri neck 10 N 268 g 0.049 vs 0.060
  // N*m (0.82), 600 g 0.049 vs 0.059 (0.84); 40 N 600 g 0.235 vs 0.246 (0.96);
  // bar 10 N 0.3 kg 0.067 vs 0.074 (0.90), 0.6 kg 0.074 vs 0.072 (1.02). The tilt reads a little
  // low where its torque grows slowly: both probes' onset depends on the ramp rate (the onset
  // rule waits for 1 deg of turn, and the faster the load grows past the friction limit, the
  // further it overshoots before that: the torque ramp on the 10 N neck of the earlier, smooth-necked
  // tokkuri gave 0.069, 0.073, 0.079, 0.090 N*m at 0.05, 0.1, 0.2, 0.4 N*m/s), and the tilt's torque grows at m g d cos(angle)
  // 0.5 rad/s, 0.086 N*m/s for the 268 g tokkuri, 0.20 for 600 g.
  //
  // And the slip is a turn about the grasp axis: the object's rotation relative to G at the onset
  // is about G's y, and the grasp point does not shift along the closing axis.
  ASSERT_NE(tokkuri().neck, nullptr);
  const Mesh bar = testutil::cylinder(0.02, 0.20);
  struct Case {
    const char* name;
    TrialRequest q;
  };
  std::vector<Case> cases = {{"tokkuri neck 268 g, 10 N", neck_grasp(0.268, 10.0)},
                             {"tokkuri neck 600 g, 10 N", neck_grasp(0.6, 10.0)},
                             {"tokkuri neck 600 g, 40 N", neck_grasp(0.6, 40.0, 0.008)},
                             {"bar 0.3 kg, 10 N", testutil::side_grasp(bar, 0.02, 0.18, 0.3)},
                             {"bar 0.6 kg, 10 N", testutil::side_grasp(bar, 0.02, 0.18, 0.6)}};
  cases[3].q.settings.grip_force_n = cases[4].q.settings.grip_force_n = 10.0;
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const double d = com_lever(c.q);
    TrialRequest qt = as_tilt(c.q);
    qt.settings.state_rate_hz = 1.0 / default_physics_config().time_step_s;
    bool started = false, onset = false;
    Eigen::Isometry3d X_GO0 = Eigen::Isometry3d::Identity();
    Eigen::Vector3d p = Eigen::Vector3d::Zero(), axis = Eigen::Vector3d::Zero();
    double max_dy = 0;
    TrialCallbacks cb;
    cb.on_state = [&](const TrialState& s) {
      if (s.phase != TrialPhase::kDisturb) return;
      const Eigen::Isometry3d X_GO = s.X_WG.inverse() * s.X_WO;
      if (!started) {
        X_GO0 = X_GO;
        p = X_GO.inverse().translation();  // the grasp point, in O
        started = true;
      }
      const Eigen::Vector3d dp = X_GO * p;
      const Eigen::AngleAxisd rel(X_GO.linear() * X_GO0.linear().transpose());  // in G
      if (!onset) max_dy = std::max(max_dy, std::abs(dp.y()));
      if (!onset && (dp.norm() > 1e-3 || rel.angle() > M_PI / 180)) {
        onset = true;
        axis = rel.axis();
      }
    };
    const TrialResult rt = run_trial(qt, cb);
    TrialRequest qq = c.q;
    qq.settings.disturb = Disturbance::kTorque;
    const TrialResult rq = run_trial(qq);
    const double tau = rt.object_mass_kg * kG * d * std::sin(rt.max_disturbance_sustained);
    std::printf("%s: d %.1f mm; tilt onset %.3f rad (%.1f deg) -> m g d sin = %.4f N*m; torque ramp %.4f N*m; "
                "ratio %.3f; turn axis in G (%.2f %.2f %.2f), shift along y before onset %.2f mm\n",
                c.name, 1e3 * d, rt.max_disturbance_sustained, rt.max_disturbance_sustained * 180 / M_PI, tau,
                rq.max_disturbance_sustained, tau / rq.max_disturbance_sustained, axis.x(), axis.y(), axis.z(),
                1e3 * max_dy);
    ASSERT_EQ(rt.failure_reason, FailureReason::kNone) << rt.failure_message;
    ASSERT_EQ(rq.failure_reason, FailureReason::kNone) << rq.failure_message;
    EXPECT_GT(d, 0.05);  // the centre of mass well off the grasp axis
    EXPECT_NEAR(rt.grip_force_n, rq.grip_force_n, 0.5);
    EXPECT_TRUE(rt.slipped);
    EXPECT_TRUE(rq.slipped);
    EXPECT_NEAR(tau / rq.max_disturbance_sustained, 1.0, 0.3);
    ASSERT_TRUE(onset);
    EXPECT_GT(std::abs(axis.y()), 0.95);
    EXPECT_LT(max_dy, 0.5e-3);
  }
  // Where m g d is below the torque ramp's result the tilt holds to the end: the 268 g tokkuri
  // held with 40 N (pressed 2 mm, its creased neck takes only about 10 N).
  const TrialRequest q = neck_grasp(0.268, 40.0, 0.008);
  TrialRequest qq = q;
  qq.settings.disturb = Disturbance::kTorque;
  const TrialResult rt = run_trial(as_tilt(q)), rq = run_trial(qq);
  const double mgd = rt.object_mass_kg * kG * com_lever(q);
  print("tokkuri neck 268 g, 40 N", rt);
  std::printf("  m g d %.4f N*m, torque ramp %.4f N*m\n", mgd, rq.max_disturbance_sustained);
  ASSERT_EQ(rt.failure_reason, FailureReason::kNone) << rt.failure_message;
  EXPECT_LT(mgd, 0.8 * rq.max_disturbance_sustained);
  EXPECT_TRUE(rt.held);
  EXPECT_FALSE(rt.slipped);
  EXPECT_DOUBLE_EQ(rt.max_disturbance_sustained, M_PI / 2);
}

TEST(Tilt, WhereTheArmRunsOutOfReachTheRampStopsWithANote) {
  // The cylinder moved 0.2 m out and 0.2 m to the side: the side grasp is reachable, but turning
  // it about G's y takes the wrist out of reach after about 1.36 rad.
  const Mesh m = testutil::cylinder(0.03, 0.12);
  TrialRequest q = as_tilt(testutil::side_grasp(m, 0.03, 0.10, 0.3));
  q.X_WO.translation() += Eigen::Vector3d(0.2, 0.2, 0);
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

TEST(Tilt, AContactOfTheArmWithTheObjectEndsTheRamp) {
  // The side-grasped cylinder tilted towards pi: past about 2.45 rad the cylinder's lower end,
  // swung up behind the gripper, meets arm link 5. Without the stop that contact twisted the
  // cylinder 5 deg in the pads (a "slip" at 140 deg, far below what the grasp resists).
  const Mesh m = testutil::cylinder(0.03, 0.12);
  TrialRequest q = as_tilt(testutil::side_grasp(m, 0.03, 0.10, 0.3));
  q.settings.disturb_max = M_PI;
  const TrialResult r = run_trial(q);
  print("cylinder, tilt to pi", r);
  ASSERT_EQ(r.failure_reason, FailureReason::kNone) << r.failure_message;
  EXPECT_TRUE(r.held);
  EXPECT_FALSE(r.slipped);
  EXPECT_FALSE(r.dropped);
  EXPECT_NE(r.disturbance_note.find("tilt stopped at"), std::string::npos) << r.disturbance_note;
  EXPECT_NE(r.disturbance_note.find("hit the object"), std::string::npos) << r.disturbance_note;
  EXPECT_GT(r.disturbance_at_end, M_PI / 2);
  EXPECT_LT(r.disturbance_at_end, r.disturbance_limit);
  EXPECT_LE(r.max_disturbance_sustained, r.disturbance_at_end);
  EXPECT_LT(r.slip_deg, 1.0);
  EXPECT_NE(r.message.find("held until a contact stopped the tilt"), std::string::npos) << r.message;
}

}  // namespace
}  // namespace quadgrasp::sim
