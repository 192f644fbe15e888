// Helpers for a process that serves requests on the quadgrasp bus (the planner daemon, the
// simulator, a real driver): time stamps, encoding, the retry-tolerant content hash, and the
// multicast guard (docs/bus.md: UDP multicast stays inside a private network namespace unless
// the operator says otherwise). Header-only; POSIX.
#pragma once

#include <ifaddrs.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <set>
#include <string>
#include <vector>

namespace qgbus {

/// Microseconds since the Unix epoch (the messages' utime).
inline int64_t now_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch()).count();
}

/// The LCM encoding of a message.
template <class Msg>
std::vector<uint8_t> encode(const Msg& m) {
  std::vector<uint8_t> out(static_cast<std::size_t>(m.getEncodedSize()));
  m.encode(out.data(), 0, static_cast<int>(out.size()));
  return out;
}

/// Hash of an encoded request ignoring its utime (bytes 8..15, after the fingerprint): a retry
/// may carry a new time stamp and is still the same request.
inline std::size_t content_hash(const std::vector<uint8_t>& b) {
  std::string s(reinterpret_cast<const char*>(b.data()), b.size());
  if (s.size() >= 16) s.replace(8, 8, 8, '\0');
  return std::hash<std::string>{}(s);
}

/// Interfaces of this network namespace other than lo (multicast could leave the host there).
inline std::vector<std::string> outside_interfaces() {
  std::set<std::string> names;
  ifaddrs* ifa = nullptr;
  if (getifaddrs(&ifa) == 0) {
    for (ifaddrs* p = ifa; p; p = p->ifa_next)
      if (p->ifa_name && std::strcmp(p->ifa_name, "lo") != 0) names.insert(p->ifa_name);
    freeifaddrs(ifa);
  }
  // getifaddrs lists interfaces with addresses; /proc/self/net/dev lists all of them.
  if (FILE* f = std::fopen("/proc/self/net/dev", "r")) {
    char line[512];
    int n = 0;
    while (std::fgets(line, sizeof line, f)) {
      if (++n <= 2) continue;
      std::string l(line);
      const auto colon = l.find(':');
      if (colon == std::string::npos) continue;
      std::string name = l.substr(0, colon);
      name.erase(0, name.find_first_not_of(' '));
      if (name != "lo") names.insert(name);
    }
    std::fclose(f);
  }
  return {names.begin(), names.end()};
}

/// "" when `url` may be opened here; else why not (UDP multicast, LCM's default included, in
/// a namespace with interfaces besides lo), with what to do instead.
inline std::string multicast_refusal(const std::string& url, const std::string& allow_flag) {
  const bool udpm = url.empty() || url.rfind("udpm://", 0) == 0;
  if (!udpm) return "";
  const auto ifs = outside_interfaces();
  if (ifs.empty()) return "";
  std::string names;
  for (const auto& n : ifs) names += (names.empty() ? "" : ", ") + n;
  return "refusing UDP multicast (" + (url.empty() ? std::string("LCM's default URL") : url) +
         ") in a network namespace with interfaces besides lo (" + names +
         "): run inside scripts/privbus, use --lcm-url memq:// or file://, or pass " + allow_flag +
         " on a robot's own network";
}

/// The command-line options every bus process takes (the planner daemon, the simulator):
/// --lcm-url, --allow-network, --instance-id, --channel-prefix/-suffix, --model-root (repeatable),
/// --max-triangles, --queue, --heartbeat-period, -q/--quiet.
struct ProcessOptions {
  std::string url, instance_id, prefix, suffix;
  std::vector<std::string> roots;
  long long max_triangles = 300000;
  std::size_t queue = 8;
  double period = 1.0;
  bool quiet = false;
  bool allow_network = false;
};

/// Parses argv into `o`: the common options here, any other one through
/// `extra(option, value)` (value() reads the option's argument), which returns false when it
/// does not know the option. `fail(message)` must not return. The url starts as
/// $LCM_DEFAULT_URL. Returns false when -h/--help was given (print the usage and exit 0).
template <class Fail, class Extra>
bool parse_process_options(int argc, char** argv, ProcessOptions& o, long long max_triangles_limit,
                           std::size_t queue_limit, Fail fail, Extra extra) {
  if (const char* u = std::getenv("LCM_DEFAULT_URL")) o.url = u;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) fail(a + " needs a value");
      return argv[++i];
    };
    auto integer = [&](long long lo, long long hi) {
      const std::string v = value();
      char* end = nullptr;
      const double x = std::strtod(v.c_str(), &end);
      if (v.empty() || *end || !std::isfinite(x) || x < lo || x > hi || x != std::floor(x))
        fail(a + " must be an integer in " + std::to_string(lo) + ".." + std::to_string(hi) + ", got '" + v + "'");
      return static_cast<long long>(x);
    };
    if (a == "-h" || a == "--help") return false;
    if (a == "--lcm-url") o.url = value();
    else if (a == "--allow-network") o.allow_network = true;
    else if (a == "--instance-id") o.instance_id = value();
    else if (a == "--channel-prefix") o.prefix = value();
    else if (a == "--channel-suffix") o.suffix = value();
    else if (a == "--model-root") o.roots.push_back(value());
    else if (a == "--max-triangles") o.max_triangles = integer(1, max_triangles_limit);
    else if (a == "--queue") o.queue = static_cast<std::size_t>(integer(1, static_cast<long long>(queue_limit)));
    else if (a == "--heartbeat-period") {
      const std::string v = value();
      char* end = nullptr;
      o.period = std::strtod(v.c_str(), &end);
      if (v.empty() || *end || !(o.period >= 0.05 && o.period <= 60))
        fail("--heartbeat-period must be in 0.05..60 s, got '" + v + "'");
    } else if (a == "-q" || a == "--quiet") o.quiet = true;
    else if (!extra(a, value)) fail("unknown option '" + a + "'");
  }
  return true;
}

/// After parsing: the instance id defaults to <role>-<host>-<pid>, the channel prefix and
/// suffix to $QG_CHANNEL_PREFIX / $QG_CHANNEL_SUFFIX and must be UPPER_SNAKE, and UDP multicast
/// is refused outside a private namespace unless --allow-network (multicast_refusal).
template <class Fail>
void finish_process_options(ProcessOptions& o, const std::string& role, Fail fail) {
  if (o.instance_id.empty()) {
    char host[256] = "";
    gethostname(host, sizeof host - 1);
    o.instance_id = role + "-" + host + "-" + std::to_string(getpid());
  }
  if (o.prefix.empty())
    if (const char* p = std::getenv("QG_CHANNEL_PREFIX")) o.prefix = p;
  if (o.suffix.empty())
    if (const char* s = std::getenv("QG_CHANNEL_SUFFIX")) o.suffix = s;
  auto upper_snake = [](const std::string& s) {
    for (char c : s)
      if (!((c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_')) return false;
    return true;
  };
  if (!upper_snake(o.prefix) || !upper_snake(o.suffix)) fail("channel prefix/suffix must be UPPER_SNAKE ([A-Z0-9_])");
  if (!o.allow_network) {
    const std::string refusal = multicast_refusal(o.url, "--allow-network");
    if (!refusal.empty()) fail(refusal);
  }
}

/// SIGINT and SIGTERM call `on_stop` (which should only set a flag: the process then stops
/// cleanly); SIGPIPE is ignored.
inline void install_stop_handlers(void (*on_stop)(int)) {
  struct sigaction sa {};
  sa.sa_handler = on_stop;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  ::signal(SIGPIPE, SIG_IGN);
}

}  // namespace qgbus
