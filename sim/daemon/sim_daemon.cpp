// quadgrasp_sim: the simulated executor on an LCM bus (DESIGN.md section 4, docs/executor.md).
//   QG_EXECUTE_REQUEST -> QG_EXECUTE_STATUS (QUEUED, then each phase), QG_ARM_STATE (at the
//   request's rate of simulated time), QG_SNAPSHOT (at the phases snapshot_flags asks for),
//   then exactly one QG_TRIAL_RESULT; QG_HEARTBEAT (role "sim") and an idle QG_ARM_STATE every
//   period.
// One trial at a time. A request that arrives while one runs is queued (its QUEUED status says
// behind what) until the queue is full; then it is refused with a trial_result ERROR_BUSY that
// says so. Repeats of a request are answered from the stored result, not redone; the same id
// with other content is ERROR_DUPLICATE. The process never exits on a bad message; on
// SIGINT/SIGTERM the running trial is cancelled and every queued one answered ERROR_CANCELLED.
#include "executor.hpp"
#include "physics_config.hpp"

#include <lcm/lcm-cpp.hpp>
#include <qgbus.hpp>
#include <qgbus_process.hpp>

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <cstring>
#include <deque>
#include <iostream>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;
using S = quadgrasp::status;
using qgbus::encode;
using qgbus::now_us;

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop = true; }

[[noreturn]] void usage_error(const std::string& what) {
  std::cerr << "quadgrasp_sim: " << what << "\n(run quadgrasp_sim --help for the options)\n";
  std::exit(2);
}

const char* kUsage =
    "usage: quadgrasp_sim [options]\n"
    "  The simulated executor (ODE PA10 arm with a soft parallel gripper) on an LCM bus:\n"
    "  QG_EXECUTE_REQUEST -> QG_EXECUTE_STATUS, QG_ARM_STATE, QG_SNAPSHOT, QG_TRIAL_RESULT\n"
    "  (docs/executor.md).\n"
    "options:\n"
    "  --lcm-url URL          LCM URL (default: $LCM_DEFAULT_URL, else LCM's default)\n"
    "  --allow-network        allow UDP multicast outside a private network namespace (off by\n"
    "                         default: scripts/privbus gives a private bus)\n"
    "  --instance-id ID       id on the bus (default sim-<host>-<pid>)\n"
    "  --channel-prefix P     channel name prefix (default $QG_CHANNEL_PREFIX or none)\n"
    "  --channel-suffix S     channel name suffix (default $QG_CHANNEL_SUFFIX or none)\n"
    "  --model-root DIR       folder mesh URIs may resolve into; repeatable (default: none,\n"
    "                         so every URI is refused)\n"
    "  --physics FILE         physics parameters (default: sim/config/physics.json's values)\n"
    "  --gripper FILE         gripper description (models/gripper.json format; default: the built-in\n"
    "                         one, models/gripper.json's values); a request's settings.gripper_json\n"
    "                         takes its place for that request\n"
    "  --max-triangles N      largest mesh accepted (default 300000)\n"
    "  --queue N              trials accepted at most, the running one included, before\n"
    "                         ERROR_BUSY (default 8; 1 = refuse while busy)\n"
    "  --heartbeat-period S   seconds between heartbeats (default 1)\n"
    "  -q, --quiet            no log line per trial\n"
    "Exit status: 0 after SIGINT/SIGTERM, 2 on bad options, 4 if the bus cannot be opened.\n";

struct Job {
  std::string key;
  quadgrasp::execute_request request;
  std::vector<uint8_t> bytes;
};

struct Seen {
  std::size_t content_hash = 0;
  bool done = false;
  std::vector<uint8_t> result;
  // For a repeat (the requester lost them): the trial's pictures and its last status, kept for
  // the latest kKeepExtras finished trials only (pictures are hundreds of KB each).
  std::vector<std::vector<uint8_t>> snapshots;
  std::vector<uint8_t> final_status;
};
constexpr std::size_t kKeepExtras = 8;

class Daemon {
 public:
  struct Options : qgbus::ProcessOptions {
    std::string physics_file;
    std::string gripper_file;
  };

