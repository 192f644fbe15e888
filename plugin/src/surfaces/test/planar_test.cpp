// Planar regions and pairs (surfaces/planar.hpp) and the planar-pair candidates, against boxes
// whose faces, widths and overlaps are known exactly.
#include "candidates/candidates.hpp"
#include "surfaces/planar.hpp"
#include "testing/shapes.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace quadgrasp {
namespace {

// A closed box [0, sx] x [0, sy] x [0, sz], each face an n x n grid of quads, outward normals.
Mesh box_mesh(double sx, double sy, double sz, int n, const Eigen::Isometry3d& X = Eigen::Isometry3d::Identity()) {
  std::vector<Eigen::Vector3d> V;
  std::vector<Eigen::Vector3i> T;
  const Eigen::Vector3d size(sx, sy, sz);
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side) {
      const int a = (axis + 1) % 3, b = (axis + 2) % 3;
      const int base = static_cast<int>(V.size());
      for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i) {
          Eigen::Vector3d p;
          p(axis) = side * size(axis);
          p(a) = size(a) * i / n;
          p(b) = size(b) * j / n;
          V.push_back(X * p);
        }
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
          const int v00 = base + j * (n + 1) + i, v10 = v00 + 1, v01 = v00 + n + 1, v11 = v01 + 1;
          // (a, b, axis) is right-handed: counter-clockwise seen from +axis.
          if (side == 1) {
            T.emplace_back(v00, v10, v11);
            T.emplace_back(v00, v11, v01);
          } else {
            T.emplace_back(v00, v11, v10);
            T.emplace_back(v00, v01, v11);
          }
        }
    }
  return build_mesh(V, T, "box");
}

TEST(Planar, BoxHasSixRegionsAndThreePairs) {
  const Mesh m = box_mesh(0.10, 0.04, 0.06, 4);
  ASSERT_TRUE(m.report.closed());
  const auto regions = find_planar_regions(m);
  ASSERT_EQ(regions.size(), 6u);
  double total = 0;
  for (const auto& r : regions) {
    EXPECT_EQ(r.faces.size(), 32u);
    total += r.area;
  }
  EXPECT_NEAR(total, 2 * (0.10 * 0.04 + 0.10 * 0.06 + 0.04 * 0.06), 1e-12);
  // Largest first: the two 0.10 x 0.06 faces (normal along y).
  EXPECT_NEAR(std::abs(regions[0].normal.y()), 1.0, 1e-12);
  EXPECT_NEAR(regions[0].area, 0.006, 1e-12);

  const auto pairs = find_planar_pairs(m, regions, 0.15);
  ASSERT_EQ(pairs.size(), 3u);
  for (const auto& p : pairs) {
    EXPECT_TRUE(p.outward);
    EXPECT_NEAR(p.angle, 0.0, 1e-9);
    // Width along the normal's axis; the overlap is the whole face, less at most a cell at each edge.
    int axis = 0;
    p.normal.cwiseAbs().maxCoeff(&axis);
    const Eigen::Vector3d size(0.10, 0.04, 0.06);
    EXPECT_NEAR(p.width, size(axis), 1e-12);
    const double face = size((axis + 1) % 3) * size((axis + 2) % 3);
    const double perimeter = 2 * (size((axis + 1) % 3) + size((axis + 2) % 3));
    EXPECT_LE(p.overlap.area(), face + perimeter * p.overlap.cell);
    EXPECT_GE(p.overlap.area(), face - perimeter * p.overlap.cell);
    // The normal points from b's side to a's: a's point is ahead of b's by the width.
    EXPECT_NEAR((p.point_a - p.point_b).dot(p.normal), p.width, 1e-12);
  }
  // Narrower stroke: only the 40 mm and 60 mm pairs.
  EXPECT_EQ(find_planar_pairs(m, regions, 0.07).size(), 2u);
  EXPECT_EQ(find_planar_pairs(m, regions, 0.05).size(), 1u);
}

TEST(Planar, InsideOutBoxPairsWithOutwardFalse) {
  Mesh m = box_mesh(0.05, 0.05, 0.05, 2);
  std::vector<Eigen::Vector3i> T = m.triangles;
  for (auto& t : T) std::swap(t[1], t[2]);
  const Mesh inv = build_mesh(m.vertices, T, "inside-out box");
  const auto pairs = find_planar_pairs(inv, find_planar_regions(inv), 0.15);
  ASSERT_EQ(pairs.size(), 3u);
  for (const auto& p : pairs) {
    EXPECT_FALSE(p.outward);
    EXPECT_NEAR(p.width, 0.05, 1e-12);
  }
}

