#include "collision/collision.hpp"

#include <fcl/geometry/bvh/BVH_model.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/math/bv/OBBRSS.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/distance.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <deque>
#include <iterator>
#include <map>
#include <mutex>
#include <stdexcept>

namespace quadgrasp {
namespace {

using Bvh = fcl::BVHModel<fcl::OBBRSSd>;

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

// A BVH over some of the mesh's faces, with vertices re-indexed to the ones they use.
std::shared_ptr<const Bvh> build_bvh(const std::vector<fcl::Vector3d>& vertices,
                                     const std::vector<fcl::Triangle>& triangles,
                                     const std::vector<int>& faces) {
  std::vector<int> local(vertices.size(), -1);
  std::vector<fcl::Vector3d> ps;
  std::vector<fcl::Triangle> ts;
  ts.reserve(faces.size());
  for (int f : faces) {
    std::size_t idx[3];
    for (int i = 0; i < 3; ++i) {
      const std::size_t v = triangles[f][i];
      if (local[v] < 0) {
        local[v] = static_cast<int>(ps.size());
        ps.push_back(vertices[v]);
      }
      idx[i] = static_cast<std::size_t>(local[v]);
    }
    ts.emplace_back(idx[0], idx[1], idx[2]);
  }
  auto bvh = std::make_shared<Bvh>();
  bvh->beginModel(static_cast<int>(ts.size()), static_cast<int>(ps.size()));
  bvh->addSubModel(ps, ts);
  bvh->endModel();
  return bvh;
}

// A part as FCL sees it: a box at X_OB.
struct PartBox {
  const char* part;
  Eigen::Isometry3d X_OB;
  Eigen::Vector3d size;
};

// The box's axis-aligned bounds in O.
Eigen::AlignedBox3d bounds(const PartBox& b) {
  const Eigen::Vector3d half =
      (b.X_OB.linear().cwiseAbs() * (0.5 * b.size)).eval();
  return Eigen::AlignedBox3d(b.X_OB.translation() - half, b.X_OB.translation() + half);
}

// A lower bound of the distance between two boxes' contents (0 when the bounds overlap).
double gap(const Eigen::AlignedBox3d& a, const Eigen::AlignedBox3d& b) {
  const Eigen::Vector3d d =
      (a.min() - b.max()).cwiseMax(b.min() - a.max()).cwiseMax(Eigen::Vector3d::Zero());
  return d.norm();
}

// Lowest signed height of the box's corners above the plane (negative: inside the solid).
double lowest_corner(const PartBox& b, const SupportPlane& plane) {
  double lo = std::numeric_limits<double>::infinity();
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d corner(((c & 1) ? 0.5 : -0.5) * b.size.x(),
                                 ((c & 2) ? 0.5 : -0.5) * b.size.y(),
                                 ((c & 4) ? 0.5 : -0.5) * b.size.z());
    lo = std::min(lo, plane.normal_O.dot(b.X_OB * corner - plane.point_O));
  }
  return lo;
}

}  // namespace

struct CollisionScene::Impl {
  static constexpr std::size_t kChunkFaces = 128;

  std::vector<fcl::Vector3d> vertices;
  std::vector<fcl::Triangle> triangles;
  std::optional<SupportPlane> support;

  // The mesh split spatially into chunks of at most kChunkFaces faces, each with its own BVH
  // and bounds: queries skip chunks by their bounds, and a target set only rebuilds the chunks
  // it touches (complements below).
  struct Chunk {
    std::vector<int> faces;  // sorted original face ids; the BVH's triangle i is faces[i]
    Eigen::AlignedBox3d box;
    std::shared_ptr<const Bvh> bvh;
  };
  std::vector<Chunk> chunks;
  std::vector<int> chunk_of_face;

  // Per target set, the chunks without the target faces: the chunk's own BVH when it holds no
  // target face, a rebuilt one when it does, nullptr when all its faces are target.
  struct Complement {
    std::vector<std::shared_ptr<const Bvh>> bvh;  // per chunk
    std::vector<std::vector<int>> faces;          // per rebuilt chunk: its BVH's face ids
  };
  mutable std::mutex mutex;
  mutable std::map<std::vector<int>, std::shared_ptr<const Complement>> cache;
  mutable std::deque<std::vector<int>> cache_order;  // oldest first

