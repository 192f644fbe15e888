// Winkler pad contacts sampled on a grid (sim/README.md "Pad contacts"). In: the object mesh (O
// frame) and, per query, a pad frame X_OP (origin at the centre of the pad's contact face, x
// along the pad width, y along its length, z the face normal pointing at the object), the pad's
// width, length and soft-layer thickness and the grid size. Out: for each grid cell centre
// (u, v) the object's surface point met first by the ray from (u, v, -thickness) along +z
// through a triangle facing the pad, when it lies behind the face (z < 0): depth = -z. A
// triangle marked two-sided (a shell with no inside: an open bottle, a label strip, a single-
// sided sheet) faces the pad from either side.
// Independent of the mesh's tessellation beyond its geometry. An axis-aligned box tree over the
// triangles keeps a query to the triangles near the pad.
#pragma once

#include "mesh/mesh.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <vector>

namespace quadgrasp::sim {

struct PadSample {
  int i = 0, j = 0;                              // grid cell (width, length)
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();  // point in the pad plane, m
  Eigen::Vector3d p_O = Eigen::Vector3d::Zero(); // surface point in O
  double depth = 0.0;                            // > 0, m
  int points = 1;                                // fine points in contact it stands for
};

/// Lumps fine samples (grid nu*sub x nv*sub, `fine`) into one per coarse cell of the nu x nv
/// grid: `points` fine points in contact, depth their mean, uv and p_O their depth-weighted
/// centroid (the pressure centre: with stiffness k * fine cell area * points, the lumped
/// contact carries the same force and first moment as the fine ones).
std::vector<PadSample> lump(const std::vector<PadSample>& fine, int sub);

class PadSampler {
 public:
  /// flip = the mesh's triangles face inwards (use them reversed).
  explicit PadSampler(const Mesh& mesh, bool flip = false);
  /// Given triangles (wound outwards where they have an inside) and, per triangle, whether it
  /// is two-sided (empty: none is).
  PadSampler(std::vector<Eigen::Vector3d> vertices, std::vector<Eigen::Vector3i> triangles,
             std::vector<unsigned char> two_sided);

  /// The triangles near a pad from an earlier query, reusable while the pad stays within
  /// `margin` of where it was (the query box was grown by it): same results, fewer tree walks.
  struct Cache {
    bool valid = false;
    Eigen::Isometry3d X_OP = Eigen::Isometry3d::Identity();
    std::vector<int> triangles;
    double margin = 0.0005;  // m
  };

  /// Appends the cells in contact to `out` (cleared first); returns their number.
  int sample(const Eigen::Isometry3d& X_OP, double width, double length, double thickness,
             int nu, int nv, std::vector<PadSample>* out, Cache* cache = nullptr) const;

  /// Conservative: false only if no triangle can touch the box of half sizes `half` at X_OB (O
  /// frame), grown by `margin` (each triangle's bounds in the box frame against the box).
  bool may_touch_box(const Eigen::Isometry3d& X_OB, const Eigen::Vector3d& half, double margin) const;

  /// The triangles whose bounds may overlap the box of half sizes `half` at X_OB (O frame):
  /// tree nodes and triangle bounds tested along O's and the box's axes. Appended to out.
  void query_box(const Eigen::Isometry3d& X_OB, const Eigen::Vector3d& half, std::vector<int>* out,
                 bool first_only = false) const;

  /// The triangles whose boxes overlap [lo, hi] (O frame), appended to out.
  void query(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, std::vector<int>* out) const;

 private:
  struct Node {
    Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();
    int left = -1, right = -1;  // children, or -1 for a leaf
    int first = 0, count = 0;   // leaf: range in order_
  };
  int build(int first, int count);
  void index();
  std::vector<Eigen::Vector3d> vertices_;
  std::vector<Eigen::Vector3i> triangles_;
  std::vector<Eigen::Vector3d> normals_;    // unit (zero for a degenerate triangle)
  std::vector<unsigned char> two_sided_;    // per triangle
  std::vector<Node> nodes_;
  std::vector<int> order_;
  std::vector<Eigen::Vector3d> tlo_, thi_;
  mutable std::vector<int> scratch_;
};

}  // namespace quadgrasp::sim
