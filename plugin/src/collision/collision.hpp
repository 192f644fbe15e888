// Stage 6, collision (DESIGN.md section 3; the exclusions of Fig. 3): is a grasp candidate free
// of undesirable contact? In, once per object: the object mesh in its frame O and an optional
// support plane (the table top). In, per candidate: the gripper model, the gripper pose X_OG,
// the opening, the target patch (sorted triangle indices the pads are meant to touch) and a
// CollisionRequest. Out: a CollisionResult with flags object / support / approach, the first
// offending part, the number of non-target triangles hit, and optionally the clearance.
//
// What is checked. The gripper's parts (gripper_boxes(): palm, finger0, finger1, pad0, pad1)
// against (a) the object's triangles outside the target patch; the pads' contact faces are
// shrunk back by pad_allowance_m for this check only, because soft pads are meant to press
// into the target (and may graze its rim) a little; (b) the support plane's solid side, with
// the full pads; (c) optionally the same along the approach path. Triangles are tested as a
// surface: a part lying wholly inside the closed object without crossing a triangle is not
// seen at the final pose (the approach sweep from outside sees it).
//
// How (FCL 0.7, types kept out of this header). The mesh is split once into spatial chunks of
// at most 128 faces (median splits), each with its own BVH (fcl::BVHModel<OBBRSS>) and bounds;
// a query skips chunks whose bounds it misses. The target patch is excluded in one of two ways
// that give the same triangles: (1) by default, the chunks of the whole mesh are queried and
// FCL's contacts on target triangles are dropped by triangle id (every contact is listed, so
// object_triangles_hit is exact, and a new target set costs nothing extra); (2) when the target
// set's complement is cached, its chunks are queried instead, so no target triangle is tested.
// A complement reuses every chunk the target does not touch and rebuilds only the touched ones;
// it is built for clearance (FCL's distance cannot skip primitives) or on request
// (build_complement) and cached, keyed by the sorted face list, at most kMaxCachedTargetSets,
// oldest dropped first. Distances are searched chunk by chunk in order of their bounds' gap,
// each FCL query seeded with the best distance so far so that it prunes. The support plane is
// exact in closed form (a box meets a half-space iff one of its corners does; clearance =
// lowest corner height), which needs neither fcl::Halfspace nor a large box nor libccd.
//
// The approach path: the gripper at the same opening moved from X_OG translated by
// -approach.distance_m along G's z to X_OG. Every part is axis-aligned in G and the motion is a
// translation along G's z, so the volume a part sweeps is exactly the part's box extended by
// the distance along -z; approach_steps = 0 (the default) checks that swept box, exact and
// one query per part; approach_steps = N > 0 checks N + 1 poses instead (pre-grasp and final
// included). The approach flag covers the whole path including the final pose, so a pose that
// collides at the end also sets it; flags == kCollisionApproach means only the way in is
// blocked.
//
// Threads: check() is const and safe to call from several threads on one scene at the same
// time (the BVHs are only read; the complement cache is behind a mutex). Moving or destroying
// a scene while it is queried is not.
//
// Bad input (non-finite or non-rigid pose, opening outside the stroke, target faces unsorted,
// repeated or out of range, pad allowance outside [0, pad thickness), negative steps, an empty
// or non-finite mesh, a non-finite support point, a non-unit support normal) throws
// std::invalid_argument naming the argument and the value; a bad gripper model throws
// GripperError from GripperModel::validate(). Colliding is an outcome, never an exception.
#pragma once

#include "gripper/gripper.hpp"
#include "mesh/mesh.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstddef>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace quadgrasp {

/// CollisionResult::flags bits (values fixed by the bus contract).
constexpr int kCollisionObject = 1;
constexpr int kCollisionSupport = 2;
constexpr int kCollisionApproach = 4;

/// The table top in the object frame: everything on the far side of the plane from the normal
/// (n . (p - point) < 0) is solid. normal_O must be a unit vector (|norm - 1| <= 1e-6).
struct SupportPlane {
  Eigen::Vector3d point_O = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal_O = Eigen::Vector3d::UnitZ();
};

struct CollisionRequest {
  /// Which parts to check.
  bool check_palm = true;
  bool check_fingers = true;
  bool check_pads = true;
  /// The pads' contact faces moved back (away from the object, into the layer) by this much for
  /// the object check and the object clearance; in [0, pad.thickness_m). Typically the planned
  /// press depth (2 mm) plus a margin. The support check uses the full pads.
  double pad_allowance_m = 0.0;
  /// Check the support plane when the scene has one.
  bool check_support = true;
  /// Fill clearance_m (FCL distance, see CollisionResult). Builds and caches the target set's
  /// complement on first use.
  bool compute_clearance = false;
  /// Build and cache the target set's complement now even without clearance: the object check
  /// then never tests target triangles (measured ~5x faster per check on a 10k-triangle object
  /// whose pads press the target; a build costs ~3-5 ms, worth it from ~20 checks per set).
  bool build_complement = false;
  /// Check the approach path (see the header comment); 0 steps = exact swept boxes.
  bool check_approach = false;
  int approach_steps = 0;
};

struct CollisionResult {
  bool collides = false;            // flags != 0
  int flags = 0;                    // kCollisionObject | kCollisionSupport | kCollisionApproach
  /// The first part, in the order palm, finger0, finger1, pad0, pad1, that hits the object or
  /// the support at the final pose; else the first that hits on the approach path; "" when
  /// nothing collides.
  std::string part;
  /// Distinct object triangles outside the target hit by any checked part at the final pose.
  int object_triangles_hit = 0;
  /// Smallest distance over the checked parts to the object outside the target patch and to the
  /// support plane's solid side: 0 for a part touching the object, the (negative) signed depth
  /// of its lowest corner for a part in the support plane; +inf when there is nothing to measure
  /// against; NaN when not computed. FCL's distance is exact up to its GJK tolerance (~1e-6 m).
  double clearance_m = std::numeric_limits<double>::quiet_NaN();
  std::string clearance_part;       // the part at clearance_m ("" when not computed)
};

/// The object and its support plane, built once, queried per candidate.
class CollisionScene {
 public:
  static constexpr std::size_t kMaxCachedTargetSets = 64;

  /// Copies what it needs from mesh_O (vertices and triangles); builds the object's BVH.
  explicit CollisionScene(const Mesh& mesh_O, std::optional<SupportPlane> support = std::nullopt);
  ~CollisionScene();
  CollisionScene(CollisionScene&&) noexcept;
  CollisionScene& operator=(CollisionScene&&) noexcept;
  CollisionScene(const CollisionScene&) = delete;
  CollisionScene& operator=(const CollisionScene&) = delete;

  /// target_faces: strictly increasing triangle indices of the target patch (may be empty).
  CollisionResult check(const GripperModel& gripper, const Eigen::Isometry3d& X_OG,
                        double opening_m, const std::vector<int>& target_faces,
                        const CollisionRequest& request = {}) const;

  std::size_t num_faces() const;
  const std::optional<SupportPlane>& support() const;
  /// Complement BVHs currently cached (for tests and benchmarks).
  std::size_t cached_target_sets() const;
  void clear_cache() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace quadgrasp
