// Stage 7a: closed forms of e_n, the reference integral of a quadratic pressure field, and the
// local quadratic model of Table II. The height-field integration is in pad_contact.cpp.
#include "contact/contact.hpp"

#include "contact/validate.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

namespace quadgrasp {

using contact_detail::fmt;
using contact_detail::require_finite;
using contact_detail::require_positive;

const char* to_string(StressModel model) {
  switch (model) {
    case StressModel::kParaboloid: return "paraboloid";
    case StressModel::kParabolicCylinder: return "parabolic_cylinder";
    case StressModel::kHyperbolicParaboloid: return "hyperbolic_paraboloid";
    case StressModel::kOther: return "other";
    case StressModel::kFlat: return "flat";
  }
  return "?";
}

const char* to_string(ContactStatus status) {
  switch (status) {
    case ContactStatus::kOk: return "ok";
    case ContactStatus::kNoContact: return "no_contact";
  }
  return "?";
}

// ---- Closed forms ----

double en_closed_form_paraboloid(double a, double b) {
  require_positive("en_closed_form_paraboloid: a", a);
  require_positive("en_closed_form_paraboloid: b", b);
  return 8.0 / (15.0 * M_PI) * std::sqrt(4.0 * (a - b) * (a - b) + M_PI * M_PI * a * b);
}

namespace {

// Complete elliptic integral of the second kind E(m), m = k^2 in [0, 1), by the AGM
// (Abramowitz & Stegun 17.6): E = K (1 - sum 2^(n-1) c_n^2), K = pi / (2 a_N).
double elliptic_e(double m) {
  double a = 1.0, b = std::sqrt(1.0 - m), c2 = m;  // c_0^2 = k^2
  double sum = 0.5 * c2, pow2 = 0.5;
  for (int i = 0; i < 40 && c2 > 1e-300; ++i) {
    const double an = 0.5 * (a + b);
    const double cn = 0.5 * (a - b);
    b = std::sqrt(a * b);
    a = an;
    c2 = cn * cn;
    pow2 *= 2.0;
    sum += pow2 * c2;
    if (cn <= 1e-17 * a) break;
  }
  return M_PI / (2.0 * a) * (1.0 - sum);
}

}  // namespace

double en_exact_paraboloid(double a, double b) {
  require_positive("en_exact_paraboloid: a", a);
  require_positive("en_exact_paraboloid: b", b);
  const double major = std::max(a, b), minor = std::min(a, b);
  const double ratio = minor / major;
  return 16.0 * major * elliptic_e(1.0 - ratio * ratio) / (15.0 * M_PI);
}

double en_closed_form_parabolic_cylinder(double a, double b) {
  require_positive("en_closed_form_parabolic_cylinder: a", a);
  require_positive("en_closed_form_parabolic_cylinder: b", b);
  const double s = std::hypot(a, b);
  const double a2 = a * a, b2 = b * b;
  return (a * b * (22.0 * a2 - 3.0 * b2) * s + 8.0 * a2 * a2 * a * std::log((b + s) / a) +
          b2 * b * (20.0 * a2 + 3.0 * b2) * std::log((a + s) / b)) /
         (80.0 * a2 * a * b);
}

double en_ciocarlie(double a, double b) {
  require_positive("en_ciocarlie: a", a);
  require_positive("en_ciocarlie: b", b);
  return 8.0 / 15.0 * std::sqrt(a * b);
}

// ---- Reference integration ----

namespace {

// Gauss-Kronrod 7/15 (QUADPACK qk15): abscissae of K15 (descending, last = 0), its weights, and
// the G7 weights at the odd-indexed abscissae.
constexpr std::array<double, 8> kXgk = {
    0.991455371120812639206854697526329, 0.949107912342758524526189684047851,
    0.864864423359769072789712788640926, 0.741531185599394439863864773280788,
    0.586087235467691130294144845693013, 0.405845151377397166906606412076961,
    0.207784955007898467600689403773245, 0.0};
constexpr std::array<double, 8> kWgk = {
    0.022935322010529224963732008058970, 0.063092092629978553290700663189204,
    0.104790010322250183839876322541518, 0.140653259715525918745189590510238,
    0.169004726639267902826583426598550, 0.190350578064785409913256402421014,
    0.204432940075298892414161999234649, 0.209482141084727828012999174891714};
constexpr std::array<double, 4> kWg = {
    0.129484966168869693270611432679082, 0.279705391489276667901467771423780,
    0.381830050505118944950369775488975, 0.417959183673469387755102040816327};

struct Ray {
  double force, moment, area;  // per unit angle
};

// Integrals along the ray at angle theta in the first quadrant. `x_edge`: the ray leaves the
// rectangle through x = half_x (theta below the corner angle), else through y = half_y.
struct Field {
  double p0, alpha, beta, hx, hy;

