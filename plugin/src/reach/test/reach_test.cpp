// Tests for stage 9, reach: PA10-7C forward kinematics against a hand-composed product of
// rotations, the tool Jacobian against finite differences, the IK round trip over 100 seeded
// random configurations (>= 97 must succeed, OMPL habit), limits, reach refusals, determinism,
// bad input with its messages, models/pa10.json against the built-in model and broken copies of
// it, grasps of a bottle at the default placement, and the floor check (the links' capsules
// against the table: clearance by hand, a target only reachable through the table refused, the
// clear one of two branches returned).
#include "reach/pa10.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <regex>
#include <string>

#include <unistd.h>

namespace quadgrasp {
namespace {

constexpr double kPi = 3.14159265358979323846;
const std::string kArmFile = std::string(QG_SOURCE_DIR) + "/models/pa10.json";

double rad(double d) { return d * kPi / 180; }

JointVector deg_q(double a, double b, double c, double d, double e, double f, double g) {
  JointVector q;
  q << rad(a), rad(b), rad(c), rad(d), rad(e), rad(f), rad(g);
  return q;
}

JointVector random_q(const ArmModel& arm, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  JointVector q;
  for (int i = 0; i < kArmJoints; ++i) {
    q[i] = arm.joints[i].lower + (arm.joints[i].upper - arm.joints[i].lower) * u(rng);
  }
  return q;
}

Eigen::Isometry3d tool(double d) { return Eigen::Isometry3d(Eigen::Translation3d(0, 0, d)); }

// Errors of q against a target, computed here from FK (not trusted from the solver).
void tool_errors(const ArmModel& arm, const JointVector& q, const Eigen::Isometry3d& X_FT,
                 const Eigen::Isometry3d& X_WT, double* dp, double* dr) {
  const Eigen::Isometry3d X = forward_kinematics(arm, q) * X_FT;
  *dp = (X.translation() - X_WT.translation()).norm();
  *dr = Eigen::AngleAxisd(Eigen::Matrix3d(X.linear().transpose() * X_WT.linear())).angle();
}

// A tool pose with its grasp point at p, approaching along a (T's z), fingers closing
// horizontally (T's x) for a horizontal approach, along W's y for a vertical one.
Eigen::Isometry3d grasp_pose(const Eigen::Vector3d& p, const Eigen::Vector3d& a, bool flip) {
  const Eigen::Vector3d z = a.normalized();
  Eigen::Vector3d x = Eigen::Vector3d::UnitZ().cross(z);
  if (x.norm() < 1e-6) x = Eigen::Vector3d::UnitY();
  x.normalize();
  if (flip) x = -x;
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear().col(0) = x;
  X.linear().col(1) = z.cross(x);
  X.linear().col(2) = z;
  X.translation() = p;
  return X;
}

// ---- forward kinematics ----

TEST(Pa10Kinematics, ZeroConfigurationPointsStraightUp) {
  const ArmModel arm = pa10_default();
  const Eigen::Isometry3d X_WF = forward_kinematics(arm, JointVector::Zero());
  EXPECT_NEAR((X_WF.translation() - Eigen::Vector3d(0, 0, 1.345)).norm(), 0, 1e-15);
  EXPECT_TRUE(X_WF.linear().isApprox(Eigen::Matrix3d::Identity(), 1e-15));
  // Joint origins along z at the cumulative offsets.
  const auto X = joint_frames(arm, JointVector::Zero());
  const double z[] = {0.2, 0.315, 0.595, 0.765, 1.015, 1.265, 1.345, 1.345};
  for (int i = 0; i < 8; ++i) {
    EXPECT_NEAR((X[i].translation() - Eigen::Vector3d(0, 0, z[i])).norm(), 0, 1e-15) << i;
  }
}

// The product written out with explicit rotation matrices, independent of the model's data.
Eigen::Matrix4d hand_fk(const JointVector& q) {
  const auto Tz = [](double d) {
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T(2, 3) = d;
    return T;
  };
  const auto Rz = [](double t) {
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T(0, 0) = std::cos(t), T(0, 1) = -std::sin(t);
    T(1, 0) = std::sin(t), T(1, 1) = std::cos(t);
    return T;
  };
  const auto Rx = [](double t) {
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T(1, 1) = std::cos(t), T(1, 2) = -std::sin(t);
    T(2, 1) = std::sin(t), T(2, 2) = std::cos(t);
    return T;
  };
  return Tz(0.2) * Rz(q[0]) * Tz(0.115) * Rx(q[1]) * Tz(0.28) * Rz(q[2]) * Tz(0.17) * Rx(q[3]) *
         Tz(0.25) * Rz(q[4]) * Tz(0.25) * Rx(q[5]) * Tz(0.08) * Rz(q[6]);
}

TEST(Pa10Kinematics, MatchesHandComposedProduct) {
  const ArmModel arm = pa10_default();
  std::mt19937_64 rng(7);
  for (int k = 0; k < 200; ++k) {
    const JointVector q = random_q(arm, rng);
    const Eigen::Matrix4d M = forward_kinematics(arm, q).matrix();
    EXPECT_LT((M - hand_fk(q)).cwiseAbs().maxCoeff(), 1e-13) << q.transpose();
  }
  // A hand-checked case: J2 at +90 deg tips the arm about +x, so it points along -y.
  const Eigen::Isometry3d X = forward_kinematics(arm, deg_q(0, 90, 0, 0, 0, 0, 0));
  EXPECT_NEAR((X.translation() - Eigen::Vector3d(0, -1.03, 0.315)).norm(), 0, 1e-14);
}

TEST(Pa10Kinematics, WristCentreAndReachBound) {
  const ArmModel arm = pa10_default();
  const ReachBound b = reach_bound(arm);
  EXPECT_NEAR(b.reach, 0.95, 1e-15);
  EXPECT_NEAR((b.p_W_shoulder - Eigen::Vector3d(0, 0, 0.315)).norm(), 0, 1e-15);
  EXPECT_NEAR((b.p_F_wrist - Eigen::Vector3d(0, 0, -0.08)).norm(), 0, 1e-15);
  std::mt19937_64 rng(8);
  for (int k = 0; k < 50; ++k) {
    const JointVector q = random_q(arm, rng);
    const auto X = joint_frames(arm, q);
    // The wrist centre (J6's origin) is the point b.p_F_wrist of F, and the shoulder (J2's
    // origin) does not move; their distance is set by the elbow alone.
    EXPECT_NEAR((X[7] * b.p_F_wrist - X[5].translation()).norm(), 0, 1e-14);
    EXPECT_NEAR((X[1].translation() - b.p_W_shoulder).norm(), 0, 1e-14);
    const double d = (X[5].translation() - b.p_W_shoulder).norm();
    EXPECT_NEAR(d * d, 0.45 * 0.45 + 0.5 * 0.5 + 2 * 0.45 * 0.5 * std::cos(q[3]), 1e-12);
    EXPECT_LE(d, b.reach + 1e-12);
  }
}

TEST(Pa10Kinematics, JacobianMatchesFiniteDifferences) {
  const ArmModel arm = pa10_default();
  const Eigen::Isometry3d X_FT =
      Eigen::Translation3d(0.01, -0.02, 0.15) * Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized());
  std::mt19937_64 rng(9);
  const double h = 1e-6;
  for (int k = 0; k < 20; ++k) {
    const JointVector q = random_q(arm, rng);
    const ArmJacobian J = tool_jacobian(arm, q, X_FT);
    for (int i = 0; i < kArmJoints; ++i) {
      JointVector qp = q, qm = q;
      qp[i] += h;
      qm[i] -= h;
      const Eigen::Isometry3d Xp = forward_kinematics(arm, qp) * X_FT;
      const Eigen::Isometry3d Xm = forward_kinematics(arm, qm) * X_FT;
      const Eigen::Vector3d v = (Xp.translation() - Xm.translation()) / (2 * h);
      const Eigen::AngleAxisd aa(Eigen::Matrix3d(Xp.linear() * Xm.linear().transpose()));
      const Eigen::Vector3d w = aa.angle() * aa.axis() / (2 * h);
      EXPECT_LT((J.col(i).head<3>() - v).norm(), 1e-7) << "joint " << i;
      EXPECT_LT((J.col(i).tail<3>() - w).norm(), 1e-7) << "joint " << i;
    }
  }
}

// ---- inverse kinematics ----

TEST(Pa10Ik, RoundTripFromRandomConfigurations) {
  const ArmModel arm = pa10_default();
  const Eigen::Isometry3d X_FT = tool(0.15);
  std::mt19937_64 rng(2024);
  int ok = 0;
  for (int k = 0; k < 100; ++k) {
    const JointVector q0 = random_q(arm, rng);
    IkRequest req;
    req.X_FT = X_FT;
    req.X_WT = forward_kinematics(arm, q0) * X_FT;
    req.seed = static_cast<std::uint64_t>(k);
    const IkResult r = solve_ik(arm, req);
    EXPECT_TRUE(arm.within_limits(r.q)) << "case " << k << ": " << r.q.transpose();
    if (!r.ok) {
      ADD_FAILURE() << "case " << k << " (counts against the 97): " << r.reason;
      continue;
    }
    double dp, dr;
    tool_errors(arm, r.q, X_FT, req.X_WT, &dp, &dr);
    EXPECT_LE(dp, req.position_tolerance) << k;
    EXPECT_LE(dr, req.rotation_tolerance) << k;
    EXPECT_NEAR(dp, r.position_error_m, 1e-12);
    EXPECT_NEAR(dr, r.rotation_error_rad, 1e-9);
    EXPECT_TRUE(r.reason.empty());
    if (dp <= req.position_tolerance && dr <= req.rotation_tolerance) ++ok;
  }
  EXPECT_GE(ok, 97);
  RecordProperty("round_trip_successes", ok);
}

TEST(Pa10Ik, DeterministicForTheSameInput) {
  const ArmModel arm = pa10_default();
  std::mt19937_64 rng(5);
  for (int k = 0; k < 10; ++k) {
    IkRequest req;
    req.X_FT = tool(0.2);
    req.X_WT = forward_kinematics(arm, random_q(arm, rng)) * req.X_FT;
    req.seed = 42;
    const IkResult a = solve_ik(arm, req);
    const IkResult b = solve_ik(arm, req);
    EXPECT_EQ(a.ok, b.ok);
    EXPECT_TRUE(a.q == b.q) << a.q.transpose() << " vs " << b.q.transpose();
    EXPECT_EQ(a.seed_index, b.seed_index);
    EXPECT_EQ(a.iterations, b.iterations);
  }
}

TEST(Pa10Ik, PrefersTheGivenConfiguration) {
  const ArmModel arm = pa10_default();
  std::mt19937_64 rng(6);
  for (int k = 0; k < 10; ++k) {
    const JointVector q0 = random_q(arm, rng);
    IkRequest req;
    req.X_WT = forward_kinematics(arm, q0);
    req.preferred = q0;
    const IkResult r = solve_ik(arm, req);
    ASSERT_TRUE(r.ok) << r.reason;
    EXPECT_EQ(r.seed_index, 0);
    EXPECT_LT((r.q - q0).norm(), 1e-9);
    // Another solution of the same pose, preferred: the solver returns that one.
    IkRequest other = req;
    other.preferred.reset();
    const IkResult r2 = solve_ik(arm, other);
    ASSERT_TRUE(r2.ok) << r2.reason;
    other.preferred = r2.q;
    EXPECT_LT((solve_ik(arm, other).q - r2.q).norm(), 1e-9);
  }
}

TEST(Pa10Ik, WithoutPreferenceTheLargestLimitMarginOfTheSolutionsFound) {
  const ArmModel arm = pa10_default();
  IkRequest req;
  req.X_FT = tool(0.15);
  req.X_WT = forward_kinematics(arm, deg_q(10, 40, -20, 80, 30, 50, -60)) * req.X_FT;
  req.solutions_to_compare = 1;
  const IkResult first = solve_ik(arm, req);
  req.solutions_to_compare = 8;
  const IkResult best = solve_ik(arm, req);
  ASSERT_TRUE(first.ok && best.ok);
  EXPECT_EQ(best.solutions_found, 8);
  EXPECT_GE(best.limit_margin_rad, first.limit_margin_rad);
}

TEST(Pa10Ik, TargetBeyondReachIsRefusedAtOnce) {
  const ArmModel arm = pa10_default();
  IkRequest req;
  req.X_WT = Eigen::Isometry3d(Eigen::Translation3d(1.5, 0.5, 0.6));
  const IkResult r = solve_ik(arm, req);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.iterations, 0);
  EXPECT_TRUE(std::regex_search(
      r.reason, std::regex("target out of reach: wrist centre 1\\.[0-9]{3} m from the shoulder, "
                           "beyond the arm's reach of 0\\.950 m \\(tool point 1\\.[0-9]{3} m")))
      << r.reason;
  EXPECT_TRUE(arm.within_limits(r.q));
  // Just inside: the arm stretched out sideways, wrist centre 0.95 m from the shoulder.
  req.X_WT = forward_kinematics(arm, deg_q(30, 90, 0, 0, 0, 0, 0));
  EXPECT_TRUE(solve_ik(arm, req).ok);
}

