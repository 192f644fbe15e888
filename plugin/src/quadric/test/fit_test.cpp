// Taubin fit (eq. 1) from moments: exact recovery from points on analytic quadrics, convergence
// under refinement of triangulations (chord error ~ h^2), behaviour under noise, and the
// moments' additivity and exactness.
#include "quadric/classify.hpp"
#include "quadric/fit.hpp"
#include "quadric/moments.hpp"
#include "testing/shapes.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace quadgrasp {
namespace {

using testing::random_pose;
using testing::uniform;
using Eigen::Vector3d;

struct Analytic {
  QuadricType type;
  Vector3d radii;  // semi-axes; for a cylinder radii(2) is the half length (not a radius)
  std::function<Vector3d(double, double)> param;
  double u0, u1, v0, v1;
};

Analytic make_ellipsoid(double a, double b, double c) {
  return {QuadricType::kEllipsoid, Vector3d(a, b, c),
          [=](double u, double v) {
            return Vector3d(a * std::sin(u) * std::cos(v), b * std::sin(u) * std::sin(v),
                            c * std::cos(u));
          },
          0.0, M_PI, 0.0, 2 * M_PI};
}
Analytic make_cylinder(double a, double b, double half) {
  return {QuadricType::kEllipticCylinder, Vector3d(a, b, half),
          [=](double u, double v) {
            return Vector3d(a * std::cos(v), b * std::sin(v), u);
          },
          -half, half, 0.0, 2 * M_PI};
}
// x^2/a^2 + y^2/b^2 - z^2/c^2 = 1, |z| <= c * sinh(t1).
Analytic make_hyperboloid(double a, double b, double c, double t1) {
  return {QuadricType::kOneSheetHyperboloid, Vector3d(a, b, c),
          [=](double u, double v) {
            return Vector3d(a * std::cosh(u) * std::cos(v), b * std::cosh(u) * std::sin(v),
                            c * std::sinh(u));
          },
          -t1, t1, 0.0, 2 * M_PI};
}

Moments point_moments(const Analytic& s, const Eigen::Isometry3d& X, int n, std::mt19937_64& rng,
                      double noise = 0.0) {
  std::normal_distribution<double> g(0.0, 1.0);
  Moments m;
  bool first = true;
  for (int i = 0; i < n; ++i) {
    Vector3d p = X * s.param(uniform(rng, s.u0, s.u1), uniform(rng, s.v0, s.v1));
    if (noise > 0) p += noise * Vector3d(g(rng), g(rng), g(rng));
    const Moments pm = Moments::point(p);
    m = first ? pm : merge(m, pm);
    first = false;
  }
  return m;
}

Moments soup_moments(const testing::Soup& s) {
  Moments m;
  bool first = true;
  for (const auto& t : s.triangles) {
    const Moments tm = Moments::triangle(s.vertices[t[0]], s.vertices[t[1]], s.vertices[t[2]]);
    if (tm.area() <= 0) continue;
    m = first ? tm : merge(m, tm);
    first = false;
  }
  return m;
}

// Checks the canonical form against the analytic surface placed at X.
void expect_recovered(const Analytic& s, const Eigen::Isometry3d& X, const FitResult& fit,
                      double tol, const std::string& what) {
  ASSERT_TRUE(fit.ok) << what;
  const CanonicalForm cf = canonical_form(fit);
  ASSERT_EQ(cf.type, s.type) << what << ": got " << to_string(cf.type);
  const double size = s.radii.maxCoeff();
  Vector3d want_r, want_axis2;
  if (s.type == QuadricType::kEllipticCylinder) {
    // Two radii, smallest first; the generatrix is axes.col(2).
    const double r0 = std::min(s.radii(0), s.radii(1)), r1 = std::max(s.radii(0), s.radii(1));
    EXPECT_NEAR(cf.radii(0) / r0, 1.0, tol) << what;
    EXPECT_NEAR(cf.radii(1) / r1, 1.0, tol) << what;
    EXPECT_TRUE(std::isinf(cf.radii(2))) << what;
    EXPECT_NEAR(std::abs(cf.axes.col(2).dot(X.linear().col(2))), 1.0, tol) << what;
    // The centre lies on the true axis.
    const Vector3d d = X.inverse() * cf.center;
    EXPECT_NEAR(std::hypot(d.x(), d.y()) / size, 0.0, tol) << what;
  } else if (s.type == QuadricType::kOneSheetHyperboloid) {
    const double r0 = std::min(s.radii(0), s.radii(1)), r1 = std::max(s.radii(0), s.radii(1));
    EXPECT_NEAR(cf.radii(0) / r0, 1.0, tol) << what;
    EXPECT_NEAR(cf.radii(1) / r1, 1.0, tol) << what;
    EXPECT_NEAR(cf.radii(2) / s.radii(2), 1.0, tol) << what;
    EXPECT_LT(cf.q(2), 0.0) << what;
    EXPECT_NEAR(std::abs(cf.axes.col(2).dot(X.linear().col(2))), 1.0, tol) << what;
    EXPECT_NEAR((cf.center - X.translation()).norm() / size, 0.0, tol) << what;
  } else {
    Vector3d r = s.radii;
    std::sort(r.data(), r.data() + 3);
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(cf.radii(i) / r(i), 1.0, tol) << what << " axis " << i;
    EXPECT_NEAR((cf.center - X.translation()).norm() / size, 0.0, tol) << what;
  }
  // Axis directions: each fitted axis matches the true axis of the same radius.
  if (s.type != QuadricType::kEllipticCylinder) {
    for (int i = 0; i < 3; ++i) {
      double best = 0;
      for (int j = 0; j < 3; ++j) best = std::max(best, std::abs(cf.axes.col(i).dot(X.linear().col(j))));
      EXPECT_NEAR(best, 1.0, tol) << what;
    }
  }
}

TEST(MomentsTest, TriangleMomentsAreExact) {
  // Monomials on the unit right triangle (0,0,0),(1,0,0),(0,1,0): int x^a y^b = a! b! / (a+b+2)!.
  const Moments m = Moments::triangle({0, 0, 0}, {1, 0, 0}, {0, 1, 0}).shifted({0, 0, 0});
  auto fact = [](int n) { double f = 1; for (int i = 2; i <= n; ++i) f *= i; return f; };
  for (int a = 0; a <= 4; ++a)
    for (int b = 0; a + b <= 4; ++b)
      EXPECT_NEAR(m.m[moment_index(a, b, 0)], fact(a) * fact(b) / fact(a + b + 2), 1e-15)
          << a << " " << b;
  EXPECT_EQ(m.m[moment_index(0, 0, 2)], 0.0);
}

// The moments of a triangle about any point p by another quadrature than the library's: the
// Duffy map (u, v) -> a + u (b - a) + u v (c - b) of the unit square onto the triangle (Jacobian
// 2 A u) with 5-point Gauss-Legendre in u and v, exact for the integrand's degree (<= 5 in u,
// <= 4 in v).
std::array<double, kNumMoments> duffy_moments(const Vector3d& a, const Vector3d& b, const Vector3d& c,
                                              const Vector3d& p) {
  static const double x[5] = {-0.9061798459386640, -0.5384693101056831, 0.0, 0.5384693101056831,
                              0.9061798459386640};
  static const double w[5] = {0.2369268850561891, 0.4786286704993665, 0.5688888888888889, 0.4786286704993665,
                              0.2369268850561891};
  const double twice_area = (b - a).cross(c - a).norm();
  std::array<double, kNumMoments> m{};
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j) {
      const double u = 0.5 * (x[i] + 1), v = 0.5 * (x[j] + 1), wt = 0.25 * w[i] * w[j] * twice_area * u;
      const Vector3d q = a + u * (b - a) + u * v * (c - b) - p;
      for (int ea = 0; ea <= 4; ++ea)
        for (int eb = 0; ea + eb <= 4; ++eb)
          for (int ec = 0; ea + eb + ec <= 4; ++ec)
            m[moment_index(ea, eb, ec)] += wt * std::pow(q.x(), ea) * std::pow(q.y(), eb) * std::pow(q.z(), ec);
    }
  return m;
}

