// Helpers for a process that serves requests on the quadgrasp bus (the planner daemon, the
// simulator, a real driver): time stamps, encoding, the retry-tolerant content hash, and the
// multicast guard (docs/bus.md: UDP multicast stays inside a private network namespace unless
// the operator says otherwise). Header-only; POSIX.
#pragma once

#include <ifaddrs.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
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

}  // namespace qgbus
