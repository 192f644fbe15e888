#include "reach/pa10.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <fstream>
#include <sstream>

namespace quadgrasp {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kAxisTolerance = 1e-9;
constexpr double kParallelTolerance = 1e-12;

double deg(double d) { return d * kPi / 180.0; }

std::string quoted(const std::string& s) { return "\"" + s + "\""; }

[[noreturn]] void fail(const std::string& source, const std::string& field,
                       const std::string& problem) {
  throw ArmError(source + ": " + field + ": " + problem);
}

bool finite(const Eigen::Vector3d& v) { return v.allFinite(); }

// The PA10-7C numbers of DESIGN.md section 4 (and models/pa10.json).
ArmModel build_pa10() {
  ArmModel arm;
  arm.name = "PA10-7C";
  const double offsets[kArmJoints] = {0.2, 0.115, 0.28, 0.17, 0.25, 0.25, 0.08};
  const double limits[kArmJoints] = {177, 94, 174, 137, 255, 165, 255};
  for (int i = 0; i < kArmJoints; ++i) {
    ArmJoint& j = arm.joints[i];
    j.name = "J" + std::to_string(i + 1);
    j.axis = (i % 2 == 0) ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
    j.offset = Eigen::Vector3d(0, 0, offsets[i]);
    j.lower = -deg(limits[i]);
    j.upper = deg(limits[i]);
  }
  arm.flange_offset = Eigen::Vector3d::Zero();
  arm.link_radius_m = kPa10LinkRadii;
  arm.default_placement.table_top_z = 0.10;
  arm.default_placement.X_WO = Eigen::Isometry3d(Eigen::Translation3d(0.75, 0.0, 0.10));
  return arm;
}

// ---- JSON access with messages naming the file and the field ----

using nlohmann::json;

const json& member(const std::string& src, const json& obj, const std::string& field,
                   const std::string& key) {
  if (!obj.is_object()) fail(src, field, "expected an object");
  const auto it = obj.find(key);
  if (it == obj.end()) fail(src, field.empty() ? key : field + "." + key, "missing");
  return *it;
}

double number(const std::string& src, const json& v, const std::string& field) {
  // JSON has no NaN or Infinity, and nlohmann refuses an overflowing literal (1e999) while
  // parsing; this check is for what a future reader might let through.
  if (!v.is_number()) fail(src, field, "expected a number, got " + std::string(v.type_name()));
  const double d = v.get<double>();
  if (!std::isfinite(d)) fail(src, field, "not a finite number");
  return d;
}

std::string text(const std::string& src, const json& v, const std::string& field) {
  if (!v.is_string()) fail(src, field, "expected a string, got " + std::string(v.type_name()));
  return v.get<std::string>();
}

Eigen::Vector3d vec3(const std::string& src, const json& v, const std::string& field) {
  if (!v.is_array() || v.size() != 3) fail(src, field, "expected an array of 3 numbers");
  Eigen::Vector3d r;
  for (int k = 0; k < 3; ++k) r[k] = number(src, v[k], field + "[" + std::to_string(k) + "]");
  return r;
}

void check_model(const ArmModel& arm, const std::string& src) {
  for (int i = 0; i < kArmJoints; ++i) {
    const ArmJoint& j = arm.joints[i];
    const std::string f = "joints[" + std::to_string(i) + "]";
    if (!finite(j.axis)) fail(src, f + ".axis", "not finite");
    if (std::abs(j.axis.norm() - 1.0) > kAxisTolerance) {
      std::ostringstream s;
      s << "not a unit vector (norm " << j.axis.norm() << ")";
      fail(src, f + ".axis", s.str());
    }
    if (!finite(j.offset)) fail(src, f + ".offset_m", "not finite");
    if (!std::isfinite(j.lower) || !std::isfinite(j.upper)) {
      fail(src, f + ".limit_deg", "not finite");
    }
    if (!(j.lower < j.upper)) {
      std::ostringstream s;
      s << "lower limit " << j.lower * 180 / kPi << " deg is not below upper limit "
        << j.upper * 180 / kPi << " deg";
      fail(src, f + ".limit_deg", s.str());
    }
  }
  if (!finite(arm.flange_offset)) fail(src, "flange.offset_m", "not finite");
  for (int i = 0; i < kArmJoints; ++i) {
    const double r = arm.link_radius_m[i];
    const std::string f = "link_radius_m[" + std::to_string(i) + "]";
    if (!std::isfinite(r)) fail(src, f, "not finite");
    if (r < 0) {
      std::ostringstream s;
      s << "must be >= 0, got " << r;
      fail(src, f, s.str());
    }
  }
  const Eigen::Isometry3d& X = arm.default_placement.X_WO;
  if (!std::isfinite(arm.default_placement.table_top_z) || !X.matrix().allFinite()) {
    fail(src, "default_placement", "not finite");
  }
  if (std::abs(X.translation().z() - arm.default_placement.table_top_z) > 1e-9) {
    fail(src, "default_placement.object_position_m[2]",
         "must equal table_top_z_m (the object stands on the table top)");
  }
}

}  // namespace

