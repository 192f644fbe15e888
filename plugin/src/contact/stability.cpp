// Stage 7b: Q = min over unit u of the grasp wrench space's support function h(u).
//
// h is convex and positively homogeneous, but its minimum over the sphere is not a convex
// problem, so the search is global-by-seeding, local-by-Newton:
//  1. h at the 728 directions {-1, 0, 1}^6 \ {0} (normalised), a fixed, well-spread set;
//  2. from the best of them that are mutually more than ~37 degrees apart (up to kStarts),
//     Riemannian Newton on the sphere for a smoothed h_tau (softplus for max(0, .), and
//     sqrt(|M^T u|^2 + tau^2) for the norm; h <= h_tau <= h + N tau (log 2 + mu)), with tau
//     lowered from 1e-2 S to 1e-11 S (S the largest contact wrench scale); a level ends when
//     the step's predicted decrease is below what phi resolves (1e-15 S), or at a failed line
//     search;
//  3. Q = the smallest exact h over the seeds and the end points. Every candidate's h is an
//     upper bound of the true minimum, so Q never under-reports a local result.
// Deterministic: no randomness, fixed iteration limits.
#include "contact/stability.hpp"

#include "contact/validate.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace quadgrasp {

namespace {

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Mat64 = Eigen::Matrix<double, 6, 4>;

constexpr int kStarts = 4;
constexpr double kClosureTol = 1e-7;  // relative to the wrench scale S

// Columns: w0 (pure normal wrench), then M's three columns (t1, t2, tau_n / e_n).
Mat64 contact_matrix(const SoftContact& c, const Eigen::Vector3d& com, double rho) {
  const Eigen::Vector3d& n = c.normal;
  const Eigen::Vector3d helper =
      std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d t1 = n.cross(helper).normalized();
  const Eigen::Vector3d t2 = n.cross(t1);
  const Eigen::Vector3d r = c.point - com;
  Mat64 B;
  B.col(0) << rho * n, r.cross(n);
  B.col(1) << rho * t1, r.cross(t1);
  B.col(2) << rho * t2, r.cross(t2);
  B.col(3) << Eigen::Vector3d::Zero(), c.e_n * n;
  return B;
}

double support(const std::vector<Mat64>& B, double mu, const Vec6& u) {
  double h = 0.0;
  for (const Mat64& b : B) {
    const Eigen::Vector4d y = b.transpose() * u;
    h += std::max(0.0, y(0) + mu * y.tail<3>().norm());
  }
  return h;
}

// Smoothed support, its gradient and Hessian (in R^6).
double smoothed(const std::vector<Mat64>& B, double mu, double tau, const Vec6& u, Vec6* grad,
                Mat6* hess) {
  double phi = 0.0;
  if (grad) grad->setZero();
  if (hess) hess->setZero();
  for (const Mat64& b : B) {
    const Eigen::Vector4d y = b.transpose() * u;
    const Eigen::Vector3d yt = y.tail<3>();
    const double q = std::sqrt(yt.squaredNorm() + tau * tau);
    const double g = y(0) + mu * q;
    const double z = g / tau;
    // softplus and its derivatives, overflow-free. e = exp(-|z|), one call; far from the kink
    // (|z| >= 746, common at small tau) it is exactly 0, and libm's underflow path is slow.
    const double e = std::abs(z) < 746.0 ? std::exp(-std::abs(z)) : 0.0;
    const double sp = std::max(g, 0.0) + tau * std::log1p(e);
    phi += sp;
    if (!grad) continue;
    const double sig = z >= 0 ? 1.0 / (1.0 + e) : e / (1.0 + e);
    const auto M = b.rightCols<3>();
    const Vec6 My = M * yt;
    const Vec6 dg = b.col(0) + mu * My / q;
    *grad += sig * dg;
    if (hess)
      *hess += (sig * (1.0 - sig) / tau) * dg * dg.transpose() +
               sig * mu * (M * M.transpose() / q - My * My.transpose() / (q * q * q));
  }
  return phi;
}

// An orthonormal basis (6x5) of the tangent space at unit u: the five columns other than the
// first of the Householder reflection I - beta v v^T (v = u + sign(u_0) e_0), which maps e_0
// to -sign(u_0) u. Written out: Eigen's QR of the 6x1 u builds the whole 6x6 Q.
Eigen::Matrix<double, 6, 5> tangent_basis(const Vec6& u) {
  Vec6 v = u;
  v(0) += u(0) >= 0 ? 1.0 : -1.0;
  const double beta = 2.0 / v.squaredNorm();
  Eigen::Matrix<double, 6, 5> T = -beta * v * v.tail<5>().transpose();
  T.bottomRows<5>().diagonal().array() += 1.0;
  return T;
}

using Vec5 = Eigen::Matrix<double, 5, 1>;
using Mat5 = Eigen::Matrix<double, 5, 5>;

// The Newton step -(Hb + shift)^-1 gb on the tangent space, the shift lifting the spectrum to
// at least 1e-10 of its top; `saddle` when the most negative curvature is below -1e-8 phi, and
// then `escape` is the unit direction of most negative curvature, pointing downhill.
// Most iterations meet a well-conditioned positive definite Hb: a Cholesky factorisation of
// Hb - 1e-10 trace(Hb) I proves that (lambda_min > 1e-10 trace >= 1e-10 lambda_max, so no
// shift and no saddle) and a second one of Hb solves for the step: the same step as the
// eigen-decomposition gives, to rounding, for a fraction of its cost. Otherwise the
// eigen-decomposition decides.
struct NewtonStep {
  Vec5 step;
  bool saddle = false;
  Vec5 escape;
};
NewtonStep newton_step(const Mat5& Hb, const Vec5& gb, double phi) {
  NewtonStep out;
  const double trace = Hb.trace();
  if (trace > 0) {
    Mat5 shifted = Hb;
    shifted.diagonal().array() -= 1e-10 * trace;
    if (Eigen::LLT<Mat5>(shifted).info() == Eigen::Success) {
      const Eigen::LLT<Mat5> llt(Hb);
      if (llt.info() == Eigen::Success) {
        out.step = -llt.solve(gb);
        return out;
      }
    }
  }
  Eigen::SelfAdjointEigenSolver<Mat5> es(Hb);
  const double lmin = es.eigenvalues()(0), lmax = std::max(es.eigenvalues()(4), 1e-300);
  // Negative curvature: a saddle (symmetric seeds sit exactly on some, e.g. pure torsion
  // about an antipodal grasp axis) must be left along the most negative direction.
  out.saddle = lmin < -1e-8 * std::max(phi, 1e-300);
  const double shift = lmin < 1e-10 * lmax ? (1e-10 * lmax - lmin) : 0.0;
  out.step = -(es.eigenvectors() *
               ((es.eigenvectors().transpose() * gb).array() / (es.eigenvalues().array() + shift))
                   .matrix());
  if (out.saddle) {
    out.escape = es.eigenvectors().col(0);
    if (out.escape.dot(gb) > 0) out.escape = -out.escape;
  }
  return out;
}

Vec6 local_minimise(const std::vector<Mat64>& B, double mu, double scale, Vec6 u) {
  // tau = 1e-2, 1e-4, ..., 1e-10, 1e-11 times the scale
  for (double tau = 1e-2 * scale; tau >= 0.99e-11 * scale;
       tau *= (tau > 2e-10 * scale ? 0.01 : 0.1)) {
    for (int it = 0; it < 60; ++it) {
      Vec6 grad;
      Mat6 hess;
      const double phi = smoothed(B, mu, tau, u, &grad, &hess);
      const Eigen::Matrix<double, 6, 5> T = tangent_basis(u);
      const Vec5 gb = T.transpose() * grad;
      Mat5 Hb = T.transpose() * hess * T;
      Hb.diagonal().array() -= u.dot(grad);
      const NewtonStep ns = newton_step(Hb, gb, phi);
      if (gb.norm() <= 1e-13 * scale && !ns.saddle) break;
      // Converged to what phi can resolve: the model's decrease gb^T (Hb + shift)^-1 gb / 2 is
      // below its rounding (a few 1e-16 S for a handful of contacts); a line search could only
      // take steps that rounding happens to favour.
      if (!ns.saddle && -0.5 * gb.dot(ns.step) <= 1e-15 * scale) break;
      Vec5 step = ns.step;
      if (ns.saddle) step += 0.05 * ns.escape;
      if (step.norm() > 0.3) step *= 0.3 / step.norm();
      double alpha = 1.0;
      bool moved = false;
      for (int ls = 0; ls < 40; ++ls, alpha *= 0.5) {
        const Vec6 cand = (u + T * (alpha * step)).normalized();
        if (smoothed(B, mu, tau, cand, nullptr, nullptr) < phi) {
          u = cand;
          moved = true;
          break;
        }
      }
      if (!moved || alpha * step.norm() < 1e-15) break;
    }
  }
  return u;
}

void validate(const std::vector<SoftContact>& contacts, const Eigen::Vector3d& com, double rho,
              double mu) {
  using namespace contact_detail;
  if (!(mu >= 0.0) || !std::isfinite(mu))
    throw std::invalid_argument("stability_index: mu (friction) must be >= 0 and finite, got " +
                                fmt(mu));
  require_positive("stability_index: rho", rho);
  require_finite("stability_index: com", com);
  for (std::size_t i = 0; i < contacts.size(); ++i) {
    const std::string name = "stability_index: contacts[" + std::to_string(i) + "]";
    require_finite(name + ".point", contacts[i].point);
    require_unit(name + ".normal", contacts[i].normal);
    require_non_negative(name + ".e_n", contacts[i].e_n);
  }
}

}  // namespace

