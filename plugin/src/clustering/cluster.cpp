#include "clustering/cluster.hpp"

#include "quadric/fit.hpp"

#include <algorithm>
#include <cmath>
#include <cassert>
#include <queue>
#include <stdexcept>

namespace quadgrasp {
namespace {

struct Candidate {
  double key;    // max(error, floor)
  double area;   // merged area: tie-break, smaller first
  double error;  // RMS error of the merged fit
  int a, b;      // node ids, a < b
  int vec = -1;  // index into the solution-vector pool (warm start for the merged cluster)
};

struct Later {
  bool operator()(const Candidate& x, const Candidate& y) const {
    if (x.key != y.key) return x.key > y.key;
    if (x.area != y.area) return x.area > y.area;
    if (x.a != y.a) return x.a > y.a;
    return x.b > y.b;
  }
};

}  // namespace

double merge_priority(double cost, double floor, double band) {
  const double c = std::max(cost, floor);
  if (!(band > 0) || !std::isfinite(c) || !(floor > 0)) return c;
  const double lb = std::log1p(band);
  return floor * std::exp(lb * std::floor(std::log(c / floor) / lb + 1e-12));
}

MergeTree build_merge_tree(const Mesh& mesh, const ClusterOptions& options) {
  MergeTree t;
  const int F = static_cast<int>(mesh.num_faces());
  t.num_faces_ = F;
  t.nodes_.resize(F);
  t.moments_.reserve(std::max(1, 2 * F - 1));
  t.nodes_.reserve(std::max(1, 2 * F - 1));
  for (int f = 0; f < F; ++f) {
    const Eigen::Vector3i& tri = mesh.triangles[f];
    t.moments_.push_back(Moments::triangle(mesh.vertices[tri[0]], mesh.vertices[tri[1]],
                                           mesh.vertices[tri[2]]));
    t.nodes_[f].area = t.moments_[f].area();
  }
  const double floor = options.tie_floor * mesh.bbox_diagonal();
  auto band_key = [&](double err) { return merge_priority(err, floor, options.tie_band); };
  FitOptions eval_only;
  eval_only.want_quadric = options.full_solver;

  std::vector<std::vector<int>> nbrs(F);
  for (const auto& [f, g] : mesh.face_pairs) {
    nbrs[f].push_back(g);
    nbrs[g].push_back(f);
  }
  std::vector<int> rep(F);  // union-find over nodes: rep[x] == x for live clusters
  for (int f = 0; f < F; ++f) rep[f] = f;
  auto find = [&rep](int x) {
    int r = x;
    while (rep[r] != r) r = rep[r];
    while (rep[x] != r) {
      const int next = rep[x];
      rep[x] = r;
      x = next;
    }
    return r;
  };

  std::vector<Candidate> heap_storage;
  heap_storage.reserve(static_cast<std::size_t>(mesh.face_pairs.size()) * 4);
  std::priority_queue<Candidate, std::vector<Candidate>, Later> heap(Later{},
                                                                     std::move(heap_storage));
  // Per live node: the Taubin vector of its fit, to warm-start the fits of the merges it takes
  // part in. Each candidate keeps the vector of its own fit in a pool (slots are recycled when
  // the candidate is popped), so a merge needs no extra fit.
  std::vector<TaubinVector> vec(F);
  std::vector<TaubinVector> pool;
  std::vector<int> free_slots;
  // The frame of a merge is its larger part's (by area, then by id): candidates are evaluated
  // and merged nodes stored in it, so a candidate's solution vector fits the node it makes.
  auto larger_first = [&](int& a, int& b) {
    const double aa = t.moments_[a].area(), ab = t.moments_[b].area();
    if (aa < ab || (aa == ab && a > b)) std::swap(a, b);
  };
  auto push_pair = [&](int a, int b) {
    larger_first(a, b);
    const Moments m = merge_about_first(t.moments_[a], t.moments_[b]);
    FitOptions o = eval_only;
    o.warm_start = &vec[a];
    TaubinVector v;
    o.vector_out = &v;
    const FitResult fit = fit_taubin(m, o);
    ++t.evaluations_;
    int slot = -1;
    if (v.valid) {
      if (free_slots.empty()) {
        slot = static_cast<int>(pool.size());
        pool.push_back(v);
      } else {
        slot = free_slots.back();
        free_slots.pop_back();
        pool[slot] = v;
      }
    }
    // A merge that cannot be fitted (degenerate moments) is the most expensive, never skipped.
    const double err = fit.ok ? fit.rms_distance : HUGE_VAL;
    heap.push({band_key(err), m.area(), err, std::min(a, b), std::max(a, b), slot});
  };
  // Two triangles always lie on one quadric (the pair of their planes): error exactly 0.
  for (const auto& [f, g] : mesh.face_pairs)
    heap.push({band_key(0.0), t.moments_[f].area() + t.moments_[g].area(), 0.0, f, g});

  std::vector<int> merged;
  while (!heap.empty()) {
    const Candidate c = heap.top();
    heap.pop();
    if (c.vec >= 0) free_slots.push_back(c.vec);  // the slot stays readable until reused below
    if (rep[c.a] != c.a || rep[c.b] != c.b) continue;  // stale: one side merged already
    const int n = static_cast<int>(t.nodes_.size());
    MergeNode node;
    node.left = c.a;
    node.right = c.b;
    node.step = static_cast<int>(t.step_node_.size());
    node.error = c.error;
    node.num_faces = t.nodes_[c.a].num_faces + t.nodes_[c.b].num_faces;
    {
      // Moments about the larger part's origin (the frame its candidates were evaluated in),
      // and the merged fit's vector for the next warm starts.
      int big = c.a, small = c.b;
      larger_first(big, small);
      t.moments_.push_back(merge_about_first(t.moments_[big], t.moments_[small]));
      // The candidate was evaluated in exactly this frame (the larger part's origin).
      vec.push_back(c.vec >= 0 ? pool[c.vec] : TaubinVector{});
      vec[c.a] = TaubinVector{};
      vec[c.b] = TaubinVector{};
    }
    node.area = t.moments_.back().area();
    t.nodes_.push_back(node);
    t.nodes_[c.a].parent = n;
    t.nodes_[c.b].parent = n;
    t.step_node_.push_back(n);
    t.step_cost_.push_back(std::max(c.error, floor));
    t.step_key_.push_back(c.key);
    rep.push_back(n);
    rep[c.a] = n;
    rep[c.b] = n;

    // Neighbours of the new cluster: the live clusters adjacent to either part.
    merged.clear();
    for (int side : {c.a, c.b}) {
      for (int x : nbrs[side]) {
        const int r = find(x);
        if (r != n) merged.push_back(r);
      }
      std::vector<int>().swap(nbrs[side]);
    }
    std::sort(merged.begin(), merged.end());
    merged.erase(std::unique(merged.begin(), merged.end()), merged.end());
    nbrs.emplace_back(merged);
    for (int m : merged) push_pair(m, n);
  }
  return t;
}

int MergeTree::steps_at_level(double level) const {
  for (int i = 0; i < num_steps(); ++i)
    if (step_cost_[i] > level) return i;
  return num_steps();
}

Cut MergeTree::cut_at_level(double level) const { return cut_at_step(steps_at_level(level)); }

Cut MergeTree::cut_at_count(int count) const {
  const int steps = std::clamp(num_faces_ - count, 0, num_steps());
  return cut_at_step(steps);
}

Cut MergeTree::cut_at_step(int steps) const {
  if (steps < 0 || steps > num_steps())
    throw std::invalid_argument("cut_at_step: steps " + std::to_string(steps) +
                                " outside 0.." + std::to_string(num_steps()));
  Cut cut;
  cut.steps = steps;
  const int N = num_faces_ + steps;  // nodes that exist after `steps` merges
  std::vector<int> label(N, -1);
  for (int i = 0; i < N; ++i) {
    const int p = nodes_[i].parent;
    if (p < 0 || p >= N) {
      label[i] = static_cast<int>(cut.nodes.size());
      cut.nodes.push_back(i);
    }
  }
  for (int i = N - 1; i >= num_faces_; --i) {
    assert(label[i] >= 0);
    label[nodes_[i].left] = label[i];
    label[nodes_[i].right] = label[i];
  }
  cut.face_cluster.assign(label.begin(), label.begin() + num_faces_);
  return cut;
}

std::vector<int> MergeTree::faces_of(int node) const {
  std::vector<int> out, stack{node};
  while (!stack.empty()) {
    const int x = stack.back();
    stack.pop_back();
    if (x < num_faces_) {
      out.push_back(x);
    } else {
      stack.push_back(nodes_[x].left);
      stack.push_back(nodes_[x].right);
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace quadgrasp
