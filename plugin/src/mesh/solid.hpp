// Stage 1, the mesh as a solid: what a rigid-body simulation of the object needs from a mesh as
// users bring it (open, multi-shell, not consistently wound, inside out).
//  - orient_shells: each shell (edge-connected component) wound consistently by a walk over its
//    manifold edges; a closed shell turned to face outwards (positive signed volume), a closed
//    shell inside an odd number of other closed shells turned inwards (a cavity). Triangles of
//    an open or non-orientable shell are marked two-sided: they have no inside, so a contact
//    model must take them from either side.
//  - convex_hull: Qhull (qhull.org, Barber, Dobkin and Huhdanpaa 1996) over the vertices, the
//    facets triangulated and wound outwards.
//  - mass_properties: volume, centre of mass and the inertia tensor about it of a uniform solid
//    by the divergence theorem (exact for the polyhedron; Eberly, "Polyhedral Mass Properties
//    (Revisited)", 2003), of the mesh itself when every shell is closed and orientable and its
//    solid gives a positive definite inertia, else of its convex hull; `solid` says which and
//    why. The result always passes what a rigid-body engine checks (mass > 0, inertia symmetric
//    positive definite), or MassPropertiesError says why there is no such solid (a flat mesh).
#pragma once

#include "mesh/mesh.hpp"

#include <Eigen/Core>

#include <stdexcept>
#include <string>
#include <vector>

namespace quadgrasp {

class MassPropertiesError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

struct OrientedShells {
  std::vector<Eigen::Vector3i> triangles;  // mesh.triangles in the same order, some reversed
  std::vector<unsigned char> two_sided;    // per triangle: 1 when its shell has no inside
  std::size_t reversed = 0;                // triangles turned
  int closed_shells = 0;                   // closed and orientable
  int open_shells = 0;                     // a boundary or non-manifold edge
  int nonorientable_shells = 0;            // closed, but no consistent winding (a Klein bottle)
  int cavities = 0;                        // closed shells inside an odd number of others
  bool all_closed() const { return open_shells == 0 && nonorientable_shells == 0; }
};
OrientedShells orient_shells(const Mesh& mesh);

/// An outward-wound triangulated convex hull. Throws MassPropertiesError when the points span
/// no volume (fewer than 4 points, or all on a plane or a line).
struct Hull {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
};
Hull convex_hull(const std::vector<Eigen::Vector3d>& points);

enum class SolidSource { kMesh, kConvexHull };

struct MassProperties {
  double volume = 0.0;                                // m^3, of the solid used
  double mass = 0.0;                                  // kg
  Eigen::Vector3d com = Eigen::Vector3d::Zero();      // in the mesh's frame, m
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();  // about com, the mesh's axes, kg m^2
  SolidSource solid = SolidSource::kMesh;
  /// One sentence: which solid and why ("the mesh (closed, 1 shell)", "the convex hull: the
  /// mesh is open (222 boundary edges, 3 open shells)").
  std::string solid_note;
  std::size_t reversed_triangles = 0;  // turned by orient_shells before integrating
};

/// Uniform density (kg/m^3) or, when mass_kg > 0, the density that gives that mass over the
/// solid used. Throws MassPropertiesError for a non-positive or non-finite density or mass and
/// for a mesh whose convex hull encloses no volume.
MassProperties mass_properties(const Mesh& mesh, double density_kg_m3, double mass_kg = 0.0);

/// The same integrals over given outward-wound closed triangles (no checks but the volume).
MassProperties solid_mass_properties(const std::vector<Eigen::Vector3d>& vertices,
                                     const std::vector<Eigen::Vector3i>& triangles, double density_kg_m3,
                                     double mass_kg = 0.0);

/// True when m > 0 and the inertia is finite, symmetric and positive definite with its
/// smallest eigenvalue above 1e-9 of its largest (what ODE's dMassCheck asks, with margin).
bool valid_rigid_body(double mass, const Eigen::Matrix3d& inertia);

}  // namespace quadgrasp
