#include "handfit/handfit.hpp"

#include <nlopt.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>
#include <stdexcept>

namespace quadgrasp {

PadFrame pad_frame(const Eigen::Isometry3d& X_OG, double opening, int pad) {
  const Eigen::Matrix3d& R = X_OG.linear();
  const double s = pad == 0 ? -1.0 : 1.0;
  PadFrame f;
  f.origin = X_OG * Eigen::Vector3d(0, s * 0.5 * opening, 0);
  f.n = -s * R.col(1);
  f.v = R.col(2);
  f.u = s * R.col(0);  // u x v = n for both pads
  return f;
}

namespace {

std::string num(double v) {
  std::ostringstream o;
  o.precision(3);
  o << v;
  return o.str();
}

struct Eval {
  double objective = 0.0;     // with regularization
  double residual_sq = 0.0;   // without
  double width = 0.0;
  double g0 = 0.0, g1 = 0.0;
  bool contact = false;
  bool inside = true;         // both pressure centroids at least 10 % of the pad size inside its edges
};

Eigen::Isometry3d apply(const Eigen::Isometry3d& X0, const double* d) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(d[0], d[1], d[2]);
  const Eigen::Vector3d r(d[3], d[4], d[5]);
  const double a = r.norm();
  if (a > 0) T.linear() = Eigen::AngleAxisd(a, r / a).toRotationMatrix();
  return X0 * T;
}

struct Problem {
  Eigen::Isometry3d X0;
  double probe = 0.0;
  PadSpec pad;
  const HandFitObject* object = nullptr;
  HandFitOptions options;
  double clearance0 = INFINITY;
  double x_start[6] = {0, 0, 0, 0, 0, 0};  // where clearance0 was measured
  bool bounded = true;                     // project into the clearance budget
  int evaluations = 0;

  // The pose the optimizer's x stands for: x moved back into the clearance budget (see the
  // header comment): |t - t0| + lever |r - r0| <= clearance0 - min_clearance.
  void project(const double* x, double* y) const {
    double t = 0, r = 0;
    for (int i = 0; i < 3; ++i) {
      t += (x[i] - x_start[i]) * (x[i] - x_start[i]);
      r += (x[i + 3] - x_start[i + 3]) * (x[i + 3] - x_start[i + 3]);
    }
    const double m = std::sqrt(t) + options.clearance_lever * std::sqrt(r);
    const double budget = std::max(0.0, clearance0 - options.min_clearance);
    const double f = !bounded || m <= budget ? 1.0 : budget / m;
    for (int i = 0; i < 6; ++i) y[i] = x_start[i] + f * (x[i] - x_start[i]);
  }

  double last_x[6] = {NAN, 0, 0, 0, 0, 0};
  Eval last;

  // COBYLA asks for the objective and each constraint at the same point: evaluate once.
  Eval evaluate(const double* xin) {
    if (std::equal(xin, xin + 6, last_x)) return last;
    std::copy(xin, xin + 6, last_x);
    last = evaluate_uncached(xin);
    return last;
  }

  Eval evaluate_uncached(const double* xin) {
    ++evaluations;
    double d[6];
    project(xin, d);
    const Eigen::Isometry3d X = apply(X0, d);
    Eval e;
    e.contact = true;
    double gaps[2], sum = 0, centring = 0;
    Eigen::Vector3d C[2];
    for (int i = 0; i < 2; ++i) {
      const PadFrame f = pad_frame(X, probe, i);
      const PadContact c = object->press(f);
      if (c.status != ContactStatus::kOk) {
        e.contact = false;
        gaps[i] = 0.5 * probe;
        sum += 0.25 * (pad.width * pad.width + pad.length * pad.length);
        C[i] = f.origin;
        continue;
      }
      gaps[i] = c.gap_min;
      C[i] = c.centroid_O;
      centring += c.centroid_P.squaredNorm();
      e.inside = e.inside && std::abs(c.centroid_P.x()) <= 0.4 * pad.width &&
                 std::abs(c.centroid_P.y()) <= 0.4 * pad.length;
      if (object->normal) {
        // Pressure-weighted mean surface normal over the contact (the surface point of grid
        // node (x, y) is at gap g_min + d - s/k along n), against the pad normal.
        const PressureGrid& g = c.grid;
        Eigen::Vector3d nsum = Eigen::Vector3d::Zero();
        for (int jj = 0; jj <= g.ny; ++jj)
          for (int ii = 0; ii <= g.nx; ++ii) {
            const double s = g.at(ii, jj);
            if (!(s > 0)) continue;
            const double x = -0.5 * g.width + ii * g.width / g.nx, y = -0.5 * g.length + jj * g.length / g.ny;
            const double gap = c.gap_min + options.depth - s / options.stiffness;
            Eigen::Vector3d ns = object->normal(f.origin + x * f.u + y * f.v + gap * f.n);
            if (ns.dot(f.n) > 0) ns = -ns;  // facing the pad
            nsum += s * ns;
          }
        const double norm = nsum.norm();
        const double cosang = norm > 0 ? std::clamp(-nsum.dot(f.n) / norm, -1.0, 1.0) : 0.0;
        const double sin2 = cosang > 0 ? 1 - cosang * cosang : 1.0;
        sum += sin2 * 0.25 * pad.width * pad.width;
      }
    }
    e.g0 = gaps[0];
    e.g1 = gaps[1];
    sum += (gaps[0] - gaps[1]) * (gaps[0] - gaps[1]);
    // The two contact forces collinear: the line between the pressure centroids along y.
    const Eigen::Vector3d y = X.linear().col(1), dc = C[1] - C[0];
    sum += (dc - dc.dot(y) * y).squaredNorm();
    e.residual_sq = sum;
    e.width = probe - gaps[0] - gaps[1];
    const double w = 0.5 * pad.width;
    const double reg = d[0] * d[0] + d[1] * d[1] + d[2] * d[2] +
                       w * w * (d[3] * d[3] + d[4] * d[4] + d[5] * d[5]);
    e.objective = sum + options.centring_weight * centring + options.regularization * reg;
    return e;
  }
};

double objective_cb(unsigned n, const double* x, double* grad, void* data) {
  (void)n;
  (void)grad;
  return static_cast<Problem*>(data)->evaluate(x).objective;
}

struct ConstraintData {
  Problem* problem;
  int which;  // 0 clearance, 1 stroke max, 2 stroke min
};

double constraint_cb(unsigned n, const double* x, double* grad, void* data) {
  (void)n;
  (void)grad;
  auto* c = static_cast<ConstraintData*>(data);
  Problem& p = *c->problem;
  const Eval e = p.evaluate(x);
  if (c->which == 1) return e.width - p.options.stroke_max;
  return p.options.stroke_min - e.width;
}

}  // namespace

