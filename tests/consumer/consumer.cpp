// Uses an installed quadgrasp: the C++ API plans a bundled object, and the C entry point is
// opened with dlopen as a Choreonoid-style host would. Prints one line per check; exit 0 when
// every check holds.
#include <dlfcn.h>

#include <cstdio>
#include <string>
#include <vector>

#include "mesh/mesh.hpp"
#include "planner/planner.hpp"
#include <quadgrasp/plugin.h>
#include <qgbus.hpp>

int main() {
  int failures = 0;
  auto check = [&](bool ok, const std::string& what) {
    std::printf("%s %s\n", ok ? "ok  " : "FAIL", what.c_str());
    if (!ok) ++failures;
  };
  // The C++ API.
  const quadgrasp::Mesh mesh = quadgrasp::load_mesh(std::string(QG_MODELS) + "/objects/salt_shaker.ply");
  quadgrasp::Planner planner;
  quadgrasp::PlanRequest req;
  req.mesh = &mesh;
  req.settings.error_levels = {1e-3};
  const quadgrasp::PlanResult r = planner.plan(req);
  check(r.valid > 0, "C++ API: salt shaker plan has " + std::to_string(r.valid) + " valid candidates");

  // The C entry point, by path.
  void* lib = dlopen(QG_PLUGIN, RTLD_NOW | RTLD_LOCAL);
  check(lib != nullptr, std::string("dlopen ") + QG_PLUGIN);
  if (!lib) return 1;
  auto entry = reinterpret_cast<qg_plugin_entry_fn>(dlsym(lib, QG_PLUGIN_ENTRY_SYMBOL));
  check(entry != nullptr, "entry point found");
  const qg_plugin_api* api = entry ? entry(QG_PLUGIN_API_VERSION) : nullptr;
  check(api != nullptr && api->types_hash == qgbus::types_hash(), "API table of version 1, same message types");
  if (!api) return 1;
  check(entry(QG_PLUGIN_API_VERSION + 7) == nullptr, "another API version is refused");
  char err[256] = "";
  qg_planner* p = api->create(("{\"model_roots\": [\"" + std::string(QG_MODELS) + "\"]}").c_str(), err, sizeof err);
  check(p != nullptr, std::string("create: ") + err);
  if (!p) return 1;
  quadgrasp::object_load load{};
  load.request_id = "consumer-1";
  load.sender = "consumer";
  load.object_id = "salt";
  load.uri = "objects/salt_shaker.ply";
  std::vector<uint8_t> b(static_cast<size_t>(load.getEncodedSize()));
  load.encode(b.data(), 0, static_cast<int>(b.size()));
  qg_bytes reply{};
  const int rc = api->load_object(p, b.data(), b.size(), &reply, err, sizeof err);
  quadgrasp::object_status st{};
  const bool decoded = rc == QG_OK && qgbus::decode(st, reply.data, static_cast<int>(reply.size)) > 0;
  check(decoded && st.status == 0 && st.request_id == "consumer-1", "load_object by URI: " + st.message);
  api->free_bytes(&reply);
  api->destroy(p);
  dlclose(lib);
  return failures == 0 ? 0 : 1;
}
