// qg_fill.hpp: fill every quadgrasp message with distinct non-default values (test helper,
// shared by lcmtypes_roundtrip_test and qg_bus_probe). Every scalar, every array element and
// every nested field gets a value different from its zero default; sizes are small and
// consistent with the size fields.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <qgbus.hpp>

namespace qgtest {

class Filler {
 public:
  explicit Filler(int seed = 1) : k_(seed * 1000 + 1) {}
  double d() { return 0.25 + 0.5 * k_++; }
  int64_t i64() { return (int64_t{1} << 40) + k_++; }
  int32_t i32() { return 70000 + k_++; }
  int8_t i8() { return static_cast<int8_t>(1 + (k_++ % 100)); }
  int8_t flag() { return 1; }
  // includes a non-ASCII character to exercise UTF-8
  std::string s(const char* tag) { return std::string(tag) + "-" + std::to_string(k_++) + "-\xc3\xa9"; }
  template <size_t N>
  void arr(double (&a)[N]) { for (auto& x : a) x = d(); }
  std::vector<double> vd(int n) { std::vector<double> v(n); for (auto& x : v) x = d(); return v; }
  std::vector<int32_t> vi(int n) { std::vector<int32_t> v(n); for (auto& x : v) x = i32(); return v; }
  std::vector<int8_t> vi8(int n) { std::vector<int8_t> v(n); for (auto& x : v) x = i8(); return v; }
  std::vector<std::vector<double>> vd2(int n, int m) {
    std::vector<std::vector<double>> v(n);
    for (auto& r : v) r = vd(m);
    return v;
  }
  std::vector<std::string> vs(int n, const char* tag) {
    std::vector<std::string> v(n);
    for (auto& x : v) x = s(tag);
    return v;
  }
  std::vector<uint8_t> bytes(int n) {
    std::vector<uint8_t> v(n);
    for (int i = 0; i < n; ++i) v[i] = static_cast<uint8_t>((k_ + i) % 255 + 1);
    k_ += n;
    return v;
  }