TEST(MomentsTest, MergeIsAdditiveAndShiftInvariant) {
  // 50 triangles merged left to right and as a pairwise tree, then shifted to another point:
  // both equal the sum of each triangle's moments about that point integrated directly (a
  // different quadrature, about the new point: no shift involved).
  std::mt19937_64 rng(7);
  Moments sum;
  bool first = true;
  std::vector<Moments> parts;
  const Vector3d p(0.3, -0.2, 0.1);
  std::array<double, kNumMoments> direct{};
  for (int i = 0; i < 50; ++i) {
    Vector3d a(uniform(rng, -1, 1), uniform(rng, -1, 1), uniform(rng, -1, 1));
    const Vector3d b = a + Vector3d(0.1, 0, 0.02), c = a + Vector3d(0, 0.1, 0.05);
    Moments t = Moments::triangle(a, b, c);
    parts.push_back(t);
    sum = first ? t : merge(sum, t);
    first = false;
    const auto d = duffy_moments(a, b, c, p);
    for (int k = 0; k < kNumMoments; ++k) direct[k] += d[k];
  }
  while (parts.size() > 1) {
    std::vector<Moments> next;
    for (std::size_t i = 0; i + 1 < parts.size(); i += 2) next.push_back(merge(parts[i], parts[i + 1]));
    if (parts.size() % 2) next.push_back(parts.back());
    parts = next;
  }
  const Moments s = sum.shifted(p), t = parts[0].shifted(p);
  EXPECT_EQ(s.origin, p);
  for (int k = 0; k < kNumMoments; ++k) {
    EXPECT_NEAR(s.m[k], direct[k], 1e-12 * (1 + std::abs(direct[k]))) << k;
    EXPECT_NEAR(t.m[k], direct[k], 1e-12 * (1 + std::abs(direct[k]))) << k;
  }
  // One triangle far from its own centroid: the shift's binomial terms matter.
  const Vector3d a(2.0, 1.0, -1.5), b(2.3, 1.1, -1.4), c(2.1, 1.4, -1.2), far(-1.0, 0.5, 3.0);
  const auto d = duffy_moments(a, b, c, far);
  const Moments one = Moments::triangle(a, b, c).shifted(far);
  for (int k = 0; k < kNumMoments; ++k) EXPECT_NEAR(one.m[k], d[k], 1e-11 * (1 + std::abs(d[k]))) << k;
}

