// Stage 4, bounded surfaces and constrictions (paper section IV-D, eqs. (3)-(4), Fig. 6).
// In: a Mesh and its Approximation at one error level. Out: per cluster its bounded quadric
// surface (extents along the principal axes, a cylinder's end faces and length l, a one-sheet
// hyperboloid's smallest section), and per pair of adjacent clusters their boundary with the
// common cutting plane (CCP), the ellipse check and the constriction check.
//
// Decisions (docs/method.md, "Bounded surfaces and constrictions"):
// - Extents are those of the cluster's vertices along the canonical axes about the centre.
// - A hyperboloid's smallest section is its waist (z' = 0) when the waist lies inside the
//   cluster's extent along the axis; otherwise the surface only flares (it has no constriction
//   of its own) and gets no hyperboloid grasps.
// - The CCP is shifted "towards the surface's centre" in the sense of the side of the plane the
//   cluster lies on (its area centroid), which is well defined for cylinders too.
// - A boundary must go round: its points, seen from their mean in the CCP, must cover
//   `min_coverage` of the full turn, and lie close to the plane; a seam along a side is no
//   constriction even if its plane happens to cut two ellipses.
#pragma once

#include "clustering/approximate.hpp"
#include "mesh/mesh.hpp"

#include <Eigen/Core>

#include <string>
#include <vector>

namespace quadgrasp {

struct SurfaceOptions {
  /// Finger (pad) width along the CCP normal: the CCP' of Fig. 6 is the CCP moved half of it, m.
  double finger_width = 0.02;
  /// Fraction of the full turn the boundary points must cover around their mean (36 bins).
  double min_coverage = 0.75;
  /// RMS distance of the boundary points from the CCP, relative to the mean section radius,
  /// above which the boundary is not planar enough for a CCP.
  double max_planarity = 0.15;
  /// Fewest distinct boundary vertices for a CCP.
  int min_boundary_points = 8;
  /// A CCP' area counts as larger when s' > s * (1 + growth_tolerance).
  double growth_tolerance = 1e-6;
};

/// A plane section of a quadric (eq. (4)): q'_x x^2 + q'_y y^2 = 1 about `center` in the plane.
struct Section {
  bool ellipse = false;                          // q'_x > 0 and q'_y > 0
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis1 = Eigen::Vector3d::Zero();  // in-plane principal axes, unit
  Eigen::Vector3d axis2 = Eigen::Vector3d::Zero();
  double qx = 0.0, qy = 0.0;                     // q'_x (along axis1) >= q'_y, 1/m^2
  double r1 = 0.0, r2 = 0.0;                     // semi-axes 1/sqrt(q') (r1 <= r2), m
  double area = 0.0;                             // pi r1 r2 for an ellipse, else 0, m^2
};

/// Section of `quadric` by the plane through `point` with unit `normal`. Never throws.
Section plane_section(const Quadric& quadric, const Eigen::Vector3d& point,
                      const Eigen::Vector3d& normal);

struct BoundedSurface {
  int cluster = -1;                 // index into Approximation::clusters
  int node = -1;                    // MergeTree node
  QuadricType type = QuadricType::kImaginary;
  CanonicalForm form;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  // area centroid of the faces
  double area = 0.0;
  /// Extents of the cluster's vertices along form.axes, relative to form.center, m.
  Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();
  /// Elliptic cylinder: the end faces at lo.z() and hi.z() along the generatrix (axes.col(2)),
  /// length l = hi.z() - lo.z(), and the middle point on the axis.
  double length = 0.0;
  Eigen::Vector3d middle = Eigen::Vector3d::Zero();
  /// One-sheet hyperboloid: the waist (smallest section) and whether it lies on the cluster.
  bool waist_inside = false;
  Eigen::Vector3d waist_center = Eigen::Vector3d::Zero();
  double waist_r1 = 0.0, waist_r2 = 0.0;  // along axes.col(0), axes.col(1), m
};

struct Boundary {
  int cluster_a = -1, cluster_b = -1;        // indices into Approximation::clusters, a < b
  std::vector<Eigen::Vector3d> points;       // distinct vertices on shared edges
  Eigen::Vector3d ccp_point = Eigen::Vector3d::Zero();   // u of eq. (3)
  Eigen::Vector3d ccp_normal = Eigen::Vector3d::Zero();  // nu of eq. (3), from a's side to b's
  Eigen::Vector3d r1 = Eigen::Vector3d::Zero(), r2 = Eigen::Vector3d::Zero();  // in-plane PCA axes
  double planarity = 0.0;                    // RMS distance from the CCP / mean radius
  double coverage = 0.0;                     // fraction of the turn covered (36 bins)
  Section section_a, section_b;              // eq. (4) on the CCP
  Section shifted_a, shifted_b;              // on CCP' moved finger_width/2 towards each side
  bool ring = false;                         // coverage and planarity pass
  bool ellipse = false;                      // both sections are ellipses (eq. (4))
  bool constriction = false;                 // ring, ellipse, s_a < s'_a and s_b < s'_b (Fig. 6)
  std::string reason;                        // why it is not a constriction ("" when it is)
};

struct SurfaceSet {
  std::vector<BoundedSurface> surfaces;      // one per cluster, same order
  std::vector<Boundary> boundaries;          // one per adjacent pair, sorted by (a, b)
  int constrictions() const;
};

/// Bound every cluster of `approx` and check every boundary between adjacent clusters.
/// Throws std::invalid_argument when options are not positive/finite.
SurfaceSet bound_surfaces(const Mesh& mesh, const Approximation& approx,
                          const SurfaceOptions& options = {});

}  // namespace quadgrasp
