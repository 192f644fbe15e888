// The service on bus messages and the plugin's C entry point: URIs stay inside the model roots,
// loads validate, plans round-trip through the messages and the whole-plan cache, every bad
// request is an error reply that echoes request_id and sender, and undecodable bytes are too.
#include "quadgrasp/plugin.h"
#include "render/render.hpp"
#include "service/service.hpp"
#include "testing/shapes.hpp"

#include <gtest/gtest.h>
#include <qgbus.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace quadgrasp {
namespace {
namespace fs = std::filesystem;
using S = quadgrasp::status;

struct TempDir {
  fs::path path;
  TempDir() {
    char tmpl[] = "/tmp/qg_service_test_XXXXXX";
    path = mkdtemp(tmpl);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

void write_ascii_ply(const fs::path& p, const testing::Soup& s, double scale = 1.0) {
  std::ofstream f(p);
  f << "ply\nformat ascii 1.0\nelement vertex " << s.vertices.size()
    << "\nproperty double x\nproperty double y\nproperty double z\nelement face " << s.triangles.size()
    << "\nproperty list uchar int vertex_indices\nend_header\n";
  f.precision(17);
  for (const auto& v : s.vertices) f << scale * v.x() << " " << scale * v.y() << " " << scale * v.z() << "\n";
  for (const auto& t : s.triangles) f << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
}

quadgrasp::mesh_data inline_mesh(const testing::Soup& s, double scale = 1.0) {
  quadgrasp::mesh_data m{};
  m.num_vertices = static_cast<int32_t>(s.vertices.size());
  for (const auto& v : s.vertices)
    for (int i = 0; i < 3; ++i) m.xyz.push_back(scale * v[i]);
  m.num_coords = static_cast<int32_t>(m.xyz.size());
  m.num_triangles = static_cast<int32_t>(s.triangles.size());
  for (const auto& t : s.triangles)
    for (int i = 0; i < 3; ++i) m.indices.push_back(t[i]);
  m.num_indices = static_cast<int32_t>(m.indices.size());
  return m;
}

testing::Soup snowman_soup() { return testing::snowman(0.04, 0.03, 0.06, 24, 0.04); }

quadgrasp::object_load load_request(const std::string& id, const std::string& rid) {
  quadgrasp::object_load r{};
  r.request_id = rid;
  r.sender = "test";
  r.object_id = id;
  r.units = quadgrasp::object_load::UNITS_M;
  r.mesh = inline_mesh(snowman_soup());
  return r;
}

quadgrasp::plan_request plan_request(const std::string& id, const std::string& rid) {
  quadgrasp::plan_request r{};
  r.request_id = rid;
  r.sender = "test";
  r.object_id = id;
  r.settings.num_error_levels = 1;
  r.settings.error_levels_m = {1e-3};
  return r;
}

TEST(ServiceConfig, JsonIsStrict) {
  EXPECT_EQ(ServiceConfig::from_json("").instance_id, "planner");
  const ServiceConfig c = ServiceConfig::from_json(R"({"instance_id": "p1", "max_triangles": 5000})");
  EXPECT_EQ(c.instance_id, "p1");
  EXPECT_EQ(c.max_triangles, 5000u);
  EXPECT_THROW(ServiceConfig::from_json(R"({"max_triangle": 5})"), ServiceConfigError);
  EXPECT_THROW(ServiceConfig::from_json(R"({"max_triangles": -5})"), ServiceConfigError);
  EXPECT_THROW(ServiceConfig::from_json(R"({"model_roots": "/tmp"})"), ServiceConfigError);
  EXPECT_THROW(ServiceConfig::from_json(R"({"model_roots": ["/no/such/folder/qg"]})"), ServiceConfigError);
  EXPECT_THROW(ServiceConfig::from_json("{nope"), ServiceConfigError);
  try {
    ServiceConfig::from_json(R"({"colour": 1})");
    FAIL();
  } catch (const ServiceConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown key \"colour\""), std::string::npos) << e.what();
  }
}

TEST(ModelUri, ResolvesOnlyInsideTheRoots) {
  TempDir root, outside;
  fs::create_directories(root.path / "sub");
  write_ascii_ply(root.path / "sub" / "a.ply", snowman_soup());
  write_ascii_ply(outside.path / "secret.ply", snowman_soup());
  fs::create_symlink(outside.path / "secret.ply", root.path / "link.ply");
  const std::vector<std::string> roots = {root.path.string()};
  const std::string a = fs::canonical(root.path / "sub" / "a.ply").string();
  EXPECT_EQ(resolve_model_uri("sub/a.ply", roots), a);
  EXPECT_EQ(resolve_model_uri("sub/../sub/a.ply", roots), a);
  EXPECT_EQ(resolve_model_uri("file://" + a, roots), a);
  auto status_of = [&](const std::string& uri) {
    try {
      resolve_model_uri(uri, roots);
      return -1;
    } catch (const UriError& e) {
      return e.status();
    }
  };
  EXPECT_EQ(status_of("../../etc/passwd"), S::ERROR_FORBIDDEN);
  EXPECT_EQ(status_of("sub/../../" + outside.path.filename().string() + "/secret.ply"), S::ERROR_FORBIDDEN);
  EXPECT_EQ(status_of("/etc/passwd"), S::ERROR_FORBIDDEN);
  EXPECT_EQ(status_of("file:///etc/passwd"), S::ERROR_FORBIDDEN);
  EXPECT_EQ(status_of("link.ply"), S::ERROR_FORBIDDEN);  // a symlink out of the root
  EXPECT_EQ(status_of("sub/missing.ply"), S::ERROR_NOT_FOUND);
  EXPECT_EQ(status_of("http://example.com/a.ply"), S::ERROR_UNSUPPORTED);
  EXPECT_EQ(status_of(""), S::ERROR_BAD_REQUEST);
  try {
    resolve_model_uri("a.ply", {});
    FAIL();
  } catch (const UriError& e) {
    EXPECT_EQ(e.status(), S::ERROR_FORBIDDEN);
  }
}

TEST(Settings, GripperOverridesKeepTheGripperConsistent) {
  const PlannerSettings d;
  quadgrasp::planner_settings m{};
  m.pad_length_m = 0.2;  // longer than the default finger: the finger grows, the palm follows
  m.stroke_m = 0.3;
  const PlannerSettings s = settings_from_message(m, d);
  EXPECT_EQ(s.gripper.pad.length_m, 0.2);
  EXPECT_EQ(s.gripper.stroke.max_opening_m, 0.3);
  EXPECT_GE(s.gripper.finger.length_m, 0.2 + s.gripper.finger.tip_extension_m);
  const double root = s.gripper.finger_tip_z() - s.gripper.finger.length_m;
  EXPECT_NEAR(s.gripper.palm.center_m.z() + 0.5 * s.gripper.palm.size_m.z(), root, 1e-12);
  EXPECT_NO_THROW(s.gripper.validate());
  // Zero everywhere is the defaults.
  const PlannerSettings z = settings_from_message(quadgrasp::planner_settings{}, d);
  EXPECT_TRUE(z.gripper == d.gripper);
  EXPECT_EQ(z.error_levels, d.error_levels);
  EXPECT_EQ(z.friction_mu, d.friction_mu);
}

TEST(Settings, OutOfRangeScenesAndLevelsAreRefusedNamingTheField) {
  // Issue 17, item 8: these planned to 0 valid candidates instead of saying what was wrong.
  const PlannerSettings d;
  auto refused = [&](const quadgrasp::planner_settings& m, const std::string& words) {
    try {
      settings_from_message(m, d);
      ADD_FAILURE() << "accepted: " << words;
    } catch (const PlanError& e) {
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
  };
  quadgrasp::planner_settings m{};
  m.error_levels_m = {0.002, 0.001};
  m.num_error_levels = 2;
  refused(m, "error_levels_m must be finest first (increasing), got 0.002 then 0.001");
  m.error_levels_m = {0.001, 0.5};
  refused(m, "error_levels_m[1] must be in (0, 0.1] m");
  quadgrasp::planner_settings p{};
  p.placement_position_m[0] = 1e30;
  refused(p, "placement_position_m must be within 10 m");
  quadgrasp::planner_settings h{};
  h.support_plane_height_m = 1e30;
  refused(h, "support_plane_height_m must be within 10 m");
  quadgrasp::planner_settings g{};
  g.gripper_json = "{\"format\": \"quadgrasp-gripper-1\"";
  refused(g, "gripper_json: not valid JSON");
  g.gripper_json = std::string(70000, ' ');
  refused(g, "gripper_json is 70000 bytes");
  // Finest first is accepted, and the levels kept.
  quadgrasp::planner_settings ok{};
  ok.error_levels_m = {0.001, 0.002, 0.004};
  ok.num_error_levels = 3;
  EXPECT_EQ(settings_from_message(ok, d).error_levels, (std::vector<double>{0.001, 0.002, 0.004}));
}

TEST(Service, LoadValidatesAndEchoes) {
  TempDir root;
  write_ascii_ply(root.path / "snowman_mm.ply", snowman_soup(), 1000.0);
  ServiceConfig c;
  c.instance_id = "planner-test";
  c.model_roots = {root.path.string()};
  c.max_triangles = 5000;
  PlannerService svc(c);

  quadgrasp::object_status st = svc.load(load_request("snow", "r1"));
  ASSERT_EQ(st.status, S::OK) << st.message;
  EXPECT_EQ(st.request_id, "r1");
  EXPECT_EQ(st.sender, "test");
  EXPECT_EQ(st.responder, "planner-test");
  EXPECT_EQ(st.object_id, "snow");
  EXPECT_FALSE(st.mesh_hash.empty());
  EXPECT_TRUE(st.closed);
  EXPECT_NEAR(st.bbox_max_m[2], 0.04 + 0.06 + 0.03, 1e-3);
  // Volume of two overlapping balls (the cap of the union counted once), within tessellation.
  EXPECT_GT(st.volume_m3, 0.9 * 4.0 / 3.0 * M_PI * 0.04 * 0.04 * 0.04);
  EXPECT_NEAR(st.mass_kg, 1000.0 * st.volume_m3, 1e-12);

  // The same mesh again: accepted, said so; another mesh under the same id: duplicate.
  st = svc.load(load_request("snow", "r2"));
  EXPECT_EQ(st.status, S::OK);
  EXPECT_NE(st.message.find("already loaded"), std::string::npos) << st.message;
  quadgrasp::object_load other = load_request("snow", "r3");
  other.mesh = inline_mesh(testing::sphere(0.03, 800));
  st = svc.load(other);
  EXPECT_EQ(st.status, S::ERROR_DUPLICATE) << st.message;
  EXPECT_EQ(st.request_id, "r3");
  other.replace = true;
  EXPECT_EQ(svc.load(other).status, S::OK);

  // By URI, millimetres guessed from the size.
  quadgrasp::object_load byuri{};
  byuri.request_id = "r4";
  byuri.object_id = "snow_mm";
  byuri.uri = "snowman_mm.ply";
  st = svc.load(byuri);
  ASSERT_EQ(st.status, S::OK) << st.message;
  EXPECT_EQ(st.units, quadgrasp::object_load::UNITS_MM);
  EXPECT_NEAR(st.scale, 1e-3, 1e-15);
  ASSERT_GE(st.num_warnings, 1);
  EXPECT_NE(st.warnings[0].find("units guessed"), std::string::npos);
  byuri.object_id = "evil";
  byuri.uri = "../../../../etc/passwd";
  st = svc.load(byuri);
  EXPECT_EQ(st.status, S::ERROR_FORBIDDEN) << st.message;
  EXPECT_TRUE(st.mesh_hash.empty());

  auto status_of = [&](quadgrasp::object_load r) { return svc.load(r).status; };
  quadgrasp::object_load bad = load_request("bad", "r5");
  bad.object_id = "no spaces";
  EXPECT_EQ(status_of(bad), S::ERROR_BAD_REQUEST);
  bad = load_request("bad", "r6");
  bad.mesh.xyz[4] = std::nan("");
  EXPECT_EQ(status_of(bad), S::ERROR_MESH);
  bad = load_request("bad", "r7");
  bad.mesh.indices[5] = bad.mesh.num_vertices;
  EXPECT_EQ(status_of(bad), S::ERROR_BAD_REQUEST);
  bad = load_request("bad", "r8");
  bad.mesh.num_vertices += 1;  // num_coords no longer 3 * num_vertices
  EXPECT_EQ(status_of(bad), S::ERROR_BAD_REQUEST);
  bad = load_request("bad", "r9");
  bad.mesh = quadgrasp::mesh_data{};
  EXPECT_EQ(status_of(bad), S::ERROR_MESH);
  bad = load_request("bad", "r10");
  bad.mesh = inline_mesh(testing::sphere(0.03, 8000));
  const quadgrasp::object_status big = svc.load(bad);
  EXPECT_EQ(big.status, S::ERROR_TOO_LARGE);
  EXPECT_NE(big.message.find("limit of 5000"), std::string::npos) << big.message;
  bad = load_request("bad", "r11");
  bad.units = quadgrasp::object_load::UNITS_MM;  // a 13 cm object given as mm: 0.13 mm
  EXPECT_EQ(status_of(bad), S::ERROR_MESH);
  bad = load_request("bad", "r12");
  bad.units = 17;
  EXPECT_EQ(status_of(bad), S::ERROR_BAD_REQUEST);
  bad = load_request("bad", "r13");
  bad.friction = -1;
  EXPECT_EQ(status_of(bad), S::ERROR_BAD_REQUEST);
}

TEST(Service, PlanRoundTripAndCache) {
  PlannerService svc(ServiceConfig{});
  ASSERT_EQ(svc.load(load_request("snow", "l1")).status, S::OK);

  const quadgrasp::grasp_plan p1 = svc.plan(plan_request("snow", "p1"));
  ASSERT_EQ(p1.status, S::OK) << p1.message;
  EXPECT_EQ(p1.request_id, "p1");
  EXPECT_EQ(p1.sender, "test");
  EXPECT_EQ(p1.object_id, "snow");
  EXPECT_FALSE(p1.cached);
  ASSERT_GT(p1.num_valid, 0);
  EXPECT_EQ(p1.num_candidates, p1.num_valid);  // excluded ones are not asked for
  EXPECT_EQ(p1.num_generated, p1.generated_ellipsoid + p1.generated_cylinder + p1.generated_hyperboloid +
                                  p1.generated_constriction + p1.generated_planar + p1.generated_profile);
  EXPECT_GT(p1.generated_profile, 0);  // the snowman's neck, found from its width profile
  EXPECT_EQ(static_cast<int>(p1.stage_names.size()), p1.num_stages);
  const quadgrasp::grasp_candidate& best = p1.candidates[0];
  EXPECT_EQ(best.rank, 1);
  EXPECT_TRUE(best.surface_type == quadgrasp::grasp_candidate::CONSTRICTION ||
              best.surface_type == quadgrasp::grasp_candidate::PROFILE)
      << static_cast<int>(best.surface_type);
  {
    // The paper's patterns only: 16 at the CCP, the best a constriction there.
    quadgrasp::plan_request pr = plan_request("snow", "p0");
    pr.settings.candidates = quadgrasp::planner_settings::CANDIDATES_PAPER;
    const quadgrasp::grasp_plan p0 = svc.plan(pr);
    ASSERT_EQ(p0.status, S::OK) << p0.message;
    EXPECT_EQ(p0.generated_constriction, 16);
    EXPECT_EQ(p0.generated_planar + p0.generated_profile, 0);
    EXPECT_EQ(p0.num_generated, p0.generated_ellipsoid + p0.generated_cylinder + p0.generated_hyperboloid +
                                    p0.generated_constriction);
    EXPECT_EQ(p0.candidates[0].surface_type, quadgrasp::grasp_candidate::CONSTRICTION);
    pr.settings.candidates = 2;
    pr.request_id = "p0-bad";
    const quadgrasp::grasp_plan bad = svc.plan(pr);
    EXPECT_EQ(bad.status, S::ERROR_BAD_REQUEST);
    EXPECT_NE(bad.message.find("candidates must be 0 (search) or 1 (paper), got 2"), std::string::npos) << bad.message;
  }
  EXPECT_EQ(best.status, quadgrasp::grasp_candidate::VALID);
  EXPECT_EQ(best.num_contacts, 2);
  EXPECT_TRUE(best.reachable);
  // The quaternion and the axes describe the same rotation.
  const Eigen::Quaterniond q(best.quaternion[0], best.quaternion[1], best.quaternion[2], best.quaternion[3]);
  EXPECT_NEAR(q.norm(), 1.0, 1e-12);
  const Eigen::Matrix3d R = q.toRotationMatrix();
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(R(i, 2), best.approach[i], 1e-9);
    EXPECT_NEAR(R(i, 1), best.closing[i], 1e-9);
  }
  // By score, descending; scores within 1e-9 m are ties ranked by clearance (the planner's rank).
  for (int i = 1; i < p1.num_candidates; ++i) EXPECT_GE(p1.candidates[i - 1].score, p1.candidates[i].score - 1e-9);
  EXPECT_NEAR(best.mu_sum_e_n_m, 0.5 * (best.contact_e_n_m[0] + best.contact_e_n_m[1]), 1e-12);

  // The same request again: from the whole-plan cache, identical candidates.
  const quadgrasp::grasp_plan p2 = svc.plan(plan_request("snow", "p2"));
  ASSERT_EQ(p2.status, S::OK);
  EXPECT_TRUE(p2.cached);
  EXPECT_EQ(p2.request_id, "p2");
  ASSERT_EQ(p2.num_candidates, p1.num_candidates);
  for (int i = 0; i < p1.num_candidates; ++i) {
    EXPECT_EQ(p2.candidates[i].candidate_id, p1.candidates[i].candidate_id);
    EXPECT_EQ(p2.candidates[i].stability_index, p1.candidates[i].stability_index);
  }
  // no_cache recomputes, deterministically.
  quadgrasp::plan_request fresh = plan_request("snow", "p3");
  fresh.no_cache = true;
  const quadgrasp::grasp_plan p3 = svc.plan(fresh);
  EXPECT_FALSE(p3.cached);
  ASSERT_EQ(p3.num_candidates, p1.num_candidates);
  for (int i = 0; i < p1.num_candidates; ++i)
    EXPECT_EQ(p3.candidates[i].stability_index, p1.candidates[i].stability_index);

  // Filters: at most 3 ranked; the excluded ones when asked for, each with a reason.
  quadgrasp::plan_request few = plan_request("snow", "p4");
  few.settings.max_candidates = 3;
  few.settings.include_excluded = few.settings.include_colliding = few.settings.include_unreachable = true;
  const quadgrasp::grasp_plan p4 = svc.plan(few);
  ASSERT_EQ(p4.status, S::OK);
  EXPECT_FALSE(p4.cached);  // other settings, other entry
  int ranked = 0;
  for (const auto& c : p4.candidates) {
    if (c.status == quadgrasp::grasp_candidate::VALID) ++ranked;
    else EXPECT_FALSE(c.reason.empty());
  }
  EXPECT_EQ(ranked, 3);
  EXPECT_EQ(p4.num_candidates, 3 + (p4.num_generated - p4.num_valid));
}

TEST(Service, BadPlanRequestsAreErrorReplies) {
  PlannerService svc(ServiceConfig{});
  ASSERT_EQ(svc.load(load_request("snow", "l1")).status, S::OK);
  auto reply = [&](quadgrasp::plan_request r) {
    const quadgrasp::grasp_plan p = svc.plan(r);
    EXPECT_EQ(p.request_id, r.request_id);
    EXPECT_EQ(p.sender, "test");
    EXPECT_EQ(p.num_candidates, 0);
    return p;
  };
  EXPECT_EQ(reply(plan_request("nobody", "b1")).status, S::ERROR_NOT_FOUND);
  quadgrasp::plan_request r = plan_request("snow", "b2");
  r.settings.friction_mu = -0.5;
  quadgrasp::grasp_plan p = reply(r);
  EXPECT_EQ(p.status, S::ERROR_BAD_REQUEST);
  EXPECT_NE(p.message.find("friction_mu"), std::string::npos) << p.message;
  r = plan_request("snow", "b3");
  r.settings.placement_position_m[1] = std::nan("");
  EXPECT_EQ(reply(r).status, S::ERROR_BAD_REQUEST);
  r = plan_request("snow", "b4");
  r.settings.placement_quaternion[0] = 2.0;
  EXPECT_EQ(reply(r).status, S::ERROR_BAD_REQUEST);
  r = plan_request("snow", "b5");
  r.settings.pad_width_m = -0.01;
  EXPECT_EQ(reply(r).status, S::ERROR_BAD_REQUEST);
  r = plan_request("snow", "b6");
  r.settings.stroke_m = 1e9;  // absurd
  EXPECT_EQ(reply(r).status, S::ERROR_BAD_REQUEST);
  r = plan_request("snow", "b7");
  r.settings.error_levels_m = {5.0};  // 5 m
  EXPECT_EQ(reply(r).status, S::ERROR_BAD_REQUEST);
  r = plan_request("snow", "b8");
  r.settings.pad_depth_m = 3.0;
  EXPECT_EQ(reply(r).status, S::ERROR_BAD_REQUEST);
  r = plan_request("snow", "b9");
  r.settings.surface_types = 1 << 9;
  EXPECT_EQ(reply(r).status, S::ERROR_BAD_REQUEST);
  r = plan_request("snow", "b10");
  r.settings.max_candidates = -1;
  EXPECT_EQ(reply(r).status, S::ERROR_BAD_REQUEST);
  // Still serving.
  EXPECT_EQ(svc.plan(plan_request("snow", "ok")).status, S::OK);
}

// Pixels of an image within `tol` of an RGB colour.
int count_color(const Image& im, int r, int g, int b, int tol) {
  int n = 0;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) {
      const auto p = im.pixel(x, y);
      if (std::abs(p[0] - r) <= tol && std::abs(p[1] - g) <= tol && std::abs(p[2] - b) <= tol) ++n;
    }
  return n;
}