HandFitResult fit_hand(const Eigen::Isometry3d& X_OG, double probe_opening, const PadSpec& pad,
                       const HandFitObject& object, const HandFitOptions& options) {
  if (!X_OG.matrix().allFinite()) throw std::invalid_argument("fit_hand: non-finite pose X_OG");
  if (!(probe_opening > 0) || !std::isfinite(probe_opening))
    throw std::invalid_argument("fit_hand: probe opening must be > 0, got " + num(probe_opening));
  if (!(pad.width > 0) || !(pad.length > 0) || !std::isfinite(pad.width) || !std::isfinite(pad.length))
    throw std::invalid_argument("fit_hand: pad width and length must be > 0, got " + num(pad.width) +
                                " x " + num(pad.length));
  if (!object.press) throw std::invalid_argument("fit_hand: the object has no press callback");
  if (!(options.depth > 0) || !(options.stiffness > 0))
    throw std::invalid_argument("fit_hand: depth and stiffness must be > 0");
  if (!(options.max_translation >= 0) || !(options.max_rotation >= 0) || options.max_evaluations < 1 ||
      !(options.depth_tolerance > 0) || !(options.tolerance > 0) || !(options.stroke_max > options.stroke_min))
    throw std::invalid_argument("fit_hand: bad options (bounds >= 0, max_evaluations >= 1, "
                                "depth_tolerance > 0, stroke_max > stroke_min)");

  // The clearance callback, asked again only for another pose or opening: the fit asks for the
  // same one twice when the final centring step is kept (its check, then the result's). The
  // callback is a function of its arguments, so the repeat is the same number; the arguments
  // are compared bit for bit.
  struct {
    bool have = false;
    Eigen::Matrix4d X;
    double opening = 0.0, value = 0.0;
  } last_clearance;
  const auto clearance = [&](const Eigen::Isometry3d& X, double opening) {
    if (last_clearance.have && std::memcmp(&opening, &last_clearance.opening, sizeof opening) == 0 &&
        std::memcmp(X.matrix().data(), last_clearance.X.data(), sizeof(double) * 16) == 0)
      return last_clearance.value;
    const double c = object.clearance(X, opening);
    last_clearance.have = true;
    last_clearance.X = X.matrix();
    last_clearance.opening = opening;
    last_clearance.value = c;
    return c;
  };

  Problem p;
  p.X0 = X_OG;
  p.probe = probe_opening;
  p.pad = pad;
  p.object = &object;
  p.options = options;
  HandFitResult out;
  double x[6] = {0, 0, 0, 0, 0, 0};
  Eval e0 = p.evaluate(x);
  out.initial_residual = std::sqrt(e0.residual_sq);
  if (!e0.contact) {
    out.X_OG = X_OG;
    out.residual = out.initial_residual;
    out.iterations = p.evaluations;
    out.gap0 = e0.g0;
    out.gap1 = e0.g1;
    out.contact_width = e0.width;
    out.reason = "a pad makes no contact at the candidate pose";
    return out;
  }
  // Centre the object between the pads first: moving G by t along y brings pad 0 t closer.
  x[1] = std::clamp(0.5 * (e0.g0 - e0.g1), -options.max_translation, options.max_translation);
  if (object.clearance) {
    const Eval ec = p.evaluate(x);
    p.clearance0 = clearance(apply(X_OG, x), std::clamp(ec.width, options.stroke_min, options.stroke_max));
    if (p.clearance0 < options.min_clearance) {
      // The centred pose is blocked: fall back to the candidate pose itself.
      x[1] = 0;
      p.clearance0 = clearance(X_OG, std::clamp(e0.width, options.stroke_min, options.stroke_max));
    }
    std::copy(x, x + 6, p.x_start);
  }

  std::vector<double> xs(x, x + 6), lb(6), ub(6);
  for (int i = 0; i < 3; ++i) {
    lb[i] = -options.max_translation;
    ub[i] = options.max_translation;
    lb[i + 3] = -options.max_rotation;
    ub[i + 3] = options.max_rotation;
  }
  nlopt::opt opt(nlopt::LN_COBYLA, 6);
  opt.set_lower_bounds(lb);
  opt.set_upper_bounds(ub);
  opt.set_min_objective(objective_cb, &p);
  ConstraintData cd[3] = {{&p, 0}, {&p, 1}, {&p, 2}};  // [0] unused: clearance is by projection
  opt.add_inequality_constraint(constraint_cb, &cd[1], 1e-6);
  opt.add_inequality_constraint(constraint_cb, &cd[2], 1e-6);
  opt.set_maxeval(options.max_evaluations);
  opt.set_xtol_abs(1e-5);
  opt.set_ftol_abs(1e-12);
  std::vector<double> step(6);
  for (int i = 0; i < 3; ++i) {
    step[i] = std::max(1e-4, 0.25 * options.max_translation);
    step[i + 3] = std::max(1e-3, 0.25 * options.max_rotation);
  }
  opt.set_initial_step(step);
  double fmin = 0;
  nlopt::result r = nlopt::FAILURE;
  try {
    r = opt.optimize(xs, fmin);
  } catch (const nlopt::roundoff_limited&) {
    r = nlopt::ROUNDOFF_LIMITED;
  } catch (const std::exception& ex) {
    out.reason = std::string("optimizer failed: ") + ex.what();
  }
  out.nlopt_result = static_cast<int>(r);
  // Finish with the analytic centring step along y (the depth mismatch is what matters most;
  // moving G by t along y changes g0 by -t and g1 by +t exactly). It leaves the clearance
  // budget, so the clearance is measured again at the centred pose; kept when it lowers the
  // mismatch and keeps the palm and fingers clear.
  {
    double xb[6];
    p.project(xs.data(), xb);
    p.bounded = false;
    const Eval eb = p.evaluate(xb);
    double xc[6];
    std::copy(xb, xb + 6, xc);
    xc[1] = std::clamp(xc[1] + 0.5 * (eb.g0 - eb.g1), -options.max_translation, options.max_translation);
    const Eval ec = p.evaluate(xc);
    bool ok = ec.contact && std::abs(ec.g0 - ec.g1) < std::abs(eb.g0 - eb.g1);
    if (ok && object.clearance)
      ok = clearance(apply(X_OG, xc), std::clamp(ec.width, options.stroke_min, options.stroke_max)) >=
           options.min_clearance;
    xs.assign(ok ? xc : xb, (ok ? xc : xb) + 6);
  }
  const Eval ef = p.evaluate(xs.data());  // xs is final: no projection any more
  out.X_OG = apply(X_OG, xs.data());
  out.residual = std::sqrt(ef.residual_sq);
  out.gap0 = ef.g0;
  out.gap1 = ef.g1;
  out.contact_width = ef.width;
  out.clearance = NAN;
  if (object.clearance && ef.contact) {
    const double w = std::clamp(ef.width, options.stroke_min, options.stroke_max);
    out.clearance = clearance(out.X_OG, w);
  }
  out.iterations = p.evaluations;
  if (!out.reason.empty()) return out;
  out.depth_mismatch = std::abs(ef.g0 - ef.g1);
  const bool optimizer_done = r == nlopt::SUCCESS || r == nlopt::FTOL_REACHED || r == nlopt::XTOL_REACHED ||
                              r == nlopt::STOPVAL_REACHED;
  if (!ef.contact) {
    out.reason = "a pad lost contact during the fit";
  } else if (ef.width > options.stroke_max || ef.width < options.stroke_min) {
    out.reason = "contact width " + num(ef.width * 1e3) + " mm outside the stroke";
  } else if (object.clearance && out.clearance < options.min_clearance - 1e-6) {
    out.reason = "no pose within the bounds keeps the palm and fingers clear (clearance " +
                 num(out.clearance * 1e3) + " mm)";
  } else if (out.depth_mismatch > options.depth_tolerance) {
    out.reason = "the pads cannot seat at the same depth: " + num(out.depth_mismatch * 1e3) +
                 " mm apart (tolerance " + num(options.depth_tolerance * 1e3) + " mm)";
  } else if (!ef.inside) {
    out.reason = "a contact's pressure centre lies within 10 % of its pad's edge";
  } else if (!optimizer_done && out.residual > options.tolerance) {
    out.reason = "the optimizer did not converge in " + std::to_string(out.iterations) +
                 " evaluations (nlopt result " + std::to_string(out.nlopt_result) + "); residual " +
                 num(out.residual * 1e3) + " mm";
  } else {
    out.converged = true;
  }
  return out;
}

}  // namespace quadgrasp
