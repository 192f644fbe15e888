// qg_bus_probe: a small LCM peer for the cross-process tests (tests/python/test_bus_crossprocess.py).
//
//   qg_bus_probe publish --type TYPE [--channel CH] [--count N] [--interval-ms MS]
//                        [--triangles T] [--sender S] [--seed K] [--fill]
//       Publish N messages. heartbeat: real values (role "sim", this pid, hostname, types_hash);
//       object_load with --triangles T: an inline mesh of T triangles and T/2+2 vertices with
//       xyz[k] = k*1e-3 + seq and indices[k] = k % V (seq = 0..N-1, request_id "probe-<seq>");
//       any other type (and any type with --fill): every field filled with non-default values
//       (tests/common/qg_fill.hpp, seed K + seq).
//   qg_bus_probe echo --type TYPE --in CH_A --out CH_B [--count N] [--timeout-ms MS] [--set-sender S]
//       Receive TYPE on CH_A, set its `sender` (heartbeat: `instance_id`) to S and republish on
//       CH_B; exit 0 after N messages, 3 on timeout. Undecodable messages are counted, reported
//       on stderr and skipped (the probe never dies on a bad message). Prints "READY" on stdout
//       once subscribed.
//   qg_bus_probe types-hash      print qgbus::types_hash()
//   qg_bus_probe sizes           print the encoded size of each type's filled message
//
// Common: --lcm-url URL (default: LCM_DEFAULT_URL). UDP multicast (udpm://, or no URL) is
// refused outside a private network namespace (any interface besides lo) unless
// --allow-host-network is given: this machine's multicast route leaves the host.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include <qgbus.hpp>

#include "qg_fill.hpp"

