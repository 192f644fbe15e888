#include "trial.hpp"

#include "mesh/solid.hpp"
#include "collision_mesh.hpp"
#include "pad_sampler.hpp"
#include "planner/planner.hpp"

#include <ode/ode.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <memory>
#include <mutex>
#include <sstream>
#include <vector>

static_assert(sizeof(dReal) == 8, "quadgrasp_sim needs ODE built in double precision (dDOUBLE)");

namespace quadgrasp::sim {

const char* to_string(TrialPhase p) {
  switch (p) {
    case TrialPhase::kQueued: return "queued";
    case TrialPhase::kPlanningPath: return "planning_path";
    case TrialPhase::kPreGrasp: return "pre_grasp";
    case TrialPhase::kApproach: return "approach";
    case TrialPhase::kClose: return "close";
    case TrialPhase::kLift: return "lift";
    case TrialPhase::kHold: return "hold";
    case TrialPhase::kDisturb: return "disturb";
    case TrialPhase::kDone: return "done";
    case TrialPhase::kFailed: return "failed";
  }
  return "?";
}

const char* to_string(FailureReason r) {
  switch (r) {
    case FailureReason::kNone: return "none";
    case FailureReason::kUnreachable: return "unreachable";
    case FailureReason::kCollision: return "collision";
    case FailureReason::kNoContact: return "no_contact";
    case FailureReason::kDroppedLift: return "dropped_lift";
    case FailureReason::kDroppedHold: return "dropped_hold";
    case FailureReason::kSimUnstable: return "sim_unstable";
    case FailureReason::kTimeout: return "timeout";
    case FailureReason::kError: return "error";
  }
  return "?";
}

namespace {

std::string num(double v, int prec = 6) {
  std::ostringstream s;
  s.precision(prec);
  s << v;
  return s.str();
}

void require_finite(const std::string& field, double v) {
  if (!std::isfinite(v)) throw TrialError(field + " must be finite, got " + num(v));
}

void require_pose(const std::string& field, const Eigen::Isometry3d& X) {
  const Eigen::Matrix4d& m = X.matrix();
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      if (!std::isfinite(m(i, j))) throw TrialError(field + " must be finite, got NaN or Inf");
  const Eigen::Matrix3d R = X.linear();
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-6 || R.determinant() < 0)
    throw TrialError(field + " rotation is not orthonormal with determinant 1");
}

// An ODE error or debug message (an internal assertion, a bad argument ODE caught): ODE aborts
// the process when its handler returns, so the handler throws instead; the trial ends failed
// with ODE's message and the world is torn down with it.
struct OdeError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

[[noreturn]] void ode_throw(const char* kind, int num, const char* msg, va_list ap) {
  char buf[512];
  std::vsnprintf(buf, sizeof buf, msg, ap);
  throw OdeError(std::string("ODE ") + kind + " " + std::to_string(num) + ": " + buf);
}
void ode_error_handler(int num, const char* msg, va_list ap) { ode_throw("error", num, msg, ap); }
void ode_debug_handler(int num, const char* msg, va_list ap) { ode_throw("internal error", num, msg, ap); }

// Once per process: dInitODE2, the precision check and the error handlers.
void init_ode() {
  static std::once_flag once;
  std::call_once(once, [] {
    dSetErrorHandler(ode_error_handler);
    dSetDebugHandler(ode_debug_handler);
    dInitODE2(0);
    if (!dCheckConfiguration("ODE_double_precision"))
      throw std::runtime_error("quadgrasp_sim: the ODE library is not double precision");
  });
  dAllocateODEDataForThread(dAllocateMaskAll);
}

void set_pose(dBodyID b, const Eigen::Isometry3d& X) {
  dBodySetPosition(b, X.translation().x(), X.translation().y(), X.translation().z());
  dMatrix3 R;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) R[i * 4 + j] = X.linear()(i, j);
  for (int i = 0; i < 3; ++i) R[i * 4 + 3] = 0;
  dBodySetRotation(b, R);
}

Eigen::Isometry3d body_pose(dBodyID b) {
  const dReal* p = dBodyGetPosition(b);
  const dReal* R = dBodyGetRotation(b);
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) X.linear()(i, j) = R[i * 4 + j];
  X.translation() = Eigen::Vector3d(p[0], p[1], p[2]);
  return X;
}

void set_geom_world(dGeomID g, const Eigen::Isometry3d& X) {
  dGeomSetOffsetWorldPosition(g, X.translation().x(), X.translation().y(), X.translation().z());
  dMatrix3 R;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) R[i * 4 + j] = X.linear()(i, j);
  for (int i = 0; i < 3; ++i) R[i * 4 + 3] = 0;
  dGeomSetOffsetWorldRotation(g, R);
}

double wrap_pi(double a) {
  while (a > M_PI) a -= 2 * M_PI;
  while (a < -M_PI) a += 2 * M_PI;
  return a;
}

// Soft contact: a spring kp and damper kd per contact point as ODE's ERP/CFM (ODE manual,
// "Soft ERP and soft CFM"): erp = h kp / (h kp + kd), cfm = 1 / (h kp + kd).
void soft(double h, double kp, double kd, dSurfaceParameters* s) {
  s->soft_erp = h * kp / (h * kp + kd);
  s->soft_cfm = 1.0 / (h * kp + kd);
}

double rotation_angle(const Eigen::Matrix3d& R) {
  return Eigen::AngleAxisd(R).angle();
}

// A joint path along waypoints with a smooth (cubic) time scaling over the whole path.
struct JointPath {
  std::vector<JointVector> q;
  double duration = 0.0;
  void eval(double t, JointVector* qr, JointVector* qdr) const {
    const int n = static_cast<int>(q.size());
    if (n == 1 || duration <= 0) {
      *qr = q.back();
      qdr->setZero();
      return;
    }
    const double tau = std::clamp(t / duration, 0.0, 1.0);
    const double s = tau * tau * (3 - 2 * tau);
    const double sd = 6 * tau * (1 - tau) / duration;
    const double x = s * (n - 1);
    const int k = std::min(n - 2, static_cast<int>(std::floor(x)));
    const double f = x - k;
    *qr = q[k] + f * (q[k + 1] - q[k]);
    *qdr = (q[k + 1] - q[k]) * (n - 1) * sd;
  }
};

struct Abort {
  FailureReason reason;
  std::string message;
};

enum Part : int { kTable = 0, kObject, kPalm, kFinger0, kFinger1, kPad0, kPad1, kLink1 };
const char* part_name(int p) {
  static const char* names[] = {"table", "object", "palm", "finger 0", "finger 1", "pad 0", "pad 1"};
  if (p < kLink1) return names[p];
  static const char* links[] = {"arm link 1", "arm link 2", "arm link 3", "arm link 4",
                                "arm link 5", "arm link 6", "arm link 7"};
  return links[std::min(6, p - kLink1)];
}

class Trial {
 public:
  Trial(const TrialRequest& r, const TrialCallbacks& cb) : req_(r), cb_(cb), cfg_(r.physics), st_(r.settings) {}
  ~Trial() {
    try {
      destroy();
    } catch (const std::exception& e) {  // an ODE error while tearing down: leak, do not abort
      std::fprintf(stderr, "quadgrasp_sim: while destroying a trial's world: %s\n", e.what());
    }
  }
  TrialResult run();

 private:
  // Set-up.
  void validate();
  bool plan_paths(std::string* why);
  double plan_tilt(const JointVector& q0, double max, std::vector<JointVector>* out, double* step_rad,
                   std::string* why);
  bool line_path(const Eigen::Isometry3d& from, const Eigen::Isometry3d& to, const JointVector& q_from,
                 JointPath* out, std::string* why);
  void build_world();
  void destroy();
  // Simulation.
  void step();
  void collide();
  void add_rigid_contacts(dGeomID a, dGeomID b, int pa, int pb, double mu);
  void add_pad_contacts(int i);
  void read_joints();
  void enter(TrialPhase p, const std::string& msg);
  TrialState state() const;
  Eigen::Isometry3d X_WG() const { return body_pose(hand_) * X_HG_; }
  Eigen::Isometry3d X_WO() const { return body_pose(object_) * X_BO_; }
  void follow(const JointPath& path, bool check_collision, bool check_drop, FailureReason drop_reason);
  void settle(double seconds, bool check_collision, bool check_drop, FailureReason drop_reason);
  void check_collision_now();
  bool check_drop_now();
  void update_slip();
  double finger_force(int i) const;

