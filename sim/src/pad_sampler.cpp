#include "pad_sampler.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace quadgrasp::sim {

PadSampler::PadSampler(const Mesh& mesh, bool flip) : vertices_(mesh.vertices), triangles_(mesh.triangles) {
  if (flip)
    for (auto& t : triangles_) std::swap(t[1], t[2]);
  index();
}

PadSampler::PadSampler(std::vector<Eigen::Vector3d> vertices, std::vector<Eigen::Vector3i> triangles,
                       std::vector<unsigned char> two_sided)
    : vertices_(std::move(vertices)), triangles_(std::move(triangles)), two_sided_(std::move(two_sided)) {
  index();
}

void PadSampler::index() {
  const int n = static_cast<int>(triangles_.size());
  if (two_sided_.size() != triangles_.size()) two_sided_.assign(n, 0);
  tlo_.resize(n);
  thi_.resize(n);
  order_.resize(n);
  normals_.resize(n);
  for (int t = 0; t < n; ++t) {
    const Eigen::Vector3i& tri = triangles_[t];
    const Eigen::Vector3d &a = vertices_[tri[0]], &b = vertices_[tri[1]], &c = vertices_[tri[2]];
    tlo_[t] = a.cwiseMin(b).cwiseMin(c);
    thi_[t] = a.cwiseMax(b).cwiseMax(c);
    const Eigen::Vector3d nrm = (b - a).cross(c - a);
    const double len = nrm.norm();
    normals_[t] = len > 0 ? Eigen::Vector3d(nrm / len) : Eigen::Vector3d::Zero();
    order_[t] = t;
  }
  nodes_.reserve(2 * n / 4 + 2);
  if (n > 0) build(0, n);
}

int PadSampler::build(int first, int count) {
  const int id = static_cast<int>(nodes_.size());
  nodes_.push_back(Node{});
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (int k = first; k < first + count; ++k) {
    lo = lo.cwiseMin(tlo_[order_[k]]);
    hi = hi.cwiseMax(thi_[order_[k]]);
  }
  nodes_[id].lo = lo;
  nodes_[id].hi = hi;
  if (count <= 4) {
    nodes_[id].first = first;
    nodes_[id].count = count;
    return id;
  }
  int axis = 0;
  (hi - lo).maxCoeff(&axis);
  const int mid = first + count / 2;
  std::nth_element(order_.begin() + first, order_.begin() + mid, order_.begin() + first + count,
                   [&](int a, int b) {
                     const double ca = tlo_[a][axis] + thi_[a][axis];
                     const double cb = tlo_[b][axis] + thi_[b][axis];
                     return ca < cb || (ca == cb && a < b);
                   });
  const int l = build(first, mid - first);
  const int r = build(mid, first + count - mid);
  nodes_[id].left = l;
  nodes_[id].right = r;
  return id;
}

void PadSampler::query(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                       std::vector<int>* out) const {
  if (nodes_.empty()) return;
  int stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& nd = nodes_[stack[--top]];
    if ((nd.lo.array() > hi.array()).any() || (nd.hi.array() < lo.array()).any()) continue;
    if (nd.left < 0) {
      for (int k = nd.first; k < nd.first + nd.count; ++k) {
        const int t = order_[k];
        if ((tlo_[t].array() > hi.array()).any() || (thi_[t].array() < lo.array()).any()) continue;
        out->push_back(t);
      }
    } else {
      stack[top++] = nd.left;
      stack[top++] = nd.right;
    }
  }
}

