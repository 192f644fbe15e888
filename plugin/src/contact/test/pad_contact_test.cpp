// The height-field integration (contact_from_quadric / _constriction / _mesh / _gaps):
//  - on exactly quadratic gap fields it must reproduce the reference integral to the grid's
//    O(h^2) error, and converge at that rate;
//  - on spheres, cylinders and hyperboloids with small contacts it must agree with the local
//    quadratic model (Table II) to the model's own error;
//  - on finely tessellated analytic shapes the mesh path must agree with the quadric path;
//  - frame invariance, no-contact status, misses, backoff, the grid layout, input errors.
// Measured errors are printed (and bounded with a margin); docs/method.md quotes them.
#include "contact/contact.hpp"
#include "mesh/mesh.hpp"
#include "testing/shapes.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <random>

namespace quadgrasp {
namespace {

using Eigen::Vector3d;

double rel(double a, double b) { return std::abs(a - b) / std::abs(b); }

// z = ku x^2/2 + kv y^2/2 as a quadric f = ku x^2/2 + kv y^2/2 - z.
Quadric height_quadric(double ku, double kv) {
  Quadric q;
  q.A.diagonal() << ku / 2, kv / 2, 0;
  q.b = Vector3d(0, 0, -1);
  return q;
}

Quadric sphere_quadric(const Vector3d& centre, double r) {
  Quadric q;
  q.A.setIdentity();
  q.b = -2 * centre;
  q.c = centre.squaredNorm() - r * r;
  return q;
}

// f(X^-1 p) for the rigid motion X.
Quadric transformed(const Quadric& q, const Eigen::Isometry3d& X) {
  const Eigen::Matrix3d R = X.linear();
  const Vector3d t = X.translation();
  Quadric o;
  o.A = R * q.A * R.transpose();
  const Vector3d Rb = R * q.b;
  o.b = -2 * o.A * t + Rb;
  o.c = t.dot(o.A * t) - Rb.dot(t) + q.c;
  return o;
}

PadFrame transformed(const PadFrame& f, const Eigen::Isometry3d& X) {
  return {X * f.origin, X.linear() * f.u, X.linear() * f.v, X.linear() * f.n};
}

// A pad below the origin looking up +z, at gap z0 from the surface z = 0.
PadFrame pad_below(double z0) { return {Vector3d(0, 0, -z0), Vector3d::UnitX(),
                                        Vector3d::UnitY(), Vector3d::UnitZ()}; }

// A pad at x = x0 looking in along -x: u along y, v along z.
PadFrame pad_side(double x0) {
  return {Vector3d(x0, 0, 0), Vector3d::UnitY(), Vector3d::UnitZ(), -Vector3d::UnitX()};
}

Mesh mesh_of(const testing::Soup& s, const char* name) {
  return build_mesh(s.vertices, s.triangles, name);
}

struct Case {
  const char* name;
  double ku, kv;
};

TEST(PadContact, ExactQuadraticFieldMatchesReferenceAtSecondOrder) {
  const PadSpec pad{0.02, 0.04};
  const Case cases[] = {
      {"paraboloid", 1 / 0.03, 1 / 0.08},      // ellipse inside the pad
      {"clipped paraboloid", 1 / 0.2, 1 / 0.3},
      {"cylinder", 1 / 0.02, 0.0},             // constant along v, bounded by the pad
      {"hyperbolic CC1", 1 / 0.02, -2.0},
      {"hyperbolic CC2", 1 / 0.02, -15.0},
  };
  for (const Case& c : cases) {
    ContactOptions o;
    const LocalModel m = local_model(c.ku, c.kv, pad, o);
    const QuadraticFieldResult ref = integrate_local_model(m);
    double err_prev = 0;
    for (int n : {32, 64}) {
      o.grid = n;
      const PadContact pc = contact_from_quadric(height_quadric(c.ku, c.kv), pad_below(0.003), pad, o);
      ASSERT_EQ(pc.status, ContactStatus::kOk) << c.name;
      const double e_en = rel(pc.e_n, ref.e_n), e_a = rel(pc.area, ref.area),
                   e_f = rel(pc.force, ref.force);
      std::printf("  %-20s n=%3d  e_n %.2e  area %.2e  force %.2e  regions %d/%d\n", c.name, n,
                  e_en, e_a, e_f, pc.regions, ref.regions);
      EXPECT_EQ(pc.regions, ref.regions) << c.name;
      EXPECT_LT(e_en, n == 32 ? 2e-3 : 5e-4) << c.name;
      EXPECT_LT(e_a, n == 32 ? 3e-3 : 8e-4) << c.name;
      EXPECT_LT(e_f, n == 32 ? 4e-3 : 1e-3) << c.name;
      EXPECT_LT(pc.centroid_P.norm(), 1e-9) << c.name;
      EXPECT_NEAR(pc.gap_min, m.model == StressModel::kHyperbolicParaboloid
                                  ? 0.003 + c.kv * 0.02 * 0.02 / 2 : 0.003, 1e-9) << c.name;
      if (n == 64 && err_prev > 1e-6) {
        EXPECT_GT(err_prev / e_a, 2.5) << c.name;  // O(h^2)
      }
      err_prev = e_a;
    }
  }
}

TEST(PadContact, FirstTouchBetweenGridNodesIsRefined) {
  // The nearest point of the surface put between grid nodes (issue 16, item 1: every other
  // gap_min assertion has it on a node). On a paraboloid the gap is exactly quadratic in the pad
  // plane, so the refinement must give the true first touch to rounding; on a sphere to second
  // order. Without the refinement (the nearest node's gap) the error is ku d^2 / 2 for a node
  // d away: 2-3 um here, far above the tolerances.
  const PadSpec pad{0.02, 0.03};
  ContactOptions o;
  o.grid = 24;
  const double hx = pad.width / o.grid, hy = pad.length / o.grid;
  const double z0 = 0.003;
  for (const auto& [fx, fy] : {std::pair{0.5, 0.5}, {0.31, 0.0}, {0.0, 0.77}, {0.43, 0.21}, {2.37, -3.6}}) {
    const double dx = fx * hx, dy = fy * hy;  // the touch point in pad coordinates
    PadFrame f = pad_below(z0);
    f.origin -= Vector3d(dx, dy, 0);  // the pad moved so that the apex lies at (dx, dy)
    const double ku = 1 / 0.03, kv = 1 / 0.05;
    const PadContact pq = contact_from_quadric(height_quadric(ku, kv), f, pad, o);
    ASSERT_EQ(pq.status, ContactStatus::kOk);
    // The nearest node's gap, for scale: what an unrefined first touch would report.
    const double ex = std::abs(dx / hx - std::round(dx / hx)) * hx, ey = std::abs(dy / hy - std::round(dy / hy)) * hy;
    const double node_error = 0.5 * (ku * ex * ex + kv * ey * ey);
    std::printf("  paraboloid touch at (%.2f, %.2f) cells: gap_min - z0 = %.2e (nearest node %.2e)\n", fx, fy,
                pq.gap_min - z0, node_error);
    EXPECT_NEAR(pq.gap_min, z0, 1e-12) << fx << " " << fy;
    // A sphere of radius 25 mm, its nearest point between nodes: g(x, y) = c - sqrt(R^2 - r^2).
    const double R = 0.025;
    PadFrame fs = pad_below(z0);
    fs.origin = Vector3d(-dx, -dy, -R - z0);
    const PadContact ps = contact_from_quadric(sphere_quadric(Vector3d::Zero(), R), fs, pad, o);
    ASSERT_EQ(ps.status, ContactStatus::kOk);
    EXPECT_NEAR(ps.gap_min, z0, 2e-8) << "sphere " << fx << " " << fy;
    if (node_error > 1e-6) {
      EXPECT_GT(node_error, 50 * std::abs(ps.gap_min - z0)) << fx << " " << fy;
    }
  }
}

TEST(PadContact, SphereAgainstAnIndependentQuadrature) {
  // An independent formulation (issue 16, item 1): the gap of a sphere under the pad in closed
  // form at the centres of a 600 x 900 grid of small cells, pressure k max(0, depth - gap)
  // (the first touch found by the same closed form), summed cell by cell; no code of the
  // library's ray caster, cell integrals or refinement.
  const PadSpec pad{0.02, 0.03};
  ContactOptions o;
  o.grid = 48;
  o.depth = 0.002;
  const double R = 0.025, k = o.stiffness;
  for (const Vector3d& off : {Vector3d(0, 0, 0), Vector3d(0.0031, -0.0047, 0), Vector3d(0.009, 0.0, 0)}) {
    PadFrame f = pad_below(0.004);
    f.origin = Vector3d(off.x(), off.y(), -R - 0.004);
    const PadContact pc = contact_from_quadric(sphere_quadric(Vector3d::Zero(), R), f, pad, o);
    ASSERT_EQ(pc.status, ContactStatus::kOk);
    // Closed form: a point (x, y) of the pad (pad coordinates = world x, y minus the origin's)
    // sees the sphere at height -sqrt(R^2 - rho^2); gap = that - (pad z).
    const int nx = 600, ny = 900;
    const double cx = pad.width / nx, cy = pad.length / ny;
    std::vector<double> gap(static_cast<std::size_t>(nx) * ny, INFINITY);
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const double x = -pad.width / 2 + (i + 0.5) * cx + f.origin.x(), y = -pad.length / 2 + (j + 0.5) * cy + f.origin.y();
        const double rho2 = x * x + y * y;
        if (rho2 >= R * R) continue;
        const double g = -std::sqrt(R * R - rho2) - f.origin.z();
        gap[static_cast<std::size_t>(j) * nx + i] = g;
      }
    // The true first touch: the sphere's point nearest the pad plane within the footprint.
    const double px = std::clamp(-f.origin.x(), -pad.width / 2, pad.width / 2) + f.origin.x();
    const double py = std::clamp(-f.origin.y(), -pad.length / 2, pad.length / 2) + f.origin.y();
    const double g_true = -std::sqrt(R * R - px * px - py * py) - f.origin.z();
    double force = 0, area = 0, mx = 0, my = 0;
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const double pen = o.depth - (gap[static_cast<std::size_t>(j) * nx + i] - g_true);
        if (!(pen > 0)) continue;
        const double s = k * pen * cx * cy;
        force += s;
        area += cx * cy;
        mx += s * (-pad.width / 2 + (i + 0.5) * cx);
        my += s * (-pad.length / 2 + (j + 0.5) * cy);
      }
    const Eigen::Vector2d c(mx / force, my / force);
    double en = 0;
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const double pen = o.depth - (gap[static_cast<std::size_t>(j) * nx + i] - g_true);
        if (!(pen > 0)) continue;
        const Eigen::Vector2d r(-pad.width / 2 + (i + 0.5) * cx, -pad.length / 2 + (j + 0.5) * cy);
        en += k * pen * cx * cy * (r - c).norm();
      }
    en /= force;
    std::printf("  sphere offset (%.1f, %.1f) mm: gap_min - true %.1e m; relative: area %.1e, force %.1e, e_n %.1e\n",
                1e3 * off.x(), 1e3 * off.y(), pc.gap_min - g_true, rel(pc.area, area), rel(pc.force, force),
                rel(pc.e_n, en));
    EXPECT_NEAR(pc.gap_min, g_true, 1e-7);
    EXPECT_LT(rel(pc.area, area), 5e-3);
    EXPECT_LT(rel(pc.force, force), 5e-3);
    EXPECT_LT(rel(pc.e_n, en), 5e-3);
    EXPECT_LT((pc.centroid_P - c).norm(), 2e-5);
  }
}