TEST(FitTest, PointsOnAnalyticSurfacesAreRecoveredExactly) {
  std::mt19937_64 rng(42);
  for (int trial = 0; trial < 30; ++trial) {
    const double a = uniform(rng, 0.02, 0.08), b = uniform(rng, 0.02, 0.08),
                 c = uniform(rng, 0.02, 0.08);
    const Analytic shapes[3] = {make_ellipsoid(a, b, c), make_cylinder(a, b, 0.05),
                                make_hyperboloid(a, b, c, 1.0)};
    for (const auto& s : shapes) {
      const Eigen::Isometry3d X = random_pose(rng);
      const FitResult fit = fit_taubin(point_moments(s, X, 400, rng));
      expect_recovered(s, X, fit, 1e-6,
                       std::string(to_string(s.type)) + " trial " + std::to_string(trial));
      // Rounding only: a mean squared distance of ~1e-16 relative, i.e. ~1e-8 in length.
      EXPECT_LT(fit.rms_distance, 1e-7 * s.radii.maxCoeff());
    }
  }
}

// Triangulations are chords of the surface: the fit error falls as the square of the edge.
TEST(FitTest, TriangulationsConvergeQuadratically) {
  std::mt19937_64 rng(3);
  const Analytic shapes[3] = {make_ellipsoid(0.05, 0.035, 0.025), make_cylinder(0.03, 0.045, 0.05),
                              make_hyperboloid(0.02, 0.03, 0.025, 1.2)};
  for (const auto& s : shapes) {
    const Eigen::Isometry3d X = random_pose(rng);
    std::vector<double> h, err, param_err;
    for (int n : {8, 16, 32, 64}) {
      testing::Soup soup = testing::parametric(s.param, s.u0, s.u1, n, s.v0, s.v1, 2 * n, true);
      soup.transform(X);
      const FitResult fit = fit_taubin(soup_moments(soup));
      ASSERT_TRUE(fit.ok);
      const CanonicalForm cf = canonical_form(fit);
      EXPECT_EQ(cf.type, s.type) << to_string(cf.type) << " n=" << n;
      h.push_back(1.0 / n);
      err.push_back(fit.rms_distance);
      const double rmin = s.type == QuadricType::kEllipsoid ? s.radii.minCoeff()
                                                           : std::min(s.radii(0), s.radii(1));
      param_err.push_back(std::abs(cf.radii(0) / rmin - 1.0));
    }
    for (std::size_t i = 1; i < h.size(); ++i) {
      const double order = std::log(err[i - 1] / err[i]) / std::log(h[i - 1] / h[i]);
      EXPECT_NEAR(order, 2.0, 0.3) << to_string(s.type) << " step " << i << " err " << err[i];
    }
    EXPECT_LT(param_err.back(), param_err.front() / 20) << to_string(s.type);
  }
}

TEST(FitTest, NoiseLevelIsReported) {
  std::mt19937_64 rng(11);
  for (double sigma : {1e-4, 3e-4, 1e-3}) {
    for (const auto& s : {make_ellipsoid(0.05, 0.04, 0.03), make_cylinder(0.03, 0.04, 0.06),
                          make_hyperboloid(0.025, 0.03, 0.03, 1.0)}) {
      const Eigen::Isometry3d X = random_pose(rng);
      const FitResult fit = fit_taubin(point_moments(s, X, 4000, rng, sigma));
      ASSERT_TRUE(fit.ok);
      // Isotropic 3-D noise sigma has a normal component of RMS sigma.
      EXPECT_GT(fit.rms_distance, 0.85 * sigma) << to_string(s.type) << " sigma " << sigma;
      EXPECT_LT(fit.rms_distance, 1.15 * sigma) << to_string(s.type) << " sigma " << sigma;
      EXPECT_EQ(canonical_form(fit).type, s.type) << to_string(s.type) << " sigma " << sigma;
    }
  }
}

