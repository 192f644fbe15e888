// quadgrasp_planner: the planner daemon. Loads the planner plugin (libquadgrasp.so) by path
// through its C entry point, as a Choreonoid-style host would, and serves it on an LCM bus
// (docs/bus.md, docs/plugin.md):
//   QG_OBJECT_LOAD -> QG_OBJECT_STATUS, QG_PLAN_REQUEST -> QG_GRASP_PLAN,
//   QG_SNAPSHOT_REQUEST -> QG_SNAPSHOT, and QG_HEARTBEAT every period.
// One terminal reply per request (echoing request_id and sender); repeats of a request are
// answered from the stored reply, not redone; the same id with other content is
// ERROR_DUPLICATE; a full queue is ERROR_BUSY. The daemon never exits on a bad message; it
// stops cleanly on SIGINT/SIGTERM (queued requests answered ERROR_CANCELLED).
#include "quadgrasp/plugin.h"

#include <lcm/lcm-cpp.hpp>
#include <qgbus.hpp>
#include <qgbus_process.hpp>

#include <dlfcn.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <deque>
#include <functional>
#include <iostream>
#include <list>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;
using S = quadgrasp::status;

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop = true; }

using qgbus::now_us;
using qgbus::encode;
using qgbus::content_hash;

[[noreturn]] void usage_error(const std::string& what) {
  std::cerr << "quadgrasp_planner: " << what << "\n(run quadgrasp_planner --help for the options)\n";
  std::exit(2);
}

const char* kUsage =
    "usage: quadgrasp_planner [options]\n"
    "  Serve the quadgrasp planner plugin on an LCM bus (docs/bus.md, docs/plugin.md).\n"
    "options:\n"
    "  --plugin PATH          planner plugin to dlopen (default: the libquadgrasp.so built or\n"
    "                         installed with this daemon)\n"
    "  --lcm-url URL          LCM URL (default: $LCM_DEFAULT_URL, else LCM's default)\n"
    "  --allow-network        allow UDP multicast outside a private network namespace (off by\n"
    "                         default: scripts/privbus gives a private bus)\n"
    "  --instance-id ID       id on the bus (default planner-<host>-<pid>)\n"
    "  --channel-prefix P     channel name prefix (default $QG_CHANNEL_PREFIX or none)\n"
    "  --channel-suffix S     channel name suffix (default $QG_CHANNEL_SUFFIX or none)\n"
    "  --model-root DIR       folder mesh URIs may resolve into; repeatable (default: none,\n"
    "                         so every URI is refused)\n"
    "  --gripper FILE         gripper description (default: the built-in one)\n"
    "  --max-triangles N      largest mesh accepted (default 300000)\n"
    "  --queue N              requests queued at most before ERROR_BUSY (default 32)\n"
    "  --heartbeat-period S   seconds between heartbeats (default 1)\n"
    "  -q, --quiet            no log line per request\n"
    "Exit status: 0 after SIGINT/SIGTERM, 2 on bad options, 3 if the plugin cannot be used,\n"
    "4 if the bus cannot be opened.\n";

std::string seconds(double s) {
  std::ostringstream o;
  o << s;
  return o.str();
}

std::string json_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '"' || c == '\\') { o += '\\'; o += c; }
    else if (static_cast<unsigned char>(c) < 0x20) { char b[8]; std::snprintf(b, sizeof b, "\\u%04x", c); o += b; }
    else o += c;
  }
  return o;
}

struct Plugin {
  void* handle = nullptr;
  const qg_plugin_api* api = nullptr;
};