TEST(PadContact, UniformPressureOnAPlaneIsExact) {
  const PadSpec pad{0.02, 0.04};
  ContactOptions o;
  o.grid = 32;
  const PadContact pc = contact_from_quadric(height_quadric(0, 0), pad_below(0.001), pad, o);
  EXPECT_NEAR(pc.area, 0.02 * 0.04, 1e-15);
  EXPECT_LT(rel(pc.force, o.stiffness * o.depth * 0.02 * 0.04), 1e-12);
  EXPECT_EQ(pc.regions, 1);
  // int r over the rectangle, closed form; the cell-centroid rule is second order.
  const double X = 0.01, Y = 0.02, d = std::hypot(X, Y);
  const double en = (2 * X * Y * d + X * X * X * std::log((Y + d) / X) +
                     Y * Y * Y * std::log((X + d) / Y)) / (6 * X * Y);
  EXPECT_LT(rel(pc.e_n, en), 5e-4);
  EXPECT_NEAR(pc.centroid_O.z(), 0.0, 1e-12);  // on the surface
  o.grid = 64;
  EXPECT_LT(rel(contact_from_quadric(height_quadric(0, 0), pad_below(0.001), pad, o).e_n, en),
            1.25e-4);
}

TEST(PadContact, FrameInvariantUnderRigidMotion) {
  std::mt19937_64 rng(7);
  const PadSpec pad{0.02, 0.04};
  const Quadric q = height_quadric(1 / 0.03, -3.0);
  const PadContact base = contact_from_quadric(q, pad_below(0.002), pad);
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::Isometry3d X = testing::random_pose(rng, 0.3);
    const PadContact pc = contact_from_quadric(transformed(q, X), transformed(pad_below(0.002), X), pad);
    EXPECT_LT(rel(pc.e_n, base.e_n), 1e-7);
    EXPECT_LT(rel(pc.area, base.area), 1e-7);
    EXPECT_LT((pc.centroid_O - X * base.centroid_O).norm(), 1e-9);
  }
}

