// Stage 11, render: offscreen pictures of an object, its clusters and its grasps (DESIGN.md
// section 3, item 11; docs/method.md section 11). Shared by the daemon (QG_SNAPSHOT) and the
// simulator. In: a Mesh (object frame O, z up), per-face cluster labels, a PlanCandidate and
// the GripperModel. Out: RGB images (top row first) with a caption strip below the 3-D view,
// and PNG bytes.
//
// Drawing: OSMesa (Mesa's llvmpipe, legacy fixed-function GL, depth-tested, one directional
// light, two-sided lighting so inside-out meshes still shade), supersampled and averaged down;
// captions, pressure insets and markers with OpenCV. Orthographic cameras.
//  - render_clusters: a distinct hue per cluster (cluster_color), three-quarter view from
//    20 deg above, azimuth -60 deg (the paper's Fig. 10 left).
//  - render_candidate: the object light grey; the gripper at the candidate pose with the pads
//    at the CONTACT WIDTH (first touch, PlanCandidate::contact_width; not the pressed pose,
//    which is 2 x pad depth narrower), pad 0 red and pad 1 blue (opaque), fingers and palm
//    translucent dark grey with outlines; the pads' pressure centres as yellow dots (on top);
//    each pad's pressure grid as an inset at the right of the view (viridis over 0 .. the
//    larger pad maximum; as seen from the object, fingertip up); a caption with the surface
//    type, contact area per pad (cm2), e_n per pad (mm) and the stability index (mm).
//    Camera: perpendicular to the closing axis (both pads edge-on: the pinch in silhouette),
//    turned about that axis (24 steps of 15 deg) to where the fewest pad sample points are
//    hidden by the object (orthographic ray casts against the mesh) or behind the palm, with a
//    mild preference for looking down 20 deg; framed on the object, the pads, the fingers and
//    the palm's middle (up to 25 mm beyond the fingers; the rest may leave the picture).
//  - contact_sheet: clusters | best convex | best constriction, side by side (one row of the
//    paper's Fig. 10); a kind with no valid grasp gets the object with "no valid ... grasp".
//
// Errors: bad options or input (zero size, empty mesh, labels that do not match the faces,
// non-finite coordinates, a candidate without contacts) and an OSMesa failure throw RenderError
// with a message saying what was wrong. Nothing here touches the planner's state.
#pragma once

#include "gripper/gripper.hpp"
#include "mesh/mesh.hpp"
#include "planner/planner.hpp"

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace quadgrasp {

/// Bad render input or options, or OSMesa could not make a context. what() says which.
class RenderError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// An 8-bit RGB image, rows top to bottom, 3 bytes per pixel, no padding.
struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;
  bool empty() const { return width <= 0 || height <= 0; }
  std::array<std::uint8_t, 3> pixel(int x, int y) const {
    const std::size_t i = 3 * (static_cast<std::size_t>(y) * width + x);
    return {rgb[i], rgb[i + 1], rgb[i + 2]};
  }
};

struct RenderOptions {
  /// The 3-D view in pixels, 8 ..= 4096 each; the caption strip is added below it.
  int width = 640, height = 480;
  std::array<std::uint8_t, 3> background{255, 255, 255};
  /// The view is drawn at this multiple of the size and averaged down (anti-aliasing), 1 ..= 4.
  int supersample = 2;
  /// Caption font (OpenCV Hershey simplex scale); 0 = from the width (0.4 at 320 px).
  double font_scale = 0.0;
  /// Pressure-grid insets at the right of a candidate view.
  bool pressure_insets = true;
};

/// An orthographic camera in the object frame O and how it maps points to the image.
struct Camera {
  Eigen::Vector3d target = Eigen::Vector3d::Zero();      // O, the point at the view centre
  Eigen::Vector3d direction = Eigen::Vector3d::UnitX();  // unit, from the target to the eye
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();         // unit, screen up, _|_ direction
  double half_width = 0.1, half_height = 0.1;            // m, the view's half extents
  int width = 0, height = 0;                             // pixels of the 3-D view
  Eigen::Vector3d right() const { return up.cross(direction); }
  /// Pixel coordinates (x right, y down; the top-left pixel covers [0,1) x [0,1)) of a point.
  Eigen::Vector2d project(const Eigen::Vector3d& p_O) const;
  /// Elevation of the view direction above the O frame's xy plane, degrees.
  double elevation_deg() const;
};

/// What the last render call did: the camera of its 3-D view (none for a contact sheet: the
/// last panel's) and its wall time (view choice, drawing, read-back, captions; context
/// creation excluded: it is context_ms the first time).
struct RenderStats {
  Camera camera;               // the 3-D view is the image's top camera.width x camera.height
  int inset_x = 0;             // first pixel column of the pressure insets (= width: none)
  double render_ms = 0.0;
  double context_ms = 0.0;     // 0 unless this call created the OSMesa context
  int views_tested = 0;        // candidate camera directions scored (0 for a fixed view)
  double hidden_fraction = 0.0;  // of the pad sample points at the chosen view (candidates)
};

