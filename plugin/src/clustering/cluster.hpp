// Stage 3, face clustering (paper section III-B, after Garland et al., ref. [19]).
// In: a Mesh. Out: a MergeTree holding the whole greedy merge history, from one cluster per
// triangle up to one cluster per shell, so that the clustering at any error level (or any
// cluster count) is cut from it without recomputing anything.
//
// Greedy: every pair of adjacent clusters is a candidate merge whose cost is the Taubin RMS
// distance of the merged cluster's quadric (fit from summed moments, no pass over triangles).
// The cheapest merge is taken first from a priority queue; candidates made stale by an earlier
// merge are discarded when popped. Ties: costs below `tie_floor` (relative to the mesh's
// bounding-box diagonal), and costs in the same band of a geometric grid of ratio 1 + tie_band,
// count as equal and are taken smallest merged area first. On exactly flat or exactly quadric
// regions (a tessellated sphere) every merge costs about the same, and without the rule one
// cluster swallows its neighbours one small piece at a time, re-evaluating its whole boundary
// each time; with it the tree stays balanced (docs/method.md, section 4).
#pragma once

#include "mesh/mesh.hpp"
#include "quadric/moments.hpp"

#include <vector>

namespace quadgrasp {

struct ClusterOptions {
  /// Merge costs below tie_floor * bbox diagonal are equal; ties go to the smaller merge.
  double tie_floor = 1e-6;
  /// Costs in the same band of a geometric grid of ratio 1 + tie_band count as equal too (the
  /// smaller merge first). 0 = strict cost order.
  double tie_band = 0.2;
  /// Evaluate every candidate merge with the full eigen-solver instead of the certified inverse
  /// iteration (same costs within 1e-4; slower). For benchmarks and tests.
  bool full_solver = false;
};

struct MergeNode {
  int left = -1, right = -1;  // children (-1 for a leaf, which is the triangle with this index)
  int parent = -1;            // -1 for a root
  int step = -1;              // index of the merge that made this node (-1 for a leaf)
  double error = 0.0;         // Taubin RMS distance of the node's quadric, m
  double area = 0.0;          // m^2
  int num_faces = 1;
};

/// A clustering cut from the tree: every face belongs to exactly one of `nodes`.
struct Cut {
  int steps = 0;                 // merges applied
  std::vector<int> nodes;        // tree nodes that are the clusters, in ascending node order
  std::vector<int> face_cluster; // per face, index into nodes
};

class MergeTree {
 public:
  int num_faces() const { return num_faces_; }
  int num_steps() const { return static_cast<int>(step_node_.size()); }
  const std::vector<MergeNode>& nodes() const { return nodes_; }
  const MergeNode& node(int i) const { return nodes_[i]; }
  const Moments& moments(int i) const { return moments_[i]; }
  /// The cost of merge i: max(error of the merged fit, floor).
  double step_cost(int i) const { return step_cost_[i]; }
  /// The priority key merge i was taken with (the lower edge of its cost band).
  double step_key(int i) const { return step_key_[i]; }
  int step_node(int i) const { return step_node_[i]; }

  /// The clustering after the first `steps` merges.
  Cut cut_at_step(int steps) const;
  /// The clustering at which the greedy process stops for threshold `level` (m): all merges
  /// taken until the cheapest remaining one costs more than `level`. Every cluster of the cut
  /// has error <= max(level, floor).
  Cut cut_at_level(double level) const;
  /// The clustering with max(count, number of roots) clusters.
  Cut cut_at_count(int count) const;
  /// Steps taken at threshold `level` (the size of cut_at_level's history).
  int steps_at_level(double level) const;
  /// Merge candidates evaluated (quadric fits) while building the tree.
  long evaluations() const { return evaluations_; }
  /// Faces of a node (leaves under it), ascending.
  std::vector<int> faces_of(int node) const;

 private:
  friend MergeTree build_merge_tree(const Mesh&, const ClusterOptions&);
  int num_faces_ = 0;
  std::vector<MergeNode> nodes_;
  std::vector<Moments> moments_;
  std::vector<int> step_node_;
  std::vector<double> step_cost_;
  std::vector<double> step_key_;
  long evaluations_ = 0;
};

/// The priority key of a merge of cost `cost` (m): max(cost, floor) rounded down to its band of
/// the geometric grid floor * (1 + band)^k. Equal keys are ties (taken smallest area first).
double merge_priority(double cost, double floor, double band);

/// Run the greedy merging to the end (one cluster per shell). Single-threaded, deterministic.
MergeTree build_merge_tree(const Mesh& mesh, const ClusterOptions& options = {});

}  // namespace quadgrasp
