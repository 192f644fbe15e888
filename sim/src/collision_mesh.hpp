// The object's collision mesh for a trial: the mesh's shells wound consistently (mesh/solid.hpp
// orient_shells; triangles of open shells two-sided), and above a triangle budget simplified by
// meshoptimizer's edge collapse (Kapoulkine, meshoptimizer, github.com/zeux/meshoptimizer;
// Debian libmeshoptimizer-dev) with the open borders locked and a bound on how far any surface
// moves. The pads, the table and the rigid parts touch this mesh; the full one stays for the
// mass properties and the pictures.
#pragma once

#include "mesh/mesh.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <vector>

namespace quadgrasp::sim {

struct CollisionMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;  // outwards where the shell is closed
  std::vector<unsigned char> two_sided;    // per triangle
  std::size_t full_triangles = 0;          // of the mesh it came from
  bool simplified = false;
  double error_m = 0.0;                    // meshoptimizer's bound on the surface's move, m
};

/// max_triangles >= 1; max_error_m >= 0 (0: no simplification beyond exact collapses).
CollisionMesh collision_mesh(const Mesh& mesh, int max_triangles, double max_error_m);

}  // namespace quadgrasp::sim
