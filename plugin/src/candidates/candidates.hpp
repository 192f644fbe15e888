// Stage 5, grasp candidates (paper section IV). In: the bounded surfaces and boundaries of one
// clustering level. Out: parallel-gripper poses X_OG with their nominal width:
//   ellipsoid 24      approach along +-r1, +-r2, +-r3 (6) x closing along the 4 other +-r (IV-A),
//   elliptic cylinder 24  approach +-r1, +-r2 (4) x closing +- the other (2) x the middle point
//                     and +-l/4 along the generatrix (IV-B),
//   one-sheet hyperboloid 8  at the smallest section, approach +-r1, +-r2 x closing +- the other,
//   constriction 16   per surface of the pair, the axes of its CCP ellipse (eq. 4) x 8 (IV-D),
//   planar pair       (not in the paper) two opposite flat faces (surfaces/planar.hpp): closing
//                     along their normal, approach directions every 360/angles degrees in the
//                     mid-plane, at up to `positions` points of the overlap where the pad fits,
//                     the most central first (generate_planar_candidates).
// Gripper frame G (bus contract): z = approach (palm towards the object), y = closing, x = y x z,
// origin at the grasp point midway between the pads. The pads' width runs along x, which is the
// generatrix / the CCP normal for cylinders, hyperboloids and constrictions.
#pragma once

#include "surfaces/planar.hpp"
#include "surfaces/profile.hpp"
#include "surfaces/surfaces.hpp"

#include <Eigen/Geometry>

#include <string>
#include <vector>

namespace quadgrasp {

/// The surface a candidate grasps. Values equal the bus's grasp_candidate.surface_type.
/// kPlanar and kProfile are not in the paper: a planar pair (surfaces/planar.hpp) and a
/// constriction found from the mesh's width profile (surfaces/profile.hpp).
enum class GraspSurface : int {
  kEllipsoid = 1, kCylinder = 2, kHyperboloid = 3, kConstriction = 4, kPlanar = 5, kProfile = 6
};
/// "ellipsoid", "cylinder", "hyperboloid", "constriction", "planar", "profile"
const char* to_string(GraspSurface s);
/// A grasp on a constricted part: a hyperboloid's waist, a constriction, a width-profile neck.
bool is_constriction(GraspSurface s);
/// Number of the paper's candidate patterns of the type: 24, 24, 8, 16 (0 for planar pairs and
/// width-profile constrictions, which are all the search's).
int pattern_count(GraspSurface s);

struct Candidate;
/// A candidate of the grasp search, not one of the paper's patterns (pattern >= pattern_count).
bool is_search_candidate(const Candidate& c);

struct Candidate {
  GraspSurface surface = GraspSurface::kEllipsoid;
  int pattern = 0;                 // 0 .. pattern_count - 1
  std::vector<int> clusters;       // indices into Approximation::clusters (1, or 2 for a constriction)
  std::vector<int> nodes;          // their MergeTree nodes (the same surface at several levels)
  int boundary = -1;               // index into SurfaceSet::boundaries for a constriction
  int planar_pair = -1;            // index into the planar pairs for a planar grasp (clusters
                                   // then holds its two region indices)
  int profile = -1;                // index into the width-profile constrictions (no clusters)
  Eigen::Isometry3d X_OG = Eigen::Isometry3d::Identity();
  double width = 0.0;              // object width along the closing axis from the quadric, m
  /// False when the quadric's contact points lie outside the bounded surface (the cluster does
  /// not reach them); `reason` says which.
  bool on_surface = true;
  std::string reason;

  Eigen::Vector3d approach() const { return X_OG.linear().col(2); }
  Eigen::Vector3d closing() const { return X_OG.linear().col(1); }
  Eigen::Vector3d position() const { return X_OG.translation(); }
};

/// The frame with z = approach, y = closing (orthogonalised against approach), x = y x z.
/// Throws std::invalid_argument for non-finite or parallel directions.
Eigen::Isometry3d gripper_frame(const Eigen::Vector3d& grasp_point, const Eigen::Vector3d& approach,
                                const Eigen::Vector3d& closing);

struct CandidateOptions {
  /// A contact point counts as on the bounded surface when the cluster reaches within this
  /// fraction of the radius of it along the closing axis...
  double reach_fraction = 0.9;
  /// ...and within this distance of it along the other axes, m.
  double reach_tolerance = 0.002;
  /// The search beyond the paper's patterns (docs/method.md, "The grasp search"): after each
  /// surface's paper patterns, the approach turned about each closing axis every 360/angles
  /// degrees, at the paper's grasp point and at points along the surface: a cylinder's middle and
  /// +-max(pad, l/4), a hyperboloid's waist and +-pad/2 along its axis, a constriction's CCP and
  /// +-pad/2 along its normal (into each surface). The width and grasp point come from the
  /// quadric's two crossings of the closing line. false: the paper's patterns only.
  bool search = false;
  int angles = 8;                  // a multiple of 4 (the paper's directions are among them)
  double pad_width = 0.02;         // m, sets the spacing of the grasp points
};

/// All candidates of one level, in a fixed order (surfaces by cluster index, then boundaries).
std::vector<Candidate> generate_candidates(const SurfaceSet& surfaces,
                                           const CandidateOptions& options = {});

struct PlanarCandidateOptions {
  double pad_width = 0.02, pad_length = 0.03;  // m
  /// The pad scaled by this about its centre must lie on both faces (a flat face with rounded
  /// edges narrower than the pad is still grasped; the contact is then taken from the mesh).
  double cover = 0.8;
  int angles = 12;                 // approach directions in the mid-plane, evenly spaced
  int positions = 3;               // most grasp points per direction
  double spacing = 0.01;           // m: the lattice of points tried over the overlap
  double min_separation = 0.03;    // m: between the points kept for one direction
};

/// Candidates on width-profile constrictions, in order, then closing sign, then approach
/// direction (pattern = sign * angles + direction): the grasp point midway between the two
/// extreme section points, closing along the constriction's direction, the approach turned
/// about the closing axis every 360/angles degrees from the horizontal (axis x closing) towards
/// -axis (90 degrees: from above).
std::vector<Candidate> generate_profile_candidates(const std::vector<ProfileConstriction>& constrictions, int angles);

/// Candidates on planar pairs, in pair order, then direction, then point, then closing sign
/// (pattern = (direction * positions + point) * 2 + sign). The grasp point lies in the
/// mid-plane, closing along the pair's normal, the pad's width along x = y cross z.
std::vector<Candidate> generate_planar_candidates(const std::vector<PlanarPair>& pairs,
                                                  const PlanarCandidateOptions& options = {});

}  // namespace quadgrasp