  const TrialRequest& req_;
  const TrialCallbacks& cb_;
  const PhysicsConfig& cfg_;
  const TrialSettings& st_;
  TrialResult res_;
  std::chrono::steady_clock::time_point wall0_;

  MassProperties mp_;
  std::unique_ptr<PadSampler> sampler_;
  Eigen::Isometry3d X_FG_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d X_WG_grasp_ = Eigen::Isometry3d::Identity();
  JointVector q_start_ = JointVector::Zero();
  JointPath path_pre_, path_approach_, path_lift_;
  double grip_force_ = 0.0;
  double close_target_ = 0.0;  // per-finger travel, m

  // ODE.
  dWorldID world_ = nullptr;
  dJointGroupID contacts_ = nullptr;
  dTriMeshDataID tridata_ = nullptr;
  std::vector<double> tri_vertices_;
  std::vector<int> tri_indices_;
  dGeomID table_ = nullptr, object_geom_ = nullptr, palm_ = nullptr;
  std::array<dGeomID, 2> finger_geom_{}, pad_geom_{};
  std::array<dGeomID, 7> link_geom_{};
  std::array<dBodyID, 7> link_{};
  dBodyID hand_ = nullptr, object_ = nullptr;
  std::array<dBodyID, 2> finger_{};
  std::array<dJointID, 7> hinge_{};
  std::array<dJointID, 2> slider_{};
  std::array<dJointFeedback, 7> hinge_fb_{};
  std::array<dJointFeedback, 2> slider_fb_{};
  Eigen::Isometry3d X_HG_ = Eigen::Isometry3d::Identity();   // hand body -> G
  Eigen::Isometry3d X_BO_ = Eigen::Isometry3d::Identity();   // object body (com) -> O
  std::array<Eigen::Isometry3d, 2> X_FP_{};                  // finger body -> pad frame P
  std::array<double, 7> hinge_prev_{};
  std::array<Eigen::Vector3d, 7> link_com_{};   // body origin (centre of mass) in J_i
  bool kinematic_ = false;
  void drive_kinematic();
  JointVector q_ = JointVector::Zero(), qd_ = JointVector::Zero();
  JointVector q_ref_ = JointVector::Zero(), qd_ref_ = JointVector::Zero();
  std::array<double, 2> finger_target_{0, 0};
  Eigen::Vector3d object_torque_W_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d object_force_W_ = Eigen::Vector3d::Zero();

  // Monitoring.
  double t_ = 0.0;
  long steps_ = 0;
  TrialPhase phase_ = TrialPhase::kQueued;
  double next_state_t_ = 0.0;
  std::array<int, 2> pad_count_{0, 0};
  double torsion_capacity_ = 0.0;
  int first_collision_ = -1, first_collision_with_ = -1;
  // Rigid contact pairs (part, part) of the current step. During the tilt, a pair that was not
  // touching when the ramp began (a robot part against the object or the table, or the object
  // against the table: the arm swept into something) ends the ramp.
  std::vector<std::pair<int, int>> rigid_pairs_, tilt_baseline_pairs_;
  bool watch_tilt_hits_ = false;
  int tilt_hit_ = -1, tilt_hit_with_ = -1;
  bool grasp_ref_set_ = false;
  Eigen::Isometry3d X_GO_ref_ = Eigen::Isometry3d::Identity();
  // The object's material point at G's origin when the grasp closed (O frame): slip is measured
  // there, not at O's origin, so that a rotation about the grasp axis is not counted twice.
  Eigen::Vector3d p_O_grasp_ = Eigen::Vector3d::Zero();
  double rel_mm_ = 0.0, rel_deg_ = 0.0;      // current, relative to the grasp reference
  double no_contact_since_ = -1.0;
  double disturbance_ = 0.0;
  std::vector<PadSample> samples_, fine_;
  std::array<PadSampler::Cache, 2> pad_cache_{};
  // Pad contact joints of the current step and their feedback, and per pad cell the direction of
  // the friction force in the last step ("aligned" friction directions, sim/README.md).
  struct PadJoint {
    int pad, cell;
    Eigen::Vector3d n_W;
  };
  std::vector<PadJoint> pad_joints_;
  std::vector<dJointFeedback> pad_fb_;
  std::array<std::vector<Eigen::Vector3d>, 2> friction_dir_;
  void read_pad_feedback();
};

void Trial::validate() {
  if (!req_.mesh) throw TrialError("mesh is missing");
  if (req_.mesh->triangles.empty()) throw TrialError("mesh has no triangles");
  require_pose("X_WO", req_.X_WO);
  require_pose("X_OG", req_.X_OG);
  require_finite("opening_m", req_.opening_m);
  require_finite("contact_width_m", req_.contact_width_m);
  require_finite("table_top_z", req_.table_top_z);
  if (!(req_.mass_kg >= 0) || !std::isfinite(req_.mass_kg))
    throw TrialError("mass_kg must be finite and >= 0 (0 = from density), got " + num(req_.mass_kg));
  if (req_.mass_kg == 0 && !(req_.density_kg_m3 > 0 && std::isfinite(req_.density_kg_m3)))
    throw TrialError("density_kg_m3 must be finite and > 0, got " + num(req_.density_kg_m3));
  if (!(req_.friction_mu >= 0 && req_.friction_mu <= 10))
    throw TrialError("friction_mu must be in [0, 10], got " + num(req_.friction_mu));
  try {
    req_.gripper.validate("gripper model");
    validate_arm(req_.arm);
    req_.physics.validate("physics config");
  } catch (const std::exception& e) {  // GripperError, ArmError, PhysicsConfigError: one kind here
    throw TrialError(e.what());
  }
  st_.validate();
  const auto& s = req_.gripper.stroke;
  if (req_.opening_m < s.min_opening_m - 1e-9 || req_.opening_m > s.max_opening_m + 1e-9)
    throw TrialError("opening_m " + num(req_.opening_m) + " m is outside the gripper's stroke [" +
                     num(s.min_opening_m) + ", " + num(s.max_opening_m) + "] m (object too wide?)");
  if (req_.contact_width_m < 0 || req_.contact_width_m > req_.opening_m + 1e-9)
    throw TrialError("contact_width_m must be in [0, opening_m = " + num(req_.opening_m) + "], got " +
                     num(req_.contact_width_m));
  if (req_.ik_hint)
    for (int i = 0; i < kArmJoints; ++i) require_finite("ik_hint", (*req_.ik_hint)[i]);
  try {
    mp_ = mass_properties(*req_.mesh, req_.density_kg_m3, req_.mass_kg);
  } catch (const MassPropertiesError& e) {
    throw TrialError(e.what());
  }
  // What ODE's dMassCheck asks, checked here (mass_properties guarantees it; an abort in ODE
  // would take the process down).
  if (!valid_rigid_body(mp_.mass, mp_.inertia))
    throw TrialError("the object's mass properties are not a rigid body's (mass " + num(mp_.mass) +
                     " kg, inertia not positive definite)");
}

}  // namespace

void TrialSettings::validate() const {
  auto pos = [](const char* f, double v) {
    if (!(v > 0 && std::isfinite(v))) throw TrialError(std::string("settings.") + f + " must be finite and > 0, got " + num(v));
  };
  auto nonneg = [](const char* f, double v) {
    if (!(v >= 0 && std::isfinite(v))) throw TrialError(std::string("settings.") + f + " must be finite and >= 0, got " + num(v));
  };
  nonneg("lift_height_m", lift_height_m);
  if (lift_height_m > 0.5) throw TrialError("settings.lift_height_m must be <= 0.5, got " + num(lift_height_m));
  nonneg("hold_time_s", hold_time_s);
  nonneg("grip_force_n", grip_force_n);
  nonneg("pad_depth_m", pad_depth_m);
  const int kind = static_cast<int>(disturb);
  if (kind < 0 || kind > 3) throw TrialError("settings.disturb must be 0..3 (none, torque, tilt, force), got " + std::to_string(kind));
  if (disturb == Disturbance::kTilt) nonneg("disturb_rate", disturb_rate);  // 0 = kTiltDefaultRate
  else if (disturb != Disturbance::kNone) pos("disturb_rate", disturb_rate);
  nonneg("disturb_max", disturb_max);
  if (disturb == Disturbance::kTilt && disturb_max > M_PI)
    throw TrialError("settings.disturb_max: a tilt must be <= pi rad, got " + num(disturb_max));
  pos("slip_limit_mm", slip_limit_mm);
  pos("slip_limit_deg", slip_limit_deg);
  pos("slip_onset_mm", slip_onset_mm);
  pos("slip_onset_deg", slip_onset_deg);
  pos("drop_distance_m", drop_distance_m);
  pos("max_sim_time_s", max_sim_time_s);
  if (!std::isfinite(state_rate_hz)) throw TrialError("settings.state_rate_hz must be finite");
}