// Small contacts on curved quadrics: the local quadratic model's error is O((a/R)^2).
TEST(PadContact, QuadricsAgreeWithTheLocalModel) {
  const PadSpec pad{0.02, 0.04};
  ContactOptions o;
  o.depth = 0.001;
  o.grid = 48;
  // Sphere R = 0.05: circle a = sqrt(2 d R) = 0.01.
  {
    const double R = 0.05;
    const PadContact pc = contact_from_quadric(sphere_quadric(Vector3d::Zero(), R),
                                               pad_side(R + 0.002), pad, o);
    const double en = local_model_en(local_model(1 / R, 1 / R, pad, o));
    std::printf("  sphere     e_n %.5f model %.5f  rel %.2e\n", pc.e_n, en, rel(pc.e_n, en));
    EXPECT_LT(rel(pc.e_n, en), 0.02);
    EXPECT_EQ(pc.regions, 1);
  }
  // Cylinder R = 0.03 about z: generatrix along v.
  {
    const double R = 0.03;
    Quadric q;
    q.A.diagonal() << 1, 1, 0;
    q.c = -R * R;
    const PadContact pc = contact_from_quadric(q, pad_side(R + 0.002), pad, o);
    const LocalModel m = local_model(1 / R, 0, pad, o);
    ASSERT_EQ(m.model, StressModel::kParabolicCylinder);
    const double en = local_model_en(m);
    std::printf("  cylinder   e_n %.5f model %.5f  rel %.2e\n", pc.e_n, en, rel(pc.e_n, en));
    EXPECT_LT(rel(pc.e_n, en), 0.02);
  }
  // One-sheet hyperboloid x^2/a^2 + y^2/a^2 - z^2/c^2 = 1 at its waist: kappa across 1/a,
  // along the axis -a/c^2.
  for (double c : {0.1, 0.03}) {  // |kappa_along| (L/2)^2 / 2 = 0.5 d (CC1), 5.6 d (CC2)
    const double a = 0.025;
    Quadric q;
    q.A.diagonal() << 1 / (a * a), 1 / (a * a), -1 / (c * c);
    q.c = -1;
    const PadContact pc = contact_from_quadric(q, pad_side(a + 0.002), pad, o);
    const LocalModel m = local_model(1 / a, -a / (c * c), pad, o);
    ASSERT_EQ(m.model, StressModel::kHyperbolicParaboloid);
    const double en = local_model_en(m);
    std::printf("  hyperboloid c=%.3f %s e_n %.5f model %.5f rel %.2e regions %d\n", c,
                m.cc2 ? "CC2" : "CC1", pc.e_n, en, rel(pc.e_n, en), pc.regions);
    EXPECT_EQ(pc.regions, m.cc2 ? 2 : 1);
    EXPECT_LT(rel(pc.e_n, en), 0.05);
  }
}

