#include "quadric/fit.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <cmath>

namespace quadgrasp {

std::array<double, 10> Quadric::coefficients() const {
  return {A(0, 0), A(1, 1), A(2, 2), 2 * A(0, 1), 2 * A(1, 2), 2 * A(0, 2), b.x(), b.y(), b.z(), c};
}

Quadric Quadric::from_coefficients(const std::array<double, 10>& a) {
  Quadric q;
  q.A << a[0], a[3] / 2, a[5] / 2, a[3] / 2, a[1], a[4] / 2, a[5] / 2, a[4] / 2, a[2];
  q.b = Eigen::Vector3d(a[6], a[7], a[8]);
  q.c = a[9];
  return q;
}

double Quadric::sampson_distance(const Eigen::Vector3d& x) const {
  const double g = gradient(x).norm();
  const double f = value(x);
  return g > 0 ? std::abs(f) / g : (f == 0 ? 0.0 : HUGE_VAL);
}

double Quadric::distance(const Eigen::Vector3d& x) const {
  const Eigen::Vector3d g = gradient(x);
  const double gn = g.norm();
  const double f = value(x);
  if (f == 0) return 0.0;
  if (!(gn > 0)) return HUGE_VAL;
  const Eigen::Vector3d n = g / gn;
  // f(x + t n) = f + t gn + t^2 n^T A n.
  const double qa = n.dot(A * n), qb = gn, qc = f;
  if (std::abs(qa) < 1e-300) return std::abs(qc / qb);
  const double disc = qb * qb - 4 * qa * qc;
  if (disc < 0) return std::abs(f) / gn;
  // Numerically stable roots; return the one of smaller magnitude.
  const double s = std::sqrt(disc);
  const double qq = -0.5 * (qb + std::copysign(s, qb));
  const double t1 = qq / qa, t2 = qc / qq;
  return std::min(std::abs(t1), std::abs(t2));
}

namespace {

#include "quadric/taubin_matrices.inc"

#include "quadric/ldlt9.inc"

// Smallest eigenvalue of (M, N) by inverse iteration, certified: the iterate's quotient theta
// (`rho` below) is an upper bound, and M - theta (1 - tol) N positive definite proves the lower
// bound. Returns false (the caller falls back to solve_pencil) when it cannot
// certify within 24 iterations.
bool smallest_pencil_eigenvalue_fast(const double (&M)[9][9], const double (&N)[9][9],
                                     const double* start, double* out, double* vec) {
  constexpr double tol = 1e-4;       // relative, on the mean squared distance
  constexpr double abs_tol = 1e-10;  // absolute, in units of s^2 (an RMS of 1e-5 extents)
  double L[9][9], D[9];
  if (!ldlt9(M, L, D)) return false;
  double x[9] = {1, 1, 1, 0.5, 0.5, 0.5, 0.25, 0.25, 0.25}, y[9];
  if (start)
    for (int i = 0; i < 9; ++i) x[i] = start[i];
  // Each step: t = N x, y = M^-1 t. theta = (x.t) / (y.t) is an upper bound of the smallest
  // eigenvalue (1/theta is a Rayleigh quotient of the pencil (M^-1, N^-1), whose largest
  // eigenvalue is 1/lambda_min) and converges to it as x does.
  double rho = HUGE_VAL;
  for (int it = 0; it < 24; ++it) {
    double t[9];
    for (int i = 0; i < 9; ++i) {
      double v = 0;
      for (int j = 0; j < 9; ++j) v += N[i][j] * x[j];
      t[i] = v;
    }
    ldlt9_solve(L, D, t, y);  // M y = t
    double xt = 0, yt = 0, nrm = 0;
    for (int i = 0; i < 9; ++i) {
      xt += x[i] * t[i];
      yt += y[i] * t[i];
      nrm += y[i] * y[i];
    }
    if (!(yt > 0) || !(nrm > 0)) return false;
    const double r = xt / yt;
    nrm = 1.0 / std::sqrt(nrm);
    for (int i = 0; i < 9; ++i) x[i] = y[i] * nrm;
    const bool settled = it >= 1 && std::abs(rho - r) <= 0.1 * (tol * r + abs_tol);
    rho = r;
    if (settled) break;
  }
  // lambda_min >= 0 (M is positive semi-definite), so an upper bound below abs_tol is certified
  // absolutely. This is the common case on planar and exactly-quadric regions, where a whole
  // family of quadrics fits and inverse iteration converges slowly in relative terms.
  if (rho >= 0 && rho <= abs_tol) {
    *out = rho;
    if (vec)
      for (int i = 0; i < 9; ++i) vec[i] = x[i];
    return true;
  }
  if (!(rho >= 0) || !std::isfinite(rho)) return false;
  double S[9][9];
  const double sigma = rho * (1 - tol);
  for (int i = 0; i < 9; ++i)
    for (int j = 0; j < 9; ++j) S[i][j] = M[i][j] - sigma * N[i][j];
  if (!ldlt9(S, L, D)) return false;
  *out = rho;
  if (vec)
    for (int i = 0; i < 9; ++i) vec[i] = x[i];
  return true;
}

using Mat9 = Eigen::Matrix<double, 9, 9>;

// The pencil (M, N), N positive definite, reduced to a standard symmetric problem with Eigen:
// N = L L^T, C = L^-1 M L^-T. The fallback of the certified iteration, the error-only path when
// FitOptions::certified_iteration is off, and the full fit (with eigenvectors). Returns false
// when N is not positive definite or the solver fails.
bool solve_pencil(const double (&M)[9][9], const double (&N)[9][9], bool vectors,
                  Eigen::LLT<Mat9>* llt, Eigen::SelfAdjointEigenSolver<Mat9>* es) {
  Mat9 Mr, Nr;
  for (int i = 0; i < 9; ++i)
    for (int j = 0; j < 9; ++j) {
      Mr(i, j) = M[i][j];
      Nr(i, j) = N[i][j];
    }
  llt->compute(Nr);
  if (llt->info() != Eigen::Success) return false;
  Mat9 C = llt->matrixL().solve(Mr);
  C = llt->matrixL().solve(C.transpose()).eval();
  C = 0.5 * (C + C.transpose()).eval();
  es->compute(C, vectors ? Eigen::ComputeEigenvectors : Eigen::EigenvaluesOnly);
  return es->info() == Eigen::Success;
}

}  // namespace

FitResult fit_taubin(const Moments& moments, const FitOptions& options) {
  FitResult r;
  const double area = moments.area();
  if (!(area > 0) || !std::isfinite(area)) return r;
  r.centroid = moments.centroid();
  const double ms = moments.mean_sq_radius();
  if (!(ms > 0) || !std::isfinite(ms)) return r;
  const double s = std::sqrt(ms);
  r.extent = s;

  // Normalised moments about a reference point o near the centroid (Taubin's fit is
  // invariant under translation; o = the moments' own origin when it is within one RMS radius
  // of the centroid, which saves a shift), coordinates divided by s, divided by the area.
  const bool near = (r.centroid - moments.origin).squaredNorm() <= ms;
  const Moments shifted_copy = near ? Moments{} : moments.shifted(r.centroid);
  const Moments& c = near ? moments : shifted_copy;
  const Eigen::Vector3d o = c.origin;
  std::array<double, kNumMoments> mu;
  {
    double inv[5] = {1.0, 1.0 / s, 1.0 / (s * s), 1.0 / (s * s * s), 1.0 / (s * s * s * s)};
    int n = 0;
    for (int d = 0; d <= 4; ++d) {
      const int count = (d + 1) * (d + 2) / 2;
      const double f = inv[d] / area;
      for (int k = 0; k < count; ++k, ++n) mu[n] = c.m[n] * f;
    }
  }
  double mq[9], Ma[9][9], Na[9][9];
  taubin_matrices(mu.data(), Ma, Na, mq);
  double trace = 0;
  for (int i = 0; i < 9; ++i) trace += Na[i][i];
  const double ridge = options.ridge * (trace / 9.0);
  for (int i = 0; i < 9; ++i) {
    Ma[i][i] += ridge;
    Na[i][i] += ridge;
  }
  if (!options.want_quadric) {
    double lambda;
    // Warm start from a previous solution in a frame with the same origin: u scales by
    // k = s / s0, so the quadratic coefficients scale by k^2 and the linear ones by k.
    double start[9];
    const double* sp = nullptr;
    const TaubinVector* w = options.warm_start;
    if (w && w->valid && w->origin == o && w->scale > 0) {
      const double k = s / w->scale;
      for (int i = 0; i < 6; ++i) start[i] = w->b[i] * k * k;
      for (int i = 6; i < 9; ++i) start[i] = w->b[i] * k;
      sp = start;
    }
    double vec[9];
    const bool fast =
        options.certified_iteration && smallest_pencil_eigenvalue_fast(Ma, Na, sp, &lambda, vec);
    if (!fast) {
      Eigen::LLT<Mat9> llt;
      Eigen::SelfAdjointEigenSolver<Mat9> es;
      if (!solve_pencil(Ma, Na, false, &llt, &es)) return r;
      lambda = es.eigenvalues()(0);
    }
    if (options.vector_out) {
      options.vector_out->valid = fast;
      options.vector_out->origin = o;
      options.vector_out->scale = s;
      for (int i = 0; i < 9; ++i) options.vector_out->b[i] = vec[i];
    }
    r.mean_sq_distance = std::max(0.0, lambda) * ms;
    r.rms_distance = std::sqrt(r.mean_sq_distance);
    r.ok = true;
    return r;
  }
  using Vec9 = Eigen::Matrix<double, 9, 1>;
  Eigen::LLT<Mat9> llt;
  Eigen::SelfAdjointEigenSolver<Mat9> es;
  if (!solve_pencil(Ma, Na, true, &llt, &es)) return r;
  Mat9 Mr, Nr;  // for the exact quotient below
  for (int i = 0; i < 9; ++i)
    for (int j = 0; j < 9; ++j) {
      Mr(i, j) = Ma[i][j];
      Nr(i, j) = Na[i][j];
    }
  r.mean_sq_distance = std::max(0.0, es.eigenvalues()(0)) * ms;
  r.rms_distance = std::sqrt(r.mean_sq_distance);
  r.ok = true;

  // b = L^-T y, normalised so that mean |grad f|^2 = b^T N b = 1 (in scaled units).
  Vec9 bvec = llt.matrixU().solve(es.eigenvectors().col(0));
  bvec /= std::sqrt(std::max(1e-300, bvec.dot(Nr * bvec)));
  // The ridge biases the eigenvalue by about ridge*|b|^2; report the exact quotient instead.
  {
    const double num = bvec.dot(Mr * bvec) - ridge * bvec.squaredNorm();
    const double den = bvec.dot(Nr * bvec) - ridge * bvec.squaredNorm();
    if (den > 0) {
      r.mean_sq_distance = std::max(0.0, num / den) * ms;
      r.rms_distance = std::sqrt(r.mean_sq_distance);
    }
  }
  double cn = 0;
  for (int i = 0; i < 9; ++i) cn -= mq[i] * bvec(i);
  // Scaled frame: u = (x - o)/s, f_n(u) = u^T An u + bn.u + cn. World: f(x) = s * f_n(u), so
  // that |grad_x f| = |grad_u f_n| has unit mean square over the surface.
  Eigen::Matrix3d An;
  An << bvec(0), bvec(3) / 2, bvec(5) / 2, bvec(3) / 2, bvec(1), bvec(4) / 2, bvec(5) / 2,
      bvec(4) / 2, bvec(2);
  const Eigen::Vector3d bn(bvec(6), bvec(7), bvec(8));
  Quadric q;
  q.A = An / s;
  q.b = bn - 2.0 * q.A * o;
  q.c = s * cn - bn.dot(o) + o.dot(q.A * o);
  r.quadric = q;
  return r;
}

}  // namespace quadgrasp
