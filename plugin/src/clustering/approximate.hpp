// Stages 2+3 together: the quadric-surface approximation of a mesh at a given error level.
// In: a Mesh and its MergeTree. Out: one ClusterSurface per cluster of the cut, with its fitted
// quadric, canonical form and type, and the distance of the mesh from that quadric measured
// on the mesh itself (not the Taubin estimate), so the two can be compared.
#pragma once

#include "clustering/cluster.hpp"
#include "mesh/mesh.hpp"
#include "quadric/classify.hpp"
#include "quadric/fit.hpp"

#include <array>
#include <vector>

namespace quadgrasp {

struct ClusterSurface {
  int node = -1;                  // MergeTree node
  std::vector<int> faces;         // ascending
  double area = 0.0;              // m^2
  FitResult fit;
  CanonicalForm form;
  double mean_distance = 0.0;     // area-weighted mean |distance| of the faces to the quadric, m
  double max_distance = 0.0;      // over the sample points, m
};

struct Approximation {
  double level = 0.0;             // threshold the cut was made at, m
  Cut cut;
  std::vector<ClusterSurface> clusters;  // same order as cut.nodes
  /// Counts per QuadricType (indexed by the enum's value).
  std::array<int, 9> type_counts{};
  double worst_mean_distance() const;
};

/// Cut `tree` at `level` and fit, classify and measure every cluster.
Approximation approximate(const Mesh& mesh, const MergeTree& tree, double level,
                          const ClassifyOptions& classify = {});

/// Mean and max distance of a set of faces to a quadric, sampled at each face's centroid and
/// edge midpoints (area-weighted).
std::pair<double, double> measure_distance(const Mesh& mesh, const std::vector<int>& faces,
                                           const Quadric& quadric);

/// A distinct colour per cluster (deterministic), and per type a hue family: ellipsoids
/// red/orange, cylinders blue, one-sheet hyperboloids green, others grey.
std::vector<std::array<unsigned char, 3>> cluster_face_colors(const Approximation& approx);

}  // namespace quadgrasp