TEST(PadContact, MeshAgreesWithQuadricOnTessellatedShapes) {
  const PadSpec pad{0.02, 0.04};
  ContactOptions o;
  o.grid = 32;
  auto compare = [&](const char* name, const Mesh& mesh, const PadContact& ref,
                     const PadFrame& frame, double tol) {
    const PadContact pc = contact_from_mesh(mesh, frame, pad, o);
    ASSERT_EQ(pc.status, ContactStatus::kOk) << name;
    std::printf("  %-12s %zu tris: e_n %.2e area %.2e force %.2e centroid %.1e m regions %d/%d\n",
                name, mesh.num_faces(), rel(pc.e_n, ref.e_n), rel(pc.area, ref.area),
                rel(pc.force, ref.force), (pc.centroid_O - ref.centroid_O).norm(), pc.regions,
                ref.regions);
    EXPECT_LT(rel(pc.e_n, ref.e_n), tol) << name;
    EXPECT_LT(rel(pc.area, ref.area), tol) << name;
    EXPECT_LT(rel(pc.force, ref.force), tol) << name;
    EXPECT_LT((pc.centroid_O - ref.centroid_O).norm(), tol * 0.01) << name;
    EXPECT_EQ(pc.regions, ref.regions) << name;
  };
  {
    const double R = 0.04;
    const Mesh mesh = mesh_of(testing::sphere(R, 200000), "sphere");
    const PadFrame f = pad_side(R + 0.001);
    compare("sphere", mesh, contact_from_quadric(sphere_quadric(Vector3d::Zero(), R), f, pad, o),
            f, 3e-3);
  }
  {
    const double a = 0.025, c = 0.02;
    std::vector<std::pair<double, double>> prof;
    for (int i = 0; i <= 240; ++i) {  // the band |z| <= 0.03, flat caps
      const double z = -0.03 + 0.06 * i / 240;
      prof.emplace_back(a * std::sqrt(1 + z * z / (c * c)), z);
    }
    const Mesh mesh = mesh_of(testing::revolution(prof, 1200), "hyperboloid");
    Quadric q;
    q.A.diagonal() << 1 / (a * a), 1 / (a * a), -1 / (c * c);
    q.c = -1;
    const PadFrame f = pad_side(a + 0.001);
    compare("hyperboloid", mesh, contact_from_quadric(q, f, pad, o), f, 1e-3);
  }
}