TEST(Pa10Ik, TargetNeedingTheElbowBeyondItsLimitIsRefused) {
  // The shoulder-wrist distance fixes |q4| (WristCentreAndReachBound). This pose needs
  // |q4| = 150 deg, beyond the elbow's 137.
  ArmModel arm = pa10_default();
  IkRequest req;
  req.X_FT = tool(0.1);
  req.X_WT = forward_kinematics(arm, deg_q(20, 30, 40, 150, -30, 60, 10)) * req.X_FT;
  const IkResult r = solve_ik(arm, req);
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(std::regex_search(r.reason,
                                std::regex("^no solution within joint limits after 24 seeds "
                                           "\\([0-9]+ iterations\\); best residual ")))
      << r.reason;
  EXPECT_TRUE(arm.within_limits(r.q));
  EXPECT_EQ(r.seeds_tried, 24);
  // With the elbow allowed to 170 deg, the same pose is reached: the limit was the reason.
  arm.joints[3].lower = rad(-170);
  arm.joints[3].upper = rad(170);
  const IkResult wide = solve_ik(arm, req);
  ASSERT_TRUE(wide.ok) << wide.reason;
  EXPECT_NEAR(std::abs(wide.q[3]), rad(150), 1e-3);
}

TEST(Pa10Ik, BadInputThrowsWithItsMessage) {
  const ArmModel arm = pa10_default();
  const auto expect_throw = [&](const IkRequest& req, const std::string& pattern) {
    try {
      solve_ik(arm, req);
      ADD_FAILURE() << "no exception, expected: " << pattern;
    } catch (const std::invalid_argument& e) {
      EXPECT_TRUE(std::regex_search(e.what(), std::regex(pattern))) << e.what();
    }
  };
  const double nan = std::nan("");
  IkRequest req;
  req.X_WT.translation().x() = nan;
  expect_throw(req, "X_WT is not finite");
  req = IkRequest{};
  req.X_FT.linear()(0, 1) = nan;
  expect_throw(req, "X_FT is not finite");
  req = IkRequest{};
  req.X_WT.linear() *= 1.1;
  expect_throw(req, "X_WT rotation is not orthonormal with determinant 1");
  req = IkRequest{};
  req.X_WT.linear() = Eigen::Vector3d(1, 1, -1).asDiagonal();  // a reflection
  expect_throw(req, "X_WT rotation is not orthonormal with determinant 1 .*det = -1");
  req = IkRequest{};
  req.position_tolerance = 0;
  expect_throw(req, "position_tolerance must be > 0");
  req = IkRequest{};
  req.rotation_tolerance = -1e-3;
  expect_throw(req, "rotation_tolerance must be > 0");
  req = IkRequest{};
  req.rotation_tolerance = nan;
  expect_throw(req, "rotation_tolerance must be > 0 and finite");
  req = IkRequest{};
  req.num_seeds = 0;
  expect_throw(req, "num_seeds must be >= 1, got 0");
  req = IkRequest{};
  req.max_iterations = -3;
  expect_throw(req, "max_iterations must be >= 1, got -3");
  req = IkRequest{};
  req.solutions_to_compare = 0;
  expect_throw(req, "solutions_to_compare must be >= 1");
  req = IkRequest{};
  req.preferred = JointVector::Constant(nan);
  expect_throw(req, "preferred configuration is not finite");
  EXPECT_THROW(forward_kinematics(arm, JointVector::Constant(nan)), std::invalid_argument);

  ArmModel bad = arm;
  bad.joints[4].lower = bad.joints[4].upper;
  try {
    solve_ik(bad, IkRequest{});
    ADD_FAILURE() << "no exception";
  } catch (const ArmError& e) {
    EXPECT_STREQ(e.what(),
                 "arm model: joints[4].limit_deg: lower limit 255 deg is not below upper limit "
                 "255 deg");
  }
}