namespace {

bool Trial::line_path(const Eigen::Isometry3d& from, const Eigen::Isometry3d& to, const JointVector& q_from,
                      JointPath* out, std::string* why) {
  const double L = (to.translation() - from.translation()).norm();
  const double ang = rotation_angle(from.linear().transpose() * to.linear());
  const int n = std::max(1, static_cast<int>(std::ceil(std::max(L, 0.1 * ang) / cfg_.motion.waypoint_spacing_m)));
  out->q.assign(1, q_from);
  const Eigen::Quaterniond qa(from.linear()), qb(to.linear());
  JointVector prev = q_from;
  for (int k = 1; k <= n; ++k) {
    const double f = static_cast<double>(k) / n;
    IkRequest ik;
    ik.X_FT = X_FG_;
    ik.X_WT = Eigen::Isometry3d::Identity();
    ik.X_WT.linear() = qa.slerp(f, qb).toRotationMatrix();
    ik.X_WT.translation() = from.translation() + f * (to.translation() - from.translation());
    ik.preferred = prev;
    ik.solutions_to_compare = 1;
    ik.seed = st_.seed;
    const IkResult r = solve_ik(req_.arm, ik);
    if (!r.ok) {
      *why = "no IK solution at waypoint " + std::to_string(k) + " of " + std::to_string(n) + ": " + r.reason;
      return false;
    }
    const double jump = (r.q - prev).cwiseAbs().maxCoeff();
    if (jump > cfg_.motion.max_joint_step_rad) {
      *why = "no continuous joint path: a joint jumps " + num(jump, 3) + " rad between waypoints " +
             std::to_string(k - 1) + " and " + std::to_string(k);
      return false;
    }
    out->q.push_back(r.q);
    prev = r.q;
  }
  out->duration = std::max(0.2, 1.5 * L / cfg_.motion.cartesian_speed_m_s);
  // Joint speed limit (the cubic's peak rate is 1.5 x the mean).
  const double dq = (out->q.back() - out->q.front()).cwiseAbs().maxCoeff();
  out->duration = std::max(out->duration, 1.5 * dq / cfg_.arm.max_joint_speed_rad_s);
  return true;
}

bool Trial::plan_paths(std::string* why) {
  X_FG_ = req_.gripper.X_FG();
  X_WG_grasp_ = req_.X_WO * req_.X_OG;
  Eigen::Isometry3d X_WG_pre = X_WG_grasp_ * Eigen::Translation3d(0, 0, -req_.gripper.approach.distance_m);
  IkRequest ik;
  ik.X_FT = X_FG_;
  ik.X_WT = X_WG_grasp_;
  ik.preferred = req_.ik_hint;
  ik.seed = st_.seed;
  const IkResult g = solve_ik(req_.arm, ik);
  if (!g.ok) {
    *why = "grasp pose: " + g.reason;
    return false;
  }
  // Pre-grasp -> grasp, solved backwards from the grasp so the grasp configuration is the
  // one chosen above; then reversed.
  JointPath back;
  if (!line_path(X_WG_grasp_, X_WG_pre, g.q, &back, why)) {
    *why = "approach line: " + *why;
    return false;
  }
  path_approach_.q.assign(back.q.rbegin(), back.q.rend());
  path_approach_.duration = back.duration;
  const JointVector q_pre = path_approach_.q.front();
  // Ready (above the pre-grasp pose) -> pre-grasp; when not reachable start at the pre-grasp.
  const Eigen::Isometry3d X_WG_ready = Eigen::Translation3d(0, 0, cfg_.motion.ready_height_m) * X_WG_pre;
  std::string ignore;
  if (cfg_.motion.ready_height_m > 0 && line_path(X_WG_pre, X_WG_ready, q_pre, &back, &ignore)) {
    path_pre_.q.assign(back.q.rbegin(), back.q.rend());
    path_pre_.duration = back.duration;
  } else {
    path_pre_.q.assign(1, q_pre);
    path_pre_.duration = 0.0;
  }
  q_start_ = path_pre_.q.front();
  // Lift.
  const Eigen::Isometry3d X_WG_lift = Eigen::Translation3d(0, 0, st_.lift_height_m) * X_WG_grasp_;
  if (st_.lift_height_m > 0) {
    if (!line_path(X_WG_grasp_, X_WG_lift, g.q, &path_lift_, why)) {
      *why = "lift line: " + *why;
      return false;
    }
  } else {
    path_lift_.q.assign(1, g.q);
    path_lift_.duration = 0;
  }
  return true;
}

// The wrist tilt's joint path: G turned about its own closing axis y (the grasp axis) through
// its origin, the point between the pads (G at q0 times a rotation by +angle about +y of G), a
// waypoint every kTiltWaypointRad up to max, each IK-solved from the previous solution (like
// line_path). Returns the angle of the last waypoint reached (max, or
// less with the reason in *why when the IK fails or a joint would jump).
double Trial::plan_tilt(const JointVector& q0, double max, std::vector<JointVector>* out, double* step_rad,
                        std::string* why) {
  const Eigen::Isometry3d X_WG0 = joint_frames(req_.arm, q0)[kArmJoints] * X_FG_;
  const int n = std::max(1, static_cast<int>(std::ceil(max / TrialSettings::kTiltWaypointRad - 1e-9)));
  *step_rad = max > 0 ? max / n : 1.0;
  out->assign(1, q0);
  if (!(max > 0)) return 0.0;
  JointVector prev = q0;
  for (int k = 1; k <= n; ++k) {
    const double a = *step_rad * k;
    IkRequest ik;
    ik.X_FT = X_FG_;
    ik.X_WT = X_WG0 * Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY());
    ik.preferred = prev;
    ik.solutions_to_compare = 1;
    ik.seed = st_.seed;
    const IkResult r = solve_ik(req_.arm, ik);
    if (!r.ok) {
      *why = "no IK solution at " + num(a, 3) + " rad: " + r.reason;
      return *step_rad * (k - 1);
    }
    const double jump = (r.q - prev).cwiseAbs().maxCoeff();
    if (jump > cfg_.motion.max_joint_step_rad) {
      *why = "no continuous joint path: a joint jumps " + num(jump, 3) + " rad between " +
             num(*step_rad * (k - 1), 3) + " and " + num(a, 3) + " rad";
      return *step_rad * (k - 1);
    }
    out->push_back(r.q);
    prev = r.q;
  }
  return max;
}

