#include "testing/shapes.hpp"

#include <cmath>

namespace quadgrasp::testing {

void Soup::transform(const Eigen::Isometry3d& X) {
  for (auto& v : vertices) v = X * v;
}

void Soup::append(const Soup& other) {
  const int off = static_cast<int>(vertices.size());
  vertices.insert(vertices.end(), other.vertices.begin(), other.vertices.end());
  for (const auto& t : other.triangles) triangles.push_back(t + Eigen::Vector3i::Constant(off));
}

Soup revolution(const std::vector<std::pair<double, double>>& profile, int segments) {
  Soup s;
  const int n = static_cast<int>(profile.size());
  std::vector<int> ring_start(n);
  for (int i = 0; i < n; ++i) {
    const auto [r, z] = profile[i];
    ring_start[i] = static_cast<int>(s.vertices.size());
    if (r == 0) {
      s.vertices.emplace_back(0, 0, z);
    } else {
      for (int j = 0; j < segments; ++j) {
        const double th = 2 * M_PI * j / segments;
        s.vertices.emplace_back(r * std::cos(th), r * std::sin(th), z);
      }
    }
  }
  auto at = [&](int i, int j) {
    return profile[i].first == 0 ? ring_start[i] : ring_start[i] + (j % segments);
  };
  for (int i = 0; i + 1 < n; ++i) {
    for (int j = 0; j < segments; ++j) {
      const int a = at(i, j), b = at(i, j + 1), c = at(i + 1, j + 1), d = at(i + 1, j);
      if (profile[i].first != 0) s.triangles.emplace_back(a, b, c);
      if (profile[i + 1].first != 0) s.triangles.emplace_back(a, c, d);
      if (profile[i].first == 0 && profile[i + 1].first == 0) continue;
    }
  }
  // Flat caps where the profile does not end on the axis.
  if (profile.front().first != 0) {
    const int c = static_cast<int>(s.vertices.size());
    s.vertices.emplace_back(0, 0, profile.front().second);
    for (int j = 0; j < segments; ++j) s.triangles.emplace_back(c, at(0, j + 1), at(0, j));
  }
  if (profile.back().first != 0) {
    const int c = static_cast<int>(s.vertices.size());
    s.vertices.emplace_back(0, 0, profile.back().second);
    for (int j = 0; j < segments; ++j) s.triangles.emplace_back(c, at(n - 1, j), at(n - 1, j + 1));
  }
  return s;
}

Soup parametric(const std::function<Eigen::Vector3d(double, double)>& f, double u0, double u1,
                int nu, double v0, double v1, int nv, bool wrap_v) {
  Soup s;
  const int cols = wrap_v ? nv : nv + 1;
  for (int i = 0; i <= nu; ++i)
    for (int j = 0; j < cols; ++j)
      s.vertices.push_back(f(u0 + (u1 - u0) * i / nu, v0 + (v1 - v0) * j / nv));
  auto id = [&](int i, int j) { return i * cols + (wrap_v ? j % nv : j); };
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      s.triangles.emplace_back(id(i, j), id(i, j + 1), id(i + 1, j + 1));
      s.triangles.emplace_back(id(i, j), id(i + 1, j + 1), id(i + 1, j));
    }
  return s;
}

Soup sphere(double radius, int triangles) {
  // A UV sphere with r rings and 2r segments has about 4 r^2 triangles.
  const int rings = std::max(3, static_cast<int>(std::lround(std::sqrt(triangles / 4.0))));
  std::vector<std::pair<double, double>> prof;
  for (int i = 0; i <= rings; ++i) {
    const double phi = M_PI * i / rings;
    prof.emplace_back(i == 0 || i == rings ? 0.0 : radius * std::sin(phi), -radius * std::cos(phi));
  }
  return revolution(prof, 2 * rings);
}

Soup flat_bottle(int triangles) {
  // Profile: flat bottom, straight body, a shoulder (quarter cosine), a straight neck, flat top.
  auto r_of = [](double z) {
    const double body = 0.035, neck = 0.014;
    if (z < 0.15) return body;
    if (z < 0.19) return neck + (body - neck) * 0.5 * (1 + std::cos(M_PI * (z - 0.15) / 0.04));
    return neck;
  };
  // rows * segments * 2 ~ triangles with segments ~ 2 rows: rows ~ sqrt(triangles / 4).
  const int rows = std::max(4, static_cast<int>(std::lround(std::sqrt(triangles / 4.0))));
  const int segments = std::max(6, (triangles - 0) / (2 * rows + 2) );
  std::vector<std::pair<double, double>> prof;
  for (int i = 0; i <= rows; ++i) {
    const double z = 0.22 * i / rows;
    prof.emplace_back(r_of(z), z);
  }
  return revolution(prof, segments);
}

double uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

Eigen::Isometry3d random_pose(std::mt19937_64& rng, double max_offset) {
  std::normal_distribution<double> n01(0.0, 1.0);
  Eigen::Quaterniond q(n01(rng), n01(rng), n01(rng), n01(rng));
  q.normalize();
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = q.toRotationMatrix();
  X.translation() = Eigen::Vector3d(uniform(rng, -max_offset, max_offset),
                                    uniform(rng, -max_offset, max_offset),
                                    uniform(rng, -max_offset, max_offset));
  return X;
}

}  // namespace quadgrasp::testing