  void build_chunks() {
    std::vector<Eigen::Vector3d> centroid(triangles.size());
    for (std::size_t f = 0; f < triangles.size(); ++f)
      centroid[f] = (vertices[triangles[f][0]] + vertices[triangles[f][1]] +
                     vertices[triangles[f][2]]) / 3.0;
    std::vector<int> order(triangles.size());
    for (std::size_t f = 0; f < order.size(); ++f) order[f] = static_cast<int>(f);
    // Median split along the longest axis of the centroids' bounds, depth first.
    std::vector<std::pair<std::size_t, std::size_t>> todo{{0, order.size()}};
    while (!todo.empty()) {
      const auto [lo, hi] = todo.back();
      todo.pop_back();
      if (hi - lo <= kChunkFaces) {
        Chunk c;
        c.faces.assign(order.begin() + lo, order.begin() + hi);
        std::sort(c.faces.begin(), c.faces.end());
        c.box.setEmpty();
        for (int f : c.faces)
          for (int i = 0; i < 3; ++i) c.box.extend(vertices[triangles[f][i]]);
        chunks.push_back(std::move(c));
        continue;
      }
      Eigen::AlignedBox3d b;
      b.setEmpty();
      for (std::size_t i = lo; i < hi; ++i) b.extend(centroid[order[i]]);
      int axis = 0;
      b.sizes().maxCoeff(&axis);
      const std::size_t mid = lo + (hi - lo) / 2;
      std::nth_element(order.begin() + lo, order.begin() + mid, order.begin() + hi,
                       [&](int a, int c) { return centroid[a][axis] < centroid[c][axis]; });
      todo.emplace_back(lo, mid);
      todo.emplace_back(mid, hi);
    }
    chunk_of_face.assign(triangles.size(), -1);
    for (std::size_t k = 0; k < chunks.size(); ++k) {
      for (int f : chunks[k].faces) chunk_of_face[f] = static_cast<int>(k);
      chunks[k].bvh = build_bvh(vertices, triangles, chunks[k].faces);
    }
  }

  std::shared_ptr<const Complement> complement(const std::vector<int>& target) const {
    {
      std::lock_guard<std::mutex> lock(mutex);
      auto it = cache.find(target);
      if (it != cache.end()) return it->second;
    }
    // Build outside the lock (another thread may build the same set; the first insert wins).
    auto c = std::make_shared<Complement>();
    c->bvh.resize(chunks.size());
    c->faces.resize(chunks.size());
    std::vector<std::vector<int>> removed(chunks.size());
    for (int f : target) removed[chunk_of_face[f]].push_back(f);  // sorted: target is
    for (std::size_t k = 0; k < chunks.size(); ++k) {
      if (removed[k].empty()) {
        c->bvh[k] = chunks[k].bvh;
        continue;
      }
      std::vector<int> rest;
      std::set_difference(chunks[k].faces.begin(), chunks[k].faces.end(), removed[k].begin(),
                          removed[k].end(), std::back_inserter(rest));
      if (!rest.empty()) c->bvh[k] = build_bvh(vertices, triangles, rest);
      c->faces[k] = std::move(rest);
    }
    std::lock_guard<std::mutex> lock(mutex);
    auto [it, inserted] = cache.emplace(target, c);
    if (inserted) {
      cache_order.push_back(target);
      while (cache.size() > kMaxCachedTargetSets) {
        cache.erase(cache_order.front());
        cache_order.pop_front();
      }
    }
    return it->second;
  }

  std::shared_ptr<const Complement> cached_complement(const std::vector<int>& target) const {
    std::lock_guard<std::mutex> lock(mutex);
    auto it = cache.find(target);
    return it == cache.end() ? nullptr : it->second;
  }