TEST(PadContact, ConstrictionOfTwoSpheresHasTwoRegionsAndMatchesTheMesh) {
  // Two spheres R = 0.03 centred at z = +-0.02, cut by z = 0: the waist is a concave crease.
  const double R = 0.03, h = 0.02;
  Constriction c;
  c.first = sphere_quadric(Vector3d(0, 0, -h), R);   // z <= 0
  c.second = sphere_quadric(Vector3d(0, 0, h), R);   // z > 0
  c.plane_point = Vector3d::Zero();
  c.plane_normal = Vector3d::UnitZ();
  const PadSpec pad{0.02, 0.05};
  ContactOptions o;
  o.grid = 40;
  const PadFrame f = pad_side(R + 0.001);
  const PadContact pc = contact_from_constriction(c, f, pad, o);
  ASSERT_EQ(pc.status, ContactStatus::kOk);
  EXPECT_EQ(pc.regions, 2);
  ASSERT_EQ(pc.region_areas.size(), 2u);
  EXPECT_LT(rel(pc.region_areas[0], pc.region_areas[1]), 1e-9);
  EXPECT_NEAR(pc.centroid_O.z(), 0.0, 1e-9);
  EXPECT_NEAR(pc.gap_min, 0.001, 1e-9);  // first touch at the spheres' equators z = +-h
  // e_n about the centroid between the two regions: at least their distance from it.
  EXPECT_GT(pc.e_n, 0.8 * h);
  std::vector<std::pair<double, double>> prof;
  for (int i = 0; i <= 300; ++i) {  // the band |z| <= 0.03 (flat caps), the crease included
    const double z = -0.03 + 0.06 * i / 300;
    const double dz = std::abs(z) - h;
    prof.emplace_back(std::sqrt(R * R - dz * dz), z);
  }
  const Mesh mesh = mesh_of(testing::revolution(prof, 1200), "two spheres");
  const PadContact pm = contact_from_mesh(mesh, f, pad, o);
  std::printf("  constriction mesh vs quadrics: e_n %.2e area %.2e regions %d\n",
              rel(pm.e_n, pc.e_n), rel(pm.area, pc.area), pm.regions);
  EXPECT_EQ(pm.regions, 2);
  EXPECT_LT(rel(pm.e_n, pc.e_n), 1e-3);
  EXPECT_LT(rel(pm.area, pc.area), 1e-3);
}