void Trial::build_world() {
  dRandSetSeed(static_cast<unsigned long>(st_.seed));
  kinematic_ = cfg_.arm.drive == "kinematic";
  const double h = cfg_.time_step_s;
  world_ = dWorldCreate();
  dWorldSetGravity(world_, 0, 0, -cfg_.gravity_m_s2);
  dWorldSetERP(world_, cfg_.solver.erp);
  dWorldSetCFM(world_, cfg_.solver.cfm);
  dWorldSetQuickStepNumIterations(world_, cfg_.solver.iterations);
  dWorldSetQuickStepW(world_, cfg_.solver.sor_w);
  dWorldSetContactMaxCorrectingVel(world_, cfg_.contact.max_correcting_vel_m_s);
  dWorldSetContactSurfaceLayer(world_, cfg_.contact.surface_layer_m);
  dWorldSetAutoDisableFlag(world_, 0);
  contacts_ = dJointGroupCreate(0);
  (void)h;

  // Table: a static box, top at table_top_z.
  table_ = dCreateBox(nullptr, cfg_.table.size_m.x(), cfg_.table.size_m.y(), cfg_.table.size_m.z());
  dGeomSetPosition(table_, cfg_.table.center_xy_m.x(), cfg_.table.center_xy_m.y(),
                   req_.table_top_z - 0.5 * cfg_.table.size_m.z());

  // Object: body at the centre of mass, trimesh geom in O.
  const Mesh& mesh = *req_.mesh;
  // Shells wound consistently (closed ones outwards), open shells' triangles two-sided, a heavy
  // mesh simplified for contact.
  CollisionMesh cm = collision_mesh(mesh, cfg_.contact.collision_max_triangles, cfg_.contact.collision_max_error_m);
  res_.collision_triangles = static_cast<int>(cm.triangles.size());
  tri_vertices_.reserve(cm.vertices.size() * 3);
  for (const auto& v : cm.vertices) tri_vertices_.insert(tri_vertices_.end(), {v.x(), v.y(), v.z()});
  for (const auto& t : cm.triangles) tri_indices_.insert(tri_indices_.end(), {t[0], t[1], t[2]});
  tridata_ = dGeomTriMeshDataCreate();
  dGeomTriMeshDataBuildDouble(tridata_, tri_vertices_.data(), 3 * sizeof(double),
                              static_cast<int>(cm.vertices.size()), tri_indices_.data(),
                              static_cast<int>(tri_indices_.size()), 3 * sizeof(int));
  object_geom_ = dCreateTriMesh(nullptr, tridata_, nullptr, nullptr, nullptr);
  object_ = dBodyCreate(world_);
  dMass m;
  dMassSetZero(&m);
  const Eigen::Matrix3d& I = mp_.inertia;
  dMassSetParameters(&m, mp_.mass, 0, 0, 0, I(0, 0), I(1, 1), I(2, 2), I(0, 1), I(0, 2), I(1, 2));
  dBodySetMass(object_, &m);
  Eigen::Isometry3d X_WB = req_.X_WO * Eigen::Translation3d(mp_.com);
  set_pose(object_, X_WB);
  X_BO_ = Eigen::Isometry3d(Eigen::Translation3d(-mp_.com));
  dGeomSetBody(object_geom_, object_);
  set_geom_world(object_geom_, req_.X_WO);
  sampler_ = std::make_unique<PadSampler>(std::move(cm.vertices), std::move(cm.triangles), std::move(cm.two_sided));
  // The object rests on the table until something touches it: a disabled body costs the solver
  // nothing, and ODE enables it when a contact joins it to an enabled body (sim/README.md).
  dBodyDisable(object_);

  // Arm links at q_start. Link i runs from joint i to joint i+1 (link 7: the wrist flange and
  // the gripper palm: the "hand").
  const auto frames = joint_frames(req_.arm, q_start_);
  dBodyID parent = nullptr;
  for (int i = 0; i < kArmJoints; ++i) {
    const Eigen::Isometry3d& X_WJ = frames[i];
    const Eigen::Vector3d next = i + 1 < kArmJoints ? req_.arm.joints[i + 1].offset : req_.arm.flange_offset;
    const double L = next.norm();
    const double r = cfg_.arm.link_radius_m[i];
    dMass lm;
    dMassSetZero(&lm);
    Eigen::Matrix3d R_align = Eigen::Matrix3d::Identity();
    if (L > 1e-9)
      R_align = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), next / L).toRotationMatrix();
    dMassSetCylinderTotal(&lm, cfg_.arm.link_mass_kg[i], 3, r, std::max(L, 0.02));
    dMatrix3 Ra;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) Ra[a * 4 + b] = R_align(a, b);
    for (int a = 0; a < 3; ++a) Ra[a * 4 + 3] = 0;
    dMassRotate(&lm, Ra);
    dMassTranslate(&lm, 0.5 * next.x(), 0.5 * next.y(), 0.5 * next.z());
    if (i == kArmJoints - 1) {
      // The hand: the palm box as part of link 7.
      const Eigen::Isometry3d X_JF = Eigen::Isometry3d(Eigen::Translation3d(req_.arm.flange_offset));
      const Eigen::Isometry3d X_JG = X_JF * X_FG_;
      const auto boxes = gripper_boxes(req_.gripper, req_.opening_m);
      dMass pm;
      dMassSetBoxTotal(&pm, cfg_.gripper.palm_mass_kg, boxes[0].size.x(), boxes[0].size.y(), boxes[0].size.z());
      dMatrix3 Rg;
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) Rg[a * 4 + b] = X_JG.linear()(a, b);
      for (int a = 0; a < 3; ++a) Rg[a * 4 + 3] = 0;
      dMassRotate(&pm, Rg);
      const Eigen::Vector3d c = X_JG * boxes[0].X_GB.translation();
      dMassTranslate(&pm, c.x(), c.y(), c.z());
      dMassAdd(&lm, &pm);
    }
    const Eigen::Vector3d com(lm.c[0], lm.c[1], lm.c[2]);
    dMassTranslate(&lm, -com.x(), -com.y(), -com.z());
    dBodyID b = dBodyCreate(world_);
    dBodySetMass(b, &lm);
    link_com_[i] = com;
    if (kinematic_) dBodySetKinematic(b);
    const Eigen::Isometry3d X_WB_link = X_WJ * Eigen::Translation3d(com);
    set_pose(b, X_WB_link);
    link_[i] = b;
    // Collision capsule along the link (none for the zero-length flange link).
    if (L > 1e-9) {
      dGeomID g = dCreateCapsule(nullptr, r, std::max(1e-3, L - 2 * r > 0 ? L - 2 * r : 1e-3));
      dGeomSetBody(g, b);
      Eigen::Isometry3d X_WC = X_WJ * Eigen::Translation3d(0.5 * next);
      X_WC.linear() = X_WJ.linear() * R_align;
      set_geom_world(g, X_WC);
      link_geom_[i] = g;
    }
    dBodyID parent_body = parent;
    parent = b;
    if (kinematic_) continue;
    // Hinge i between this link and its parent (the fixed base for J1).
    dJointID j = dJointCreateHinge(world_, nullptr);
    dJointAttach(j, b, parent_body);
    dJointSetHingeAnchor(j, X_WJ.translation().x(), X_WJ.translation().y(), X_WJ.translation().z());
    const Eigen::Vector3d ax = X_WJ.linear() * req_.arm.joints[i].axis;
    dJointSetHingeAxis(j, ax.x(), ax.y(), ax.z());
    // ODE's hinge angle is 0 where it was attached (q_start) and wraps at +-pi: stops only
    // where the limit relative to q_start is within (-pi, pi); the controller clamps its
    // references to the limits everywhere (J5, J7 reach +-255 deg).
    const double lo = req_.arm.joints[i].lower - q_start_[i], hi = req_.arm.joints[i].upper - q_start_[i];
    if (lo > -M_PI + 0.05) dJointSetHingeParam(j, dParamLoStop, lo);
    if (hi < M_PI - 0.05) dJointSetHingeParam(j, dParamHiStop, hi);
    dJointSetHingeParam(j, dParamFMax, cfg_.arm.max_torque_nm[i]);
    dJointSetHingeParam(j, dParamVel, 0);
    dJointSetFeedback(j, &hinge_fb_[i]);
    hinge_[i] = j;
    hinge_prev_[i] = 0;
  }
  hand_ = link_[kArmJoints - 1];
  X_HG_ = body_pose(hand_).inverse() * (frames[kArmJoints] * X_FG_);
  const Eigen::Isometry3d X_WG0 = body_pose(hand_) * X_HG_;
  const auto boxes = gripper_boxes(req_.gripper, req_.opening_m);
  palm_ = dCreateBox(nullptr, boxes[0].size.x(), boxes[0].size.y(), boxes[0].size.z());
  dGeomSetBody(palm_, hand_);
  set_geom_world(palm_, X_WG0 * boxes[0].X_GB);
  // Fingers: bodies at the finger box centres; finger box + pad box geoms; sliders on the hand.
  const Eigen::Vector3d y_W = X_WG0.linear().col(1);
  const auto& s = req_.gripper.stroke;
  for (int i = 0; i < 2; ++i) {
    const GripperBox& fb = boxes[1 + i];
    const GripperBox& pb = boxes[3 + i];
    dBodyID f = dBodyCreate(world_);
    dMass fm;
    dMassSetBoxTotal(&fm, cfg_.gripper.finger_mass_kg, fb.size.x(), fb.size.y(), fb.size.z());
    dBodySetMass(f, &fm);
    set_pose(f, X_WG0 * fb.X_GB);
    finger_[i] = f;
    finger_geom_[i] = dCreateBox(nullptr, fb.size.x(), fb.size.y(), fb.size.z());
    dGeomSetBody(finger_geom_[i], f);
    set_geom_world(finger_geom_[i], X_WG0 * fb.X_GB);
    pad_geom_[i] = dCreateBox(nullptr, pb.size.x(), pb.size.y(), pb.size.z());
    dGeomSetBody(pad_geom_[i], f);
    set_geom_world(pad_geom_[i], X_WG0 * pb.X_GB);
    // Pad frame P: origin at the face centre, x along the width (G's x, signed so the frame
    // is right-handed), y along the length (G's z), z the face normal towards the object.
    const double sgn = i == 0 ? -1.0 : 1.0;  // pad 0 at y = -opening/2 facing +y
    Eigen::Isometry3d X_GP = Eigen::Isometry3d::Identity();
    X_GP.linear().col(0) = Eigen::Vector3d(i == 0 ? -1.0 : 1.0, 0, 0);
    X_GP.linear().col(1) = Eigen::Vector3d::UnitZ();
    X_GP.linear().col(2) = Eigen::Vector3d(0, -sgn, 0);
    X_GP.translation() = Eigen::Vector3d(0, sgn * 0.5 * req_.opening_m, 0);
    X_FP_[i] = body_pose(f).inverse() * X_WG0 * X_GP;
    // Slider: body1 = finger, position grows as the finger closes.
    dJointID sl = dJointCreateSlider(world_, nullptr);
    dJointAttach(sl, f, hand_);
    const Eigen::Vector3d ax = -sgn * y_W;
    dJointSetSliderAxis(sl, ax.x(), ax.y(), ax.z());
    dJointSetSliderParam(sl, dParamLoStop, -0.5 * (s.max_opening_m - req_.opening_m));
    dJointSetSliderParam(sl, dParamHiStop, 0.5 * (req_.opening_m - s.min_opening_m));
    dJointSetSliderParam(sl, dParamFMax, grip_force_);
    dJointSetSliderParam(sl, dParamVel, 0);
    dJointSetFeedback(sl, &slider_fb_[i]);
    slider_[i] = sl;
  }
  const std::size_t cells = static_cast<std::size_t>(cfg_.pad.grid[0]) * cfg_.pad.grid[1];
  pad_fb_.assign(2 * cells, dJointFeedback{});
  for (auto& v : friction_dir_) v.assign(cells, Eigen::Vector3d::Zero());
  q_ = q_start_;
  qd_.setZero();
  q_ref_ = q_start_;
  qd_ref_.setZero();
}