// ---- the arm against the table (floor) ----

TEST(Pa10Floor, ClearanceMatchesAHandComputation) {
  const ArmModel arm = pa10_default();
  const double inf = std::numeric_limits<double>::infinity();
  // Straight up: every checked capsule spans joint to joint (or is a ball at the midpoint),
  // the lowest is link 3 starting at J3 (z 0.595).
  ArmClearance c = arm_table_clearance(arm, JointVector::Zero(), 0.1);
  EXPECT_EQ(c.link, 3);
  EXPECT_NEAR(c.clearance_m, 0.595 - 0.1, 1e-12);
  // Links 1, 2 exempt, link 7 (zero length) has no capsule.
  EXPECT_EQ(c.per_link[0], inf);
  EXPECT_EQ(c.per_link[1], inf);
  EXPECT_EQ(c.per_link[6], inf);
  // Link 6 (J6 at 1.265, 80 mm, r 55 mm): an ODE capsule of cylinder length 1 mm at the
  // midpoint 1.305: bottom 1.305 - 0.0005 - 0.055.
  EXPECT_NEAR(c.per_link[5], 1.305 - 0.0005 - 0.055 - 0.1, 1e-12);

  // Shoulder at 45 deg, elbow at 90 deg: the upper arm along (0, -s, s), the forearm and the
  // wrist along (0, -s, -s), s = sqrt(1/2); J2 at z 0.315. A link's capsule bottom is its
  // midpoint's z minus half its cylinder along z minus its radius.
  const double s = std::sqrt(0.5);
  c = arm_table_clearance(arm, deg_q(0, 45, 0, 90, 0, 0, 0), 0.1);
  const double j4 = 0.315 + 0.45 * s;                                 // elbow height
  const double l3 = 0.315 + s * (0.28 + 0.085) - s * 0.015 - 0.07;    // L 0.17, r 0.07
  const double l4 = j4 - s * 0.125 - s * 0.06 - 0.065;                // L 0.25, r 0.065
  const double l5 = j4 - s * 0.375 - s * 0.065 - 0.06;                // L 0.25, r 0.06
  const double l6 = j4 - s * 0.54 - s * 0.0005 - 0.055;               // L 0.08, r 0.055
  EXPECT_NEAR(c.per_link[2], l3 - 0.1, 1e-12);
  EXPECT_NEAR(c.per_link[3], l4 - 0.1, 1e-12);
  EXPECT_NEAR(c.per_link[4], l5 - 0.1, 1e-12);
  EXPECT_NEAR(c.per_link[5], l6 - 0.1, 1e-12);
  EXPECT_EQ(c.link, 6);
  EXPECT_NEAR(c.clearance_m, l6 - 0.1, 1e-12);
  EXPECT_NEAR(c.clearance_m, 0.09601, 1e-5);  // the numbers worked out by hand
  // A floor above the wrist: negative, the same link.
  c = arm_table_clearance(arm, deg_q(0, 45, 0, 90, 0, 0, 0), 0.25);
  EXPECT_EQ(c.link, 6);
  EXPECT_NEAR(c.clearance_m, l6 - 0.25, 1e-12);
  // The radii are the model's: thinner links, more clearance.
  ArmModel thin = arm;
  thin.link_radius_m.fill(0.01);
  EXPECT_NEAR(arm_table_clearance(thin, deg_q(0, 45, 0, 90, 0, 0, 0), 0.1).per_link[5],
              j4 - s * 0.54 - s * 0.03 - 0.01 - 0.1, 1e-12);  // L - 2r = 60 mm now
  EXPECT_THROW(arm_table_clearance(arm, JointVector::Zero(), std::nan("")), std::invalid_argument);
  EXPECT_THROW(arm_table_clearance(arm, JointVector::Constant(std::nan("")), 0.1), std::invalid_argument);
}

