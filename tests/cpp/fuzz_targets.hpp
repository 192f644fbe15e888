// The project's fuzz targets (issue 17, item 2): each a reader of hostile input with its seed
// corpus from the bundled files, and the one rule that it may refuse an input only with a typed
// error (std::invalid_argument or std::runtime_error, which GripperError, ArmError,
// PhysicsConfigError, ServiceConfigError, MeshError, PlanError and Refusal derive from). Two
// engines drive them: qg_fuzz_readers (a mutation fuzzer, built with the project; the test
// command runs it) and qg_libfuzz (libFuzzer, coverage-guided, built with clang by scripts/fuzz).
// Regression inputs (what a fuzzer once crashed on) live in tests/fuzz_corpus/<target>/ and both
// engines run them first.
//   gripper   parse_gripper (models/gripper.json)
//   arm       load_arm (models/pa10.json)
//   physics   load_physics_config (sim/config/physics.json)
//   service   ServiceConfig::from_json (a full config)
//   messages  every bus type's decode, then settings_from_message and mesh_from_message on what
//             decodes
//   header    check_mesh_header on a PLY, binary STL or OFF header (the first byte picks which)
#pragma once

#include "gripper/gripper.hpp"
#include "mesh/mesh.hpp"
#include "physics_config.hpp"
#include "qg_fill.hpp"
#include "reach/pa10.hpp"
#include "service/service.hpp"

#include <quadgrasp/arm_state.hpp>
#include <quadgrasp/execute_request.hpp>
#include <quadgrasp/grasp_plan.hpp>
#include <quadgrasp/object_load.hpp>
#include <quadgrasp/plan_request.hpp>
#include <quadgrasp/snapshot_request.hpp>
#include <quadgrasp/trial_result.hpp>
#include <qgbus.hpp>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

namespace qgfuzz {

inline std::string read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

template <class T>
std::string encoded(int seed) {
  T m{};
  qgtest::Filler f(seed);
  qgtest::fill(m, f);
  std::string s(static_cast<std::size_t>(m.getEncodedSize()), '\0');
  m.encode(s.data(), 0, static_cast<int>(s.size()));
  return s;
}

// As the daemons decode (qgbus::decode: the generated decode() throws std::length_error on a
// hostile string length; the wrapper turns that into a failed decode).
template <class T>
bool decodes(const std::string& s, T* out) {
  return qgbus::decode(*out, s.data(), static_cast<int>(s.size())) >= 0;
}

struct Target {
  std::string name;
  std::vector<std::string> seeds;
  std::function<void(const std::string&)> body;
};

/// The targets, their seeds read from the source tree `src`; `tmp` is a file name prefix the
/// file-reading targets write their input to.
inline std::vector<Target> targets(const std::string& src, const std::string& tmp) {
  std::vector<Target> t;
  t.push_back({"gripper", {read(src + "/models/gripper.json")},
               [](const std::string& s) { (void)quadgrasp::parse_gripper(s, "fuzz"); }});
  t.push_back({"arm", {read(src + "/models/pa10.json")}, [tmp](const std::string& s) {
                 std::ofstream(tmp + ".json", std::ios::binary | std::ios::trunc) << s;
                 (void)quadgrasp::load_arm(tmp + ".json");
               }});
  t.push_back({"physics", {read(src + "/sim/config/physics.json")}, [tmp](const std::string& s) {
                 std::ofstream(tmp + ".json", std::ios::binary | std::ios::trunc) << s;
                 (void)quadgrasp::sim::load_physics_config(tmp + ".json");
               }});
  t.push_back({"service",
               {"{\"instance_id\": \"p\", \"model_roots\": [\"" + src + "/models\"], \"gripper_file\": \"\", "
                "\"max_triangles\": 20000, \"max_objects\": 4}"},
               [](const std::string& s) { (void)quadgrasp::ServiceConfig::from_json(s); }});
  t.push_back({"messages",
               {encoded<quadgrasp::plan_request>(3), encoded<quadgrasp::object_load>(4),
                encoded<quadgrasp::execute_request>(5), encoded<quadgrasp::snapshot_request>(6),
                encoded<quadgrasp::grasp_plan>(7), encoded<quadgrasp::trial_result>(8),
                encoded<quadgrasp::arm_state>(9)},
               [](const std::string& s) {
                 quadgrasp::plan_request pr{};
                 if (decodes(s, &pr)) (void)quadgrasp::settings_from_message(pr.settings, quadgrasp::PlannerSettings{});
                 quadgrasp::execute_request er{};
                 if (decodes(s, &er)) (void)quadgrasp::settings_from_message(er.settings, quadgrasp::PlannerSettings{});
                 quadgrasp::object_load ol{};
                 if (decodes(s, &ol) && ol.mesh.num_triangles < 5000)
                   (void)quadgrasp::mesh_from_message(
                       quadgrasp::MeshSource{"", &ol.mesh, ol.scale, ol.units, ol.up_axis}, {}, 5000);
                 quadgrasp::snapshot_request sr{};
                 (void)decodes(s, &sr);
                 quadgrasp::grasp_plan gp{};
                 (void)decodes(s, &gp);
                 quadgrasp::trial_result tr{};
                 (void)decodes(s, &tr);
                 quadgrasp::arm_state as{};
                 (void)decodes(s, &as);
               }});
  // A header: byte 0 picks the format (its extension), the rest is the file.
  std::string stl(84 + 50, '\0');
  stl[80] = 1;
  t.push_back({"header",
               {"p" + read(src + "/models/objects/duck.ply").substr(0, 600), "s" + stl,
                "o" + std::string("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")},
               [tmp](const std::string& s) {
                 if (s.empty()) return;
                 const char* ext[] = {".ply", ".stl", ".off"};
                 const std::string path = tmp + ext[static_cast<unsigned char>(s[0]) % 3];
                 std::ofstream(path, std::ios::binary | std::ios::trunc) << s.substr(1);
                 quadgrasp::check_mesh_header(path, 20000);
               }});
  return t;
}

/// The regression inputs of a target (tests/fuzz_corpus/<name>/*, sorted by name).
inline std::vector<std::string> regressions(const std::string& src, const std::string& name) {
  namespace fs = std::filesystem;
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(src + "/tests/fuzz_corpus/" + name, ec))
    if (e.is_regular_file()) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  std::vector<std::string> out;
  for (const auto& f : files) out.push_back(read(f.string()));
  return out;
}

}  // namespace qgfuzz
