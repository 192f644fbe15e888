#include "mass_properties.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <string>

namespace quadgrasp::sim {

MassProperties mass_properties(const Mesh& mesh, double density, double mass_kg) {
  const std::string src = mesh.report.source.empty() ? "mesh" : mesh.report.source;
  if (!mesh.report.closed())
    throw MassPropertiesError(src + ": the object mesh is not closed (" +
                              std::to_string(mesh.report.boundary_edges) + " boundary and " +
                              std::to_string(mesh.report.nonmanifold_edges) +
                              " non-manifold edges): its volume, mass and inertia are undefined; "
                              "give a closed (watertight) mesh");
  if (!(mass_kg >= 0 && std::isfinite(mass_kg)))
    throw MassPropertiesError(src + ": mass must be finite and >= 0 (0 = from density), got " +
                              std::to_string(mass_kg));
  if (mass_kg == 0 && !(density > 0 && std::isfinite(density)))
    throw MassPropertiesError(src + ": density must be finite and > 0, got " + std::to_string(density));
  // Eberly's integrals: 1, x, y, z, x^2, y^2, z^2, xy, yz, zx over the solid.
  double in[10] = {0};
  auto sub = [](double w0, double w1, double w2, double& f1, double& f2, double& f3, double& g0,
                double& g1, double& g2) {
    const double t0 = w0 + w1;
    f1 = t0 + w2;
    const double t1 = w0 * w0, t2 = t1 + w1 * t0;
    f2 = t2 + w2 * f1;
    f3 = w0 * t1 + w1 * t2 + w2 * f2;
    g0 = f2 + w0 * (f1 + w0);
    g1 = f2 + w1 * (f1 + w1);
    g2 = f2 + w2 * (f1 + w2);
  };
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const Eigen::Vector3d& p0 = mesh.vertices[t[0]];
    const Eigen::Vector3d& p1 = mesh.vertices[t[1]];
    const Eigen::Vector3d& p2 = mesh.vertices[t[2]];
    const Eigen::Vector3d d = (p1 - p0).cross(p2 - p0);
    double f1x, f2x, f3x, g0x, g1x, g2x, f1y, f2y, f3y, g0y, g1y, g2y, f1z, f2z, f3z, g0z, g1z, g2z;
    sub(p0.x(), p1.x(), p2.x(), f1x, f2x, f3x, g0x, g1x, g2x);
    sub(p0.y(), p1.y(), p2.y(), f1y, f2y, f3y, g0y, g1y, g2y);
    sub(p0.z(), p1.z(), p2.z(), f1z, f2z, f3z, g0z, g1z, g2z);
    in[0] += d.x() * f1x;
    in[1] += d.x() * f2x;
    in[2] += d.y() * f2y;
    in[3] += d.z() * f2z;
    in[4] += d.x() * f3x;
    in[5] += d.y() * f3y;
    in[6] += d.z() * f3z;
    in[7] += d.x() * (p0.y() * g0x + p1.y() * g1x + p2.y() * g2x);
    in[8] += d.y() * (p0.z() * g0y + p1.z() * g1y + p2.z() * g2y);
    in[9] += d.z() * (p0.x() * g0z + p1.x() * g1z + p2.x() * g2z);
  }
  const double mult[10] = {1.0 / 6, 1.0 / 24, 1.0 / 24, 1.0 / 24, 1.0 / 60,
                           1.0 / 60, 1.0 / 60, 1.0 / 120, 1.0 / 120, 1.0 / 120};
  for (int i = 0; i < 10; ++i) in[i] *= mult[i];
  MassProperties m;
  double sign = 1.0;
  if (in[0] < 0) {  // inside-out: every integral flips sign
    sign = -1.0;
    m.inside_out = true;
  }
  for (double& v : in) v *= sign;
  m.volume = in[0];
  if (!(m.volume > 1e-12))
    throw MassPropertiesError(src + ": the mesh encloses no volume (" + std::to_string(m.volume) +
                              " m^3)");
  const double rho = mass_kg > 0 ? mass_kg / m.volume : density;
  m.mass = rho * m.volume;
  m.com = Eigen::Vector3d(in[1], in[2], in[3]) / m.volume;
  const Eigen::Vector3d& c = m.com;
  // Second moments about the origin, then shifted to the centre of mass (per unit density).
  const double xx = in[4] - m.volume * c.x() * c.x();
  const double yy = in[5] - m.volume * c.y() * c.y();
  const double zz = in[6] - m.volume * c.z() * c.z();
  const double xy = in[7] - m.volume * c.x() * c.y();
  const double yz = in[8] - m.volume * c.y() * c.z();
  const double zx = in[9] - m.volume * c.z() * c.x();
  m.inertia << yy + zz, -xy, -zx, -xy, xx + zz, -yz, -zx, -yz, xx + yy;
  m.inertia *= rho;
  return m;
}

}  // namespace quadgrasp::sim
