// qgbus.hpp: small hand-written helpers around the generated quadgrasp LCM types
// (docs/bus.md): channel names with the configurable prefix/suffix, an exception-safe decode,
// the combined type fingerprint for heartbeats, and the private-bus default URL.
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include <quadgrasp/arm_state.hpp>
#include <quadgrasp/execute_request.hpp>
#include <quadgrasp/execute_status.hpp>
#include <quadgrasp/grasp_candidate.hpp>
#include <quadgrasp/grasp_plan.hpp>
#include <quadgrasp/heartbeat.hpp>
#include <quadgrasp/mesh_data.hpp>
#include <quadgrasp/object_load.hpp>
#include <quadgrasp/object_status.hpp>
#include <quadgrasp/plan_request.hpp>
#include <quadgrasp/planner_settings.hpp>
#include <quadgrasp/snapshot.hpp>
#include <quadgrasp/snapshot_request.hpp>
#include <quadgrasp/status.hpp>
#include <quadgrasp/trial_result.hpp>

namespace qgbus {

// The private bus URL scripts/privbus exports as LCM_DEFAULT_URL (TOOLCHAIN.md).
inline constexpr const char* kPrivbusUrl =
    "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=33554432";

// Base channel names (docs/bus.md). The bus name is prefix + base + suffix.
inline constexpr const char* OBJECT_LOAD = "QG_OBJECT_LOAD";
inline constexpr const char* OBJECT_STATUS = "QG_OBJECT_STATUS";
inline constexpr const char* PLAN_REQUEST = "QG_PLAN_REQUEST";
inline constexpr const char* GRASP_PLAN = "QG_GRASP_PLAN";
inline constexpr const char* SNAPSHOT_REQUEST = "QG_SNAPSHOT_REQUEST";
inline constexpr const char* SNAPSHOT = "QG_SNAPSHOT";
inline constexpr const char* EXECUTE_REQUEST = "QG_EXECUTE_REQUEST";
inline constexpr const char* EXECUTE_STATUS = "QG_EXECUTE_STATUS";
inline constexpr const char* TRIAL_RESULT = "QG_TRIAL_RESULT";
inline constexpr const char* ARM_STATE = "QG_ARM_STATE";
inline constexpr const char* HEARTBEAT = "QG_HEARTBEAT";

// True when s is "" or UPPER_SNAKE characters only ([A-Z0-9_]).
inline bool is_upper_snake(const std::string& s) {
  for (char c : s)
    if (!((c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_')) return false;
  return true;
}

// prefix + base + suffix. Empty prefix/suffix arguments fall back to the environment
// (QG_CHANNEL_PREFIX, QG_CHANNEL_SUFFIX). Characters outside [A-Z0-9_] are rejected by
// callers that check is_upper_snake(); this function does not throw.
inline std::string channel(const std::string& base, std::string prefix = {},
                           std::string suffix = {}) {
  if (prefix.empty()) {
    if (const char* p = std::getenv("QG_CHANNEL_PREFIX")) prefix = p;
  }
  if (suffix.empty()) {
    if (const char* s = std::getenv("QG_CHANNEL_SUFFIX")) suffix = s;
  }
  return prefix + base + suffix;
}

// Decode without ever throwing: the generated decode() can throw std::length_error /
// std::bad_alloc on a corrupted length field. Returns the number of bytes used (== len on
// success) or a negative number on any failure, including trailing bytes.
// (GCC 12 reports a false -Wmaybe-uninitialized inside lcm-gen 1.3.1's decode() once inlined.)
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
template <class T>
int decode(T& msg, const void* buf, int len) noexcept {
  try {
    const int n = msg.decode(buf, 0, len);
    if (n < 0) return n;
    return n == len ? n : -2;
  } catch (...) {
    return -3;
  }
}
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

// The common prefix of every request (docs/bus.md: utime, request_id, sender, target), read
// from raw bytes without trusting the rest: a responder that cannot decode a request (wrong
// fingerprint, truncated, corrupt) can still echo request_id and sender in its error reply.
struct RequestPrefix {
  int64_t fingerprint = 0;
  int64_t utime = 0;
  std::string request_id, sender, target;
  int fields = 0;  // how many of request_id, sender, target could be read (0..3)
};

namespace detail {
inline bool read_lcm_string(const unsigned char* p, int len, int& pos, std::string& out) {
  if (pos + 4 > len) return false;
  const uint32_t n = (uint32_t(p[pos]) << 24) | (uint32_t(p[pos + 1]) << 16) | (uint32_t(p[pos + 2]) << 8) |
                     uint32_t(p[pos + 3]);
  pos += 4;
  // n counts the terminating NUL; strings over 4 KiB are not ids.
  if (n < 1 || n > 4096 || static_cast<int64_t>(pos) + n > len || p[pos + n - 1] != 0) return false;
  out.assign(reinterpret_cast<const char*>(p + pos), n - 1);
  pos += static_cast<int>(n);
  return true;
}
}  // namespace detail

// Fills what it can; returns true when the fingerprint, utime and at least request_id and
// sender were read.
inline bool read_request_prefix(const void* buf, int len, RequestPrefix& out) noexcept {
  try {
    out = RequestPrefix{};
    const auto* p = static_cast<const unsigned char*>(buf);
    if (!p || len < 16) return false;
    uint64_t fp = 0, ut = 0;
    for (int i = 0; i < 8; ++i) fp = (fp << 8) | p[i];
    for (int i = 8; i < 16; ++i) ut = (ut << 8) | p[i];
    out.fingerprint = static_cast<int64_t>(fp);
    out.utime = static_cast<int64_t>(ut);
    int pos = 16;
    if (!detail::read_lcm_string(p, len, pos, out.request_id)) return false;
    out.fields = 1;
    if (!detail::read_lcm_string(p, len, pos, out.sender)) return false;
    out.fields = 2;
    if (detail::read_lcm_string(p, len, pos, out.target)) out.fields = 3;
    return true;
  } catch (...) {
    return false;
  }
}

// Why `len` bytes do not decode as T: "shorter than ...", "wrong fingerprint ...", "truncated
// or corrupt ...". For error messages.
template <class T>
std::string decode_problem(const void* buf, int len) {
  const auto* p = static_cast<const unsigned char*>(buf);
  const std::string name = T::getTypeName();
  if (!p || len < 8) return "message of " + std::to_string(len < 0 ? 0 : len) + " bytes is shorter than a fingerprint";
  uint64_t fp = 0;
  for (int i = 0; i < 8; ++i) fp = (fp << 8) | p[i];
  if (static_cast<int64_t>(fp) != T::getHash()) {
    char b[192];
    std::snprintf(b, sizeof b, "wrong fingerprint 0x%016llx (quadgrasp.%s of this build is 0x%016llx)",
                  static_cast<unsigned long long>(fp), name.c_str(),
                  static_cast<unsigned long long>(static_cast<uint64_t>(T::getHash())));
    return b;
  }
  T msg;
  const int n = decode(msg, buf, len);
  if (n == -2) return "quadgrasp." + name + " followed by trailing bytes (" + std::to_string(len) + " bytes in all)";
  return "truncated or corrupt quadgrasp." + name + " (" + std::to_string(len) + " bytes)";
}

// XOR of the fingerprints of every quadgrasp type, for heartbeat.types_hash. Python's
// qgbus.types_hash() gives the same value.
inline int64_t types_hash() {
  uint64_t h = 0;
  h ^= static_cast<uint64_t>(quadgrasp::status::getHash());
  h ^= static_cast<uint64_t>(quadgrasp::mesh_data::getHash());
  h ^= static_cast<uint64_t>(quadgrasp::object_load::getHash());
  h ^= static_cast<uint64_t>(quadgrasp::object_status::getHash());
  h ^= static_cast<uint64_t>(quadgrasp::planner_settings::getHash());
  h ^= static_cast<uint64_t>(quadgrasp::plan_request::getHash());
  h ^= static_cast<uint64_t>(quadgrasp::grasp_candidate::getHash());
  h ^= static_cast<uint64_t>(quadgrasp::grasp_plan::getHash());
  h ^= static_cast<uint64_t>(quadgrasp::execute_request::getHash());
  h ^= static_cast<uint64_t>(quadgrasp::execute_status::getHash());
  h ^= static_cast<uint64_t>(quadgrasp::trial_result::getHash());
  h ^= static_cast<uint64_t>(quadgrasp::arm_state::getHash());
  h ^= static_cast<uint64_t>(quadgrasp::snapshot_request::getHash());
  h ^= static_cast<uint64_t>(quadgrasp::snapshot::getHash());
  h ^= static_cast<uint64_t>(quadgrasp::heartbeat::getHash());
  return static_cast<int64_t>(h);
}

// Name of a status code ("OK", "ERROR_MESH", ...), "UNKNOWN" otherwise.
inline const char* status_name(int code) {
  using S = quadgrasp::status;
  switch (code) {
    case S::OK: return "OK";
    case S::ERROR_BAD_REQUEST: return "ERROR_BAD_REQUEST";
    case S::ERROR_NOT_FOUND: return "ERROR_NOT_FOUND";
    case S::ERROR_MESH: return "ERROR_MESH";
    case S::ERROR_TOO_LARGE: return "ERROR_TOO_LARGE";
    case S::ERROR_DUPLICATE: return "ERROR_DUPLICATE";
    case S::ERROR_INTERNAL: return "ERROR_INTERNAL";
    case S::ERROR_BUSY: return "ERROR_BUSY";
    case S::ERROR_TIMEOUT: return "ERROR_TIMEOUT";
    case S::ERROR_FORBIDDEN: return "ERROR_FORBIDDEN";
    case S::ERROR_UNSUPPORTED: return "ERROR_UNSUPPORTED";
    case S::ERROR_CANCELLED: return "ERROR_CANCELLED";
    default: return "UNKNOWN";
  }
}

}  // namespace qgbus