  // The radial integrals of s r and s r^2 over the positive part of [0, rr], written without
  // cancellation: where an end is the zero crossing r0 of s (p0 = -k r0^2), s factors.
  Ray at(double theta, bool x_edge) const {
    const double c = std::cos(theta), s = std::sin(theta);
    const double k = alpha * c * c + beta * s * s;  // s = p0 + k r^2 along the ray
    const double rr = x_edge ? hx / c : hy / s;
    const double r2 = rr * rr;
    if (p0 > 0.0) {
      if (k < 0.0) {
        const double re2 = -p0 / k;
        if (re2 <= r2) {  // [0, re]: s = -k (re^2 - r^2)
          const double re = std::sqrt(re2);
          return {p0 * re2 / 4.0, 2.0 * p0 * re2 * re / 15.0, re2 / 2.0};
        }
      }
      // [0, rr], s > 0 throughout
      return {r2 / 2.0 * (p0 + k * r2 / 2.0), r2 * rr * (p0 / 3.0 + k * r2 / 5.0), r2 / 2.0};
    }
    if (!(k > 0.0)) return {0.0, 0.0, 0.0};
    const double rs2 = -p0 / k;  // [rs, rr]: s = k (r^2 - rs^2)
    if (!(rs2 < r2)) return {0.0, 0.0, 0.0};
    const double rs = std::sqrt(rs2);
    const double w = (p0 + k * r2) / k;  // rr^2 - rs^2 > 0
    const double dl = w / (rr + rs);     // rr - rs
    // int_rs^rr k (r^2 - rs^2) r^2 dr = k (rs^3 dl^2 + 5/3 rs^2 dl^3 + rs dl^4 + dl^5 / 5)
    const double m =
        k * dl * dl * (rs2 * rs + dl * (5.0 / 3.0 * rs2 + dl * (rs + dl / 5.0)));
    return {k * w * w / 4.0, m, w / 2.0};
  }
};

struct Estimate {
  double force = 0, moment = 0, area = 0;
  double err_force = 0, err_moment = 0;
};

Estimate gk15(const Field& f, double t0, double t1, bool x_edge) {
  const double centre = 0.5 * (t0 + t1), half = 0.5 * (t1 - t0);
  Estimate e;
  double gf = 0, gm = 0;
  std::array<Ray, 16> rays{};
  for (int i = 0; i < 8; ++i) {
    const int npts = (i == 7) ? 1 : 2;
    for (int sgn = 0; sgn < npts; ++sgn) {
      const double x = centre + (sgn ? -1.0 : 1.0) * half * kXgk[i];
      const Ray r = f.at(x, x_edge);
      rays[2 * i + sgn] = r;
      e.force += kWgk[i] * r.force;
      e.moment += kWgk[i] * r.moment;
      e.area += kWgk[i] * r.area;
      if (i % 2 == 1) {
        gf += kWg[i / 2] * r.force;
        gm += kWg[i / 2] * r.moment;
      }
    }
  }
  e.force *= half;
  e.moment *= half;
  e.area *= half;
  // QUADPACK's (qk15) estimate of the K15 error from |K15 - G7|: the difference measures G7's
  // error, K15's is far smaller on smooth pieces; (200 d / s)^1.5 s with s = int |f - mean|.
  double asc_f = 0, asc_m = 0;
  const double mean_f = e.force / (2 * half), mean_m = e.moment / (2 * half);
  for (int i = 0; i < 8; ++i) {
    const int npts = (i == 7) ? 1 : 2;
    for (int sgn = 0; sgn < npts; ++sgn) {
      const Ray& r = rays[2 * i + sgn];
      asc_f += kWgk[i] * std::abs(r.force - mean_f);
      asc_m += kWgk[i] * std::abs(r.moment - mean_m);
    }
  }
  auto qk_err = [](double diff, double asc) {
    if (asc <= 0) return diff;
    return asc * std::min(1.0, std::pow(200.0 * diff / asc, 1.5));
  };
  e.err_force = qk_err(std::abs(e.force - gf * half), asc_f * half);
  e.err_moment = qk_err(std::abs(e.moment - gm * half), asc_m * half);
  return e;
}

// Adaptive bisection until each piece's G7/K15 difference is below its share of the tolerance.
Estimate integrate_adaptive(const Field& f, double t0, double t1, bool x_edge, double tol_force,
                            double tol_moment, double total_len) {
  struct Item {
    double a, b;
    int depth;
  };
  std::array<Item, 128> stack;
  int top = 0;
  stack[top++] = {t0, t1, 0};
  Estimate sum;
  int budget = 2000;  // GK15 evaluations per piece: a hard bound on the work
  while (top > 0) {
    const Item it = stack[--top];
    const Estimate e = gk15(f, it.a, it.b, x_edge);
    const double share = (it.b - it.a) / total_len;
    const bool ok = (e.err_force <= tol_force * share && e.err_moment <= tol_moment * share);
    if (ok || --budget <= 0 || it.depth >= 50 || top + 2 > static_cast<int>(stack.size())) {
      sum.force += e.force;
      sum.moment += e.moment;
      sum.area += e.area;
      sum.err_force += e.err_force;
      sum.err_moment += e.err_moment;
    } else {
      const double mid = 0.5 * (it.a + it.b);
      stack[top++] = {mid, it.b, it.depth + 1};
      stack[top++] = {it.a, mid, it.depth + 1};
    }
  }
  return sum;
}

}  // namespace

QuadraticFieldResult integrate_quadratic_field(double p0, double alpha, double beta,
                                               double half_x, double half_y, double rel_tol) {
  require_finite("integrate_quadratic_field: p0", p0);
  require_finite("integrate_quadratic_field: alpha", alpha);
  require_finite("integrate_quadratic_field: beta", beta);
  require_positive("integrate_quadratic_field: half_x", half_x);
  require_positive("integrate_quadratic_field: half_y", half_y);
  require_positive("integrate_quadratic_field: rel_tol", rel_tol);

  const Field field{p0, alpha, beta, half_x, half_y};
  const double corner = std::atan2(half_y, half_x);

  // Breakpoints in the first quadrant.
  std::array<double, 8> bp{};
  int nbp = 0;
  bp[nbp++] = 0.0;
  bp[nbp++] = M_PI / 2;
  bp[nbp++] = corner;
  if (alpha * beta < 0.0) bp[nbp++] = std::atan(std::sqrt(-alpha / beta));
  if (beta != 0.0) {  // s = 0 on the edge x = half_x
    const double y2 = -(p0 + alpha * half_x * half_x) / beta;
    if (y2 > 0.0 && y2 < half_y * half_y) bp[nbp++] = std::atan2(std::sqrt(y2), half_x);
  }
  if (alpha != 0.0) {  // s = 0 on the edge y = half_y
    const double x2 = -(p0 + beta * half_y * half_y) / alpha;
    if (x2 > 0.0 && x2 < half_x * half_x) bp[nbp++] = std::atan2(half_y, std::sqrt(x2));
  }
  std::sort(bp.begin(), bp.begin() + nbp);

  struct Piece {
    double t0, t1;
    bool x_edge, nonempty;
    Estimate est;
  };
  std::array<Piece, 8> pieces{};
  int np = 0;
  for (int i = 0; i + 1 < nbp; ++i) {
    if (!(bp[i + 1] - bp[i] > 1e-15)) continue;
    Piece p;
    p.t0 = bp[i];
    p.t1 = bp[i + 1];
    p.x_edge = 0.5 * (p.t0 + p.t1) < corner;
    p.nonempty = field.at(0.5 * (p.t0 + p.t1), p.x_edge).area > 0.0;
    pieces[np++] = p;
  }

  // A first pass gives the scale of the totals; then each piece is refined to its share.
  double f0 = 0, m0 = 0;
  for (int i = 0; i < np; ++i) {
    pieces[i].est = gk15(field, pieces[i].t0, pieces[i].t1, pieces[i].x_edge);
    f0 += std::abs(pieces[i].est.force);
    m0 += std::abs(pieces[i].est.moment);
  }
  QuadraticFieldResult out;
  double force = 0, moment = 0, area = 0;
  for (int i = 0; i < np; ++i) {
    Piece& p = pieces[i];
    if (p.est.err_force > rel_tol * f0 * (p.t1 - p.t0) / (M_PI / 2) ||
        p.est.err_moment > rel_tol * m0 * (p.t1 - p.t0) / (M_PI / 2))
      p.est = integrate_adaptive(field, p.t0, p.t1, p.x_edge, rel_tol * f0, rel_tol * m0,
                                 M_PI / 2);
    force += p.est.force;
    moment += p.est.moment;
    area += p.est.area;
  }
  // Four quadrants by symmetry.
  out.force = 4.0 * force;
  out.moment = 4.0 * moment;
  out.area = 4.0 * area;
  out.contact = out.area > 0.0 && out.force > 0.0;
  if (!out.contact) return out;
  out.e_n = out.moment / out.force;

  // Regions: runs of non-empty angular pieces around the full circle (for p0 <= 0 the contact
  // is a union of radial segments [r_start, edge]; each run of angles is one component; for
  // p0 > 0 it is star-shaped about the origin, one run).
  std::array<int, 32> ring{};  // indices into pieces, in angular order over four quadrants
  int nr = 0;
  for (int q = 0; q < 4; ++q)
    for (int i = 0; i < np; ++i) ring[nr++] = (q % 2 == 0) ? i : np - 1 - i;
  int start = -1;
  for (int i = 0; i < nr; ++i)
    if (!pieces[ring[i]].nonempty) {
      start = i;
      break;
    }
  if (start < 0) {
    out.regions = 1;
    out.region_areas = {out.area};
    return out;
  }
  double run = 0.0;
  bool in_run = false;
  for (int k = 1; k <= nr; ++k) {
    const Piece& p = pieces[ring[(start + k) % nr]];
    if (p.nonempty) {
      run += p.est.area;
      in_run = true;
    } else if (in_run) {
      out.region_areas.push_back(run);
      run = 0.0;
      in_run = false;
    }
  }
  if (in_run) out.region_areas.push_back(run);
  out.regions = static_cast<int>(out.region_areas.size());
  return out;
}

// ---- Local model ----

namespace {

void validate_pad(const PadSpec& pad) {
  require_positive("PadSpec.width", pad.width);
  require_positive("PadSpec.length", pad.length);
}

void validate_options(const ContactOptions& o) {
  require_positive("ContactOptions.depth", o.depth);
  require_positive("ContactOptions.stiffness", o.stiffness);
  if (o.grid < 2 || o.grid > 1024)
    throw std::invalid_argument("ContactOptions.grid must be in 2..1024, got " +
                                std::to_string(o.grid));
  contact_detail::require_non_negative("ContactOptions.backoff", o.backoff);
}

}  // namespace

namespace contact_detail {
void validate_pad_and_options(const PadSpec& pad, const ContactOptions& options) {
  validate_pad(pad);
  validate_options(options);
}
}  // namespace contact_detail

LocalModel local_model(double kappa_u, double kappa_v, const PadSpec& pad,
                       const ContactOptions& options) {
  validate_pad(pad);
  validate_options(options);
  require_finite("local_model: kappa_u", kappa_u);
  require_finite("local_model: kappa_v", kappa_v);
  const double d = options.depth, k = options.stiffness;
  LocalModel m;
  m.half_u = pad.width / 2;
  m.half_v = pad.length / 2;
  m.p_max = k * d;
  // "Zero" curvature: changes the gap by less than 1e-3 d across the pad.
  if (std::abs(kappa_u) * m.half_u * m.half_u / 2 < 1e-3 * d) kappa_u = 0.0;
  if (std::abs(kappa_v) * m.half_v * m.half_v / 2 < 1e-3 * d) kappa_v = 0.0;

  const double g_min = std::min(0.0, kappa_u) * m.half_u * m.half_u / 2 +
                       std::min(0.0, kappa_v) * m.half_v * m.half_v / 2;
  m.p0 = k * (d + g_min);
  m.alpha = -k * kappa_u / 2;
  m.beta = -k * kappa_v / 2;

  if (kappa_u > 0 && kappa_v > 0) {
    m.model = StressModel::kParaboloid;
    m.a_along_u = true;
    m.a = std::sqrt(2 * d / kappa_u);
    m.b = std::sqrt(2 * d / kappa_v);
  } else if ((kappa_u > 0 && kappa_v == 0) || (kappa_u == 0 && kappa_v > 0)) {
    m.model = StressModel::kParabolicCylinder;
    m.a_along_u = kappa_u > 0;
    m.a = std::sqrt(2 * d / (m.a_along_u ? kappa_u : kappa_v));
    m.b = m.a_along_u ? m.half_v : m.half_u;
  } else if ((kappa_u > 0 && kappa_v < 0) || (kappa_u < 0 && kappa_v > 0)) {
    m.model = StressModel::kHyperbolicParaboloid;
    m.a_along_u = kappa_u > 0;
    m.a = std::sqrt(2 * d / (m.a_along_u ? kappa_u : kappa_v));
    m.b = m.a_along_u ? m.half_v : m.half_u;
    m.cc2 = m.p0 < 0.0;
  } else {
    m.model = StressModel::kOther;
  }
  return m;
}

QuadraticFieldResult integrate_local_model(const LocalModel& model) {
  return integrate_quadratic_field(model.p0, model.alpha, model.beta, model.half_u,
                                   model.half_v);
}

double local_model_en(const LocalModel& m) {
  const double across = m.a_along_u ? m.half_u : m.half_v;
  if (m.model == StressModel::kParaboloid && m.a <= m.half_u && m.b <= m.half_v)
    return en_exact_paraboloid(m.a, m.b);
  if (m.model == StressModel::kParabolicCylinder && m.a <= across)
    return en_closed_form_parabolic_cylinder(m.a, m.b);
  const QuadraticFieldResult r = integrate_local_model(m);
  return r.contact ? r.e_n : 0.0;
}

}  // namespace quadgrasp