TEST(Planar, SphereHasNoPairs) {
  const auto s = testing::sphere(0.04, 4000);
  const Mesh m = build_mesh(s.vertices, s.triangles, "sphere");
  const auto regions = find_planar_regions(m);
  EXPECT_TRUE(find_planar_pairs(m, regions, 0.15).empty());
}

// The candidates on a turned and shifted box: every pad (scaled by `cover`) lies on its face, closing along the
// normal, the grasp point in the mid-plane.
TEST(Planar, CandidatesPutThePadOnBothFaces) {
  std::mt19937_64 rng(7);
  const Eigen::Isometry3d X = testing::random_pose(rng, 0.2);
  const Mesh m0 = box_mesh(0.10, 0.04, 0.06, 4), m = box_mesh(0.10, 0.04, 0.06, 4, X);
  const auto pairs0 = find_planar_pairs(m0, find_planar_regions(m0), 0.15);
  const auto pairs = find_planar_pairs(m, find_planar_regions(m), 0.15);
  PlanarCandidateOptions o;
  const auto c0 = generate_planar_candidates(pairs0, o), c = generate_planar_candidates(pairs, o);
  // Every face is at least 40 mm across, more than the pad's 36 mm diagonal: each of the three
  // pairs has a grasp in every direction (both closing signs).
  EXPECT_GE(c0.size(), 3u * o.angles * 2);
  EXPECT_GE(c.size(), 3u * o.angles * 2);
  const Eigen::Isometry3d Xi = X.inverse();
  const Eigen::Vector3d size(0.10, 0.04, 0.06);
  for (const Candidate& k : c) {
    ASSERT_EQ(k.surface, GraspSurface::kPlanar);
    ASSERT_GE(k.planar_pair, 0);
    const PlanarPair& p = pairs[k.planar_pair];
    EXPECT_NEAR(std::abs(k.closing().dot(p.normal)), 1.0, 1e-12);
    EXPECT_NEAR(k.approach().dot(p.normal), 0.0, 1e-12);
    EXPECT_NEAR(k.width, p.width, 1e-12);
    // In the box's own frame: the pad rectangle (width along x of G, length along z) on both faces.
    const Eigen::Vector3d g = Xi * k.position();
    const Eigen::Vector3d gx = Xi.linear() * k.X_OG.linear().col(0), gz = Xi.linear() * k.approach();
    int axis = 0;
    (Xi.linear() * p.normal).cwiseAbs().maxCoeff(&axis);
    EXPECT_NEAR(g(axis), 0.5 * size(axis), 1e-9);
    for (int sx = -1; sx <= 1; sx += 2)
      for (int sz = -1; sz <= 1; sz += 2) {
        const Eigen::Vector3d corner = g + sx * 0.5 * o.cover * o.pad_width * gx + sz * 0.5 * o.cover * o.pad_length * gz;
        for (int d = 0; d < 3; ++d) {
          if (d == axis) continue;
          EXPECT_GE(corner(d), -1e-9);
          EXPECT_LE(corner(d), size(d) + 1e-9);
        }
      }
  }
  // A face smaller than the pad in every direction gives nothing.
  const Mesh tiny = box_mesh(0.015, 0.015, 0.015, 2);
  ASSERT_LT(0.015, o.cover * o.pad_width);
  EXPECT_TRUE(generate_planar_candidates(find_planar_pairs(tiny, find_planar_regions(tiny, {}), 0.15), o).empty());
}

TEST(Planar, BadOptionsThrow) {
  const Mesh m = box_mesh(0.05, 0.05, 0.05, 1);
  PlanarOptions o;
  o.cell = 0;
  EXPECT_THROW(find_planar_regions(m, o), std::invalid_argument);
  EXPECT_THROW(find_planar_pairs(m, {}, -1.0), std::invalid_argument);
  PlanarCandidateOptions c;
  c.angles = 0;
  EXPECT_THROW(generate_planar_candidates({}, c), std::invalid_argument);
}

}  // namespace
}  // namespace quadgrasp
