// Stage 9, reach: the PA10-7C arm (a serial chain of 7 revolute joints with limits) and its
// inverse kinematics for a tool pose. In: an arm description (models/pa10.json, or the same
// numbers built in), a target tool pose X_WT and the tool transform X_FT of the mounted gripper.
// Out: forward kinematics X_WF(q), the tool Jacobian, and an IkResult: a joint configuration
// within the limits that puts the tool at the target within tolerance, or ok = false with a
// sentence saying why (beyond reach, no solution within the joint limits). Bad input (a file
// that is missing or malformed, NaN, a rotation that is not one, tolerances <= 0) throws with a
// message naming the problem; an unreachable target is a result, never an exception.
//
// Frames (DESIGN.md section 4). W: the PA10 base frame, origin on the base's mounting face,
// z up, x forward (towards the table). Joint i's frame J_i sits at the joint's origin and turns
// with it: X_W(J_i) = X_W(J_(i-1)) * translation(offset_i) * rotation(axis_i, q_i), J_0 = W, and
// offset_i and axis_i are constants of the model expressed in J_(i-1) and J_i respectively.
// F: the flange frame, X_WF = X_W(J_7) * translation(flange_offset); for the PA10 the flange is
// at J7 (offset zero), z along J7's axis pointing out of the arm, x and y as J7 turns them.
// T: the tool frame (grasp point of the gripper), X_WT = X_WF * X_FT; X_FT is a parameter of
// the IK request, not part of the arm.
//
// IK (solve_ik): Levenberg-Marquardt (damped least squares) on the 6-vector residual
// [p_WT* - p_WT; L * log(R_WT* R_WT^T)] with L = kIkRotationScale (so 1 mrad counts as 0.1 mm),
// accept/reject steps with adaptive damping, joint limits enforced by projection with an active
// set (a joint at its limit whose step points outward is frozen and the step re-solved without
// it). Seeds are tried in a fixed order: the request's preferred configuration (if any), a fixed
// list of configurations spread over the workspace, then random ones drawn uniformly within the
// limits from std::mt19937_64(request.seed) (raw 64-bit draws, so identical on every platform).
// After `solutions_to_compare` converged seeds (or when the seeds run out) the best one is
// returned: the one closest to the preferred configuration if one was given, else the one with
// the largest margin to the joint limits. Everything is deterministic for a given input.
// Before iterating, a target whose wrist centre lies beyond the arm's reach is refused at once.
//
// Floor (IkRequest::floor_z, the table top): the links are capsules (ArmModel::link_radius_m,
// placed as the simulator places them, see arm_table_clearance); with a floor set, a converged
// seed whose links come below floor_z + floor_margin is refused and the search goes on with the
// next seeds (the clear solution may be another branch of the arm). Refused solutions do not
// count towards solutions_to_compare. When every converged seed is refused, ok is false and the
// reason names the link and how far it is into the table.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>

namespace quadgrasp {

constexpr int kArmJoints = 7;
using JointVector = Eigen::Matrix<double, kArmJoints, 1>;
using ArmJacobian = Eigen::Matrix<double, 6, kArmJoints>;

/// Metres per radian used to compare rotation with position errors in the IK residual.
constexpr double kIkRotationScale = 0.1;

/// Bad arm description (file or model). what() names the source (file path or "arm model"),
/// the field (e.g. "joints[3].limit_deg") and the problem.
class ArmError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

struct ArmJoint {
  std::string name;
  /// Unit rotation axis, in this joint's own frame (equal to the parent frame's at q = 0).
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
  /// From the parent joint's origin (the base for J1) to this joint's origin, in the parent
  /// joint's frame, m.
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  double lower = 0.0;  // rad, lower < upper
  double upper = 0.0;  // rad
};

/// Where an object stands by default (models/pa10.json "default_placement"). O is the model
/// frame of models/ (z up, the object standing on O's z = 0, centred on O's z axis).
struct ObjectPlacement {
  double table_top_z = 0.0;                             // height of the table top in W, m
  Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();  // object frame on the table top
};

/// Collision radii of the PA10-7C's links (pa10.json "link_radius_m"), m: estimates from the
/// arm's published outline (about 160 mm across at the shoulder tapering to about 90 mm at the
/// wrist), equal to the simulator's sim/config/physics.json arm.link_radius_m.
constexpr std::array<double, kArmJoints> kPa10LinkRadii{0.08, 0.08, 0.07, 0.065, 0.06, 0.055, 0.045};

struct ArmModel {
  std::string name;
  std::array<ArmJoint, kArmJoints> joints;
  /// From J7's origin to the flange frame F, in J7's frame (F has J7's orientation), m.
  Eigen::Vector3d flange_offset = Eigen::Vector3d::Zero();
  /// Link i (1-based) runs from J_i's origin to J_(i+1)'s origin (link 7: J7 to the flange) and
  /// is a capsule of radius link_radius_m[i-1] for the floor check (arm_table_clearance), m;
  /// finite and >= 0. The default is the PA10's (kPa10LinkRadii).
  std::array<double, kArmJoints> link_radius_m = kPa10LinkRadii;
  ObjectPlacement default_placement;