void Trial::destroy() {
  if (contacts_) dJointGroupDestroy(contacts_);
  contacts_ = nullptr;
  auto kill = [](dGeomID& g) {
    if (g) dGeomDestroy(g);
    g = nullptr;
  };
  kill(table_);
  kill(object_geom_);
  kill(palm_);
  for (auto& g : finger_geom_) kill(g);
  for (auto& g : pad_geom_) kill(g);
  for (auto& g : link_geom_) kill(g);
  if (tridata_) dGeomTriMeshDataDestroy(tridata_);
  tridata_ = nullptr;
  if (world_) dWorldDestroy(world_);  // bodies and joints with it
  world_ = nullptr;
}

bool aabb_overlap(dGeomID a, dGeomID b) {
  dReal A[6], B[6];
  dGeomGetAABB(a, A);
  dGeomGetAABB(b, B);
  return !(A[0] > B[1] || A[1] < B[0] || A[2] > B[3] || A[3] < B[2] || A[4] > B[5] || A[5] < B[4]);
}

void Trial::add_rigid_contacts(dGeomID a, dGeomID b, int pa, int pb, double mu) {
  if (!a || !b || !aabb_overlap(a, b)) return;
  const int maxc = (pa == kObject && pb == kTable) ? cfg_.contact.table_max_contacts : cfg_.contact.max_per_pair;
  std::vector<dContactGeom> cg(static_cast<std::size_t>(maxc));
  const int n = dCollide(a, b, maxc, cg.data(), sizeof(dContactGeom));
  if (n <= 0) return;
  const int robot = pa >= kPalm ? pa : pb;
  const int other = pa >= kPalm ? pb : pa;
  if (robot >= kPalm && first_collision_ < 0 &&
      (phase_ == TrialPhase::kPreGrasp || phase_ == TrialPhase::kApproach)) {
    first_collision_ = robot;
    first_collision_with_ = other;
  }
  rigid_pairs_.emplace_back(pa, pb);
  if (watch_tilt_hits_ && tilt_hit_ < 0 &&
      std::find(tilt_baseline_pairs_.begin(), tilt_baseline_pairs_.end(), std::make_pair(pa, pb)) ==
          tilt_baseline_pairs_.end()) {
    tilt_hit_ = robot >= kPalm ? robot : kObject;
    tilt_hit_with_ = robot >= kPalm ? other : kTable;
  }
  for (int k = 0; k < n; ++k) {
    dContact c{};
    c.geom = cg[k];
    c.surface.mode = dContactApprox1 | dContactSoftERP | dContactSoftCFM;
    c.surface.mu = mu;
    soft(cfg_.time_step_s, cfg_.contact.rigid_stiffness_n_per_m, cfg_.contact.rigid_damping_n_s_per_m, &c.surface);
    dJointID j = dJointCreateContact(world_, contacts_, &c);
    dJointAttach(j, dGeomGetBody(a), dGeomGetBody(b));
  }
}

void Trial::add_pad_contacts(int i) {
  pad_count_[i] = 0;
  if (!aabb_overlap(pad_geom_[i], object_geom_)) return;
  const auto& pad = req_.gripper.pad;
  const Eigen::Isometry3d X_WP = body_pose(finger_[i]) * X_FP_[i];
  const Eigen::Isometry3d X_WO_now = X_WO();
  const Eigen::Isometry3d X_OP = X_WO_now.inverse() * X_WP;
  const int nu = cfg_.pad.grid[0], nv = cfg_.pad.grid[1], sub = cfg_.pad.subsamples;
  if (sampler_->sample(X_OP, pad.width_m, pad.length_m, pad.thickness_m, nu * sub, nv * sub, &fine_,
                       &pad_cache_[i]) == 0)
    return;
  samples_ = lump(fine_, sub);
  pad_count_[i] = static_cast<int>(samples_.size());
  // Winkler layer: pressure k d over a fine cell of area a -> spring k a per fine point in
  // contact, lumped per coarse cell; Kelvin-Voigt damping k tau a (sim/README.md).
  const double a = pad.width_m * pad.length_m / (nu * sub * nv * sub);
  const Eigen::Vector3d n_W = X_WP.linear().col(2);
  const bool tangential = cfg_.pad.friction_directions != "pyramid";
  const bool aligned = cfg_.pad.friction_directions == "aligned";
  for (const PadSample& s : samples_) {
    const int cell = s.i * nv + s.j;
    const double kp = pad.stiffness_pa_per_m * a * s.points;
    const double kd = pad.stiffness_pa_per_m * cfg_.pad.damping_time_s * a * s.points;
    dContact c{};
    const Eigen::Vector3d p = X_WO_now * s.p_O;
    c.geom.pos[0] = p.x();
    c.geom.pos[1] = p.y();
    c.geom.pos[2] = p.z();
    c.geom.normal[0] = -n_W.x();
    c.geom.normal[1] = -n_W.y();
    c.geom.normal[2] = -n_W.z();
    c.geom.depth = s.depth;
    c.geom.g1 = pad_geom_[i];
    c.geom.g2 = object_geom_;
    c.surface.mode = dContactApprox1 | dContactSoftERP | dContactSoftCFM;
    c.surface.mu = req_.friction_mu;
    soft(cfg_.time_step_s, kp, kd, &c.surface);
    if (tangential) {
      const Eigen::Vector3d r = X_WP.linear() * Eigen::Vector3d(s.uv.x(), s.uv.y(), 0);
      Eigen::Vector3d t = n_W.cross(r);
      if (t.norm() < 1e-9) t = X_WP.linear().col(0);
      if (aligned) {
        const Eigen::Vector3d& d = friction_dir_[i][cell];
        const Eigen::Vector3d dt = d - d.dot(n_W) * n_W;
        if (dt.norm() > 1e-6) t = dt;
      }
      t.normalize();
      c.surface.mode |= dContactFDir1;
      if (aligned) {
        // Across the last force direction only a fraction of mu: the box limit becomes nearly the
        // Coulomb cone (|f| <= mu fn sqrt(1 + f^2)) and the direction can turn by atan(f) a step.
        c.surface.mode |= dContactMu2;
        c.surface.mu2 = cfg_.pad.aligned_cross_fraction * req_.friction_mu;
      }
      c.fdir1[0] = t.x();
      c.fdir1[1] = t.y();
      c.fdir1[2] = t.z();
    }
    if (cfg_.pad.spinning_friction_m > 0) {
      c.surface.mode |= dContactRolling;
      c.surface.rhoN = cfg_.pad.spinning_friction_m;
    }
    dJointID j = dJointCreateContact(world_, contacts_, &c);
    dJointAttach(j, finger_[i], object_);
    if (aligned) {
      dJointSetFeedback(j, &pad_fb_[pad_joints_.size()]);
      pad_joints_.push_back(PadJoint{i, cell, n_W});
    }
  }
}

