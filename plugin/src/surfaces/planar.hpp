// Stage 4b, planar pairs: two flat faces of the object, parallel (or nearly) and on opposite
// sides of it, that a parallel gripper can pinch (a box, a carton, a cube, a flat bottle).
// In: a Mesh. Out: its planar regions (faces grown from a seed while their normals stay within
// a small angle of the seed's and their vertices within a small distance of its plane; patches
// on the same plane that do not touch merged into one region) and the
// pairs of regions whose normals are opposite, whose planes are at most `max_width` apart and
// whose footprints overlap, with the overlap as a bitmap in the pair's mid-plane.
//
// Why not the quadric clustering: the Taubin fit of a flat cluster is degenerate (every quadric
// that contains the plane, e.g. the plane pair x^2 = 0 or a hyperbolic cylinder through two
// faces of a box, fits it as well), so a box comes out of the clustering as "other" quadrics
// that straddle its edges. Flat faces are found here from the mesh directly (docs/method.md).
//
// Deterministic: seeds are visited by decreasing face area, ties by face index.
#pragma once

#include "mesh/mesh.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace quadgrasp {

struct PlanarOptions {
  /// A face joins a region when its normal is within this angle of the seed face's (rad).
  double max_normal_angle = 0.0524;  // 3 degrees
  /// ...and its vertices are within this distance of the seed's plane, m.
  double max_offset = 5e-4;
  /// Regions smaller than this are dropped, m^2.
  double min_area = 2e-4;
  /// Two regions pair when their normals are opposite within this angle (rad).
  double max_pair_angle = 0.0873;  // 5 degrees
  /// The overlap bitmap's cell size, m.
  double cell = 1e-3;
  /// Most cells per bitmap side (larger footprints get coarser cells).
  int max_cells = 512;
  /// Gaps in a face narrower than about twice this (grooves between the pieces of a cube, seams)
  /// are closed in the footprint (a morphological closing), m. The pads' contact is still taken
  /// from the mesh as it is.
  double gap_fill = 2e-3;
};

struct PlanarRegion {
  std::vector<int> faces;                             // sorted
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // area-weighted mean face normal, unit
  Eigen::Vector3d point = Eigen::Vector3d::Zero();    // area centroid
  double area = 0.0;                                  // m^2
};

/// The overlap of two regions' footprints in the pair's mid-plane: cell (i, j) covers
/// origin + [i, i+1) cell u + [j, j+1) cell v; set where both regions lie under it.
struct PlanarFootprint {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d u = Eigen::Vector3d::UnitX(), v = Eigen::Vector3d::UnitY();
  double cell = 1e-3;
  int nu = 0, nv = 0;
  std::vector<std::uint8_t> bits;  // nu * nv, row-major with i fastest
  bool at(int i, int j) const {
    return i >= 0 && j >= 0 && i < nu && j < nv && bits[static_cast<std::size_t>(j) * nu + i];
  }
  /// Whether every point of the rectangle centred at `center` (in the plane) with half-extents
  /// hx along unit `ax` and hy along unit `ay` (both in the plane) lies over the regions: the
  /// rectangle grown by 0.75 cell is sampled at cell spacing and every sample's cell must be set.
  bool covers(const Eigen::Vector3d& center, const Eigen::Vector3d& ax, double hx, const Eigen::Vector3d& ay,
              double hy) const;
  double area() const;  // m^2 of the set cells
  Eigen::Vector3d centroid() const;  // of the set cells, in O
};

struct PlanarPair {
  int region_a = -1, region_b = -1;  // indices into the regions, a < b
  /// Unit normal from b's side to a's side: a's plane is {x : normal . (x - point_a) = 0}
  /// and the object lies between the planes (normal . (x - point_a) <= 0 <= normal . (x - point_b)).
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d point_a = Eigen::Vector3d::Zero(), point_b = Eigen::Vector3d::Zero();
  double width = 0.0;                 // distance between the planes, m
  double angle = 0.0;                 // between the two normals' lines, rad
  bool outward = true;                // the face normals point away from each other (as wound)
  PlanarFootprint overlap;            // in the mid-plane
};

/// The planar regions of a mesh, largest first. Throws std::invalid_argument for bad options.
std::vector<PlanarRegion> find_planar_regions(const Mesh& mesh, const PlanarOptions& options = {});

/// Every pair of regions with opposite normals at most max_width apart whose footprints
/// overlap (a non-empty overlap bitmap), in (a, b) order.
std::vector<PlanarPair> find_planar_pairs(const Mesh& mesh, const std::vector<PlanarRegion>& regions,
                                          double max_width, const PlanarOptions& options = {});

}  // namespace quadgrasp
