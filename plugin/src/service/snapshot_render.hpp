// The service's bridge to the renderer (stage 11, render/): what a snapshot_request asks
// for, in planner terms, and the PNG it gets.
#pragma once

#include "gripper/gripper.hpp"
#include "mesh/mesh.hpp"
#include "planner/planner.hpp"

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace quadgrasp {

class Renderer;

struct SnapshotInput {
  const Mesh* mesh = nullptr;                 // required
  std::string name;                           // object name for captions
  const PlanResult* plan = nullptr;           // the plan the candidate comes from, or null
  const PlanCandidate* candidate = nullptr;   // the candidate to draw, or null (object only)
  GripperModel gripper;
  int width = 640, height = 480;              // the whole image's 3-D view (a sheet: all panels)
  /// iso, front, side, top: the object from there; grasp: the candidate's automatic view
  /// (a candidate is always drawn from its automatic view); sheet: clusters | best convex |
  /// best constriction of the plan.
  std::string view = "iso";
  bool show_clusters = false;
  const std::vector<int>* face_cluster = nullptr;  // labels for show_clusters / sheet
  std::string cluster_note;                   // e.g. "1 mm level, 7 clusters"
  std::string caption;                        // "" = automatic
};

struct SnapshotOutput {
  int width = 0, height = 0;
  std::string view;
  std::string caption;
  std::vector<uint8_t> png;
};

/// Owns one offscreen renderer (re-made when the image size changes). One thread at a time.
class SnapshotRenderer {
 public:
  SnapshotRenderer();
  ~SnapshotRenderer();
  /// Renders and encodes. Throws RenderError (std::runtime_error) on failure.
  SnapshotOutput render(const SnapshotInput& in);
  double last_render_ms() const { return last_ms_; }

 private:
  std::unique_ptr<Renderer> r_;
  int w_ = 0, h_ = 0;
  double last_ms_ = 0.0;
};

}  // namespace quadgrasp