// A side grasp 38 mm above the table with a horizontal approach (the tokkuri's best convex
// grasp before the floor check): the wrist link 6 lies along the approach at the grasp height,
// a 55 mm capsule: 17 mm into the table on every branch.
TEST(Pa10Floor, TargetReachableOnlyWithTheWristInTheTableIsRefused) {
  const ArmModel arm = pa10_default();
  const double table = arm.default_placement.table_top_z;
  IkRequest req;
  req.X_FT = tool(0.14);
  req.X_WT = grasp_pose(arm.default_placement.X_WO * Eigen::Vector3d(0, 0, 0.038),
                        Eigen::Vector3d::UnitX(), false);
  const IkResult free = solve_ik(arm, req);
  ASSERT_TRUE(free.ok) << free.reason;  // reachable when the table is ignored
  EXPECT_EQ(free.floor_refused, 0);
  EXPECT_EQ(free.floor_clearance_m, std::numeric_limits<double>::infinity());
  EXPECT_NEAR(arm_table_clearance(arm, free.q, table).clearance_m, -0.017, 1e-4);
  req.floor_z = table;
  const IkResult r = solve_ik(arm, req);
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(std::regex_search(
      r.reason, std::regex("^arm link 6 would be 1[67]\\.[0-9] mm into the table \\(floor z 0\\.100 m\\), the least "
                           "of the [0-9]+ IK solutions found in 24 seeds \\(all hit it\\)$")))
      << r.reason;
  EXPECT_GE(r.floor_refused, 1);
  EXPECT_EQ(r.floor_refused, r.solutions_found);
  EXPECT_EQ(r.seeds_tried, 24);  // it kept trying
  EXPECT_EQ(r.floor_link, 6);
  EXPECT_NEAR(r.floor_clearance_m, -0.017, 2e-4);  // 17 mm, less what the IK tolerances allow
  EXPECT_TRUE(arm.within_limits(r.q));
  double dp, dr;
  tool_errors(arm, r.q, req.X_FT, req.X_WT, &dp, &dr);  // q: the least-into converged solution
  EXPECT_LE(dp, req.position_tolerance);
  // 62 mm higher the wrist clears the table by 45 mm.
  req.X_WT.translation().z() += 0.062;
  const IkResult up = solve_ik(arm, req);
  ASSERT_TRUE(up.ok) << up.reason;
  EXPECT_GE(up.floor_clearance_m, 0.0);
  EXPECT_NEAR(up.floor_clearance_m, arm_table_clearance(arm, up.q, table).clearance_m, 1e-15);
  // A margin: with the floor 5 mm below the wrist capsule and a 10 mm margin, refused too.
  req.X_WT.translation().z() -= 0.062;
  req.floor_z = table - 0.022;
  req.floor_margin = 0.01;
  const IkResult m = solve_ik(arm, req);
  EXPECT_FALSE(m.ok);
  EXPECT_TRUE(std::regex_search(m.reason, std::regex("^arm link [3-7] would be only [0-9.]+ mm above the table, "
                                                     "less than the 10\\.0 mm margin \\(floor z 0\\.078 m\\), "
                                                     "the clearest of the [0-9]+ IK solutions found in 24 "
                                                     "seeds \\(all within the margin\\)$")))
      << m.reason;
  EXPECT_LT(m.floor_clearance_m, 0.01);
  EXPECT_GE(m.floor_clearance_m, 0.0);
}

