#include "collision_mesh.hpp"

#include "mesh/solid.hpp"

#include <meshoptimizer.h>

#include <algorithm>

namespace quadgrasp::sim {

CollisionMesh collision_mesh(const Mesh& mesh, int max_triangles, double max_error_m) {
  OrientedShells o = orient_shells(mesh);
  CollisionMesh out;
  out.full_triangles = mesh.triangles.size();
  if (static_cast<int>(mesh.triangles.size()) <= max_triangles) {
    out.vertices = mesh.vertices;
    out.triangles = std::move(o.triangles);
    out.two_sided = std::move(o.two_sided);
    return out;
  }
  // Positions in float about the bounds' centre (meshoptimizer works in float).
  const Eigen::Vector3d c = 0.5 * (mesh.report.bbox_min + mesh.report.bbox_max);
  std::vector<float> pos;
  pos.reserve(3 * mesh.vertices.size());
  for (const auto& v : mesh.vertices)
    for (int k = 0; k < 3; ++k) pos.push_back(static_cast<float>(v[k] - c[k]));
  std::vector<unsigned int> idx;
  idx.reserve(3 * o.triangles.size());
  for (const auto& t : o.triangles)
    for (int k = 0; k < 3; ++k) idx.push_back(static_cast<unsigned int>(t[k]));
  // A vertex on a two-sided shell keeps the flag for every triangle it ends up in.
  std::vector<unsigned char> vertex_two_sided(mesh.vertices.size(), 0);
  for (std::size_t f = 0; f < o.triangles.size(); ++f)
    if (o.two_sided[f])
      for (int k = 0; k < 3; ++k) vertex_two_sided[o.triangles[f][k]] = 1;
  const float scale = meshopt_simplifyScale(pos.data(), mesh.vertices.size(), 3 * sizeof(float));
  const float target_error = scale > 0 ? static_cast<float>(max_error_m / scale) : 0.0f;
  std::vector<unsigned int> dst(idx.size());
  float result_error = 0;
  const std::size_t n =
      meshopt_simplify(dst.data(), idx.data(), idx.size(), pos.data(), mesh.vertices.size(), 3 * sizeof(float),
                       3 * static_cast<std::size_t>(max_triangles), target_error, meshopt_SimplifyLockBorder,
                       &result_error);
  // Compact: only the vertices the kept triangles use.
  std::vector<int> remap(mesh.vertices.size(), -1);
  for (std::size_t i = 0; i + 2 < n; i += 3) {
    Eigen::Vector3i t;
    unsigned char two = 0;
    for (int k = 0; k < 3; ++k) {
      const unsigned int v = dst[i + k];
      if (remap[v] < 0) {
        remap[v] = static_cast<int>(out.vertices.size());
        out.vertices.push_back(mesh.vertices[v]);
      }
      t[k] = remap[v];
      two |= vertex_two_sided[v];
    }
    out.triangles.push_back(t);
    out.two_sided.push_back(two);
  }
  out.simplified = true;
  out.error_m = static_cast<double>(result_error) * scale;
  return out;
}

}  // namespace quadgrasp::sim
