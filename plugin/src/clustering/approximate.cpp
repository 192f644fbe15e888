#include "clustering/approximate.hpp"

#include <algorithm>
#include <cmath>

namespace quadgrasp {

double Approximation::worst_mean_distance() const {
  double w = 0;
  for (const auto& c : clusters) w = std::max(w, c.mean_distance);
  return w;
}

std::pair<double, double> measure_distance(const Mesh& mesh, const std::vector<int>& faces,
                                           const Quadric& quadric) {
  double sum = 0, wsum = 0, mx = 0;
  for (int f : faces) {
    const Eigen::Vector3i& t = mesh.triangles[f];
    const Eigen::Vector3d &a = mesh.vertices[t[0]], &b = mesh.vertices[t[1]],
                          &c = mesh.vertices[t[2]];
    const Eigen::Vector3d pts[4] = {(a + b + c) / 3.0, (a + b) / 2.0, (b + c) / 2.0,
                                    (c + a) / 2.0};
    const double w = mesh.face_areas[f] / 4.0;
    for (const auto& p : pts) {
      const double d = quadric.distance(p);
      sum += w * d;
      wsum += w;
      mx = std::max(mx, d);
    }
  }
  return {wsum > 0 ? sum / wsum : 0.0, mx};
}

Approximation approximate(const Mesh& mesh, const MergeTree& tree, double level,
                          const ClassifyOptions& classify) {
  Approximation out;
  out.level = level;
  out.cut = tree.cut_at_level(level);
  out.clusters.resize(out.cut.nodes.size());
  std::vector<std::vector<int>> faces(out.cut.nodes.size());
  for (int f = 0; f < tree.num_faces(); ++f) faces[out.cut.face_cluster[f]].push_back(f);
  for (std::size_t i = 0; i < out.cut.nodes.size(); ++i) {
    ClusterSurface& s = out.clusters[i];
    s.node = out.cut.nodes[i];
    s.faces = std::move(faces[i]);
    s.area = tree.node(s.node).area;
    s.fit = fit_taubin(tree.moments(s.node));
    if (s.fit.ok) {
      s.form = canonical_form(s.fit, classify);
      std::tie(s.mean_distance, s.max_distance) = measure_distance(mesh, s.faces, s.fit.quadric);
    }
    out.type_counts[static_cast<int>(s.form.type)]++;
  }
  return out;
}

std::vector<std::array<unsigned char, 3>> cluster_face_colors(const Approximation& approx) {
  // HSV with a hue band per type; value/saturation vary per cluster for contrast.
  auto hsv = [](double h, double s, double v) {
    h = std::fmod(h, 360.0) / 60.0;
    const int i = static_cast<int>(h);
    const double f = h - i, p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
    double r, g, b;
    switch (i) {
      case 0: r = v, g = t, b = p; break;
      case 1: r = q, g = v, b = p; break;
      case 2: r = p, g = v, b = t; break;
      case 3: r = p, g = q, b = v; break;
      case 4: r = t, g = p, b = v; break;
      default: r = v, g = p, b = q; break;
    }
    return std::array<unsigned char, 3>{static_cast<unsigned char>(255 * r),
                                        static_cast<unsigned char>(255 * g),
                                        static_cast<unsigned char>(255 * b)};
  };
  std::vector<std::array<unsigned char, 3>> cluster_rgb(approx.clusters.size());
  int seen[9] = {};
  for (std::size_t i = 0; i < approx.clusters.size(); ++i) {
    const QuadricType t = approx.clusters[i].form.type;
    const int k = seen[static_cast<int>(t)]++;
    const double jitter = std::fmod(k * 0.618033988749895, 1.0);  // golden-ratio spread
    switch (t) {
      case QuadricType::kEllipsoid:
        cluster_rgb[i] = hsv(350 + 50 * jitter, 0.75, 0.65 + 0.35 * std::fmod(k * 0.37, 1.0));
        break;
      case QuadricType::kEllipticCylinder:
        cluster_rgb[i] = hsv(190 + 50 * jitter, 0.75, 0.6 + 0.4 * std::fmod(k * 0.37, 1.0));
        break;
      case QuadricType::kOneSheetHyperboloid:
        cluster_rgb[i] = hsv(90 + 50 * jitter, 0.8, 0.55 + 0.45 * std::fmod(k * 0.37, 1.0));
        break;
      default:
        cluster_rgb[i] = hsv(270 * jitter, 0.1, 0.45 + 0.4 * std::fmod(k * 0.37, 1.0));
        break;
    }
  }
  std::vector<std::array<unsigned char, 3>> rgb(approx.cut.face_cluster.size());
  for (std::size_t f = 0; f < rgb.size(); ++f) rgb[f] = cluster_rgb[approx.cut.face_cluster[f]];
  return rgb;
}

}  // namespace quadgrasp