void Trial::read_pad_feedback() {
  for (auto& v : friction_dir_) std::fill(v.begin(), v.end(), Eigen::Vector3d::Zero());
  for (std::size_t k = 0; k < pad_joints_.size(); ++k) {
    const PadJoint& pj = pad_joints_[k];
    const Eigen::Vector3d f(pad_fb_[k].f1[0], pad_fb_[k].f1[1], pad_fb_[k].f1[2]);
    friction_dir_[pj.pad][pj.cell] = f - f.dot(pj.n_W) * pj.n_W;
  }
  pad_joints_.clear();
}

void Trial::collide() {
  const double mu_r = cfg_.contact.rigid_mu;
  rigid_pairs_.clear();
  // The rigid gripper parts against the object: ODE's box-trimesh collider only where the
  // object's triangles can reach the box (a cheap conservative test on the sampler's tree).
  const Eigen::Isometry3d X_OW = X_WO().inverse();
  auto near_object = [&](dGeomID box) {
    dVector3 len;
    dGeomBoxGetLengths(box, len);
    const dReal* p = dGeomGetPosition(box);
    const dReal* R = dGeomGetRotation(box);
    Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) X_WB.linear()(a, b) = R[a * 4 + b];
    X_WB.translation() = Eigen::Vector3d(p[0], p[1], p[2]);
    return sampler_->may_touch_box(X_OW * X_WB, 0.5 * Eigen::Vector3d(len[0], len[1], len[2]), 1e-3);
  };
  if (dBodyIsEnabled(object_)) add_rigid_contacts(object_geom_, table_, kObject, kTable, cfg_.contact.table_mu);
  if (near_object(palm_)) add_rigid_contacts(palm_, object_geom_, kPalm, kObject, mu_r);
  add_rigid_contacts(palm_, table_, kPalm, kTable, mu_r);
  for (int i = 0; i < 2; ++i) {
    if (near_object(finger_geom_[i])) add_rigid_contacts(finger_geom_[i], object_geom_, kFinger0 + i, kObject, mu_r);
    add_rigid_contacts(finger_geom_[i], table_, kFinger0 + i, kTable, mu_r);
    add_rigid_contacts(pad_geom_[i], table_, kPad0 + i, kTable, mu_r);
  }
  for (int i = 0; i < kArmJoints; ++i) {
    if (!link_geom_[i]) continue;
    add_rigid_contacts(link_geom_[i], object_geom_, kLink1 + i, kObject, mu_r);
    if (i >= 2) add_rigid_contacts(link_geom_[i], table_, kLink1 + i, kTable, mu_r);
  }
  pad_joints_.clear();
  for (int i = 0; i < 2; ++i) add_pad_contacts(i);
}

void Trial::drive_kinematic() {
  const auto frames = joint_frames(req_.arm, q_ref_);
  Eigen::Vector3d w = Eigen::Vector3d::Zero();
  std::array<Eigen::Vector3d, 7> axes, origins;
  for (int i = 0; i < kArmJoints; ++i) {
    axes[i] = frames[i].linear() * req_.arm.joints[i].axis;
    origins[i] = frames[i].translation();
  }
  for (int i = 0; i < kArmJoints; ++i) {
    const Eigen::Isometry3d X = frames[i] * Eigen::Translation3d(link_com_[i]);
    set_pose(link_[i], X);
    w += axes[i] * qd_ref_[i];
    Eigen::Vector3d v = Eigen::Vector3d::Zero();
    for (int k = 0; k <= i; ++k) v += axes[k].cross(X.translation() - origins[k]) * qd_ref_[k];
    dBodySetLinearVel(link_[i], v.x(), v.y(), v.z());
    dBodySetAngularVel(link_[i], w.x(), w.y(), w.z());
  }
}

void Trial::read_joints() {
  if (kinematic_) {
    for (int i = 0; i < kArmJoints; ++i)
      q_[i] = std::clamp(q_ref_[i], req_.arm.joints[i].lower, req_.arm.joints[i].upper);
    qd_ = qd_ref_;
    return;
  }
  for (int i = 0; i < kArmJoints; ++i) {
    const double a = dJointGetHingeAngle(hinge_[i]);
    q_[i] += wrap_pi(a - hinge_prev_[i]);
    hinge_prev_[i] = a;
    qd_[i] = dJointGetHingeAngleRate(hinge_[i]);
  }
}

double Trial::finger_force(int i) const {
  const dJointFeedback& fb = slider_fb_[i];
  dVector3 ax;
  dJointGetSliderAxis(slider_[i], ax);
  return std::abs(fb.f1[0] * ax[0] + fb.f1[1] * ax[1] + fb.f1[2] * ax[2]);
}

void Trial::step() {
  if (cb_.cancel && cb_.cancel->load()) throw Abort{FailureReason::kTimeout, "cancelled"};
  if (t_ >= st_.max_sim_time_s)
    throw Abort{FailureReason::kTimeout, "max_sim_time_s " + num(st_.max_sim_time_s) + " s reached"};
  // Arm servo: velocity command = reference rate + gain * error, within the limits.
  if (kinematic_) {
    for (int i = 0; i < kArmJoints; ++i)
      q_ref_[i] = std::clamp(q_ref_[i], req_.arm.joints[i].lower, req_.arm.joints[i].upper);
    drive_kinematic();
  }
  for (int i = 0; i < kArmJoints && !kinematic_; ++i) {
    const double qr = std::clamp(q_ref_[i], req_.arm.joints[i].lower, req_.arm.joints[i].upper);
    double v = qd_ref_[i] + cfg_.arm.position_gain_1_s * (qr - q_[i]);
    v = std::clamp(v, -cfg_.arm.max_joint_speed_rad_s, cfg_.arm.max_joint_speed_rad_s);
    dJointSetHingeParam(hinge_[i], dParamVel, v);
  }
  for (int i = 0; i < 2; ++i) {
    const double pos = dJointGetSliderPosition(slider_[i]);
    const double v = std::clamp(cfg_.gripper.position_gain_1_s * (finger_target_[i] - pos),
                                -cfg_.gripper.max_finger_speed_m_s, cfg_.gripper.max_finger_speed_m_s);
    dJointSetSliderParam(slider_[i], dParamVel, v);
    dJointSetSliderParam(slider_[i], dParamFMax, grip_force_);
  }
  dBodyAddTorque(object_, object_torque_W_.x(), object_torque_W_.y(), object_torque_W_.z());
  dBodyAddForce(object_, object_force_W_.x(), object_force_W_.y(), object_force_W_.z());
  const auto c0 = std::chrono::steady_clock::now();
  collide();
  const auto c1 = std::chrono::steady_clock::now();
  if (cfg_.solver.type == "step") dWorldStep(world_, cfg_.time_step_s);
  else dWorldQuickStep(world_, cfg_.time_step_s);
  const auto c2 = std::chrono::steady_clock::now();
  res_.wall_collision_s += std::chrono::duration<double>(c1 - c0).count();
  res_.wall_solver_s += std::chrono::duration<double>(c2 - c1).count();
  if (cfg_.pad.friction_directions == "aligned") read_pad_feedback();
  dJointGroupEmpty(contacts_);
  t_ += cfg_.time_step_s;
  ++steps_;
  read_joints();
  const dReal* p = dBodyGetPosition(object_);
  const dReal* v = dBodyGetLinearVel(object_);
  if (!std::isfinite(p[0] + p[1] + p[2] + v[0] + v[1] + v[2]) || std::abs(v[0]) + std::abs(v[1]) + std::abs(v[2]) > 50)
    throw Abort{FailureReason::kSimUnstable, "the object's state diverged at t = " + num(t_, 4) + " s"};
  update_slip();
  if (cb_.on_state && st_.state_rate_hz > 0 && t_ + 1e-12 >= next_state_t_) {
    cb_.on_state(state());
    next_state_t_ += 1.0 / st_.state_rate_hz;
  }
}