// Two branches of the same tool pose: the upper arm horizontal (link 3 low, 245 mm above the
// base) and others with the elbow up. With a floor at 0.27 m and the low one preferred, the
// solver refuses it and returns a clear one.
TEST(Pa10Floor, OfTwoBranchesTheOneClearOfTheFloorIsReturned) {
  const ArmModel arm = pa10_default();
  const JointVector low = deg_q(0, 90, 0, -90, 0, 0, 0);
  ASSERT_NEAR(arm_table_clearance(arm, low, 0.27).clearance_m, 0.315 - 0.07 - 0.27, 1e-12);
  EXPECT_EQ(arm_table_clearance(arm, low, 0.27).link, 3);
  IkRequest req;
  req.X_FT = tool(0.14);
  req.X_WT = forward_kinematics(arm, low) * req.X_FT;
  req.preferred = low;
  const IkResult free = solve_ik(arm, req);
  ASSERT_TRUE(free.ok) << free.reason;
  EXPECT_EQ(free.seed_index, 0);
  EXPECT_LT((free.q - low).norm(), 1e-9);  // without a floor: the preferred branch
  req.floor_z = 0.27;
  const IkResult r = solve_ik(arm, req);
  ASSERT_TRUE(r.ok) << r.reason;
  EXPECT_GE(r.floor_refused, 1);  // the preferred seed's solution
  EXPECT_GT(r.seed_index, 0);
  EXPECT_GT((r.q - low).norm(), 0.5);
  EXPECT_GE(r.floor_clearance_m, 0.0);
  const ArmClearance c = arm_table_clearance(arm, r.q, 0.27);
  EXPECT_EQ(c.clearance_m, r.floor_clearance_m);
  EXPECT_EQ(c.link, r.floor_link);
  EXPECT_TRUE(arm.within_limits(r.q));
  double dp, dr;
  tool_errors(arm, r.q, req.X_FT, req.X_WT, &dp, &dr);
  EXPECT_LE(dp, req.position_tolerance);
  EXPECT_LE(dr, req.rotation_tolerance);
  EXPECT_TRUE(r.reason.empty());
  // Deterministic.
  const IkResult again = solve_ik(arm, req);
  EXPECT_TRUE(again.q == r.q);
  EXPECT_EQ(again.seed_index, r.seed_index);
  // Bad floor input.
  req.floor_z = std::nan("");
  EXPECT_THROW(solve_ik(arm, req), std::invalid_argument);
  req.floor_z = 0.27;
  req.floor_margin = -0.001;
  EXPECT_THROW(solve_ik(arm, req), std::invalid_argument);
}