TEST(PadContact, TheMeshIndexGivesThePlainResultBitForBit) {
  // Pads near the surface of two bundled meshes at random poses, facing it more or less: the
  // indexed call reads few triangles and gives exactly what the plain call gives.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  const PadSpec pad{0.02, 0.03};
  ContactOptions o;
  o.grid = 24;
  o.depth = 0.002;
  for (const char* name : {"duck", "pet_bottle_2"}) {
    const Mesh mesh = load_mesh(std::string(QG_SOURCE_DIR) + "/models/objects/" + name + ".ply");
    const MeshContactIndex index(mesh);
    std::vector<int> col;
    std::size_t read = 0;
    int contacts = 0;
    for (int k = 0; k < 300; ++k) {
      const std::size_t vi = static_cast<std::size_t>(std::abs(U(rng)) * (mesh.vertices.size() - 1));
      Eigen::Vector3d n = -(mesh.vertex_normals[vi] + 0.4 * Eigen::Vector3d(U(rng), U(rng), U(rng))).normalized();
      Eigen::Vector3d u = n.unitOrthogonal();
      u = Eigen::AngleAxisd(M_PI * U(rng), n) * u;
      PadFrame f;
      f.n = n;
      f.u = u;
      f.v = n.cross(u);
      f.origin = mesh.vertices[vi] - (0.004 * U(rng) + 0.001) * n + 0.005 * (U(rng) * u + U(rng) * f.v);
      const PadContact a = contact_from_mesh(mesh, f, pad, o);
      const PadContact b = contact_from_mesh(index, f, pad, o);
      ASSERT_EQ(a.status, b.status) << name << " " << k;
      contacts += a.status == ContactStatus::kOk;
      auto same = [](double x, double y) { return std::memcmp(&x, &y, sizeof x) == 0; };
      ASSERT_TRUE(same(a.area, b.area) && same(a.force, b.force) && same(a.e_n, b.e_n) &&
                  same(a.gap_min, b.gap_min))
          << name << " " << k << ": " << a.e_n << " vs " << b.e_n;
      ASSERT_EQ(a.misses, b.misses);
      ASSERT_EQ(a.regions, b.regions);
      ASSERT_EQ(a.grid.pressure.size(), b.grid.pressure.size());
      ASSERT_EQ(0, std::memcmp(a.grid.pressure.data(), b.grid.pressure.data(), sizeof(double) * a.grid.pressure.size()));
      col.clear();
      index.column(f, pad.width / 2, pad.length / 2, -o.backoff, &col);
      read += col.size();
    }
    const double frac = static_cast<double>(read) / (300.0 * mesh.triangles.size());
    std::printf("  %s: %d of 300 poses in contact; the index read %.1f %% of the triangles per call\n", name,
                contacts, 100 * frac);
    EXPECT_GT(contacts, 100) << name;
    EXPECT_LT(frac, 0.25) << name;
  }
}