  // Non-target triangles the box hits, appended to `hits` (unsorted; with hits == nullptr,
  // stops at the first). Returns whether any. With the target set's complement at hand, its
  // chunks are queried (no target triangle is tested at all); else the chunks of the whole
  // mesh, and hits on target triangles are dropped by id. Both give the same triangles.
  bool object_hits(const PartBox& b, const std::vector<int>& target, const Complement* comp,
                   std::vector<int>* hits) const {
    const fcl::Boxd box(b.size);
    const Eigen::AlignedBox3d bb = bounds(b);
    bool any = false;
    for (std::size_t k = 0; k < chunks.size(); ++k) {
      const Chunk& c = chunks[k];
      if (!c.box.intersects(bb)) continue;
      const Bvh* bvh = comp ? comp->bvh[k].get() : c.bvh.get();
      if (bvh == nullptr) continue;
      const std::vector<int>& faces =
          comp && comp->bvh[k] != c.bvh ? comp->faces[k] : c.faces;
      const bool filter = comp == nullptr;
      fcl::CollisionRequestd req(faces.size(), false);
      fcl::CollisionResultd res;
      fcl::collide(bvh, fcl::Transform3d::Identity(), &box, b.X_OB, req, res);
      for (std::size_t i = 0; i < res.numContacts(); ++i) {
        const int f = faces[res.getContact(i).b1];
        if (filter && std::binary_search(target.begin(), target.end(), f)) continue;
        any = true;
        if (hits == nullptr) return true;
        hits->push_back(f);
      }
    }
    return any;
  }

  // Distance from the box to the complement, if below `best` (else `best` unchanged).
  double distance_below(const PartBox& b, const Complement& comp, double best) const {
    const fcl::Boxd box(b.size);
    const Eigen::AlignedBox3d bb = bounds(b);
    std::vector<std::pair<double, std::size_t>> near;
    for (std::size_t k = 0; k < chunks.size(); ++k) {
      if (!comp.bvh[k]) continue;
      const double lb = gap(bb, chunks[k].box);
      if (lb < best) near.emplace_back(lb, k);
    }
    std::sort(near.begin(), near.end());
    for (const auto& [lb, k] : near) {
      if (lb >= best) break;
      fcl::DistanceRequestd req;
      fcl::DistanceResultd res;
      res.min_distance = best;  // FCL only reports (and explores for) something nearer
      fcl::distance(comp.bvh[k].get(), fcl::Transform3d::Identity(), &box, b.X_OB, req, res);
      best = std::min(best, std::max(0.0, res.min_distance));
    }
    return best;
  }

  bool support_hit(const PartBox& b) const {
    return support.has_value() && lowest_corner(b, *support) < 0;
  }
};

CollisionScene::CollisionScene(const Mesh& mesh_O, std::optional<SupportPlane> support)
    : impl_(std::make_unique<Impl>()) {
  if (mesh_O.triangles.empty())
    throw std::invalid_argument("CollisionScene: the mesh has no triangles");
  const int nv = static_cast<int>(mesh_O.vertices.size());
  impl_->vertices.reserve(mesh_O.vertices.size());
  for (std::size_t i = 0; i < mesh_O.vertices.size(); ++i) {
    if (!mesh_O.vertices[i].allFinite())
      throw std::invalid_argument("CollisionScene: mesh vertex " + std::to_string(i) +
                                  " is not finite");
    impl_->vertices.push_back(mesh_O.vertices[i]);
  }
  impl_->triangles.reserve(mesh_O.triangles.size());
  for (std::size_t f = 0; f < mesh_O.triangles.size(); ++f) {
    const Eigen::Vector3i& t = mesh_O.triangles[f];
    if (t.minCoeff() < 0 || t.maxCoeff() >= nv)
      throw std::invalid_argument("CollisionScene: triangle " + std::to_string(f) +
                                  " has a vertex index out of range [0, " + std::to_string(nv) +
                                  ")");
    impl_->triangles.emplace_back(t[0], t[1], t[2]);
  }
  if (support) {
    if (!support->point_O.allFinite() || !support->normal_O.allFinite())
      throw std::invalid_argument("CollisionScene: support plane point and normal must be finite");
    const double n = support->normal_O.norm();
    if (std::abs(n - 1.0) > 1e-6)
      throw std::invalid_argument("CollisionScene: support plane normal must be a unit vector, "
                                  "got norm " + num(n));
  }
  impl_->support = support;
  impl_->build_chunks();
}

CollisionScene::~CollisionScene() = default;
CollisionScene::CollisionScene(CollisionScene&&) noexcept = default;
CollisionScene& CollisionScene::operator=(CollisionScene&&) noexcept = default;