// ---- the arm file ----

TEST(Pa10File, LoadsAndEqualsTheBuiltInModel) {
  const ArmModel f = load_arm(kArmFile);
  const ArmModel d = pa10_default();
  EXPECT_EQ(f.name, "PA10-7C");
  EXPECT_EQ(f.name, d.name);
  for (int i = 0; i < kArmJoints; ++i) {
    EXPECT_EQ(f.joints[i].name, d.joints[i].name);
    EXPECT_EQ(f.joints[i].axis, d.joints[i].axis) << i;
    EXPECT_LT((f.joints[i].offset - d.joints[i].offset).norm(), 1e-15) << i;
    EXPECT_NEAR(f.joints[i].lower, d.joints[i].lower, 1e-15) << i;
    EXPECT_NEAR(f.joints[i].upper, d.joints[i].upper, 1e-15) << i;
  }
  EXPECT_EQ(f.flange_offset, d.flange_offset);
  EXPECT_EQ(f.link_radius_m, d.link_radius_m);
  EXPECT_EQ(d.link_radius_m, kPa10LinkRadii);
  // The simulator's capsules (sim/config/physics.json arm.link_radius_m) are the same.
  {
    std::ifstream in(std::string(QG_SOURCE_DIR) + "/sim/config/physics.json");
    ASSERT_TRUE(in) << "sim/config/physics.json";
    const nlohmann::json phys = nlohmann::json::parse(in);
    ASSERT_EQ(phys["arm"]["link_radius_m"].size(), 7u);
    for (int i = 0; i < kArmJoints; ++i)
      EXPECT_EQ(phys["arm"]["link_radius_m"][i].get<double>(), f.link_radius_m[i]) << i;
  }
  EXPECT_NEAR(f.default_placement.table_top_z, d.default_placement.table_top_z, 1e-15);
  EXPECT_TRUE(f.default_placement.X_WO.isApprox(d.default_placement.X_WO, 1e-15));
  EXPECT_NEAR(d.joints[3].upper, rad(137), 1e-15);
  EXPECT_NEAR(d.joints[1].lower, rad(-94), 1e-15);
}