Plugin open_plugin(const std::string& path) {
  Plugin p;
  p.handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!p.handle) throw std::runtime_error("cannot load plugin \"" + path + "\": " + dlerror());
  auto entry = reinterpret_cast<qg_plugin_entry_fn>(dlsym(p.handle, QG_PLUGIN_ENTRY_SYMBOL));
  if (!entry)
    throw std::runtime_error("\"" + path + "\" is not a quadgrasp planner plugin: no " + QG_PLUGIN_ENTRY_SYMBOL +
                             " symbol");
  p.api = entry(QG_PLUGIN_API_VERSION);
  if (!p.api) {
    std::string theirs = "another";
    if (auto ver = reinterpret_cast<qg_plugin_version_fn>(dlsym(p.handle, QG_PLUGIN_VERSION_SYMBOL)))
      theirs = std::to_string(ver());
    throw std::runtime_error("plugin \"" + path + "\" speaks plugin API version " + theirs +
                             "; this daemon needs version " + std::to_string(QG_PLUGIN_API_VERSION) +
                             ": rebuild the plugin and the daemon together");
  }
  if (p.api->api_version != QG_PLUGIN_API_VERSION || p.api->struct_size < sizeof(qg_plugin_api))
    throw std::runtime_error("plugin \"" + path + "\" returned a table of API version " +
                             std::to_string(p.api->api_version) + " (size " + std::to_string(p.api->struct_size) +
                             "); this daemon needs version " + std::to_string(QG_PLUGIN_API_VERSION));
  if (p.api->types_hash != qgbus::types_hash()) {
    char b[160];
    std::snprintf(b, sizeof b, "types hash 0x%016llx, the daemon's is 0x%016llx",
                  static_cast<unsigned long long>(p.api->types_hash),
                  static_cast<unsigned long long>(qgbus::types_hash()));
    throw std::runtime_error("plugin \"" + path + "\" was built with other message types (" + b +
                             "): rebuild the plugin and the daemon together");
  }
  return p;
}

enum class Kind { kLoad = 0, kPlan = 1, kSnapshot = 2 };
const char* kind_name(Kind k) { return k == Kind::kLoad ? "load" : k == Kind::kPlan ? "plan" : "snapshot"; }

constexpr int kRequestQueue = 4096;  // LCM-side messages held per request channel
constexpr int kLoadQueue = 256;

struct Job {
  Kind kind;
  std::string key;  // dedup key
  std::string request_id, sender;
  std::vector<uint8_t> bytes;
  Clock::time_point received;
};

struct Seen {
  std::size_t content_hash = 0;
  bool done = false;
  std::vector<uint8_t> reply;
  int repeats = 0;
};

/// An error reply of the reply type of `kind`, built by the daemon itself.
std::vector<uint8_t> error_reply(Kind kind, const std::string& request_id, const std::string& sender,
                                 const std::string& responder, int8_t status, const std::string& message) {
  auto fill = [&](auto& r) {
    r.utime = now_us();
    r.request_id = request_id;
    r.sender = sender;
    r.responder = responder;
    r.status = status;
    r.message = message;
    return encode(r);
  };
  if (kind == Kind::kLoad) { quadgrasp::object_status r{}; return fill(r); }
  if (kind == Kind::kPlan) { quadgrasp::grasp_plan r{}; return fill(r); }
  quadgrasp::snapshot r{};
  r.format = "png";
  return fill(r);
}

/// The stored reply with its message marked as a repeat (same result, said so).
std::vector<uint8_t> repeat_reply(Kind kind, const std::vector<uint8_t>& stored) {
  auto mark = [&](auto r) -> std::vector<uint8_t> {
    if (qgbus::decode(r, stored.data(), static_cast<int>(stored.size())) < 0) return stored;
    r.message = "repeat of an answered request (not redone): " + r.message;
    r.utime = now_us();
    return encode(r);
  };
  if (kind == Kind::kLoad) return mark(quadgrasp::object_status{});
  if (kind == Kind::kPlan) return mark(quadgrasp::grasp_plan{});
  return mark(quadgrasp::snapshot{});
}

struct Reply {
  int8_t status = S::ERROR_INTERNAL;
  std::string message;
  std::string object_id;
  int32_t valid = -1;
};

Reply summarize(Kind kind, const std::vector<uint8_t>& b) {
  Reply r;
  auto read = [&](auto m) {
    if (qgbus::decode(m, b.data(), static_cast<int>(b.size())) < 0) return;
    r.status = m.status;
    r.message = m.message;
    r.object_id = m.object_id;
    if constexpr (std::is_same_v<decltype(m), quadgrasp::grasp_plan>) r.valid = m.num_valid;
  };
  if (kind == Kind::kLoad) read(quadgrasp::object_status{});
  else if (kind == Kind::kPlan) read(quadgrasp::grasp_plan{});
  else read(quadgrasp::snapshot{});
  return r;
}

