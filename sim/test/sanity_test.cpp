// Physics sanity of the simulated pick trial (issue 5): a squeezed cylinder is held after the
// lift; with no grip force it drops; a heavier object slips at a lower torque than a lighter one
// with the same grasp; repeated runs are identical.
#include "sim_test_util.hpp"

#include <gtest/gtest.h>

#include <cstdio>

namespace quadgrasp::sim {
namespace {

void print(const char* what, const TrialResult& r) {
  std::printf("%s: %s\n  reason %s, phase %s, held %d dropped %d slipped %d, sustained %.4f, torsion capacity %.4f N*m, "
              "contacts %d+%d, grip %.2f N, steps %ld, rtf %.1f\n",
              what, r.message.c_str(), to_string(r.failure_reason), to_string(r.phase_reached), r.held, r.dropped,
              r.slipped, r.max_disturbance_sustained, r.torsion_capacity_nm, r.pad_contacts[0], r.pad_contacts[1],
              r.grip_force_n, r.steps, r.sim_time_s / r.wall_time_s);
}

TEST(Sanity, SqueezedCylinderIsHeldAfterLift) {
  const Mesh m = testutil::cylinder(0.03, 0.12);
  TrialRequest q = testutil::side_grasp(m, 0.03, 0.06, 0.3);
  q.settings.grip_force_n = 30.0;
  q.settings.disturb = Disturbance::kNone;
  const TrialResult r = run_trial(q);
  print("cylinder 30 N", r);
  EXPECT_EQ(r.failure_reason, FailureReason::kNone) << r.failure_message;
  EXPECT_TRUE(r.held);
  EXPECT_FALSE(r.dropped);
  EXPECT_EQ(r.phase_reached, TrialPhase::kDone);
  EXPECT_LT(r.slip_mm, 3.0);
  EXPECT_GE(r.contact_count, 6);  // of at most 2 x 2 lumped contacts per pad
  EXPECT_NEAR(r.grip_force_n, 30.0, 3.0);  // force-limited before the 2 mm depth (~59 N)
}

TrialResult torque_trial(const Mesh& m, double mass, double grip) {
  TrialRequest q = testutil::side_grasp(m, 0.03, 0.06, mass);
  q.settings.grip_force_n = grip;
  q.settings.disturb = Disturbance::kTorque;
  q.settings.disturb_rate = 0.5;
  return run_trial(q);
}

TEST(Sanity, NoGripForceGraspsNothingAndAWeakGripDrops) {
  const Mesh m = testutil::cylinder(0.03, 0.12);
  TrialRequest q = testutil::side_grasp(m, 0.03, 0.06, 0.3);
  q.settings.grip_force_n = 0.0;
  q.settings.grip_force_zero_means_max = false;
  q.settings.disturb = Disturbance::kNone;
  const TrialResult zero = run_trial(q);
  print("cylinder 0 N", zero);
  EXPECT_FALSE(zero.held);
  EXPECT_EQ(zero.failure_reason, FailureReason::kNoContact) << zero.failure_message;
  // 0.5 N per finger with mu 0.5 carries 0.5 N of the 2.9 N weight: it must fall while lifting.
  q.settings.grip_force_n = 0.5;
  const TrialResult weak = run_trial(q);
  print("cylinder 0.5 N", weak);
  EXPECT_FALSE(weak.held);
  EXPECT_TRUE(weak.dropped);
  EXPECT_EQ(weak.failure_reason, FailureReason::kDroppedLift) << weak.failure_message;
}

TEST(Sanity, HeavierObjectSlipsAtALowerTorque) {
  const Mesh m = testutil::cylinder(0.03, 0.12);
  // 2 kg weighs 19.6 N of the 30 N the pads' friction can carry (2 x 0.5 x 30 N): a soft-finger
  // limit surface leaves sqrt(1 - 0.65^2) = 0.76 of the torsional capacity for the disturbance
  // (measured 0.87).
  const TrialResult light = torque_trial(m, 0.1, 30.0);
  const TrialResult heavy = torque_trial(m, 2.0, 30.0);
  print("light 0.1 kg", light);
  print("heavy 2.0 kg", heavy);
  ASSERT_TRUE(light.held && heavy.held);
  EXPECT_TRUE(light.slipped);
  EXPECT_TRUE(heavy.slipped);
  EXPECT_GT(light.max_disturbance_sustained, 0.05);
  EXPECT_LT(heavy.max_disturbance_sustained, 0.9 * light.max_disturbance_sustained);
}

TEST(Sanity, SustainedTorqueMatchesTheContactsTorsionalCapacity) {
  // Light object: the friction is nearly all available for torsion, so the torque to slip is the
  // pad contacts' sum of mu f_i r_i (computed independently from the pads' penetration).
  const Mesh m = testutil::cylinder(0.03, 0.12);
  const TrialResult r = torque_trial(m, 0.1, 30.0);
  print("cylinder 0.1 kg", r);
  ASSERT_TRUE(r.held);
  EXPECT_TRUE(r.slipped);
  EXPECT_NEAR(r.max_disturbance_sustained, r.torsion_capacity_nm, 0.25 * r.torsion_capacity_nm);
}

TEST(Sanity, APullSlipsWhenWeightAndPullExceedTheFriction) {
  // The force disturbance (a downward pull on the object, ramped): with two pads pressing F
  // each and friction mu, the grasp carries 2 mu F along the closing plane; less the weight m g,
  // that is the pull it sustains before slip (Coulomb: 2 x 0.5 x 30 N - 0.3 kg g = 27.1 N).
  const Mesh m = testutil::cylinder(0.03, 0.12);
  TrialRequest q = testutil::side_grasp(m, 0.03, 0.06, 0.3);
  q.settings.grip_force_n = 30.0;
  q.settings.disturb = Disturbance::kForce;
  q.settings.disturb_rate = 10.0;  // N/s
  const TrialResult r = run_trial(q);
  print("cylinder 30 N, pull", r);
  ASSERT_TRUE(r.held) << r.message;
  EXPECT_TRUE(r.slipped || r.dropped) << r.message;
  const double expected = 2 * q.friction_mu * r.grip_force_n - q.mass_kg * 9.81;
  EXPECT_NEAR(r.max_disturbance_sustained, expected, 0.1 * expected) << r.message;
  EXPECT_NE(r.message.find(" N ("), std::string::npos) << r.message;  // newtons, not N*m
}

TEST(Sanity, GripDoesNotDependOnTessellation) {
  const Mesh coarse = testutil::cylinder(0.03, 0.12, 32);
  const Mesh fine = testutil::cylinder(0.03, 0.12, 256);
  const TrialResult a = torque_trial(coarse, 0.3, 30.0);
  const TrialResult b = torque_trial(fine, 0.3, 30.0);
  print("32 segments", a);
  print("256 segments", b);
  ASSERT_TRUE(a.held && b.held);
  EXPECT_NEAR(a.max_disturbance_sustained, b.max_disturbance_sustained, 0.15 * b.max_disturbance_sustained);
  EXPECT_NEAR(a.grip_force_n, b.grip_force_n, 1.0);
}

TEST(Sanity, RepeatedRunsAreIdentical) {
  const Mesh m = testutil::cylinder(0.03, 0.12);
  const TrialResult a = torque_trial(m, 0.3, 30.0);
  const TrialResult b = torque_trial(m, 0.3, 30.0);
  EXPECT_EQ(a.max_disturbance_sustained, b.max_disturbance_sustained);
  EXPECT_EQ(a.slip_mm, b.slip_mm);
  EXPECT_EQ(a.slip_deg, b.slip_deg);
  EXPECT_EQ(a.steps, b.steps);
  EXPECT_EQ(a.contact_count, b.contact_count);
  EXPECT_EQ(a.grip_force_n, b.grip_force_n);
  EXPECT_EQ(a.torsion_capacity_nm, b.torsion_capacity_nm);
}

TEST(Sanity, DynamicArmHoldsTheCylinderToo) {
  const Mesh m = testutil::cylinder(0.03, 0.12);
  TrialRequest q = testutil::side_grasp(m, 0.03, 0.06, 0.3);
  q.physics.arm.drive = "dynamic";
  q.settings.grip_force_n = 30.0;
  q.settings.disturb = Disturbance::kNone;
  JointVector taus = JointVector::Zero();
  TrialCallbacks cb;
  cb.on_state = [&](const TrialState& s) { taus = taus.cwiseMax(s.tau.cwiseAbs()); };
  const TrialResult r = run_trial(q, cb);
  print("dynamic arm", r);
  EXPECT_EQ(r.failure_reason, FailureReason::kNone) << r.failure_message;
  EXPECT_TRUE(r.held);
  EXPECT_LT(r.slip_mm, 3.0);
  EXPECT_GT(taus[1], 10.0);  // the shoulder carries the arm: its motor torque is reported
}

TEST(Sanity, PhasesAreReportedInOrder) {
  const Mesh m = testutil::cylinder(0.03, 0.12);
  TrialRequest q = testutil::side_grasp(m, 0.03, 0.06, 0.3);
  q.settings.grip_force_n = 30.0;
  std::vector<int> phases;
  int states = 0;
  TrialCallbacks cb;
  cb.on_phase = [&](const TrialState& s) { phases.push_back(static_cast<int>(s.phase)); };
  cb.on_state = [&](const TrialState&) { ++states; };
  const TrialResult r = run_trial(q, cb);
  EXPECT_EQ(phases, (std::vector<int>{1, 2, 3, 4, 5, 6, 7, 8}));
  // 50 Hz of simulated time.
  EXPECT_NEAR(states, r.sim_time_s * 50.0, 2.0);
}

TEST(BadInput, RefusedWithAMessageNamingTheField) {
  const Mesh m = testutil::cylinder(0.03, 0.12);
  TrialRequest q = testutil::side_grasp(m, 0.03, 0.06, 0.3);
  TrialRequest nan = q;
  nan.X_OG.translation().x() = std::nan("");
  EXPECT_THROW(
      {
        try {
          run_trial(nan);
        } catch (const TrialError& e) {
          EXPECT_NE(std::string(e.what()).find("X_OG must be finite"), std::string::npos) << e.what();
          throw;
        }
      },
      TrialError);
  TrialRequest wide = q;
  wide.opening_m = 0.2;
  wide.contact_width_m = 0.19;
  try {
    run_trial(wide);
    ADD_FAILURE() << "an opening beyond the stroke was accepted";
  } catch (const TrialError& e) {
    EXPECT_NE(std::string(e.what()).find("outside the gripper's stroke"), std::string::npos) << e.what();
  }
  // An open mesh: the cylinder without its top cap.
  testing::Soup s = testing::revolution({{0.0, 0.0}, {0.03, 0.0}, {0.03, 0.12}, {0.0, 0.12}}, 32);
  std::vector<Eigen::Vector3i> cup;
  for (const Eigen::Vector3i& t : s.triangles)
    if (!(s.vertices[t[0]].z() > 0.119 && s.vertices[t[1]].z() > 0.119 && s.vertices[t[2]].z() > 0.119))
      cup.push_back(t);
  const Mesh open = build_mesh(s.vertices, cup, "open cup");
  ASSERT_FALSE(open.report.closed());
  TrialRequest o = q;
  o.mesh = &open;
  // It runs: the inertia of its convex hull (the closed cylinder's), contact on the mesh as it is.
  const TrialResult ro = run_trial(o);
  EXPECT_EQ(ro.failure_reason, FailureReason::kNone) << ro.message;
  EXPECT_TRUE(ro.held) << ro.message;
  EXPECT_NE(ro.mass_model.find("convex hull"), std::string::npos) << ro.mass_model;
  EXPECT_NE(ro.mass_model.find("open (32 boundary"), std::string::npos) << ro.mass_model;
  // A flat sheet has no solid stand-in: refused.
  const Mesh sheet = build_mesh({{0, 0, 0}, {0.05, 0, 0}, {0.05, 0.05, 0}, {0, 0.05, 0}}, {{0, 1, 2}, {0, 2, 3}}, "sheet");
  TrialRequest sh = q;
  sh.mesh = &sheet;
  try {
    run_trial(sh);
    ADD_FAILURE() << "a flat mesh was accepted";
  } catch (const TrialError& e) {
    EXPECT_NE(std::string(e.what()).find("no solid to simulate"), std::string::npos) << e.what();
  }
  TrialRequest neg = q;
  neg.mass_kg = -1;
  EXPECT_THROW(run_trial(neg), TrialError);
  TrialRequest mu = q;
  mu.friction_mu = -0.1;
  EXPECT_THROW(run_trial(mu), TrialError);
  TrialRequest cfg = q;
  cfg.physics.pad.grid = {0, 2};
  try {
    run_trial(cfg);
    ADD_FAILURE() << "a bad physics config was accepted";
  } catch (const TrialError& e) {
    EXPECT_NE(std::string(e.what()).find("physics config: pad.grid[0] must be in 1..64, got 0"), std::string::npos)
        << e.what();
  }
  // The wrist tilt (sim/test/tilt_test.cpp) takes a rate >= 0 (0 = the default) and at most pi rad.
  TrialRequest tilt = q;
  tilt.settings.disturb = Disturbance::kTilt;
  tilt.settings.disturb_max = 4.0;
  try {
    run_trial(tilt);
    ADD_FAILURE() << "a tilt beyond pi was accepted";
  } catch (const TrialError& e) {
    EXPECT_NE(std::string(e.what()).find("settings.disturb_max"), std::string::npos) << e.what();
  }
  tilt.settings.disturb_max = 0;
  tilt.settings.disturb_rate = -0.1;
  EXPECT_THROW(run_trial(tilt), TrialError);
  TrialRequest zero_torque_rate = q;
  zero_torque_rate.settings.disturb_rate = 0;  // the torque ramp has no "0 = default"
  EXPECT_THROW(run_trial(zero_torque_rate), TrialError);
  TrialRequest none = q;
  none.mesh = nullptr;
  EXPECT_THROW(run_trial(none), TrialError);
}

TEST(Outcomes, UnreachableAndCollisionAreResults) {
  const Mesh m = testutil::cylinder(0.03, 0.12);
  TrialRequest far = testutil::side_grasp(m, 0.03, 0.06, 0.3);
  far.X_WO.translation().x() = 2.0;
  const TrialResult u = run_trial(far);
  print("far", u);
  EXPECT_EQ(u.failure_reason, FailureReason::kUnreachable);
  EXPECT_EQ(u.phase_reached, TrialPhase::kPlanningPath);
  EXPECT_NE(u.failure_message.find("reach"), std::string::npos) << u.failure_message;
  // Grasp point 6 cm further along the approach: the palm's face (8 cm behind the grasp point)
  // ends up inside the cylinder, so the gripper runs into it while approaching.
  TrialRequest deep = testutil::side_grasp(m, 0.03, 0.06, 0.3);
  deep.X_OG.translation() += 0.06 * deep.X_OG.linear().col(2);
  const TrialResult c = run_trial(deep);
  print("deep", c);
  EXPECT_EQ(c.failure_reason, FailureReason::kCollision);
  EXPECT_EQ(c.phase_reached, TrialPhase::kApproach);
  EXPECT_FALSE(c.held);
}

}  // namespace
}  // namespace quadgrasp::sim