TEST(PadContact, PatchesReproduceQuadricAndConstrictionAndHonourTheirBounds) {
  const double R = 0.03, h = 0.02;
  const PadSpec pad{0.02, 0.05};
  ContactOptions o;
  o.grid = 40;
  const PadFrame f = pad_side(R + 0.001);
  // One unbounded patch is contact_from_quadric.
  QuadricPatch one;
  one.quadric = sphere_quadric(Vector3d(0, 0, -h), R);
  const PadContact a = contact_from_patches({one}, f, pad, o), b = contact_from_quadric(one.quadric, f, pad, o);
  EXPECT_EQ(a.area, b.area);
  EXPECT_EQ(a.e_n, b.e_n);
  EXPECT_EQ(a.gap_min, b.gap_min);
  // Two half-space patches split at z = 0 are contact_from_constriction.
  Constriction c;
  c.first = one.quadric;
  c.second = sphere_quadric(Vector3d(0, 0, h), R);
  c.plane_normal = Vector3d::UnitZ();
  QuadricPatch lower = one, upper;
  upper.quadric = c.second;
  lower.has_plane = upper.has_plane = true;
  lower.plane_normal = Vector3d::UnitZ();
  upper.plane_normal = -Vector3d::UnitZ();
  const PadContact pc = contact_from_constriction(c, f, pad, o);
  const PadContact pp = contact_from_patches({lower, upper}, f, pad, o);
  EXPECT_EQ(pp.regions, 2);
  EXPECT_EQ(pp.area, pc.area);
  EXPECT_EQ(pp.e_n, pc.e_n);
  // A cylinder (axis z, radius R) bounded to the band |z| <= 5 mm: no pressure beyond it (the
  // pad's length runs along z), though the unbounded cylinder presses the whole pad length.
  QuadricPatch band;
  band.quadric.A = Eigen::Vector3d(1, 1, 0).asDiagonal();
  band.quadric.c = -R * R;
  const PadContact full = contact_from_patches({band}, f, pad, o);
  band.lo = Vector3d(-1, -1, -0.005);
  band.hi = Vector3d(1, 1, 0.005);
  const PadContact cut = contact_from_patches({band}, f, pad, o);
  ASSERT_EQ(cut.status, ContactStatus::kOk);
  EXPECT_LT(cut.area, 0.3 * full.area);
  EXPECT_GT(cut.misses, 0);
  for (int j = 0; j <= cut.grid.ny; ++j) {
    const double z = -0.5 * pad.length + j * pad.length / cut.grid.ny;
    for (int i = 0; i <= cut.grid.nx; ++i)
      if (std::abs(z) > 0.005 + 1e-12) {
        EXPECT_EQ(cut.grid.at(i, j), 0.0) << i << " " << j;
      }
  }
  try {
    contact_from_patches({}, f, pad, o);
    ADD_FAILURE() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("no patches"), std::string::npos) << e.what();
  }
}

TEST(PadContact, NoContactIsAStatusAndMissesAreCounted) {
  const PadSpec pad{0.02, 0.04};
  // A sphere far to the side of the pad's column.
  const PadContact miss =
      contact_from_quadric(sphere_quadric(Vector3d(0.5, 0, 0), 0.01), pad_below(0.01), pad);
  EXPECT_EQ(miss.status, ContactStatus::kNoContact);
  EXPECT_EQ(miss.misses, 25 * 25);  // the default grid, 24
  EXPECT_EQ(miss.regions, 0);
  // A sphere behind the pad (the pad faces away from it).
  const PadContact behind =
      contact_from_quadric(sphere_quadric(Vector3d(0, 0, -0.1), 0.01), pad_below(0.0), pad);
  EXPECT_EQ(behind.status, ContactStatus::kNoContact);
  // A small sphere under part of the pad: some rays miss, the contact is still found.
  const PadContact part =
      contact_from_quadric(sphere_quadric(Vector3d(0, 0, 0.006), 0.006), pad_below(0.0), pad);
  EXPECT_EQ(part.status, ContactStatus::kOk);
  EXPECT_GT(part.misses, 0);
  EXPECT_LT(part.misses, 25 * 25);
  // The mesh path: a sphere mesh far away.
  const Mesh far = mesh_of(testing::sphere(0.01, 2000), "sphere");
  Mesh moved = far;
  for (auto& v : moved.vertices) v += Vector3d(0.5, 0, 0);
  EXPECT_EQ(contact_from_mesh(moved, pad_below(0.01), pad).status, ContactStatus::kNoContact);
}

TEST(PadContact, BackoffSeesASurfaceThePadStartedInside) {
  const PadSpec pad{0.02, 0.04};
  const double R = 0.05;
  const Quadric s = sphere_quadric(Vector3d::Zero(), R);
  ContactOptions o;
  o.backoff = 0.0;
  const PadContact outside = contact_from_quadric(s, pad_side(R + 0.001), pad, o);
  o.backoff = 0.01;
  const PadContact inside = contact_from_quadric(s, pad_side(R - 0.0005), pad, o);
  EXPECT_NEAR(inside.gap_min, -0.0005, 1e-9);
  EXPECT_LT(rel(inside.e_n, outside.e_n), 1e-9);
  EXPECT_LT(rel(inside.area, outside.area), 1e-9);
  EXPECT_LT((inside.centroid_O - outside.centroid_O).norm(), 1e-12);
}

