// The service's bridge to the renderer (stage 11, render/): what a snapshot_request asks
// for, in planner terms, and the PNG it gets.
#pragma once

#include "gripper/gripper.hpp"
#include "mesh/mesh.hpp"
#include "planner/planner.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace quadgrasp {

struct SnapshotInput {
  const Mesh* mesh = nullptr;                 // required
  const PlanResult* plan = nullptr;           // the plan the candidate comes from, or null
  const PlanCandidate* candidate = nullptr;   // the candidate to draw, or null (object only)
  GripperModel gripper;
  int width = 640, height = 480;
  std::string view = "iso";                   // iso, front, side, top, grasp
  bool show_clusters = false;
  bool show_contacts = true;
  double error_level = 0.0;                   // m, 0 = the finest of the plan (or 1 mm)
  std::string caption;                        // "" = automatic
};

struct SnapshotOutput {
  int width = 0, height = 0;
  std::string caption;
  std::vector<uint8_t> png;
};

/// Renders (offscreen) and encodes. Throws std::runtime_error (RenderError) on failure.
SnapshotOutput render_snapshot(const SnapshotInput& in);

}  // namespace quadgrasp
