// The physics config file: the built-in defaults equal sim/config/physics.json; the loader is
// strict (missing, unknown, mistyped and out-of-range keys are refused with the key's path).
#include "physics_config.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>

namespace quadgrasp::sim {
namespace {

const std::string kFile = std::string(QG_SOURCE_DIR) + "/sim/config/physics.json";

std::string slurp(const std::string& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string with(const std::string& text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  std::string out = text;
  out.replace(at, from.size(), to);
  return out;
}

std::string error_of(const std::string& text) {
  const std::string path = ::testing::TempDir() + "physics_config_test.json";
  std::ofstream(path) << text;
  try {
    load_physics_config(path);
  } catch (const PhysicsConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(PhysicsConfig, FileEqualsTheBuiltInDefaults) {
  const PhysicsConfig f = load_physics_config(kFile);
  const PhysicsConfig d = default_physics_config();
  EXPECT_EQ(f.time_step_s, d.time_step_s);
  EXPECT_EQ(f.gravity_m_s2, d.gravity_m_s2);
  EXPECT_EQ(f.solver.type, d.solver.type);
  EXPECT_EQ(f.solver.iterations, d.solver.iterations);
  EXPECT_EQ(f.solver.sor_w, d.solver.sor_w);
  EXPECT_EQ(f.solver.erp, d.solver.erp);
  EXPECT_EQ(f.solver.cfm, d.solver.cfm);
  EXPECT_EQ(f.contact.max_correcting_vel_m_s, d.contact.max_correcting_vel_m_s);
  EXPECT_EQ(f.contact.surface_layer_m, d.contact.surface_layer_m);
  EXPECT_EQ(f.contact.max_per_pair, d.contact.max_per_pair);
  EXPECT_EQ(f.contact.table_max_contacts, d.contact.table_max_contacts);
  EXPECT_EQ(f.contact.rigid_stiffness_n_per_m, d.contact.rigid_stiffness_n_per_m);
  EXPECT_EQ(f.contact.rigid_damping_n_s_per_m, d.contact.rigid_damping_n_s_per_m);
  EXPECT_EQ(f.contact.table_mu, d.contact.table_mu);
  EXPECT_EQ(f.contact.rigid_mu, d.contact.rigid_mu);
  EXPECT_EQ(f.pad.grid, d.pad.grid);
  EXPECT_EQ(f.pad.subsamples, d.pad.subsamples);
  EXPECT_EQ(f.pad.damping_time_s, d.pad.damping_time_s);
  EXPECT_EQ(f.pad.spinning_friction_m, d.pad.spinning_friction_m);
  EXPECT_EQ(f.pad.friction_directions, d.pad.friction_directions);
  EXPECT_EQ(f.pad.aligned_cross_fraction, d.pad.aligned_cross_fraction);
  EXPECT_EQ(f.arm.link_mass_kg, d.arm.link_mass_kg);
  EXPECT_EQ(f.arm.link_radius_m, d.arm.link_radius_m);
  EXPECT_EQ(f.arm.max_torque_nm, d.arm.max_torque_nm);
  EXPECT_EQ(f.arm.position_gain_1_s, d.arm.position_gain_1_s);
  EXPECT_EQ(f.arm.max_joint_speed_rad_s, d.arm.max_joint_speed_rad_s);
  EXPECT_EQ(f.arm.drive, d.arm.drive);
  EXPECT_EQ(f.gripper.palm_mass_kg, d.gripper.palm_mass_kg);
  EXPECT_EQ(f.gripper.finger_mass_kg, d.gripper.finger_mass_kg);
  EXPECT_EQ(f.gripper.position_gain_1_s, d.gripper.position_gain_1_s);
  EXPECT_EQ(f.gripper.max_finger_speed_m_s, d.gripper.max_finger_speed_m_s);
  EXPECT_EQ(f.table.size_m, d.table.size_m);
  EXPECT_EQ(f.table.center_xy_m, d.table.center_xy_m);
  EXPECT_EQ(f.motion.cartesian_speed_m_s, d.motion.cartesian_speed_m_s);
  EXPECT_EQ(f.motion.waypoint_spacing_m, d.motion.waypoint_spacing_m);
  EXPECT_EQ(f.motion.ready_height_m, d.motion.ready_height_m);
  EXPECT_EQ(f.motion.settle_s, d.motion.settle_s);
  EXPECT_EQ(f.motion.close_timeout_s, d.motion.close_timeout_s);
  EXPECT_EQ(f.motion.max_joint_step_rad, d.motion.max_joint_step_rad);
}

TEST(PhysicsConfig, StrictLoaderNamesTheKey) {
  const std::string text = slurp(kFile);
  ASSERT_FALSE(text.empty());
  EXPECT_EQ(error_of(text), "");
  EXPECT_TRUE(std::regex_search(error_of(with(text, "\"sor_w\"", "\"sorw\"")),
                                std::regex("solver\\.sorw is not a known key")));
  EXPECT_TRUE(std::regex_search(error_of(with(text, "\"time_step_s\": 0.004", "\"time_step_s\": -1")),
                                std::regex("time_step_s must be finite and > 0, got -1")));
  EXPECT_TRUE(std::regex_search(error_of(with(text, "\"grid\": [2, 2]", "\"grid\": [2]")),
                                std::regex("pad\\.grid must be an array of 2 integers")));
  EXPECT_TRUE(std::regex_search(error_of(with(text, "\"drive\": \"kinematic\"", "\"drive\": \"magic\"")),
                                std::regex("arm\\.drive must be \"dynamic\" or \"kinematic\", got \"magic\"")));
  EXPECT_TRUE(std::regex_search(error_of(with(text, "\"iterations\": 60", "\"iterations\": 6.5")),
                                std::regex("solver\\.iterations must be an integer")));
  EXPECT_TRUE(std::regex_search(error_of(with(text, "\"table_mu\": 0.5,", "")),
                                std::regex("contact\\.table_mu is missing")));
  EXPECT_TRUE(std::regex_search(error_of(with(text, "\"quadgrasp-sim-physics-1\"", "\"v2\"")),
                                std::regex("format must be \"quadgrasp-sim-physics-1\"")));
  EXPECT_TRUE(std::regex_search(error_of("{ not json"), std::regex("not valid JSON")));
  try {
    load_physics_config("/nonexistent/physics.json");
    ADD_FAILURE();
  } catch (const PhysicsConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot open"), std::string::npos);
  }
}

}  // namespace
}  // namespace quadgrasp::sim
