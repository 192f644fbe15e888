#include "physics_config.hpp"

#include "common/strict_json.hpp"

#include <cmath>
#include <sstream>

namespace quadgrasp::sim {
namespace {

using json = nlohmann::json;

std::string num(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

using Reader = strict_json::Reader<PhysicsConfigError>;

std::array<double, 7> arr7(const Reader& r, const json& obj, const std::string& prefix, const std::string& key) {
  const Eigen::Matrix<double, 7, 1> v = r.vec<7>(obj, prefix, key);
  std::array<double, 7> a{};
  for (int i = 0; i < 7; ++i) a[i] = v[i];
  return a;
}

void positive(const std::string& src, const std::string& key, double v) {
  if (!(std::isfinite(v) && v > 0))
    throw PhysicsConfigError(src + ": " + key + " must be finite and > 0, got " + num(v));
}
void nonnegative(const std::string& src, const std::string& key, double v) {
  if (!(std::isfinite(v) && v >= 0))
    throw PhysicsConfigError(src + ": " + key + " must be finite and >= 0, got " + num(v));
}

}  // namespace

void PhysicsConfig::validate(const std::string& src) const {
  positive(src, "time_step_s", time_step_s);
  if (time_step_s > 0.01)
    throw PhysicsConfigError(src + ": time_step_s must be <= 0.01, got " + num(time_step_s));
  nonnegative(src, "gravity_m_s2", gravity_m_s2);
  if (solver.type != "quickstep" && solver.type != "step")
    throw PhysicsConfigError(src + ": solver.type must be \"quickstep\" or \"step\", got \"" + solver.type + "\"");
  if (solver.iterations < 1 || solver.iterations > 10000)
    throw PhysicsConfigError(src + ": solver.iterations must be in 1..10000, got " +
                             std::to_string(solver.iterations));
  if (!(solver.sor_w > 0 && solver.sor_w < 2))
    throw PhysicsConfigError(src + ": solver.sor_w must be in (0, 2), got " + num(solver.sor_w));
  if (!(solver.erp > 0 && solver.erp <= 1))
    throw PhysicsConfigError(src + ": solver.erp must be in (0, 1], got " + num(solver.erp));
  nonnegative(src, "solver.cfm", solver.cfm);
  positive(src, "contact.max_correcting_vel_m_s", contact.max_correcting_vel_m_s);
  nonnegative(src, "contact.surface_layer_m", contact.surface_layer_m);
  if (contact.max_per_pair < 1 || contact.max_per_pair > 256)
    throw PhysicsConfigError(src + ": contact.max_per_pair must be in 1..256, got " +
                             std::to_string(contact.max_per_pair));
  if (contact.table_max_contacts < 1 || contact.table_max_contacts > 256)
    throw PhysicsConfigError(src + ": contact.table_max_contacts must be in 1..256, got " +
                             std::to_string(contact.table_max_contacts));
  positive(src, "contact.rigid_stiffness_n_per_m", contact.rigid_stiffness_n_per_m);
  nonnegative(src, "contact.rigid_damping_n_s_per_m", contact.rigid_damping_n_s_per_m);
  nonnegative(src, "contact.table_mu", contact.table_mu);
  nonnegative(src, "contact.rigid_mu", contact.rigid_mu);
  if (contact.collision_max_triangles < 100)
    throw PhysicsConfigError(src + ": contact.collision_max_triangles must be >= 100, got " +
                             std::to_string(contact.collision_max_triangles));
  nonnegative(src, "contact.collision_max_error_m", contact.collision_max_error_m);
  if (contact.collision_max_error_m > 0.01)
    throw PhysicsConfigError(src + ": contact.collision_max_error_m must be <= 0.01 m, got " +
                             std::to_string(contact.collision_max_error_m));
  for (int i = 0; i < 2; ++i)
    if (pad.grid[i] < 1 || pad.grid[i] > 64)
      throw PhysicsConfigError(src + ": pad.grid[" + std::to_string(i) + "] must be in 1..64, got " +
                               std::to_string(pad.grid[i]));
  if (pad.subsamples < 1 || pad.subsamples > 16)
    throw PhysicsConfigError(src + ": pad.subsamples must be in 1..16, got " + std::to_string(pad.subsamples));
  nonnegative(src, "pad.damping_time_s", pad.damping_time_s);
  nonnegative(src, "pad.spinning_friction_m", pad.spinning_friction_m);
  if (!(pad.aligned_cross_fraction > 0 && pad.aligned_cross_fraction <= 1))
    throw PhysicsConfigError(src + ": pad.aligned_cross_fraction must be in (0, 1], got " + num(pad.aligned_cross_fraction));
  if (pad.friction_directions != "aligned" && pad.friction_directions != "tangential" &&
      pad.friction_directions != "pyramid")
    throw PhysicsConfigError(src + ": pad.friction_directions must be \"aligned\", \"tangential\" or \"pyramid\", got \"" +
                             pad.friction_directions + "\"");
  for (int i = 0; i < 7; ++i) {
    positive(src, "arm.link_mass_kg[" + std::to_string(i) + "]", arm.link_mass_kg[i]);
    positive(src, "arm.link_radius_m[" + std::to_string(i) + "]", arm.link_radius_m[i]);
    positive(src, "arm.max_torque_nm[" + std::to_string(i) + "]", arm.max_torque_nm[i]);
  }
  if (arm.drive != "dynamic" && arm.drive != "kinematic")
    throw PhysicsConfigError(src + ": arm.drive must be \"dynamic\" or \"kinematic\", got \"" + arm.drive + "\"");
  positive(src, "arm.position_gain_1_s", arm.position_gain_1_s);
  positive(src, "arm.max_joint_speed_rad_s", arm.max_joint_speed_rad_s);
  positive(src, "gripper.palm_mass_kg", gripper.palm_mass_kg);
  positive(src, "gripper.finger_mass_kg", gripper.finger_mass_kg);
  positive(src, "gripper.position_gain_1_s", gripper.position_gain_1_s);
  positive(src, "gripper.max_finger_speed_m_s", gripper.max_finger_speed_m_s);
  for (int i = 0; i < 3; ++i) positive(src, "table.size_m[" + std::to_string(i) + "]", table.size_m[i]);
  for (int i = 0; i < 2; ++i)
    if (!std::isfinite(table.center_xy_m[i]))
      throw PhysicsConfigError(src + ": table.center_xy_m must be finite, got " + num(table.center_xy_m[i]));
  positive(src, "motion.cartesian_speed_m_s", motion.cartesian_speed_m_s);
  positive(src, "motion.waypoint_spacing_m", motion.waypoint_spacing_m);
  nonnegative(src, "motion.ready_height_m", motion.ready_height_m);
  nonnegative(src, "motion.settle_s", motion.settle_s);
  positive(src, "motion.close_timeout_s", motion.close_timeout_s);
  positive(src, "motion.max_joint_step_rad", motion.max_joint_step_rad);
}

PhysicsConfig load_physics_config(const std::string& path) {
  const Reader r(path, {"note", "sources"});
  const nlohmann::json root = r.parse_file("physics config file", {"format", "time_step_s", "gravity_m_s2", "solver",
                                                                  "contact", "pad", "arm", "gripper", "table",
                                                                  "motion"});
  const std::string format = r.text(root, "", "format");
  if (format != "quadgrasp-sim-physics-1")
    r.fail("format", "must be \"quadgrasp-sim-physics-1\", got \"" + format + "\"");
  PhysicsConfig c;
  c.time_step_s = r.number(root, "", "time_step_s");
  c.gravity_m_s2 = r.number(root, "", "gravity_m_s2");
  const json& s = r.section(root, "solver", {"type", "iterations", "sor_w", "erp", "cfm"});
  c.solver.type = r.text(s, "solver.", "type");
  c.solver.iterations = r.integer(s, "solver.", "iterations");
  c.solver.sor_w = r.number(s, "solver.", "sor_w");
  c.solver.erp = r.number(s, "solver.", "erp");
  c.solver.cfm = r.number(s, "solver.", "cfm");
  const json& ct = r.section(root, "contact",
                             {"max_correcting_vel_m_s", "surface_layer_m", "max_per_pair", "table_max_contacts",
                              "rigid_stiffness_n_per_m", "rigid_damping_n_s_per_m", "table_mu",
                              "rigid_mu", "collision_max_triangles", "collision_max_error_m"});
  c.contact.max_correcting_vel_m_s = r.number(ct, "contact.", "max_correcting_vel_m_s");
  c.contact.surface_layer_m = r.number(ct, "contact.", "surface_layer_m");
  c.contact.max_per_pair = r.integer(ct, "contact.", "max_per_pair");
  c.contact.table_max_contacts = r.integer(ct, "contact.", "table_max_contacts");
  c.contact.rigid_stiffness_n_per_m = r.number(ct, "contact.", "rigid_stiffness_n_per_m");
  c.contact.rigid_damping_n_s_per_m = r.number(ct, "contact.", "rigid_damping_n_s_per_m");
  c.contact.table_mu = r.number(ct, "contact.", "table_mu");
  c.contact.rigid_mu = r.number(ct, "contact.", "rigid_mu");
  c.contact.collision_max_triangles = r.integer(ct, "contact.", "collision_max_triangles");
  c.contact.collision_max_error_m = r.number(ct, "contact.", "collision_max_error_m");
  const json& p = r.section(root, "pad", {"grid", "subsamples", "damping_time_s", "spinning_friction_m",
                                          "friction_directions", "aligned_cross_fraction"});
  {
    if (!p.contains("grid")) r.fail("pad.grid", "is missing (expected 2 integers)");
    const json& g = p.at("grid");
    if (!g.is_array() || g.size() != 2 || !g[0].is_number_integer() || !g[1].is_number_integer())
      r.fail("pad.grid", "must be an array of 2 integers, got " + g.dump());
    c.pad.grid = {g[0].get<int>(), g[1].get<int>()};
  }
  c.pad.subsamples = r.integer(p, "pad.", "subsamples");
  c.pad.damping_time_s = r.number(p, "pad.", "damping_time_s");
  c.pad.spinning_friction_m = r.number(p, "pad.", "spinning_friction_m");
  c.pad.friction_directions = r.text(p, "pad.", "friction_directions");
  c.pad.aligned_cross_fraction = r.number(p, "pad.", "aligned_cross_fraction");
  const json& a = r.section(root, "arm", {"link_mass_kg", "link_radius_m", "max_torque_nm",
                                          "position_gain_1_s", "max_joint_speed_rad_s", "drive"});
  c.arm.link_mass_kg = arr7(r, a, "arm.", "link_mass_kg");
  c.arm.link_radius_m = arr7(r, a, "arm.", "link_radius_m");
  c.arm.max_torque_nm = arr7(r, a, "arm.", "max_torque_nm");
  c.arm.position_gain_1_s = r.number(a, "arm.", "position_gain_1_s");
  c.arm.max_joint_speed_rad_s = r.number(a, "arm.", "max_joint_speed_rad_s");
  c.arm.drive = r.text(a, "arm.", "drive");
  const json& g = r.section(root, "gripper", {"palm_mass_kg", "finger_mass_kg", "position_gain_1_s",
                                              "max_finger_speed_m_s"});
  c.gripper.palm_mass_kg = r.number(g, "gripper.", "palm_mass_kg");
  c.gripper.finger_mass_kg = r.number(g, "gripper.", "finger_mass_kg");
  c.gripper.position_gain_1_s = r.number(g, "gripper.", "position_gain_1_s");
  c.gripper.max_finger_speed_m_s = r.number(g, "gripper.", "max_finger_speed_m_s");
  const json& t = r.section(root, "table", {"size_m", "center_xy_m"});
  c.table.size_m = r.vec<3>(t, "table.", "size_m");
  c.table.center_xy_m = r.vec<2>(t, "table.", "center_xy_m");
  const json& m = r.section(root, "motion", {"cartesian_speed_m_s", "waypoint_spacing_m",
                                             "ready_height_m", "settle_s", "close_timeout_s",
                                             "max_joint_step_rad"});
  c.motion.cartesian_speed_m_s = r.number(m, "motion.", "cartesian_speed_m_s");
  c.motion.waypoint_spacing_m = r.number(m, "motion.", "waypoint_spacing_m");
  c.motion.ready_height_m = r.number(m, "motion.", "ready_height_m");
  c.motion.settle_s = r.number(m, "motion.", "settle_s");
  c.motion.close_timeout_s = r.number(m, "motion.", "close_timeout_s");
  c.motion.max_joint_step_rad = r.number(m, "motion.", "max_joint_step_rad");
  c.validate(path);
  return c;
}

PhysicsConfig default_physics_config() { return PhysicsConfig{}; }

}  // namespace quadgrasp::sim
