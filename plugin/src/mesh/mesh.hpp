// Stage 1, mesh: import a triangle mesh from a file (assimp) or from raw arrays (a mesh that
// came inline over the bus), weld vertices, drop degenerate triangles, build face adjacency and
// area-weighted normals, and validate. In: a path or arrays. Out: a Mesh with a MeshReport.
// Bad input (missing file, not a mesh, empty, NaN/Inf, too many triangles) throws MeshError with
// a message that names the source and the problem; problems the planner can live with
// (degenerate triangles dropped, open boundaries, non-manifold edges, several shells, a size that
// suggests other units) are reported in MeshReport and kept usable.
//
// Units check (MeshReport::suggested_scale, a factor on the coordinates as loaded, i.e. after
// options.scale; multiply options.scale by it). Everyday graspable objects have a bounding-box
// diagonal of 0.03..1.5 m. A diagonal over 3 m is taken for centimetres or millimetres given as
// metres: 0.001 if the diagonal is over 150 and 0.001 brings it into 0.03..1.5 m, else 0.01 if
// that does, else 0.001 (a large part in millimetres), warning "size suggests millimetres (or
// centimetres) given as metres: bounding box diagonal X m; suggested scale 0.001". A diagonal
// under 0.005 m is taken for a mesh already in metres scaled down as mm or cm: 1000 if only 1000
// brings it into range, else 100 if that does, else 1000, with a warning "size suggests a mesh
// already in metres scaled down ...; suggested scale F". The suggestion is never applied.
//
// Welding is greedy and deterministic: vertices are visited in index order and one joins the
// lowest-indexed earlier representative within weld_tolerance * diagonal (distance <= the
// tolerance), else it becomes a representative itself; chains are not merged transitively.
// load_mesh keeps the file's own axes (a COLLADA up_axis is not applied; its <unit> is, as
// assimp does) and merges every node's mesh instances with their accumulated transforms.
#pragma once

#include <Eigen/Core>

#include <array>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace quadgrasp {

/// Bad mesh input. what() names the source (file path or "inline mesh") and the problem.
class MeshError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The mesh has more triangles than MeshLoadOptions::max_triangles (a MeshError too).
class MeshTooLargeError : public MeshError {
 public:
  using MeshError::MeshError;
};

struct MeshLoadOptions {
  /// Uniform scale applied to the coordinates after import and node transforms, by
  /// build_mesh (e.g. 0.01 for centimetres). Must be positive and finite, else MeshError.
  double scale = 1.0;
  /// More triangles than this (after triangulation, before welding) is refused with MeshError.
  std::size_t max_triangles = 2'000'000;
  /// Vertices within weld_tolerance * (bounding-box diagonal) are merged into one (see the
  /// welding note above); <= 0 merges exact copies only.
  double weld_tolerance = 1e-7;
  /// A triangle whose area is below degenerate_area * diagonal^2 (or that repeats a vertex
  /// after welding) is dropped and counted.
  double degenerate_area = 1e-14;
};

/// What validation found. Everything here is a fact about the input, not an error.
struct MeshReport {
  std::string source;                    // path, or "inline mesh"
  std::size_t input_vertices = 0;        // as imported, before welding
  std::size_t input_triangles = 0;       // as imported (after triangulation of polygons)
  std::size_t welded_vertices = 0;       // vertices merged into another one by welding
  std::size_t unreferenced_dropped = 0;  // vertices no kept triangle uses (removed)
  std::size_t degenerate_dropped = 0;    // zero-area or repeated-vertex triangles dropped
  std::size_t duplicate_dropped = 0;     // exact repeats of a triangle dropped
  std::size_t boundary_edges = 0;        // edges with one triangle (open surface)
  std::size_t nonmanifold_edges = 0;     // edges with three or more triangles
  std::size_t shells = 0;                // connected components (by shared edges)
  Eigen::Vector3d bbox_min = Eigen::Vector3d::Zero();
  Eigen::Vector3d bbox_max = Eigen::Vector3d::Zero();
  double suggested_scale = 1.0;          // != 1 when the size suggests mm or cm given as metres
  std::vector<std::string> warnings;     // one readable sentence each
  bool closed() const { return boundary_edges == 0 && nonmanifold_edges == 0; }
};

/// An indexed triangle mesh in metres with its derived data. Triangles are counter-clockwise
/// seen from outside when the input was consistently oriented (not enforced).
struct Mesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
  // Derived by build_mesh(); sizes match triangles / vertices.
  std::vector<Eigen::Vector3d> face_normals;    // unit
  std::vector<double> face_areas;               // m^2
  /// Area-weighted average of the face normals, unit; where they cancel (a sheet folded onto
  /// itself) the normal of the vertex's first face.
  std::vector<Eigen::Vector3d> vertex_normals;
  /// face_adjacent[f][i]: the face across edge (v_i, v_(i+1)%3) of face f when that edge is
  /// shared by exactly two faces, else -1 (open boundary or non-manifold edge).
  std::vector<std::array<int, 3>> face_adjacent;
  /// Every unordered pair of distinct faces that share an edge (f < g), including the pairs
  /// around a non-manifold edge, sorted and unique. This is the adjacency the clustering uses.
  /// An edge shared by more than 16 faces (pathological input) pairs them as a chain in face
  /// order instead of all pairs, so that the size stays linear; the warning says so.
  std::vector<std::pair<int, int>> face_pairs;
  std::vector<int> shell_of_face;               // 0 .. report.shells-1
  MeshReport report;

  std::size_t num_faces() const { return triangles.size(); }
  double total_area() const;
  double bbox_diagonal() const { return (report.bbox_max - report.bbox_min).norm(); }
};

/// Import a file with assimp (STL, OBJ, PLY, OFF, glTF/GLB, DAE, 3MF and whatever else assimp
/// reads), merge all its sub-meshes (with their node transforms) into one mesh, then
/// build_mesh(). Throws MeshError naming the path when the file is missing, unreadable, not a
/// mesh, empty, has non-finite coordinates, or has more than options.max_triangles triangles.
Mesh load_mesh(const std::string& path, const MeshLoadOptions& options = {});

/// Validate and build a mesh from raw arrays (e.g. a mesh that came inline in a message):
/// check, multiply by options.scale, weld, drop degenerate and duplicate triangles, remove
/// unreferenced vertices, derive normals/adjacency/shells, report. `source` names it in
/// messages. Throws MeshError like load_mesh, and also for triangle indices out of range and
/// when no non-degenerate triangle is left.
Mesh build_mesh(std::vector<Eigen::Vector3d> vertices, std::vector<Eigen::Vector3i> triangles,
                const std::string& source, const MeshLoadOptions& options = {});

/// Write a binary little-endian PLY (float x y z; per face an int index list and uchar
/// red green blue) for looking at a clustering. face_rgb has one entry per triangle, else
/// std::invalid_argument. Throws std::runtime_error naming the path if it cannot be written.
void write_ply_face_colors(const std::string& path, const Mesh& mesh,
                           const std::vector<std::array<unsigned char, 3>>& face_rgb);

}  // namespace quadgrasp