  Daemon(Options o, quadgrasp::sim::ExecutorConfig cfg, lcm::LCM& lcm)
      : o_(std::move(o)), exec_(std::move(cfg)), lcm_(lcm) {}

  int run() {
    ch_req_ = qgbus::channel(qgbus::EXECUTE_REQUEST, o_.prefix, o_.suffix);
    ch_status_ = qgbus::channel(qgbus::EXECUTE_STATUS, o_.prefix, o_.suffix);
    ch_result_ = qgbus::channel(qgbus::TRIAL_RESULT, o_.prefix, o_.suffix);
    ch_arm_ = qgbus::channel(qgbus::ARM_STATE, o_.prefix, o_.suffix);
    ch_snap_ = qgbus::channel(qgbus::SNAPSHOT, o_.prefix, o_.suffix);
    ch_heart_ = qgbus::channel(qgbus::HEARTBEAT, o_.prefix, o_.suffix);
    // Room for a burst on LCM's side (its default is 30 messages, the rest dropped unseen): the
    // handler then answers each request, ERROR_BUSY past the daemon's own queue.
    lcm_.subscribeFunction(ch_req_, &Daemon::on_message, this)->setQueueCapacity(2048);
    started_ = Clock::now();
    std::thread worker([this] { work(); });
    log("up: channels " + ch_req_ + " -> " + ch_status_ + ", " + ch_arm_ + ", " + ch_snap_ + ", " + ch_result_ +
        "; heartbeat " + ch_heart_ + "; queue " + std::to_string(o_.queue));
    auto next_beat = Clock::now();
    while (!g_stop) {
      if (Clock::now() >= next_beat) {
        heartbeat();
        next_beat += std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o_.period));
        if (next_beat < Clock::now()) next_beat = Clock::now();
      }
      const int rc = lcm_.handleTimeout(50);
      if (rc < 0 && !g_stop) {
        std::cerr << "quadgrasp_sim: LCM handle failed; stopping\n";
        break;
      }
    }
    std::deque<Job> left;
    {
      std::lock_guard<std::mutex> lk(mu_);
      stopping_ = true;
      left.swap(queue_);
    }
    cancel_ = true;  // the running trial ends at its next step, answered ERROR_CANCELLED
    cv_.notify_all();
    for (const Job& j : left)
      finish(j, exec_.error_result(j.request, S::ERROR_CANCELLED,
                                   "cancelled before it ran: the simulator is shutting down; retry on another executor"));
    worker.join();
    heartbeat();
    log("down");
    return 0;
  }

 private:
  static void on_message(const lcm::ReceiveBuffer* rb, const std::string&, Daemon* d) { d->receive(rb); }

  void log(const std::string& s) {
    if (!o_.quiet) std::cerr << "[" << o_.instance_id << "] " << s << std::endl;
  }

  void publish_raw(const std::string& channel, const std::vector<uint8_t>& b) {
    std::lock_guard<std::mutex> lk(pub_mu_);
    if (lcm_.publish(channel, b.data(), static_cast<unsigned int>(b.size())) != 0)
      std::cerr << "[" << o_.instance_id << "] publish on " << channel << " failed (" << b.size() << " bytes)\n";
  }

  void publish_status(const quadgrasp::execute_request& r, int8_t phase, const std::string& message) {
    quadgrasp::execute_status s{};
    s.utime = now_us();
    s.request_id = r.request_id;
    s.sender = r.sender;
    s.responder = o_.instance_id;
    s.object_id = r.object_id;
    s.candidate_id = r.candidate.candidate_id;
    s.phase = phase;
    s.status = S::OK;
    s.message = message;
    publish_raw(ch_status_, encode(s));
  }

  /// Publishes the terminal result, stores it for repeats, counts it.
  void finish(const Job& j, const quadgrasp::trial_result& result,
              std::vector<std::vector<uint8_t>> snapshots = {}, std::vector<uint8_t> final_status = {}) {
    std::vector<uint8_t> bytes = encode(result);
    publish_raw(ch_result_, bytes);
    if (result.status == S::OK) ++done_;
    else ++failed_;
    std::lock_guard<std::mutex> lk(mu_);
    auto it = seen_.find(j.key);
    if (it != seen_.end()) {
      it->second.done = true;
      it->second.result = std::move(bytes);
      it->second.snapshots = std::move(snapshots);
      it->second.final_status = std::move(final_status);
      extras_order_.push_back(j.key);
      while (extras_order_.size() > kKeepExtras) {  // older trials keep their result only
        auto old = seen_.find(extras_order_.front());
        if (old != seen_.end()) {
          old->second.snapshots.clear();
          old->second.snapshots.shrink_to_fit();
          old->second.final_status.clear();
        }
        extras_order_.pop_front();
      }
    }
  }

  void receive(const lcm::ReceiveBuffer* rb) noexcept {
    try {
      receive_unsafe(rb);
    } catch (const std::exception& e) {
      std::cerr << "[" << o_.instance_id << "] internal error handling an execute request: " << e.what() << "\n";
    } catch (...) {
      std::cerr << "[" << o_.instance_id << "] internal error handling an execute request\n";
    }
  }

  void receive_unsafe(const lcm::ReceiveBuffer* rb) {
    const auto* data = static_cast<const uint8_t*>(rb->data);
    const int len = static_cast<int>(rb->data_size);
    qgbus::RequestPrefix pre;
    if (!qgbus::read_request_prefix(data, len, pre)) {
      log("ignored an unreadable execute request of " + std::to_string(len) +
          " bytes (no request_id/sender can be read)");
      return;
    }
    if (!pre.target.empty() && pre.target != o_.instance_id) return;  // for another executor
    Job j;
    j.key = pre.sender + "\n" + pre.request_id;
    j.bytes.assign(data, data + len);
    j.request.request_id = pre.request_id;
    j.request.sender = pre.sender;
    auto refuse = [&](int8_t status, const std::string& message) {
      publish_raw(ch_result_, encode(exec_.error_result(j.request, status, message)));
      ++failed_;
      log("execute " + pre.request_id + " from " + pre.sender + ": " + qgbus::status_name(status) + ": " + message);
    };
    if (pre.request_id.empty()) return refuse(S::ERROR_BAD_REQUEST, "request_id is empty: every request needs one (docs/bus.md)");
    if (qgbus::decode(j.request, data, len) < 0) {
      j.request = quadgrasp::execute_request{};
      j.request.request_id = pre.request_id;
      j.request.sender = pre.sender;
      return refuse(S::ERROR_BAD_REQUEST,
                    "the execute_request cannot be decoded: " + qgbus::decode_problem<quadgrasp::execute_request>(data, len));
    }
    const std::size_t h = qgbus::content_hash(j.bytes);
    std::unique_lock<std::mutex> lk(mu_);
    auto it = seen_.find(j.key);
    if (it != seen_.end()) {
      Seen& s = it->second;
      if (s.content_hash != h) {
        lk.unlock();
        return refuse(S::ERROR_DUPLICATE, "request_id \"" + pre.request_id + "\" from \"" + pre.sender +
                                              "\" was used before with other content: use a new request_id");
      }
      if (!s.done) {
        lk.unlock();
        log("execute " + pre.request_id + " from " + pre.sender + ": repeat of a trial in progress (one result will come)");
        return;
      }
      quadgrasp::trial_result again{};
      const std::vector<uint8_t> stored = s.result;
      const std::vector<std::vector<uint8_t>> pictures = s.snapshots;
      const std::vector<uint8_t> last = s.final_status;
      lk.unlock();
      // What the requester may have lost with the result: the pictures and the last status
      // (DONE or FAILED), as they were, then the result.
      for (const auto& b : pictures) publish_raw(ch_snap_, b);
      if (!last.empty()) publish_raw(ch_status_, last);
      if (qgbus::decode(again, stored.data(), static_cast<int>(stored.size())) >= 0) {
        again.message = "repeat of an answered request (not run again): " + again.message;
        again.utime = now_us();
        publish_raw(ch_result_, encode(again));
      }
      log("execute " + pre.request_id + " from " + pre.sender + ": repeat, answered from the stored result");
      return;
    }
    const std::size_t pending = queue_.size() + (busy_ ? 1 : 0);
    // The request ahead of all others: the running one, or (the worker has not taken it yet)
    // the head of the queue, which starts next.
    const std::string running = busy_ ? current_ : queue_.empty() ? std::string() : queue_.front().request.request_id;
    if (pending >= o_.queue) {
      lk.unlock();
      return refuse(S::ERROR_BUSY, "refused, not queued: the simulator is running request \"" + running + "\" with " +
                                       std::to_string(pending - 1) + " queued (queue limit " +
                                       std::to_string(o_.queue) + "); retry later or on another executor");
    }
    seen_[j.key] = Seen{h, false, {}, {}, {}};
    seen_order_.push_back(j.key);
    while (seen_order_.size() > 1024) {
      auto old = seen_.find(seen_order_.front());
      if (old != seen_.end() && !old->second.done) break;  // still pending: keep it
      if (old != seen_.end()) seen_.erase(old);
      seen_order_.pop_front();
    }
    std::string msg = pending > 0 ? "queued: position " + std::to_string(pending) + " behind the running request \"" +
                                        running + "\""
                                  : "accepted: starting now";
    // QUEUED goes out before the worker can see the job: its statuses and result come after.
    publish_status(j.request, quadgrasp::execute_status::QUEUED, msg);
    queue_.push_back(std::move(j));
    lk.unlock();
    cv_.notify_one();
  }

  void work() {
    quadgrasp::sim::ExecutorSink sink;
    std::vector<std::vector<uint8_t>> snaps;  // this job's pictures and last status (worker thread only)
    std::vector<uint8_t> last_status;
    sink.status = [this, &last_status](const quadgrasp::execute_status& s) {
      std::vector<uint8_t> b = encode(s);
      publish_raw(ch_status_, b);
      if (s.phase == quadgrasp::execute_status::DONE || s.phase == quadgrasp::execute_status::FAILED) last_status = b;
    };
    sink.arm_state = [this](const quadgrasp::arm_state& a) {
      publish_raw(ch_arm_, encode(a));
      std::lock_guard<std::mutex> lk(mu_);
      last_arm_ = a;
    };
    sink.snapshot = [this, &snaps](const quadgrasp::snapshot& s) {
      std::vector<uint8_t> b = encode(s);
      publish_raw(ch_snap_, b);
      snaps.push_back(std::move(b));
    };
    for (;;) {
      Job j;
      {
        std::unique_lock<std::mutex> lk(mu_);
        cv_.wait(lk, [&] { return stopping_ || !queue_.empty(); });
        if (queue_.empty()) return;
        j = std::move(queue_.front());
        queue_.pop_front();
        busy_ = true;
        current_ = j.request.request_id;
      }
      const auto t0 = Clock::now();
      quadgrasp::trial_result res;
      snaps.clear();
      last_status.clear();
      try {
        res = exec_.execute(j.request, sink, &cancel_);
      } catch (const std::exception& e) {
        res = exec_.error_result(j.request, S::ERROR_INTERNAL, std::string("internal error: ") + e.what());
      }
      finish(j, res, std::move(snaps), std::move(last_status));
      meshes_ = exec_.meshes_cached();
      std::ostringstream line;
      line << "execute " << j.request.request_id << " from " << j.request.sender << " (" << j.request.object_id
           << " #" << j.request.candidate.candidate_id << "): " << qgbus::status_name(res.status) << ", "
           << res.message << " in " << std::chrono::duration<double>(Clock::now() - t0).count() << " s";
      log(line.str());
      std::lock_guard<std::mutex> lk(mu_);
      busy_ = false;
      current_.clear();
    }
  }

  void heartbeat() {
    quadgrasp::heartbeat hb{};
    hb.utime = now_us();
    hb.role = "sim";
    hb.instance_id = o_.instance_id;
    hb.version = QG_VERSION_STRING;
    hb.types_hash = qgbus::types_hash();
    char host[256] = "";
    gethostname(host, sizeof host - 1);
    hb.hostname = host;
    hb.pid = static_cast<int32_t>(getpid());
    hb.uptime_s = std::chrono::duration<double>(Clock::now() - started_).count();
    hb.period_s = o_.period;
    quadgrasp::arm_state idle;
    bool publish_idle = false;
    {
      std::lock_guard<std::mutex> lk(mu_);
      hb.queue_length = static_cast<int32_t>(queue_.size() + (busy_ ? 1 : 0));
      hb.busy = busy_;
      hb.current_request_id = current_;
      publish_idle = !busy_;
      idle = last_arm_;
    }
    hb.requests_done = done_;
    hb.requests_failed = failed_;
    hb.objects_loaded = static_cast<int32_t>(meshes_.load());
    publish_raw(ch_heart_, encode(hb));
    if (publish_idle) {  // idle: where the arm was left, no trial named
      idle.utime = now_us();
      idle.request_id.clear();
      idle.sender.clear();
      idle.responder = o_.instance_id;
      idle.sim_time_s = 0;
      idle.phase = quadgrasp::execute_status::QUEUED;
      for (double& v : idle.joint_velocity_rad_s) v = 0;
      for (double& v : idle.joint_torque_nm) v = 0;
      if (idle.gripper_quaternion[0] == 0 && idle.gripper_quaternion[1] == 0 && idle.gripper_quaternion[2] == 0 &&
          idle.gripper_quaternion[3] == 0)
        idle.gripper_quaternion[0] = 1;
      if (idle.object_quaternion[0] == 0 && idle.object_quaternion[1] == 0 && idle.object_quaternion[2] == 0 &&
          idle.object_quaternion[3] == 0) {
        idle.object_quaternion[0] = 1;
        idle.object_pose_valid = false;
      }
      publish_raw(ch_arm_, encode(idle));
    }
  }

  Options o_;
  quadgrasp::sim::SimExecutor exec_;
  lcm::LCM& lcm_;
  std::string ch_req_, ch_status_, ch_result_, ch_arm_, ch_snap_, ch_heart_;
  Clock::time_point started_;
  std::mutex mu_, pub_mu_;
  std::condition_variable cv_;
  std::deque<Job> queue_;
  bool busy_ = false, stopping_ = false;
  std::atomic<bool> cancel_{false};
  std::string current_;
  std::unordered_map<std::string, Seen> seen_;
  std::deque<std::string> seen_order_;
  quadgrasp::arm_state last_arm_{};
  std::atomic<int64_t> done_{0}, failed_{0};
  std::deque<std::string> extras_order_;  // the finished trials that keep their pictures, oldest first
  std::atomic<std::size_t> meshes_{0};
};

}  // namespace