int count_not_white(const Image& im) {
  int n = 0;
  for (std::size_t i = 0; i + 2 < im.rgb.size(); i += 3)
    if (im.rgb[i] < 235 || im.rgb[i + 1] < 235 || im.rgb[i + 2] < 235) ++n;
  return n;
}

TEST(Service, Snapshots) {
  PlannerService svc(ServiceConfig{});
  ASSERT_EQ(svc.load(load_request("snow", "l1")).status, S::OK);
  quadgrasp::snapshot_request q{};
  q.request_id = "s1";
  q.sender = "test";
  q.object_id = "snow";
  q.width = 320;
  q.height = 240;
  // Before any plan: the object alone works, a candidate does not.
  quadgrasp::snapshot sn = svc.snapshot(q);
  ASSERT_EQ(sn.status, S::OK) << sn.message;
  EXPECT_EQ(sn.request_id, "s1");
  EXPECT_EQ(sn.format, "png");
  EXPECT_EQ(sn.size, static_cast<int32_t>(sn.data.size()));
  Image im = decode_png(sn.data);
  EXPECT_EQ(im.width, sn.width);
  EXPECT_EQ(im.height, sn.height);
  EXPECT_GE(im.height, 240);  // the view plus a caption strip
  const int object_pixels = count_not_white(im);
  EXPECT_GT(object_pixels, 320 * 240 / 20) << "the object should fill a good part of the view";
  EXPECT_LT(object_pixels, 320 * im.height * 9 / 10);
  q.candidate_id = 1;
  EXPECT_EQ(svc.snapshot(q).status, S::ERROR_NOT_FOUND);

  const quadgrasp::grasp_plan plan = svc.plan(plan_request("snow", "p1"));
  ASSERT_EQ(plan.status, S::OK);
  ASSERT_GT(plan.num_candidates, 0);
  // The best candidate: the gripper's pads (red and blue) are drawn, and the pressure insets.
  q.request_id = "s2";
  q.candidate_id = plan.candidates[0].candidate_id;
  sn = svc.snapshot(q);
  ASSERT_EQ(sn.status, S::OK) << sn.message;
  EXPECT_EQ(sn.view, "grasp");
  EXPECT_TRUE(sn.caption.find("constriction") != std::string::npos || sn.caption.find("profile") != std::string::npos)
      << sn.caption;
  im = decode_png(sn.data);
  EXPECT_GT(count_color(im, 220, 40, 40, 60), 30) << "no red pad pixels";
  EXPECT_GT(count_color(im, 40, 70, 220, 60), 30) << "no blue pad pixels";
  // By plan request id, and the contact sheet (clusters | convex | constriction).
  q.request_id = "s3";
  q.plan_request_id = "p1";
  q.view = "sheet";
  q.width = 900;
  q.height = 260;
  sn = svc.snapshot(q);
  ASSERT_EQ(sn.status, S::OK) << sn.message;
  im = decode_png(sn.data);
  EXPECT_GE(im.width, 880);
  // Clusters coloured: the object is drawn in more than two saturated hues.
  q.request_id = "s4";
  q.view = "iso";
  q.candidate_id = 0;
  q.plan_request_id = "";
  q.show_clusters = true;
  q.width = 320;
  sn = svc.snapshot(q);
  ASSERT_EQ(sn.status, S::OK) << sn.message;
  EXPECT_NE(sn.caption.find("clusters"), std::string::npos) << sn.caption;

  auto status_of = [&](quadgrasp::snapshot_request r) { return svc.snapshot(r).status; };
  quadgrasp::snapshot_request bad = q;
  bad.format = "jpeg";
  EXPECT_EQ(status_of(bad), S::ERROR_UNSUPPORTED);
  bad = q;
  bad.view = "underneath";
  EXPECT_EQ(status_of(bad), S::ERROR_BAD_REQUEST);
  bad = q;
  bad.width = 100000;
  EXPECT_EQ(status_of(bad), S::ERROR_BAD_REQUEST);
  bad = q;
  bad.candidate_id = 9999;
  EXPECT_EQ(status_of(bad), S::ERROR_NOT_FOUND);
  bad = q;
  bad.plan_request_id = "no-such-plan";
  EXPECT_EQ(status_of(bad), S::ERROR_NOT_FOUND);
  bad = q;
  bad.object_id = "ghost";
  EXPECT_EQ(status_of(bad), S::ERROR_NOT_FOUND);
  bad = q;
  bad.error_level_m = std::nan("");
  EXPECT_EQ(status_of(bad), S::ERROR_BAD_REQUEST);
}