JointVector ArmModel::lower() const {
  JointVector v;
  for (int i = 0; i < kArmJoints; ++i) v[i] = joints[i].lower;
  return v;
}

JointVector ArmModel::upper() const {
  JointVector v;
  for (int i = 0; i < kArmJoints; ++i) v[i] = joints[i].upper;
  return v;
}

bool ArmModel::within_limits(const JointVector& q) const {
  for (int i = 0; i < kArmJoints; ++i) {
    if (!(q[i] >= joints[i].lower && q[i] <= joints[i].upper)) return false;
  }
  return true;
}

ArmModel pa10_default() { return build_pa10(); }

void validate_arm(const ArmModel& arm) { check_model(arm, "arm model"); }

ArmModel load_arm(const std::string& path) {
  const std::string src = quoted(path);
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(src, "file", "cannot be opened (missing or unreadable)");
  json doc;
  try {
    doc = json::parse(in);
  } catch (const json::exception& e) {  // parse_error, or out_of_range for 1e999
    fail(src, "file", std::string("not valid JSON: ") + e.what());
  }
  if (!doc.is_object()) fail(src, "file", "expected a JSON object at the top level");

  ArmModel arm;
  arm.name = text(src, member(src, doc, "", "name"), "name");
  const json& joints = member(src, doc, "", "joints");
  if (!joints.is_array()) fail(src, "joints", "expected an array");
  if (joints.size() != static_cast<std::size_t>(kArmJoints)) {
    fail(src, "joints",
         "expected " + std::to_string(kArmJoints) + " joints, got " +
             std::to_string(joints.size()));
  }
  for (int i = 0; i < kArmJoints; ++i) {
    const std::string f = "joints[" + std::to_string(i) + "]";
    const json& j = joints[static_cast<std::size_t>(i)];
    ArmJoint& out = arm.joints[i];
    out.name = text(src, member(src, j, f, "name"), f + ".name");
    const std::string t = text(src, member(src, j, f, "type"), f + ".type");
    if (t != "revolute") fail(src, f + ".type", "expected \"revolute\", got " + quoted(t));
    out.axis = vec3(src, member(src, j, f, "axis"), f + ".axis");
    out.offset = vec3(src, member(src, j, f, "offset_m"), f + ".offset_m");
    const json& lim = member(src, j, f, "limit_deg");
    if (!lim.is_array() || lim.size() != 2) {
      fail(src, f + ".limit_deg", "expected [lower, upper] in degrees");
    }
    out.lower = deg(number(src, lim[0], f + ".limit_deg[0]"));
    out.upper = deg(number(src, lim[1], f + ".limit_deg[1]"));
  }
  arm.flange_offset =
      vec3(src, member(src, member(src, doc, "", "flange"), "flange", "offset_m"),
           "flange.offset_m");

  {
    // Required like every other key: a silent default would give another arm the PA10's radii.
    const json& lr = member(src, doc, "", "link_radius_m");
    if (!lr.is_array() || lr.size() != static_cast<std::size_t>(kArmJoints)) {
      fail(src, "link_radius_m", "expected an array of " + std::to_string(kArmJoints) + " numbers (m)");
    }
    for (int i = 0; i < kArmJoints; ++i) {
      arm.link_radius_m[i] = number(src, lr[static_cast<std::size_t>(i)], "link_radius_m[" + std::to_string(i) + "]");
    }
  }

  const json& pl = member(src, doc, "", "default_placement");
  const std::string pf = "default_placement";
  arm.default_placement.table_top_z =
      number(src, member(src, pl, pf, "table_top_z_m"), pf + ".table_top_z_m");
  const Eigen::Vector3d p_WO =
      vec3(src, member(src, pl, pf, "object_position_m"), pf + ".object_position_m");
  const double yaw = deg(number(src, member(src, pl, pf, "object_yaw_deg"), pf + ".object_yaw_deg"));
  arm.default_placement.X_WO =
      Eigen::Translation3d(p_WO) * Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ());

  check_model(arm, src);
  for (ArmJoint& j : arm.joints) j.axis.normalize();
  return arm;
}

