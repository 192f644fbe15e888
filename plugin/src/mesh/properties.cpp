#include "mesh/properties.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>

namespace quadgrasp {

namespace {

// The signed volume of the triangles' tetrahedra with the origin and their first moment (the
// divergence theorem): positive for a closed mesh with outward normals.
struct SolidIntegrals {
  double volume = 0.0;
  Eigen::Vector3d moment = Eigen::Vector3d::Zero();
};

SolidIntegrals solid_integrals(const Mesh& mesh) {
  SolidIntegrals s;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d &a = mesh.vertices[t[0]], &b = mesh.vertices[t[1]], &c = mesh.vertices[t[2]];
    const double v = a.dot(b.cross(c)) / 6.0;
    s.volume += v;
    s.moment += v * (a + b + c) / 4.0;
  }
  return s;
}

}  // namespace

std::string mesh_hash(const Mesh& mesh) {
  // FNV-1a 64 over the vertex coordinates and the triangle indices.
  std::uint64_t h = 1469598103934665603ull;
  auto feed = [&h](const void* data, std::size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) {
      h ^= p[i];
      h *= 1099511628211ull;
    }
  };
  const std::uint64_t nv = mesh.vertices.size(), nt = mesh.triangles.size();
  feed(&nv, sizeof nv);
  feed(&nt, sizeof nt);
  for (const auto& v : mesh.vertices) feed(v.data(), 3 * sizeof(double));
  for (const auto& t : mesh.triangles) feed(t.data(), 3 * sizeof(int));
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

double mesh_volume(const Mesh& mesh) {
  if (!mesh.report.closed()) return 0.0;
  return std::abs(solid_integrals(mesh).volume);
}

Eigen::Vector3d center_of_mass(const Mesh& mesh, bool* solid) {
  const SolidIntegrals s = solid_integrals(mesh);
  const double area = mesh.total_area();
  const double scale = std::pow(std::max(area, 1e-300), 1.5);
  if (mesh.report.closed() && s.volume > 1e-6 * scale) {
    if (solid) *solid = true;
    return s.moment / s.volume;
  }
  if (solid) *solid = false;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (std::size_t f = 0; f < mesh.triangles.size(); ++f) {
    const auto& t = mesh.triangles[f];
    c += mesh.face_areas[f] * (mesh.vertices[t[0]] + mesh.vertices[t[1]] + mesh.vertices[t[2]]) / 3.0;
  }
  return area > 0 ? Eigen::Vector3d(c / area) : Eigen::Vector3d::Zero();
}

}  // namespace quadgrasp