TEST(PadContact, PressureGridLayoutAndPeak) {
  const PadSpec pad{0.02, 0.04};
  ContactOptions o;
  o.grid = 16;
  o.depth = 0.001;  // a = 6.3 mm, b = 10 mm: inside the pad
  // Off-centre paraboloid: g = ku (x - 0.003)^2 / 2 + kv y^2 / 2 via a shifted quadric.
  Quadric q = height_quadric(1 / 0.02, 1 / 0.05);
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = Vector3d(0.0025, 0, 0);
  q = transformed(q, X);
  const PadContact pc = contact_from_quadric(q, pad_below(0.001), pad, o);
  ASSERT_EQ(pc.grid.pressure.size(), 17u * 17u);
  // Node i = 10 is at x = -0.01 + 10 * 0.00125 = 0.0025, j = 8 at y = 0: the peak, k d.
  EXPECT_NEAR(pc.grid.at(10, 8), o.stiffness * o.depth, 1e-6 * o.stiffness * o.depth);
  for (int j = 0; j <= 16; ++j)
    for (int i = 0; i <= 16; ++i) {
      EXPECT_LE(pc.grid.at(i, j), pc.grid.at(10, 8) * (1 + 1e-12));
      EXPECT_NEAR(pc.grid.at(i, j), pc.grid.at(i, 16 - j), 1e-6);  // symmetric in y
    }
  EXPECT_NEAR(pc.centroid_P.x(), 0.0025, 1e-12);  // the grid is symmetric about node 10
}

TEST(PadContact, BadInputThrowsWithTheFieldAndValue) {
  auto message = [](const std::function<void()>& f) {
    try {
      f();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  const Quadric q = height_quadric(1, 1);
  PadFrame f = pad_below(0.001);
  f.n = Vector3d(0, 0, 2);
  EXPECT_EQ(message([&] { contact_from_quadric(q, f, PadSpec{}); }),
            "PadFrame.n must be a unit vector, got (0, 0, 2) (norm 2)");
  f.n = Vector3d(NAN, 0, 1);
  EXPECT_EQ(message([&] { contact_from_quadric(q, f, PadSpec{}); }),
            "PadFrame.n must be a unit vector, got (nan, 0, 1) (norm nan)");
  f = pad_below(0.001);
  f.u = Vector3d(0, 1, 0);
  EXPECT_EQ(message([&] { contact_from_quadric(q, f, PadSpec{}); }),
            "PadFrame.u, v, n must be orthogonal, got u.n = 0, v.n = 0, u.v = 1");
  EXPECT_EQ(message([&] { contact_from_quadric(q, pad_below(0.001), PadSpec{0.02, 0}); }),
            "PadSpec.length must be > 0 and finite, got 0");
  ContactOptions o;
  o.depth = 0;
  EXPECT_EQ(message([&] { contact_from_quadric(q, pad_below(0.001), PadSpec{}, o); }),
            "ContactOptions.depth must be > 0 and finite, got 0");
  o = ContactOptions{};
  o.stiffness = -5;
  EXPECT_EQ(message([&] { contact_from_mesh(Mesh{}, pad_below(0.001), PadSpec{}, o); }),
            "ContactOptions.stiffness must be > 0 and finite, got -5");
  o = ContactOptions{};
  o.grid = 5000;
  EXPECT_EQ(message([&] { contact_from_quadric(q, pad_below(0.001), PadSpec{}, o); }),
            "ContactOptions.grid must be in 2..1024, got 5000");
  o = ContactOptions{};
  o.backoff = -1;
  EXPECT_EQ(message([&] { contact_from_quadric(q, pad_below(0.001), PadSpec{}, o); }),
            "ContactOptions.backoff must be >= 0 and finite, got -1");
  Quadric bad = q;
  bad.c = NAN;
  EXPECT_EQ(message([&] { contact_from_quadric(bad, pad_below(0.001), PadSpec{}); }),
            "contact_from_quadric: quadric has non-finite coefficients");
  EXPECT_EQ(message([&] { contact_from_gaps(std::vector<double>(5), pad_below(0.001), PadSpec{}); }),
            "contact_from_gaps: gaps must have (grid+1)^2 = 625 entries, got 5");
  Constriction c;
  c.plane_normal = Vector3d(0, 0, 0);
  EXPECT_EQ(message([&] { contact_from_constriction(c, pad_below(0.001), PadSpec{}); }),
            "Constriction.plane_normal must be a unit vector, got (0, 0, 0) (norm 0)");
}

}  // namespace
}  // namespace quadgrasp
