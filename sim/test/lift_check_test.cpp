// The planner's lift check against the simulator (docs/method.md section 7, docs/sim_sweep.md):
// on the objects where, without the check, valid grasps were dropped while lifting (the duck,
// PET bottle 1, the teapot), every grasp the planner calls valid with the manifest's mass is
// picked up and held (lift 0.1 m, hold 1 s, no disturbance), and without the check some valid
// grasp is dropped: the check is what keeps those out. Every trial prints its line.
#include "mesh/mesh.hpp"
#include "planner/planner.hpp"
#include "trial.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <map>
#include <string>

namespace quadgrasp::sim {
namespace {

const std::string kObjects = std::string(QG_SOURCE_DIR) + "/models/objects/";

struct Case {
  const char* name;
  double mass_kg;  // models/objects/manifest.json
};

TrialResult lift_and_hold(const Mesh& mesh, const PlanCandidate& c, const PlannerSettings& s, double mass) {
  TrialRequest q = request_from_candidate(mesh, c, s);
  q.mass_kg = mass;
  q.settings.disturb = Disturbance::kNone;
  return run_trial(q);
}

TEST(LiftCheck, EveryValidGraspIsHeldAndWithoutTheCheckSomeAreDropped) {
  int held = 0, dropped_unchecked = 0;
  for (const Case k : {Case{"duck", 0.045}, Case{"pet_bottle_1", 0.35}, Case{"teapot", 0.32}}) {
    const Mesh mesh = load_mesh(kObjects + k.name + ".ply");
    Planner planner;
    PlanRequest req;
    req.mesh = &mesh;
    const PlanResult unchecked = planner.plan(req);
    req.settings.object_mass_kg = k.mass_kg;
    const PlanResult checked = planner.plan(req);
    ASSERT_EQ(checked.candidates.size(), unchecked.candidates.size()) << k.name;
    std::map<int, const PlanCandidate*> by_id;  // (the candidates are in rank order)
    for (const PlanCandidate& c : checked.candidates) by_id[c.id] = &c;
    for (const PlanCandidate& u : unchecked.candidates) {
      if (u.status != CandidateStatus::kValid) continue;
      ASSERT_EQ(by_id.count(u.id), 1u) << k.name << " #" << u.id;
      const PlanCandidate& c = *by_id[u.id];
      const TrialResult r = lift_and_hold(mesh, c, req.settings, k.mass_kg);
      std::printf("%s #%d %s: lift margin %.2f, %s\n", k.name, c.id, to_string(c.status), c.lift_margin,
                  r.message.c_str());
      if (c.status == CandidateStatus::kValid) {
        EXPECT_TRUE(r.held) << k.name << " #" << c.id << " (lift margin " << c.lift_margin << "): " << r.message;
        held += r.held;
      } else {
        EXPECT_LT(c.lift_margin, 1.0) << k.name << " #" << c.id << ": " << c.reason;
        dropped_unchecked += r.failure_reason == FailureReason::kDroppedLift;
      }
    }
  }
  EXPECT_GT(held, 0);
  EXPECT_GT(dropped_unchecked, 0) << "no grasp the check excludes was dropped: the test would show nothing";
}

}  // namespace
}  // namespace quadgrasp::sim
