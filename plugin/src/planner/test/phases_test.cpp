// The planner's phases on their own (planner/phases.hpp): the ranking (score, then clearance,
// then IK margin, then id; ranks over the valid only; max_candidates), the twin mirroring (the
// primary's fit with the pads exchanged and the pose turned about the approach axis), the lift
// check against a hand-computed case, and the search's two budgets (which candidates go on and
// the reasons of the others).
#include "planner/phases.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

namespace quadgrasp::planner_detail {
namespace {

PlanCandidate valid(int id, double score, double clearance = 0.0, double ik_margin = 0.0) {
  PlanCandidate c;
  c.id = id;
  c.status = CandidateStatus::kValid;
  c.score = score;
  c.clearance = clearance;
  c.ik_limit_margin = ik_margin;
  return c;
}

PlanCandidate excluded(int id, double score) {
  PlanCandidate c = valid(id, score);
  c.status = CandidateStatus::kCollision;
  return c;
}

std::vector<int> ids(const std::vector<PlanCandidate>& cs) {
  std::vector<int> out;
  for (const PlanCandidate& c : cs) out.push_back(c.id);
  return out;
}

std::vector<int> ranks(const std::vector<PlanCandidate>& cs) {
  std::vector<int> out;
  for (const PlanCandidate& c : cs) out.push_back(c.rank);
  return out;
}

TEST(RankCandidates, ByScoreThenClearanceThenIkMarginThenId) {
  std::vector<PlanCandidate> cs = {
      excluded(1, 9.0),                 // excluded: after the valid, whatever its score
      valid(2, 0.010),
      valid(3, 0.020),                  // best score
      valid(4, 0.010 + 1e-10, 0.003),   // ties 2 on score (within 1e-9), larger clearance
      excluded(5, 1.0),
      valid(6, 0.010, 0.003, 0.5),      // ties 4 on score and clearance, larger IK margin
      valid(7, 0.010, 0.003, 0.5),      // ties 6 on everything: by id
      valid(8, 0.010, INFINITY, 0.9),   // a clearance that is not finite counts as 0 (ties 2)
  };
  rank_candidates(cs, 0);
  EXPECT_EQ(ids(cs), (std::vector<int>{3, 6, 7, 4, 8, 2, 1, 5}));
  EXPECT_EQ(ranks(cs), (std::vector<int>{1, 2, 3, 4, 5, 6, 0, 0}));
}

TEST(RankCandidates, MaxCandidatesKeepsTheBestAndZeroKeepsAll) {
  std::vector<PlanCandidate> cs = {excluded(1, 0.0), valid(2, 0.01), valid(3, 0.03), valid(4, 0.02)};
  std::vector<PlanCandidate> all = cs;
  rank_candidates(cs, 2);
  EXPECT_EQ(ids(cs), (std::vector<int>{3, 4}));
  EXPECT_EQ(ranks(cs), (std::vector<int>{1, 2}));
  rank_candidates(all, 0);
  EXPECT_EQ(ids(all), (std::vector<int>{3, 4, 2, 1}));
  std::vector<PlanCandidate> more = {valid(1, 0.01)};
  rank_candidates(more, 5);  // fewer than the cap: all of them
  EXPECT_EQ(ids(more), (std::vector<int>{1}));
  EXPECT_EQ(more[0].rank, 1);
}

TEST(MirrorTwin, ThePrimarysFitWithThePadsExchanged) {
  PlanCandidate t;
  t.id = 7;
  t.X_OG = Eigen::Translation3d(0.01, 0.02, 0.03) * Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized());
  t.contact_width = 0.031;
  t.opening = 0.041;
  t.clearance = 0.004;
  t.handfit_converged = true;
  t.handfit_residual = 1e-5;
  t.handfit_iterations = 12;
  t.pads[0].e_n = 0.001;
  t.pads[0].point = Eigen::Vector3d(0, -0.015, 0);
  t.pads[1].e_n = 0.002;
  t.pads[1].point = Eigen::Vector3d(0, 0.016, 0);
  t.contact_condition = 2;
  t.stability_index = 0.0123;
  t.mu_sum_e_n = 0.0015;
  t.lift_force_needed = 3.5;
  t.lift_margin = 1.25;
  t.score = 0.0123;