std::size_t CollisionScene::num_faces() const { return impl_->triangles.size(); }
const std::optional<SupportPlane>& CollisionScene::support() const { return impl_->support; }
std::size_t CollisionScene::cached_target_sets() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->cache.size();
}
void CollisionScene::clear_cache() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->cache.clear();
  impl_->cache_order.clear();
}

CollisionResult CollisionScene::check(const GripperModel& gripper, const Eigen::Isometry3d& X_OG,
                                      double opening_m, const std::vector<int>& target_faces,
                                      const CollisionRequest& request) const {
  // --- input ---------------------------------------------------------------------------------
  gripper.validate();
  if (!X_OG.matrix().allFinite())
    throw std::invalid_argument("CollisionScene::check: X_OG is not finite");
  const Eigen::Matrix3d R = X_OG.linear();
  const double orth = (R.transpose() * R - Eigen::Matrix3d::Identity()).norm();
  if (orth > 1e-6 || R.determinant() < 0)
    throw std::invalid_argument("CollisionScene::check: X_OG is not a rigid transform (|R^T R - I| = " +
                                num(orth) + ", det R = " + num(R.determinant()) + ")");
  const int nf = static_cast<int>(impl_->triangles.size());
  for (std::size_t i = 0; i < target_faces.size(); ++i) {
    const int f = target_faces[i];
    if (f < 0 || f >= nf)
      throw std::invalid_argument("CollisionScene::check: target_faces[" + std::to_string(i) +
                                  "] = " + std::to_string(f) + " is out of range [0, " +
                                  std::to_string(nf) + ")");
    if (i > 0 && f <= target_faces[i - 1])
      throw std::invalid_argument(
          "CollisionScene::check: target_faces must be strictly increasing, but target_faces[" +
          std::to_string(i) + "] = " + std::to_string(f) + " follows " +
          std::to_string(target_faces[i - 1]));
  }
  if (!(request.pad_allowance_m >= 0 && request.pad_allowance_m < gripper.pad.thickness_m))
    throw std::invalid_argument("CollisionScene::check: pad_allowance_m must be in [0, " +
                                num(gripper.pad.thickness_m) + ") (the pad thickness), got " +
                                num(request.pad_allowance_m));
  if (request.approach_steps < 0)
    throw std::invalid_argument("CollisionScene::check: approach_steps must be >= 0, got " +
                                std::to_string(request.approach_steps));
  const std::vector<GripperBox> boxes = gripper_boxes(gripper, opening_m);  // throws on opening

  // --- the checked parts, in G: full (support) and with the pad allowance (object) -----------
  struct Part {
    const GripperBox* box;
    Eigen::Isometry3d X_GB_object;  // pads moved back by half the allowance
    Eigen::Vector3d size_object;
  };
  std::vector<Part> parts;
  for (const GripperBox& b : boxes) {
    const bool is_pad = b.part == "pad0" || b.part == "pad1";
    const bool is_finger = b.part == "finger0" || b.part == "finger1";
    if ((b.part == "palm" && !request.check_palm) || (is_finger && !request.check_fingers) ||
        (is_pad && !request.check_pads))
      continue;
    Part p{&b, b.X_GB, b.size};
    if (is_pad && request.pad_allowance_m > 0) {
      const double s = b.part == "pad0" ? -1.0 : 1.0;
      p.size_object.y() -= request.pad_allowance_m;
      p.X_GB_object.translation().y() += s * 0.5 * request.pad_allowance_m;
    }
    parts.push_back(p);
  }
  const bool use_support = request.check_support && impl_->support.has_value();
  auto at = [&](const char* name, const Eigen::Isometry3d& X_GB, const Eigen::Vector3d& size,
                double dz = 0.0, double extend_z = 0.0) {
    Eigen::Isometry3d X = X_GB;
    X.translation().z() += dz - 0.5 * extend_z;
    Eigen::Vector3d s = size;
    s.z() += extend_z;
    return PartBox{name, X_OG * X, s};
  };

  // The complement: built for a clearance query, else used only when already cached.
  const std::shared_ptr<const Impl::Complement> comp =
      target_faces.empty() ? nullptr
      : request.compute_clearance || request.build_complement ? impl_->complement(target_faces)
                                  : impl_->cached_complement(target_faces);
  const Impl::Complement* comp_ptr = comp.get();

  CollisionResult out;
  // --- final pose ------------------------------------------------------------------------------
  std::vector<int> hits;
  std::vector<bool> part_hit_object(parts.size(), false);
  for (std::size_t i = 0; i < parts.size(); ++i) {
    const Part& p = parts[i];
    const char* name = p.box->part.c_str();
    const bool obj = impl_->object_hits(at(name, p.X_GB_object, p.size_object), target_faces,
                                        comp_ptr, &hits);
    const bool sup = use_support && impl_->support_hit(at(name, p.box->X_GB, p.box->size));
    part_hit_object[i] = obj;
    if (obj) out.flags |= kCollisionObject;
    if (sup) out.flags |= kCollisionSupport;
    if ((obj || sup) && out.part.empty()) out.part = p.box->part;
  }
  std::sort(hits.begin(), hits.end());
  out.object_triangles_hit =
      static_cast<int>(std::unique(hits.begin(), hits.end()) - hits.begin());

  // --- approach path -------------------------------------------------------------------------
  const double d = gripper.approach.distance_m;
  if (request.check_approach) {
    bool blocked = false;
    std::string first;
    if (request.approach_steps == 0) {
      for (const Part& p : parts) {
        const char* name = p.box->part.c_str();
        const bool hit =
            impl_->object_hits(at(name, p.X_GB_object, p.size_object, 0.0, d), target_faces,
                               comp_ptr, nullptr) ||
            (use_support && impl_->support_hit(at(name, p.box->X_GB, p.box->size, 0.0, d)));
        if (hit) {
          blocked = true;
          first = p.box->part;
          break;
        }
      }
    } else {
      const int n = request.approach_steps;
      for (int k = 0; k <= n && !blocked; ++k) {
        const double dz = -d * (1.0 - static_cast<double>(k) / n);
        for (const Part& p : parts) {
          const char* name = p.box->part.c_str();
          const bool hit =
              impl_->object_hits(at(name, p.X_GB_object, p.size_object, dz), target_faces,
                                 comp_ptr, nullptr) ||
              (use_support && impl_->support_hit(at(name, p.box->X_GB, p.box->size, dz)));
          if (hit) {
            blocked = true;
            first = p.box->part;
            break;
          }
        }
      }
    }
    if (blocked) {
      out.flags |= kCollisionApproach;
      if (out.part.empty()) out.part = first;
    }
  }
  out.collides = out.flags != 0;

  // --- clearance -----------------------------------------------------------------------------
  if (request.compute_clearance) {
    const auto all = target_faces.empty() ? impl_->complement(target_faces) : comp;
    out.clearance_m = std::numeric_limits<double>::infinity();
    // Pads first: usually nearest, so their distance prunes the others' searches.
    std::vector<std::size_t> order;
    for (std::size_t i = 0; i < parts.size(); ++i)
      if (parts[i].box->part.rfind("pad", 0) == 0) order.push_back(i);
    for (std::size_t i = 0; i < parts.size(); ++i)
      if (parts[i].box->part.rfind("pad", 0) != 0) order.push_back(i);
    int best_rank = -1;  // ties go to the part earlier in gripper_boxes() order
    auto offer = [&](double c, std::size_t i) {
      const int rank = static_cast<int>(i);
      if (c < out.clearance_m || (c == out.clearance_m && rank < best_rank) || best_rank < 0) {
        out.clearance_m = c;
        out.clearance_part = parts[i].box->part;
        best_rank = rank;
      }
    };
    for (std::size_t i : order) {
      const Part& p = parts[i];
      const char* name = p.box->part.c_str();
      if (use_support)
        offer(lowest_corner(at(name, p.box->X_GB, p.box->size), *impl_->support), i);
      if (part_hit_object[i]) {
        offer(0.0, i);
        continue;
      }
      // Search only below the best so far, allowing an exact tie to be found.
      const double limit = std::nextafter(out.clearance_m, std::numeric_limits<double>::infinity());
      const double dist =
          impl_->distance_below(at(name, p.X_GB_object, p.size_object), *all, limit);
      if (dist < limit) offer(dist, i);
    }
  }
  return out;
}

}  // namespace quadgrasp