void PadSampler::query_box(const Eigen::Isometry3d& X_OB, const Eigen::Vector3d& h,
                           std::vector<int>* out, bool first_only) const {
  if (nodes_.empty()) return;
  const Eigen::Matrix3d& R = X_OB.linear();
  const Eigen::Matrix3d Rabs = R.cwiseAbs();
  const Eigen::Vector3d ext_O = Rabs * h;  // the box's bounds along O's axes
  // An axis-aligned box [lo, hi] (O frame) against the oriented box: separated along one of
  // O's axes or one of the box's axes?
  auto overlaps = [&](const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
    const Eigen::Vector3d c = 0.5 * (lo + hi), e = 0.5 * (hi - lo);
    const Eigen::Vector3d d = c - X_OB.translation();
    if ((d.cwiseAbs().array() > (e + ext_O).array()).any()) return false;
    const Eigen::Vector3d d_B = R.transpose() * d;
    const Eigen::Vector3d e_B = Rabs.transpose() * e;
    return !(d_B.cwiseAbs().array() > (e_B + h).array()).any();
  };
  const Eigen::Isometry3d X_BO = X_OB.inverse();
  int stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& nd = nodes_[stack[--top]];
    if (!overlaps(nd.lo, nd.hi)) continue;
    if (nd.left >= 0) {
      stack[top++] = nd.left;
      stack[top++] = nd.right;
      continue;
    }
    for (int k = nd.first; k < nd.first + nd.count; ++k) {
      const int t = order_[k];
      if (!overlaps(tlo_[t], thi_[t])) continue;
      // The triangle's own bounds in the box frame.
      const Eigen::Vector3i& tri = triangles_[t];
      const Eigen::Vector3d a = X_BO * vertices_[tri[0]];
      const Eigen::Vector3d b = X_BO * vertices_[tri[1]];
      const Eigen::Vector3d c = X_BO * vertices_[tri[2]];
      const Eigen::Vector3d lo = a.cwiseMin(b).cwiseMin(c), hi = a.cwiseMax(b).cwiseMax(c);
      if ((lo.array() > h.array()).any() || (hi.array() < -h.array()).any()) continue;
      out->push_back(t);
      if (first_only) return;
    }
  }
}

bool PadSampler::may_touch_box(const Eigen::Isometry3d& X_OB, const Eigen::Vector3d& half,
                               double margin) const {
  scratch_.clear();
  query_box(X_OB, half + Eigen::Vector3d::Constant(margin), &scratch_, true);
  return !scratch_.empty();
}