void Trial::update_slip() {
  if (!grasp_ref_set_) return;
  const Eigen::Isometry3d X_GO = X_WG().inverse() * X_WO();
  rel_mm_ = 1e3 * (X_GO * p_O_grasp_).norm();
  rel_deg_ = rotation_angle(X_GO_ref_.linear().transpose() * X_GO.linear()) * 180.0 / M_PI;
  res_.slip_mm = std::max(res_.slip_mm, rel_mm_);
  res_.slip_deg = std::max(res_.slip_deg, rel_deg_);
}

TrialState Trial::state() const {
  TrialState s;
  s.phase = phase_;
  s.sim_time_s = t_;
  s.progress = static_cast<double>(static_cast<int>(phase_)) / static_cast<double>(TrialPhase::kDone);
  if (!world_) return s;
  s.q = q_;
  s.qd = qd_;
  for (int i = 0; i < kArmJoints && !kinematic_; ++i) {
    const dJointFeedback& fb = hinge_fb_[i];
    dVector3 ax;
    dJointGetHingeAxis(hinge_[i], ax);
    s.tau[i] = fb.t1[0] * ax[0] + fb.t1[1] * ax[1] + fb.t1[2] * ax[2];
  }
  for (int i = 0; i < 2; ++i) {
    s.finger_travel_m[i] = dJointGetSliderPosition(slider_[i]);
    s.finger_force_n[i] = finger_force(i);
  }
  s.opening_m = req_.opening_m - s.finger_travel_m[0] - s.finger_travel_m[1];
  s.X_WG = X_WG();
  s.X_WO = X_WO();
  s.disturbance = disturbance_;
  s.pad_contacts = pad_count_[0] + pad_count_[1];
  return s;
}

void Trial::enter(TrialPhase p, const std::string& msg) {
  phase_ = p;
  res_.phase_reached = p;
  if (cb_.on_phase) {
    TrialState s = state();
    s.message = msg;
    cb_.on_phase(s);
  }
}

void Trial::check_collision_now() {
  if (first_collision_ >= 0)
    throw Abort{FailureReason::kCollision, std::string(part_name(first_collision_)) + " hit the " +
                                               part_name(first_collision_with_) + " during " +
                                               to_string(phase_) + " at t = " + num(t_, 4) + " s"};
}

bool Trial::check_drop_now() {
  if (!grasp_ref_set_) return false;
  const bool contact = pad_count_[0] > 0 && pad_count_[1] > 0;
  if (contact) no_contact_since_ = -1;
  else if (no_contact_since_ < 0) no_contact_since_ = t_;
  const bool lost = no_contact_since_ >= 0 && t_ - no_contact_since_ > 0.05;
  if (lost || rel_mm_ > 1e3 * st_.drop_distance_m) {
    res_.dropped = true;
    return true;
  }
  return false;
}

void Trial::follow(const JointPath& path, bool check_collision, bool check_drop, FailureReason drop_reason) {
  const double t0 = t_;
  while (t_ - t0 < path.duration) {
    path.eval(t_ - t0, &q_ref_, &qd_ref_);
    step();
    if (check_collision) check_collision_now();
    if (check_drop && check_drop_now())
      throw Abort{drop_reason, "the object left the gripper during " + std::string(to_string(phase_)) +
                                   " at t = " + num(t_, 4) + " s"};
  }
  q_ref_ = path.q.back();
  qd_ref_.setZero();
}

void Trial::settle(double seconds, bool check_collision, bool check_drop, FailureReason drop_reason) {
  const double t0 = t_;
  qd_ref_.setZero();
  while (t_ - t0 < seconds) {
    step();
    if (check_collision) check_collision_now();
    if (check_drop && check_drop_now())
      throw Abort{drop_reason, "the object left the gripper during " + std::string(to_string(phase_)) +
                                   " at t = " + num(t_, 4) + " s"};
  }
}

