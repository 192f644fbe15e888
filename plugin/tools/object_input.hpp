// Shared by the command-line tools that take an object mesh (quadgrasp_plan, quadgrasp_render):
// load it with a scale (or the units check's suggestion), turn its up axis to z and stand it on
// z = 0, the table top at the placement.
#pragma once

#include "mesh/mesh.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

namespace quadgrasp::tools {

/// Throws MeshError like load_mesh. `up` is 'x', 'y' or 'z'.
inline Mesh load_standing_mesh(const std::string& path, double scale, bool scale_auto, char up) {
  MeshLoadOptions lo;
  lo.scale = scale;
  Mesh loaded = load_mesh(path, lo);
  if (scale_auto && loaded.report.suggested_scale != 1.0) {
    lo.scale = scale * loaded.report.suggested_scale;
    loaded = load_mesh(path, lo);
  }
  std::vector<Eigen::Vector3d> v = loaded.vertices;
  double zmin = INFINITY;
  for (auto& p : v) {
    if (up == 'y') p = Eigen::Vector3d(p.x(), -p.z(), p.y());
    else if (up == 'x') p = Eigen::Vector3d(-p.z(), p.y(), p.x());
    zmin = std::min(zmin, p.z());
  }
  for (auto& p : v) p.z() -= zmin;
  MeshLoadOptions keep;  // already scaled
  keep.max_triangles = lo.max_triangles;
  return build_mesh(std::move(v), loaded.triangles, path, keep);
}

}  // namespace quadgrasp::tools