namespace {

struct Options {
  std::string mode, type, channel, in, out, sender = "qg_bus_probe", set_sender = "qg_bus_probe_echo";
  std::string url;
  int count = 1, interval_ms = 20, timeout_ms = 5000, seed = 1;
  long triangles = -1;
  bool allow_host_network = false;
  bool fill = false;
};

[[noreturn]] void usage(const std::string& why) {
  std::fprintf(stderr,
               "qg_bus_probe: %s\n"
               "usage: qg_bus_probe publish --type TYPE [--channel CH] [--count N] [--interval-ms MS]\n"
               "                    [--triangles T] [--sender S] [--seed K] [--fill]\n"
               "       qg_bus_probe echo --type TYPE --in CH_A --out CH_B [--count N] [--timeout-ms MS]\n"
               "                    [--set-sender S]\n"
               "       qg_bus_probe types-hash | sizes\n"
               "common: [--lcm-url URL] [--allow-host-network]\n",
               why.c_str());
  std::exit(2);
}

Options parse(int argc, char** argv) {
  Options o;
  if (argc < 2) usage("missing mode");
  o.mode = argv[1];
  for (int i = 2; i < argc; ++i) {
    std::string a = argv[i];
    auto val = [&]() -> std::string {
      if (i + 1 >= argc) usage("missing value for " + a);
      return argv[++i];
    };
    auto num = [&]() -> long {
      std::string v = val();
      char* end = nullptr;
      long x = std::strtol(v.c_str(), &end, 10);
      if (v.empty() || *end) usage("not a number for " + a + ": " + v);
      return x;
    };
    if (a == "--type") o.type = val();
    else if (a == "--channel") o.channel = val();
    else if (a == "--in") o.in = val();
    else if (a == "--out") o.out = val();
    else if (a == "--sender") o.sender = val();
    else if (a == "--set-sender") o.set_sender = val();
    else if (a == "--lcm-url") o.url = val();
    else if (a == "--count") o.count = static_cast<int>(num());
    else if (a == "--interval-ms") o.interval_ms = static_cast<int>(num());
    else if (a == "--timeout-ms") o.timeout_ms = static_cast<int>(num());
    else if (a == "--seed") o.seed = static_cast<int>(num());
    else if (a == "--triangles") o.triangles = num();
    else if (a == "--allow-host-network") o.allow_host_network = true;
    else if (a == "--fill") o.fill = true;
    else usage("unknown option " + a);
  }
  return o;
}

// Interfaces of this process's network namespace (/proc/self/net/dev is per namespace;
// /sys/class/net is not).
std::vector<std::string> net_interfaces() {
  std::vector<std::string> names;
  std::ifstream f("/proc/self/net/dev");
  std::string line;
  int n = 0;
  while (std::getline(f, line)) {
    if (n++ < 2) continue;
    auto colon = line.find(':');
    if (colon == std::string::npos) continue;
    std::string name = line.substr(0, colon);
    name.erase(0, name.find_first_not_of(' '));
    names.push_back(name);
  }
  return names;
}

bool multicast_is_safe(const std::string& url) {
  const bool udpm = url.empty() || url.rfind("udpm://", 0) == 0;
  if (!udpm) return true;
  const auto ifs = net_interfaces();
  return ifs.size() == 1 && ifs[0] == "lo";
}

std::string effective_url(const Options& o) {
  if (!o.url.empty()) return o.url;
  const char* env = std::getenv("LCM_DEFAULT_URL");
  return env ? env : "";
}

int64_t now_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// ---- per-type operations, looked up by type name ----
struct TypeOps {
  std::function<std::vector<uint8_t>(const Options&, int seq)> make;     // encoded message
  std::function<int(const uint8_t*, int, const std::string&, std::vector<uint8_t>&)> echo;  // decode, change, encode
  std::function<int()> filled_size;
};

template <class T>
std::vector<uint8_t> encode(const T& m) {
  std::vector<uint8_t> buf(m.getEncodedSize());
  m.encode(buf.data(), 0, static_cast<int>(buf.size()));
  return buf;
}

template <class T>
void set_sender(T& m, const std::string& s) { m.sender = s; }
void set_sender(quadgrasp::heartbeat& m, const std::string& s) { m.instance_id = s; }
void set_sender(quadgrasp::grasp_candidate& m, const std::string& s) { m.reason = s; }
void set_sender(quadgrasp::status&, const std::string&) {}
void set_sender(quadgrasp::mesh_data&, const std::string&) {}
void set_sender(quadgrasp::planner_settings&, const std::string&) {}

template <class T>
T filled(const Options& o, int seq) {
  T m{};
  qgtest::Filler f(o.seed + seq);
  qgtest::fill(m, f);
  return m;
}

template <class T>
TypeOps ops() {
  TypeOps t;
  t.make = [](const Options& o, int seq) { return encode(filled<T>(o, seq)); };
  t.echo = [](const uint8_t* data, int len, const std::string& s, std::vector<uint8_t>& out) {
    T m{};
    const int n = qgbus::decode(m, data, len);
    if (n < 0) return n;
    set_sender(m, s);
    out = encode(m);
    return n;
  };
  t.filled_size = []() {
    Options o;
    return filled<T>(o, 0).getEncodedSize();
  };
  return t;
}

quadgrasp::object_load big_object_load(const Options& o, int seq) {
  quadgrasp::object_load m{};
  m.utime = now_us();
  m.request_id = "probe-" + std::to_string(seq);
  m.sender = o.sender;
  m.target = "";
  m.object_id = "probe_obj";
  m.name = "probe mesh";
  m.uri = "";
  const long t = o.triangles;
  const long v = t / 2 + 2;
  m.mesh.utime = m.utime;
  m.mesh.num_vertices = static_cast<int32_t>(v);
  m.mesh.num_coords = static_cast<int32_t>(3 * v);
  m.mesh.xyz.resize(3 * v);
  for (long k = 0; k < 3 * v; ++k) m.mesh.xyz[k] = static_cast<double>(k) * 1e-3 + seq;
  m.mesh.num_triangles = static_cast<int32_t>(t);
  m.mesh.num_indices = static_cast<int32_t>(3 * t);
  m.mesh.indices.resize(3 * t);
  for (long k = 0; k < 3 * t; ++k) m.mesh.indices[k] = static_cast<int32_t>(k % v);
  m.scale = 1.0;
  m.units = quadgrasp::object_load::UNITS_M;
  m.mass_kg = 0.25;
  m.density_kg_m3 = 1000.0;
  m.friction = 0.5;
  m.replace = 1;
  return m;
}

quadgrasp::heartbeat real_heartbeat(const Options& o, int seq, double uptime) {
  quadgrasp::heartbeat m{};
  m.utime = now_us();
  m.role = "sim";
  m.instance_id = o.sender;
  m.version = "0.1.0";
  m.types_hash = qgbus::types_hash();
  char host[256] = {0};
  gethostname(host, sizeof(host) - 1);
  m.hostname = host;
  m.pid = static_cast<int32_t>(getpid());
  m.uptime_s = uptime;
  m.period_s = o.interval_ms / 1000.0;
  m.queue_length = seq;
  m.busy = seq % 2;
  m.current_request_id = seq % 2 ? "req-" + std::to_string(seq) : "";
  m.requests_done = seq;
  m.requests_failed = 0;
  m.objects_loaded = 0;
  return m;
}

std::map<std::string, TypeOps> registry() {
  using namespace quadgrasp;
  return {
      {"status", ops<status>()},
      {"mesh_data", ops<mesh_data>()},
      {"object_load", ops<object_load>()},
      {"object_status", ops<object_status>()},
      {"planner_settings", ops<planner_settings>()},
      {"plan_request", ops<plan_request>()},
      {"grasp_candidate", ops<grasp_candidate>()},
      {"grasp_plan", ops<grasp_plan>()},
      {"execute_request", ops<execute_request>()},
      {"execute_status", ops<execute_status>()},
      {"trial_result", ops<trial_result>()},
      {"arm_state", ops<arm_state>()},
      {"snapshot_request", ops<snapshot_request>()},
      {"snapshot", ops<snapshot>()},
      {"heartbeat", ops<heartbeat>()},
  };
}

std::unique_ptr<lcm::LCM> open_bus(const Options& o) {
  const std::string url = effective_url(o);
  if (!o.allow_host_network && !multicast_is_safe(url)) {
    std::fprintf(stderr,
                 "qg_bus_probe: refusing UDP multicast (%s) outside a private network namespace; "
                 "run through scripts/privbus, or use memq:// / file://\n",
                 url.empty() ? "default udpm" : url.c_str());
    std::exit(4);
  }
  auto lc = std::make_unique<lcm::LCM>(o.url);
  if (!lc->good()) {
    std::fprintf(stderr, "qg_bus_probe: cannot open LCM (%s)\n", url.c_str());
    std::exit(5);
  }
  return lc;
}

int run_publish(const Options& o, const std::map<std::string, TypeOps>& reg) {
  auto it = reg.find(o.type);
  if (it == reg.end()) usage("unknown type " + o.type);
  if (o.channel.empty()) usage("publish needs --channel");
  auto lc = open_bus(o);
  const auto t0 = std::chrono::steady_clock::now();
  for (int seq = 0; seq < o.count; ++seq) {
    std::vector<uint8_t> buf;
    if (o.fill) {
      buf = it->second.make(o, seq);
    } else if (o.type == "heartbeat") {
      const double up = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      buf = encode(real_heartbeat(o, seq, up));
    } else if (o.type == "object_load" && o.triangles >= 0) {
      buf = encode(big_object_load(o, seq));
    } else {
      buf = it->second.make(o, seq);
    }
    if (lc->publish(o.channel, buf.data(), static_cast<unsigned>(buf.size())) != 0) {
      std::fprintf(stderr, "qg_bus_probe: publish of %zu bytes on %s failed\n", buf.size(), o.channel.c_str());
      return 1;
    }
    std::printf("PUBLISHED %d %zu\n", seq, buf.size());
    std::fflush(stdout);
    if (seq + 1 < o.count) std::this_thread::sleep_for(std::chrono::milliseconds(o.interval_ms));
  }
  return 0;
}

int run_echo(const Options& o, const std::map<std::string, TypeOps>& reg) {
  auto it = reg.find(o.type);
  if (it == reg.end()) usage("unknown type " + o.type);
  if (o.in.empty() || o.out.empty()) usage("echo needs --in and --out");
  auto lc = open_bus(o);
  const TypeOps& t = it->second;
  int echoed = 0, bad = 0;
  struct Handler {
    std::function<void(const lcm::ReceiveBuffer*)> fn;
    void on(const lcm::ReceiveBuffer* rb, const std::string&) { fn(rb); }
  } h;
  h.fn = [&](const lcm::ReceiveBuffer* rb) {
    std::vector<uint8_t> out;
    if (t.echo(static_cast<const uint8_t*>(rb->data), static_cast<int>(rb->data_size), o.set_sender, out) < 0) {
      ++bad;
      std::fprintf(stderr, "qg_bus_probe: undecodable %s message (%u bytes) on %s, skipped\n",
                   o.type.c_str(), rb->data_size, o.in.c_str());
      return;
    }
    lc->publish(o.out, out.data(), static_cast<unsigned>(out.size()));
    ++echoed;
    std::printf("ECHOED %d %zu\n", echoed, out.size());
    std::fflush(stdout);
  };
  lc->subscribe(o.in, &Handler::on, &h);
  std::printf("READY\n");
  std::fflush(stdout);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(o.timeout_ms);
  while (echoed < o.count) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()).count();
    if (left <= 0) {
      std::fprintf(stderr, "qg_bus_probe: timeout after %d ms: echoed %d of %d (%d undecodable)\n",
                   o.timeout_ms, echoed, o.count, bad);
      return 3;
    }
    lc->handleTimeout(static_cast<int>(left < 100 ? left : 100));
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse(argc, argv);
  const auto reg = registry();
  if (o.mode == "publish") return run_publish(o, reg);
  if (o.mode == "echo") return run_echo(o, reg);
  if (o.mode == "types-hash") {
    std::printf("%lld\n", static_cast<long long>(qgbus::types_hash()));
    return 0;
  }
  if (o.mode == "sizes") {
    for (const auto& [name, t] : reg) std::printf("%s %d\n", name.c_str(), t.filled_size());
    return 0;
  }
  usage("unknown mode " + o.mode);
}
