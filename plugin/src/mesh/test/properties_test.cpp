// Tests for stage 1's mesh numbers (mesh/properties.hpp): the volume and centre of mass of a box
// and a sphere against their closed forms, an inside-out and an open mesh (no volume; the area
// centroid as the centre of mass), and the content hash.
#include "mesh/properties.hpp"

#include "testing/shapes.hpp"

#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <vector>

namespace quadgrasp {
namespace {

using Eigen::Vector3d;
using Eigen::Vector3i;

// Axis-aligned box [0, size], outward triangles; `drop` triangles left out from the end.
Mesh box(const Vector3d& size, int drop = 0, bool inside_out = false) {
  std::vector<Vector3d> v;
  for (int i = 0; i < 8; ++i)
    v.emplace_back((i & 1) ? size.x() : 0.0, (i & 2) ? size.y() : 0.0, (i & 4) ? size.z() : 0.0);
  // -x, +x, -y, +y, -z, +z (the top last).
  std::vector<Vector3i> t = {{0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}, {0, 1, 5}, {0, 5, 4},
                             {2, 6, 7}, {2, 7, 3}, {0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}};
  t.resize(t.size() - drop);
  if (inside_out)
    for (Vector3i& f : t) std::swap(f[1], f[2]);
  return build_mesh(std::move(v), std::move(t), "box");
}

TEST(MassProperties, BoxVolumeAndCentreOfMass) {
  const Mesh m = box(Vector3d(1.0, 2.0, 4.0));
  ASSERT_TRUE(m.report.closed());
  EXPECT_NEAR(mesh_volume(m), 8.0, 1e-12);
  bool solid = false;
  const Vector3d c = center_of_mass(m, &solid);
  EXPECT_TRUE(solid);
  EXPECT_NEAR((c - Vector3d(0.5, 1.0, 2.0)).norm(), 0.0, 1e-12);
}

TEST(MassProperties, SphereAgainstItsClosedForms) {
  const double r = 0.05;
  testing::Soup s = testing::sphere(r, 8000);
  const Vector3d centre(0.1, -0.2, 0.3);
  s.transform(Eigen::Isometry3d(Eigen::Translation3d(centre)));
  const Mesh m = build_mesh(s.vertices, s.triangles, "sphere");
  ASSERT_TRUE(m.report.closed());
  const double exact = 4.0 / 3.0 * M_PI * r * r * r;
  // The inscribed polyhedron: a little less than the sphere.
  EXPECT_LT(mesh_volume(m), exact);
  EXPECT_NEAR(mesh_volume(m), exact, 1e-2 * exact);
  bool solid = false;
  EXPECT_NEAR((center_of_mass(m, &solid) - centre).norm(), 0.0, 1e-9);
  EXPECT_TRUE(solid);
}

TEST(MassProperties, InsideOutHasItsVolumeButTheAreaCentroid) {
  // An inside-out cube: the volume either way; the centre of mass from the surface (the same
  // point for a box).
  const Mesh m = box(Vector3d(1.0, 1.0, 1.0), 0, true);
  EXPECT_NEAR(mesh_volume(m), 1.0, 1e-12);
  bool solid = true;
  EXPECT_NEAR((center_of_mass(m, &solid) - Vector3d(0.5, 0.5, 0.5)).norm(), 0.0, 1e-12);
  EXPECT_FALSE(solid);
}

TEST(MassProperties, OpenMeshHasNoVolumeAndTheAreaCentroid) {
  // The unit cube without its top: five unit faces, their centroids' mean (0.5, 0.5, 0.4).
  const Mesh m = box(Vector3d(1.0, 1.0, 1.0), 2);
  ASSERT_FALSE(m.report.closed());
  EXPECT_EQ(mesh_volume(m), 0.0);
  bool solid = true;
  const Vector3d c = center_of_mass(m, &solid);
  EXPECT_FALSE(solid);
  EXPECT_NEAR((c - Vector3d(0.5, 0.5, 0.4)).norm(), 0.0, 1e-12);
}

TEST(MeshHash, SixteenHexDigitsThatFollowTheContent) {
  const Mesh a = box(Vector3d(1.0, 2.0, 4.0)), b = box(Vector3d(1.0, 2.0, 4.0));
  const std::string h = mesh_hash(a);
  ASSERT_EQ(h.size(), 16u);
  for (char ch : h) EXPECT_TRUE(std::isxdigit(static_cast<unsigned char>(ch)) && !std::isupper(ch)) << h;
  EXPECT_EQ(mesh_hash(b), h);
  EXPECT_NE(mesh_hash(box(Vector3d(1.0, 2.0, 4.5))), h);  // a vertex moved
  EXPECT_NE(mesh_hash(box(Vector3d(1.0, 2.0, 4.0), 2)), h);  // a face less
}

}  // namespace
}  // namespace quadgrasp
