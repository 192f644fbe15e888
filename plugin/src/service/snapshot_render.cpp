#include "service/snapshot_render.hpp"

#include "render/render.hpp"

#include <cmath>

namespace quadgrasp {

SnapshotRenderer::SnapshotRenderer() = default;
SnapshotRenderer::~SnapshotRenderer() = default;

namespace {

/// A fixed orthographic camera around the mesh's bounding box: "iso" (azimuth -60 deg,
/// 20 deg up), "front" (from -y), "side" (from +x), "top" (from +z, screen up = +y).
Camera fixed_camera(const Mesh& mesh, const std::string& view, int w, int h) {
  Camera c;
  const Eigen::Vector3d lo = mesh.report.bbox_min, hi = mesh.report.bbox_max;
  c.target = 0.5 * (lo + hi);
  const double deg = M_PI / 180.0;
  if (view == "front") c.direction = -Eigen::Vector3d::UnitY();
  else if (view == "side") c.direction = Eigen::Vector3d::UnitX();
  else if (view == "top") c.direction = Eigen::Vector3d::UnitZ();
  else c.direction = Eigen::Vector3d(std::cos(20 * deg) * std::cos(-60 * deg), std::cos(20 * deg) * std::sin(-60 * deg),
                                     std::sin(20 * deg));
  c.direction.normalize();
  const Eigen::Vector3d up_hint = view == "top" ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitZ();
  c.up = (up_hint - up_hint.dot(c.direction) * c.direction).normalized();
  c.width = w;
  c.height = h;
  // Fit the projected bounding box with a 10 % margin, keeping the pixel aspect.
  double hw = 0, hh = 0;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d p((i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(), (i & 4) ? hi.z() : lo.z());
    const Eigen::Vector3d d = p - c.target;
    hw = std::max(hw, std::abs(d.dot(c.right())));
    hh = std::max(hh, std::abs(d.dot(c.up)));
  }
  hw *= 1.1;
  hh *= 1.1;
  const double aspect = static_cast<double>(w) / h;
  if (hw / hh < aspect) hw = hh * aspect;
  else hh = hw / aspect;
  c.half_width = hw;
  c.half_height = hh;
  return c;
}

}  // namespace

SnapshotOutput SnapshotRenderer::render(const SnapshotInput& in) {
  if (!in.mesh) throw RenderError("snapshot: no mesh");
  const bool sheet = in.view == "sheet";
  const int pw = sheet ? std::max(16, in.width / 3) : in.width;
  if (!r_ || w_ != pw || h_ != in.height) {
    RenderOptions o;
    o.width = pw;
    o.height = in.height;
    r_ = std::make_unique<Renderer>(o);
    w_ = pw;
    h_ = in.height;
  }
  SnapshotOutput out;
  Image img;
  const std::string name = in.name.empty() ? "object" : in.name;
  if (sheet) {
    if (!in.plan) throw RenderError("snapshot: the sheet view needs a plan of the object");
    if (!in.face_cluster) throw RenderError("snapshot: the sheet view needs the clustering");
    img = r_->contact_sheet(*in.mesh, *in.face_cluster, *in.plan, in.gripper, name, in.cluster_note);
    out.view = "sheet";
    out.caption = in.caption.empty() ? name + ": clusters | best convex | best constriction" : in.caption;
  } else if (in.candidate) {
    const std::string cap = in.caption.empty() ? name + ": candidate " + std::to_string(in.candidate->id) : in.caption;
    img = r_->render_candidate(*in.mesh, *in.candidate, in.gripper, cap);
    out.view = "grasp";
    out.caption = cap + " | " + candidate_caption(*in.candidate);
  } else {
    std::vector<std::array<std::uint8_t, 3>> rgb(in.mesh->num_faces(), {200, 200, 200});
    std::string cap = in.caption;
    if (in.show_clusters) {
      if (!in.face_cluster) throw RenderError("snapshot: no clustering to colour by");
      for (std::size_t f = 0; f < rgb.size(); ++f) rgb[f] = cluster_color((*in.face_cluster)[f]);
      if (cap.empty()) cap = name + (in.cluster_note.empty() ? "" : ": " + in.cluster_note);
    } else if (cap.empty()) {
      cap = name;
    }
    img = r_->render_mesh(*in.mesh, rgb, fixed_camera(*in.mesh, in.view, pw, in.height), cap);
    out.view = in.view;
    out.caption = cap;
  }
  last_ms_ = r_->last_stats().render_ms;
  out.width = img.width;
  out.height = img.height;
  out.png = encode_png(img, 6);
  return out;
}

}  // namespace quadgrasp