TEST(FitTest, DistanceEstimates) {
  // Sphere of radius 0.05 about c: distance = | |x-c| - r |.
  const Vector3d c(0.1, -0.2, 0.3);
  Quadric q;
  q.A = Eigen::Matrix3d::Identity();
  q.b = -2 * c;
  q.c = c.squaredNorm() - 0.05 * 0.05;
  for (double d : {0.0, 0.001, 0.01, -0.02}) {
    const Vector3d x = c + (0.05 + d) * Vector3d(1, 2, 2).normalized();
    EXPECT_NEAR(q.distance(x), std::abs(d), 1e-12);
    EXPECT_NEAR(q.sampson_distance(x), std::abs(d), std::abs(d) * 0.5 + 1e-12);
  }
}

// The error-only path (certified inverse iteration, used by the clustering for every candidate
// merge) agrees with the full eigen-solver within its documented tolerance, warm-started or not.
TEST(FitTest, ErrorOnlyPathAgreesWithFullSolver) {
  std::mt19937_64 rng(17);
  int checked = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const double a = uniform(rng, 0.01, 0.08), b = uniform(rng, 0.01, 0.08), c = uniform(rng, 0.01, 0.08);
    const Analytic shapes[3] = {make_ellipsoid(a, b, c), make_cylinder(a, b, 0.04),
                                make_hyperboloid(a, b, c, 1.0)};
    const Analytic& s = shapes[trial % 3];
    const Eigen::Isometry3d X = random_pose(rng);
    // A random sub-patch with noise on the vertices, so that fits are imperfect.
    const double u0 = uniform(rng, s.u0, s.u1), u1 = uniform(rng, u0, s.u1);
    const double v0 = uniform(rng, s.v0, s.v1), v1 = uniform(rng, v0, s.v1);
    if (u1 - u0 < 1e-3 || v1 - v0 < 1e-3) continue;
    testing::Soup soup = testing::parametric(s.param, u0, u1, 6, v0, v1, 6, false);
    const double noise = std::pow(10.0, uniform(rng, -6, -2.5));
    for (auto& p : soup.vertices) p += noise * Vector3d(uniform(rng, -1, 1), uniform(rng, -1, 1), uniform(rng, -1, 1));
    soup.transform(X);
    const Moments m = soup_moments(soup);
    const FitResult full = fit_taubin(m);
    FitOptions fast;
    fast.want_quadric = false;
    TaubinVector v;
    fast.vector_out = &v;
    const FitResult quick = fit_taubin(m, fast);
    ASSERT_EQ(full.ok, quick.ok);
    if (!full.ok) continue;
    EXPECT_NEAR(quick.rms_distance, full.rms_distance, 1e-4 * full.rms_distance + 1e-4 * full.extent)
        << "trial " << trial;
    FitOptions ql = fast;
    ql.certified_iteration = false;
    ql.vector_out = nullptr;
    // The fallback reports the ridged eigenvalue (no exact quotient without the ridge): the
    // same documented noise near zero, below 1e-4 x extent.
    EXPECT_NEAR(fit_taubin(m, ql).rms_distance, full.rms_distance,
                1e-6 * full.rms_distance + 1e-4 * full.extent)
        << "fallback solver, trial " << trial;
    if (v.valid) {  // warm start from its own solution: same answer
      fast.vector_out = nullptr;
      fast.warm_start = &v;
      EXPECT_NEAR(fit_taubin(m, fast).rms_distance, full.rms_distance,
                  1e-4 * full.rms_distance + 1e-4 * full.extent);
    }
    ++checked;
  }
  EXPECT_GT(checked, 150);
}

TEST(FitTest, DegenerateMomentsAreNotOk) {
  EXPECT_FALSE(fit_taubin(Moments{}).ok);
  EXPECT_FALSE(fit_taubin(Moments::point({1, 2, 3})).ok);
}

TEST(FitTest, PlanarClusterFitsAPlane) {
  testing::Soup soup = testing::parametric([](double u, double v) { return Vector3d(u, v, 0); },
                                           0, 0.1, 5, 0, 0.1, 5, false);
  std::mt19937_64 rng(5);
  soup.transform(random_pose(rng));
  const FitResult fit = fit_taubin(soup_moments(soup));
  ASSERT_TRUE(fit.ok);
  EXPECT_LT(fit.rms_distance, 1e-9);
  EXPECT_EQ(canonical_form(fit).type, QuadricType::kPlane);
}

}  // namespace
}  // namespace quadgrasp
