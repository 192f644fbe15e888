// qg_libfuzz: libFuzzer (coverage-guided) over the project's fuzz targets (fuzz_targets.hpp).
// Built with clang by scripts/fuzz (not by the project's build: the test command runs the same
// targets under the mutation engine, qg_fuzz_readers). The target is QG_FUZZ_TARGET; the seed
// corpus is written by scripts/fuzz from the same targets (qg_fuzz_readers --seeds DIR). A typed
// refusal returns; any other exception aborts, which libFuzzer reports as a crash with its input.
#include "fuzz_targets.hpp"

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <unistd.h>

namespace {
const qgfuzz::Target* g_target = nullptr;
}

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  static std::vector<qgfuzz::Target> all = qgfuzz::targets(QG_SOURCE_DIR, "qg_libfuzz_input." + std::to_string(getpid()));
  const char* want = std::getenv("QG_FUZZ_TARGET");
  for (const qgfuzz::Target& t : all)
    if (want && t.name == want) g_target = &t;
  if (!g_target) {
    std::fprintf(stderr, "qg_libfuzz: set QG_FUZZ_TARGET to one of gripper, arm, physics, service, messages, header\n");
    std::exit(2);
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string input(reinterpret_cast<const char*>(data), size);
  try {
    g_target->body(input);
  } catch (const std::invalid_argument&) {
  } catch (const std::runtime_error&) {
  } catch (const std::exception& e) {
    std::fprintf(stderr, "qg_libfuzz: %s: an unexpected exception: %s\n", g_target->name.c_str(), e.what());
    std::abort();
  }
  return 0;
}
