// lcmtypes_roundtrip_test: every quadgrasp message type, filled with non-default values,
// survives encode -> decode field by field (arrays and nested types included); truncated
// buffers and wrong fingerprints are refused; corrupted size fields never throw through
// qgbus::decode; memq:// publish/subscribe works in-process.
#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <qgbus.hpp>

#include "qg_fill.hpp"

using namespace quadgrasp;

namespace {

#define F(x) EXPECT_EQ(a.x, b.x) << #x
#define A(x)                                                        \
  for (size_t i_ = 0; i_ < sizeof(a.x) / sizeof(a.x[0]); ++i_) \
  EXPECT_EQ(a.x[i_], b.x[i_]) << #x "[" << i_ << "]"

void expect_eq(const status& a, const status& b) { F(utime); }

void expect_eq(const mesh_data& a, const mesh_data& b) {
  F(utime); F(num_vertices); F(num_coords); F(xyz); F(num_triangles); F(num_indices); F(indices);
}

void expect_eq(const object_load& a, const object_load& b) {
  F(utime); F(request_id); F(sender); F(target); F(object_id); F(name); F(uri);
  expect_eq(a.mesh, b.mesh);
  F(scale); F(units); F(up_axis); F(mass_kg); F(density_kg_m3); F(friction); F(replace);
}

void expect_eq(const object_status& a, const object_status& b) {
  F(utime); F(request_id); F(sender); F(responder); F(object_id); F(status); F(message);
  F(mesh_hash); F(num_vertices); F(num_triangles); F(closed); F(units); F(scale);
  A(bbox_min_m); A(bbox_max_m); F(volume_m3); A(com_m); F(mass_kg); F(num_clusters);
  F(clusters_ellipsoid); F(clusters_cylinder); F(clusters_hyperboloid); F(clusters_plane);
  F(clusters_other); F(num_constrictions); F(load_ms); F(num_warnings); F(warnings);
}

void expect_eq(const planner_settings& a, const planner_settings& b) {
  F(utime); F(num_error_levels); F(error_levels_m); F(pad_depth_m); F(friction_mu);
  F(grip_force_n); F(stress_method); F(candidates); F(stroke_m); F(pad_width_m); F(pad_length_m);
  F(pad_stiffness_pa_m); F(max_force_n); F(gripper_json); F(max_candidates); F(seed); F(surface_types);
  F(include_unreachable); F(include_colliding); F(include_excluded); F(no_support_plane);
  F(support_plane_height_m); A(placement_position_m); A(placement_quaternion);
}

void expect_eq(const plan_request& a, const plan_request& b) {
  F(utime); F(request_id); F(sender); F(target); F(object_id);
  expect_eq(a.settings, b.settings);
  F(no_cache);
}

void expect_eq(const grasp_candidate& a, const grasp_candidate& b) {
  F(utime); F(rank); F(candidate_id); F(surface_type); F(pattern_index); F(num_clusters);
  F(cluster_ids); F(error_level_m); A(position_m); A(quaternion); A(approach); A(closing);
  F(opening_m); F(contact_width_m); F(stress_model); F(contact_condition); F(num_contacts);
  F(contact_finger); F(contact_area_m2); F(contact_e_n_m); F(contact_max_torque_nm);
  F(contact_point_m); F(contact_normal); F(stability_index); F(mu_sum_e_n_m); F(score);
  F(clearance_m); F(collision_flags); F(reachable); A(ik_joints_rad); F(handfit_converged);
  F(handfit_residual); F(handfit_iterations); F(status); F(reason);
}

void expect_eq(const grasp_plan& a, const grasp_plan& b) {
  F(utime); F(request_id); F(sender); F(responder); F(object_id); F(status); F(message);
  F(mesh_hash); F(cached); F(total_ms); F(num_stages); F(stage_names); F(stage_ms);
  F(num_error_levels); F(error_levels_m); F(clusters_per_level); A(com_m); F(num_generated);
  F(num_valid); F(generated_ellipsoid); F(generated_cylinder); F(generated_hyperboloid);
  F(generated_constriction); F(valid_ellipsoid); F(valid_cylinder); F(valid_hyperboloid);
  F(valid_constriction); F(generated_planar); F(valid_planar); F(generated_profile); F(valid_profile); F(excluded_collision); F(excluded_unreachable); F(excluded_stroke);
  F(excluded_no_contact); F(excluded_unstable); F(excluded_handfit); F(excluded_other);
  F(num_candidates); F(gripper_name); F(gripper_hash);
  ASSERT_EQ(a.candidates.size(), b.candidates.size());
  for (size_t i = 0; i < a.candidates.size(); ++i) expect_eq(a.candidates[i], b.candidates[i]);
}

void expect_eq(const execute_request& a, const execute_request& b) {
  F(utime); F(request_id); F(sender); F(target); F(object_id); F(uri);
  expect_eq(a.mesh, b.mesh);
  F(scale); F(units); F(up_axis); F(mass_kg); F(density_kg_m3); F(friction); A(placement_position_m);
  A(placement_quaternion);
  expect_eq(a.settings, b.settings);
  expect_eq(a.candidate, b.candidate);
  F(lift_height_m); F(hold_time_s); F(grip_force_n); F(disturb_kind); F(disturb_rate);
  F(disturb_max); F(slip_limit_mm); F(slip_limit_deg); F(max_sim_time_s); F(seed);
  F(snapshot_flags); F(snapshot_width); F(snapshot_height); F(arm_state_rate_hz);
}

void expect_eq(const execute_status& a, const execute_status& b) {
  F(utime); F(request_id); F(sender); F(responder); F(object_id); F(candidate_id); F(phase);
  F(status); F(message); F(progress); F(sim_time_s); F(wall_time_s);
}

void expect_eq(const trial_result& a, const trial_result& b) {
  F(utime); F(request_id); F(sender); F(responder); F(object_id); F(candidate_id); F(status);
  F(message); F(held); F(dropped); F(slip_mm); F(slip_deg); F(max_torque_sustained_nm);
  F(contact_count); F(grip_force_n); F(phase_reached); F(sim_time_s); F(wall_time_s);
  F(failure_reason); F(failure_message); F(mass_model); F(gripper_name); F(gripper_hash);
}

void expect_eq(const arm_state& a, const arm_state& b) {
  F(utime); F(request_id); F(sender); F(responder); F(sim_time_s); F(phase);
  A(joint_position_rad); A(joint_velocity_rad_s); A(joint_torque_nm); A(finger_position_m);
  A(finger_force_n); A(gripper_position_m); A(gripper_quaternion); F(object_pose_valid);
  A(object_position_m); A(object_quaternion);
}

void expect_eq(const snapshot_request& a, const snapshot_request& b) {
  F(utime); F(request_id); F(sender); F(target); F(object_id); F(plan_request_id);
  F(candidate_id); F(view); F(width); F(height); F(format); F(show_clusters);
  F(error_level_m); F(show_contacts); F(caption);
}

void expect_eq(const snapshot& a, const snapshot& b) {
  F(utime); F(request_id); F(sender); F(responder); F(status); F(message); F(object_id);
  F(candidate_id); F(phase); F(view); F(sim_time_s); F(width); F(height); F(format);
  F(size); F(data); F(caption);
}

void expect_eq(const heartbeat& a, const heartbeat& b) {
  F(utime); F(role); F(instance_id); F(version); F(types_hash); F(hostname); F(pid);
  F(uptime_s); F(period_s); F(queue_length); F(busy); F(current_request_id);
  F(requests_done); F(requests_failed); F(objects_loaded);
}

#undef F
#undef A

template <class T>
std::vector<uint8_t> encode(const T& m) {
  std::vector<uint8_t> buf(m.getEncodedSize());
  const int n = m.encode(buf.data(), 0, static_cast<int>(buf.size()));
  EXPECT_EQ(n, static_cast<int>(buf.size()));
  return buf;
}

template <class T>
class LcmTypes : public ::testing::Test {};

using AllTypes =
    ::testing::Types<status, mesh_data, object_load, object_status, planner_settings,
                     plan_request, grasp_candidate, grasp_plan, execute_request, execute_status,
                     trial_result, arm_state, snapshot_request, snapshot, heartbeat>;

class TypeNames {
 public:
  template <class T>
  static std::string GetName(int) {
    return T::getTypeName();
  }
};
TYPED_TEST_SUITE(LcmTypes, AllTypes, TypeNames);

TYPED_TEST(LcmTypes, RoundTripFieldByField) {
  TypeParam in{};
  qgtest::Filler f(7);
  qgtest::fill(in, f);
  const auto buf = encode(in);

  TypeParam out{};
  ASSERT_EQ(out.decode(buf.data(), 0, static_cast<int>(buf.size())), static_cast<int>(buf.size()));
  expect_eq(in, out);
  // and the decoded message encodes to the same bytes
  EXPECT_EQ(encode(out), buf);
  // the exception-safe helper agrees
  TypeParam out2{};
  EXPECT_EQ(qgbus::decode(out2, buf.data(), static_cast<int>(buf.size())), static_cast<int>(buf.size()));
  expect_eq(in, out2);
}

TYPED_TEST(LcmTypes, DefaultMessageRoundTrips) {
  TypeParam in{};  // value-initialized: all zero / empty
  const auto buf = encode(in);
  TypeParam out{};
  ASSERT_EQ(out.decode(buf.data(), 0, static_cast<int>(buf.size())), static_cast<int>(buf.size()));
  expect_eq(in, out);
}

TYPED_TEST(LcmTypes, TruncatedBufferFails) {
  TypeParam in{};
  qgtest::Filler f(3);
  qgtest::fill(in, f);
  const auto buf = encode(in);
  // every proper prefix, from empty to one byte short
  for (size_t len = 0; len < buf.size(); ++len) {
    TypeParam out{};
    EXPECT_LT(out.decode(buf.data(), 0, static_cast<int>(len)), 0) << "prefix of " << len << " bytes";
    TypeParam out2{};
    EXPECT_LT(qgbus::decode(out2, buf.data(), static_cast<int>(len)), 0) << "prefix of " << len;
  }
}

TYPED_TEST(LcmTypes, WrongFingerprintFails) {
  TypeParam in{};
  qgtest::Filler f(5);
  qgtest::fill(in, f);
  auto buf = encode(in);
  for (int byte = 0; byte < 8; ++byte) {
    auto bad = buf;
    bad[byte] ^= 0x5a;
    TypeParam out{};
    EXPECT_LT(out.decode(bad.data(), 0, static_cast<int>(bad.size())), 0) << "fingerprint byte " << byte;
    EXPECT_LT(qgbus::decode(out, bad.data(), static_cast<int>(bad.size())), 0);
  }
}

TYPED_TEST(LcmTypes, TrailingBytesRefusedByHelper) {
  TypeParam in{};
  qgtest::Filler f(9);
  qgtest::fill(in, f);
  auto buf = encode(in);
  buf.push_back(0);
  TypeParam out{};
  EXPECT_LT(qgbus::decode(out, buf.data(), static_cast<int>(buf.size())), 0);
}

TEST(LcmTypesMismatch, OtherTypesBytesFail) {
  heartbeat hb{};
  qgtest::Filler f(1);
  qgtest::fill(hb, f);
  const auto buf = encode(hb);
  object_load ol{};
  EXPECT_LT(ol.decode(buf.data(), 0, static_cast<int>(buf.size())), 0);
  EXPECT_LT(qgbus::decode(ol, buf.data(), static_cast<int>(buf.size())), 0);
}

// The generated decode() throws std::length_error on a negative size field; the helper
// turns that into a failure instead of a dead process.
TEST(LcmTypesMalformed, CorruptSizeFieldsDoNotThrowThroughHelper) {
  mesh_data m{};
  qgtest::Filler f(2);
  qgtest::fill(m, f);
  auto buf = encode(m);
  // layout: fingerprint(8) utime(8) num_vertices(4) num_coords(4) ...
  const uint8_t minus_one[4] = {0xff, 0xff, 0xff, 0xff};
  auto bad = buf;
  std::memcpy(&bad[20], minus_one, 4);
  mesh_data out{};
  EXPECT_LT(qgbus::decode(out, bad.data(), static_cast<int>(bad.size())), 0);

  // a string length field of 0 (a valid LCM string has length >= 1 for the NUL)
  heartbeat hb{};
  qgtest::fill(hb, f);
  auto hbuf = encode(hb);
  // fingerprint(8) utime(8) role length(4)
  const uint8_t zero[4] = {0, 0, 0, 0};
  std::memcpy(&hbuf[16], zero, 4);
  heartbeat hout{};
  EXPECT_LT(qgbus::decode(hout, hbuf.data(), static_cast<int>(hbuf.size())), 0);
  // a huge string length
  std::memcpy(&hbuf[16], minus_one, 4);
  EXPECT_LT(qgbus::decode(hout, hbuf.data(), static_cast<int>(hbuf.size())), 0);
}

TEST(LcmTypesConstants, StatusCodesDistinctAndNamed) {
  const int codes[] = {status::OK, status::ERROR_BAD_REQUEST, status::ERROR_NOT_FOUND,
                       status::ERROR_MESH, status::ERROR_TOO_LARGE, status::ERROR_DUPLICATE,
                       status::ERROR_INTERNAL, status::ERROR_BUSY, status::ERROR_TIMEOUT,
                       status::ERROR_FORBIDDEN, status::ERROR_UNSUPPORTED, status::ERROR_CANCELLED};
  for (size_t i = 0; i < sizeof(codes) / sizeof(codes[0]); ++i) {
    EXPECT_EQ(codes[i], static_cast<int>(i));
    EXPECT_STRNE(qgbus::status_name(codes[i]), "UNKNOWN");
  }
  EXPECT_STREQ(qgbus::status_name(status::ERROR_MESH), "ERROR_MESH");
  EXPECT_STREQ(qgbus::status_name(99), "UNKNOWN");
  EXPECT_EQ(status::MAX_MESSAGE_BYTES, 8 * 1024 * 1024);
}

TEST(LcmTypesHelpers, ChannelNames) {
  EXPECT_EQ(qgbus::channel(qgbus::OBJECT_LOAD, "RIG2_", "_A"), "RIG2_QG_OBJECT_LOAD_A");
  EXPECT_TRUE(qgbus::is_upper_snake(qgbus::channel(qgbus::HEARTBEAT, "X_", "_Y")));
  EXPECT_FALSE(qgbus::is_upper_snake("qg_heartbeat"));
  EXPECT_NE(qgbus::types_hash(), 0);
}

// memq:// is an in-process bus: publish and receive without any network.
TEST(LcmTypesMemq, PublishSubscribeInProcess) {
  lcm::LCM lc("memq://");
  ASSERT_TRUE(lc.good());
  struct Sink {
    std::vector<grasp_plan> got;
    void on(const lcm::ReceiveBuffer*, const std::string&, const grasp_plan* m) { got.push_back(*m); }
  } sink;
  lc.subscribe("QG_GRASP_PLAN", &Sink::on, &sink);
  grasp_plan in{};
  qgtest::Filler f(11);
  qgtest::fill(in, f);
  ASSERT_EQ(lc.publish("QG_GRASP_PLAN", &in), 0);
  for (int i = 0; i < 20 && sink.got.empty(); ++i) lc.handleTimeout(50);
  ASSERT_EQ(sink.got.size(), 1u);
  expect_eq(in, sink.got[0]);
}

}  // namespace
