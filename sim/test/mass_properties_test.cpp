// Mass properties from the mesh against the analytic solid cylinder and against ODE's own
// dMassSetTrimesh; open meshes by their convex hull, repaired winding, cavities, flat meshes refused.
#include "mesh/solid.hpp"
#include "sim_test_util.hpp"

#include <ode/ode.h>

#include <gtest/gtest.h>

#include <cmath>

namespace quadgrasp::sim {
namespace {

TEST(MassProperties, CylinderMatchesTheAnalyticSolid) {
  const double r = 0.03, h = 0.12, rho = 800.0;
  const int n = 512;
  const Mesh m = testutil::cylinder(r, h, n);
  const MassProperties p = mass_properties(m, rho);
  // The mesh is the inscribed n-gon prism: area (n/2) r^2 sin(2 pi / n).
  const double area = 0.5 * n * r * r * std::sin(2 * M_PI / n);
  EXPECT_NEAR(p.volume, area * h, 1e-12);
  EXPECT_NEAR(p.volume, M_PI * r * r * h, 1e-4 * M_PI * r * r * h);
  const double mass = rho * M_PI * r * r * h;
  EXPECT_NEAR(p.mass, mass, 1e-4 * mass);
  EXPECT_NEAR(p.com.x(), 0.0, 1e-12);
  EXPECT_NEAR(p.com.y(), 0.0, 1e-12);
  EXPECT_NEAR(p.com.z(), h / 2, 1e-12);
  const double Izz = 0.5 * mass * r * r, Ixx = mass * (3 * r * r + h * h) / 12.0;
  EXPECT_NEAR(p.inertia(2, 2), Izz, 1e-3 * Izz);
  EXPECT_NEAR(p.inertia(0, 0), Ixx, 1e-3 * Ixx);
  EXPECT_NEAR(p.inertia(1, 1), Ixx, 1e-3 * Ixx);
  EXPECT_NEAR(p.inertia(0, 1), 0.0, 1e-9 * Izz);
  EXPECT_NEAR(p.inertia(1, 2), 0.0, 1e-9 * Izz);
  EXPECT_EQ(p.solid, SolidSource::kMesh);
  EXPECT_EQ(p.reversed_triangles, 0u);
}

TEST(MassProperties, GivenMassSetsTheDensity) {
  const Mesh m = testutil::cylinder(0.03, 0.12, 64);
  const MassProperties p = mass_properties(m, 1000.0, 0.268);
  EXPECT_DOUBLE_EQ(p.mass, 0.268);
  const MassProperties q = mass_properties(m, 0.268 / p.volume);
  EXPECT_NEAR(q.inertia(0, 0), p.inertia(0, 0), 1e-12);
}

TEST(MassProperties, AgreesWithOdesTrimeshMass) {
  dInitODE2(0);
  for (const char* name : {"cylinder", "tokkuri"}) {
  const Mesh m = std::string(name) == "cylinder"
                     ? testutil::cylinder(0.03, 0.12, 512)
                     : load_mesh(std::string(QG_SOURCE_DIR) + "/models/objects/tokkuri.ply");
  const MassProperties p = mass_properties(m, 1000.0);
  std::vector<double> v;
  std::vector<int> idx;
  for (const auto& x : m.vertices) v.insert(v.end(), {x.x(), x.y(), x.z()});
  for (const auto& t : m.triangles) idx.insert(idx.end(), {t[0], t[1], t[2]});
  dTriMeshDataID data = dGeomTriMeshDataCreate();
  dGeomTriMeshDataBuildDouble(data, v.data(), 3 * sizeof(double), static_cast<int>(m.vertices.size()),
                              idx.data(), static_cast<int>(idx.size()), 3 * sizeof(int));
  dGeomID g = dCreateTriMesh(nullptr, data, nullptr, nullptr, nullptr);
  dMass om;
  dMassSetTrimesh(&om, 1000.0, g);
  // ODE fetches the triangles in single precision (OPCODE): agreement to ~1e-8 relative.
  EXPECT_NEAR(om.mass, p.mass, 1e-7 * p.mass);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(om.c[i], p.com[i], 1e-8);
  // ODE 0.16's dMassSetTrimesh inertia is I_com + 2 m (|c|^2 1 - c c^T): the parallel-axis
  // term added twice (measured below, cylinder and tokkuri), so it is about neither the centre
  // of mass nor O when c != 0. The simulator computes its own (tested against the analytic
  // cylinder above); about z, through both O and c here, all agree.
  const Eigen::Vector3d c = p.com;
  const Eigen::Matrix3d I_O = p.inertia + p.mass * (c.squaredNorm() * Eigen::Matrix3d::Identity() - c * c.transpose());
  std::printf("%s: Ixx about com %.4g, about O %.4g, ODE dMassSetTrimesh %.4g; Izz %.4g / %.4g / %.4g\n", name,
              p.inertia(0, 0), I_O(0, 0), om.I[0], p.inertia(2, 2), I_O(2, 2), om.I[10]);
  EXPECT_NEAR(om.I[10], I_O(2, 2), 1e-6 * I_O(2, 2));
  const Eigen::Matrix3d twice = p.inertia + 2 * p.mass * (c.squaredNorm() * Eigen::Matrix3d::Identity() - c * c.transpose());
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(om.I[i * 4 + j], twice(i, j), 1e-6 * twice(0, 0)) << name << " " << i << j;
  dGeomDestroy(g);
  dGeomTriMeshDataDestroy(data);
  }
  // The bundled manifest's volume for the tokkuri.
  const MassProperties t = mass_properties(load_mesh(std::string(QG_SOURCE_DIR) + "/models/objects/tokkuri.ply"), 1000.0);
  EXPECT_NEAR(t.volume, 0.0003888513, 1e-9);
}

TEST(MassProperties, InsideOutGivesTheSameSolid) {
  Mesh m = testutil::cylinder(0.03, 0.12, 64);
  const MassProperties a = mass_properties(m, 1000.0);
  for (auto& t : m.triangles) std::swap(t[1], t[2]);
  const MassProperties b = mass_properties(m, 1000.0);
  EXPECT_EQ(b.reversed_triangles, m.triangles.size());
  EXPECT_EQ(b.solid, SolidSource::kMesh);
  EXPECT_NEAR(b.volume, a.volume, 1e-15);
  EXPECT_NEAR(b.inertia(0, 0), a.inertia(0, 0), 1e-15);
}

namespace {
// Two soups as one mesh (multi-shell).
Mesh joined(const testing::Soup& a, const testing::Soup& b, const std::string& name) {
  std::vector<Eigen::Vector3d> v = a.vertices;
  std::vector<Eigen::Vector3i> t = a.triangles;
  const int off = static_cast<int>(v.size());
  v.insert(v.end(), b.vertices.begin(), b.vertices.end());
  for (const Eigen::Vector3i& x : b.triangles) t.push_back(x + Eigen::Vector3i::Constant(off));
  return build_mesh(v, t, name);
}
testing::Soup column(double r, double z0, double z1, int n) {
  return testing::revolution({{0.0, z0}, {r, z0}, {r, z1}, {0.0, z1}}, n);
}
}  // namespace

TEST(MassProperties, OpenMeshUsesItsConvexHull) {
  // A cup without its lid: its hull is the closed column, whose numbers the closed mesh gives.
  testing::Soup s = column(0.03, 0.0, 0.12, 32);
  std::vector<Eigen::Vector3i> cup;
  for (const Eigen::Vector3i& t : s.triangles)
    if (!(s.vertices[t[0]].z() > 0.119 && s.vertices[t[1]].z() > 0.119 && s.vertices[t[2]].z() > 0.119))
      cup.push_back(t);
  const Mesh open = build_mesh(s.vertices, cup, "open cup");
  ASSERT_GT(open.report.boundary_edges, 0u);
  const MassProperties h = mass_properties(open, 1000.0, 0.3);
  const MassProperties c = mass_properties(build_mesh(s.vertices, s.triangles, "closed cup"), 1000.0, 0.3);
  EXPECT_EQ(h.solid, SolidSource::kConvexHull);
  EXPECT_EQ(c.solid, SolidSource::kMesh);
  EXPECT_NE(h.solid_note.find("convex hull"), std::string::npos) << h.solid_note;
  EXPECT_NE(h.solid_note.find("the mesh is open (32 boundary"), std::string::npos) << h.solid_note;
  EXPECT_NEAR(h.volume, c.volume, 1e-12);
  EXPECT_DOUBLE_EQ(h.mass, 0.3);
  EXPECT_LT((h.com - c.com).norm(), 1e-12);
  EXPECT_LT((h.inertia - c.inertia).norm(), 1e-9 * c.inertia.norm());
  // Without a mass: the density over the hull's volume.
  EXPECT_NEAR(mass_properties(open, 800.0).mass, 800.0 * c.volume, 1e-9);
}

TEST(MassProperties, InconsistentWindingIsRepaired) {
  Mesh m = testutil::cylinder(0.03, 0.12, 64);
  const MassProperties a = mass_properties(m, 1000.0);
  std::size_t turned = 0;
  for (std::size_t f = 0; f < m.triangles.size(); f += 3, ++turned) std::swap(m.triangles[f][1], m.triangles[f][2]);
  const Mesh b = build_mesh(m.vertices, m.triangles, "mixed winding");
  ASSERT_TRUE(b.report.closed());
  const OrientedShells o = orient_shells(b);
  EXPECT_EQ(o.closed_shells, 1);
  EXPECT_EQ(o.reversed, turned);
  const MassProperties p = mass_properties(b, 1000.0);
  EXPECT_EQ(p.solid, SolidSource::kMesh);
  EXPECT_EQ(p.reversed_triangles, turned);
  EXPECT_NEAR(p.volume, a.volume, 1e-15);
  EXPECT_LT((p.inertia - a.inertia).norm(), 1e-12 * a.inertia.norm());
}

TEST(MassProperties, ShellsAreOneBodyAndInnerShellsAreCavities) {
  const double r1 = 0.03, r2 = 0.02, h = 0.1;
  const Mesh outer = build_mesh(column(r1, 0.0, h, 64).vertices, column(r1, 0.0, h, 64).triangles, "outer");
  const Mesh inner = build_mesh(column(r2, 0.02, 0.08, 64).vertices, column(r2, 0.02, 0.08, 64).triangles, "inner");
  const MassProperties po = mass_properties(outer, 1000.0), pi = mass_properties(inner, 1000.0);
  // Nested, both wound outwards as given: the inner one is a cavity.
  const Mesh nested = joined(column(r1, 0.0, h, 64), column(r2, 0.02, 0.08, 64), "nested");
  ASSERT_EQ(nested.report.shells, 2u);
  const OrientedShells o = orient_shells(nested);
  EXPECT_EQ(o.cavities, 1);
  const MassProperties n = mass_properties(nested, 1000.0);
  EXPECT_EQ(n.solid, SolidSource::kMesh);
  EXPECT_NEAR(n.volume, po.volume - pi.volume, 1e-12);
  EXPECT_NE(n.solid_note.find("1 inner shells taken as cavities"), std::string::npos) << n.solid_note;
  // Side by side: one body, the volumes add, the centre of mass between them.
  testing::Soup right = column(r2, 0.0, h, 64);
  for (auto& v : right.vertices) v.x() += 0.1;
  const Mesh two = joined(column(r1, 0.0, h, 64), right, "two");
  const MassProperties t = mass_properties(two, 1000.0);
  const double v2 = mass_properties(build_mesh(right.vertices, right.triangles, "r"), 1000.0).volume;
  EXPECT_NEAR(t.volume, po.volume + v2, 1e-12);
  EXPECT_NEAR(t.com.x(), 0.1 * v2 / (po.volume + v2), 1e-9);
  EXPECT_TRUE(valid_rigid_body(t.mass, t.inertia));
}

TEST(MassProperties, ConvexHullHoldsEveryPointAndFacesOutwards) {
  std::vector<Eigen::Vector3d> pts;
  std::uint64_t x = 88172645463325252ull;
  auto rnd = [&x] {  // xorshift64: fixed points
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    return (x >> 11) * (1.0 / 9007199254740992.0) - 0.5;
  };
  for (int i = 0; i < 2000; ++i) pts.emplace_back(rnd(), 0.5 * rnd(), 0.2 * rnd());
  const Hull h = convex_hull(pts);
  ASSERT_GE(h.triangles.size(), 4u);
  for (const Eigen::Vector3i& t : h.triangles) {
    const Eigen::Vector3d a = h.vertices[t[0]];
    const Eigen::Vector3d n = (h.vertices[t[1]] - a).cross(h.vertices[t[2]] - a).normalized();
    for (const auto& p : pts) ASSERT_LE(n.dot(p - a), 1e-12);  // outward: every point behind
  }
  // The hull of a box's corners and inner points is the box.
  std::vector<Eigen::Vector3d> box;
  for (int i = 0; i < 8; ++i) box.emplace_back(i & 1 ? 0.1 : 0, i & 2 ? 0.2 : 0, i & 4 ? 0.05 : 0);
  box.emplace_back(0.05, 0.1, 0.025);
  const Hull b = convex_hull(box);
  const MassProperties m = solid_mass_properties(b.vertices, b.triangles, 1000.0);
  EXPECT_NEAR(m.volume, 0.1 * 0.2 * 0.05, 1e-15);
  EXPECT_NEAR(m.inertia(2, 2), m.mass * (0.01 + 0.04) / 12, 1e-12);
}

TEST(MassProperties, FlatMeshAndBadDensityAreRefused) {
  // A single-sided square sheet: open, and its hull encloses nothing.
  const Mesh sheet = build_mesh({{0, 0, 0}, {0.1, 0, 0}, {0.1, 0.1, 0}, {0, 0.1, 0}}, {{0, 1, 2}, {0, 2, 3}}, "sheet");
  try {
    mass_properties(sheet, 1000.0, 0.1);
    ADD_FAILURE() << "flat mesh accepted";
  } catch (const MassPropertiesError& e) {
    EXPECT_NE(std::string(e.what()).find("sheet: no solid to simulate: the mesh is open"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("span no volume"), std::string::npos) << e.what();
  }
  const Mesh m = testutil::cylinder(0.03, 0.12, 32);
  EXPECT_THROW(mass_properties(m, 0.0), MassPropertiesError);
  EXPECT_THROW(mass_properties(m, std::nan("")), MassPropertiesError);
  EXPECT_THROW(mass_properties(m, 1000.0, -1.0), MassPropertiesError);
}

}  // namespace
}  // namespace quadgrasp::sim
