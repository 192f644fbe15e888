// Canonical form (eq. 2) and Table I classification, with the "= 0" tolerance relative to the
// cluster's extent: right on every primitive over many random poses, sizes and seeds, for
// point samples and for triangulated patches; the non-graspable types are recognised; and the
// answer does not change with the unit of length.
#include "quadric/classify.hpp"
#include "quadric/fit.hpp"
#include "testing/shapes.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

namespace quadgrasp {
namespace {

using Eigen::Vector3d;
using testing::random_pose;
using testing::uniform;
using Param = std::function<Vector3d(double, double)>;

FitResult fit_points(const Param& f, double u0, double u1, double v0, double v1,
                     const Eigen::Isometry3d& X, double scale, int n, std::mt19937_64& rng) {
  Moments m;
  for (int i = 0; i < n; ++i) {
    const Moments p = Moments::point(X * (scale * f(uniform(rng, u0, u1), uniform(rng, v0, v1))));
    m = i == 0 ? p : merge(m, p);
  }
  return fit_taubin(m);
}

FitResult fit_patch(const Param& f, double u0, double u1, double v0, double v1,
                    const Eigen::Isometry3d& X, double scale, int n) {
  testing::Soup s = testing::parametric([&](double u, double v) { return Vector3d(scale * f(u, v)); },
                                        u0, u1, n, v0, v1, n, false);
  s.transform(X);
  Moments m;
  bool first = true;
  for (const auto& t : s.triangles) {
    const Moments tm = Moments::triangle(s.vertices[t[0]], s.vertices[t[1]], s.vertices[t[2]]);
    if (!(tm.area() > 0)) continue;
    m = first ? tm : merge(m, tm);
    first = false;
  }
  return fit_taubin(m);
}

struct Case {
  QuadricType want;
  Param f;
  double u0, u1, v0, v1;
};

// Random primitive with random radii; patches cover part of the surface (as clusters do).
Case random_case(int kind, std::mt19937_64& rng) {
  const double a = uniform(rng, 0.015, 0.06), b = uniform(rng, 0.015, 0.06),
               c = uniform(rng, 0.015, 0.06);
  const double v_span = uniform(rng, 0.6, 1.0) * 2 * M_PI, v0 = uniform(rng, 0, 2 * M_PI);
  switch (kind) {
    case 0:
      return {QuadricType::kEllipsoid,
              [=](double u, double v) {
                return Vector3d(a * std::sin(u) * std::cos(v), b * std::sin(u) * std::sin(v),
                                c * std::cos(u));
              },
              uniform(rng, 0.1, 0.6), uniform(rng, 2.5, 3.0), v0, v0 + v_span};
    case 1: {
      const double half = uniform(rng, 0.5, 2.0) * std::max(a, b);
      return {QuadricType::kEllipticCylinder,
              [=](double u, double v) { return Vector3d(a * std::cos(v), b * std::sin(v), u); },
              -half, half, v0, v0 + v_span};
    }
    default: {
      // A pronounced waist: the radius grows by 25-100 % over the patch.
      const double t1 = uniform(rng, 0.7, 1.3);
      return {QuadricType::kOneSheetHyperboloid,
              [=](double u, double v) {
                return Vector3d(a * std::cosh(u) * std::cos(v), b * std::cosh(u) * std::sin(v),
                                c * std::sinh(u));
              },
              -t1, t1, v0, v0 + v_span};
    }
  }
}

TEST(ClassifyTest, PrimitivesOverManyPosesAndSeeds) {
  int wrong = 0, total = 0;
  for (std::uint64_t seed = 0; seed < 100; ++seed) {
    std::mt19937_64 rng(seed);
    for (int kind = 0; kind < 3; ++kind) {
      const Case c = random_case(kind, rng);
      const Eigen::Isometry3d X = random_pose(rng);
      for (bool tri : {false, true}) {
        const FitResult fit = tri ? fit_patch(c.f, c.u0, c.u1, c.v0, c.v1, X, 1.0, 24)
                                  : fit_points(c.f, c.u0, c.u1, c.v0, c.v1, X, 1.0, 300, rng);
        ASSERT_TRUE(fit.ok);
        const QuadricType got = canonical_form(fit).type;
        ++total;
        if (got != c.want) {
          ++wrong;
          ADD_FAILURE() << "seed " << seed << (tri ? " triangles" : " points") << ": want "
                        << to_string(c.want) << ", got " << to_string(got);
        }
      }
    }
  }
  EXPECT_EQ(wrong, 0) << "of " << total;
}

TEST(ClassifyTest, OtherTypes) {
  std::mt19937_64 rng(99);
  struct Other {
    QuadricType want;
    Param f;
    double u0, u1, v0, v1;
  };
  const std::vector<Other> others = {
      {QuadricType::kPlane, [](double u, double v) { return Vector3d(u, v, 0); }, -0.05, 0.05,
       -0.05, 0.05},
      {QuadricType::kTwoSheetHyperboloid,  // one sheet of z^2/c^2 - x^2/a^2 - y^2/b^2 = 1
       [](double u, double v) {
         return Vector3d(0.03 * std::sinh(u) * std::cos(v), 0.04 * std::sinh(u) * std::sin(v),
                         0.02 * std::cosh(u));
       },
       0.2, 1.2, 0, 2 * M_PI},
      {QuadricType::kCone,
       [](double u, double v) { return Vector3d(u * std::cos(v), 0.8 * u * std::sin(v), 1.5 * u); },
       0.01, 0.05, 0, 2 * M_PI},
      {QuadricType::kParaboloid,  // z = (x^2 + 2 y^2) / 0.1
       [](double u, double v) { return Vector3d(u, v, (u * u + 2 * v * v) / 0.1); }, -0.05, 0.05,
       -0.05, 0.05},
      {QuadricType::kParaboloid,  // saddle z = (x^2 - y^2) / 0.1
       [](double u, double v) { return Vector3d(u, v, (u * u - v * v) / 0.1); }, -0.05, 0.05,
       -0.05, 0.05},
      {QuadricType::kHyperbolicCylinder,  // x^2/a^2 - y^2/b^2 = 1, one branch
       [](double u, double v) { return Vector3d(0.03 * std::cosh(u), 0.02 * std::sinh(u), v); },
       -1.0, 1.0, -0.04, 0.04},
  };
  for (std::size_t i = 0; i < others.size(); ++i) {
    for (int trial = 0; trial < 10; ++trial) {
      const auto& o = others[i];
      const Eigen::Isometry3d X = random_pose(rng);
      const FitResult fit = fit_patch(o.f, o.u0, o.u1, o.v0, o.v1, X, 1.0, 24);
      ASSERT_TRUE(fit.ok);
      EXPECT_EQ(canonical_form(fit).type, o.want)
          << "case " << i << " trial " << trial << ": got " << to_string(canonical_form(fit).type);
      EXPECT_FALSE(is_graspable_type(o.want));
    }
  }
}

TEST(ClassifyTest, UnitOfLengthDoesNotMatter) {
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    for (int kind = 0; kind < 3; ++kind) {
      std::mt19937_64 rng(seed);
      const Case c = random_case(kind, rng);
      Eigen::Isometry3d X = random_pose(rng);
      const CanonicalForm ref = canonical_form(fit_patch(c.f, c.u0, c.u1, c.v0, c.v1, X, 1.0, 16));
      for (double scale : {1e-3, 1e3}) {
        Eigen::Isometry3d Xs = X;
        Xs.translation() *= scale;
        const CanonicalForm cf =
            canonical_form(fit_patch(c.f, c.u0, c.u1, c.v0, c.v1, Xs, scale, 16));
        EXPECT_EQ(cf.type, ref.type) << "seed " << seed << " scale " << scale;
        for (int i = 0; i < 3; ++i)
          if (ref.q(i) != 0) {
            EXPECT_NEAR(cf.q(i) * scale * scale / ref.q(i), 1.0, 1e-6);
          }
      }
    }
  }
}

// "= 0" is relative to the cluster: a barrel whose generatrix has a radius of curvature of
// hundreds of cluster extents is a cylinder, one that curves visibly over the cluster is an
// ellipsoid; the same for a waisted tube (hyperboloid) of the same height.
TEST(ClassifyTest, ZeroToleranceIsRelativeToTheExtent) {
  std::mt19937_64 rng(1);
  auto barrel = [](double c) {
    return [c](double u, double v) {
      const double r = 0.03 * std::sqrt(std::max(0.0, 1 - u * u / (c * c)));
      return Vector3d(r * std::cos(v), r * std::sin(v), u);
    };
  };
  // z = c sinh(t): over |z| <= 0.03 the radius of curvature of the generatrix at the waist is
  // c^2 / 0.02 (2.25 cluster extents for c = 0.03, 600 for c = 0.5).
  auto waist = [](double c) {
    return [c](double z, double v) {
      const double r = 0.02 * std::sqrt(1 + z * z / (c * c));
      return Vector3d(r * std::cos(v), r * std::sin(v), z);
    };
  };
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::Isometry3d X = random_pose(rng);
    EXPECT_EQ(canonical_form(fit_patch(barrel(20.0), -0.03, 0.03, 0, 2 * M_PI, X, 1, 32)).type,
              QuadricType::kEllipticCylinder);
    EXPECT_EQ(canonical_form(fit_patch(barrel(0.06), -0.03, 0.03, 0, 2 * M_PI, X, 1, 32)).type,
              QuadricType::kEllipsoid);
    EXPECT_EQ(canonical_form(fit_patch(waist(0.03), -0.03, 0.03, 0, 2 * M_PI, X, 1, 32)).type,
              QuadricType::kOneSheetHyperboloid);
    EXPECT_EQ(canonical_form(fit_patch(waist(0.5), -0.03, 0.03, 0, 2 * M_PI, X, 1, 32)).type,
              QuadricType::kEllipticCylinder);
  }
}

TEST(ClassifyTest, AxisOrderAndHandedness) {
  // Ellipsoid radii 0.01, 0.02, 0.03 along world z, x, y.
  Quadric q;
  q.A.diagonal() << 1 / (0.02 * 0.02), 1 / (0.03 * 0.03), 1 / (0.01 * 0.01);
  q.c = -1;
  const CanonicalForm cf = canonical_form(q, Vector3d(0.005, 0, 0), 0.02);
  ASSERT_EQ(cf.type, QuadricType::kEllipsoid);
  EXPECT_NEAR(cf.radii(0), 0.01, 1e-12);
  EXPECT_NEAR(cf.radii(1), 0.02, 1e-12);
  EXPECT_NEAR(cf.radii(2), 0.03, 1e-12);
  EXPECT_NEAR(std::abs(cf.axes.col(0).z()), 1.0, 1e-12);
  EXPECT_NEAR(cf.axes.determinant(), 1.0, 1e-12);
  EXPECT_NEAR(cf.center.norm(), 0.0, 1e-12);
}

}  // namespace
}  // namespace quadgrasp
