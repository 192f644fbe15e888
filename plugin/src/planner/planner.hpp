// Stage 10, the planner: one call PlanRequest -> PlanResult that runs stages 1-9 for an object
// (DESIGN.md section 3): approximation at several error levels (clustering cached per mesh
// hash), bounded surfaces and constrictions, candidates, stroke and collision exclusion, hand
// fit, contact and stability, reach (PA10 IK at the grasp and the pre-grasp pose; with the
// support plane on, the arm's link capsules must clear it at both); then ranks the
// candidates. Every candidate is returned with its status and the numbers that explain its
// rank or its exclusion; nothing is dropped silently. Deterministic for a given input and seed,
// whatever PlannerSettings::threads is: the candidates are evaluated on several threads, with
// the same candidates, numbers, statuses, reasons and ranks as one after the other.
//
// Ranking: valid candidates by stability index (descending); ties (within 1e-9 m) by clearance
// (descending), then by IK joint-limit margin (descending), then by generation order.
// Errors: bad settings or an unusable mesh throw PlanError (std::invalid_argument) with a
// message naming the field; an object with no usable surface is a PlanResult with status
// kNoUsableSurface and an empty candidate list, not an exception.
#pragma once

#include "candidates/candidates.hpp"
#include "contact/contact.hpp"
#include "gripper/gripper.hpp"
#include "mesh/mesh.hpp"
#include "mesh/properties.hpp"  // mesh_hash, center_of_mass (the cache key, the index's centre)
#include "reach/pa10.hpp"

#include <Eigen/Geometry>

#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

namespace quadgrasp {

/// Bad plan request (settings or mesh). what() names the field and the value.
class PlanError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// Which candidates are generated (values equal the bus's planner_settings.CANDIDATES_*):
/// kSearch (the default) the paper's patterns and the search beyond them plus planar pairs
/// (docs/method.md, "The grasp search"); kPaper the paper's fixed patterns only (section IV).
enum class CandidateMode : int { kSearch = 0, kPaper = 1 };
const char* to_string(CandidateMode m);  // "search", "paper"

/// How e_n is computed (values equal the bus's planner_settings.METHOD_*).
enum class StressMethod : int { kAuto = 0, kClosedForm = 1, kNumericQuadric = 2, kNumericMesh = 3 };

struct PlannerSettings {
  /// Clustering levels (mean fit distance thresholds), m, any order; duplicates removed.
  std::vector<double> error_levels = {5e-4, 1e-3, 2e-3, 5e-3};
  double pad_depth = 0.002;        // m, the pad pressed past first touch
  double friction_mu = 0.5;
  double grip_force = 1.0;         // N, for the per-contact torque numbers
  /// The object's mass, kg: > 0 adds the lift check (a valid grasp's pads, at the planned press
  /// and at most the gripper's force, carry the weight with their friction: lift_margin >= 1,
  /// docs/method.md section 7); 0 = no check (the mass is unknown).
  double object_mass_kg = 0.0;
  StressMethod stress_method = StressMethod::kAuto;  // auto = numeric on the fitted quadric(s)
  CandidateMode candidates = CandidateMode::kSearch;
  int search_angles = 8;           // approach directions about each closing axis (4..32, x4)
  /// Of each surface's search candidates that pass the checks before the hand fit, this many
  /// (the largest e_n at first touch) are fitted; the paper's patterns always are. 1..1000.
  int search_fits = 4;
  GripperModel gripper = default_gripper();
  ArmModel arm = pa10_default();
  /// Each pad starts this far from the surface (the approach opening is the width + 2x), m.
  double approach_margin = 0.005;
  int contact_grid = 32;           // cells per pad side for the final contact evaluation
  int handfit_grid = 6;            // the same during the hand fit
  int handfit_max_evaluations = 200;
  double handfit_tolerance = 2e-4; // m: the pads must seat within this of the same depth
  /// Return at most this many candidates (valid first); 0 = all.
  int max_candidates = 0;
  std::uint64_t seed = 0;          // IK random seeds (0 = the fixed default)
  /// Bitmask of 1 << GraspSurface values (1..6); 0 = all.
  int surface_types = 0;
  bool support_plane = true;       // the table top under the object
  /// The object's pose on the table, W = the PA10 base frame. Default: the arm file's placement.
  Eigen::Isometry3d X_WO = pa10_default().default_placement.X_WO;
  double support_plane_height = pa10_default().default_placement.table_top_z;  // z in W, m
  bool check_reach = true;
  /// Threads the candidates are evaluated on (checks, hand fit, contact, reach): 0 = one per
  /// core (std::thread::hardware_concurrency(), at most 8), 1 = serial in the calling thread.
  /// The plan is the same for any value (only the timing fields differ).
  int threads = 0;

