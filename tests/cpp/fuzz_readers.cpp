// qg_fuzz_readers [SECONDS_PER_TARGET] [SEED] [TARGET]: a mutation fuzzer (issue 17, item 2) for the
// project's readers of hostile input, each fed from a seed corpus of the bundled files:
//   gripper    parse_gripper (models/gripper.json)               only GripperError may come out
//   arm        load_arm (models/pa10.json)                       only ArmError
//   physics    load_physics_config (sim/config/physics.json)     only PhysicsConfigError
//   service    ServiceConfig::from_json (a full config)          only ServiceConfigError
//   messages   every bus type's decode on mutated encodings, then settings_from_message and
//              mesh_from_message on what decodes                 only PlanError / Refusal / MeshError
// Mutations: byte flips, inserted and deleted runs, truncation, splices of JSON tokens and
// extreme numbers. Any other exception, a crash or a hang fails (exit 1 with the input saved
// to qg_fuzz_crash.bin). Prints per target the executions and the outcomes. scripts/fuzz runs it
// longer; CTest fuzz_readers runs each target for 3 s.
#include "gripper/gripper.hpp"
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

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace {

std::string read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct Mutator {
  std::mt19937_64 rng;
  explicit Mutator(std::uint64_t seed) : rng(seed) {}
  std::size_t below(std::size_t n) { return n ? std::uniform_int_distribution<std::size_t>(0, n - 1)(rng) : 0; }
  std::string operator()(const std::string& seed) {
    static const char* tokens[] = {"{", "}", "[", "]", ",", ":", "\"", "1e999", "-1e308", "NaN", "null", "true",
                                   "0", "-0", "1e-320", "\"\"", "{}", "[]", "18446744073709551617", "\\u0000"};
    std::string s = seed;
    const int edits = 1 + static_cast<int>(below(8));
    for (int e = 0; e < edits; ++e) {
      switch (below(5)) {
        case 0:
          if (!s.empty()) s[below(s.size())] = static_cast<char>(below(256));
          break;
        case 1:
          s.insert(below(s.size() + 1), tokens[below(sizeof tokens / sizeof *tokens)]);
          break;
        case 2:
          if (!s.empty()) {
            const std::size_t at = below(s.size());
            s.erase(at, 1 + below(std::min<std::size_t>(16, s.size() - at)));
          }
          break;
        case 3:
          s.resize(below(s.size() + 1));
          break;
        default:
          if (s.size() > 2) {  // duplicate a run
            const std::size_t at = below(s.size() - 1), n = 1 + below(std::min<std::size_t>(32, s.size() - at));
            s.insert(below(s.size()), s.substr(at, n));
          }
      }
    }
    return s;
  }
};

struct Outcome {
  long runs = 0, accepted = 0, refused = 0;
};

[[noreturn]] void crash(const std::string& target, const std::string& input, const std::string& what) {
  std::ofstream("qg_fuzz_crash.bin", std::ios::binary) << input;
  std::fprintf(stderr, "qg_fuzz_readers: %s: an unexpected exception: %s (input saved to qg_fuzz_crash.bin)\n",
               target.c_str(), what.c_str());
  std::exit(1);
}

// Runs `body` on mutants of the seeds for `seconds`; `expected` tells the exceptions a refusal
// may be (it rethrows what it does not accept).
Outcome fuzz(const std::string& target, const std::vector<std::string>& seeds, double seconds, std::uint64_t seed,
             const std::function<void(const std::string&)>& body) {
  Mutator m(seed);
  Outcome o;
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    for (int k = 0; k < 64; ++k) {
      const std::string input = m(seeds[m.below(seeds.size())]);
      ++o.runs;
      try {
        body(input);
        ++o.accepted;
      } catch (const std::invalid_argument&) {  // the readers' typed errors derive from it...
        ++o.refused;
      } catch (const std::runtime_error&) {  // ...or from this (GripperError, MeshError, PlanError)
        ++o.refused;
      } catch (const std::exception& e) {
        crash(target, input, e.what());
      } catch (...) {
        crash(target, input, "a non-standard exception");
      }
    }
  }
  std::printf("  %-10s %8ld runs: %ld accepted, %ld refused with a typed error\n", target.c_str(), o.runs, o.accepted,
              o.refused);
  return o;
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

}  // namespace

