// e_n closed forms (10), exact paraboloid, (12) against the reference integral of (7)/(8);
// the reference integral against analytic cases it does not share code with (uniform
// rectangle, circle, 1-D integrals of the hyperbolic paraboloid); the local model (Table II);
// the properties of Fig. 9; input errors.
#include "contact/contact.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <vector>

namespace quadgrasp {
namespace {

double rel(double a, double b) { return std::abs(a - b) / std::abs(b); }

// Mean distance from the centre over the rectangle |x| <= X, |y| <= Y (uniform pressure):
// int_0^X int_0^Y sqrt(x^2+y^2) = (2XY d + X^3 ln((Y+d)/X) + Y^3 ln((X+d)/Y)) / 6.
double uniform_rectangle_en(double X, double Y) {
  const double d = std::hypot(X, Y);
  return (2 * X * Y * d + X * X * X * std::log((Y + d) / X) + Y * Y * Y * std::log((X + d) / Y)) /
         (6 * X * Y);
}

// Composite Gauss-Legendre (10 points) of f over [a, b] in m pieces.
double gauss(const std::function<double(double)>& f, double a, double b, int m) {
  static const double x[5] = {0.1488743389816312, 0.4333953941292472, 0.6794095682990244,
                              0.8650633666889845, 0.9739065285171717};
  static const double w[5] = {0.2955242247147529, 0.2692667193099963, 0.2190863625159820,
                              0.1494513491505806, 0.0666713443086881};
  double s = 0;
  const double h = (b - a) / m;
  for (int k = 0; k < m; ++k) {
    const double c = a + (k + 0.5) * h;
    for (int i = 0; i < 5; ++i)
      s += w[i] * (f(c + 0.5 * h * x[i]) + f(c - 0.5 * h * x[i])) * 0.5 * h;
  }
  return s;
}

TEST(ReferenceIntegral, UniformRectangleMatchesClosedForm) {
  for (auto [X, Y] : std::vector<std::pair<double, double>>{{1, 1}, {0.01, 0.02}, {3, 0.1}}) {
    const auto r = integrate_quadratic_field(5.0, 0.0, 0.0, X, Y);
    ASSERT_TRUE(r.contact);
    EXPECT_LT(rel(r.area, 4 * X * Y), 1e-13);
    EXPECT_LT(rel(r.force, 20 * X * Y), 1e-13);
    EXPECT_LT(rel(r.e_n, uniform_rectangle_en(X, Y)), 1e-12) << X << " " << Y;
    EXPECT_EQ(r.regions, 1);
  }
}

TEST(ReferenceIntegral, CircleGivesEightFifteenthsOfTheRadius) {
  const double a = 0.013;
  const auto r = integrate_quadratic_field(2.0, -2.0 / (a * a), -2.0 / (a * a), 0.05, 0.05);
  EXPECT_LT(rel(r.e_n, 8 * a / 15), 1e-12);
  EXPECT_LT(rel(r.area, M_PI * a * a), 1e-12);
  EXPECT_LT(rel(r.force, 2.0 * M_PI * a * a / 2), 1e-12);  // paraboloid volume p0 pi a^2 / 2
}

TEST(ReferenceIntegral, NoContactWhenThePressureIsNegativeEverywhere) {
  const auto r = integrate_quadratic_field(-1.0, -1.0, -1.0, 1, 1);
  EXPECT_FALSE(r.contact);
  EXPECT_EQ(r.regions, 0);
  EXPECT_EQ(r.e_n, 0.0);
}

// The hyperbolic paraboloid (13) with p_max = 1: s = r - (x/a)^2 + (1-r)(y/b)^2 over |x| <= a,
// |y| <= b. For each y the x-integrals are closed form, so area, force and moment reduce to
// 1-D integrals in y (substituting y = y0 + (b - y0) w^2 removes the square-root end point of
// CC2).
struct HyperbolicRef {
  double area, force, moment;
};
HyperbolicRef hyperbolic_by_rows(double a, double b, double ratio) {
  auto P = [&](double y) { return ratio + (1 - ratio) * y * y / (b * b); };
  const double y0 = ratio >= 0 ? 0.0 : b * std::sqrt(-ratio / (1 - ratio));
  auto row = [&](double y, int what) {
    const double p = P(y);
    if (p <= 0) return 0.0;
    const double X = a * std::sqrt(p);  // s = 0 at |x| = X <= a
    if (what == 0) return 2 * X;
    if (what == 1) return 2 * (p * X - X * X * X / (3 * a * a));
    // int_0^X sqrt(x^2+y^2) (p - x^2/a^2) dx, closed form.
    const double s = std::hypot(X, y);
    const double lg = y > 0 ? std::log((X + s) / y) : 0.0;
    const double i0 = 0.5 * (X * s + y * y * lg);
    const double i2 = (X * (2 * X * X + y * y) * s - y * y * y * y * lg) / 8;
    return 2 * (p * i0 - i2 / (a * a));
  };
  HyperbolicRef out{};
  double* slot[3] = {&out.area, &out.force, &out.moment};
  for (int what = 0; what < 3; ++what) {
    auto f = [&](double w) { return row(y0 + (b - y0) * w * w, what) * 2 * (b - y0) * w; };
    *slot[what] = 2 * gauss(f, 0.0, 1.0, 200);  // y and -y
  }
  return out;
}

TEST(ReferenceIntegral, HyperbolicParaboloidMatchesRowIntegrals) {
  for (double ratio : {0.9, 0.5, 0.1, -0.3, -2.0})
    for (auto [a, b] : std::vector<std::pair<double, double>>{{1, 1}, {0.01, 0.03}, {2, 0.5}}) {
      const auto r = integrate_quadratic_field(ratio, -1 / (a * a), (1 - ratio) / (b * b), a, b);
      const HyperbolicRef h = hyperbolic_by_rows(a, b, ratio);
      EXPECT_LT(rel(r.area, h.area), 1e-10) << ratio << " " << a << " " << b;
      EXPECT_LT(rel(r.force, h.force), 1e-10) << ratio << " " << a << " " << b;
      EXPECT_LT(rel(r.e_n, h.moment / h.force), 1e-10) << ratio << " " << a << " " << b;
      EXPECT_EQ(r.regions, ratio > 0 ? 1 : 2);
      if (r.regions == 2) {
        EXPECT_LT(rel(r.region_areas[0], r.region_areas[1]), 1e-12);
        EXPECT_LT(rel(r.region_areas[0] + r.region_areas[1], r.area), 1e-12);
      }
    }
}

TEST(ReferenceIntegral, RectangleMinusEllipseIsOneRingOrFourCorners) {
  // s = -1 + x^2 + y^2 (a concave dimple): positive outside the unit circle.
  EXPECT_EQ(integrate_quadratic_field(-1, 1, 1, 2, 2).regions, 1);
  const auto corners = integrate_quadratic_field(-1, 1, 1, 0.9, 0.9);
  EXPECT_EQ(corners.regions, 4);
  EXPECT_LT(rel(corners.area, 4 * 0.81 - (M_PI - 4 * std::acos(0.9) + 4 * 0.9 * std::sqrt(0.19))),
            1e-11);  // square minus the disk's part inside it
}

TEST(ClosedForm, ExactParaboloidMatchesReferenceAndTrapezoid) {
  for (double ratio : {1.0, 1.2, 2.0, 4.0, 8.0, 20.0, 0.25}) {
    const double a = 0.01 * ratio, b = 0.01;
    const double exact = en_exact_paraboloid(a, b);
    // Reference: the field (9) on a pad that contains the ellipse.
    const auto r = integrate_quadratic_field(1.0, -1 / (a * a), -1 / (b * b), 2 * a, 2 * b);
    EXPECT_LT(rel(exact, r.e_n), 1e-12) << ratio;
    // Independent: (2/15) int R^3 / (pi a b / 2) by the trapezoid rule (periodic, smooth).
    const int n = 4000;
    double s = 0;
    for (int i = 0; i < n; ++i) {
      const double t = 2 * M_PI * i / n;
      const double R = 1 / std::sqrt(std::pow(std::cos(t) / a, 2) + std::pow(std::sin(t) / b, 2));
      s += R * R * R;
    }
    s *= 2 * M_PI / n;
    EXPECT_LT(rel(exact, 2.0 / 15 * s / (M_PI * a * b / 2)), 1e-13) << ratio;
  }
  EXPECT_LT(rel(en_exact_paraboloid(0.02, 0.02), 8 * 0.02 / 15), 1e-15);
}

TEST(ClosedForm, Eq10IsAnApproximationWithTheKnownErrorProfile) {
  auto err = [](double ratio) {
    return en_closed_form_paraboloid(ratio, 1.0) / en_exact_paraboloid(ratio, 1.0) - 1;
  };
  EXPECT_LT(std::abs(err(1.0)), 1e-12);
  EXPECT_GT(err(2.0), 0.003);
  EXPECT_LT(err(2.0), 0.009);
  for (double ratio : {4.0, 5.0, 6.0, 8.0}) {
    EXPECT_GT(err(ratio), 0.010) << ratio;
    EXPECT_LT(err(ratio), 0.016) << ratio;
  }
  EXPECT_NEAR(en_closed_form_paraboloid(2.0, 1.0), en_closed_form_paraboloid(1.0, 2.0), 1e-15);
}

TEST(ClosedForm, Eq12MatchesReferenceOverASweep) {
  for (double ratio : {0.05, 0.1, 0.3, 0.7, 1.0, 1.5, 3.0, 7.0, 12.0, 20.0}) {
    const double a = 0.01, b = 0.01 * ratio;
    const auto r = integrate_quadratic_field(3.0, -3 / (a * a), 0.0, a, b);
    EXPECT_LT(rel(en_closed_form_parabolic_cylinder(a, b), r.e_n), 1e-9) << ratio;
    EXPECT_LT(rel(r.area, 4 * a * b), 1e-13);
  }
  // A wider pad does not change the cylinder's contact: the pressure is zero at |x| = a.
  const auto wide = integrate_quadratic_field(1.0, -1.0, 0.0, 5.0, 2.0);
  EXPECT_LT(rel(wide.e_n, en_closed_form_parabolic_cylinder(1.0, 2.0)), 1e-12);
}

// Fig. 9(a), a = 0.01 m, p_min/p_max = 0.5 for the hyperbolic paraboloid (a_h = its half-width
// at the ends, where p = p_max). The cylinder is always above the paraboloid; the hyperbolic
// paraboloid is the highest once the contact is longer than about 0.72 a. Below that its
// narrower waist (half-width a sqrt(p_min/p_max) at y = 0) outweighs the pressure pushed to
// the ends, and the cylinder is higher (docs/method.md).
TEST(Fig9, HyperbolicHighestForElongatedContactsCylinderAboveParaboloid) {
  const double a = 0.01;
  auto hyp = [&](double b) {
    return integrate_quadratic_field(0.5, -1 / (a * a), 0.5 / (b * b), a, b).e_n;
  };
  for (int i = 0; i <= 58; ++i) {
    const double b = 0.001 + 0.0005 * i;
    const double par = en_exact_paraboloid(a, b);
    const double cyl = en_closed_form_parabolic_cylinder(a, b);
    EXPECT_LT(par, cyl) << b;
    if (b >= 0.0073) {
      EXPECT_LT(cyl, hyp(b)) << b;
    }
    if (b <= 0.0070) {
      EXPECT_GT(cyl, hyp(b)) << b;
    }
  }
}

// The crossover of Fig. 9(a) derived independently of the library (issue 16, item 5): the
// hyperbolic paraboloid's e_n by a plain midpoint sum over the rectangle |x| <= a, |y| <= b of
// s = max(0, 0.5 - x^2/a^2 + 0.5 y^2/b^2) (no polar split, no Gauss-Kronrod, no closed form),
// the cylinder's by the same sum of s = max(0, 1 - x^2/a^2); the b where they cross found by
// bisection on those sums, then the library's crossover by bisection on its own integrals.
TEST(Fig9, TheCrossoverIsDerivedByAnIndependentQuadrature) {
  const double a = 0.01;
  auto midpoint_en = [&](double b, bool hyperbolic) {
    const int n = 800;
    double f = 0, m = 0;
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const double x = -a + (i + 0.5) * 2 * a / n, y = -b + (j + 0.5) * 2 * b / n;
        const double p = hyperbolic ? 0.5 - x * x / (a * a) + 0.5 * y * y / (b * b) : 1 - x * x / (a * a);
        if (p <= 0) continue;
        f += p;
        m += p * std::hypot(x, y);
      }
    return m / f;
  };
  auto crossing = [&](const std::function<double(double)>& diff) {
    double lo = 0.5 * a, hi = 0.9 * a;  // hyperbolic below the cylinder at lo, above at hi
    EXPECT_LT(diff(lo), 0);
    EXPECT_GT(diff(hi), 0);
    for (int k = 0; k < 40; ++k) {
      const double mid = 0.5 * (lo + hi);
      (diff(mid) < 0 ? lo : hi) = mid;
    }
    return 0.5 * (lo + hi);
  };
  const double independent = crossing([&](double b) { return midpoint_en(b, true) - midpoint_en(b, false); });
  const double library = crossing([&](double b) {
    return integrate_quadratic_field(0.5, -1 / (a * a), 0.5 / (b * b), a, b).e_n -
           en_closed_form_parabolic_cylinder(a, b);
  });
  std::printf("  Fig. 9(a) crossover: b = %.4f a (midpoint sums), %.4f a (library)\n", independent / a, library / a);
  EXPECT_NEAR(library, independent, 2e-3 * a);
  // What docs/method.md and the test above state: about 0.72 a.
  EXPECT_GT(independent, 0.70 * a);
  EXPECT_LT(independent, 0.73 * a);
}

TEST(Fig9, CiocarlieEqualsOursOnTheCircleAndFallsBelowAsTheEllipseElongates) {
  double prev_gap = -1;
  for (double r : {1.0, std::sqrt(2.0), 2.0, std::sqrt(8.0)}) {
    const double a = r, b = 1 / r;
    const double ours = en_exact_paraboloid(a, b), cio = en_ciocarlie(a, b);
    if (r == 1.0) {
      EXPECT_NEAR(ours, 8.0 / 15, 1e-15);
      EXPECT_NEAR(cio, 8.0 / 15, 1e-15);
      EXPECT_NEAR(en_closed_form_paraboloid(a, b), 8.0 / 15, 1e-15);
    } else {
      EXPECT_LT(cio, ours);
      EXPECT_GT(ours - cio, prev_gap);
    }
    prev_gap = ours - cio;
  }
}

TEST(LocalModel, TableIIClassification) {
  const PadSpec pad{0.02, 0.04};
  ContactOptions o;
  o.depth = 0.002;
  o.stiffness = 1e8;
  // Ellipsoid (sphere radius 0.02): paraboloid with a = b = sqrt(2 d R) = 8.9 mm < 10 mm.
  auto m = local_model(1 / 0.02, 1 / 0.02, pad, o);
  EXPECT_EQ(m.model, StressModel::kParaboloid);
  EXPECT_NEAR(m.a, std::sqrt(2 * 0.002 * 0.02), 1e-15);
  EXPECT_NEAR(m.p0, 1e8 * 0.002, 1e-6);
  EXPECT_LT(rel(local_model_en(m), 8 * m.a / 15), 1e-12);
  // Elliptic cylinder, generatrix along v: pressure falls across (u), constant along v.
  m = local_model(1 / 0.02, 0.0, pad, o);
  EXPECT_EQ(m.model, StressModel::kParabolicCylinder);
  EXPECT_TRUE(m.a_along_u);
  EXPECT_NEAR(m.a, std::sqrt(2 * 0.002 * 0.02), 1e-15);
  EXPECT_EQ(m.b, 0.02);
  EXPECT_EQ(local_model_en(m), en_closed_form_parabolic_cylinder(m.a, m.b));
  EXPECT_LT(rel(local_model_en(m), integrate_local_model(m).e_n), 1e-9);
  // Generatrix along u instead: a is along v, b the pad's half width.
  m = local_model(0.0, 1 / 0.03, pad, o);
  EXPECT_EQ(m.model, StressModel::kParabolicCylinder);
  EXPECT_FALSE(m.a_along_u);
  EXPECT_EQ(m.b, 0.01);
  // A one-sheet hyperboloid's waist: convex across, concave along the generatrix.
  // |kappa_along| b^2 / 2 = 0.5 * 0.0004 / 2 = 1e-4 < d: CC1, p_min = k (d - 1e-4).
  m = local_model(1 / 0.03, -0.5, pad, o);
  EXPECT_EQ(m.model, StressModel::kHyperbolicParaboloid);
  EXPECT_FALSE(m.cc2);
  EXPECT_NEAR(m.p0, 1e8 * (0.002 - 1e-4), 1e-6);
  EXPECT_EQ(integrate_local_model(m).regions, 1);
  m = local_model(1 / 0.03, -20.0, pad, o);  // 20 * 0.0004 / 2 = 0.004 > d: CC2
  EXPECT_TRUE(m.cc2);
  EXPECT_EQ(integrate_local_model(m).regions, 2);
  // The pad clips a large paraboloid: the reference is used, and e_n is below the ellipse's.
  m = local_model(1 / 0.5, 1 / 0.5, pad, o);  // a = b = 0.045 > pad half extents
  EXPECT_LT(local_model_en(m), en_exact_paraboloid(m.a, m.b));
  EXPECT_LT(rel(local_model_en(m), uniform_rectangle_en(0.01, 0.02)), 0.2);
  // Flat or concave: not in Table II.
  EXPECT_EQ(local_model(0.0, 0.0, pad, o).model, StressModel::kOther);
  EXPECT_EQ(local_model(-1.0, -1.0, pad, o).model, StressModel::kOther);
  // A plane pressed flat: uniform pressure on the whole pad.
  EXPECT_LT(rel(local_model_en(local_model(0.0, 0.0, pad, o)), uniform_rectangle_en(0.01, 0.02)),
            1e-12);
}

TEST(ContactErrors, BadInputNamesTheFieldAndTheValue) {
  auto message = [](const std::function<void()>& f) {
    try {
      f();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  EXPECT_EQ(message([] { en_closed_form_paraboloid(-1, 1); }),
            "en_closed_form_paraboloid: a must be > 0 and finite, got -1");
  EXPECT_EQ(message([] { en_exact_paraboloid(1, NAN); }),
            "en_exact_paraboloid: b must be > 0 and finite, got nan");
  EXPECT_EQ(message([] { en_closed_form_parabolic_cylinder(0, 1); }),
            "en_closed_form_parabolic_cylinder: a must be > 0 and finite, got 0");
  EXPECT_EQ(message([] { integrate_quadratic_field(1, 0, 0, 0, 1); }),
            "integrate_quadratic_field: half_x must be > 0 and finite, got 0");
  ContactOptions o;
  o.depth = -0.001;
  EXPECT_EQ(message([&] { local_model(1, 1, PadSpec{}, o); }),
            "ContactOptions.depth must be > 0 and finite, got -0.001");
  o = ContactOptions{};
  o.stiffness = 0;
  EXPECT_EQ(message([&] { local_model(1, 1, PadSpec{}, o); }),
            "ContactOptions.stiffness must be > 0 and finite, got 0");
  o = ContactOptions{};
  o.grid = 1;
  EXPECT_EQ(message([&] { local_model(1, 1, PadSpec{}, o); }),
            "ContactOptions.grid must be in 2..1024, got 1");
  EXPECT_EQ(message([] { local_model(1, 1, PadSpec{0.0, 0.04}); }),
            "PadSpec.width must be > 0 and finite, got 0");
  EXPECT_EQ(message([] { local_model(1, 1, PadSpec{0.02, -3}); }),
            "PadSpec.length must be > 0 and finite, got -3");
  EXPECT_EQ(message([] { local_model(NAN, 1, PadSpec{}); }),
            "local_model: kappa_u must be finite, got nan");
}

}  // namespace
}  // namespace quadgrasp
