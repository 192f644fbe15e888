// Pictures of a trial in progress (execute_request.snapshot_flags): the world W at one instant:
// the table top, the object at X_WO, the gripper at X_WG with the fingers at the current
// opening, and the PA10's links as boxes between its joint origins. Drawn with the shared
// renderer (plugin/src/render, Renderer::render_mesh) from a fixed three-quarter view
// centred on the gripper, framed on the gripper and the object.
#pragma once

#include "gripper/gripper.hpp"
#include "mesh/mesh.hpp"
#include "reach/pa10.hpp"
#include "render/render.hpp"

#include <Eigen/Geometry>

#include <string>

namespace quadgrasp::sim {

struct SceneState {
  const Mesh* object = nullptr;                  // in O
  Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d X_WG = Eigen::Isometry3d::Identity();
  double opening_m = 0.1;                        // pad to pad, clamped into the stroke
  JointVector q = JointVector::Zero();
  double table_top_z = 0.10;
  GripperModel gripper = default_gripper();
  ArmModel arm = pa10_default();
};

/// The scene as one image (view width x height plus the caption strip). Throws RenderError.
Image render_scene(Renderer& renderer, const SceneState& scene, const std::string& caption);

}  // namespace quadgrasp::sim