int PadSampler::sample(const Eigen::Isometry3d& X_OP, double width, double length,
                       double thickness, int nu, int nv, std::vector<PadSample>* out,
                       Cache* cache) const {
  out->clear();
  // The region a contact can come from: the pad face extruded back through the soft layer.
  const Eigen::Vector3d half(0.5 * width, 0.5 * length, 0.5 * thickness);
  std::vector<int>& tris = cache ? cache->triangles : scratch_;
  bool reuse = false;
  if (cache && cache->valid) {
    // Every point of the region moves by at most |dp| + angle * |half| (small angles).
    const Eigen::Isometry3d d = cache->X_OP.inverse() * X_OP;
    const double moved = d.translation().norm() + Eigen::AngleAxisd(d.linear()).angle() * (half.norm() + thickness);
    reuse = moved < 0.5 * cache->margin;
  }
  if (!reuse) {
    tris.clear();
    const double grow = cache ? cache->margin : 0.0;
    query_box(X_OP * Eigen::Translation3d(0, 0, -0.5 * thickness), half + Eigen::Vector3d::Constant(grow), &tris);
    if (cache) {
      cache->valid = true;
      cache->X_OP = X_OP;
    }
  }
  if (tris.empty()) return 0;
  const Eigen::Vector3d z_O = X_OP.linear().col(2);
  const Eigen::Isometry3d X_PO = X_OP.inverse();
  const double du = width / nu, dv = length / nv;
  std::vector<double> best(static_cast<std::size_t>(nu) * nv, std::numeric_limits<double>::infinity());
  for (int t : tris) {
    // Facing the pad (outward normal against the pad's z): most of the rest leave here. A
    // two-sided triangle facing away is taken reversed.
    const double facing = normals_[t].dot(z_O);
    const bool reverse = two_sided_[t] && facing > 0;
    if (facing >= 0 && !reverse) continue;
    const Eigen::Vector3i& tri = triangles_[t];
    Eigen::Vector3d q0 = X_PO * vertices_[tri[0]];
    Eigen::Vector3d q1 = X_PO * vertices_[tri[1]];
    Eigen::Vector3d q2 = X_PO * vertices_[tri[2]];
    if (reverse) std::swap(q1, q2);
    // Facing the pad: outward normal against +z (twice the signed projected area < 0).
    const double area2 = (q1.x() - q0.x()) * (q2.y() - q0.y()) - (q1.y() - q0.y()) * (q2.x() - q0.x());
    if (!(area2 < 0)) continue;
    const double xmin = std::min({q0.x(), q1.x(), q2.x()}), xmax = std::max({q0.x(), q1.x(), q2.x()});
    const double ymin = std::min({q0.y(), q1.y(), q2.y()}), ymax = std::max({q0.y(), q1.y(), q2.y()});
    const int i0 = std::max(0, static_cast<int>(std::ceil((xmin + 0.5 * width) / du - 0.5)));
    const int i1 = std::min(nu - 1, static_cast<int>(std::floor((xmax + 0.5 * width) / du - 0.5)));
    const int j0 = std::max(0, static_cast<int>(std::ceil((ymin + 0.5 * length) / dv - 0.5)));
    const int j1 = std::min(nv - 1, static_cast<int>(std::floor((ymax + 0.5 * length) / dv - 0.5)));
    for (int i = i0; i <= i1; ++i) {
      const double x = -0.5 * width + (i + 0.5) * du;
      for (int j = j0; j <= j1; ++j) {
        const double y = -0.5 * length + (j + 0.5) * dv;
        // Barycentric coordinates in the pad plane (area2 < 0: orientation reversed).
        const double w0 = ((q1.x() - x) * (q2.y() - y) - (q1.y() - y) * (q2.x() - x)) / area2;
        const double w1 = ((q2.x() - x) * (q0.y() - y) - (q2.y() - y) * (q0.x() - x)) / area2;
        const double w2 = 1.0 - w0 - w1;
        if (w0 < 0 || w1 < 0 || w2 < 0) continue;
        const double z = w0 * q0.z() + w1 * q1.z() + w2 * q2.z();
        if (z < -thickness || z >= 0) continue;
        double& b = best[static_cast<std::size_t>(i) * nv + j];
        if (z < b) b = z;  // the lowest facing surface above the layer's back
      }
    }
  }
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const double z = best[static_cast<std::size_t>(i) * nv + j];
      if (!std::isfinite(z)) continue;
      PadSample s;
      s.i = i;
      s.j = j;
      s.uv = Eigen::Vector2d(-0.5 * width + (i + 0.5) * du, -0.5 * length + (j + 0.5) * dv);
      s.p_O = X_OP * Eigen::Vector3d(s.uv.x(), s.uv.y(), z);
      s.depth = -z;
      out->push_back(s);
    }
  return static_cast<int>(out->size());
}

}  // namespace quadgrasp::sim

namespace quadgrasp::sim {

std::vector<PadSample> lump(const std::vector<PadSample>& fine, int sub) {
  std::vector<PadSample> out;
  if (sub <= 1) return fine;
  // fine is in (i, j) order: gather by coarse cell in a small map kept in first-seen order.
  std::vector<std::pair<long, PadSample>> acc;
  for (const PadSample& f : fine) {
    const long key = static_cast<long>(f.i / sub) * 100000 + f.j / sub;
    auto it = std::find_if(acc.begin(), acc.end(), [&](const auto& a) { return a.first == key; });
    if (it == acc.end()) {
      PadSample c;
      c.i = f.i / sub;
      c.j = f.j / sub;
      c.uv.setZero();
      c.p_O.setZero();
      c.depth = 0;
      c.points = 0;
      acc.emplace_back(key, c);
      it = acc.end() - 1;
    }
    PadSample& c = it->second;
    c.uv += f.depth * f.uv;
    c.p_O += f.depth * f.p_O;
    c.depth += f.depth;
    c.points += 1;
  }
  std::sort(acc.begin(), acc.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (auto& a : acc) {
    PadSample c = a.second;
    c.uv /= c.depth;
    c.p_O /= c.depth;
    c.depth /= c.points;
    out.push_back(c);
  }
  return out;
}

}  // namespace quadgrasp::sim