double wrench_space_support(const std::vector<SoftContact>& contacts, const Eigen::Vector3d& com,
                            double rho, double mu, const Eigen::Matrix<double, 6, 1>& u) {
  std::vector<Mat64> B;
  B.reserve(contacts.size());
  for (const SoftContact& c : contacts) B.push_back(contact_matrix(c, com, rho));
  return support(B, mu, u);
}

StabilityResult stability_index(const std::vector<SoftContact>& contacts,
                                const Eigen::Vector3d& com, double rho, double mu) {
  validate(contacts, com, rho, mu);
  StabilityResult out;
  for (const SoftContact& c : contacts) out.mu_sum_e_n += mu * c.e_n;
  if (contacts.empty()) return out;

  std::vector<Mat64> B;
  B.reserve(contacts.size());
  double scale = 0.0;
  for (const SoftContact& c : contacts) {
    B.push_back(contact_matrix(c, com, rho));
    scale = std::max(scale, B.back().col(0).norm() + mu * B.back().rightCols<3>().norm());
  }

  // 1. Seeds: {-1, 0, 1}^6 \ {0}.
  static const std::vector<Vec6> seeds = [] {
    std::vector<Vec6> s;
    for (int code = 0; code < 729; ++code) {
      Vec6 v;
      int c = code;
      for (int k = 0; k < 6; ++k, c /= 3) v(k) = static_cast<double>(c % 3) - 1.0;
      if (v.squaredNorm() > 0) s.push_back(v.normalized());
    }
    return s;
  }();
  std::vector<std::pair<double, int>> ranked(seeds.size());
  for (std::size_t i = 0; i < seeds.size(); ++i)
    ranked[i] = {support(B, mu, seeds[i]), static_cast<int>(i)};
  // (h, index) is a total order, and only its head is needed: sort the first 64 and the rest
  // only if the search for distinct starts gets that far (the same order as a full sort).
  std::size_t sorted = std::min<std::size_t>(64, ranked.size());
  std::partial_sort(ranked.begin(), ranked.begin() + sorted, ranked.end());

  double best = ranked[0].first;
  Vec6 best_u = seeds[ranked[0].second];
  // 2. Local searches from the best mutually distinct seeds.
  std::vector<Vec6> starts;
  for (std::size_t r = 0; r < ranked.size(); ++r) {
    if (static_cast<int>(starts.size()) >= kStarts) break;
    if (r == sorted) {
      std::sort(ranked.begin() + sorted, ranked.end());
      sorted = ranked.size();
    }
    const Vec6& s = seeds[ranked[r].second];
    bool distinct = true;
    for (const Vec6& t : starts) distinct = distinct && s.dot(t) < 0.8;
    if (distinct) starts.push_back(s);
  }
  if (best > kClosureTol * scale) {
    for (const Vec6& s : starts) {
      const Vec6 u = local_minimise(B, mu, scale, s);
      ++out.local_searches;
      const double h = support(B, mu, u);
      if (h < best) {
        best = h;
        best_u = u;
      }
    }
  }
  out.direction = best_u;
  out.force_closure = best > kClosureTol * scale;
  out.q = out.force_closure ? best : 0.0;
  return out;
}

}  // namespace quadgrasp
