// qg_fuzz_readers [SECONDS_PER_TARGET] [SEED] [TARGET] | --seeds DIR: the mutation engine (issue 17, item 2)
// over the project's fuzz targets (fuzz_targets.hpp: the config readers, the bus decoders and the
// checks behind them, the mesh header check), each fed from its seed corpus after its regression
// inputs (tests/fuzz_corpus/<target>/). Mutations: byte flips, inserted and deleted runs,
// truncation, splices of JSON tokens and extreme numbers. An exception other than a typed
// refusal, a crash or a hang fails (exit 1 with the input saved to qg_fuzz_crash.bin). Prints per
// target the executions and the outcomes. scripts/fuzz runs it longer, and libFuzzer over the
// same targets; CTest fuzz_readers runs each target for 3 s.
#include "fuzz_targets.hpp"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <random>
#include <string>
#include <vector>

namespace {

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

// Runs `body` on the regression inputs, then on mutants of the seeds for `seconds`; a typed
// refusal counts as refused, any other exception fails.
Outcome fuzz(const std::string& target, const std::vector<std::string>& seeds, double seconds, std::uint64_t seed,
             const std::vector<std::string>& regressions, const std::function<void(const std::string&)>& body) {
  Mutator m(seed);
  Outcome o;
  const auto one = [&](const std::string& input) {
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
  };
  for (const std::string& r : regressions) one(r);
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    for (int k = 0; k < 64; ++k) one(m(seeds[m.below(seeds.size())]));
  }
  std::printf("  %-10s %8ld runs (%zu regression inputs first): %ld accepted, %ld refused with a typed error\n",
              target.c_str(), o.runs, regressions.size(), o.accepted, o.refused);
  return o;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 3 && std::string(argv[1]) == "--seeds") {
    // The seed corpus for libFuzzer (scripts/fuzz): DIR/<target>/seed-N and regression-N.
    namespace fs = std::filesystem;
    for (const qgfuzz::Target& t : qgfuzz::targets(QG_SOURCE_DIR, "qg_fuzz_input")) {
      const fs::path dir = fs::path(argv[2]) / t.name;
      fs::create_directories(dir);
      for (std::size_t i = 0; i < t.seeds.size(); ++i)
        std::ofstream(dir / ("seed-" + std::to_string(i)), std::ios::binary) << t.seeds[i];
      const std::vector<std::string> reg = qgfuzz::regressions(QG_SOURCE_DIR, t.name);
      for (std::size_t i = 0; i < reg.size(); ++i)
        std::ofstream(dir / ("regression-" + std::to_string(i)), std::ios::binary) << reg[i];
    }
    return 0;
  }
  const double seconds = argc > 1 ? std::atof(argv[1]) : 3.0;
  const std::uint64_t seed = argc > 2 ? std::strtoull(argv[2], nullptr, 10) : 1;
  const std::string only = argc > 3 ? argv[3] : "";  // one target (to run them side by side)
  auto want = [&](const char* t) { return only.empty() || only == t; };
  if (!(seconds > 0)) {
    std::fprintf(stderr, "usage: qg_fuzz_readers [SECONDS_PER_TARGET > 0] [SEED] [TARGET]\n");
    return 2;
  }
  const std::string src = QG_SOURCE_DIR;
  std::printf("qg_fuzz_readers: %.0f s per target, seed %llu\n", seconds, static_cast<unsigned long long>(seed));
  const std::string tmp = "qg_fuzz_input" + only;
  const std::vector<qgfuzz::Target> all = qgfuzz::targets(src, tmp);
  if (!only.empty() && std::none_of(all.begin(), all.end(), [&](const qgfuzz::Target& t) { return t.name == only; })) {
    std::fprintf(stderr, "qg_fuzz_readers: no target \"%s\" (gripper, arm, physics, service, messages, header)\n",
                 only.c_str());
    return 2;
  }
  std::uint64_t k = 0;
  for (const qgfuzz::Target& t : all) {
    ++k;
    if (want(t.name.c_str())) fuzz(t.name, t.seeds, seconds, seed + k, qgfuzz::regressions(src, t.name), t.body);
  }
  for (const char* ext : {".json", ".ply", ".stl", ".off"}) std::remove((tmp + ext).c_str());
  std::printf("qg_fuzz_readers: no crash, no unexpected exception\n");
  return 0;
}
