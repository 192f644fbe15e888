// The planner's phases (Planner::plan, docs/method.md section 10), private to the planner and
// its tests: the per-mesh object data, the candidates as generated, the per-candidate state
// (Item) and one function per phase. Planner::plan runs them in this order:
//   generate          the candidates of every surface once (the finest level it appears at),
//                     the planar pairs and the width-profile constrictions;
//   precheck          (parallel) stroke, the table on the approach, first touch, and for a
//                     paper pattern the collision at the approach opening (approach_check);
//   probe_budget      of each surface's search candidates, those of the 2 x search_fits twin keys
//                     with the largest e_n at first touch go on to approach_check;
//   pick_primaries    the first of each twin key (generation order) is fitted, its later twins
//                     mirror it;
//   fit_budget        of each surface's search primaries, the search_fits largest e_n are fitted;
//   fit_and_evaluate  (parallel) a primary's hand fit, contact, stability and lift margin,
//   postcheck         then its checks at the fitted pose: collision, mesh gap, reach and, last,
//                     lift_check;
//   evaluate_twin     (parallel) mirror_twin (the primary's fit with the pads exchanged), then
//                     postcheck;
//   collect           the candidates in generation order with the counters;
//   rank_candidates   valid by score, clearance, IK margin, id; ranks 1..n; max_candidates.
// The parallel phases write only their own Item and read the PlanContext, which nothing writes
// while they run: the plan is the serial one for any number of threads.
#pragma once

#include "planner/planner.hpp"

#include "clustering/approximate.hpp"
#include "clustering/cluster.hpp"
#include "collision/collision.hpp"
#include "handfit/handfit.hpp"
#include "surfaces/planar.hpp"
#include "surfaces/profile.hpp"
#include "surfaces/surfaces.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstddef>
#include <deque>
#include <exception>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace quadgrasp::planner_detail {

using Clock = std::chrono::steady_clock;

