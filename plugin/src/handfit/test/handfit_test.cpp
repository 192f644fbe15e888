// Hand fit (stage 8): an off-centre, tilted grasp on a sphere and on a cylinder is pulled back
// to seat both pads at the same depth with centred contacts; a clearance constraint that forbids
// the optimum is respected and reported, and asked once per pose and opening; a pose that misses
// keeps its reason; bad input throws.
#include "handfit/handfit.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

namespace quadgrasp {
namespace {

Quadric sphere_quadric(double r) {
  Quadric q;
  q.A = Eigen::Matrix3d::Identity() / (r * r);
  q.c = -1.0;
  return q;
}

Quadric cylinder_x(double r) {  // axis along x
  Quadric q;
  q.A = Eigen::Vector3d(0, 1, 1).asDiagonal();
  q.A /= r * r;
  q.c = -1.0;
  return q;
}

HandFitObject object_of(const Quadric& q, const PadSpec& pad) {
  HandFitObject o;
  ContactOptions co;
  co.grid = 8;
  o.press = [q, pad, co](const PadFrame& f) { return contact_from_quadric(q, f, pad, co); };
  o.normal = [q](const Eigen::Vector3d& p) {
    Eigen::Vector3d g = q.gradient(p);
    return Eigen::Vector3d(g.normalized());
  };
  return o;
}

Eigen::Isometry3d pose(const Eigen::Vector3d& t, double angle, const Eigen::Vector3d& axis) {
  // Approach along -x of O... G's z = +x in O, y = +y: a side grasp.
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  Eigen::Matrix3d R;
  R.col(2) = Eigen::Vector3d::UnitX();
  R.col(1) = Eigen::Vector3d::UnitY();
  R.col(0) = R.col(1).cross(R.col(2));
  X.linear() = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix() * R;
  X.translation() = t;
  return X;
}

TEST(PadFrame, PadsFaceEachOtherRightHanded) {
  const Eigen::Isometry3d X = pose(Eigen::Vector3d(0.1, 0, 0), 0.3, Eigen::Vector3d(1, 2, 3));
  for (int i = 0; i < 2; ++i) {
    const PadFrame f = pad_frame(X, 0.05, i);
    EXPECT_LT((f.u.cross(f.v) - f.n).norm(), 1e-12);
    EXPECT_LT((f.v - X.linear().col(2)).norm(), 1e-12);
    EXPECT_NEAR((f.origin - X.translation()).norm(), 0.025, 1e-12);
    // The normal points from the pad towards the grasp point.
    EXPECT_GT(f.n.dot(X.translation() - f.origin), 0);
  }
}

TEST(HandFit, SphereOffsetAndTiltAreFittedAway) {
  const double r = 0.03;
  const PadSpec pad{0.02, 0.03};
  const HandFitObject obj = object_of(sphere_quadric(r), pad);
  const Eigen::Isometry3d X0 = pose(Eigen::Vector3d(0.0, 0.003, -0.004), 0.15, Eigen::Vector3d(1, 0, 1));
  const HandFitResult res = fit_hand(X0, 2 * r + 0.02, pad, obj);
  EXPECT_TRUE(res.converged) << res.reason;
  EXPECT_GT(res.initial_residual, 3e-3);
  EXPECT_LT(res.residual, 5e-4);
  EXPECT_NEAR(res.gap0, res.gap1, 2e-4);
  EXPECT_NEAR(res.contact_width, 2 * r, 1e-3);
  // The closing axis passes through the centre: the grasp point's offset from it is along the
  // approach axis only (which the objective leaves free for a sphere).
  const Eigen::Vector3d p = res.X_OG.translation();
  const Eigen::Vector3d z = res.X_OG.linear().col(2);
  EXPECT_LT((p - p.dot(z) * z).norm(), 1e-3);
  EXPECT_GT(res.iterations, 1);
  EXPECT_EQ(res.reason, "");
}

TEST(HandFit, CylinderIsCentredBetweenThePads) {
  const double r = 0.025;
  const PadSpec pad{0.02, 0.03};
  const HandFitObject obj = object_of(cylinder_x(r), pad);
  // Axis along x; grasp with closing along y, approach along z: G z = +z, y = +y.
  Eigen::Isometry3d X0 = Eigen::Isometry3d::Identity();
  X0.translation() = Eigen::Vector3d(0.0, 0.004, 0.0);
  const HandFitResult res = fit_hand(X0, 2 * r + 0.01, pad, obj);
  EXPECT_TRUE(res.converged) << res.reason;
  EXPECT_NEAR(res.X_OG.translation().y(), 0.0, 3e-4);
  EXPECT_NEAR(res.contact_width, 2 * r, 5e-4);
}

TEST(HandFit, ClearanceConstraintIsRespected) {
  const double r = 0.03;
  const PadSpec pad{0.02, 0.03};
  HandFitObject obj = object_of(sphere_quadric(r), pad);
  // "Something" above: the grasp point may not rise above z = -0.004 in O.
  obj.clearance = [](const Eigen::Isometry3d& X, double) { return -0.004 - X.translation().z(); };
  const Eigen::Isometry3d X0 = pose(Eigen::Vector3d(0.0, 0.0, -0.006), 0.0, Eigen::Vector3d::UnitX());
  const HandFitResult res = fit_hand(X0, 2 * r + 0.02, pad, obj);
  EXPECT_LE(res.X_OG.translation().z(), -0.004 + 1e-4);
  EXPECT_GE(res.clearance, -1e-4);
  // The constrained optimum: the pads still seat at the same depth, off their centres.
  EXPECT_TRUE(res.converged) << res.reason;
  EXPECT_LT(res.depth_mismatch, 2e-4);
  // Without the constraint the same start goes to the unconstrained optimum at z = 0.
  obj.clearance = nullptr;
  const HandFitResult free = fit_hand(X0, 2 * r + 0.02, pad, obj);
  EXPECT_NEAR(free.X_OG.translation().z(), 0.0, 1e-3);
}

// The fit asks the clearance once per pose and opening: when the final centring step is kept,
// the result's clearance is that step's check, not a second query at the same pose.
TEST(HandFit, ClearanceIsAskedOncePerPoseAndOpening) {
  const double r = 0.03;
  const PadSpec pad{0.02, 0.03};
  HandFitObject obj = object_of(sphere_quadric(r), pad);
  std::vector<std::pair<Eigen::Matrix4d, double>> asked;
  const auto clearance = [](const Eigen::Isometry3d& X, double opening) {
    return 0.02 - 0.1 * std::abs(X.translation().z()) - 0.01 * opening;
  };
  obj.clearance = [&](const Eigen::Isometry3d& X, double opening) {
    asked.emplace_back(X.matrix(), opening);
    return clearance(X, opening);
  };
  const Eigen::Isometry3d X0 = pose(Eigen::Vector3d(0.0, 0.003, -0.004), 0.15, Eigen::Vector3d(1, 0, 1));
  HandFitOptions opt;
  const HandFitResult res = fit_hand(X0, 2 * r + 0.02, pad, obj, opt);
  EXPECT_TRUE(res.converged) << res.reason;
  ASSERT_GE(asked.size(), 2u);
  for (std::size_t i = 0; i < asked.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      EXPECT_FALSE(asked[i].first == asked[j].first && asked[i].second == asked[j].second) << i << " repeats " << j;
  // The result's clearance is the callback's at the fitted pose and the contact width.
  EXPECT_EQ(res.clearance, clearance(res.X_OG, std::clamp(res.contact_width, opt.stroke_min, opt.stroke_max)));
  EXPECT_EQ(asked.back().first, res.X_OG.matrix());
}

TEST(HandFit, MissKeepsItsReason) {
  const PadSpec pad{0.02, 0.03};
  const HandFitObject obj = object_of(sphere_quadric(0.01), pad);
  const Eigen::Isometry3d X0 = pose(Eigen::Vector3d(0.0, 0.0, 0.08), 0.0, Eigen::Vector3d::UnitX());
  const HandFitResult res = fit_hand(X0, 0.05, pad, obj);
  EXPECT_FALSE(res.converged);
  EXPECT_NE(res.reason.find("no contact"), std::string::npos) << res.reason;
}

TEST(HandFit, BadInputThrows) {
  const PadSpec pad{0.02, 0.03};
  const HandFitObject obj = object_of(sphere_quadric(0.03), pad);
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation().x() = NAN;
  EXPECT_THROW(fit_hand(X, 0.08, pad, obj), std::invalid_argument);
  try {
    fit_hand(Eigen::Isometry3d::Identity(), -1, pad, obj);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("probe opening must be > 0"), std::string::npos);
  }
  EXPECT_THROW(fit_hand(Eigen::Isometry3d::Identity(), 0.08, PadSpec{0, 0.03}, obj), std::invalid_argument);
  EXPECT_THROW(fit_hand(Eigen::Isometry3d::Identity(), 0.08, pad, HandFitObject{}), std::invalid_argument);
}

}  // namespace
}  // namespace quadgrasp
