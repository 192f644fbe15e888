// The simulated executor on bus messages (DESIGN.md section 4; docs/executor.md): one
// execute_request in, a stream of execute_status / arm_state / snapshot messages and exactly
// one trial_result out. This is what the quadgrasp_sim daemon serves; a real driver replaces it
// by answering the same messages (docs/executor.md says what it must do).
//
// The request's object comes by uri (inside the configured model roots), inline, or by an
// object_id whose mesh this executor received before (kept, least recently used forgotten
// first). Its fields are validated before anything runs; a bad one is a trial_result with
// status ERROR_* and failure_reason REASON_ERROR, the message naming the field. A trial that
// ran has status OK whatever the grasp did (unreachable, collision, dropped, slipped: in
// failure_reason and the numbers).
//
// Thread-compatible: one execute() at a time per SimExecutor.
#pragma once

#include "mesh/mesh.hpp"
#include "gripper/gripper.hpp"
#include "physics_config.hpp"

#include <quadgrasp/arm_state.hpp>
#include <quadgrasp/execute_request.hpp>
#include <quadgrasp/execute_status.hpp>
#include <quadgrasp/snapshot.hpp>
#include <quadgrasp/trial_result.hpp>

#include <atomic>
#include <cstddef>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace quadgrasp::sim {

struct ExecutorConfig {
  std::string instance_id = "sim";        // `responder` of every reply
  std::vector<std::string> model_roots;   // folders a uri may resolve into (none: uris refused)
  std::size_t max_triangles = 300'000;    // largest mesh accepted
  std::size_t max_objects = 16;           // cache entries kept (one per object_id and per uri file)
  int max_image_side = 2048;              // snapshot_width/height limit, px
  PhysicsConfig physics = default_physics_config();
  /// The gripper simulated when a request's settings send none (planner_settings.gripper_json);
  /// the request's overrides (stroke_m, pad_width_m, ...) apply on top, as in the planner.
  GripperModel gripper = default_gripper();
};

/// Where the executor's messages go (each may be empty: not published).
struct ExecutorSink {
  std::function<void(const quadgrasp::execute_status&)> status;
  std::function<void(const quadgrasp::arm_state&)> arm_state;
  std::function<void(const quadgrasp::snapshot&)> snapshot;
};

class SimExecutor {
 public:
  explicit SimExecutor(ExecutorConfig config);
  ~SimExecutor();
  SimExecutor(const SimExecutor&) = delete;
  SimExecutor& operator=(const SimExecutor&) = delete;

  /// Runs the request to its end and returns its one trial_result (not sent to the sink).
  /// Streams progress into `sink` on the calling thread. `cancel` (may be null) ends a running
  /// trial early: the result is then ERROR_CANCELLED with REASON_TIMEOUT. Never throws for a
  /// bad request; returns an ERROR_INTERNAL result if something unexpected is thrown.
  quadgrasp::trial_result execute(const quadgrasp::execute_request& request, const ExecutorSink& sink,
                                  const std::atomic<bool>* cancel = nullptr);

  /// A trial_result answering `request` with an error (for the daemon's own refusals).
  quadgrasp::trial_result error_result(const quadgrasp::execute_request& request, int8_t status,
                                       const std::string& message) const;

  const ExecutorConfig& config() const;
  std::size_t meshes_cached() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace quadgrasp::sim
