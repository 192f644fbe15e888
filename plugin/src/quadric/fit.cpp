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

// Exponents of the fitted monomials p = [x^2 y^2 z^2 xy yz zx x y z 1].
constexpr int kExp[10][3] = {{2, 0, 0}, {0, 2, 0}, {0, 0, 2}, {1, 1, 0}, {0, 1, 1},
                             {1, 0, 1}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0, 0, 0}};

struct Tables {
  int M[10][10];  // moment index of p_i p_j
  // N_ij = sum over terms of coef * moment[idx].
  struct Term {
    int idx;
    double coef;
  };
  std::array<std::array<std::array<Term, 3>, 9>, 9> N{};
  int nterms[9][9] = {};
  Tables() {
    for (int i = 0; i < 10; ++i)
      for (int j = 0; j < 10; ++j)
        M[i][j] = moment_index(kExp[i][0] + kExp[j][0], kExp[i][1] + kExp[j][1],
                               kExp[i][2] + kExp[j][2]);
    for (int i = 0; i < 9; ++i)
      for (int j = 0; j < 9; ++j)
        for (int d = 0; d < 3; ++d) {
          const int ei = kExp[i][d], ej = kExp[j][d];
          if (ei == 0 || ej == 0) continue;
          int e[3];
          for (int k = 0; k < 3; ++k) e[k] = kExp[i][k] + kExp[j][k];
          e[d] -= 2;
          N[i][j][nterms[i][j]++] = {moment_index(e[0], e[1], e[2]), double(ei * ej)};
        }
  }
};

const Tables& tables() {
  static const Tables t;
  return t;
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

  // Normalised moments: about the centroid, coordinates divided by s, divided by the area.
  const Moments c = moments.shifted(r.centroid);
  std::array<double, kNumMoments> mu;
  {
    double inv[5] = {1.0, 1.0 / s, 1.0 / (s * s), 1.0 / (s * s * s), 1.0 / (s * s * s * s)};
    int n = 0;
    for (int d = 0; d <= 4; ++d) {
      const int count = (d + 1) * (d + 2) / 2;
      for (int k = 0; k < count; ++k, ++n) mu[n] = c.m[n] * inv[d] / area;
    }
  }
  const Tables& t = tables();
  using Mat9 = Eigen::Matrix<double, 9, 9>;
  using Vec9 = Eigen::Matrix<double, 9, 1>;
  Mat9 Mr, Nr;
  Vec9 mq;
  for (int i = 0; i < 9; ++i) mq(i) = mu[t.M[i][9]];
  for (int i = 0; i < 9; ++i)
    for (int j = i; j < 9; ++j) {
      // Eliminating the constant coefficient: c = -mq . b, M' = Mqq - mq mq^T (mu[0] = 1).
      Mr(i, j) = Mr(j, i) = mu[t.M[i][j]] - mq(i) * mq(j);
      double v = 0;
      for (int k = 0; k < t.nterms[i][j]; ++k) v += t.N[i][j][k].coef * mu[t.N[i][j][k].idx];
      Nr(i, j) = Nr(j, i) = v;
    }
  const double ridge = options.ridge * (Nr.trace() / 9.0);
  Mr.diagonal().array() += ridge;
  Nr.diagonal().array() += ridge;
  Eigen::LLT<Mat9> llt(Nr);
  if (llt.info() != Eigen::Success) return r;
  // C = L^-1 M' L^-T, symmetric.
  Mat9 C = llt.matrixL().solve(Mr);
  C = llt.matrixL().solve(C.transpose()).eval();
  C = 0.5 * (C + C.transpose()).eval();
  Eigen::SelfAdjointEigenSolver<Mat9> es(
      C, options.want_quadric ? Eigen::ComputeEigenvectors : Eigen::EigenvaluesOnly);
  if (es.info() != Eigen::Success) return r;
  const double lambda = std::max(0.0, es.eigenvalues()(0));
  r.mean_sq_distance = lambda * ms;
  r.rms_distance = std::sqrt(r.mean_sq_distance);
  r.ok = true;
  if (!options.want_quadric) return r;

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
  const double cn = -mq.dot(bvec);
  // Scaled frame: u = (x - o)/s, f_n(u) = u^T An u + bn.u + cn. World: f(x) = s * f_n(u), so
  // that |grad_x f| = |grad_u f_n| has unit mean square over the surface.
  Eigen::Matrix3d An;
  An << bvec(0), bvec(3) / 2, bvec(5) / 2, bvec(3) / 2, bvec(1), bvec(4) / 2, bvec(5) / 2,
      bvec(4) / 2, bvec(2);
  const Eigen::Vector3d bn(bvec(6), bvec(7), bvec(8));
  const Eigen::Vector3d& o = r.centroid;
  Quadric q;
  q.A = An / s;
  q.b = bn - 2.0 * q.A * o;
  q.c = s * cn - bn.dot(o) + o.dot(q.A * o);
  r.quadric = q;
  return r;
}

}  // namespace quadgrasp
