// Face clustering (section III-B): the merge tree is greedy (cheapest adjacent merge first),
// complete, and cut consistently at any level; it splits a snowman at its neck, finds the
// hyperboloid waist of a waisted bottle, keeps a sphere whole at 10 mm, and the cluster count
// never rises with the error level.
#include "clustering/approximate.hpp"
#include "clustering/cluster.hpp"
#include "mesh/mesh.hpp"
#include "testing/shapes.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>
#include <set>

namespace quadgrasp {
namespace {

Mesh to_mesh(const testing::Soup& s, const std::string& name) {
  return build_mesh(s.vertices, s.triangles, name);
}

// Two overlapping spheres as one closed surface of revolution (a snowman), radii 0.05 and
// 0.035, centres 0.075 apart: the union's profile has a sharp neck where they meet.
Mesh snowman(int rings) { return to_mesh(testing::snowman(0.05, 0.035, 0.075, rings), "snowman"); }

TEST(ClusterTest, SnowmanSplitsAtTheNeckIntoTwoEllipsoids) {
  const Mesh mesh = snowman(24);
  const MergeTree tree = build_merge_tree(mesh);
  const double zn = (0.075 * 0.075 + 0.05 * 0.05 - 0.035 * 0.035) / (2 * 0.075);
  for (double level : {1e-4, 1e-3}) {
    const Approximation ap = approximate(mesh, tree, level);
    ASSERT_EQ(ap.clusters.size(), 2u) << "level " << level;
    for (const auto& c : ap.clusters) {
      EXPECT_EQ(c.form.type, QuadricType::kEllipsoid);
      // All faces of a cluster on the same side of the neck. The ring of thin triangles that
      // touches the neck has its vertices on both spheres and may go either way.
      int below = 0, above = 0;
      for (int f : c.faces) {
        const auto& t = mesh.triangles[f];
        double zmin = HUGE_VAL, zmax = -HUGE_VAL;
        for (int k = 0; k < 3; ++k) {
          zmin = std::min(zmin, mesh.vertices[t[k]].z());
          zmax = std::max(zmax, mesh.vertices[t[k]].z());
        }
        if (zmax < zn - 1e-9) ++below;
        if (zmin > zn + 1e-9) ++above;
      }
      EXPECT_TRUE(below == 0 || above == 0) << below << " " << above;
      EXPECT_GT(below + above, 500);
      const double r = below > 0 ? 0.05 : 0.035;
      for (int i = 0; i < 3; ++i) EXPECT_NEAR(c.form.radii(i), r, 1e-3 * r * 10);
    }
  }
  // One cluster only when the level allows one quadric over both spheres.
  EXPECT_EQ(tree.cut_at_level(1.0).nodes.size(), 1u);
}

TEST(ClusterTest, WaistedBottleHasAHyperboloidWaist) {
  // Flat bottom, body of radius 0.033 with a Gaussian waist of depth 7 mm at z = 0.09,
  // shoulder, neck, flat top.
  auto r_of = [](double z) {
    if (z <= 0.16) return 0.033 - 0.007 * std::exp(-std::pow((z - 0.09) / 0.03, 2));
    if (z <= 0.20) return 0.012 + 0.021 * 0.5 * (1 + std::cos(M_PI * (z - 0.16) / 0.04));
    return 0.012;
  };
  std::vector<std::pair<double, double>> prof;
  for (int i = 0; i <= 110; ++i) prof.emplace_back(r_of(0.22 * i / 110), 0.22 * i / 110);
  const Mesh mesh = to_mesh(testing::revolution(prof, 64), "waisted bottle");
  const MergeTree tree = build_merge_tree(mesh);
  // (At 1 mm the whole body, waist included, fits one cylinder: this 7 mm waist is a
  // constriction at finer levels only.)
  for (double level : {2e-4, 5e-4}) {
    const Approximation ap = approximate(mesh, tree, level);
    // The cluster holding the faces at the waist height.
    std::map<int, int> votes;
    for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
      const auto& t = mesh.triangles[f];
      const double z = (mesh.vertices[t[0]].z() + mesh.vertices[t[1]].z() + mesh.vertices[t[2]].z()) / 3;
      if (std::abs(z - 0.09) < 0.002) votes[ap.cut.face_cluster[f]]++;
    }
    ASSERT_FALSE(votes.empty());
    const auto best = std::max_element(votes.begin(), votes.end(),
                                       [](auto& a, auto& b) { return a.second < b.second; });
    const ClusterSurface& waist = ap.clusters[best->first];
    EXPECT_EQ(waist.form.type, QuadricType::kOneSheetHyperboloid)
        << "level " << level << ": " << to_string(waist.form.type);
    EXPECT_NEAR(waist.form.radii(0), 0.026, 0.003) << "level " << level;
    // Its axis is the bottle's axis.
    EXPECT_GT(std::abs(waist.form.axes.col(2).z()), 0.99);
  }
}

TEST(ClusterTest, SphereStaysOneClusterAtTenMillimetres) {
  for (int tris : {500, 5000}) {
    const Mesh mesh = to_mesh(testing::sphere(0.05, tris), "sphere");
    const MergeTree tree = build_merge_tree(mesh);
    const Approximation ap = approximate(mesh, tree, 0.010);
    ASSERT_EQ(ap.clusters.size(), 1u) << tris;
    EXPECT_EQ(ap.clusters[0].form.type, QuadricType::kEllipsoid);
    EXPECT_LT(ap.clusters[0].mean_distance, 1e-3);
  }
}

TEST(ClusterTest, CountsFallMonotonicallyAndEveryFaceHasOneCluster) {
  const Mesh mesh = snowman(16);
  const MergeTree tree = build_merge_tree(mesh);
  EXPECT_EQ(tree.num_steps(), tree.num_faces() - 1);  // one shell: merged to the end
  std::size_t prev = mesh.num_faces() + 1;
  for (double level = 1e-7; level < 0.1; level *= 1.5) {
    const Cut cut = tree.cut_at_level(level);
    EXPECT_LE(cut.nodes.size(), prev) << level;
    prev = cut.nodes.size();
    // Partition: each face in exactly one cluster, and that cluster's subtree holds it.
    std::vector<int> count(mesh.num_faces(), 0);
    for (std::size_t i = 0; i < cut.nodes.size(); ++i) {
      for (int f : tree.faces_of(cut.nodes[i])) {
        count[f]++;
        EXPECT_EQ(cut.face_cluster[f], static_cast<int>(i));
      }
      EXPECT_LE(tree.node(cut.nodes[i]).error, std::max(level, 1e-6 * mesh.bbox_diagonal()));
    }
    for (int c : count) ASSERT_EQ(c, 1);
  }
}

// The tree is what the greedy algorithm does: replay it with a brute-force search over all
// adjacent pairs at every step, recomputing each merged fit from the triangles themselves. The
// merge taken is in the cheapest cost band (ties within a band go to the smaller merge), and
// with strict ordering (tie_band = 0) it is the cheapest merge.
TEST(ClusterTest, MergeOrderIsGreedyAndMomentsAreAdditive) {
  const Mesh mesh = to_mesh(testing::sphere(0.04, 120), "small sphere");
  // Perturb to break exact ties.
  std::mt19937_64 rng(5);
  std::vector<Eigen::Vector3d> v = mesh.vertices;
  for (auto& p : v) p *= 1.0 + 0.03 * testing::uniform(rng, -1, 1);
  const Mesh m2 = build_mesh(v, mesh.triangles, "bumpy sphere");
  auto fit_faces = [&](const std::vector<int>& faces) {
    Moments m;
    bool first = true;
    for (int f : faces) {
      const auto& t = m2.triangles[f];
      const Moments tm = Moments::triangle(m2.vertices[t[0]], m2.vertices[t[1]], m2.vertices[t[2]]);
      m = first ? tm : merge(m, tm);
      first = false;
    }
    return fit_taubin(m, {1e-12, false}).rms_distance;
  };
  const double floor = 1e-6 * m2.bbox_diagonal();
  for (double band : {0.0, 0.2}) {
    ClusterOptions opt;
    opt.tie_band = band;
    const MergeTree tree = build_merge_tree(m2, opt);
    for (int step = 0; step < tree.num_steps(); step += 7) {
      const Cut cut = tree.cut_at_step(step);
      std::set<std::pair<int, int>> pairs;
      for (const auto& [f, g] : m2.face_pairs) {
        const int a = cut.face_cluster[f], b = cut.face_cluster[g];
        if (a != b) pairs.insert({std::min(a, b), std::max(a, b)});
      }
      double best = HUGE_VAL;
      for (const auto& [a, b] : pairs) {
        std::vector<int> faces = tree.faces_of(cut.nodes[a]);
        const std::vector<int> fb = tree.faces_of(cut.nodes[b]);
        faces.insert(faces.end(), fb.begin(), fb.end());
        best = std::min(best, std::max(floor, fit_faces(faces)));
      }
      // Error-only fits are certified to 1e-4 relative, and near zero carry the ridge's noise
      // (below 1e-4 x extent; see FitOptions).
      const double tol = 1e-4 * best + 1e-4 * std::sqrt(tree.moments(tree.step_node(step)).mean_sq_radius());
      if (band == 0.0) {
        EXPECT_NEAR(tree.step_cost(step), best, tol) << "step " << step;
      } else {
        EXPECT_NEAR(tree.step_key(step), merge_priority(best, floor, band), tol)
            << "step " << step << ": cost " << tree.step_cost(step) << ", cheapest " << best;
        EXPECT_LT(tree.step_cost(step), (1 + band) * best + tol) << "step " << step;
      }
    // The node made at this step has the error of a fit from its own triangles.
      const int n = tree.step_node(step);
      EXPECT_NEAR(tree.node(n).error, fit_faces(tree.faces_of(n)),
                  1e-4 * tree.node(n).error + 1e-4 * std::sqrt(tree.moments(n).mean_sq_radius()));
    }
  }
}

TEST(ClusterTest, ShellsStaySeparate) {
  testing::Soup s = testing::sphere(0.03, 200);
  testing::Soup t = testing::sphere(0.02, 200);
  t.transform(Eigen::Isometry3d(Eigen::Translation3d(0.2, 0, 0)));
  s.append(t);
  const Mesh mesh = to_mesh(s, "two spheres");
  const MergeTree tree = build_merge_tree(mesh);
  EXPECT_EQ(tree.num_steps(), tree.num_faces() - 2);
  EXPECT_EQ(tree.cut_at_count(1).nodes.size(), 2u);
  EXPECT_EQ(tree.cut_at_level(1.0).nodes.size(), 2u);
}

}  // namespace
}  // namespace quadgrasp