class Daemon {
 public:
  struct Options : qgbus::ProcessOptions {
    std::string plugin, gripper;
  };

  Daemon(Options o, Plugin plugin, lcm::LCM& lcm) : o_(std::move(o)), plugin_(plugin), lcm_(lcm) {}

  int run() {
    std::ostringstream cfg;
    cfg << "{\"instance_id\": \"" << json_escape(o_.instance_id) << "\", \"max_triangles\": " << o_.max_triangles
        << ", \"model_roots\": [";
    for (std::size_t i = 0; i < o_.roots.size(); ++i) cfg << (i ? ", " : "") << "\"" << json_escape(o_.roots[i]) << "\"";
    cfg << "]";
    if (!o_.gripper.empty()) cfg << ", \"gripper_file\": \"" << json_escape(o_.gripper) << "\"";
    cfg << "}";
    char err[1024] = "";
    planner_ = plugin_.api->create(cfg.str().c_str(), err, sizeof err);
    if (!planner_) {
      std::cerr << "quadgrasp_planner: the plugin refused its configuration: " << err << "\n";
      return 3;
    }
    ch_load_ = qgbus::channel(qgbus::OBJECT_LOAD, o_.prefix, o_.suffix);
    ch_plan_ = qgbus::channel(qgbus::PLAN_REQUEST, o_.prefix, o_.suffix);
    ch_snap_ = qgbus::channel(qgbus::SNAPSHOT_REQUEST, o_.prefix, o_.suffix);
    ch_status_ = qgbus::channel(qgbus::OBJECT_STATUS, o_.prefix, o_.suffix);
    ch_gplan_ = qgbus::channel(qgbus::GRASP_PLAN, o_.prefix, o_.suffix);
    ch_snapshot_ = qgbus::channel(qgbus::SNAPSHOT, o_.prefix, o_.suffix);
    ch_heart_ = qgbus::channel(qgbus::HEARTBEAT, o_.prefix, o_.suffix);
    for (const std::string* c : {&ch_load_, &ch_plan_, &ch_snap_})
      if (!qgbus::is_upper_snake(*c)) {
        std::cerr << "quadgrasp_planner: channel name \"" << *c << "\" is not UPPER_SNAKE ([A-Z0-9_])\n";
        return 2;
      }
    // LCM queues 30 messages per subscription by default and drops the rest of a burst before
    // any handler sees it; with room for a burst the handler answers each request, BUSY when
    // the daemon's own queue is full. Object loads may carry megabytes of inline mesh: fewer.
    lcm_.subscribeFunction(ch_load_, &Daemon::on_message_load, this)->setQueueCapacity(kLoadQueue);
    lcm_.subscribeFunction(ch_plan_, &Daemon::on_message_plan, this)->setQueueCapacity(kRequestQueue);
    lcm_.subscribeFunction(ch_snap_, &Daemon::on_message_snap, this)->setQueueCapacity(kRequestQueue);

    started_ = Clock::now();
    std::thread worker([this] { work(); });
    log("up: plugin " + o_.plugin + " (library " + plugin_.api->library_version + "), channels " + ch_load_ + ", " +
        ch_plan_ + ", " + ch_snap_ + ", heartbeat " + ch_heart_ + " every " + seconds(o_.period) + " s");
    auto next_beat = Clock::now();
    while (!g_stop) {
      if (Clock::now() >= next_beat) {
        heartbeat();
        next_beat += std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o_.period));
        if (next_beat < Clock::now()) next_beat = Clock::now();
      }
      const int rc = lcm_.handleTimeout(50);
      if (rc < 0 && !g_stop) {  // (a signal interrupts the wait: that is not a failure)
        std::cerr << "quadgrasp_planner: LCM handle failed; stopping\n";
        break;
      }
    }
    // Shutdown: answer what is queued, let the running job finish, then stop.
    std::deque<Job> left;
    {
      std::lock_guard<std::mutex> lk(mu_);
      stopping_ = true;
      left.swap(queue_);
    }
    cv_.notify_all();
    for (const Job& j : left)
      publish_reply(j, error_reply(j.kind, j.request_id, j.sender, o_.instance_id, S::ERROR_CANCELLED,
                                   "the planner is shutting down; retry on another planner"));
    worker.join();
    heartbeat();
    plugin_.api->destroy(planner_);
    log("down");
    return 0;
  }

 private:
  static void on_message_load(const lcm::ReceiveBuffer* rb, const std::string&, Daemon* d) { d->receive(Kind::kLoad, rb); }
  static void on_message_plan(const lcm::ReceiveBuffer* rb, const std::string&, Daemon* d) { d->receive(Kind::kPlan, rb); }
  static void on_message_snap(const lcm::ReceiveBuffer* rb, const std::string&, Daemon* d) { d->receive(Kind::kSnapshot, rb); }

  void log(const std::string& s) {
    if (!o_.quiet) std::cerr << "[" << o_.instance_id << "] " << s << std::endl;
  }

  const std::string& reply_channel(Kind k) const {
    return k == Kind::kLoad ? ch_status_ : k == Kind::kPlan ? ch_gplan_ : ch_snapshot_;
  }

  void publish_raw(const std::string& channel, const std::vector<uint8_t>& b) {
    std::lock_guard<std::mutex> lk(pub_mu_);
    if (lcm_.publish(channel, b.data(), static_cast<unsigned int>(b.size())) != 0)
      std::cerr << "[" << o_.instance_id << "] publish on " << channel << " failed (" << b.size() << " bytes)\n";
  }

  /// Publishes a terminal reply, counts it, and returns what it says.
  Reply publish_reply(const Job& j, const std::vector<uint8_t>& reply) {
    publish_raw(reply_channel(j.kind), reply);
    Reply r = summarize(j.kind, reply);
    if (r.status == S::OK) ++done_;
    else ++failed_;
    return r;
  }

  // Handler boundary: nothing thrown here may reach LCM.
  void receive(Kind kind, const lcm::ReceiveBuffer* rb) noexcept {
    try {
      receive_unsafe(kind, rb);
    } catch (const std::exception& e) {
      std::cerr << "[" << o_.instance_id << "] internal error handling a " << kind_name(kind) << " message: " << e.what()
                << "\n";
    } catch (...) {
      std::cerr << "[" << o_.instance_id << "] internal error handling a " << kind_name(kind) << " message\n";
    }
  }

  void receive_unsafe(Kind kind, const lcm::ReceiveBuffer* rb) {
    const auto* data = static_cast<const uint8_t*>(rb->data);
    const int len = static_cast<int>(rb->data_size);
    qgbus::RequestPrefix pre;
    if (!qgbus::read_request_prefix(data, len, pre)) {
      // Cannot tell who asked: nothing to reply to. Say so and go on.
      ++unreadable_;
      log(std::string("ignored an unreadable ") + kind_name(kind) + " message of " + std::to_string(len) +
          " bytes (no request_id/sender can be read)");
      return;
    }
    if (!pre.target.empty() && pre.target != o_.instance_id) return;  // for another planner
    Job j;
    j.kind = kind;
    j.request_id = pre.request_id;
    j.sender = pre.sender;
    j.key = std::to_string(static_cast<int>(kind)) + "\n" + pre.sender + "\n" + pre.request_id;
    j.bytes.assign(data, data + len);
    j.received = Clock::now();
    if (static_cast<std::size_t>(len) > static_cast<std::size_t>(S::MAX_MESSAGE_BYTES)) {
      publish_reply(j, error_reply(kind, j.request_id, j.sender, o_.instance_id, S::ERROR_TOO_LARGE,
                                   "request of " + std::to_string(len) + " bytes is over the bus limit of " +
                                       std::to_string(S::MAX_MESSAGE_BYTES)));
      return;
    }
    if (pre.request_id.empty()) {
      publish_reply(j, error_reply(kind, j.request_id, j.sender, o_.instance_id, S::ERROR_BAD_REQUEST,
                                   "request_id is empty: every request needs one (docs/bus.md)"));
      return;
    }
    const std::size_t h = content_hash(j.bytes);
    std::unique_lock<std::mutex> lk(mu_);
    auto it = seen_.find(j.key);
    if (it != seen_.end()) {
      Seen& s = it->second;
      if (s.content_hash != h) {
        lk.unlock();
        publish_reply(j, error_reply(kind, j.request_id, j.sender, o_.instance_id, S::ERROR_DUPLICATE,
                                     "request_id \"" + j.request_id + "\" from \"" + j.sender +
                                         "\" was used before with other content: use a new request_id"));
        log(std::string(kind_name(kind)) + " " + j.request_id + " from " + j.sender + ": duplicate id, other content");
        return;
      }
      ++s.repeats;
      if (!s.done) {
        log(std::string(kind_name(kind)) + " " + j.request_id + " from " + j.sender +
            ": repeat of a request in progress (one reply will come)");
        return;
      }
      const std::vector<uint8_t> again = repeat_reply(kind, s.reply);
      lk.unlock();
      publish_raw(reply_channel(kind), again);
      log(std::string(kind_name(kind)) + " " + j.request_id + " from " + j.sender + ": repeat, answered again from the stored reply");
      return;
    }
    if (queue_.size() + (busy_ ? 1 : 0) >= o_.queue) {
      lk.unlock();
      publish_reply(j, error_reply(kind, j.request_id, j.sender, o_.instance_id, S::ERROR_BUSY,
                                   "queue full (" + std::to_string(o_.queue) + " requests): retry later or on another planner"));
      return;
    }
    Seen s;
    s.content_hash = h;
    seen_.emplace(j.key, std::move(s));
    seen_order_.push_back(j.key);
    while (seen_order_.size() > 4096) {
      auto old = seen_.find(seen_order_.front());
      if (old != seen_.end() && old->second.done) seen_.erase(old);
      else if (old != seen_.end()) break;  // still pending: keep it
      seen_order_.pop_front();
    }
    queue_.push_back(std::move(j));
    lk.unlock();
    cv_.notify_one();
  }

  void work() {
    for (;;) {
      Job j;
      {
        std::unique_lock<std::mutex> lk(mu_);
        cv_.wait(lk, [&] { return stopping_ || !queue_.empty(); });
        if (queue_.empty()) return;  // stopping
        j = std::move(queue_.front());
        queue_.pop_front();
        busy_ = true;
        current_ = j.request_id;
      }
      const auto t0 = Clock::now();
      qg_bytes out{};
      char err[1024] = "";
      int rc = QG_E_INTERNAL;
      try {
        auto fn = j.kind == Kind::kLoad ? plugin_.api->load_object
                  : j.kind == Kind::kPlan ? plugin_.api->plan
                                          : plugin_.api->render;
        rc = fn(planner_, j.bytes.data(), j.bytes.size(), &out, err, sizeof err);
      } catch (...) {
        rc = QG_E_INTERNAL;
        std::snprintf(err, sizeof err, "the plugin threw an exception through its C interface");
      }
      std::vector<uint8_t> reply;
      if (rc == QG_OK && out.data) {
        reply.assign(out.data, out.data + out.size);
        plugin_.api->free_bytes(&out);
      } else {
        reply = error_reply(j.kind, j.request_id, j.sender, o_.instance_id,
                            rc == QG_E_DECODE ? S::ERROR_BAD_REQUEST : S::ERROR_INTERNAL,
                            std::string("the planner could not answer: ") + err);
      }
      if (reply.size() + 8 > static_cast<std::size_t>(S::MAX_MESSAGE_BYTES))
        reply = error_reply(j.kind, j.request_id, j.sender, o_.instance_id, S::ERROR_TOO_LARGE,
                            "the reply is " + std::to_string(reply.size()) + " bytes, over the bus limit");
      const Reply r = publish_reply(j, reply);
      std::ostringstream line;
      line << kind_name(j.kind) << " " << j.request_id << " from " << j.sender << ": " << qgbus::status_name(r.status)
           << " in " << std::chrono::duration<double>(Clock::now() - t0).count() << " s";
      if (r.valid >= 0 && r.status == S::OK) line << " (" << r.valid << " valid)";
      if (r.status != S::OK) line << ": " << r.message;
      log(line.str());
      {
        std::lock_guard<std::mutex> lk(mu_);
        auto it = seen_.find(j.key);
        if (it != seen_.end()) {
          it->second.done = true;
          it->second.reply = std::move(reply);
        }
        if (j.kind == Kind::kLoad && r.status == S::OK) objects_.insert(r.object_id);
        busy_ = false;
        current_.clear();
      }
    }
  }

  void heartbeat() {
    quadgrasp::heartbeat hb{};
    hb.utime = now_us();
    hb.role = "planner";
    hb.instance_id = o_.instance_id;
    hb.version = plugin_.api->library_version;
    hb.types_hash = qgbus::types_hash();
    char host[256] = "";
    gethostname(host, sizeof host - 1);
    hb.hostname = host;
    hb.pid = static_cast<int32_t>(getpid());
    hb.uptime_s = std::chrono::duration<double>(Clock::now() - started_).count();
    hb.period_s = o_.period;
    {
      std::lock_guard<std::mutex> lk(mu_);
      hb.queue_length = static_cast<int32_t>(queue_.size() + (busy_ ? 1 : 0));
      hb.busy = busy_;
      hb.current_request_id = current_;
      hb.objects_loaded = static_cast<int32_t>(objects_.size());
    }
    hb.requests_done = done_;
    hb.requests_failed = failed_;
    publish_raw(ch_heart_, encode(hb));
  }

  Options o_;
  Plugin plugin_;
  lcm::LCM& lcm_;
  qg_planner* planner_ = nullptr;
  std::string ch_load_, ch_plan_, ch_snap_, ch_status_, ch_gplan_, ch_snapshot_, ch_heart_;
  Clock::time_point started_;
  std::mutex mu_, pub_mu_;
  std::condition_variable cv_;
  std::deque<Job> queue_;
  bool busy_ = false, stopping_ = false;
  std::string current_;
  std::unordered_map<std::string, Seen> seen_;
  std::deque<std::string> seen_order_;
  std::set<std::string> objects_;
  std::atomic<int64_t> done_{0}, failed_{0}, unreadable_{0};
};

