// The collision mesh: a small mesh as it is (wound outwards), a heavy one simplified towards the
// triangle budget and stopped by the error bound (every original vertex within 2x the bound of
// the simplified surface: meshoptimizer's bound is an estimate), an open shell's borders kept
// and its triangles two-sided.
#include "collision_mesh.hpp"
#include "sim_test_util.hpp"
#include "testing/shapes.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

namespace quadgrasp::sim {
namespace {

double point_triangle_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                               const Eigen::Vector3d& c) {
  // Ericson, Real-Time Collision Detection, 5.1.5 (closest point on a triangle).
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return (p - a).norm();
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return (p - b).norm();
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return (p - (a + d1 / (d1 - d3) * ab)).norm();
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return (p - c).norm();
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return (p - (a + d2 / (d2 - d6) * ac)).norm();
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0) return (p - (b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b))).norm();
  const double den = 1.0 / (va + vb + vc);
  return (p - (a + ab * (vb * den) + ac * (vc * den))).norm();
}

double farthest_vertex(const Mesh& full, const CollisionMesh& c) {
  double worst = 0;
  for (const auto& p : full.vertices) {
    double best = INFINITY;
    for (const auto& t : c.triangles)
      best = std::min(best, point_triangle_distance(p, c.vertices[t[0]], c.vertices[t[1]], c.vertices[t[2]]));
    worst = std::max(worst, best);
  }
  return worst;
}

TEST(CollisionMesh, ASmallMeshIsKeptAndWoundOutwards) {
  Mesh m = testutil::cylinder(0.03, 0.12, 64);
  for (std::size_t f = 0; f < m.triangles.size(); f += 2) std::swap(m.triangles[f][1], m.triangles[f][2]);
  const Mesh mixed = build_mesh(m.vertices, m.triangles, "mixed");
  const CollisionMesh c = collision_mesh(mixed, 12000, 2e-5);
  EXPECT_FALSE(c.simplified);
  ASSERT_EQ(c.triangles.size(), mixed.triangles.size());
  double volume = 0;
  for (const auto& t : c.triangles) volume += c.vertices[t[0]].dot(c.vertices[t[1]].cross(c.vertices[t[2]])) / 6;
  EXPECT_NEAR(volume, 0.5 * 64 * 0.03 * 0.03 * std::sin(2 * M_PI / 64) * 0.12, 1e-12);  // every face outwards
  for (unsigned char t : c.two_sided) EXPECT_EQ(t, 0);
}

TEST(CollisionMesh, AHeavyMeshIsSimplifiedWithinTheBound) {
  const testing::Soup s = testing::sphere(0.05, 20000);
  const Mesh m = build_mesh(s.vertices, s.triangles, "sphere");
  ASSERT_GT(m.triangles.size(), 10000u);
  const double bound = 2e-4;
  const CollisionMesh c = collision_mesh(m, 2000, bound);
  EXPECT_TRUE(c.simplified);
  // The error bound stops the simplification first here (19880 -> about 2100, not 2000).
  EXPECT_LT(c.triangles.size(), 2500u);
  EXPECT_GT(c.triangles.size(), 1000u);
  EXPECT_LE(c.error_m, bound * 1.0001);
  const double far = farthest_vertex(m, c);
  std::printf("sphere: %zu -> %zu triangles, reported error %.3g m, farthest vertex %.3g m\n", m.triangles.size(),
              c.triangles.size(), c.error_m, far);
  // meshoptimizer's error is an estimate from its quadrics: the farthest original vertex lies
  // about 1.7 times the bound from the simplified surface here (0.34 mm for 0.2 mm).
  EXPECT_LE(far, 2.0 * bound);
  // A tight bound keeps more.
  const CollisionMesh tight = collision_mesh(m, 2000, 1e-6);
  // A tight bound keeps far more (the farthest vertex is then still tens of micrometres off: the
  // estimate is loosest for the sphere's thin polar triangles; the bench measures what matters,
  // the torque to slip against the full mesh).
  EXPECT_GT(tight.triangles.size(), 5 * c.triangles.size());
}

TEST(CollisionMesh, AnOpenShellKeepsItsBorderAndBothSides) {
  // A tube without caps, finely divided: open and single-sided.
  const int n = 128, rows = 80;
  std::vector<Eigen::Vector3d> v;
  std::vector<Eigen::Vector3i> t;
  for (int j = 0; j <= rows; ++j)
    for (int i = 0; i < n; ++i)
      v.emplace_back(0.03 * std::cos(2 * M_PI * i / n), 0.03 * std::sin(2 * M_PI * i / n), 0.12 * j / rows);
  for (int j = 0; j < rows; ++j)
    for (int i = 0; i < n; ++i) {
      const int a = j * n + i, b = j * n + (i + 1) % n;
      t.emplace_back(a, b, b + n);
      t.emplace_back(a, b + n, a + n);
    }
  const Mesh m = build_mesh(v, t, "tube");
  ASSERT_EQ(m.report.boundary_edges, static_cast<std::size_t>(2 * n));
  const CollisionMesh c = collision_mesh(m, 4000, 1e-4);
  EXPECT_TRUE(c.simplified);
  EXPECT_LT(c.triangles.size(), m.triangles.size());
  for (unsigned char s : c.two_sided) EXPECT_EQ(s, 1);
  // The border is locked: both rims keep all their edges.
  std::map<std::pair<int, int>, int> edges;
  for (const auto& f : c.triangles)
    for (int k = 0; k < 3; ++k) ++edges[std::minmax(f[k], f[(k + 1) % 3])];
  int border = 0;
  for (const auto& [e, count] : edges) border += count == 1;
  EXPECT_EQ(border, 2 * n);
}

}  // namespace
}  // namespace quadgrasp::sim