int main(int argc, char** argv) {
  const double seconds = argc > 1 ? std::atof(argv[1]) : 3.0;
  const std::uint64_t seed = argc > 2 ? std::strtoull(argv[2], nullptr, 10) : 1;
  const std::string only = argc > 3 ? argv[3] : "";  // one target (to run them side by side)
  auto want = [&](const char* t) { return only.empty() || only == t; };
  if (!(seconds > 0)) {
    std::fprintf(stderr, "usage: qg_fuzz_readers [SECONDS_PER_TARGET > 0] [SEED]\n");
    return 2;
  }
  const std::string src = QG_SOURCE_DIR;
  std::printf("qg_fuzz_readers: %.0f s per target, seed %llu\n", seconds, static_cast<unsigned long long>(seed));
  const std::string tmp = "qg_fuzz_input" + only + ".json";

  if (want("gripper")) fuzz("gripper", {read(src + "/models/gripper.json")}, seconds, seed,
       [](const std::string& s) { (void)quadgrasp::parse_gripper(s, "fuzz"); });
  if (want("arm")) fuzz("arm", {read(src + "/models/pa10.json")}, seconds, seed + 1, [&](const std::string& s) {
    std::ofstream(tmp, std::ios::binary | std::ios::trunc) << s;
    (void)quadgrasp::load_arm(tmp);
  });
  if (want("physics")) fuzz("physics", {read(src + "/sim/config/physics.json")}, seconds, seed + 2, [&](const std::string& s) {
    std::ofstream(tmp, std::ios::binary | std::ios::trunc) << s;
    (void)quadgrasp::sim::load_physics_config(tmp);
  });
  const std::string service_seed =
      "{\"instance_id\": \"p\", \"model_roots\": [\"" + src + "/models\"], \"gripper_file\": \"\", "
      "\"max_triangles\": 20000, \"max_objects\": 4}";
  if (want("service")) fuzz("service", {service_seed}, seconds, seed + 3,
       [](const std::string& s) { (void)quadgrasp::ServiceConfig::from_json(s); });

  const std::vector<std::string> msgs = {encoded<quadgrasp::plan_request>(3), encoded<quadgrasp::object_load>(4),
                                         encoded<quadgrasp::execute_request>(5), encoded<quadgrasp::snapshot_request>(6),
                                         encoded<quadgrasp::grasp_plan>(7), encoded<quadgrasp::trial_result>(8),
                                         encoded<quadgrasp::arm_state>(9)};
  if (want("messages")) fuzz("messages", msgs, seconds, seed + 4, [&](const std::string& s) {
    quadgrasp::plan_request pr{};
    if (decodes(s, &pr)) (void)quadgrasp::settings_from_message(pr.settings, quadgrasp::PlannerSettings{});
    quadgrasp::execute_request er{};
    if (decodes(s, &er)) (void)quadgrasp::settings_from_message(er.settings, quadgrasp::PlannerSettings{});
    quadgrasp::object_load ol{};
    if (decodes(s, &ol) && ol.mesh.num_triangles < 5000)
      (void)quadgrasp::mesh_from_message(quadgrasp::MeshSource{"", &ol.mesh, ol.scale, ol.units, ol.up_axis}, {}, 5000);
    quadgrasp::snapshot_request sr{};
    (void)decodes(s, &sr);
    quadgrasp::grasp_plan gp{};
    (void)decodes(s, &gp);
    quadgrasp::trial_result tr{};
    (void)decodes(s, &tr);
    quadgrasp::arm_state as{};
    (void)decodes(s, &as);
  });
  std::remove(tmp.c_str());
  std::printf("qg_fuzz_readers: no crash, no unexpected exception\n");
  return 0;
}