/// The plugin installed beside this executable (../<libdir>/), else the one of the build tree.
std::string default_plugin_path() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const auto installed = exe.parent_path().parent_path() / QG_INSTALL_LIBDIR / QG_PLUGIN_FILE;
    if (std::filesystem::exists(installed, ec)) return installed.string();
  }
  return QG_BUILD_PLUGIN;
}

}  // namespace

int main(int argc, char** argv) {
  Daemon::Options o;
  o.queue = 32;
  o.plugin = default_plugin_path();
  const bool run = qgbus::parse_process_options(
      argc, argv, o, 100'000'000, 10000, usage_error, [&](const std::string& a, auto value) {
        if (a == "--plugin") o.plugin = value();
        else if (a == "--gripper") o.gripper = value();
        else return false;
        return true;
      });
  if (!run) {
    std::cout << kUsage;
    return 0;
  }
  qgbus::finish_process_options(o, "planner", usage_error);

  Plugin plugin;
  try {
    plugin = open_plugin(o.plugin);
  } catch (const std::exception& e) {
    std::cerr << "quadgrasp_planner: " << e.what() << "\n";
    return 3;
  }
  lcm::LCM lcm(o.url);
  if (!lcm.good()) {
    std::cerr << "quadgrasp_planner: cannot open the LCM bus \"" << o.url
              << "\" (inside a private namespace, is the multicast route over lo set? scripts/privbus does it)\n";
    return 4;
  }
  qgbus::install_stop_handlers(on_signal);
  Daemon d(o, plugin, lcm);
  return d.run();
}