inline double ms_since(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

/// A number as the reasons print it.
std::string num(double v, int precision = 4);

// Everything per mesh that does not depend on the settings: the merge tree (the expensive
// part), the cuts per level, the centre of mass and the collision scene.
struct ObjectData {
  std::string hash;
  MergeTree tree;
  std::map<double, Approximation> approx;
  std::map<double, SurfaceSet> surfaces;
  std::vector<PlanarRegion> planar;  // the flat regions (surfaces/planar.hpp)
  Eigen::Vector3d com = Eigen::Vector3d::Zero();
  double rho = 0.0;
  std::unique_ptr<CollisionScene> scene;
};

struct Work {
  Candidate cand;
  double level;
};

struct Exclusion {
  CandidateStatus status;
  std::string reason;
};

// A width-profile constriction as the pads see it: on each side of the plane through the grasp
// point across the closing axis, the quadric fitted (Taubin) to the faces near the extreme
// section point, bounded by their extent; and those faces (the target).
struct ProfileTarget {
  ProfileConstriction neck;  // as the width profile found it
  Constriction cons;
  std::vector<QuadricPatch> patches;
  std::vector<int> faces;  // sorted
};

/// The candidates of a plan in generation order and what they index (Candidate::planar_pair,
/// Candidate::profile).
struct Generated {
  std::vector<Work> work;
  std::vector<PlanarPair> planar_pairs;
  std::vector<ProfileTarget> profile_targets;
  /// Grooves of the width profile too shallow for the pads (no candidates; named in the message).
  std::vector<ProfileConstriction> shallow_grooves;
};

/// Phase "generate": the candidates of obj's surfaces at `levels` (sorted, each surface once, at
/// the finest level it appears at) and of settings.surface_types, then with the search the
/// planar pairs and the width-profile constrictions across the table normal `up` (level 0).
Generated generate(const Mesh& mesh, const PlannerSettings& settings, const ObjectData& obj,
                   const std::vector<double>& levels, const Eigen::Vector3d& up);

// One candidate on its way through the checks: written by one thread at a time, read by the
// next phase after the threads have joined.
struct Item {
  PlanCandidate pc;
  std::optional<Exclusion> ex;       // the exclusion, once one check fails
  bool fit = false;                  // passed the checks before the hand fit
  std::string tkey;                  // its twin key (when `fit`)
  std::size_t primary = 0;           // the item whose hand fit it has (itself for a primary)
  bool has_twins = false;
  bool search = false;               // a search candidate (not one of the paper's patterns)
  bool probed = false;               // passed the checks up to the first-touch probe
  double proxy = 0.0;                // e_n sum of the first-touch probe at the generated pose, m
  std::optional<Exclusion> fit_ex;   // a primary's hand fit, contact and stability verdict
  PlanCandidate fitted;              // a primary with twins: its candidate as fitted
  // The object model the pads press on.
  bool two = false;                  // a constriction: two quadrics cut by a plane
  const Quadric* q1 = nullptr;       // the (first) target cluster's quadric
  Constriction cons;
  std::vector<QuadricPatch> patches;
  const std::vector<int>* target = nullptr;  // the target patch's faces (sorted)
  double ms_collision = 0, ms_contact = 0, ms_handfit = 0, ms_reach = 0;
  std::exception_ptr error;          // raised while evaluating it
};

/// What the per-candidate phases read: the request, the object, the candidates and the
/// per-plan constants of the checks. Nothing writes it while they run (the target patches are
/// built once each, by whichever candidate needs one first).
class PlanContext {
 public:
  PlanContext(const Mesh& mesh, const PlannerSettings& settings, const ObjectData& obj, Generated gen,
              const Eigen::Vector3d& plane_p, const Eigen::Vector3d& plane_n);

  const Mesh& mesh;
  const MeshContactIndex mesh_index;  // the pads pressed on the mesh itself (width-profile grasps)
  const PlannerSettings& S;
  const GripperModel& G;
  const PadSpec pad;
  const ObjectData& obj;
  const Generated gen;
  const Eigen::Vector3d plane_p, plane_n;  // the support plane in O (a point, the up normal)
  ContactOptions fit_opts;           // the pads during the first-touch probe and the hand fit
  HandFitOptions hopt;
  CollisionRequest creq;             // the hand fit's clearance
  const std::vector<int> none;       // the rigid parts may touch nothing, the target included

  /// The target patch (the faces the pads may touch) of candidate i's (level, clusters).
  const std::vector<int>& target_of(std::size_t i) const;
  /// The gripper against the object (Fig. 3): the rigid parts (palm, fingers) against all of
  /// it, the pads against everything but `target` (their contact faces set back by
  /// `allowance`); with `approach`, along the approach path too.
  CollisionResult gripper_hits(const Eigen::Isometry3d& X, double opening, double allowance, bool approach,
                               const std::vector<int>& target) const;
  /// The pads press on the item's bounded surface(s).
  PadContact press(const Item& it, const PadFrame& f, const ContactOptions& co) const;

 private:
  struct TargetSlot {
    std::once_flag once;
    std::vector<int> faces;
  };
  mutable std::deque<TargetSlot> target_slots_;
  std::vector<std::size_t> slot_of_;
};

/// The gripper's boxes against a half-space (the table: solid where (x - p).n < 0): smallest
/// signed distance of any box corner from the plane.
double plane_clearance(const GripperModel& g, const Eigen::Isometry3d& X_OG, double opening,
                       const Eigen::Vector3d& p, const Eigen::Vector3d& n);

/// The same key for a candidate and its finger-swapped twin (closing direction reversed).
std::string twin_key(const Candidate& c, double level);
/// The surface a candidate is on: its type, level and clusters (or planar pair, or profile).
std::string surface_key(const Work& w);

/// Phase "precheck" of candidate i: fills items[i].pc from the candidate; stroke, the table on
/// the approach (a search grasp coming down at it raised off it when it can be), the object
/// model the pads press on, first touch; a paper pattern goes on to approach_check.
void precheck(const PlanContext& ctx, std::size_t i, Item& it);
/// The collision at the approach opening and along the approach path, the last check before
/// the hand fit: sets it.fit or it.ex.
void approach_check(const PlanContext& ctx, std::size_t i, Item& it);

/// Phase 1b, the search's budget for approach_check: of each surface's search candidates (before
/// first_error) that passed the probe, those of the 2 x search_fits twin keys with the largest
/// e_n at first touch (ties: generation order) are returned, in generation order; the others are
/// excluded with that reason.
std::vector<std::size_t> probe_budget(std::vector<Item>& items, const std::vector<Work>& work,
                                      std::size_t first_error, int search_fits);
/// Phase 2: among the items before first_error that passed approach_check, in generation order,
/// the first of each twin key is a primary, the later ones its twins.
void pick_primaries(std::vector<Item>& items, std::size_t first_error, std::vector<std::size_t>& primaries,
                    std::vector<std::size_t>& twins);
/// Phase 2b, the search's budget for the hand fit: of each surface's search primaries the
/// search_fits with the largest e_n at first touch stay; the others leave `primaries`, excluded
/// with that reason. The paper's patterns always stay.
void fit_budget(std::vector<Item>& items, const std::vector<Work>& work, std::vector<std::size_t>& primaries,
                int search_fits);

/// A primary's hand fit, contact and stability (and with a mass its lift margin): its verdict.
std::optional<Exclusion> fit_and_evaluate(const PlanContext& ctx, Item& it);
/// The pad force (each) that carrying mass_kg against gravity (-up) needs at pc's pads (their
/// points and e_n) about the centre of mass `com`, and the lift margin min(pad forces,
/// max_force) / that (docs/method.md section 7): sets pc.lift_force_needed and pc.lift_margin.
void lift_margin(PlanCandidate& pc, const Eigen::Vector3d& com, const Eigen::Vector3d& up, double mass_kg,
                 double mu, double max_force);
/// The lift check: with a mass, a margin below 1 (or not a number) excludes the grasp as
/// unstable with the forces in the reason.
std::optional<Exclusion> lift_check(const PlanCandidate& pc, double mass_kg, double max_force);
/// The checks at the fitted pose: collision, the mesh under the pads, reach, then lift_check.
void postcheck(const PlanContext& ctx, Item& it);

/// A twin's candidate from its primary's as fitted: the pose turned by pi about the approach
/// axis, the pads exchanged, the fit's and the contacts' numbers, twin_of.
void mirror_twin(const PlanCandidate& fitted, PlanCandidate& pc);
/// Phase 4 for one twin: mirror_twin, then the primary's verdict or postcheck.
void evaluate_twin(const PlanContext& ctx, const Item& primary, Item& it);

/// Phase 5: the items' candidates in generation order into res with their status and the
/// counters, and the per-candidate stages' summed times.
void collect(std::vector<Item>& items, PlanResult& res);
/// Valid candidates by score (descending); ties (within 1e-9) by clearance, then IK limit margin
/// (descending), then id; the excluded after them by id. Ranks 1..n over the valid; then at
/// most max_candidates (0 = all).
void rank_candidates(std::vector<PlanCandidate>& candidates, int max_candidates);
/// The plan's message: the counts, and with no valid candidate the exclusions by status and
/// whether any section of the mesh across `up` fits the stroke.
std::string plan_message(const PlanResult& res, const Mesh& mesh, const Eigen::Vector3d& up, double stroke);
/// Why the width profile's constrictions got no grasp, for the message ("" when each has a valid
/// one and no groove was too shallow): per neck without a valid candidate its height, width and
/// how long it stays within the pads' press against the pad's shortest side, the pads' first
/// touch and the commonest exclusion; per shallow groove its depth against the press. At most 4.
std::string neck_notes(const PlanContext& ctx, const std::vector<Item>& items, const Mesh& mesh,
                       const Eigen::Vector3d& up);

/// f(i) for every i in [0, n) on up to `threads` threads, the calling one among them; the
/// indices are handed out one at a time in increasing order. f must not throw. A thread that
/// cannot be started is done without (the others, at least the caller, take its share).
template <class F>
void parallel_for(int threads, std::size_t n, const F& f) {
  const std::size_t t = std::min(static_cast<std::size_t>(std::max(threads, 1)), n);
  if (t <= 1) {
    for (std::size_t i = 0; i < n; ++i) f(i);
    return;
  }
  std::atomic<std::size_t> next{0};
  const auto run = [&] {
    for (std::size_t i; (i = next.fetch_add(1, std::memory_order_relaxed)) < n;) f(i);
  };
  std::vector<std::thread> pool;
  pool.reserve(t - 1);
  for (std::size_t k = 1; k < t; ++k) {
    try {
      pool.emplace_back(run);
    } catch (...) {  // std::system_error: no more threads now
      break;
    }
  }
  run();
  for (std::thread& th : pool) th.join();
}

/// body(i, items[i]) for the listed items on the threads; an exception is kept with its item,
/// and first_error lowered to the first item that raised one (later phases skip the items
/// after it).
template <class Body>
void run_phase(int threads, std::vector<Item>& items, const std::vector<std::size_t>& todo, std::size_t& first_error,
               const Body& body) {
  parallel_for(threads, todo.size(), [&](std::size_t k) {
    Item& it = items[todo[k]];
    try {
      body(todo[k], it);
    } catch (...) {
      it.error = std::current_exception();
    }
  });
  for (std::size_t i : todo)
    if (items[i].error) first_error = std::min(first_error, i);
}

}  // namespace quadgrasp::planner_detail
