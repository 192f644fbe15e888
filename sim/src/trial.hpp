// The simulated pick trial (DESIGN.md section 4, issue 5). In: a TrialRequest (object mesh and
// placement X_WO, mass or density, pad friction; the candidate's gripper pose X_OG and opening;
// the trial settings; the gripper, arm and physics models). Out: a TrialResult (held or dropped,
// slip relative to the gripper, the largest disturbance sustained before slip, contacts, times,
// the phase reached and a failure reason).
//
// A trial, in ODE (double precision), with a fresh world each time:
//   PLANNING_PATH  IK (reach/pa10.hpp solve_ik) for straight gripper lines: ready (above the
//                  pre-grasp pose) -> pre-grasp (grasp pose moved back by the gripper's approach
//                  distance along -z of G) -> grasp, and grasp -> lifted; waypoints every
//                  motion.waypoint_spacing_m, each solved from the previous one.
//   PRE_GRASP      the arm's velocity-servoed hinges follow the joint path ready -> pre-grasp;
//   APPROACH       ... pre-grasp -> grasp. A rigid part (palm, finger, arm link, or a pad
//                  against the table) touching the object or the table ends the trial
//                  (kCollision).
//   CLOSE          both force-limited finger sliders close towards the planned pad depth
//                  (contact width - 2 x pad depth) with the grip force as their force limit,
//                  until both reach it or stall; no pad contact on either pad -> kNoContact.
//   LIFT, HOLD     up by lift_height_m along +z of W, then still for hold_time_s.
//   DISTURB        a ramp (torque about G's closing axis y on the object, a downward pull, or
//                  a wrist tilt: the arm turns G about its own closing axis y through G's
//                  origin, by IK along the way, so that the weight of an object whose centre of
//                  mass is off the grasp axis loads the grasp with a torque about it) until
//                  the object slips past slip_limit (or drops, or the ramp reaches its max, or,
//                  for the tilt, the arm's IK path ends or the arm sweeps a rigid part into the
//                  object or the table).
//                  max_disturbance_sustained = the ramp value at the last step where the
//                  object's motion relative to the gripper since the ramp began was still within
//                  slip_onset_mm / slip_onset_deg.
// Deterministic: the same request gives the same result bit for bit (ODE's solver reordering
// is seeded from settings.seed; no wall-clock input).
//
// Bad input (no mesh, a mesh with no solid stand-in (flat), NaN in a pose, a rotation that is not one, an opening
// outside the stroke, a negative mass or friction, settings out of range) throws TrialError with
// a message naming the field. Outcomes (unreachable, collision, nothing grasped, dropped, slip)
// are results.
#pragma once

#include "gripper/gripper.hpp"
#include "mesh/mesh.hpp"
#include "physics_config.hpp"
#include "reach/pa10.hpp"

#include <Eigen/Geometry>

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>

namespace quadgrasp {
struct PlanCandidate;
struct PlannerSettings;
}

namespace quadgrasp::sim {

class TrialError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// Values equal the bus's execute_status phase codes.
enum class TrialPhase : int {
  kQueued = 0, kPlanningPath = 1, kPreGrasp = 2, kApproach = 3, kClose = 4,
  kLift = 5, kHold = 6, kDisturb = 7, kDone = 8, kFailed = 9,
};
const char* to_string(TrialPhase p);

/// Values equal the bus's trial_result.REASON_*.
enum class FailureReason : int {
  kNone = 0, kUnreachable = 1, kCollision = 2, kNoContact = 3, kDroppedLift = 4,
  kDroppedHold = 5, kSimUnstable = 6, kTimeout = 7, kError = 8,
};
const char* to_string(FailureReason r);

/// Values equal the bus's execute_request.DISTURB_*.
enum class Disturbance : int { kNone = 0, kTorque = 1, kTilt = 2, kForce = 3 };

struct TrialSettings {
  double lift_height_m = 0.10;
  double hold_time_s = 1.0;
  double grip_force_n = 0.0;        // closing force limit per finger, N; 0 = gripper max force
  /// When false the grip force is exactly grip_force_n even when it is 0 (a test of "no grip").
  bool grip_force_zero_means_max = true;
  double pad_depth_m = 0.002;       // planned press past first touch, per pad
  Disturbance disturb = Disturbance::kTorque;
  double disturb_rate = 0.2;        // N*m/s (torque), N/s (force), rad/s (tilt); must be > 0,
                                    // except tilt: 0 = kTiltDefaultRate
  double disturb_max = 0.0;         // 0 = until slip or drop; tilt: 0 = kTiltDefaultMax, <= pi
  /// Wrist tilt (Disturbance::kTilt): G turns about its own closing axis y (the grasp axis)
  /// through G's origin (between the pads), angle positive by the right-hand rule about +y of G;
  /// gravity then loads the grasp with m g d sin(angle) about the axis (d = the centre of mass's
  /// distance from the axis, for an object hanging below it). The angle's rate reaches
  /// disturb_rate after kTiltAccelTime (constant angular acceleration) and then stays there.
  /// Note the struct's disturb_rate default (0.2) is the torque's; with kTilt it means 0.2 rad/s.
  static constexpr double kTiltDefaultRate = 0.5;        // rad/s, when disturb_rate is 0
  static constexpr double kTiltDefaultMax = 1.5707963267948966;  // rad (pi/2), when disturb_max is 0
  static constexpr double kTiltAccelTime = 0.1;          // s
  static constexpr double kTiltWaypointRad = 0.0174532925199432958;  // IK waypoint every 1 deg
  double slip_limit_mm = 5.0;       // relative motion that ends the disturbance
  double slip_limit_deg = 5.0;
  double slip_onset_mm = 1.0;       // relative motion that counts as the onset of slip
  double slip_onset_deg = 1.0;
  double drop_distance_m = 0.02;    // relative translation that counts as dropped
  double max_sim_time_s = 30.0;
  std::uint64_t seed = 0;
  double state_rate_hz = 50.0;      // TrialCallbacks::on_state rate in sim time; <= 0 = never