std::array<Eigen::Isometry3d, kArmJoints + 1> joint_frames(const ArmModel& arm,
                                                           const JointVector& q) {
  if (!q.allFinite()) throw std::invalid_argument("joint_frames: q is not finite");
  std::array<Eigen::Isometry3d, kArmJoints + 1> X;
  Eigen::Isometry3d cur = Eigen::Isometry3d::Identity();
  for (int i = 0; i < kArmJoints; ++i) {
    const ArmJoint& j = arm.joints[i];
    cur = cur * Eigen::Translation3d(j.offset) * Eigen::AngleAxisd(q[i], j.axis);
    X[i] = cur;
  }
  X[kArmJoints] = cur * Eigen::Translation3d(arm.flange_offset);
  return X;
}

ArmClearance arm_table_clearance(const ArmModel& arm, const JointVector& q, double table_top_z) {
  if (!q.allFinite()) throw std::invalid_argument("arm_table_clearance: q is not finite");
  if (!std::isfinite(table_top_z)) {
    throw std::invalid_argument("arm_table_clearance: table_top_z is not finite");
  }
  const auto X = joint_frames(arm, q);
  ArmClearance c;
  c.per_link.fill(std::numeric_limits<double>::infinity());
  for (int i = kFirstTableLink - 1; i < kArmJoints; ++i) {
    // As sim/src/trial.cpp builds link i + 1's capsule: from J_(i+1) along the next offset.
    const Eigen::Vector3d next = i + 1 < kArmJoints ? arm.joints[i + 1].offset : arm.flange_offset;
    const double L = next.norm();
    if (!(L > 1e-9)) continue;
    const double r = arm.link_radius_m[i];
    const double cyl = std::max(1e-3, L - 2 * r > 0 ? L - 2 * r : 1e-3);  // ODE capsule length
    const Eigen::Vector3d dir_W = X[i].linear() * (next / L);
    const double mid_z = (X[i] * (0.5 * next)).z();
    const double bottom = mid_z - 0.5 * cyl * std::abs(dir_W.z()) - r;
    c.per_link[i] = bottom - table_top_z;
    if (c.per_link[i] < c.clearance_m) {
      c.clearance_m = c.per_link[i];
      c.link = i + 1;
    }
  }
  return c;
}

Eigen::Isometry3d forward_kinematics(const ArmModel& arm, const JointVector& q) {
  if (!q.allFinite()) throw std::invalid_argument("forward_kinematics: q is not finite");
  return joint_frames(arm, q)[kArmJoints];
}

ArmJacobian tool_jacobian(const ArmModel& arm, const JointVector& q,
                          const Eigen::Isometry3d& X_FT) {
  if (!q.allFinite()) throw std::invalid_argument("tool_jacobian: q is not finite");
  if (!X_FT.matrix().allFinite()) throw std::invalid_argument("tool_jacobian: X_FT is not finite");
  const auto X = joint_frames(arm, q);
  const Eigen::Vector3d p_WT = (X[kArmJoints] * X_FT).translation();
  ArmJacobian J;
  for (int i = 0; i < kArmJoints; ++i) {
    const Eigen::Vector3d a = X[i].linear() * arm.joints[i].axis;
    J.col(i).head<3>() = a.cross(p_WT - X[i].translation());
    J.col(i).tail<3>() = a;
  }
  return J;
}

ReachBound reach_bound(const ArmModel& arm) {
  ReachBound b;
  const auto parallel = [](const Eigen::Vector3d& v, const Eigen::Vector3d& axis) {
    return v.cross(axis).norm() <= kParallelTolerance * std::max(1.0, v.norm());
  };
  // Shoulder: J2's origin if J1's turning leaves it in place, else J1's origin.
  double reach = 0.0;
  b.p_W_shoulder = arm.joints[0].offset;
  if (parallel(arm.joints[1].offset, arm.joints[0].axis)) {
    b.p_W_shoulder += arm.joints[1].offset;
  } else {
    reach += arm.joints[1].offset.norm();
  }
  for (int i = 2; i < kArmJoints - 1; ++i) reach += arm.joints[i].offset.norm();
  // Wrist centre: J6's origin is fixed in F when J7's offset lies along J7's axis.
  const ArmJoint& j7 = arm.joints[kArmJoints - 1];
  if (parallel(j7.offset, j7.axis)) {
    b.p_F_wrist = -(j7.offset + arm.flange_offset);
  } else {
    b.p_F_wrist = Eigen::Vector3d::Zero();
    reach += j7.offset.norm() + arm.flange_offset.norm();
  }
  b.reach = reach;
  return b;
}

}  // namespace quadgrasp
