// Mass properties from the mesh against the analytic solid cylinder and against ODE's own
// dMassSetTrimesh; bad meshes refused.
#include "mass_properties.hpp"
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
  EXPECT_FALSE(p.inside_out);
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
  EXPECT_TRUE(b.inside_out);
  EXPECT_NEAR(b.volume, a.volume, 1e-15);
  EXPECT_NEAR(b.inertia(0, 0), a.inertia(0, 0), 1e-15);
}

TEST(MassProperties, OpenMeshAndBadDensityAreRefused) {
  testing::Soup s = testing::revolution({{0.0, 0.0}, {0.03, 0.0}, {0.03, 0.12}, {0.0, 0.12}}, 32);
  std::vector<Eigen::Vector3i> cup;
  for (const Eigen::Vector3i& t : s.triangles)
    if (!(s.vertices[t[0]].z() > 0.119 && s.vertices[t[1]].z() > 0.119 && s.vertices[t[2]].z() > 0.119))
      cup.push_back(t);
  const Mesh open = build_mesh(s.vertices, cup, "open cup");
  try {
    mass_properties(open, 1000.0);
    ADD_FAILURE() << "open mesh accepted";
  } catch (const MassPropertiesError& e) {
    EXPECT_NE(std::string(e.what()).find("open cup: the object mesh is not closed (32 boundary"), std::string::npos)
        << e.what();
  }
  const Mesh m = testutil::cylinder(0.03, 0.12, 32);
  EXPECT_THROW(mass_properties(m, 0.0), MassPropertiesError);
  EXPECT_THROW(mass_properties(m, std::nan("")), MassPropertiesError);
  EXPECT_THROW(mass_properties(m, 1000.0, -1.0), MassPropertiesError);
}

}  // namespace
}  // namespace quadgrasp::sim
