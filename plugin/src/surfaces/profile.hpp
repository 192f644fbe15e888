// Stage 4c, constrictions from the width profile: the narrowest sections of the mesh itself
// along an axis (a bottle's neck under its cap, a glass's stem, a toy's waist), found without
// the quadric clustering, which on real meshes often cuts such a neck into pieces whose common
// cutting plane is no constriction (section IV-D) or does not reach both contact points.
// In: a Mesh and an axis. The mesh is sliced every `step` along the axis; per slice and per
// closing direction (evenly over 180 degrees in the slice plane) the width is the extent of the
// section's points along the direction. A constriction is a slice whose width w is the smallest
// within +-`flat` along the axis, at most `max_width`, and grows to need = max(w + min_growth,
// w min_ratio) both above and below: walking away from the slice, through the neck's plateau
// (widths under need, none narrower than w - min_growth, no gap in the sections), the width
// reaches need within max_plateau + window (a wine glass's 65 mm stem is one plateau). Out: per constriction the slice,
// the closing direction and the two extreme section points (where the pads touch first).
// Deterministic: slices bottom to top, directions in order; one constriction per neck and
// direction (the middle of a flat-bottomed minimum).
#pragma once

#include "mesh/mesh.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <vector>

namespace quadgrasp {

struct ProfileOptions {
  double step = 1e-3;        // m between slices
  int directions = 8;        // closing directions over 180 degrees
  double flat = 3e-3;        // m: the minimum over +-flat along the axis
  double window = 0.03;      // m: where the width must grow, above and below...
  double max_plateau = 0.1;  // m: ...past a plateau of at most this length
  double min_growth = 2e-3;  // m: by at least this...
  double min_ratio = 1.05;   // ...and this factor, on both sides
  double max_width = 0.15;   // m: wider necks are no use to the gripper
  double end_margin = 5e-3;  // m: no constriction this close to the mesh's ends along the axis
  int max_slices = 2000;     // a longer object gets coarser slices
  /// The pads' press past first touch per side, m: a neck's `within_press` is measured against
  /// it, and a shallow groove (reported apart) is one less deep than it per side.
  double press_depth = 2e-3;
  /// A shallow groove grows by at least this on both sides (at the slices; its depth is then
  /// measured at 1/10 of the step about them), m.
  double groove_growth = 5e-4;
  double groove_min_depth = 1e-3;  // m per side, measured finely: shallower ones are not reported
};

struct ProfileConstriction {
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();     // unit
  double height = 0.0;                                 // along the axis (axis . x), m
  Eigen::Vector3d closing = Eigen::Vector3d::UnitX();  // unit, perpendicular to the axis
  Eigen::Vector3d point0 = Eigen::Vector3d::Zero();    // extreme section point along -closing
  Eigen::Vector3d point1 = Eigen::Vector3d::Zero();    // along +closing
  double width = 0.0;                                  // (point1 - point0) . closing, m
  double below = 0.0, above = 0.0;                     // the widths where it has grown to need, m
  /// Along the axis, how long the neck stays within 2 press_depth of its width (the part a
  /// flat pad pressed past first touch can reach into), m.
  double within_press = 0.0;
  /// Per side, how much the section widens to `below`/`above`: (min(below, above) - width) / 2, m
  /// (for a shallow groove, below and above are its rims: the widest sections within 2 flat).
  double depth = 0.0;
};

/// The width profile along `axis` (unit): widths[d][k] at slice k (height h0 + k step) for
/// direction d (angle pi d / directions from a fixed in-plane reference); NaN where the slice
/// meets nothing.
struct WidthProfile {
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d ref = Eigen::Vector3d::UnitX();  // direction 0
  double h0 = 0.0, step = 1e-3;
  std::vector<std::vector<double>> widths;
  Eigen::Vector3d direction(int d) const;
};
WidthProfile width_profile(const Mesh& mesh, const Eigen::Vector3d& axis, const ProfileOptions& options = {});

/// Constrictions along `axis`, bottom to top. With `shallow`, also the grooves that grow by
/// min_growth but not by min_ratio and are groove_min_depth to press_depth deep per side (a lid's seam on
/// a jar): too shallow for a pad, reported so that a plan can say why they get no grasp (one
/// per groove, in its narrowest direction). Throws std::invalid_argument for bad options.
std::vector<ProfileConstriction> find_profile_constrictions(const Mesh& mesh, const Eigen::Vector3d& axis,
                                                            const ProfileOptions& options = {},
                                                            std::vector<ProfileConstriction>* shallow = nullptr);

}  // namespace quadgrasp
