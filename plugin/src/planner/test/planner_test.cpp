// The planner (stage 10): a snowman's neck is found and its constriction grasp outranks the
// convex ones; results are deterministic and the clustering is cached per mesh hash; the
// support plane excludes approaches from below and a finger that would hit the neighbouring
// surface is excluded (Fig. 3); bad requests throw with their messages; an object with no
// usable surface gives an empty plan with its reason; on the bundled tokkuri no valid candidate
// puts an arm link into the table (the floor check); on several threads the plan is exactly the
// serial one; a candidate's surface patches reproduce its pad contacts.
#include "planner/planner.hpp"

#include "handfit/handfit.hpp"
#include "testing/shapes.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

namespace quadgrasp {
namespace {

Mesh snowman() {
  // Two overlapping spheres (radii 0.04 and 0.03, centres 0.06 apart) standing on z = 0.
  const testing::Soup s = testing::snowman(0.04, 0.03, 0.06, 24, 0.04);
  return build_mesh(s.vertices, s.triangles, "snowman");
}

// A bundled object stood on the table as quadgrasp_plan does (its lowest point at z = 0).
Mesh standing_bundled(const std::string& name) {
  const Mesh loaded = load_mesh(std::string(QG_SOURCE_DIR) + "/models/objects/" + name + ".ply");
  std::vector<Eigen::Vector3d> v = loaded.vertices;
  double zmin = INFINITY;
  for (const auto& p : v) zmin = std::min(zmin, p.z());
  for (auto& p : v) p.z() -= zmin;
  return build_mesh(std::move(v), loaded.triangles, name);
}

PlannerSettings fast_settings() {
  PlannerSettings s;
  s.error_levels = {1e-3};
  return s;
}

Mesh sphere_mesh(double radius) {
  const testing::Soup s = testing::sphere(radius, 4000);
  return build_mesh(s.vertices, s.triangles, "sphere");
}

// fast_settings() without the table and the reach check: a body alone in space.
PlannerSettings free_space_settings() {
  PlannerSettings s = fast_settings();
  s.support_plane = false;
  s.check_reach = false;
  return s;
}

TEST(Planner, SnowmanNeckConstrictionOutranksConvexGrasps) {
  const Mesh mesh = snowman();
  Planner planner;
  PlanRequest req;
  req.mesh = &mesh;
  req.settings = fast_settings();
  req.settings.candidates = CandidateMode::kPaper;  // the paper's claim, with the paper's patterns
  const PlanResult r = planner.plan(req);
  ASSERT_EQ(r.status, PlanStatus::kOk) << r.message;
  EXPECT_EQ(r.generated_by_type[4], 16);
  EXPECT_EQ(r.generated_by_type[5] + r.generated_by_type[6], 0);
  {
    // With the search too: the best grasp is on the neck (a constriction or the width
    // profile's), ahead of every convex one.
    PlanRequest rs = req;
    rs.settings.candidates = CandidateMode::kSearch;
    const PlanResult s = planner.plan(rs);
    ASSERT_EQ(s.status, PlanStatus::kOk) << s.message;
    EXPECT_GT(s.generated_by_type[6], 0);
    EXPECT_GT(s.generated, r.generated);
    ASSERT_FALSE(s.candidates.empty());
    EXPECT_TRUE(is_constriction(s.candidates[0].surface)) << to_string(s.candidates[0].surface);
  }
  const PlanCandidate* cons = r.best(GraspSurface::kConstriction);
  const PlanCandidate* ell = r.best(GraspSurface::kEllipsoid);
  ASSERT_NE(cons, nullptr);
  ASSERT_NE(ell, nullptr);
  EXPECT_GT(cons->stability_index, ell->stability_index);
  EXPECT_LT(cons->rank, ell->rank);
  EXPECT_EQ(cons->stress_model, StressModel::kHyperbolicParaboloid);
  EXPECT_GE(cons->contact_condition, 1);
  EXPECT_TRUE(cons->handfit_converged);
  EXPECT_TRUE(cons->reachable);
  // The neck of the union is at z = r1 + zn.
  const double neck_z = 0.04 + (0.06 * 0.06 + 0.04 * 0.04 - 0.03 * 0.03) / 0.12;
  EXPECT_NEAR(cons->X_OG_initial.translation().z(), neck_z, 3e-3);
  // The hand fit balances the two ridges (body and head flare differently): the pads still
  // straddle the neck.
  EXPECT_NEAR(cons->X_OG.translation().z(), neck_z, 0.5 * req.settings.gripper.pad.width_m);
  for (const PadResult& p : cons->pads) {
    EXPECT_GT(p.area, 0);
    EXPECT_GT(p.e_n, 0);
    EXPECT_NEAR(p.max_torque, 0.5 * 1.0 * p.e_n, 1e-15);
  }
  EXPECT_NEAR(cons->mu_sum_e_n, 0.5 * (cons->pads[0].e_n + cons->pads[1].e_n), 1e-12);
  // Ranks are 1..valid, by score.
  int expect = 1;
  double prev = INFINITY;
  for (const PlanCandidate& c : r.candidates) {
    if (c.status != CandidateStatus::kValid) {
      EXPECT_EQ(c.rank, 0);
      EXPECT_FALSE(c.reason.empty());
      continue;
    }
    EXPECT_EQ(c.rank, expect++);
    EXPECT_LE(c.score, prev + 1e-9);
    prev = c.score;
  }
  EXPECT_EQ(expect - 1, r.valid);
  int excluded = 0;
  for (int n : r.excluded_by_status) excluded += n;
  EXPECT_EQ(excluded + r.valid, r.generated);
  EXPECT_EQ(static_cast<int>(r.candidates.size()), r.generated);  // nothing dropped
}

TEST(Planner, StressMethodsAgreeOnASphereWithItsExactContact) {
  // R = 20 mm pressed 2 mm: the exact contact is the circle r0 = sqrt(2 R d - d^2) = 8.7 mm
  // (inside the 20 x 30 mm pad) with penetration d - R + sqrt(R^2 - r^2); the local paraboloid
  // model (Table II, eq. 9) approximates it with a = sqrt(2 R d) and e_n = 8a/15 (eq. 10).
  const double R = 0.02, d = 0.002;
  const double r0 = std::sqrt(2 * R * d - d * d);
  double m1 = 0, m0 = 0;  // int r delta dA and int delta dA, Simpson in r
  const int n = 20000;
  for (int i = 0; i <= n; ++i) {
    const double r = r0 * i / n, w = (i == 0 || i == n) ? 1 : (i % 2 ? 4 : 2);
    const double delta = d - R + std::sqrt(R * R - r * r);
    m1 += w * r * delta * r;
    m0 += w * delta * r;
  }
  const double en_exact = m1 / m0, a = std::sqrt(2 * R * d);
  const Mesh mesh = sphere_mesh(R);
  Planner planner;
  PlanRequest req;
  req.mesh = &mesh;
  req.settings = free_space_settings();
  double e[3];
  const StressMethod methods[3] = {StressMethod::kAuto, StressMethod::kClosedForm, StressMethod::kNumericMesh};
  for (int m = 0; m < 3; ++m) {
    req.settings.stress_method = methods[m];
    const PlanResult r = planner.plan(req);
    const PlanCandidate* c = r.best(GraspSurface::kEllipsoid);
    ASSERT_NE(c, nullptr) << r.message;
    EXPECT_EQ(c->stress_model, StressModel::kParaboloid);
    e[m] = c->pads[0].e_n;
    EXPECT_NEAR(c->pads[0].kappa_u * R, 1.0, 0.01);
    EXPECT_NEAR(c->pads[0].kappa_v * R, 1.0, 0.01);
    if (m != 1) {
      EXPECT_NEAR(c->pads[0].area, 3.14159265358979 * r0 * r0, 0.02 * 3.14159265358979 * r0 * r0) << m;
    }
  }
  EXPECT_NEAR(e[0], en_exact, 0.005 * en_exact);          // pad grid on the fitted quadric
  EXPECT_NEAR(e[1], 8 * a / 15, 0.005 * 8 * a / 15);      // the paraboloid model's closed form
  EXPECT_NEAR(e[1], en_exact, 0.03 * en_exact);           // ... which is 2 % above the sphere's
  EXPECT_NEAR(e[2], en_exact, 0.01 * en_exact);           // the mesh itself
}

// The lift check (settings.object_mass_kg): on a sphere every grasp axis passes (nearly)
// through the centre of mass, so the weight has no torque about it and each pad's friction
// carries half the weight's component across the axis: F_need = m g |a x z| / (2 mu). Heavy
// enough, the horizontal grasps cannot carry it at the planned press and are excluded, naming
// the forces; without a mass nothing is checked and the same grasps are valid.
TEST(Planner, LiftCheckNeedsTheWeightsShareOfFrictionOnASphere) {
  const double R = 0.02;
  const Mesh mesh = sphere_mesh(R);
  Planner planner;
  PlanRequest req;
  req.mesh = &mesh;
  req.settings = free_space_settings();
  const PlanResult free = planner.plan(req);
  ASSERT_GT(free.valid, 0) << free.message;
  for (const PlanCandidate& c : free.candidates) {
    EXPECT_EQ(c.lift_margin, 0.0);
    EXPECT_EQ(c.lift_force_needed, 0.0);
  }
  const Eigen::Vector3d up = req.settings.X_WO.linear().transpose() * Eigen::Vector3d::UnitZ();
  for (const double mass : {0.5, 20.0}) {
    req.settings.object_mass_kg = mass;
    const PlanResult r = planner.plan(req);
    ASSERT_EQ(r.candidates.size(), free.candidates.size());
    std::map<int, const PlanCandidate*> free_by_id;  // (the candidates are in rank order)
    for (const PlanCandidate& f : free.candidates) free_by_id[f.id] = &f;
    int checked = 0, heavy = 0;
    for (const PlanCandidate& c : r.candidates) {
      ASSERT_EQ(free_by_id.count(c.id), 1u) << "#" << c.id;
      const PlanCandidate& f = *free_by_id[c.id];
      if (f.status != CandidateStatus::kValid) {
        EXPECT_EQ(c.status, f.status) << "#" << c.id;  // nothing else changes
        continue;
      }
      ++checked;
      const Eigen::Vector3d axis = (c.pads[1].point - c.pads[0].point).normalized();
      const double want = mass * 9.81 * axis.cross(up).norm() / (2 * req.settings.friction_mu);
      EXPECT_NEAR(c.lift_force_needed, want, 0.02 * want + 1e-6) << "#" << c.id;
      const double have = std::min(c.pads[0].force, c.pads[1].force);
      EXPECT_NEAR(c.lift_margin, have / c.lift_force_needed, 1e-9 * c.lift_margin) << "#" << c.id;
      if (c.lift_margin >= 1) {
        EXPECT_EQ(c.status, CandidateStatus::kValid) << "#" << c.id << ": " << c.reason;
      } else {
        ++heavy;
        EXPECT_EQ(c.status, CandidateStatus::kUnstable) << "#" << c.id;
        EXPECT_NE(c.reason.find("cannot carry its weight at the planned press"), std::string::npos) << c.reason;
        EXPECT_NE(c.reason.find("lift margin"), std::string::npos) << c.reason;
      }
    }
    EXPECT_GT(checked, 0);
    if (mass < 1) EXPECT_EQ(heavy, 0) << "half a kilogram on a 2 mm press of about 20 N";
    else EXPECT_GT(heavy, 0) << "20 kg needs up to 196 N per pad";
  }
}

TEST(Planner, TableExcludesApproachesFromBelow) {
  const Mesh mesh = snowman();
  Planner planner;
  PlanRequest req;
  req.mesh = &mesh;
  req.settings = fast_settings();
  const PlanResult r = planner.plan(req);
  int from_below = 0;
  for (const PlanCandidate& c : r.candidates) {
    if (c.X_OG_initial.linear().col(2).z() > 0.99 && c.X_OG_initial.translation().z() < 0.06) {
      ++from_below;  // approach +z in O: the palm below the object, under the table
      EXPECT_EQ(c.status, CandidateStatus::kCollision) << c.reason;
      EXPECT_TRUE(c.collision_flags & 2) << c.reason;
    }
  }
  EXPECT_GT(from_below, 0);
  // Without the table they are not excluded for the support.
  req.settings.support_plane = false;
  const PlanResult r2 = planner.plan(req);
  for (const PlanCandidate& c : r2.candidates) EXPECT_FALSE(c.collision_flags & 2);
}

TEST(Planner, FingerHittingTheNeighbouringSurfaceIsExcluded) {
  // Grasping the head sideways, closing along z (pads above and below the head): the lower
  // pad and finger must pass through the body. Fig. 3's case.
  const Mesh mesh = snowman();
  Planner planner;
  PlanRequest req;
  req.mesh = &mesh;
  req.settings = fast_settings();
  req.settings.support_plane = false;
  const PlanResult r = planner.plan(req);
  int hit = 0;
  for (const PlanCandidate& c : r.candidates) {
    if (c.surface != GraspSurface::kEllipsoid) continue;
    const bool head = c.X_OG_initial.translation().z() > 0.08;
    const bool vertical_closing = std::abs(c.X_OG_initial.linear().col(1).z()) > 0.99;
    if (head && vertical_closing && c.status == CandidateStatus::kCollision && (c.collision_flags & 1)) ++hit;
  }
  EXPECT_GT(hit, 0);
}

TEST(Planner, DeterministicAndCachedPerMeshHash) {
  const Mesh mesh = snowman();
  Planner planner;
  PlanRequest req;
  req.mesh = &mesh;
  req.settings = fast_settings();
  const PlanResult a = planner.plan(req);
  EXPECT_FALSE(a.cached);
  EXPECT_EQ(planner.cache_size(), 1u);
  const PlanResult b = planner.plan(req);
  EXPECT_TRUE(b.cached);
  EXPECT_EQ(a.mesh_hash, b.mesh_hash);
  ASSERT_EQ(a.candidates.size(), b.candidates.size());
  for (std::size_t i = 0; i < a.candidates.size(); ++i) {
    EXPECT_EQ(a.candidates[i].id, b.candidates[i].id);
    EXPECT_EQ(a.candidates[i].status, b.candidates[i].status);
    EXPECT_EQ(a.candidates[i].stability_index, b.candidates[i].stability_index);
    EXPECT_EQ(a.candidates[i].X_OG.matrix(), b.candidates[i].X_OG.matrix());
    EXPECT_EQ(a.candidates[i].ik_joints, b.candidates[i].ik_joints);
  }
  req.no_cache = true;
  const PlanResult c = planner.plan(req);
  EXPECT_FALSE(c.cached);
  ASSERT_EQ(c.candidates.size(), a.candidates.size());
  EXPECT_EQ(c.candidates[0].stability_index, a.candidates[0].stability_index);
  // A different mesh is another entry.
  testing::Soup s = testing::sphere(0.03, 1500);
  const Mesh other = build_mesh(s.vertices, s.triangles, "sphere");
  req.mesh = &other;
  req.no_cache = false;
  planner.plan(req);
  EXPECT_EQ(planner.cache_size(), 2u);
  EXPECT_NE(mesh_hash(other), mesh_hash(mesh));
}

TEST(Planner, MaxCandidatesAndSurfaceTypeFilter) {
  const Mesh mesh = snowman();
  Planner planner;
  PlanRequest req;
  req.mesh = &mesh;
  req.settings = fast_settings();
  req.settings.candidates = CandidateMode::kPaper;
  req.settings.surface_types = 1 << static_cast<int>(GraspSurface::kConstriction);
  req.settings.max_candidates = 3;
  const PlanResult r = planner.plan(req);
  EXPECT_EQ(r.generated, 16);
  ASSERT_EQ(r.candidates.size(), 3u);
  for (const auto& c : r.candidates) EXPECT_EQ(c.surface, GraspSurface::kConstriction);
}

void expect_plan_error(const PlanRequest& req, const std::string& needle) {
  Planner planner;
  try {
    planner.plan(req);
    FAIL() << "no PlanError for " << needle;
  } catch (const PlanError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(Planner, BadRequestsThrowWithTheirMessages) {
  const Mesh mesh = snowman();
  PlanRequest req;
  req.mesh = &mesh;
  req.settings = fast_settings();
  PlanRequest r = req;
  r.settings.friction_mu = -0.1;
  expect_plan_error(r, "friction_mu must be in [0, 5], got -0.1");
  r = req;
  r.settings.gripper.pad.width_m = 0;
  expect_plan_error(r, "pad.width_m");
  r = req;
  r.settings.gripper.stroke.max_opening_m = 0;  // a gripper that cannot open
  expect_plan_error(r, "stroke");
  r = req;
  r.settings.X_WO.translation().x() = NAN;
  expect_plan_error(r, "placement X_WO is not finite");
  r = req;
  r.settings.pad_depth = 0;
  expect_plan_error(r, "pad_depth");
  r = req;
  r.settings.error_levels = {};
  expect_plan_error(r, "error_levels is empty");
  const Mesh empty;
  r = req;
  r.mesh = &empty;
  expect_plan_error(r, "mesh is empty");
  r = req;
  r.mesh = nullptr;
  expect_plan_error(r, "no mesh");
  r = req;
  r.settings.threads = -1;
  expect_plan_error(r, "threads must be in 0..64 (0 = one per core, at most 8), got -1");
  r = req;
  r.settings.threads = 65;
  expect_plan_error(r, "threads must be in 0..64");
  r = req;
  r.settings.object_mass_kg = -0.2;
  expect_plan_error(r, "object_mass_kg must be finite and >= 0 kg (0 = no lift check), got -0.2");
  r = req;
  r.settings.object_mass_kg = NAN;
  expect_plan_error(r, "object_mass_kg must be finite and >= 0 kg");
}

// Every field of a plan but the timing ones (handfit_ms, contact_us, index_us, stage_ms,
// total_ms; of the per-candidate times only whether the hand fit ran) and `cached`, one line
// per candidate, doubles as hex floats (exact; NaN equals NaN).
std::string plan_fingerprint(const PlanResult& r) {
  std::ostringstream s;
  const auto d = [&s](double v) {
    char b[40];
    std::snprintf(b, sizeof b, "%a ", v);
    s << b;
  };
  const auto m = [&d](const auto& v) {
    for (Eigen::Index i = 0; i < v.size(); ++i) d(v.data()[i]);
  };
  const auto dv = [&](const std::vector<double>& v) {
    s << "[";
    for (double x : v) d(x);
    s << "] ";
  };
  const auto iv = [&](const std::vector<int>& v) {
    s << "[";
    for (int x : v) s << x << ' ';
    s << "] ";
  };
  s << static_cast<int>(r.status) << " '" << r.message << "' " << r.mesh_hash << ' ';
  for (const std::string& n : r.stage_names) s << n << ' ';
  dv(r.error_levels);
  iv(r.clusters_per_level);
  m(r.com);
  d(r.rho);
  s << r.generated << ' ' << r.valid << ' ';
  for (int v : r.generated_by_type) s << v << ' ';
  for (int v : r.valid_by_type) s << v << ' ';
  for (int v : r.excluded_by_status) s << v << ' ';
  s << r.candidates.size() << '\n';
  for (const PlanCandidate& c : r.candidates) {
    s << "#" << c.id << " rank " << c.rank << ' ' << static_cast<int>(c.surface) << ' ' << c.pattern << ' ';
    iv(c.clusters);
    iv(c.nodes);
    d(c.level);
    m(c.X_OG.matrix());
    m(c.X_OG_initial.matrix());
    d(c.nominal_width);
    d(c.opening);
    d(c.contact_width);
    s << static_cast<int>(c.stress_model) << ' ' << c.contact_condition << ' ';
    for (const PadResult& p : c.pads) {
      d(p.area), d(p.force), d(p.e_n), d(p.max_torque);
      m(p.point);
      m(p.normal);
      s << p.regions << ' ';
      dv(p.region_areas);
      d(p.kappa_u), d(p.kappa_v);
      const PadContact& k = p.contact;
      s << static_cast<int>(k.status) << ' ';
      d(k.area), d(k.force), d(k.e_n), d(k.gap_min);
      m(k.centroid_P);
      m(k.centroid_O);
      m(k.normal_O);
      s << k.regions << ' ';
      dv(k.region_areas);
      s << k.misses << ' ' << k.grid.nx << ' ' << k.grid.ny << ' ';
      d(k.grid.width), d(k.grid.length);
      dv(k.grid.pressure);
    }
    d(c.stability_index), d(c.mu_sum_e_n), d(c.score), d(c.clearance), d(c.mesh_gap_error);
    s << c.collision_flags << ' ' << c.reachable << ' ' << c.reach_checked << ' ';
    m(c.ik_joints);
    d(c.ik_limit_margin);
    m(c.pregrasp_joints);
    d(c.arm_clearance);
    s << c.arm_clearance_link << ' ' << c.handfit_converged << ' ';
    d(c.handfit_residual);
    s << c.handfit_iterations << ' ' << (c.handfit_ms > 0) << ' ' << c.twin_of << ' '
      << static_cast<int>(c.status) << " '" << c.reason << "'\n";
  }
  return s.str();
}

void expect_same_plan(const std::string& serial, const std::string& other, const std::string& what) {
  if (serial == other) return;
  std::istringstream a(serial), b(other);
  std::string la, lb;
  for (int line = 1;; ++line) {
    const bool more_a = static_cast<bool>(std::getline(a, la)), more_b = static_cast<bool>(std::getline(b, lb));
    if (!more_a && !more_b) break;
    if (!more_a) la = "(end)";
    if (!more_b) lb = "(end)";
    if (la != lb) {
      ADD_FAILURE() << what << ": differs from the serial plan at line " << line << "\n serial: " << la
                    << "\n  other: " << lb;
      return;
    }
  }
}

// The candidates evaluated on 2 and 3 threads give exactly the serial plan: the same candidates
// in the same order with the same numbers, statuses, reasons and ranks. PET bottle 2 (two-surface
// constrictions, hyperboloids, many finger-swapped twins) and the salt shaker, stood on the
// table as quadgrasp_plan does, default settings.
TEST(Planner, ThreadsGiveTheSerialPlanExactly) {
  for (const char* name : {"pet_bottle_2", "salt_shaker"}) {
    const Mesh mesh = standing_bundled(name);
    Planner planner;
    PlanRequest req;
    req.mesh = &mesh;
    req.settings.threads = 1;
    const PlanResult serial = planner.plan(req);
    ASSERT_EQ(serial.status, PlanStatus::kOk) << name << ": " << serial.message;
    int twins = 0;
    for (const PlanCandidate& c : serial.candidates) twins += c.twin_of != 0;
    EXPECT_GT(twins, 0) << name;
    EXPECT_GT(serial.generated_by_type[static_cast<int>(GraspSurface::kConstriction)], 0) << name;
    EXPECT_GT(serial.valid, 0) << name;
    const std::string want = plan_fingerprint(serial);
    for (int threads : {2, 3, 0}) {
      req.settings.threads = threads;
      req.no_cache = threads == 2;  // cold (the clustering again) and cached
      const PlanResult r = planner.plan(req);
      EXPECT_EQ(r.cached, threads != 2);
      expect_same_plan(want, plan_fingerprint(r), std::string(name) + " on " + std::to_string(threads) + " threads");
    }
  }
}

// A valid candidate's surface patches, pressed again by the public contact_from_patches with
// the plan's pad, depth, stiffness and grid at the fitted pose, give its pads' contact: the
// patches are what the planner pressed, and nothing else entered its e_n. (Twins are left out:
// their pads are the primary's, swapped, with the frame's u and v reversed.)
TEST(Planner, SurfacePatchesReproduceThePadContacts) {
  const Mesh mesh = standing_bundled("pet_bottle_2");
  Planner planner;
  PlanRequest req;
  req.mesh = &mesh;
  const PlanResult r = planner.plan(req);
  ASSERT_EQ(r.status, PlanStatus::kOk) << r.message;
  const PlannerSettings& S = req.settings;
  const PadSpec pad{S.gripper.pad.width_m, S.gripper.pad.length_m};
  ContactOptions co;
  co.depth = S.pad_depth;
  co.stiffness = S.gripper.pad.stiffness_pa_per_m;
  co.grid = S.contact_grid;
  int checked[2] = {0, 0};  // one surface, two
  for (const PlanCandidate& c : r.candidates) {
    if (c.status != CandidateStatus::kValid || c.twin_of != 0) continue;
    const bool two = c.surface == GraspSurface::kConstriction || c.surface == GraspSurface::kProfile ||
                     c.surface == GraspSurface::kPlanar;
    ASSERT_EQ(c.surface_patches.size(), two ? 2u : 1u) << "#" << c.id;
    ++checked[two];
    for (int i = 0; i < 2; ++i) {
      // A planar pair's and a width-profile constriction's pads press on the mesh itself (the
      // planes bound only the hand fit; the profile's local fits only seed it).
      const PadFrame f = pad_frame(c.X_OG, c.opening, i);
      const bool on_mesh = c.surface == GraspSurface::kPlanar || c.surface == GraspSurface::kProfile;
      const PadContact p = on_mesh ? contact_from_mesh(mesh, f, pad, co)
                                   : contact_from_patches(c.surface_patches, f, pad, co);
      ASSERT_EQ(p.status, ContactStatus::kOk) << "#" << c.id << " pad " << i;
      EXPECT_EQ(p.e_n, c.pads[i].e_n) << "#" << c.id << " pad " << i;
      EXPECT_EQ(p.area, c.pads[i].area) << "#" << c.id << " pad " << i;
      EXPECT_EQ(p.force, c.pads[i].force) << "#" << c.id << " pad " << i;
      EXPECT_EQ(p.regions, c.pads[i].regions) << "#" << c.id << " pad " << i;
    }
  }
  EXPECT_GT(checked[0], 0);
  EXPECT_GT(checked[1], 0);
  // An excluded candidate that got as far as its surfaces has them too; one stopped before
  // (outside the stroke, under the table) has none.
  bool some_excluded_with = false;
  for (const PlanCandidate& c : r.candidates)
    if (c.status != CandidateStatus::kValid && !c.surface_patches.empty()) some_excluded_with = true;
  EXPECT_TRUE(some_excluded_with);
}

// The bundled tokkuri at the default placement, as quadgrasp_plan stands it (lowest point on
// the table top), default settings. Its low side grasps with a horizontal approach put the
// wrist (arm link 6, a 55 mm capsule along the approach) into the table, which the simulator
// found; with the floor check none of them is valid, and each is excluded as unreachable
// naming the link and the pose.
TEST(Planner, TokkuriValidCandidatesKeepTheArmAboveTheTable) {
  const Mesh mesh = standing_bundled("tokkuri");
  Planner planner;
  PlanRequest req;
  req.mesh = &mesh;
  const PlannerSettings& S = req.settings;
  const PlanResult r = planner.plan(req);
  ASSERT_EQ(r.status, PlanStatus::kOk) << r.message;
  ASSERT_GT(r.valid, 0);
  const double table = S.support_plane_height;
  int valid = 0, floor_refused = 0;
  for (const PlanCandidate& c : r.candidates) {
    if (c.status == CandidateStatus::kValid) {
      ++valid;
      ASSERT_TRUE(c.reach_checked && c.reachable);
      const ArmClearance g = arm_table_clearance(S.arm, c.ik_joints, table);
      const ArmClearance pre = arm_table_clearance(S.arm, c.pregrasp_joints, table);
      EXPECT_GE(g.clearance_m, 0.0) << "#" << c.id << ": link " << g.link;
      EXPECT_GE(pre.clearance_m, 0.0) << "#" << c.id << ": link " << pre.link;
      EXPECT_EQ(c.arm_clearance, std::min(g.clearance_m, pre.clearance_m)) << c.id;
      // The pre-grasp configuration is the grasp pose moved back along -z of G.
      const Eigen::Isometry3d X_WG = S.X_WO * c.X_OG;
      const Eigen::Isometry3d X_pre = forward_kinematics(S.arm, c.pregrasp_joints) * S.gripper.X_FG();
      EXPECT_LT((X_pre.translation() - (X_WG * Eigen::Vector3d(0, 0, -S.gripper.approach.distance_m))).norm(), 2e-4)
          << c.id;
      // A grasp point less than link 6's radius above the table with a horizontal approach
      // cannot be valid (the wrist lies along the approach at the grasp height).
      const double h = X_WG.translation().z() - table;
      if (std::abs(X_WG.linear().col(2).z()) < 0.05) {
        EXPECT_GE(h, S.arm.link_radius_m[5] - 1e-3) << c.id;
      }
    } else if (c.status == CandidateStatus::kUnreachable && c.reason.find("into the table") != std::string::npos) {
      ++floor_refused;
      EXPECT_TRUE(std::regex_search(c.reason, std::regex("^PA10 at the (grasp pose|pre-grasp pose \\(100 mm back "
                                                         "along the approach\\)): arm link [3-7] would be [0-9.]+ mm "
                                                         "into the table \\(floor z 0\\.100 m\\)")))
          << c.reason;
      EXPECT_LT(c.arm_clearance, 0.0) << c.id;
      EXPECT_FALSE(c.reachable);
    }
  }
  EXPECT_EQ(valid, r.valid);
  EXPECT_GT(floor_refused, 0);  // the low side grasps, valid before the floor check
  EXPECT_EQ(static_cast<int>(r.candidates.size()), r.generated);  // nothing dropped
  RecordProperty("valid", r.valid);
  RecordProperty("floor_refused", floor_refused);
  // Without the table the same grasps are not refused for it.
  req.settings.support_plane = false;
  const PlanResult nt = planner.plan(req);
  for (const PlanCandidate& c : nt.candidates) {
    EXPECT_EQ(c.reason.find("into the table"), std::string::npos) << c.reason;
    EXPECT_EQ(c.arm_clearance, INFINITY);
  }
}

// A 50 mm cube of 12 triangles, standing on z = 0.
Mesh cube_mesh() {
  std::vector<Eigen::Vector3d> v;
  for (int i = 0; i < 8; ++i) v.emplace_back(i & 1 ? 0.05 : 0, i & 2 ? 0.05 : 0, i & 4 ? 0.05 : 0);
  const std::vector<Eigen::Vector3i> t = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                                          {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  return build_mesh(v, t, "cube");
}

TEST(Planner, NoUsableSurfaceIsAnEmptyPlanWithItsReason) {
  // A cube: six planes, nothing graspable by the paper's types.
  const Mesh cube = cube_mesh();
  Planner planner;
  PlanRequest req;
  req.mesh = &cube;
  req.settings = fast_settings();
  req.settings.surface_types = 0x1e;  // the paper's four types only
  const PlanResult r = planner.plan(req);
  EXPECT_EQ(r.status, PlanStatus::kNoUsableSurface);
  EXPECT_TRUE(r.candidates.empty());
  EXPECT_NE(r.message.find("no ellipsoid"), std::string::npos) << r.message;
}

// The same cube with planar pairs: valid grasps whose pads lie flat on two opposite faces, each
// pressed over the whole pad: area w l, force k d w l, and e_n the mean distance from the centre
// of a uniformly pressed w x l rectangle, in closed form
// (2 a b d + a^3 ln((b + d) / a) + b^3 ln((a + d) / b)) / (6 a b), a, b the half sides, d = |(a, b)|.
TEST(Planner, CubeGetsPlanarGraspsPressedFlat) {
  const Mesh cube = cube_mesh();
  Planner planner;
  PlanRequest req;
  req.mesh = &cube;
  req.settings = fast_settings();
  const PlanResult r = planner.plan(req);
  ASSERT_EQ(r.status, PlanStatus::kOk) << r.message;
  ASSERT_GT(r.valid_by_type[static_cast<int>(GraspSurface::kPlanar)], 0);
  EXPECT_EQ(r.valid, r.valid_by_type[static_cast<int>(GraspSurface::kPlanar)]);
  const GripperModel& g = req.settings.gripper;
  const double a = 0.5 * g.pad.width_m, b = 0.5 * g.pad.length_m, d = std::hypot(a, b);
  const double en = (2 * a * b * d + a * a * a * std::log((b + d) / a) + b * b * b * std::log((a + d) / b)) / (6 * a * b);
  const double area = 4 * a * b, force = g.pad.stiffness_pa_per_m * req.settings.pad_depth * area;
  for (const PlanCandidate& c : r.candidates) {
    if (c.status != CandidateStatus::kValid) continue;
    EXPECT_EQ(c.stress_model, StressModel::kFlat);
    const Eigen::Vector3d y = c.X_OG.linear().col(1);
    EXPECT_NEAR(y.cwiseAbs().maxCoeff(), 1.0, 1e-6) << "closing along a face normal";
    EXPECT_NEAR(c.contact_width, 0.05, 2e-5);  // first touch of a slightly tilted pad
    for (const PadResult& p : c.pads) {
      EXPECT_NEAR(p.area, area, 1e-3 * area);
      EXPECT_NEAR(p.force, force, 5e-3 * force);  // the hand fit seats the pad to a fraction of a mrad
      EXPECT_NEAR(p.e_n, en, 2e-3 * en);
    }
  }
}

// A drum 180 mm across (the stroke is 150 mm), 100 mm tall, flat ends: no valid grasp, and the
// plan says that no part of it fits between the fingers, with its narrowest section.
TEST(Planner, WiderThanTheStrokeSaysSo) {
  const testing::Soup s = testing::revolution({{0.09, 0.0}, {0.09, 0.05}, {0.09, 0.1}}, 96);
  const Mesh drum = build_mesh(s.vertices, s.triangles, "drum");
  Planner planner;
  PlanRequest req;
  req.mesh = &drum;
  req.settings = fast_settings();
  const PlanResult r = planner.plan(req);
  EXPECT_EQ(r.valid, 0);
  EXPECT_NE(r.message.find("no part of the object is narrower than the gripper's 150 mm stroke (its narrowest "
                           "section across the table normal is 180 mm, 0.5 mm up)"),
            std::string::npos)
      << r.message;  // the 8 directions meet the 96-gon at its corners; the first slice 0.5 mm up
}

}  // namespace
}  // namespace quadgrasp