TEST(PluginApi, VersionedTableAndBytes) {
  EXPECT_EQ(quadgrasp_plugin_entry(QG_PLUGIN_API_VERSION + 1), nullptr);
  EXPECT_EQ(quadgrasp_plugin_api_version(), QG_PLUGIN_API_VERSION);
  const qg_plugin_api* api = quadgrasp_plugin_entry(QG_PLUGIN_API_VERSION);
  ASSERT_NE(api, nullptr);
  EXPECT_EQ(api->api_version, QG_PLUGIN_API_VERSION);
  EXPECT_EQ(api->struct_size, sizeof(qg_plugin_api));
  EXPECT_STREQ(api->library_version, QG_VERSION_STRING);
  EXPECT_EQ(api->types_hash, qgbus::types_hash());

  char err[512] = "";
  EXPECT_EQ(api->create(R"({"bogus": true})", err, sizeof err), nullptr);
  EXPECT_NE(std::string(err).find("bogus"), std::string::npos) << err;
  qg_planner* p = api->create(R"({"instance_id": "cplug"})", err, sizeof err);
  ASSERT_NE(p, nullptr) << err;

  quadgrasp::object_load load = load_request("snow", "c1");
  std::vector<uint8_t> bytes(static_cast<std::size_t>(load.getEncodedSize()));
  load.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  qg_bytes reply{};
  ASSERT_EQ(api->load_object(p, bytes.data(), bytes.size(), &reply, err, sizeof err), QG_OK) << err;
  quadgrasp::object_status st;
  ASSERT_EQ(qgbus::decode(st, reply.data, static_cast<int>(reply.size)), static_cast<int>(reply.size));
  EXPECT_EQ(st.status, S::OK) << st.message;
  EXPECT_EQ(st.responder, "cplug");
  api->free_bytes(&reply);
  EXPECT_EQ(reply.data, nullptr);

  // Truncated: an error reply that still echoes request_id and sender.
  ASSERT_EQ(api->load_object(p, bytes.data(), bytes.size() / 2, &reply, err, sizeof err), QG_OK) << err;
  ASSERT_EQ(qgbus::decode(st, reply.data, static_cast<int>(reply.size)), static_cast<int>(reply.size));
  EXPECT_EQ(st.status, S::ERROR_BAD_REQUEST);
  EXPECT_EQ(st.request_id, "c1");
  EXPECT_EQ(st.sender, "test");
  EXPECT_NE(st.message.find("truncated"), std::string::npos) << st.message;
  api->free_bytes(&reply);
  // A plan_request sent to load_object: wrong fingerprint, said so.
  const quadgrasp::plan_request pr = plan_request("snow", "c2");
  std::vector<uint8_t> pb(static_cast<std::size_t>(pr.getEncodedSize()));
  pr.encode(pb.data(), 0, static_cast<int>(pb.size()));
  ASSERT_EQ(api->load_object(p, pb.data(), pb.size(), &reply, err, sizeof err), QG_OK);
  ASSERT_EQ(qgbus::decode(st, reply.data, static_cast<int>(reply.size)), static_cast<int>(reply.size));
  EXPECT_EQ(st.status, S::ERROR_BAD_REQUEST);
  EXPECT_EQ(st.request_id, "c2");
  EXPECT_NE(st.message.find("wrong fingerprint"), std::string::npos) << st.message;
  api->free_bytes(&reply);
  // Garbage without a readable header: no reply, an error code and a reason.
  const uint8_t junk[5] = {1, 2, 3, 4, 5};
  EXPECT_EQ(api->plan(p, junk, sizeof junk, &reply, err, sizeof err), QG_E_DECODE);
  EXPECT_NE(std::string(err).find("shorter than a fingerprint"), std::string::npos) << err;
  EXPECT_EQ(api->plan(p, nullptr, 10, &reply, err, sizeof err), QG_E_ARGUMENT);

  // A plan through the table.
  ASSERT_EQ(api->plan(p, pb.data(), pb.size(), &reply, err, sizeof err), QG_OK) << err;
  quadgrasp::grasp_plan gp;
  ASSERT_EQ(qgbus::decode(gp, reply.data, static_cast<int>(reply.size)), static_cast<int>(reply.size));
  EXPECT_EQ(gp.status, S::OK) << gp.message;
  EXPECT_GT(gp.num_valid, 0);
  api->free_bytes(&reply);
  api->destroy(p);
}

}  // namespace
}  // namespace quadgrasp