class Pa10BrokenFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("qg_reach_test_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
    std::ifstream in(kArmFile);
    doc_ = nlohmann::json::parse(in);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::string write(const std::string& name, const std::string& text) {
    const std::string p = (dir_ / name).string();
    std::ofstream(p) << text;
    return p;
  }

  // load_arm must throw ArmError whose message starts with the quoted path and matches.
  void expect_error(const std::string& path, const std::string& pattern) {
    try {
      load_arm(path);
      ADD_FAILURE() << "no exception, expected: " << pattern;
    } catch (const ArmError& e) {
      const std::string msg = e.what();
      EXPECT_EQ(msg.rfind("\"" + path + "\": ", 0), 0u) << msg;
      EXPECT_TRUE(std::regex_search(msg, std::regex(pattern))) << msg;
    }
  }

  std::filesystem::path dir_;
  nlohmann::json doc_;
};

TEST_F(Pa10BrokenFile, MissingJoint) {
  doc_["joints"].erase(5);
  expect_error(write("six.json", doc_.dump()), "joints: expected 7 joints, got 6$");
}

TEST_F(Pa10BrokenFile, LowerAboveUpper) {
  doc_["joints"][2]["limit_deg"] = {10, -10};
  expect_error(write("lim.json", doc_.dump()),
               "joints\\[2\\]\\.limit_deg: lower limit 10 deg is not below upper limit -10 deg");
}

TEST_F(Pa10BrokenFile, NanAndInfinity) {
  doc_["joints"][1]["offset_m"][2] = std::nan("");  // JSON has no NaN: nlohmann writes null
  expect_error(write("nan.json", doc_.dump()),
               "joints\\[1\\]\\.offset_m\\[2\\]: expected a number, got null");
  std::string text = nlohmann::json::parse(std::ifstream(kArmFile)).dump();
  const std::string key = "\"table_top_z_m\":0.1";
  ASSERT_NE(text.find(key), std::string::npos);
  text.replace(text.find(key), key.size(), "\"table_top_z_m\":1e999");
  expect_error(write("inf.json", text), "file: not valid JSON: .*number overflow parsing '1e999'");
}

TEST_F(Pa10BrokenFile, MissingFieldsAndBadValues) {
  nlohmann::json d = doc_;
  d["joints"][3].erase("axis");
  expect_error(write("noaxis.json", d.dump()), "joints\\[3\\]\\.axis: missing");
  d = doc_;
  d["joints"][0]["axis"] = {0, 0, 2};
  expect_error(write("axis.json", d.dump()), "joints\\[0\\]\\.axis: not a unit vector \\(norm 2\\)");
  d = doc_;
  d["joints"][6]["type"] = "prismatic";
  expect_error(write("type.json", d.dump()), "joints\\[6\\]\\.type: expected \"revolute\"");
  d = doc_;
  d["joints"][4]["offset_m"] = {0, 0};
  expect_error(write("off.json", d.dump()), "joints\\[4\\]\\.offset_m: expected an array of 3");
  d = doc_;
  d["joints"][4]["limit_deg"][1] = "255";
  expect_error(write("str.json", d.dump()),
               "joints\\[4\\]\\.limit_deg\\[1\\]: expected a number, got string");
  d = doc_;
  d.erase("flange");
  expect_error(write("flange.json", d.dump()), ": flange: missing");
  d = doc_;
  d.erase("link_radius_m");  // required: no silent PA10 default for a hand-made model
  expect_error(write("norad.json", d.dump()), ": link_radius_m: missing$");
  d = doc_;
  d["link_radius_m"].erase(6);
  expect_error(write("rad6.json", d.dump()), "link_radius_m: expected an array of 7 numbers");
  d = doc_;
  d["link_radius_m"][3] = -0.01;
  expect_error(write("radneg.json", d.dump()), "link_radius_m\\[3\\]: must be >= 0, got -0\\.01$");
  d = doc_;
  d["link_radius_m"][2] = "0.07";
  expect_error(write("radstr.json", d.dump()), "link_radius_m\\[2\\]: expected a number, got string");
  d = doc_;
  d["default_placement"]["object_position_m"][2] = 0.5;
  expect_error(write("float.json", d.dump()),
               "default_placement\\.object_position_m\\[2\\]: must equal table_top_z_m");
}

