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
// bound. Returns false (the caller falls back to smallest_pencil_eigenvalue) when it cannot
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

// Smallest eigenvalue of the symmetric pencil (M, N), N positive definite, for n = 9: Cholesky
// N = L L^T, C = L^-1 M L^-T, Householder tridiagonalisation of C and implicit QL on the
// tridiagonal (eigenvalues only). Hand-written for the fixed size; the fallback of the certified
// iteration, and the error-only path when FitOptions::certified_iteration is off. Returns false
// when N is not positive definite.
bool smallest_pencil_eigenvalue(const double (&M)[9][9], const double (&N)[9][9], double* out) {
  constexpr int n = 9;
  double L[n][n] = {};
  for (int j = 0; j < n; ++j) {
    double d = N[j][j];
    for (int k = 0; k < j; ++k) d -= L[j][k] * L[j][k];
    if (!(d > 0)) return false;
    const double ljj = std::sqrt(d);
    L[j][j] = ljj;
    const double inv = 1.0 / ljj;
    for (int i = j + 1; i < n; ++i) {
      double v = N[i][j];
      for (int k = 0; k < j; ++k) v -= L[i][k] * L[j][k];
      L[i][j] = v * inv;
    }
  }
  // Y = L^-1 M (forward substitution per column), then C = L^-1 Y^T (C symmetric).
  double Y[n][n], C[n][n];
  for (int c = 0; c < n; ++c)
    for (int i = 0; i < n; ++i) {
      double v = M[i][c];
      for (int k = 0; k < i; ++k) v -= L[i][k] * Y[k][c];
      Y[i][c] = v / L[i][i];
    }
  for (int c = 0; c < n; ++c)
    for (int i = 0; i < n; ++i) {
      double v = Y[c][i];
      for (int k = 0; k < i; ++k) v -= L[i][k] * C[k][c];
      C[i][c] = v / L[i][i];
    }
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < i; ++j) C[i][j] = C[j][i] = 0.5 * (C[i][j] + C[j][i]);
  // Householder: C -> tridiagonal (d, e), e[i] couples i and i+1.
  double d[n], e[n];
  for (int k = 0; k < n - 2; ++k) {
    double norm2 = 0;
    for (int i = k + 1; i < n; ++i) norm2 += C[i][k] * C[i][k];
    const double x0 = C[k + 1][k];
    const double alpha = x0 > 0 ? -std::sqrt(norm2) : std::sqrt(norm2);
    double v[n] = {};
    for (int i = k + 1; i < n; ++i) v[i] = C[i][k];
    v[k + 1] -= alpha;
    double vn2 = 0;
    for (int i = k + 1; i < n; ++i) vn2 += v[i] * v[i];
    if (vn2 <= 1e-300) continue;
    const double vinv = 1.0 / std::sqrt(vn2);
    for (int i = k + 1; i < n; ++i) v[i] *= vinv;
    double p[n] = {}, K = 0;
    for (int i = k + 1; i < n; ++i) {
      double s = 0;
      for (int j = k + 1; j < n; ++j) s += C[i][j] * v[j];
      p[i] = s;
      K += v[i] * s;
    }
    double w[n] = {};
    for (int i = k + 1; i < n; ++i) w[i] = 2 * p[i] - 2 * K * v[i];
    for (int i = k + 1; i < n; ++i)
      for (int j = k + 1; j < n; ++j) C[i][j] -= v[i] * w[j] + w[i] * v[j];
    C[k + 1][k] = C[k][k + 1] = alpha;
    for (int i = k + 2; i < n; ++i) C[i][k] = C[k][i] = 0;
  }
  for (int i = 0; i < n; ++i) d[i] = C[i][i];
  for (int i = 0; i + 1 < n; ++i) e[i] = C[i + 1][i];
  e[n - 1] = 0;
  // Implicit QL with Wilkinson-like shifts (eigenvalues only).
  for (int l = 0; l < n; ++l) {
    int iter = 0, m;
    do {
      for (m = l; m < n - 1; ++m) {
        const double dd = std::abs(d[m]) + std::abs(d[m + 1]);
        if (std::abs(e[m]) <= 4e-16 * dd) break;
      }
      if (m != l) {
        if (++iter > 60) return false;
        double g = (d[l + 1] - d[l]) / (2.0 * e[l]);
        double r = std::sqrt(g * g + 1.0);
        g = d[m] - d[l] + e[l] / (g + (g >= 0 ? std::abs(r) : -std::abs(r)));
        double s = 1, c = 1, p = 0;
        int i;
        for (i = m - 1; i >= l; --i) {
          double f = s * e[i];
          const double b = c * e[i];
          r = std::sqrt(f * f + g * g);
          e[i + 1] = r;
          if (r == 0.0) {
            d[i + 1] -= p;
            e[m] = 0.0;
            break;
          }
          s = f / r;
          c = g / r;
          g = d[i + 1] - p;
          r = (d[i] - g) * s + 2.0 * c * b;
          p = s * r;
          d[i + 1] = g + p;
          g = c * r - b;
        }
        if (r == 0.0 && i >= l) continue;
        d[l] -= p;
        e[l] = g;
        e[m] = 0.0;
      }
    } while (m != l);
  }
  double mn = d[0];
  for (int i = 1; i < n; ++i) mn = std::min(mn, d[i]);
  *out = mn;
  return true;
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
    if (!fast && !smallest_pencil_eigenvalue(Ma, Na, &lambda)) return r;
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
  using Mat9 = Eigen::Matrix<double, 9, 9>;
  using Vec9 = Eigen::Matrix<double, 9, 1>;
  Mat9 Mr, Nr;
  for (int i = 0; i < 9; ++i)
    for (int j = 0; j < 9; ++j) {
      Mr(i, j) = Ma[i][j];
      Nr(i, j) = Na[i][j];
    }
  Eigen::LLT<Mat9> llt(Nr);
  if (llt.info() != Eigen::Success) return r;
  // C = L^-1 M' L^-T, symmetric.
  Mat9 C = llt.matrixL().solve(Mr);
  C = llt.matrixL().solve(C.transpose()).eval();
  C = 0.5 * (C + C.transpose()).eval();
  Eigen::SelfAdjointEigenSolver<Mat9> es(C, Eigen::ComputeEigenvectors);
  if (es.info() != Eigen::Success) return r;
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