  /// Throws PlanError naming the first bad field.
  void validate() const;
};

struct PlanRequest {
  const Mesh* mesh = nullptr;      // required; must outlive the call
  PlannerSettings settings;
  bool no_cache = false;           // recompute the clustering even when cached
};

/// Values equal the bus's grasp_candidate status constants.
enum class CandidateStatus : int {
  kValid = 0, kCollision = 1, kUnreachable = 2, kStroke = 3, kNoContact = 4,
  kUnstable = 5, kHandFit = 6, kOther = 7,
};
const char* to_string(CandidateStatus s);

struct PadResult {
  double area = 0.0;               // m^2
  double force = 0.0;              // N at the pad depth (Winkler stiffness of the gripper)
  double e_n = 0.0;                // m
  double max_torque = 0.0;         // mu * grip_force * e_n, N m
  Eigen::Vector3d point = Eigen::Vector3d::Zero();   // pressure centroid in O
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // into the object, O
  int regions = 0;
  std::vector<double> region_areas;  // m^2
  /// Normal curvatures of the fitted quadric at the contact along the pad's u and v (1/m,
  /// positive = convex towards the pad): the inputs of the local model (Table II).
  double kappa_u = 0.0, kappa_v = 0.0;
  PadContact contact;              // the full pad evaluation (pressure grid)
};

struct PlanCandidate {
  int id = 0;                      // >= 1, generation order (stable for a mesh and settings)
  int rank = 0;                    // 1 = best valid; 0 when excluded
  GraspSurface surface = GraspSurface::kEllipsoid;
  int pattern = 0;
  std::vector<int> clusters;       // cluster indices at `level`
  std::vector<int> nodes;          // merge-tree nodes
  double level = 0.0;              // the finest level the surface appears at, m
  Eigen::Isometry3d X_OG = Eigen::Isometry3d::Identity();          // after the hand fit
  Eigen::Isometry3d X_OG_initial = Eigen::Isometry3d::Identity();  // as generated
  double nominal_width = 0.0;      // from the quadric, m
  double opening = 0.0;            // approach opening, m
  double contact_width = 0.0;      // at first touch, m
  StressModel stress_model = StressModel::kOther;
  int contact_condition = 0;       // 1 or 2 for a hyperbolic paraboloid, else 0
  std::array<PadResult, 2> pads;
  /// The bounded surface(s) the pads press on (contact_from_patches' input; pads placed by
  /// pad_frame(X_OG, opening, i)): the target cluster's quadric within its extents, or for a
  /// constriction the two quadrics, each on its side of the common plane. Empty for a candidate
  /// excluded before its surfaces were set up.
  std::vector<QuadricPatch> surface_patches;
  double stability_index = 0.0;    // Q, m (docs/method.md)
  double mu_sum_e_n = 0.0;         // m
  /// With settings.object_mass_kg: the pad force (each) that carrying the weight needs at this
  /// grasp, N, and the lift margin min(pad force at the press, gripper force) / that (< 1:
  /// excluded as unstable); 0 when not checked.
  double lift_force_needed = 0.0;
  double lift_margin = 0.0;
  double score = 0.0;              // ranking key (= stability_index)
  double clearance = 0.0;          // m, palm/fingers to the object and to the table
  /// Largest difference between the mesh's and the fitted surface's first-touch gap under a pad
  /// at the fitted pose, m (over the pad depth: excluded).
  double mesh_gap_error = 0.0;
  int collision_flags = 0;         // 1 object, 2 support, 4 approach
  bool reachable = false;
  bool reach_checked = false;
  JointVector ik_joints = JointVector::Zero();  // at the grasp pose
  double ik_limit_margin = 0.0;    // rad
  /// At the pre-grasp pose (the grasp pose moved back by the gripper's approach distance along
  /// -z of G), solved from ik_joints.
  JointVector pregrasp_joints = JointVector::Zero();
  /// With the table and the reach check: the arm's smallest link clearance above the table
  /// (arm_table_clearance) over the grasp and pre-grasp configurations, m (negative: into it),
  /// and its 1-based link; for a pose refused for the table, of the solution least into it;
  /// +infinity and 0 when not checked or no IK solution was found.
  double arm_clearance = INFINITY;
  int arm_clearance_link = 0;
  bool handfit_converged = false;
  double handfit_residual = 0.0;   // m
  int handfit_iterations = 0;
  double handfit_ms = 0.0;         // wall time of this candidate's hand fit (0: not run)
  double contact_us = 0.0;         // wall time of both pads' contact evaluation (0: not run)
  double index_us = 0.0;           // wall time of the stability index (0: not run)
  /// The candidate whose hand fit and contacts this one mirrors (its finger-swapped twin: the
  /// closing direction reversed), 0 when computed for itself.
  int twin_of = 0;
  CandidateStatus status = CandidateStatus::kOther;
  std::string reason;              // "" when valid
};

enum class PlanStatus { kOk, kNoUsableSurface, kNoValidCandidate };
const char* to_string(PlanStatus s);

struct PlanResult {
  PlanStatus status = PlanStatus::kOk;
  std::string message;
  std::string mesh_hash;
  bool cached = false;             // the clustering came from the cache
  std::vector<std::string> stage_names;
  /// Per stage, ms: wall time, but for the per-candidate stages (collision, handfit, contact,
  /// reach) the sum over the candidates (with several threads more than their wall time).
  std::vector<double> stage_ms;
  double total_ms = 0.0;
  std::vector<double> error_levels;
  std::vector<int> clusters_per_level;
  Eigen::Vector3d com = Eigen::Vector3d::Zero();  // O, m
  double rho = 0.0;                // m, largest vertex distance from the centre of mass
  int generated = 0, valid = 0;
  std::array<int, 7> generated_by_type{}, valid_by_type{};  // indexed by GraspSurface value
  std::array<int, 8> excluded_by_status{};                  // indexed by CandidateStatus value
  std::vector<PlanCandidate> candidates;  // valid by rank, then the excluded in id order
  const PlanCandidate* best(GraspSurface s) const;         // best valid of a type, or null
};

/// The threads a plan runs its candidates on for a PlannerSettings::threads value (0: one per
/// core, at most 8; else the value).
int planner_threads(int setting);

/// Plans grasps; keeps the clustering (merge tree and collision scene) per mesh hash.
/// Thread-compatible: one plan at a time per Planner (a plan starts its own worker threads,
/// PlannerSettings::threads, and joins them before it returns).
class Planner {
 public:
  Planner();
  ~Planner();
  Planner(const Planner&) = delete;
  Planner& operator=(const Planner&) = delete;

  PlanResult plan(const PlanRequest& request);
  std::size_t cache_size() const;
  void clear_cache();
  /// Most meshes kept; the least recently used goes first.
  void set_cache_capacity(std::size_t n);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace quadgrasp