  JointVector lower() const;
  JointVector upper() const;
  bool within_limits(const JointVector& q) const;  // lower <= q <= upper for every joint
};

/// Read an arm description (JSON, see models/README.md "pa10.json") and validate it. Throws
/// ArmError naming the path and the field: missing or unreadable file, not JSON, a field missing
/// or of the wrong type, not exactly 7 joints, a non-finite number, lower >= upper, an axis that
/// is not a unit vector (|norm - 1| > 1e-9; it is stored exactly normalised), link_radius_m not
/// 7 numbers >= 0 (the key is required like the others), a default object position whose height
/// differs from the table top's.
ArmModel load_arm(const std::string& path);

/// The PA10-7C of models/pa10.json built in (tested to equal the file).
ArmModel pa10_default();

/// Throws ArmError (source named "arm model") if a hand-made model breaks the rules load_arm
/// checks. solve_ik calls it.
void validate_arm(const ArmModel& arm);

/// X_WF, the flange pose for joint angles q (rad; limits are not checked). Throws
/// std::invalid_argument for a non-finite q.
Eigen::Isometry3d forward_kinematics(const ArmModel& arm, const JointVector& q);

/// The joint frames X_W(J_1) .. X_W(J_7) followed by the flange X_WF (8 poses).
std::array<Eigen::Isometry3d, kArmJoints + 1> joint_frames(const ArmModel& arm,
                                                           const JointVector& q);

/// Geometric Jacobian of the tool frame X_WT = X_WF(q) * X_FT, expressed in W: rows 0-2 the
/// linear velocity of T's origin, rows 3-5 the angular velocity, per unit joint rate.
ArmJacobian tool_jacobian(const ArmModel& arm, const JointVector& q,
                          const Eigen::Isometry3d& X_FT = Eigen::Isometry3d::Identity());

/// The links' capsules against a horizontal floor (the table top) at z = table_top_z in W.
/// Link i (1-based, i = 1..7) is placed as the simulator places its collision capsule
/// (sim/src/trial.cpp, build_world): from J_i's origin towards J_(i+1)'s (the flange for link
/// 7), length L = |offset|, radius r = link_radius_m[i-1]; an ODE capsule of cylinder length
/// max(1 mm, L - 2r) centred at the link's midpoint (so it spans joint to joint when L > 2r and
/// is almost a ball of radius r at the midpoint when not: the PA10's 80 mm link 6, r 55 mm); a
/// zero-length link (the PA10's link 7) has none. Links 1 and 2 (J1-J2 and J2-J3, the shoulder
/// standing on the base) are exempt, as in the simulator, which checks links 3-7 against the
/// table. The floor is a plane (the whole of z = table_top_z, not only the simulator's table
/// box): conservative beside the table.
struct ArmClearance {
  /// Smallest (capsule bottom z - table_top_z) over the checked links, m; negative: that far
  /// into the table. +infinity when no link is checked.
  double clearance_m = std::numeric_limits<double>::infinity();
  int link = 0;  // 1-based link of the smallest, 0 when none
  /// Per link (index i-1), the same number; +infinity for an exempt or zero-length link.
  std::array<double, kArmJoints> per_link{};
};
/// First link checked against the table (1-based): links below it are exempt.
constexpr int kFirstTableLink = 3;
/// Throws std::invalid_argument for a non-finite q or table_top_z.
ArmClearance arm_table_clearance(const ArmModel& arm, const JointVector& q, double table_top_z);

struct IkRequest {
  Eigen::Isometry3d X_WT = Eigen::Isometry3d::Identity();  // target tool pose in W
  Eigen::Isometry3d X_FT = Eigen::Isometry3d::Identity();  // tool (grasp point) in the flange
  double position_tolerance = 1e-4;  // m, |p_WT* - p_WT| <= this
  double rotation_tolerance = 1e-3;  // rad, angle of R_WT*^T R_WT <= this
  int num_seeds = 24;                // fixed seeds first, then random ones; >= 1
  int max_iterations = 100;          // LM iterations per seed (rejected steps count); >= 1
  /// Stop after this many seeds converged (and, with a floor, cleared it) and return the best
  /// of them; >= 1.
  int solutions_to_compare = 4;
  /// Tried first, and of the solutions found the one closest to it (Euclidean in rad) is
  /// returned instead of the one with the largest limit margin. Values outside
  /// the limits are clamped into them for seeding. Must be finite.
  std::optional<JointVector> preferred;
  std::uint64_t seed = 0;  // for the random seeds
  /// The table top, z in W: when set, only solutions whose links clear it by floor_margin
  /// (arm_table_clearance(q, *floor_z).clearance_m >= floor_margin) are accepted. Must be finite.
  std::optional<double> floor_z;
  double floor_margin = 0.0;  // m, finite and >= 0
};

struct IkResult {
  bool ok = false;
  JointVector q = JointVector::Zero();  // the solution (if !ok: the best attempt, within limits)
  double position_error_m = 0.0;     // of q
  double rotation_error_rad = 0.0;   // of q
  double limit_margin_rad = 0.0;     // smallest distance of any joint of q to its nearest limit
  int iterations = 0;                // total over all seeds tried
  int seed_index = -1;               // which seed produced q (0-based, in the order tried)
  int seeds_tried = 0;
  int solutions_found = 0;           // converged seeds among those tried (floor-refused included)
  /// With a floor: the converged seeds refused because a link was below floor_z + floor_margin.
  int floor_refused = 0;
  /// With a floor: arm_table_clearance of q (the smallest link clearance, m, and its 1-based
  /// link); when every converged seed was refused, q is the one least into the table.
  /// Without a floor: +infinity and 0.
  double floor_clearance_m = std::numeric_limits<double>::infinity();
  int floor_link = 0;
  std::string reason;                // empty when ok, else a sentence with the numbers
};

/// Inverse kinematics for the tool pose (see the header comment for the method). Throws
/// std::invalid_argument for bad input: a non-finite pose, a rotation that is not orthonormal
/// with determinant 1 (tolerance 1e-6), a tolerance that is not > 0, counts < 1, a non-finite
/// preferred configuration, a non-finite floor_z or a floor_margin that is not finite and >= 0;
/// ArmError for an invalid arm.
IkResult solve_ik(const ArmModel& arm, const IkRequest& request);

/// Distance from the shoulder to the wrist centre beyond which no configuration (ignoring the
/// limits) reaches, and the shoulder and wrist-centre points it refers to. For the PA10 the
/// shoulder is J2's origin (on J1's axis, fixed in W) and the wrist centre is J6's origin
/// (fixed in F because J7's offset lies along its axis): reach 0.95 m, and 1.03 m to the flange.
struct ReachBound {
  Eigen::Vector3d p_W_shoulder = Eigen::Vector3d::Zero();  // in W
  Eigen::Vector3d p_F_wrist = Eigen::Vector3d::Zero();     // in F
  double reach = 0.0;                                     // m
};
ReachBound reach_bound(const ArmModel& arm);

}  // namespace quadgrasp