/// One OSMesa context (created on first use, made current at the start of every call) and its
/// framebuffer. Not thread-safe: use one Renderer from one thread at a time (any thread; one
/// Renderer per thread for parallel rendering). Movable, not copyable.
class Renderer {
 public:
  /// Throws RenderError for a size outside 8 ..= 4096 or supersample outside 1 ..= 4.
  explicit Renderer(const RenderOptions& options = {});
  ~Renderer();
  Renderer(Renderer&&) noexcept;
  Renderer& operator=(Renderer&&) noexcept;
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  const RenderOptions& options() const;
  /// Create the context now (otherwise the first render does); throws RenderError on failure.
  void ensure_context();
  /// GL_RENDERER and GL_VERSION of the context ("" before it exists).
  std::string gl_renderer() const;
  std::string gl_version() const;

  /// The object coloured by cluster: face_cluster[f] is face f's label (>= 0; -1 = none,
  /// drawn grey), one colour per label (cluster_color). Throws RenderError for an empty mesh,
  /// non-finite coordinates or face_cluster.size() != mesh.num_faces().
  Image render_clusters(const Mesh& mesh, const std::vector<int>& face_cluster,
                        const std::string& caption);
  /// The object grey, one colour per face (face_rgb.size() == num_faces), fixed camera.
  Image render_mesh(const Mesh& mesh, const std::vector<std::array<std::uint8_t, 3>>& face_rgb,
                    const Camera& camera, const std::string& caption);
  /// The grasp: object, gripper at X_OG with the pads at the contact width, pressure insets,
  /// caption "<caption>" then candidate_caption(candidate). Throws RenderError for a bad mesh
  /// or a candidate without a positive contact width. A candidate that is not valid is drawn
  /// all the same (its caption says its status).
  Image render_candidate(const Mesh& mesh, const PlanCandidate& candidate,
                         const GripperModel& gripper, const std::string& caption);
  /// The object alone (grey) in the default three-quarter view with a centred red `message`.
  Image render_message(const Mesh& mesh, const std::string& message, const std::string& caption);
  /// clusters | best convex | best constriction (best_convex / best_constriction of `plan`),
  /// each panel options().width x height plus its caption; captions start with `name`.
  /// `cluster_note` is added to the cluster panel's caption (e.g. "2 mm level, 14 clusters").
  Image contact_sheet(const Mesh& mesh, const std::vector<int>& face_cluster, const PlanResult& plan,
                      const GripperModel& gripper, const std::string& name,
                      const std::string& cluster_note = "");

  /// The view render_candidate chooses (no drawing of the final image; for tests and tools).
  Camera choose_candidate_view(const Mesh& mesh, const PlanCandidate& candidate,
                               const GripperModel& gripper);
  /// About the last render_* / contact_sheet call.
  const RenderStats& last_stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Colour of cluster label k >= 0: hue k * 137.5 deg (golden angle), saturation 0.65, value
/// 0.95 (shading scales the value, not the hue). Label < 0: grey.
std::array<std::uint8_t, 3> cluster_color(int k);
/// Viridis colour of t in [0, 1] (clamped): the pressure map, 0 = no load.
std::array<std::uint8_t, 3> pressure_color(double t);
/// "<surface>[, CC<n>] (rank r | status) | area a0/a1 cm2 | e_n e0/e1 mm | index q mm".
std::string candidate_caption(const PlanCandidate& candidate);
/// The best valid candidate of a convex kind (ellipsoid, cylinder) or of a constriction kind
/// (hyperboloid, two-surface constriction); nullptr when there is none.
const PlanCandidate* best_convex(const PlanResult& plan);
const PlanCandidate* best_constriction(const PlanResult& plan);

/// PNG bytes of an image (OpenCV imencode; RGB in, 8-bit RGB PNG out). Throws RenderError for
/// an empty or inconsistent image.
std::vector<std::uint8_t> encode_png(const Image& image, int compression = 9);
/// Decode PNG (or any format OpenCV reads) bytes into RGB. Throws RenderError.
Image decode_png(const std::vector<std::uint8_t>& bytes);
/// encode_png to a file. Throws RenderError naming the path when it cannot be written.
void write_png(const std::string& path, const Image& image);
/// Images side by side, tops aligned, shorter ones padded below with `background`, `gap`
/// pixels of `gap_color` between them. Throws RenderError for an empty list or image.
Image hstack(const std::vector<Image>& images, std::array<std::uint8_t, 3> background = {255, 255, 255},
             int gap = 0, std::array<std::uint8_t, 3> gap_color = {200, 200, 200});

}  // namespace quadgrasp
