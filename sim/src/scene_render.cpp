#include "scene_render.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

namespace quadgrasp::sim {

namespace {

using Rgb = std::array<std::uint8_t, 3>;

struct Builder {
  std::vector<Eigen::Vector3d> v;
  std::vector<Eigen::Vector3i> t;
  std::vector<Rgb> rgb;

  /// A box of edge lengths `size` about X's origin along X's axes, outward-facing triangles.
  /// Shrunk by 10 um a side so that boxes that touch (a pad on its finger) share no corners:
  /// build_mesh would weld them and drop the coincident faces as duplicates.
  void box(const Eigen::Isometry3d& X, const Eigen::Vector3d& size_in, Rgb colour) {
    const Eigen::Vector3d size = (size_in.array() - 2e-5).max(1e-6).matrix();
    const int base = static_cast<int>(v.size());
    for (int i = 0; i < 8; ++i) {
      const Eigen::Vector3d c(((i & 1) ? 0.5 : -0.5) * size.x(), ((i & 2) ? 0.5 : -0.5) * size.y(),
                              ((i & 4) ? 0.5 : -0.5) * size.z());
      v.push_back(X * c);
    }
    // Faces as quads of corner indices, counter-clockwise from outside.
    static const int q[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& f : q) {
      t.emplace_back(base + f[0], base + f[1], base + f[2]);
      t.emplace_back(base + f[0], base + f[2], base + f[3]);
      rgb.push_back(colour);
      rgb.push_back(colour);
    }
  }

  /// A square-section bar of side `width` from a to b (nothing when they coincide).
  void bar(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double width, Rgb colour) {
    const Eigen::Vector3d d = b - a;
    const double len = d.norm();
    if (len < 1e-6) return;
    const Eigen::Vector3d z = d / len;
    Eigen::Vector3d x = z.unitOrthogonal();
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.linear().col(0) = x;
    X.linear().col(1) = z.cross(x);
    X.linear().col(2) = z;
    X.translation() = 0.5 * (a + b);
    box(X, Eigen::Vector3d(width, width, len), colour);
  }
};

}  // namespace

Image render_scene(Renderer& renderer, const SceneState& s, const std::string& caption) {
  if (!s.object || s.object->triangles.empty()) throw RenderError("render_scene: no object mesh");
  Builder b;
  // The object.
  const Rgb object_rgb{205, 205, 200};
  for (const auto& p : s.object->vertices) b.v.push_back(s.X_WO * p);
  for (const auto& tri : s.object->triangles) {
    b.t.push_back(tri);
    b.rgb.push_back(object_rgb);
  }
  const Eigen::Vector3d p_obj = s.X_WO.translation();
  const Eigen::Vector3d p_grip = s.X_WG.translation();

  // The table top: a thin slab under the object and the gripper.
  {
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    const Eigen::Vector3d mid = 0.5 * (p_obj + p_grip);
    X.translation() = Eigen::Vector3d(mid.x(), mid.y(), s.table_top_z - 0.005);
    b.box(X, Eigen::Vector3d(0.5, 0.5, 0.01), Rgb{176, 148, 112});
  }

  // The gripper at the current opening.
  const double opening =
      std::clamp(s.opening_m, s.gripper.stroke.min_opening_m, s.gripper.stroke.max_opening_m);
  for (const GripperBox& g : gripper_boxes(s.gripper, opening)) {
    Rgb c{80, 80, 86};
    if (g.part == "pad0") c = {210, 40, 40};
    if (g.part == "pad1") c = {40, 80, 210};
    b.box(s.X_WG * g.X_GB, g.size, c);
  }

  // The arm: bars between successive joint origins and on to the flange.
  const auto frames = joint_frames(s.arm, s.q);
  Eigen::Vector3d prev = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const Eigen::Vector3d p = frames[i].translation();
    b.bar(prev, p, i < 4 ? 0.09 : 0.07, Rgb{235, 140, 30});
    prev = p;
  }

  MeshLoadOptions o;
  o.weld_tolerance = 0.0;
  o.degenerate_area = 0.0;
  const Mesh scene = build_mesh(b.v, b.t, "scene", o);
  if (scene.num_faces() != b.rgb.size())
    throw RenderError("render_scene: the scene lost faces while building (" + std::to_string(scene.num_faces()) +
                      " of " + std::to_string(b.rgb.size()) + ")");

  // A three-quarter view from beyond the table (the arm behind the object), 25 deg down,
  // centred on the gripper; framed on the gripper and the object with room for the fingers.
  Camera cam;
  const double az = -0.6, el = 0.44;  // rad: the eye at +x (past the object), -y, above
  cam.direction = Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
  cam.up = (Eigen::Vector3d::UnitZ() - cam.direction.z() * cam.direction).normalized();
  const Eigen::Vector3d bb_min = s.object->report.bbox_min, bb_max = s.object->report.bbox_max;
  double extent = 0.0;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d c((i & 1) ? bb_max.x() : bb_min.x(), (i & 2) ? bb_max.y() : bb_min.y(),
                            (i & 4) ? bb_max.z() : bb_min.z());
    extent = std::max(extent, (s.X_WO * c - p_grip).norm());
  }
  cam.target = p_grip;
  const double aspect = static_cast<double>(renderer.options().width) / renderer.options().height;
  cam.half_height = std::clamp(1.15 * extent + 0.04, 0.08, 0.6);
  cam.half_width = cam.half_height * aspect;
  return renderer.render_mesh(scene, b.rgb, cam, caption);
}

}  // namespace quadgrasp::sim
