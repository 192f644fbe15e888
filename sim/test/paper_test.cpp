// The paper's experiment in simulation (Tsuji et al. 2014, Sec. VI; issue 5): the tokkuri
// (268 g) grasped at its neck by the planner's best constriction grasp, the PET bottle (350 g)
// grasped at its cap, the same torque ramp about the grasp axis on both, and the same wrist tilt
// at the same grip force. Prints every number;
// asserts only what the physics gives robustly (see sim/README.md for the measured values).
#include "mesh/mesh.hpp"
#include "planner/planner.hpp"
#include "sim_test_util.hpp"
#include "trial.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

namespace quadgrasp::sim {
namespace {

const std::string kObjects = std::string(QG_SOURCE_DIR) + "/models/objects/";


/// `r.max_disturbance_sustained` is a torque (N*m) under the torque ramp and an angle (rad)
/// under the tilt.
void print(const std::string& what, const TrialResult& r, const char* unit = "N*m") {
  std::printf("%-34s %s\n%34s reason %s, sustained %.4f %s, torsion capacity %.4f N*m, grip %.1f N, "
              "contacts %d+%d, rtf %.1f\n",
              what.c_str(), r.message.c_str(), "", to_string(r.failure_reason), r.max_disturbance_sustained, unit,
              r.torsion_capacity_nm, r.grip_force_n, r.pad_contacts[0], r.pad_contacts[1],
              r.sim_time_s / r.wall_time_s);
}

struct Planned {
  Mesh mesh;
  PlannerSettings settings;
  PlanResult plan;
};

Planned plan(const std::string& name) {
  Planned p{load_mesh(kObjects + name + ".ply"), PlannerSettings{}, {}};
  // The paper's experiment with the paper's candidates (its fixed patterns): the default search
  // ranks a width-profile neck grasp first on the tokkuri, whose planned torsion capacity the
  // simulator does not reach (0.134 vs 0.084 N*m); ranking by what holds is issue 18.
  p.settings.candidates = CandidateMode::kPaper;
  Planner planner;
  PlanRequest req;
  req.mesh = &p.mesh;
  req.settings = p.settings;
  p.plan = planner.plan(req);
  return p;
}

TrialResult run(const Planned& p, const PlanCandidate& c, double mass) {
  TrialRequest q = request_from_candidate(p.mesh, c, p.settings);
  q.mass_kg = mass;
  q.settings.disturb = Disturbance::kTorque;
  q.settings.disturb_rate = 0.2;
  return run_trial(q);
}

/// The best valid candidate of a kind that the simulator can execute (skipping those whose arm
/// hits the table or that cannot be reached on a continuous path), with its rank.
const PlanCandidate* best_executable(const Planned& p, bool constriction, double mass, TrialResult* out) {
  for (const PlanCandidate& c : p.plan.candidates) {
    if (c.status != CandidateStatus::kValid || is_constriction(c.surface) != constriction) continue;
    const TrialResult r = run(p, c, mass);
    print("  #" + std::to_string(c.id) + " rank " + std::to_string(c.rank) + " " + to_string(c.surface), r);
    if (r.failure_reason == FailureReason::kCollision || r.failure_reason == FailureReason::kUnreachable) continue;
    *out = r;
    return &c;
  }
  return nullptr;
}

TEST(Paper, TokkuriNeckHoldsAndOutlastsThePetBottleCap) {
  const Planned tokkuri = plan("tokkuri");
  std::printf("tokkuri: best constriction candidates (268 g):\n");
  TrialResult neck;
  const PlanCandidate* nc = best_executable(tokkuri, true, 0.268, &neck);
  ASSERT_NE(nc, nullptr) << "no executable constriction grasp of the tokkuri";
  std::printf("tokkuri: best convex candidates (268 g):\n");
  TrialResult convex;
  const PlanCandidate* cc = best_executable(tokkuri, false, 0.268, &convex);

  // The PET bottle's cap (radius 15.2 mm, z 0.188-0.206 m): a side grasp at its middle,
  // approached horizontally like the paper's experiment (the planner's neck/cap candidates of
  // pet_bottle_1 are a hyperboloid at the tamper band, out of reach by 1 mm at this placement).
  const Mesh pet = load_mesh(kObjects + "pet_bottle_1.ply");
  TrialRequest q = testutil::side_grasp(pet, 0.0152, 0.197, 0.35);
  q.settings.disturb = Disturbance::kTorque;
  q.settings.disturb_rate = 0.2;
  const TrialResult cap = run_trial(q);

  std::printf("\n== summary (mu 0.5, pads pressed 2 mm past first touch, torque ramp 0.2 N*m/s)\n");
  print("tokkuri neck #" + std::to_string(nc->id) + " " + to_string(nc->surface), neck);
  if (cc) print("tokkuri convex #" + std::to_string(cc->id) + " " + to_string(cc->surface), convex);
  else std::printf("tokkuri convex: none executable\n");
  print("PET bottle cap (350 g)", cap);
  std::printf("planned: tokkuri neck index %.2f mm, mu*sum(e_n) %.2f mm, pad forces %.1f/%.1f N\n",
              1e3 * nc->stability_index, 1e3 * nc->mu_sum_e_n, nc->pads[0].force, nc->pads[1].force);

  // Robust: the neck grasp lifts and holds the tokkuri, then resists the torque ramp for a
  // while before it slips, about as much as its contacts' torsional capacity; the cap grasp
  // holds the bottle.
  EXPECT_EQ(neck.failure_reason, FailureReason::kNone) << neck.failure_message;
  EXPECT_TRUE(neck.held);
  EXPECT_TRUE(neck.slipped);
  EXPECT_GT(neck.max_disturbance_sustained, 0.04);
  EXPECT_NEAR(neck.max_disturbance_sustained, neck.torsion_capacity_nm, 0.3 * neck.torsion_capacity_nm);
  EXPECT_TRUE(cap.held) << cap.message;
  EXPECT_EQ(cap.failure_reason, FailureReason::kNone) << cap.failure_message;
  // Pressed to the same 2 mm the cap sustains more torque (measured 0.221 against 0.060 N*m):
  // the creased neck's two narrow contact bands take about 10 N at 2 mm, the cap's full pads
  // 36 N. Per newton of grip the two are alike (6.1 and 6.2 mm). Printed, not asserted.

  // The paper's experiment: the same grip force (10 N per finger) and the wrist tilted about the
  // grasp axis, so that gravity twists each grasp with m g d sin(tilt). The cap, far above the
  // bottle's centre of mass, starts to turn at a smaller tilt than the neck (measured 11 against
  // 21 deg), and a tilt halfway between the two makes the bottle slip while the tokkuri holds.
  auto tilted = [](TrialRequest t, double max_rad) {
    t.settings.grip_force_n = 10.0;
    t.settings.disturb = Disturbance::kTilt;
    t.settings.disturb_rate = 0;  // the default tilt rate
    t.settings.disturb_max = max_rad;
    return t;
  };
  TrialRequest nq = request_from_candidate(tokkuri.mesh, *nc, tokkuri.settings);
  nq.mass_kg = 0.268;
  const TrialResult neck_tilt = run_trial(tilted(nq, 0));
  const TrialResult cap_tilt = run_trial(tilted(q, 0));
  print("tokkuri neck, 10 N, tilt", neck_tilt, "rad");
  print("PET bottle cap, 10 N, tilt", cap_tilt, "rad");
  ASSERT_EQ(neck_tilt.failure_reason, FailureReason::kNone) << neck_tilt.failure_message;
  ASSERT_EQ(cap_tilt.failure_reason, FailureReason::kNone) << cap_tilt.failure_message;
  ASSERT_TRUE(neck_tilt.slipped && cap_tilt.slipped);
  EXPECT_GT(neck_tilt.max_disturbance_sustained, 1.4 * cap_tilt.max_disturbance_sustained);
  const double between = 0.5 * (neck_tilt.max_disturbance_sustained + cap_tilt.max_disturbance_sustained);
  const TrialResult neck_mid = run_trial(tilted(nq, between));
  const TrialResult cap_mid = run_trial(tilted(q, between));
  std::printf("tilted to %.1f deg at 10 N:\n", between * 180 / M_PI);
  print("  tokkuri neck", neck_mid, "rad");
  print("  PET bottle cap", cap_mid, "rad");
  EXPECT_TRUE(neck_mid.held && !neck_mid.slipped) << neck_mid.message;
  EXPECT_TRUE(cap_mid.slipped) << cap_mid.message;

  // The same two grasps with more contact points per pad (the default lumps 16 x 16 samples
  // into 2 x 2 contacts): printed for the record (sim/README.md, "Pad grid").
  for (const std::array<int, 2> grid : {std::array<int, 2>{3, 4}, std::array<int, 2>{4, 6}}) {
    TrialRequest gq = request_from_candidate(tokkuri.mesh, *nc, tokkuri.settings);
    gq.mass_kg = 0.268;
    gq.settings.disturb_rate = 0.2;
    const int sub = grid[0] == 3 ? 4 : 3;  // about the same fine sampling (12-18 per side)
    gq.physics.pad.grid = grid;
    gq.physics.pad.subsamples = sub;
    TrialRequest cq = q;
    cq.physics.pad.grid = grid;
    cq.physics.pad.subsamples = sub;
    const std::string g = " grid " + std::to_string(grid[0]) + "x" + std::to_string(grid[1]);
    print("tokkuri neck" + g, run_trial(gq));
    print("PET bottle cap" + g, run_trial(cq));
  }
}

}  // namespace
}  // namespace quadgrasp::sim