  void validate() const;            // throws TrialError naming the field
};

struct TrialRequest {
  const Mesh* mesh = nullptr;       // the object in O (open or closed); must outlive the call
  Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();
  double mass_kg = 0.0;             // 0 = density * volume
  double density_kg_m3 = 1000.0;
  double friction_mu = 0.5;         // pad-object
  Eigen::Isometry3d X_OG = Eigen::Isometry3d::Identity();  // grasp pose (G: gripper.hpp)
  double opening_m = 0.0;           // pad-to-pad opening on approach
  /// Pad-to-pad width at first touch; the fingers close to contact_width - 2 pad_depth.
  /// 0 = unknown: close to the stroke's minimum (then only the force limit stops them).
  double contact_width_m = 0.0;
  std::optional<JointVector> ik_hint;  // the planner's IK solution at the grasp pose
  int candidate_id = 0;
  double table_top_z = 0.10;        // W
  TrialSettings settings;
  GripperModel gripper = default_gripper();
  ArmModel arm = pa10_default();
  PhysicsConfig physics = default_physics_config();
};

/// A request for a planner candidate: pose, opening, contact width, IK hint, the placement,
/// table height, gripper and pad depth the candidate was planned with.
TrialRequest request_from_candidate(const Mesh& mesh, const PlanCandidate& c,
                                    const PlannerSettings& planned_with);

struct TrialState {
  TrialPhase phase = TrialPhase::kQueued;
  double sim_time_s = 0.0;
  double progress = 0.0;            // 0..1, by phase
  std::string message;
  JointVector q = JointVector::Zero(), qd = JointVector::Zero(), tau = JointVector::Zero();
  std::array<double, 2> finger_travel_m{0, 0};   // from the approach opening, closing positive
  std::array<double, 2> finger_force_n{0, 0};
  double opening_m = 0.0;           // current pad-to-pad
  Eigen::Isometry3d X_WG = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();
  double disturbance = 0.0;         // current ramp value
  int pad_contacts = 0;
};

struct TrialCallbacks {
  std::function<void(const TrialState&)> on_phase;   // when a phase starts (and at DONE/FAILED)
  std::function<void(const TrialState&)> on_state;   // at settings.state_rate_hz
  const std::atomic<bool>* cancel = nullptr;         // set -> ends as kTimeout ("cancelled")
};

struct TrialResult {
  bool held = false;                // still held at the end of HOLD
  bool dropped = false;             // the object left the gripper at some point
  bool slipped = false;             // the disturbance moved it past the slip limit
  /// Largest displacement relative to G, since the grasp closed, of the object's point that was
  /// at G's origin (the grasp point), mm; and largest rotation of O relative to G, deg.
  double slip_mm = 0.0;
  double slip_deg = 0.0;
  double max_disturbance_sustained = 0.0;  // N*m (torque), N (force) or rad (tilt)
  double disturbance_at_end = 0.0;  // ramp value when the disturbance stopped
  /// Why the ramp ended before slip, drop or disturb_max, else empty: for the tilt, the arm's
  /// IK path ending ("tilt limited to 0.84 rad by the arm: ...") or a rigid contact that was not
  /// there when the ramp began ("tilt stopped at 2.45 rad: arm link 5 hit the object"; the ramp
  /// ends there, slipped stays false); also in message.
  std::string disturbance_note;
  double disturbance_limit = 0.0;   // the ramp's end value used (tilt: min(max, IK's reach))
  int contact_count = 0;            // pad-object contact points at the end of HOLD
  std::array<int, 2> pad_contacts{0, 0};
  double grip_force_n = 0.0;        // mean finger actuator force at the end of HOLD
  /// Torsional capacity of the pad contacts at the end of HOLD: sum over both pads of
  /// mu * f_i * r_i (r_i from the pad centre), N*m: what the friction could resist about the
  /// grasp axis in the absence of other loads.
  double torsion_capacity_nm = 0.0;
  TrialPhase phase_reached = TrialPhase::kQueued;
  double sim_time_s = 0.0;
  double wall_time_s = 0.0;
  double wall_path_s = 0.0;         // of which IK path planning
  double wall_collision_s = 0.0;    // collision and pad contacts
  double wall_solver_s = 0.0;       // ODE's step
  long steps = 0;
  double object_mass_kg = 0.0;
  /// The solid the mass and inertia came from: "the mesh (closed, 1 shell)", or "the convex
  /// hull (...): the mesh is open (...)" (mesh/solid.hpp).
  std::string mass_model;
  int collision_triangles = 0;      // of the collision mesh (PhysicsConfig contact.collision_*)
  FailureReason failure_reason = FailureReason::kNone;
  std::string failure_message;
  std::string message;              // one-line summary
};

/// Runs trials. Thread-compatible (one run at a time per runner). Separate runners may run on
/// separate threads; with solver.type "quickstep" their results are then not reproducible
/// (ODE's solver reordering uses one process-wide random generator).
class TrialRunner {
 public:
  TrialResult run(const TrialRequest& request, const TrialCallbacks& callbacks = {});
};

/// One-call form.
TrialResult run_trial(const TrialRequest& request, const TrialCallbacks& callbacks = {});

}  // namespace quadgrasp::sim