 private:
  int64_t k_;
};

inline void fill(quadgrasp::mesh_data& m, Filler& f) {
  m.utime = f.i64();
  m.num_vertices = 4;
  m.num_coords = 12;
  m.xyz = f.vd(12);
  m.num_triangles = 2;
  m.num_indices = 6;
  m.indices = {1, 2, 3, 3, 2, 1};  // non-zero: every element differs from the default
}

inline void fill(quadgrasp::status& m, Filler& f) { m.utime = f.i64(); }

inline void fill(quadgrasp::object_load& m, Filler& f) {
  m.utime = f.i64();
  m.request_id = f.s("req");
  m.sender = f.s("sender");
  m.target = f.s("target");
  m.object_id = f.s("obj");
  m.name = f.s("name");
  m.uri = f.s("uri");
  fill(m.mesh, f);
  m.scale = f.d();
  m.units = quadgrasp::object_load::UNITS_MM;
  m.up_axis = quadgrasp::object_load::UP_Y;
  m.mass_kg = f.d();
  m.density_kg_m3 = f.d();
  m.friction = f.d();
  m.replace = f.flag();
}

inline void fill(quadgrasp::object_status& m, Filler& f) {
  m.utime = f.i64();
  m.request_id = f.s("req");
  m.sender = f.s("sender");
  m.responder = f.s("responder");
  m.object_id = f.s("obj");
  m.status = quadgrasp::status::ERROR_MESH;
  m.message = f.s("message");
  m.mesh_hash = f.s("hash");
  m.num_vertices = f.i32();
  m.num_triangles = f.i32();
  m.closed = f.flag();
  m.units = quadgrasp::object_load::UNITS_CM;
  m.scale = f.d();
  f.arr(m.bbox_min_m);
  f.arr(m.bbox_max_m);
  m.volume_m3 = f.d();
  f.arr(m.com_m);
  m.mass_kg = f.d();
  m.num_clusters = f.i32();
  m.clusters_ellipsoid = f.i32();
  m.clusters_cylinder = f.i32();
  m.clusters_hyperboloid = f.i32();
  m.clusters_plane = f.i32();
  m.clusters_other = f.i32();
  m.num_constrictions = f.i32();
  m.load_ms = f.d();
  m.num_warnings = 3;
  m.warnings = f.vs(3, "warning");
}

inline void fill(quadgrasp::planner_settings& m, Filler& f) {
  m.utime = f.i64();
  m.num_error_levels = 3;
  m.error_levels_m = f.vd(3);
  m.pad_depth_m = f.d();
  m.friction_mu = f.d();
  m.grip_force_n = f.d();
  m.stress_method = quadgrasp::planner_settings::METHOD_NUMERIC_MESH;
  m.candidates = quadgrasp::planner_settings::CANDIDATES_PAPER;
  m.gripper_json = f.s("gripper");
  m.stroke_m = f.d();
  m.pad_width_m = f.d();
  m.pad_length_m = f.d();
  m.pad_stiffness_pa_m = f.d();
  m.max_force_n = f.d();
  m.max_candidates = f.i32();
  m.seed = f.i64();
  m.surface_types = (1 << quadgrasp::grasp_candidate::HYPERBOLOID) |
                    (1 << quadgrasp::grasp_candidate::CONSTRICTION);
  m.include_unreachable = f.flag();
  m.include_colliding = f.flag();
  m.include_excluded = f.flag();
  m.no_support_plane = f.flag();
  m.support_plane_height_m = f.d();
  f.arr(m.placement_position_m);
  f.arr(m.placement_quaternion);
}

inline void fill(quadgrasp::plan_request& m, Filler& f) {
  m.utime = f.i64();
  m.request_id = f.s("req");
  m.sender = f.s("sender");
  m.target = f.s("target");
  m.object_id = f.s("obj");
  fill(m.settings, f);
  m.no_cache = f.flag();
}

inline void fill(quadgrasp::grasp_candidate& m, Filler& f) {
  m.utime = f.i64();
  m.rank = f.i32();
  m.candidate_id = f.i32();
  m.surface_type = quadgrasp::grasp_candidate::CONSTRICTION;
  m.pattern_index = f.i8();
  m.num_clusters = 2;
  m.cluster_ids = f.vi(2);
  m.error_level_m = f.d();
  f.arr(m.position_m);
  f.arr(m.quaternion);
  f.arr(m.approach);
  f.arr(m.closing);
  m.opening_m = f.d();
  m.contact_width_m = f.d();
  m.stress_model = quadgrasp::grasp_candidate::HYPERBOLIC_PARABOLOID;
  m.contact_condition = quadgrasp::grasp_candidate::CC2;
  m.num_contacts = 4;
  m.contact_finger = {1, 1, 2, 2};  // non-zero test values (real ones are 0/1)
  m.contact_area_m2 = f.vd(4);
  m.contact_e_n_m = f.vd(4);
  m.contact_max_torque_nm = f.vd(4);
  m.contact_point_m = f.vd2(4, 3);
  m.contact_normal = f.vd2(4, 3);
  m.stability_index = f.d();
  m.mu_sum_e_n_m = f.d();
  m.score = f.d();
  m.clearance_m = -f.d();
  m.collision_flags = quadgrasp::grasp_candidate::COLLISION_OBJECT |
                      quadgrasp::grasp_candidate::COLLISION_APPROACH;
  m.reachable = f.flag();
  f.arr(m.ik_joints_rad);
  m.handfit_converged = f.flag();
  m.handfit_residual = f.d();
  m.handfit_iterations = f.i32();
  m.status = quadgrasp::grasp_candidate::EXCLUDED_UNSTABLE;
  m.reason = f.s("reason");
}

inline void fill(quadgrasp::grasp_plan& m, Filler& f) {
  m.utime = f.i64();
  m.request_id = f.s("req");
  m.sender = f.s("sender");
  m.responder = f.s("responder");
  m.object_id = f.s("obj");
  m.status = quadgrasp::status::ERROR_TIMEOUT;
  m.message = f.s("message");
  m.mesh_hash = f.s("hash");
  m.cached = f.flag();
  m.total_ms = f.d();
  m.num_stages = 3;
  m.stage_names = f.vs(3, "stage");
  m.stage_ms = f.vd(3);
  m.num_error_levels = 2;
  m.error_levels_m = f.vd(2);
  m.clusters_per_level = f.vi(2);
  f.arr(m.com_m);
  m.num_generated = f.i32();
  m.num_valid = f.i32();
  m.generated_ellipsoid = f.i32();
  m.generated_cylinder = f.i32();
  m.generated_hyperboloid = f.i32();
  m.generated_constriction = f.i32();
  m.valid_ellipsoid = f.i32();
  m.valid_cylinder = f.i32();
  m.valid_hyperboloid = f.i32();
  m.valid_constriction = f.i32();
  m.generated_planar = f.i32();
  m.valid_planar = f.i32();
  m.generated_profile = f.i32();
  m.valid_profile = f.i32();
  m.excluded_collision = f.i32();
  m.excluded_unreachable = f.i32();
  m.excluded_stroke = f.i32();
  m.excluded_no_contact = f.i32();
  m.excluded_unstable = f.i32();
  m.excluded_handfit = f.i32();
  m.excluded_other = f.i32();
  m.num_candidates = 2;
  m.candidates.resize(2);
  for (auto& c : m.candidates) fill(c, f);
  m.gripper_name = f.s("gripper");
  m.gripper_hash = f.s("ghash");
}

inline void fill(quadgrasp::execute_request& m, Filler& f) {
  m.utime = f.i64();
  m.request_id = f.s("req");
  m.sender = f.s("sender");
  m.target = f.s("target");
  m.object_id = f.s("obj");
  m.uri = f.s("uri");
  fill(m.mesh, f);
  m.scale = f.d();
  m.units = quadgrasp::object_load::UNITS_INCH;
  m.up_axis = quadgrasp::object_load::UP_X;
  m.mass_kg = f.d();
  m.density_kg_m3 = f.d();
  m.friction = f.d();
  f.arr(m.placement_position_m);
  f.arr(m.placement_quaternion);
  fill(m.settings, f);
  fill(m.candidate, f);
  m.lift_height_m = f.d();
  m.hold_time_s = f.d();
  m.grip_force_n = f.d();
  m.disturb_kind = quadgrasp::execute_request::DISTURB_TILT;
  m.disturb_rate = f.d();
  m.disturb_max = f.d();
  m.slip_limit_mm = f.d();
  m.slip_limit_deg = f.d();
  m.max_sim_time_s = f.d();
  m.seed = f.i64();
  m.snapshot_flags = (1 << quadgrasp::execute_status::CLOSE) | (1 << quadgrasp::execute_status::DONE);
  m.snapshot_width = f.i32();
  m.snapshot_height = f.i32();
  m.arm_state_rate_hz = f.d();
}

inline void fill(quadgrasp::execute_status& m, Filler& f) {
  m.utime = f.i64();
  m.request_id = f.s("req");
  m.sender = f.s("sender");
  m.responder = f.s("responder");
  m.object_id = f.s("obj");
  m.candidate_id = f.i32();
  m.phase = quadgrasp::execute_status::DISTURB;
  m.status = quadgrasp::status::ERROR_BUSY;
  m.message = f.s("message");
  m.progress = 0.75;
  m.sim_time_s = f.d();
  m.wall_time_s = f.d();
}

inline void fill(quadgrasp::trial_result& m, Filler& f) {
  m.utime = f.i64();
  m.request_id = f.s("req");
  m.sender = f.s("sender");
  m.responder = f.s("responder");
  m.object_id = f.s("obj");
  m.candidate_id = f.i32();
  m.status = quadgrasp::status::ERROR_CANCELLED;
  m.message = f.s("message");
  m.held = f.flag();
  m.dropped = f.flag();
  m.slip_mm = f.d();
  m.slip_deg = f.d();
  m.max_torque_sustained_nm = f.d();
  m.contact_count = f.i32();
  m.grip_force_n = f.d();
  m.phase_reached = quadgrasp::execute_status::HOLD;
  m.sim_time_s = f.d();
  m.wall_time_s = f.d();
  m.failure_reason = quadgrasp::trial_result::REASON_DROPPED_HOLD;
  m.failure_message = f.s("failure");
  m.mass_model = f.s("mass");
  m.gripper_name = f.s("gripper");
  m.gripper_hash = f.s("ghash");
}

inline void fill(quadgrasp::arm_state& m, Filler& f) {
  m.utime = f.i64();
  m.request_id = f.s("req");
  m.sender = f.s("sender");
  m.responder = f.s("responder");
  m.sim_time_s = f.d();
  m.phase = quadgrasp::execute_status::LIFT;
  f.arr(m.joint_position_rad);
  f.arr(m.joint_velocity_rad_s);
  f.arr(m.joint_torque_nm);
  f.arr(m.finger_position_m);
  f.arr(m.finger_force_n);
  f.arr(m.gripper_position_m);
  f.arr(m.gripper_quaternion);
  m.object_pose_valid = f.flag();
  f.arr(m.object_position_m);
  f.arr(m.object_quaternion);
}

inline void fill(quadgrasp::snapshot_request& m, Filler& f) {
  m.utime = f.i64();
  m.request_id = f.s("req");
  m.sender = f.s("sender");
  m.target = f.s("target");
  m.object_id = f.s("obj");
  m.plan_request_id = f.s("plan");
  m.candidate_id = f.i32();
  m.view = f.s("view");
  m.width = f.i32();
  m.height = f.i32();
  m.format = "png";
  m.show_clusters = f.flag();
  m.error_level_m = f.d();
  m.show_contacts = f.flag();
  m.caption = f.s("caption");
}

inline void fill(quadgrasp::snapshot& m, Filler& f) {
  m.utime = f.i64();
  m.request_id = f.s("req");
  m.sender = f.s("sender");
  m.responder = f.s("responder");
  m.status = quadgrasp::status::ERROR_UNSUPPORTED;
  m.message = f.s("message");
  m.object_id = f.s("obj");
  m.candidate_id = f.i32();
  m.phase = f.s("phase");
  m.view = f.s("view");
  m.sim_time_s = f.d();
  m.width = f.i32();
  m.height = f.i32();
  m.format = "png";
  m.size = 300;
  m.data = f.bytes(300);
  m.caption = f.s("caption");
}

inline void fill(quadgrasp::heartbeat& m, Filler& f) {
  m.utime = f.i64();
  m.role = "planner";
  m.instance_id = f.s("instance");
  m.version = f.s("version");
  m.types_hash = qgbus::types_hash();
  m.hostname = f.s("host");
  m.pid = f.i32();
  m.uptime_s = f.d();
  m.period_s = f.d();
  m.queue_length = f.i32();
  m.busy = f.flag();
  m.current_request_id = f.s("current");
  m.requests_done = f.i64();
  m.requests_failed = f.i64();
  m.objects_loaded = f.i32();
}

}  // namespace qgtest
