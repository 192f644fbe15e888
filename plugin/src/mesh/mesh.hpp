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
// Vertices are first put in a canonical order, that of their first use by the triangles
// (unreferenced ones dropped), so the input's own vertex order does not matter (a PLY's order,
// assimp's, an STL's triangle soup give the same mesh for the same triangles).
// Welding is greedy and deterministic: vertices are visited in that order and one joins the
// lowest-indexed earlier representative within weld_tolerance * diagonal (distance <= the
// tolerance), else it becomes a representative itself; chains are not merged transitively.
// load_mesh merges every node's mesh instances with their accumulated transforms and applies a
// COLLADA <unit> (as assimp does). It keeps the file's own axes unless options.up says
// otherwise: UpAxis::kFile turns the mesh as the file declares (glTF/GLB: +Y is up by the glTF
// 2.0 specification; COLLADA: its <up_axis>, Y_UP when absent as in the COLLADA 1.4.1
// specification; every other format: z), MeshReport::up_axis says which axis was turned up.
//
// The order of build_mesh (the same for a file and for arrays, so that every path gives the
// same vertices): scale, turn the up axis to z, ROUND EVERY COORDINATE TO float32 (files and
// inline meshes: MeshLoadOptions::round_to_float32), order the
// vertices by their first use in the triangles, weld, drop degenerate/duplicate triangles,
// then (options.stand) move the mesh along z so that its lowest vertex is at z = 0 (rounded to
// float32 again). This makes the mesh independent of how it arrived: a file (assimp reads
// coordinates as float32, in that same order), the same coordinates sent inline over the bus
// (mesh_data carries doubles), a binary STL (float32) and an OBJ of the float32 coordinates in
// plain decimals with 9 significant digits all give bit-identical vertices, so the clustering
// and the plan are the same (docs/method.md, "The same mesh, however it arrives"). It costs at
// most 6e-8 of a coordinate (0.006 um on a 10 cm object), far below the weld tolerance. A mesh
// that came out of build_mesh, sent again (float32 already, standing already), comes out
// unchanged (the turn only permutes and negates coordinates, which is exact). A copy made with
// a scale other than 1 is only the same if it is scaled after the rounding: send the
// coordinates in their units and let the receiver scale.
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

/// Which axis of the mesh points up (away from the table). A turn is a rotation about the origin
/// that takes that axis to +z: x up (x, y, z) -> (-z, y, x); y up (x, y, z) -> (x, -z, y).
enum class UpAxis {
  kZ = 0,     // z is up: the coordinates are kept (the default of the library)
  kX = 1,
  kY = 2,
  kFile = 3,  // load_mesh: as the file declares (see the header note); build_mesh: z
};
/// "z", "x", "y", "file".
const char* to_string(UpAxis up);
/// "file", "x", "y" or "z" (also "X_UP" ... as COLLADA spells them); anything else throws
/// std::invalid_argument "up axis must be file, x, y or z, got '...'".
UpAxis parse_up_axis(const std::string& text);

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
  /// The mesh's up axis, turned to +z after the scale (see UpAxis). The library keeps the axes
  /// by default; the command-line tools default to "file".
  UpAxis up = UpAxis::kZ;
  /// Round every coordinate to float32 after the scale and the turn (and again after standing),
  /// see the header note. load_mesh always does (a no-op for what assimp reads, which is float32
  /// already, but not for node transforms), and so does the planner service for an inline mesh;
  /// build_mesh on its own keeps the doubles it is given unless asked (analytic shapes checked
  /// against closed forms, which float32 would move by 1e-9 m).
  bool round_to_float32 = false;
  /// Stand the mesh on z = 0: after welding, shift it along z so that its lowest vertex is at
  /// z = 0 (the table top at the object's placement). MeshReport::stand_shift says by how much.
  bool stand = false;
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
  char up_axis = 'z';                    // the mesh's axis that was turned to +z: 'x', 'y', 'z'
  std::string up_source = "given";       // why: "given", or what the file declared ("glTF: Y-up
                                         // by specification", "COLLADA <up_axis>Z_UP", ...)
  double stand_shift = 0.0;              // m added to every z by options.stand (0 if not stood)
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

/// A file's triangles as assimp reads them: its sub-meshes merged with their node transforms,
/// points and lines left out, coordinates as in the file (no scale, no turn, no welding).
struct RawMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
};
/// The import in this process (what the import helper runs). Throws MeshError naming the path.
RawMesh import_with_assimp(const std::string& path, std::size_t max_triangles);
/// The counts a mesh file's header announces, checked before any import: a PLY's element
/// counts, a binary STL's triangle count, an OFF file's vertex and face counts must be whole, the
/// faces within max_triangles (else MeshTooLargeError) and the elements within what the file's
/// size can hold (else MeshError). Other files, and files whose header it does not recognise,
/// pass (the import decides). Reads at most the header.
void check_mesh_header(const std::string& path, std::size_t max_triangles);
/// The import in a short-lived child process, the helper `quadgrasp_mesh_import` (found beside
/// the library, in ../libexec/quadgrasp/ from it, or at $QG_MESH_IMPORT_HELPER), under a memory
/// and a time limit: assimp crashes and aborts on hostile files, and that must take down only
/// the helper. A crash, an abort, running out of the memory limit or of the time limit (60 s;
/// $QG_MESH_IMPORT_TIMEOUT_S) is a MeshError naming the file and what happened. A header
/// check_mesh_header refuses is refused before any import. Without a helper (a build without it) the import runs in this
/// process, and the mesh's report says so.
RawMesh import_isolated(const std::string& path, std::size_t max_triangles, std::string* note = nullptr);

/// The up axis a file declares (kX, kY or kZ; see the header note) and where that comes from
/// ("glTF: Y-up by specification", "COLLADA <up_axis>Z_UP", "no up axis declared (obj): z").
/// Throws MeshError for a COLLADA <up_axis> that is not X_UP, Y_UP or Z_UP.
std::pair<UpAxis, std::string> declared_up_axis(const std::string& path);

/// Validate and build a mesh from raw arrays (e.g. a mesh that came inline in a message):
/// check, multiply by options.scale, turn options.up to z (kFile counts as z here), round to
/// float32 (options.round_to_float32), order the vertices by first use, weld, drop degenerate and duplicate triangles, remove unreferenced vertices, stand
/// it on z = 0 when options.stand, derive normals/adjacency/shells, report. `source` names it in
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