int main(int argc, char** argv) {
  Daemon::Options o;
  const bool run = qgbus::parse_process_options(
      argc, argv, o, 10'000'000, 1000, usage_error, [&](const std::string& a, auto value) {
        if (a == "--physics") {
          o.physics_file = value();
          return true;
        }
        if (a == "--gripper") {
          o.gripper_file = value();
          return true;
        }
        return false;
      });
  if (!run) {
    std::cout << kUsage;
    return 0;
  }
  qgbus::finish_process_options(o, "sim", usage_error);
  quadgrasp::sim::ExecutorConfig cfg;
  cfg.instance_id = o.instance_id;
  cfg.model_roots = o.roots;
  cfg.max_triangles = static_cast<std::size_t>(o.max_triangles);
  try {
    if (!o.physics_file.empty()) cfg.physics = quadgrasp::sim::load_physics_config(o.physics_file);
  } catch (const std::exception& e) {
    usage_error(std::string("--physics: ") + e.what());
  }
  try {
    if (!o.gripper_file.empty()) cfg.gripper = quadgrasp::load_gripper(o.gripper_file);
  } catch (const std::exception& e) {
    usage_error(std::string("--gripper: ") + e.what());
  }
  lcm::LCM lcm(o.url);
  if (!lcm.good()) {
    std::cerr << "quadgrasp_sim: cannot open the LCM bus \"" << o.url
              << "\" (inside a private namespace, is the multicast route over lo set? scripts/privbus does it)\n";
    return 4;
  }
  qgbus::install_stop_handlers(on_signal);
  Daemon d(o, std::move(cfg), lcm);
  return d.run();
}
