// SimExecutor (sim/src/executor.hpp): execute_request in, statuses / arm states / snapshots
// streamed, one trial_result out; every bad field answered with an error result naming it.
// No bus here (a recording sink); tests/python/test_sim_bus.py runs the daemon on a private bus.
#include "executor.hpp"
#include "render/render.hpp"
#include "sim_test_util.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>

#include <quadgrasp/status.hpp>

#include <cmath>
#include <filesystem>
#include <limits>

namespace quadgrasp::sim {
namespace {

using S = quadgrasp::status;
using quadgrasp::execute_request;
using quadgrasp::execute_status;
using quadgrasp::trial_result;

quadgrasp::mesh_data mesh_message(const Mesh& m) {
  quadgrasp::mesh_data d{};
  d.num_vertices = static_cast<int32_t>(m.vertices.size());
  for (const auto& v : m.vertices) d.xyz.insert(d.xyz.end(), {v.x(), v.y(), v.z()});
  d.num_coords = static_cast<int32_t>(d.xyz.size());
  d.num_triangles = static_cast<int32_t>(m.triangles.size());
  for (const auto& t : m.triangles) d.indices.insert(d.indices.end(), {t[0], t[1], t[2]});
  d.num_indices = static_cast<int32_t>(d.indices.size());
  return d;
}

/// The side grasp of the 30 mm cylinder of sanity_test as an execute_request (inline mesh).
execute_request cylinder_request(const Mesh& m, double mass = 0.3) {
  const TrialRequest t = testutil::side_grasp(m, 0.03, 0.06, mass);
  execute_request r{};
  r.request_id = "r1";
  r.sender = "test";
  r.object_id = "cyl";
  r.mesh = mesh_message(m);
  r.units = 1;  // m
  r.mass_kg = mass;
  const Eigen::Vector3d p = t.X_WO.translation();
  for (int i = 0; i < 3; ++i) r.placement_position_m[i] = p[i];
  r.placement_quaternion[0] = 1;
  r.settings.support_plane_height_m = t.table_top_z;
  quadgrasp::grasp_candidate& c = r.candidate;
  c.candidate_id = 7;
  const Eigen::Quaterniond q(t.X_OG.linear());
  c.quaternion[0] = q.w(); c.quaternion[1] = q.x(); c.quaternion[2] = q.y(); c.quaternion[3] = q.z();
  for (int i = 0; i < 3; ++i) {
    c.position_m[i] = t.X_OG.translation()[i];
    c.approach[i] = t.X_OG.linear()(i, 2);
    c.closing[i] = t.X_OG.linear()(i, 1);
  }
  c.opening_m = t.opening_m;
  c.contact_width_m = t.contact_width_m;
  r.grip_force_n = 30;
  r.disturb_kind = execute_request::DISTURB_TORQUE;
  r.disturb_rate = 0.5;
  return r;
}

struct Recorder {
  std::vector<execute_status> statuses;
  std::vector<quadgrasp::arm_state> arm;
  std::vector<quadgrasp::snapshot> snaps;
  ExecutorSink sink() {
    ExecutorSink s;
    s.status = [this](const execute_status& m) { statuses.push_back(m); };
    s.arm_state = [this](const quadgrasp::arm_state& m) { arm.push_back(m); };
    s.snapshot = [this](const quadgrasp::snapshot& m) { snaps.push_back(m); };
    return s;
  }
};

ExecutorConfig config() {
  ExecutorConfig c;
  c.instance_id = "sim-test";
  c.model_roots = {std::string(QG_SOURCE_DIR) + "/models"};
  return c;
}

TEST(Executor, RunsATrialAndStreamsEveryPhaseStateAndPicture) {
  const Mesh m = testutil::cylinder(0.03, 0.12);
  execute_request r = cylinder_request(m);
  r.snapshot_flags = (1 << execute_status::APPROACH) | (1 << execute_status::LIFT) | (1 << execute_status::DONE);
  r.snapshot_width = 320;
  r.snapshot_height = 240;
  SimExecutor ex(config());
  Recorder rec;
  const trial_result res = ex.execute(r, rec.sink());
  ASSERT_EQ(res.status, S::OK) << res.message;
  EXPECT_EQ(res.request_id, "r1");
  EXPECT_EQ(res.sender, "test");
  EXPECT_EQ(res.responder, "sim-test");
  EXPECT_EQ(res.candidate_id, 7);
  EXPECT_TRUE(res.held) << res.message;
  EXPECT_EQ(res.failure_reason, trial_result::REASON_NONE) << res.failure_message;
  EXPECT_GT(res.max_torque_sustained_nm, 0.1);
  EXPECT_NEAR(res.grip_force_n, 30, 3);
  EXPECT_EQ(res.phase_reached, execute_status::DONE);

  // The runner's phases, in order (the daemon adds QUEUED before them).
  std::vector<int> phases;
  for (const auto& s : rec.statuses) {
    phases.push_back(s.phase);
    EXPECT_EQ(s.request_id, "r1");
    EXPECT_EQ(s.status, S::OK);
  }
  const std::vector<int> want = {execute_status::PLANNING_PATH, execute_status::PRE_GRASP, execute_status::APPROACH,
                                 execute_status::CLOSE,         execute_status::LIFT,      execute_status::HOLD,
                                 execute_status::DISTURB,       execute_status::DONE};
  EXPECT_EQ(phases, want);
  EXPECT_DOUBLE_EQ(rec.statuses.back().progress, 1.0);

  // Arm states at 50 Hz of simulated time (plus one per phase), times non-decreasing.
  const double n_expected = 50.0 * res.sim_time_s;
  EXPECT_GT(static_cast<double>(rec.arm.size()), 0.8 * n_expected);
  EXPECT_LT(static_cast<double>(rec.arm.size()), 1.2 * n_expected + 12);
  for (std::size_t i = 1; i < rec.arm.size(); ++i) EXPECT_GE(rec.arm[i].sim_time_s, rec.arm[i - 1].sim_time_s);
  bool squeezing = false;
  for (const auto& a : rec.arm) {
    const double qn = std::hypot(std::hypot(a.gripper_quaternion[0], a.gripper_quaternion[1]),
                                 std::hypot(a.gripper_quaternion[2], a.gripper_quaternion[3]));
    EXPECT_NEAR(qn, 1.0, 1e-9);
    if (a.phase == execute_status::HOLD && a.finger_force_n[0] > 20 && a.finger_force_n[1] > 20) squeezing = true;
    EXPECT_GE(a.finger_position_m[0], 0.0);
  }
  EXPECT_TRUE(squeezing) << "no arm_state in HOLD shows both fingers pressing";

  // Three pictures, decodable, the right phase names; the lifted one shows both pads.
  ASSERT_EQ(rec.snaps.size(), 3u);
  EXPECT_EQ(rec.snaps[0].phase, "APPROACH");
  EXPECT_EQ(rec.snaps[1].phase, "LIFT");
  EXPECT_EQ(rec.snaps[2].phase, "DONE");
  for (const auto& s : rec.snaps) {
    ASSERT_EQ(s.status, S::OK) << s.message;
    ASSERT_EQ(s.size, static_cast<int32_t>(s.data.size()));
    const Image img = decode_png(s.data);
    EXPECT_EQ(img.width, 320);
    EXPECT_GE(img.height, 240);
  }
  const Image lifted = decode_png(rec.snaps[1].data);
  int red = 0, blue = 0, grey = 0;
  for (int y = 0; y < 240; ++y)
    for (int x = 0; x < lifted.width; ++x) {
      const auto p = lifted.pixel(x, y);
      if (p[0] > 150 && p[1] < 90 && p[2] < 90) ++red;
      if (p[2] > 150 && p[0] < 90 && p[1] < 130) ++blue;
      if (p[0] > 120 && std::abs(p[0] - p[1]) < 12 && std::abs(p[1] - p[2]) < 14 && p[0] < 250) ++grey;
    }
  EXPECT_GT(red + blue, 20) << "no pad visible in the lifted picture";
  EXPECT_GT(grey, 500) << "the object is not visible in the lifted picture";
}

TEST(Executor, SameRequestSameResultAndMeshKeptById) {
  const Mesh m = testutil::cylinder(0.03, 0.12);
  SimExecutor ex(config());
  Recorder a, b;
  const execute_request r = cylinder_request(m);
  const trial_result x = ex.execute(r, a.sink());
  execute_request by_id = r;
  by_id.mesh = quadgrasp::mesh_data{};
  const trial_result y = ex.execute(by_id, b.sink());
  ASSERT_EQ(x.status, S::OK) << x.message;
  ASSERT_EQ(y.status, S::OK) << y.message;
  EXPECT_NE(y.message.find("kept"), std::string::npos) << y.message;
  EXPECT_EQ(x.held, y.held);
  EXPECT_EQ(x.max_torque_sustained_nm, y.max_torque_sustained_nm);
  EXPECT_EQ(x.slip_mm, y.slip_mm);
  EXPECT_EQ(x.slip_deg, y.slip_deg);
  EXPECT_EQ(x.grip_force_n, y.grip_force_n);
  EXPECT_EQ(x.contact_count, y.contact_count);
  EXPECT_EQ(x.sim_time_s, y.sim_time_s);
  EXPECT_EQ(ex.meshes_cached(), 1u);
}

/// One bad field each: an error result (status, REASON_ERROR, message naming it), a FAILED
/// status, and the executor still runs a good request afterwards.
TEST(Executor, BadFieldsAreErrorResultsThatNameThem) {
  const Mesh m = testutil::cylinder(0.03, 0.12);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  struct Case {
    const char* what;
    std::function<void(execute_request&)> edit;
    int8_t status;
    const char* says;
  };
  const std::vector<Case> cases = {
      {"NaN position", [&](execute_request& r) { r.candidate.position_m[1] = nan; }, S::ERROR_BAD_REQUEST,
       "candidate.position_m"},
      {"non-unit quaternion", [](execute_request& r) { r.candidate.quaternion[0] = 3; }, S::ERROR_BAD_REQUEST,
       "candidate.quaternion"},
      {"opening over the stroke", [](execute_request& r) { r.candidate.opening_m = 0.4; }, S::ERROR_BAD_REQUEST,
       "wider than the gripper's stroke"},
      {"approach disagrees", [](execute_request& r) { r.candidate.approach[0] = -r.candidate.approach[0] - 1; },
       S::ERROR_BAD_REQUEST, "candidate.approach"},
      {"NaN placement", [&](execute_request& r) { r.placement_position_m[0] = nan; }, S::ERROR_BAD_REQUEST,
       "placement_position_m"},
      {"negative mass", [](execute_request& r) { r.mass_kg = -1; }, S::ERROR_BAD_REQUEST, "mass_kg"},
      {"friction", [](execute_request& r) { r.friction = 50; }, S::ERROR_BAD_REQUEST, "friction"},
      {"grip force over the maximum", [](execute_request& r) { r.grip_force_n = 1e4; }, S::ERROR_BAD_REQUEST,
       "grip_force_n"},
      {"disturb kind", [](execute_request& r) { r.disturb_kind = 9; }, S::ERROR_BAD_REQUEST, "disturb_kind"},
      {"tilt over pi", [](execute_request& r) { r.disturb_kind = execute_request::DISTURB_TILT; r.disturb_max = 3.5; },
       S::ERROR_BAD_REQUEST, "disturb_max must be in [0, 3.14159] rad, a tilt"},
      {"snapshot flags", [](execute_request& r) { r.snapshot_flags = 1 << 12; }, S::ERROR_BAD_REQUEST,
       "snapshot_flags"},
      {"snapshot size", [](execute_request& r) { r.snapshot_flags = 2; r.snapshot_width = 100000; },
       S::ERROR_BAD_REQUEST, "snapshot size"},
      {"bad settings", [](execute_request& r) { r.settings.pad_depth_m = -1; }, S::ERROR_BAD_REQUEST, "settings"},
      {"hold time", [](execute_request& r) { r.hold_time_s = 1e6; }, S::ERROR_BAD_REQUEST, "hold_time_s"},
      {"no object", [](execute_request& r) { r.mesh = {}; r.object_id = ""; }, S::ERROR_BAD_REQUEST,
       "names no object"},
      {"unknown id", [](execute_request& r) { r.mesh = {}; r.object_id = "never-sent"; }, S::ERROR_NOT_FOUND,
       "unknown object_id"},
      {"bad id", [](execute_request& r) { r.object_id = "a b/../c"; }, S::ERROR_BAD_REQUEST, "object_id"},
      {"uri outside the roots", [](execute_request& r) { r.mesh = {}; r.uri = "file:///etc/passwd"; },
       S::ERROR_FORBIDDEN, "/etc/passwd"},
      {"missing uri", [](execute_request& r) { r.mesh = {}; r.uri = "objects/nothing.ply"; }, S::ERROR_NOT_FOUND,
       "nothing.ply"},
      {"index out of range", [](execute_request& r) { r.mesh.indices[4] = 1 << 30; }, S::ERROR_BAD_REQUEST,
       "vertex index"},
  };
  SimExecutor ex(config());
  for (const Case& k : cases) {
    execute_request r = cylinder_request(m);
    k.edit(r);
    Recorder rec;
    const trial_result res = ex.execute(r, rec.sink());
    EXPECT_EQ(res.status, k.status) << k.what << ": " << res.message;
    EXPECT_EQ(res.failure_reason, trial_result::REASON_ERROR) << k.what;
    EXPECT_NE(res.message.find(k.says), std::string::npos) << k.what << ": " << res.message;
    ASSERT_EQ(rec.statuses.size(), 1u) << k.what;
    EXPECT_EQ(rec.statuses[0].phase, execute_status::FAILED) << k.what;
    EXPECT_EQ(rec.statuses[0].status, k.status) << k.what;
    EXPECT_TRUE(rec.arm.empty()) << k.what;
  }
  Recorder ok;
  const trial_result good = ex.execute(cylinder_request(m), ok.sink());
  EXPECT_EQ(good.status, S::OK) << good.message;
  EXPECT_TRUE(good.held);
}

TEST(Executor, ATiltAtRateZeroRunsAtTheTrialsDefaultRate) {
  // disturb_rate 0 = the default rate: for the tilt the trial's 0.5 rad/s (not the torque's 0.2
  // of TrialSettings). To 0.5 rad: 0.05 s of acceleration + 1 s of ramp + 0.5 s at the end.
  const Mesh m = testutil::cylinder(0.03, 0.12);
  execute_request r = cylinder_request(m);
  r.disturb_kind = execute_request::DISTURB_TILT;
  r.disturb_rate = 0;
  r.disturb_max = 0.5;
  SimExecutor ex(config());
  Recorder rec;
  const trial_result res = ex.execute(r, rec.sink());
  ASSERT_EQ(res.status, S::OK) << res.message;
  EXPECT_TRUE(res.held) << res.message;
  double t0 = -1, t1 = -1;
  for (const auto& a : rec.arm)
    if (a.phase == execute_status::DISTURB) {
      if (t0 < 0) t0 = a.sim_time_s;
      t1 = a.sim_time_s;
    }
  ASSERT_GE(t0, 0) << "no arm_state in DISTURB";
  EXPECT_NEAR(t1 - t0, 0.05 + 0.5 / TrialSettings::kTiltDefaultRate + 0.5, 0.05) << res.message;
  EXPECT_DOUBLE_EQ(res.max_torque_sustained_nm, 0.5) << res.message;  // rad, for the tilt
  EXPECT_NE(res.message.find("rad"), std::string::npos) << res.message;
}

TEST(Executor, AnOpenMeshRunsAndAFlatOneIsRefused) {
  const Mesh closed = testutil::cylinder(0.03, 0.12);
  execute_request r = cylinder_request(closed);
  SimExecutor ex(config());
  Recorder rec0;
  const trial_result whole = ex.execute(r, rec0.sink());
  ASSERT_EQ(whole.status, S::OK) << whole.message;
  ASSERT_TRUE(whole.held) << whole.message;
  // Drop the last triangle: a hole. The trial runs on the convex hull's mass properties (the
  // closed cylinder's own) and grasps the mesh as it is: the same outcome.
  r.mesh.num_triangles -= 1;
  r.mesh.indices.resize(r.mesh.indices.size() - 3);
  r.mesh.num_indices = static_cast<int32_t>(r.mesh.indices.size());
  r.object_id = "open-cylinder";
  Recorder rec;
  const trial_result res = ex.execute(r, rec.sink());
  EXPECT_EQ(res.status, S::OK) << res.message;
  EXPECT_EQ(res.held, whole.held) << res.message;
  EXPECT_EQ(res.failure_reason, whole.failure_reason) << res.message;
  EXPECT_NEAR(res.max_torque_sustained_nm, whole.max_torque_sustained_nm, 0.05 * whole.max_torque_sustained_nm + 1e-3)
      << res.message;
  // A flat sheet has no solid stand-in: refused, naming why.
  execute_request f = cylinder_request(closed);
  f.object_id = "sheet";
  f.mesh = mesh_message(build_mesh({{0, 0, 0}, {0.05, 0, 0}, {0.05, 0.05, 0}, {0, 0.05, 0}}, {{0, 1, 2}, {0, 2, 3}},
                                    "sheet"));
  Recorder rec2;
  const trial_result flat = ex.execute(f, rec2.sink());
  EXPECT_EQ(flat.status, S::ERROR_MESH) << flat.message;
  EXPECT_NE(flat.message.find("cannot be simulated"), std::string::npos) << flat.message;
  EXPECT_NE(flat.message.find("span no volume"), std::string::npos) << flat.message;
}

TEST(Executor, TheRequestsGripperIsTheOneSimulated) {
  const Mesh m = testutil::cylinder(0.03, 0.12);
  execute_request r = cylinder_request(m);
  SimExecutor ex(config());
  Recorder rec0;
  const trial_result narrow = ex.execute(r, rec0.sink());
  ASSERT_EQ(narrow.status, S::OK) << narrow.message;
  EXPECT_EQ(narrow.gripper_name, default_gripper().name);
  EXPECT_EQ(narrow.gripper_hash, gripper_hash(default_gripper()));
  // The same grasp with 30 mm wide pads (along the cylinder's axis in this side grasp): the
  // gripper description in the settings, as the orchestrator sends a trial script's gripper.
  std::ifstream in(std::string(QG_SOURCE_DIR) + "/models/gripper.json");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto set = [&text](const std::string& key, const std::string& from, const std::string& to) {
    const auto at = text.find(key);
    ASSERT_NE(at, std::string::npos) << key;
    const auto v = text.find(from, at);
    ASSERT_NE(v, std::string::npos) << from;
    text.replace(v, from.size(), to);
  };
  set("\"finger\"", "\"width_m\": 0.020", "\"width_m\": 0.030");
  set("\"pad\"", "\"width_m\": 0.020", "\"width_m\": 0.030");
  set("\"name\"", "generic two-finger parallel gripper with flat soft pads", "wide pads");
  r.settings.gripper_json = text;
  Recorder rec1;
  const trial_result wide = ex.execute(r, rec1.sink());
  ASSERT_EQ(wide.status, S::OK) << wide.message;
  EXPECT_EQ(wide.gripper_name, "wide pads");
  EXPECT_NE(wide.gripper_hash, narrow.gripper_hash);
  EXPECT_TRUE(narrow.held && wide.held) << narrow.message << " | " << wide.message;
  // Wider pads touch more of the cylinder: more torque before slip at the same grip.
  EXPECT_GT(wide.max_torque_sustained_nm, 1.1 * narrow.max_torque_sustained_nm)
      << narrow.message << " | " << wide.message;
  // A broken description is refused, naming the field.
  r.settings.gripper_json = "{\"format\": \"quadgrasp-gripper-1\"}";
  Recorder rec2;
  const trial_result bad = ex.execute(r, rec2.sink());
  EXPECT_EQ(bad.status, S::ERROR_BAD_REQUEST) << bad.message;
  EXPECT_NE(bad.message.find("gripper_json"), std::string::npos) << bad.message;
}

TEST(Executor, SmallInconsistenciesMadeConsistent) {
  // Issue 17, item 8. An all-zero candidate quaternion is the identity (docs/bus.md), as for
  // the placement: the request is not refused for it.
  const Mesh m = testutil::cylinder(0.03, 0.12);
  execute_request r = cylinder_request(m);
  for (double& q : r.candidate.quaternion) q = 0;
  r.candidate.approach[0] = 0, r.candidate.approach[1] = 0, r.candidate.approach[2] = 1;
  r.candidate.closing[0] = 0, r.candidate.closing[1] = 1, r.candidate.closing[2] = 0;
  SimExecutor ex(config());
  Recorder rec;
  const trial_result z = ex.execute(r, rec.sink());
  EXPECT_EQ(z.status, S::OK) << z.message;
  // A file over the triangle limit is ERROR_TOO_LARGE, as the planner says of it.
  const std::string dir = ::testing::TempDir() + "qg_executor_big";
  std::filesystem::create_directories(dir);
  {
    std::ofstream f(dir + "/big.ply");
    f << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
         "element face 400000\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  }
  ExecutorConfig c = config();
  c.model_roots = {dir};
  c.max_triangles = 300000;
  SimExecutor big(c);
  execute_request b = cylinder_request(m);
  b.mesh = quadgrasp::mesh_data{};
  b.uri = "big.ply";
  b.object_id = "big";
  Recorder rec2;
  const trial_result t = big.execute(b, rec2.sink());
  EXPECT_EQ(t.status, S::ERROR_TOO_LARGE) << t.message;
  EXPECT_NE(t.message.find("more than the limit of 300000"), std::string::npos) << t.message;
}

TEST(Executor, UnreachableIsATrialThatRanAndFailed) {
  const Mesh m = testutil::cylinder(0.03, 0.12);
  execute_request r = cylinder_request(m);
  r.placement_position_m[0] = 3.0;  // 3 m in front of the arm: out of reach (reach ~1.3 m)
  SimExecutor ex(config());
  Recorder rec;
  const trial_result res = ex.execute(r, rec.sink());
  EXPECT_EQ(res.status, S::OK) << res.message;
  EXPECT_EQ(res.failure_reason, trial_result::REASON_UNREACHABLE) << res.failure_message;
  EXPECT_FALSE(res.held);
  ASSERT_FALSE(rec.statuses.empty());
  EXPECT_EQ(rec.statuses.back().phase, execute_status::FAILED);
  EXPECT_EQ(rec.statuses.back().status, S::OK);  // the request was fine; the grasp was not
}

TEST(Executor, CancelEndsTheTrialAsCancelled) {
  const Mesh m = testutil::cylinder(0.03, 0.12);
  execute_request r = cylinder_request(m);
  r.hold_time_s = 20;
  std::atomic<bool> cancel{false};
  SimExecutor ex(config());
  Recorder rec;
  ExecutorSink sink = rec.sink();
  auto base = sink.status;
  sink.status = [&](const execute_status& s) {
    base(s);
    if (s.phase == execute_status::HOLD) cancel = true;  // cancelled while holding
  };
  const trial_result res = ex.execute(r, sink, &cancel);
  EXPECT_EQ(res.status, S::ERROR_CANCELLED) << res.message;
  EXPECT_EQ(res.phase_reached, execute_status::HOLD);
  EXPECT_LT(res.sim_time_s, 8.0);  // not the whole 20 s hold
  EXPECT_NE(res.message.find("cancelled"), std::string::npos) << res.message;
}

TEST(Executor, BundledObjectByUriWithItsManifestMass) {
  // The tokkuri by uri, grasped at the neck with a side grasp at its narrowest height; only
  // checks that a bundled model runs end to end through the uri path.
  const Mesh tokkuri = load_mesh(std::string(QG_SOURCE_DIR) + "/models/objects/tokkuri.ply");
  double zmin = 1e9, rmin = 1e9;
  for (double z = 0.12; z < 0.17; z += 0.002) {
    double r = 0;
    for (const auto& v : tokkuri.vertices)
      if (std::abs(v.z() - z) < 0.002) r = std::max(r, std::hypot(v.x(), v.y()));
    if (r > 0 && r < rmin) { rmin = r; zmin = z; }
  }
  ASSERT_LT(rmin, 0.03);
  execute_request r = cylinder_request(testutil::cylinder(rmin, 0.2));
  r.mesh = {};
  r.uri = "objects/tokkuri.ply";
  r.object_id = "tokkuri";
  r.mass_kg = 0.268;
  r.candidate.position_m[2] = zmin;
  r.candidate.opening_m = 2 * rmin + 0.02;
  r.candidate.contact_width_m = 2 * rmin;
  r.grip_force_n = 0;  // the gripper's maximum: to the pad depth
  SimExecutor ex(config());
  Recorder rec;
  const trial_result res = ex.execute(r, rec.sink());
  ASSERT_EQ(res.status, S::OK) << res.message;
  EXPECT_NE(res.message.find("objects/tokkuri.ply"), std::string::npos) << res.message;
  EXPECT_TRUE(res.held) << res.message << " / " << res.failure_message;
}

}  // namespace
}  // namespace quadgrasp::sim
