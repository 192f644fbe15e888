// Stage 1, the mesh: the numbers of a whole mesh the later stages share: its content hash (the
// planner's cache key, the service's object identity), its enclosed volume and its centre of
// mass (divergence theorem over the triangles, as a solid of uniform density).
#pragma once

#include "mesh/mesh.hpp"

#include <Eigen/Core>

#include <string>

namespace quadgrasp {

/// Content hash of a mesh (vertices and triangles): FNV-1a 64, 16 hex digits.
std::string mesh_hash(const Mesh& mesh);
/// Volume of a closed mesh (divergence theorem, either orientation), m^3; 0 when it is open.
double mesh_volume(const Mesh& mesh);
/// Centre of mass of a closed mesh as a solid of uniform density (divergence theorem); for an
/// open or inside-out mesh, or one enclosing (almost) no volume, the area centroid of its
/// surface. `solid` tells which.
Eigen::Vector3d center_of_mass(const Mesh& mesh, bool* solid = nullptr);

}  // namespace quadgrasp
