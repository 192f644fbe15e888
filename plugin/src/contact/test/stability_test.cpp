// The soft-finger stability index: analytic anchors (torsion about the grasp axis), no force
// closure for hard or single contacts, invariance under rigid motions, the minimum property
// (Q <= h(u) for every direction, = h at the reported one), monotonicity in mu, input errors.
// The independent 6-D convex-hull check is test_stability_hull.py.
#include "contact/stability.hpp"
#include "testing/shapes.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

namespace quadgrasp {
namespace {

using Eigen::Vector3d;
using Vec6 = Eigen::Matrix<double, 6, 1>;

std::vector<SoftContact> antipodal(double r, double e_n) {
  return {{Vector3d(r, 0, 0), -Vector3d::UnitX(), e_n}, {Vector3d(-r, 0, 0), Vector3d::UnitX(), e_n}};
}

TEST(Stability, AntipodalSoftContactsAreLimitedByTorsionAboutTheAxis) {
  // Contacts at +-r on x through the centre of mass. In the directions u = (sin phi rho-force
  // along x, -cos phi torque about x) only the torsional friction resists:
  // h = max(0, -s rho + mu c e) + max(0, s rho + mu c e) = 2 mu e cos(phi) while s rho <= mu c e,
  // so pure torsion (h = mu sum e_n) is a saddle and the minimum is at tan(phi) = mu e / rho:
  // Q = 2 mu e / sqrt(1 + (mu e / rho)^2). For small e every other direction is stronger.
  const double mu = 0.5, rho = 0.1;
  for (double e_n : {0.001, 0.004, 0.008}) {
    const auto r = stability_index(antipodal(0.05, e_n), Vector3d::Zero(), rho, mu);
    const double t = mu * e_n / rho;
    EXPECT_TRUE(r.force_closure);
    EXPECT_NEAR(r.q, 2 * mu * e_n / std::sqrt(1 + t * t), 1e-10 * r.q) << e_n;
    EXPECT_LT(r.q, mu * 2 * e_n);
    EXPECT_NEAR(r.mu_sum_e_n, mu * 2 * e_n, 1e-15);
    EXPECT_NEAR(std::abs(r.direction(3)), 1 / std::sqrt(1 + t * t), 1e-6) << e_n;
    EXPECT_NEAR(std::abs(r.direction(0)), t / std::sqrt(1 + t * t), 1e-6) << e_n;
  }
}

TEST(Stability, HardOrSingleContactsHaveNoForceClosure) {
  const auto hard = stability_index(antipodal(0.05, 0.0), Vector3d::Zero(), 0.1, 0.5);
  EXPECT_FALSE(hard.force_closure);
  EXPECT_EQ(hard.q, 0.0);
  const auto one = stability_index({{Vector3d(0.05, 0, 0), -Vector3d::UnitX(), 0.01}},
                                   Vector3d::Zero(), 0.1, 0.5);
  EXPECT_FALSE(one.force_closure);
  const auto frictionless = stability_index(antipodal(0.05, 0.01), Vector3d::Zero(), 0.1, 0.0);
  EXPECT_FALSE(frictionless.force_closure);
  // Both pads pushing the same way.
  const auto same = stability_index({{Vector3d(0.05, 0, 0), -Vector3d::UnitX(), 0.01},
                                     {Vector3d(0.05, 0.02, 0), -Vector3d::UnitX(), 0.01}},
                                    Vector3d::Zero(), 0.1, 0.5);
  EXPECT_FALSE(same.force_closure);
  EXPECT_EQ(stability_index({}, Vector3d::Zero(), 0.1, 0.5).q, 0.0);
}

std::vector<SoftContact> random_contacts(std::mt19937_64& rng, int n) {
  std::vector<SoftContact> cs;
  for (int i = 0; i < n; ++i) {
    const Vector3d p(testing::uniform(rng, -0.05, 0.05), testing::uniform(rng, -0.05, 0.05),
                     testing::uniform(rng, -0.05, 0.05));
    Vector3d nrm = -p.normalized() +
                   0.4 * Vector3d(testing::uniform(rng, -1, 1), testing::uniform(rng, -1, 1),
                                  testing::uniform(rng, -1, 1));
    cs.push_back({p, nrm.normalized(), testing::uniform(rng, 0.0, 0.01)});
  }
  return cs;
}

TEST(Stability, InvariantUnderRigidMotionAndAMinimumOfTheSupport) {
  std::mt19937_64 rng(11);
  int closures = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const auto cs = random_contacts(rng, 2 + trial % 3);
    const Vector3d com(0.003, -0.002, 0.001);
    const auto r = stability_index(cs, com, 0.08, 0.6);
    closures += r.force_closure;
    const Eigen::Isometry3d X = testing::random_pose(rng, 0.5);
    std::vector<SoftContact> moved = cs;
    for (auto& c : moved) {
      c.point = X * c.point;
      c.normal = X.linear() * c.normal;
    }
    const auto rm = stability_index(moved, X * com, 0.08, 0.6);
    EXPECT_EQ(r.force_closure, rm.force_closure) << trial;
    EXPECT_NEAR(r.q, rm.q, 1e-7 * 0.08) << trial;
    if (!r.force_closure) continue;
    EXPECT_NEAR(wrench_space_support(cs, com, 0.08, 0.6, r.direction), r.q, 1e-12) << trial;
    for (int k = 0; k < 2000; ++k) {
      Vec6 u;
      for (int i = 0; i < 6; ++i) u(i) = testing::uniform(rng, -1, 1);
      u.normalize();
      ASSERT_GE(wrench_space_support(cs, com, 0.08, 0.6, u), r.q * (1 - 1e-9)) << trial;
    }
  }
  EXPECT_GT(closures, 5);  // the set is not all trivial
}

TEST(Stability, MoreFrictionNeverLowersQ) {
  std::mt19937_64 rng(5);
  for (int trial = 0; trial < 10; ++trial) {
    const auto cs = random_contacts(rng, 3);
    double prev = 0;
    for (double mu : {0.2, 0.4, 0.8, 1.2}) {
      const double q = stability_index(cs, Vector3d::Zero(), 0.1, mu).q;
      EXPECT_GE(q, prev * (1 - 1e-9)) << trial << " " << mu;
      prev = q;
    }
  }
}

TEST(Stability, BadInputThrowsWithTheFieldAndValue) {
  auto message = [](const std::function<void()>& f) {
    try {
      f();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  const auto cs = antipodal(0.05, 0.01);
  EXPECT_EQ(message([&] { stability_index(cs, Vector3d::Zero(), 0.1, -0.5); }),
            "stability_index: mu (friction) must be >= 0 and finite, got -0.5");
  EXPECT_EQ(message([&] { stability_index(cs, Vector3d::Zero(), 0.1, NAN); }),
            "stability_index: mu (friction) must be >= 0 and finite, got nan");
  EXPECT_EQ(message([&] { stability_index(cs, Vector3d::Zero(), 0.0, 0.5); }),
            "stability_index: rho must be > 0 and finite, got 0");
  EXPECT_EQ(message([&] { stability_index(cs, Vector3d(NAN, 0, 0), 0.1, 0.5); }),
            "stability_index: com must be finite, got (nan, 0, 0)");
  auto bad = cs;
  bad[1].e_n = -0.01;
  EXPECT_EQ(message([&] { stability_index(bad, Vector3d::Zero(), 0.1, 0.5); }),
            "stability_index: contacts[1].e_n must be >= 0 and finite, got -0.01");
  bad = cs;
  bad[0].normal = Vector3d(0, 0.5, 0);
  EXPECT_EQ(message([&] { stability_index(bad, Vector3d::Zero(), 0.1, 0.5); }),
            "stability_index: contacts[0].normal must be a unit vector, got (0, 0.5, 0) (norm 0.5)");
}

}  // namespace
}  // namespace quadgrasp
