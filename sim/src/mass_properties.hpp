// Mass properties of a closed triangle mesh as a solid of uniform density: volume, centre of
// mass and the inertia tensor about the centre of mass, by the divergence theorem (exact for the
// polyhedron; Eberly, "Polyhedral Mass Properties (Revisited)", 2003). In: a Mesh (O frame) and a
// density or a total mass. Out: MassProperties in O. A mesh with boundary or non-manifold edges,
// or a non-positive volume after orientation repair, is bad input (MassPropertiesError).
#pragma once

#include "mesh/mesh.hpp"

#include <Eigen/Core>

#include <stdexcept>

namespace quadgrasp::sim {

class MassPropertiesError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

struct MassProperties {
  double volume = 0.0;                                  // m^3
  double mass = 0.0;                                    // kg
  Eigen::Vector3d com = Eigen::Vector3d::Zero();        // in O, m
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();    // about com, axes of O, kg m^2
  bool inside_out = false;  // the triangles faced inwards (signed volume < 0); values are for |V|
};

/// Uniform density (kg/m^3) or, when mass_kg > 0, the density that gives that mass. Throws
/// MassPropertiesError for an open or non-manifold mesh, a volume below 1e-12 m^3, or a
/// non-positive/non-finite density and mass.
MassProperties mass_properties(const Mesh& mesh, double density_kg_m3, double mass_kg = 0.0);

}  // namespace quadgrasp::sim