TEST_F(Pa10BrokenFile, MissingOrNotJson) {
  expect_error((dir_ / "nonexistent.json").string(), "file: cannot be opened");
  expect_error(write("garbage.json", "{\"name\": \"PA10\", joints: ["), "file: not valid JSON");
  expect_error(write("array.json", "[1, 2]"), "expected a JSON object at the top level");
}

// ---- grasps at the default placement ----

TEST(Pa10Placement, SideGraspOfABottleFromTheArmSideIsReachable) {
  const ArmModel arm = load_arm(kArmFile);
  const Eigen::Isometry3d& X_WO = arm.default_placement.X_WO;
  IkRequest req;
  req.X_FT = tool(0.15);
  // A bottle standing at the placement; grasp point on its axis 0.1 m above the table, the
  // gripper between arm and bottle approaching horizontally along +x of W (away from the arm).
  const Eigen::Vector3d p = X_WO * Eigen::Vector3d(0, 0, 0.1);
  EXPECT_NEAR(p.z() - arm.default_placement.table_top_z, 0.1, 1e-15);
  req.X_WT = grasp_pose(p, Eigen::Vector3d::UnitX(), false);
  const IkResult r = solve_ik(arm, req);
  ASSERT_TRUE(r.ok) << r.reason;
  double dp, dr;
  tool_errors(arm, r.q, req.X_FT, req.X_WT, &dp, &dr);
  EXPECT_LE(dp, 1e-4);
  EXPECT_LE(dr, 1e-3);
  EXPECT_GT(r.limit_margin_rad, rad(10));
  // The same approach 2 m away from the arm is refused, with the reason.
  req.X_WT.translation() = Eigen::Vector3d(2.0, 0, p.z());
  const IkResult far = solve_ik(arm, req);
  EXPECT_FALSE(far.ok);
  EXPECT_NE(far.reason.find("target out of reach"), std::string::npos) << far.reason;
}

// The justification of the default placement (models/README.md): every side grasp of an
// object 5-25 cm tall (grasp heights 20-100 % of its height; approach from the front, 45 and
// 90 deg left and right; both finger rolls) and every top-down grasp is reachable with a tool
// 0.15 or 0.20 m long, with the returned solutions well inside the limits.
TEST(Pa10Placement, DefaultPlacementReachesSideAndTopGraspsOfSmallObjects) {
  const ArmModel arm = pa10_default();
  const Eigen::Isometry3d& X_WO = arm.default_placement.X_WO;
  for (double tool_length : {0.15, 0.20}) {
    int n = 0, ok = 0;
    double min_margin = HUGE_VAL, min_elbow = HUGE_VAL;
    for (double H : {0.05, 0.10, 0.15, 0.20, 0.25}) {
      for (double f : {0.2, 0.5, 0.8, 1.0}) {
        const Eigen::Vector3d p = X_WO * Eigen::Vector3d(0, 0, f * H);
        std::vector<Eigen::Vector3d> approaches;
        if (f == 1.0) {
          approaches.push_back(-Eigen::Vector3d::UnitZ());
        } else {
          for (double az : {0.0, 45.0, -45.0, 90.0, -90.0}) {
            approaches.emplace_back(std::cos(rad(az)), std::sin(rad(az)), 0);
          }
        }
        for (const auto& a : approaches) {
          for (bool flip : {false, true}) {
            IkRequest req;
            req.X_FT = tool(tool_length);
            req.X_WT = grasp_pose(p, X_WO.linear() * a, flip);
            const IkResult r = solve_ik(arm, req);
            ++n;
            if (!r.ok) {
              ADD_FAILURE() << "tool " << tool_length << " H " << H << " f " << f << " a "
                            << a.transpose() << ": " << r.reason;
              continue;
            }
            ++ok;
            min_margin = std::min(min_margin, r.limit_margin_rad);
            const double elbow_z = joint_frames(arm, r.q)[3].translation().z();
            min_elbow = std::min(min_elbow, elbow_z - arm.default_placement.table_top_z);
          }
        }
      }
    }
    EXPECT_EQ(ok, n) << "tool " << tool_length;
    EXPECT_GT(min_margin, rad(10)) << "tool " << tool_length;
    EXPECT_GT(min_elbow, 0.2) << "tool " << tool_length;
  }
}

}  // namespace
}  // namespace quadgrasp
