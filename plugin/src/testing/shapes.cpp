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
  // Profile by arc length: the flat bottom disk (from the axis out), the straight body, a
  // shoulder (half cosine), a straight neck, and the flat top disk (back to the axis). Sampling
  // the whole profile uniformly puts rings on both flat disks, so they hold their share of the
  // triangles (about 17 % of the surface here), exactly planar.
  const double body = 0.035, neck = 0.014, h = 0.22;
  auto r_side = [&](double z) {
    if (z < 0.15) return body;
    if (z < 0.19) return neck + (body - neck) * 0.5 * (1 + std::cos(M_PI * (z - 0.15) / 0.04));
    return neck;
  };
  // Dense polyline of the profile, then resampled uniformly by arc length.
  std::vector<std::pair<double, double>> dense;
  const int nd = 4000;
  for (int i = 0; i <= nd; ++i) dense.emplace_back(body * i / nd, 0.0);
  for (int i = 1; i <= nd; ++i) {
    const double z = h * i / nd;
    dense.emplace_back(r_side(z), z);
  }
  for (int i = nd - 1; i >= 0; --i) dense.emplace_back(neck * i / nd, h);
  std::vector<double> arc(dense.size(), 0.0);
  for (std::size_t i = 1; i < dense.size(); ++i)
    arc[i] = arc[i - 1] + std::hypot(dense[i].first - dense[i - 1].first,
                                     dense[i].second - dense[i - 1].second);
  // A ring at distance r from the axis with spacing ds: about 2 pi r / ds segments; use one
  // segment count for all rings (a regular grid in (arc, angle)); 2 * rows * segments triangles.
  const int rows = std::max(6, static_cast<int>(std::lround(std::sqrt(triangles / 3.0))));
  const int segments = std::max(6, triangles / (2 * rows));
  std::vector<std::pair<double, double>> prof;
  std::size_t j = 0;
  for (int i = 0; i <= rows; ++i) {
    const double s = arc.back() * i / rows;
    while (j + 1 < arc.size() && arc[j + 1] < s) ++j;
    if (i == 0) { prof.emplace_back(0.0, 0.0); continue; }
    if (i == rows) { prof.emplace_back(0.0, h); continue; }
    const double t = (s - arc[j]) / std::max(1e-300, arc[j + 1] - arc[j]);
    prof.emplace_back(dense[j].first + t * (dense[j + 1].first - dense[j].first),
                      dense[j].second + t * (dense[j + 1].second - dense[j].second));
  }
  // Exactly flat: snap the disks' heights.
  for (auto& [r, z] : prof) {
    if (std::abs(z) < 1e-12) z = 0.0;
    if (std::abs(z - h) < 1e-12) z = h;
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

std::pair<double, double> snowman_neck(double r1, double r2, double d) {
  const double zn = (d * d + r1 * r1 - r2 * r2) / (2 * d);
  return {zn, std::sqrt(r1 * r1 - zn * zn)};
}

Soup snowman(double r1, double r2, double d, int rings, double base_z) {
  const double zn = snowman_neck(r1, r2, d).first;
  const double phin1 = std::acos(-zn / r1);        // polar angle of the neck from the bottom pole
  const double phin2 = std::acos((zn - d) / r2);   // from the top pole of the upper sphere
  std::vector<std::pair<double, double>> prof;
  for (int i = 0; i <= rings; ++i) {
    const double phi = phin1 * i / rings;
    prof.emplace_back(i == 0 ? 0.0 : r1 * std::sin(phi), base_z - r1 * std::cos(phi));
  }
  for (int i = rings - 1; i >= 0; --i) {
    const double phi = phin2 * i / rings;
    prof.emplace_back(i == 0 ? 0.0 : r2 * std::sin(phi), base_z + d + r2 * std::cos(phi));
  }
  return revolution(prof, 2 * rings);
}

}  // namespace quadgrasp::testing
