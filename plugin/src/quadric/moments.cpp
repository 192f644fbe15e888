#include "quadric/moments.hpp"

#include <Eigen/Geometry>

#include <cassert>

namespace quadgrasp {
namespace {

struct Exponent {
  int a, b, c;
};

// Monomials ordered by total degree, then lexicographically (a descending).
struct Table {
  std::array<Exponent, kNumMoments> exps{};
  int index[5][5][5];
  Table() {
    int n = 0;
    for (int a = 0; a < 5; ++a)
      for (int b = 0; b < 5; ++b)
        for (int c = 0; c < 5; ++c) index[a][b][c] = -1;
    for (int d = 0; d <= 4; ++d)
      for (int a = d; a >= 0; --a)
        for (int b = d - a; b >= 0; --b) {
          const int c = d - a - b;
          exps[n] = {a, b, c};
          index[a][b][c] = n++;
        }
    assert(n == kNumMoments);
  }
};

const Table& table() {
  static const Table t;
  return t;
}

// Adds w * monomials(p - origin) to m.
void accumulate(std::array<double, kNumMoments>& m, const Eigen::Vector3d& d, double w) {
  const Table& t = table();
  double px[5], py[5], pz[5];
  px[0] = py[0] = pz[0] = 1.0;
  for (int i = 1; i < 5; ++i) {
    px[i] = px[i - 1] * d.x();
    py[i] = py[i - 1] * d.y();
    pz[i] = pz[i - 1] * d.z();
  }
  for (int n = 0; n < kNumMoments; ++n) {
    const Exponent& e = t.exps[n];
    m[n] += w * px[e.a] * py[e.b] * pz[e.c];
  }
}

#include "quadric/moments_shift.inc"

}  // namespace

int moment_index(int a, int b, int c) {
  assert(a >= 0 && b >= 0 && c >= 0 && a + b + c <= 4);
  return table().index[a][b][c];
}

Eigen::Vector3d Moments::centroid() const {
  const Table& t = table();
  return origin + Eigen::Vector3d(m[t.index[1][0][0]], m[t.index[0][1][0]], m[t.index[0][0][1]]) /
                      m[0];
}

double Moments::mean_sq_radius() const {
  const Table& t = table();
  const Eigen::Vector3d c = centroid() - origin;
  const double second = m[t.index[2][0][0]] + m[t.index[0][2][0]] + m[t.index[0][0][2]];
  return second / m[0] - c.squaredNorm();
}

Moments Moments::shifted(const Eigen::Vector3d& new_origin) const {
  // (x - o') = (x - o) + d with d = o - o'.
  const Eigen::Vector3d d = origin - new_origin;
  Moments out;
  out.origin = new_origin;
  shift_moments(m.data(), d.x(), d.y(), d.z(), out.m.data());
  return out;
}

Moments Moments::triangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                          const Eigen::Vector3d& c) {
  // Dunavant's 6-point rule, exact for polynomials of degree 4 on a triangle.
  static const double w1 = 0.223381589678011, a1 = 0.108103018168070, b1 = 0.445948490915965;
  static const double w2 = 0.109951743655322, a2 = 0.816847572980459, b2 = 0.091576213509771;
  Moments out;
  out.origin = (a + b + c) / 3.0;
  const double area = 0.5 * (b - a).cross(c - a).norm();
  const Eigen::Vector3d A = a - out.origin, B = b - out.origin, C = c - out.origin;
  auto at = [&](double l0, double l1, double l2) { return Eigen::Vector3d(l0 * A + l1 * B + l2 * C); };
  const Eigen::Vector3d pts[6] = {at(a1, b1, b1), at(b1, a1, b1), at(b1, b1, a1),
                                  at(a2, b2, b2), at(b2, a2, b2), at(b2, b2, a2)};
  for (int i = 0; i < 6; ++i) accumulate(out.m, pts[i], (i < 3 ? w1 : w2) * area);
  out.m[0] = area;  // exact, free of the rule's rounding
  out.m[1] = out.m[2] = out.m[3] = 0.0;  // first moments about the centroid vanish
  return out;
}

Moments Moments::point(const Eigen::Vector3d& p, double w) {
  Moments out;
  out.origin = p;
  out.m[0] = w;
  return out;
}

Moments merge(const Moments& a, const Moments& b) {
  const double wa = a.area(), wb = b.area();
  const Eigen::Vector3d o = (wa * a.centroid() + wb * b.centroid()) / (wa + wb);
  Moments out = a.shifted(o);
  const Moments sb = b.shifted(o);
  for (int i = 0; i < kNumMoments; ++i) out.m[i] += sb.m[i];
  return out;
}

Moments merge_about_first(const Moments& a, const Moments& b) {
  Moments out = a;
  const Moments sb = b.shifted(a.origin);
  for (int i = 0; i < kNumMoments; ++i) out.m[i] += sb.m[i];
  return out;
}

}  // namespace quadgrasp