  PlanCandidate pc;
  pc.id = 9;
  pc.pattern = 3;
  mirror_twin(t, pc);
  EXPECT_EQ(pc.id, 9);  // its own identity stays
  EXPECT_EQ(pc.pattern, 3);
  EXPECT_EQ(pc.twin_of, 7);
  EXPECT_EQ(pc.pads[0].e_n, 0.002);
  EXPECT_EQ(pc.pads[1].e_n, 0.001);
  EXPECT_EQ(pc.pads[0].point, t.pads[1].point);
  EXPECT_EQ(pc.pads[1].point, t.pads[0].point);
  // Turned by pi about the approach axis (z of G): the same origin and approach, x and y reversed.
  EXPECT_TRUE(pc.X_OG.translation().isApprox(t.X_OG.translation(), 1e-15));
  EXPECT_TRUE(pc.X_OG.linear().col(2).isApprox(t.X_OG.linear().col(2), 1e-15));
  EXPECT_TRUE(pc.X_OG.linear().col(1).isApprox(-t.X_OG.linear().col(1), 1e-15));
  EXPECT_TRUE(pc.X_OG.linear().col(0).isApprox(-t.X_OG.linear().col(0), 1e-15));
  EXPECT_EQ(pc.contact_width, 0.031);
  EXPECT_EQ(pc.opening, 0.041);
  EXPECT_EQ(pc.clearance, 0.004);
  EXPECT_TRUE(pc.handfit_converged);
  EXPECT_EQ(pc.handfit_residual, 1e-5);
  EXPECT_EQ(pc.handfit_iterations, 12);
  EXPECT_EQ(pc.contact_condition, 2);
  EXPECT_EQ(pc.stability_index, 0.0123);
  EXPECT_EQ(pc.mu_sum_e_n, 0.0015);
  EXPECT_EQ(pc.lift_force_needed, 3.5);
  EXPECT_EQ(pc.lift_margin, 1.25);
  EXPECT_EQ(pc.score, 0.0123);
}

// Pads at x = -+3 cm with e_n 2 mm each, the centre of mass 2 cm off the grasp axis across the
// table normal (z), 100 g, mu 0.5: the weight 0.981 N is across the axis, its torque about the
// axis 0.02 x 0.981 = 0.01962 N m, so F_need = hypot(0.981 / (2 x 0.5), 0.01962 / (0.5 x 0.004))
// = hypot(0.981, 9.81) N.
PlanCandidate lift_case(double force0, double force1) {
  PlanCandidate pc;
  pc.pads[0].point = Eigen::Vector3d(-0.03, 0, 0);
  pc.pads[1].point = Eigen::Vector3d(0.03, 0, 0);
  pc.pads[0].e_n = pc.pads[1].e_n = 0.002;
  pc.pads[0].force = force0;
  pc.pads[1].force = force1;
  return pc;
}

TEST(LiftCheck, NeedAndMarginAgainstTheHandComputedCase) {
  const Eigen::Vector3d com(0, 0.02, 0), up = Eigen::Vector3d::UnitZ();
  const double need = std::hypot(0.981, 9.81);
  PlanCandidate weak = lift_case(5.0, 6.0);
  lift_margin(weak, com, up, 0.1, 0.5, 20.0);
  EXPECT_NEAR(weak.lift_force_needed, need, 1e-9);
  EXPECT_NEAR(weak.lift_margin, 5.0 / need, 1e-9);  // the weaker pad's force
  const std::optional<Exclusion> ex = lift_check(weak, 0.1, 20.0);
  ASSERT_TRUE(ex);
  EXPECT_EQ(ex->status, CandidateStatus::kUnstable);
  EXPECT_EQ(ex->reason, "cannot carry its weight at the planned press: the pads give 5 N, carrying 100 g needs 9.86 "
                        "N per pad (lift margin 0.51)");

  // The gripper's force limits what the pads give.
  PlanCandidate capped = lift_case(50.0, 60.0);
  lift_margin(capped, com, up, 0.1, 0.5, 8.0);
  EXPECT_NEAR(capped.lift_margin, 8.0 / need, 1e-9);
  ASSERT_TRUE(lift_check(capped, 0.1, 8.0));

  PlanCandidate strong = lift_case(12.0, 11.0);
  lift_margin(strong, com, up, 0.1, 0.5, 20.0);
  EXPECT_NEAR(strong.lift_margin, 11.0 / need, 1e-9);
  EXPECT_FALSE(lift_check(strong, 0.1, 20.0));
  EXPECT_FALSE(lift_check(weak, 0.0, 20.0));  // no mass: no check

  // The centre of mass on the grasp axis: no torque, only the friction across it.
  PlanCandidate centred = lift_case(5.0, 6.0);
  lift_margin(centred, Eigen::Vector3d(0.01, 0, 0), up, 0.1, 0.5, 20.0);
  EXPECT_NEAR(centred.lift_force_needed, 0.981, 1e-12);
  // No torsion (e_n 0) with a torque: nothing carries it.
  PlanCandidate point = lift_case(5.0, 6.0);
  point.pads[0].e_n = point.pads[1].e_n = 0.0;
  lift_margin(point, com, up, 0.1, 0.5, 20.0);
  EXPECT_EQ(point.lift_force_needed, INFINITY);
  EXPECT_EQ(point.lift_margin, 0.0);
  EXPECT_TRUE(lift_check(point, 0.1, 20.0));
}

// Search items on one surface (a cylinder's cluster 4 at 1 mm) with their first-touch e_n and
// twin keys.
Work cylinder_work(int pattern) {
  Work w;
  w.cand.surface = GraspSurface::kCylinder;
  w.cand.pattern = pattern;
  w.cand.clusters = {4};
  w.level = 1e-3;
  return w;
}

Item search_item(double proxy, const std::string& tkey) {
  Item it;
  it.search = it.probed = true;
  it.proxy = proxy;
  it.tkey = tkey;
  return it;
}

TEST(SearchBudget, TheProbeKeepsTheTwinKeysWithTheLargestEn) {
  std::vector<Work> work;
  std::vector<Item> items;
  const auto add = [&](Work w, Item it) {
    work.push_back(std::move(w));
    items.push_back(std::move(it));
  };
  add(cylinder_work(10), search_item(0.0010, "a"));
  add(cylinder_work(11), search_item(0.0030, "b"));
  add(cylinder_work(12), search_item(0.0020, "c"));
  add(cylinder_work(13), search_item(0.0005, "b"));  // b's twin: goes on with it
  add(cylinder_work(14), search_item(0.0040, "d"));
  Item paper;                                           // a paper pattern: not in the budget
  add(cylinder_work(0), paper);
  Work other = cylinder_work(15);
  other.cand.clusters = {5};                            // another surface: its own budget
  add(other, search_item(0.0001, "e"));
  Item out = search_item(0.0050, "f");
  out.ex = Exclusion{CandidateStatus::kStroke, "too wide"};  // excluded before: stays so
  add(cylinder_work(16), out);

  // search_fits 1: two twin keys per surface, d and b (largest e_n), with b's twin.
  const std::vector<std::size_t> next = probe_budget(items, work, items.size(), 1);
  EXPECT_EQ(next, (std::vector<std::size_t>{1, 3, 4, 6}));
  for (std::size_t i : {1, 3, 4, 5, 6}) EXPECT_FALSE(items[i].ex) << i;
  for (std::size_t i : {0, 2}) {
    ASSERT_TRUE(items[i].ex) << i;
    EXPECT_EQ(items[i].ex->status, CandidateStatus::kOther);
  }
  EXPECT_EQ(items[0].ex->reason, "not checked: 2 search grasps on this surface have a larger e_n at first touch "
                                 "(1 mm here)");
  EXPECT_EQ(items[2].ex->reason, "not checked: 2 search grasps on this surface have a larger e_n at first touch "
                                 "(2 mm here)");
  EXPECT_EQ(items[7].ex->reason, "too wide");

  // Items at and after the first error are left alone.
  std::vector<Item> again(items.size());
  for (std::size_t i = 0; i < items.size(); ++i) again[i] = search_item(items[i].proxy, items[i].tkey);
  EXPECT_EQ(probe_budget(again, work, 2, 1), (std::vector<std::size_t>{0, 1}));
}

TEST(SearchBudget, TheFitKeepsTheSearchFitsLargestEnPerSurface) {
  std::vector<Work> work = {cylinder_work(10), cylinder_work(0), cylinder_work(11), cylinder_work(12),
                            cylinder_work(13)};
  std::vector<Item> items = {search_item(0.002, "a"), Item{}, search_item(0.003, "b"), search_item(0.002, "c"),
                             search_item(0.001, "d")};
  for (std::size_t i = 0; i < items.size(); ++i) items[i].pc.id = static_cast<int>(i) + 1;
  std::vector<std::size_t> primaries = {0, 1, 2, 3, 4};
  fit_budget(items, work, primaries, 2);
  // b, then a before c (equal e_n: generation order); the paper pattern always.
  EXPECT_EQ(primaries, (std::vector<std::size_t>{0, 1, 2}));
  for (std::size_t i : {3, 4}) {
    ASSERT_TRUE(items[i].ex) << i;
    ASSERT_TRUE(items[i].fit_ex) << i;
    EXPECT_EQ(items[i].ex->status, CandidateStatus::kOther);
    EXPECT_EQ(items[i].fitted.id, items[i].pc.id);  // its twins mirror it as it is
  }
  EXPECT_EQ(items[3].ex->reason,
            "not fitted: 2 search candidates on this surface have a larger e_n at first touch (2 mm here)");
  EXPECT_EQ(items[4].ex->reason,
            "not fitted: 2 search candidates on this surface have a larger e_n at first touch (1 mm here)");
  std::vector<std::size_t> few = {0, 2};
  fit_budget(items, work, few, 2);  // within the budget: all stay
  EXPECT_EQ(few, (std::vector<std::size_t>{0, 2}));
}

TEST(PickPrimaries, TheFirstOfEachTwinKeyInGenerationOrder) {
  std::vector<Item> items(5);
  const char* keys[] = {"x", "y", "x", "z", "y"};
  for (std::size_t i = 0; i < items.size(); ++i) {
    items[i].fit = true;
    items[i].tkey = keys[i];
  }
  items[3].fit = false;  // excluded before the hand fit
  std::vector<std::size_t> primaries, twins;
  pick_primaries(items, items.size(), primaries, twins);
  EXPECT_EQ(primaries, (std::vector<std::size_t>{0, 1}));
  EXPECT_EQ(twins, (std::vector<std::size_t>{2, 4}));
  EXPECT_EQ(items[2].primary, 0u);
  EXPECT_EQ(items[4].primary, 1u);
  EXPECT_TRUE(items[0].has_twins);
  EXPECT_TRUE(items[1].has_twins);
}

TEST(TwinKey, TheSameForACandidateAndItsFingerSwappedTwin) {
  Candidate c;
  c.surface = GraspSurface::kCylinder;
  c.nodes = {3};
  c.X_OG = Eigen::Translation3d(0.01, 0, 0.05) * Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ());
  Candidate twin = c;
  twin.X_OG = c.X_OG * Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ());
  EXPECT_EQ(twin_key(c, 1e-3), twin_key(twin, 1e-3));
  Candidate turned = c;
  turned.X_OG = c.X_OG * Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ());
  EXPECT_NE(twin_key(c, 1e-3), twin_key(turned, 1e-3));
  EXPECT_NE(twin_key(c, 1e-3), twin_key(c, 2e-3));
}

}  // namespace
}  // namespace quadgrasp::planner_detail