TrialResult Trial::run() {
  wall0_ = std::chrono::steady_clock::now();
  validate();  // throws TrialError
  init_ode();
  res_.object_mass_kg = mp_.mass;
  res_.mass_model = mp_.solid_note;
  grip_force_ = st_.grip_force_n;
  if (grip_force_ == 0 && st_.grip_force_zero_means_max) grip_force_ = req_.gripper.grip.max_force_n;
  const double target_opening = req_.contact_width_m > 0
                                    ? std::max(req_.gripper.stroke.min_opening_m, req_.contact_width_m - 2 * st_.pad_depth_m)
                                    : req_.gripper.stroke.min_opening_m;
  close_target_ = 0.5 * (req_.opening_m - target_opening);
  try {
    enter(TrialPhase::kPlanningPath, "IK for the pre-grasp, approach and lift paths");
    std::string why;
    const auto p0 = std::chrono::steady_clock::now();
    const bool planned = plan_paths(&why);
    res_.wall_path_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - p0).count();
    if (!planned) throw Abort{FailureReason::kUnreachable, why};
    build_world();
    enter(TrialPhase::kPreGrasp, "moving to the pre-grasp pose");
    follow(path_pre_, true, false, FailureReason::kNone);
    settle(cfg_.motion.settle_s, true, false, FailureReason::kNone);
    enter(TrialPhase::kApproach, "approaching");
    follow(path_approach_, true, false, FailureReason::kNone);
    settle(cfg_.motion.settle_s, true, false, FailureReason::kNone);
    enter(TrialPhase::kClose, "closing to " + num(1e3 * target_opening, 4) + " mm, force limit " +
                                  num(grip_force_, 4) + " N");
    finger_target_ = {close_target_, close_target_};
    {
      const double t0 = t_;
      double still_since = -1;
      while (t_ - t0 < cfg_.motion.close_timeout_s) {
        step();
        bool done = true;
        for (int i = 0; i < 2; ++i) {
          const double pos = dJointGetSliderPosition(slider_[i]);
          const double rate = std::abs(dJointGetSliderPositionRate(slider_[i]));
          if (!(std::abs(pos - close_target_) < 2e-4 || (rate < 1e-3 && t_ - t0 > 0.05))) done = false;
        }
        if (done) {
          if (still_since < 0) still_since = t_;
          if (t_ - still_since > 0.05) break;
        } else {
          still_since = -1;
        }
      }
    }
    settle(cfg_.motion.settle_s, false, false, FailureReason::kNone);
    if (pad_count_[0] == 0 || pad_count_[1] == 0)
      throw Abort{FailureReason::kNoContact, "fingers closed with " + std::to_string(pad_count_[0]) + " / " +
                                                 std::to_string(pad_count_[1]) + " pad contact points"};
    X_GO_ref_ = X_WG().inverse() * X_WO();
    p_O_grasp_ = X_GO_ref_.inverse().translation();
    grasp_ref_set_ = true;
    enter(TrialPhase::kLift, "lifting " + num(1e3 * st_.lift_height_m, 4) + " mm");
    follow(path_lift_, false, true, FailureReason::kDroppedLift);
    enter(TrialPhase::kHold, "holding " + num(st_.hold_time_s, 4) + " s");
    settle(std::max(cfg_.motion.settle_s, st_.hold_time_s), false, true, FailureReason::kDroppedHold);
    res_.held = true;
    res_.pad_contacts = pad_count_;
    res_.contact_count = pad_count_[0] + pad_count_[1];
    res_.grip_force_n = 0.5 * (finger_force(0) + finger_force(1));
    {
      // Torsional capacity of the current pad contacts (friction about each pad's centre).
      double cap = 0;
      const auto& pad = req_.gripper.pad;
      // On a fine grid (8x the contact grid per side), independent of the lumping.
      const int fu = 8 * cfg_.pad.grid[0], fv = 8 * cfg_.pad.grid[1];
      const double a = pad.width_m * pad.length_m / (fu * fv);
      for (int i = 0; i < 2; ++i) {
        const Eigen::Isometry3d X_OP = X_WO().inverse() * body_pose(finger_[i]) * X_FP_[i];
        sampler_->sample(X_OP, pad.width_m, pad.length_m, pad.thickness_m, fu, fv, &fine_);
        for (const PadSample& s : fine_) cap += req_.friction_mu * pad.stiffness_pa_per_m * a * s.depth * s.uv.norm();
      }
      res_.torsion_capacity_nm = cap;
    }
    if (st_.disturb != Disturbance::kNone) {
      const bool tilt = st_.disturb == Disturbance::kTilt;
      const double rate = tilt && st_.disturb_rate == 0 ? TrialSettings::kTiltDefaultRate : st_.disturb_rate;
      // The ramp's end: disturb_max (0 = none), for the tilt kTiltDefaultMax or where the arm's IK
      // path ends.
      double limit = tilt && st_.disturb_max == 0 ? TrialSettings::kTiltDefaultMax : st_.disturb_max;
      std::vector<JointVector> tilt_q;
      double tilt_step = 1.0;
      if (tilt) {
        std::string tilt_why;
        const auto pt0 = std::chrono::steady_clock::now();
        const double reached = plan_tilt(q_ref_, limit, &tilt_q, &tilt_step, &tilt_why);
        res_.wall_path_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - pt0).count();
        if (reached < limit) {
          res_.disturbance_note = "tilt limited to " + num(reached, 3) + " rad (of " + num(limit, 3) +
                                  ") by the arm: " + tilt_why;
          limit = reached;
        }
      }
      res_.disturbance_limit = limit;
      enter(TrialPhase::kDisturb, st_.disturb == Disturbance::kTorque ? "torque ramp about the grasp axis"
                                  : tilt ? "wrist tilt about G's closing axis y, up to " + num(limit, 3) + " rad"
                                         : "downward pull ramp");
      const Eigen::Isometry3d X_GO_d = X_WG().inverse() * X_WO();
      const Eigen::Vector3d p_O_d = X_GO_d.inverse().translation();  // at G's origin now
      if (tilt) {
        tilt_baseline_pairs_ = rigid_pairs_;  // touching at the end of HOLD: part of the grasp
        watch_tilt_hits_ = true;
      }
      const double t0 = t_;
      const double Ta = TrialSettings::kTiltAccelTime;
      bool onset = false;
      double sustained = 0.0;
      while (true) {
        const double tau = t_ - t0;
        // The tilt starts with a constant angular acceleration for Ta (the arm cannot jump to
        // the rate); torque and force ramps start at once.
        const double value = !tilt ? rate * tau : tau < Ta ? 0.5 * rate * tau * tau / Ta : rate * (tau - 0.5 * Ta);
        const bool capped = (tilt || limit > 0) && value >= limit;
        disturbance_ = capped ? limit : value;
        const Eigen::Isometry3d Xg = X_WG();
        if (st_.disturb == Disturbance::kTorque) object_torque_W_ = disturbance_ * Xg.linear().col(1);
        else if (st_.disturb == Disturbance::kForce) object_force_W_ = Eigen::Vector3d(0, 0, -disturbance_);
        else {
          // Along the precomputed joint path, linear between the 1-degree waypoints.
          const int n = static_cast<int>(tilt_q.size()) - 1;
          if (n < 1) {
            q_ref_ = tilt_q.front();
            qd_ref_.setZero();
          } else {
            const double x = disturbance_ / tilt_step;
            const int k = std::clamp(static_cast<int>(std::floor(x)), 0, n - 1);
            const double f = std::min(1.0, x - k);
            const JointVector dq = tilt_q[k + 1] - tilt_q[k];
            q_ref_ = tilt_q[k] + f * dq;
            qd_ref_ = capped ? JointVector::Zero() : JointVector(dq * ((tau < Ta ? rate * tau / Ta : rate) / tilt_step));
          }
        }
        step();
        if (tilt_hit_ >= 0) {
          // The arm swept a rigid part into the object or the table (or the object into the
          // table): what follows would not be the grasp's friction against gravity. Ends the ramp;
          // this step does not count as sustained.
          const std::string hit = "tilt stopped at " + num(disturbance_, 3) + " rad: " +
                                  part_name(tilt_hit_) + " hit the " + part_name(tilt_hit_with_);
          res_.disturbance_note = res_.disturbance_note.empty() ? hit : hit + "; " + res_.disturbance_note;
          break;
        }
        const Eigen::Isometry3d X_GO = X_WG().inverse() * X_WO();
        const double dmm = 1e3 * (X_GO * p_O_d).norm();
        const double ddeg = rotation_angle(X_GO_d.linear().transpose() * X_GO.linear()) * 180.0 / M_PI;
        if (!onset && (dmm > st_.slip_onset_mm || ddeg > st_.slip_onset_deg)) onset = true;
        if (!onset) sustained = disturbance_;
        if (dmm > st_.slip_limit_mm || ddeg > st_.slip_limit_deg) {
          res_.slipped = true;
          break;
        }
        if (check_drop_now()) break;
        if ((tilt || limit > 0) && value >= limit + rate * 0.5) break;  // held 0.5 s at max
      }
      watch_tilt_hits_ = false;
      res_.max_disturbance_sustained = sustained;
      res_.disturbance_at_end = disturbance_;
      object_torque_W_.setZero();
      object_force_W_.setZero();
      qd_ref_.setZero();
    }
    enter(TrialPhase::kDone, "done");
  } catch (const Abort& a) {
    res_.failure_reason = a.reason;
    res_.failure_message = a.message;
    if (a.reason == FailureReason::kDroppedLift || a.reason == FailureReason::kDroppedHold) res_.dropped = true;
    // Drops and timeouts after the grasp are outcomes of a trial that ran; the rest failed.
    const TrialPhase reached = res_.phase_reached;
    enter(TrialPhase::kFailed, a.message);
    res_.phase_reached = reached;
  } catch (const OdeError& e) {
    res_.failure_reason = FailureReason::kError;
    res_.failure_message = std::string(e.what()) + " (the trial was stopped; the simulator carries on)";
    const TrialPhase reached = res_.phase_reached;
    enter(TrialPhase::kFailed, res_.failure_message);
    res_.phase_reached = reached;
  }
  res_.sim_time_s = t_;
  res_.steps = steps_;
  res_.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0_).count();
  std::ostringstream m;
  if (res_.failure_reason != FailureReason::kNone) {
    m << to_string(res_.failure_reason) << ": " << res_.failure_message;
  } else {
    m << (res_.held ? "held" : "not held") << ", " << res_.contact_count << " pad contacts, grip "
      << num(res_.grip_force_n, 4) << " N";
    if (st_.disturb != Disturbance::kNone) {
      m << ", "
        << (res_.slipped   ? "slipped"
            : res_.dropped ? "dropped"
            : tilt_hit_ >= 0 ? "held until a contact stopped the tilt"
                             : "held through the ramp")
        << " after sustaining " << num(res_.max_disturbance_sustained, 4)
        << (st_.disturb == Disturbance::kTorque ? " N*m" : st_.disturb == Disturbance::kTilt ? " rad" : " N");
      if (st_.disturb == Disturbance::kTilt)
        m << " (" << num(res_.max_disturbance_sustained * 180.0 / M_PI, 4) << " deg of tilt)";
      if (!res_.disturbance_note.empty()) m << "; " << res_.disturbance_note;
    }
  }
  m << " (slip " << num(res_.slip_mm, 3) << " mm, " << num(res_.slip_deg, 3) << " deg; sim "
    << num(res_.sim_time_s, 4) << " s, wall " << num(res_.wall_time_s, 3) << " s)";
  res_.message = m.str();
  return res_;
}

}  // namespace

TrialRequest request_from_candidate(const Mesh& mesh, const PlanCandidate& c, const PlannerSettings& ps) {
  TrialRequest r;
  r.mesh = &mesh;
  r.X_WO = ps.X_WO;
  r.X_OG = c.X_OG;
  r.opening_m = c.opening;
  r.contact_width_m = c.contact_width;
  if (c.reach_checked && c.reachable) r.ik_hint = c.ik_joints;
  r.candidate_id = c.id;
  r.table_top_z = ps.support_plane_height;
  r.gripper = ps.gripper;
  r.arm = ps.arm;
  r.friction_mu = ps.friction_mu;
  r.settings.pad_depth_m = ps.pad_depth;
  return r;
}

TrialResult TrialRunner::run(const TrialRequest& request, const TrialCallbacks& callbacks) {
  Trial t(request, callbacks);
  return t.run();
}

TrialResult run_trial(const TrialRequest& request, const TrialCallbacks& callbacks) {
  return TrialRunner().run(request, callbacks);
}

}  // namespace quadgrasp::sim
