#include "mesh/mesh.hpp"

#include <assimp/Importer.hpp>
#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <numeric>
#include <sstream>
#include <tuple>

namespace quadgrasp {

namespace {

// More faces than this on one non-manifold edge are paired as a chain, not all pairs (keeps
// face_pairs linear in the input; see the header).
constexpr std::size_t kMaxFanPairs = 16;

// Everyday graspable objects: bounding-box diagonal in metres.
constexpr double kObjectDiagMin = 0.03;
constexpr double kObjectDiagMax = 1.5;
constexpr double kTooLargeDiag = 3.0;
constexpr double kTooSmallDiag = 0.005;

std::string quoted(const std::string& s) { return "\"" + s + "\""; }

[[noreturn]] void fail(const std::string& source, const std::string& problem) {
  throw MeshError(quoted(source) + ": " + problem);
}

std::string fmt(double x, int precision = 6) {
  if (std::isnan(x)) return "nan";  // not "-nan"
  std::ostringstream os;
  os << std::setprecision(precision) << x;
  return os.str();
}

std::string fmt(const Eigen::Vector3d& v) {
  return "(" + fmt(v.x()) + ", " + fmt(v.y()) + ", " + fmt(v.z()) + ")";
}

void check_triangle_limit(const std::string& source, std::size_t n, std::size_t limit) {
  if (n > limit) {
    throw MeshTooLargeError(quoted(source) + ": has " + std::to_string(n) + " triangles, more than the limit of " +
                            std::to_string(limit) + "; raise max_triangles or simplify the mesh");
  }
}

void check_options(const std::string& source, const MeshLoadOptions& options) {
  if (!(std::isfinite(options.scale) && options.scale > 0.0)) {
    fail(source, "scale " + fmt(options.scale) +
                     " is not allowed; it must be a positive finite number (e.g. 0.01 for "
                     "centimetres, 0.001 for millimetres)");
  }
}

// A well-mixed 64-bit hash (splitmix64 finaliser).
std::uint64_t mix(std::uint64_t x) {
  x ^= x >> 30;
  x *= 0xbf58476d1ce4e5b9ULL;
  x ^= x >> 27;
  x *= 0x94d049bb133111ebULL;
  x ^= x >> 31;
  return x;
}

std::uint64_t hash_cell(std::int64_t cx, std::int64_t cy, std::int64_t cz) {
  std::uint64_t h = mix(static_cast<std::uint64_t>(cx));
  h = mix(h ^ static_cast<std::uint64_t>(cy));
  return mix(h ^ static_cast<std::uint64_t>(cz));
}

std::uint64_t hash_exact(const Eigen::Vector3d& p) {
  std::uint64_t h = 0;
  for (int k = 0; k < 3; ++k) {
    double c = p[k] == 0.0 ? 0.0 : p[k];  // -0 == +0
    std::uint64_t bits;
    std::memcpy(&bits, &c, sizeof bits);
    h = mix(h ^ bits);
  }
  return h;
}

// Weld the used vertices: rep[i] is the representative of vertex i (rep[i] == i for a
// representative, -1 for an unused vertex). Vertices are visited in index order; a vertex joins
// the lowest-indexed representative within eps of it, else becomes one. Expected O(n):
// 1. exact copies join their first occurrence (one hash probe each). This gives the same result
//    as the greedy pass over all vertices: a copy sees the representatives its first occurrence
//    saw plus later (higher-indexed) ones, so the lowest one within eps is the same.
// 2. the first occurrences are welded with a spatial hash of cells 8*eps wide: along an axis
//    the eps-ball reaches the neighbouring cell only within eps of the border (1 time in 4), so
//    1 to 8, on average about 2, buckets are probed.
// Buckets hold chains of vertices; different cells may share a bucket (distances are checked).
std::vector<int> weld(const std::vector<Eigen::Vector3d>& v, const std::vector<char>& used,
                      std::size_t num_used, double eps, const Eigen::Vector3d& origin) {
  const std::size_t n = v.size();
  std::vector<int> rep(n, -1);
  std::vector<int> next(n, -1);
  const auto make_table = [](std::size_t count) {
    std::size_t size = 16;
    while (size < 2 * count) size *= 2;
    return std::vector<int>(size, -1);
  };

  std::vector<int> head = make_table(num_used);
  std::uint64_t mask = head.size() - 1;
  std::vector<int> unique;
  unique.reserve(num_used);
  for (std::size_t i = 0; i < n; ++i) {
    if (!used[i]) continue;
    const std::uint64_t b = hash_exact(v[i]) & mask;
    int first = -1;
    for (int r = head[b]; r >= 0; r = next[r]) {
      if (v[r] == v[i]) {
        first = r;  // chains hold distinct positions, so there is one
        break;
      }
    }
    if (first >= 0) {
      rep[i] = first;
    } else {
      rep[i] = static_cast<int>(i);
      next[i] = head[b];
      head[b] = static_cast<int>(i);
      unique.push_back(static_cast<int>(i));
    }
  }
  if (!(eps > 0.0)) return rep;

  head = make_table(unique.size());
  mask = head.size() - 1;
  constexpr double kCellsPerEps = 8.0;
  constexpr double kReach = 1.0 / kCellsPerEps + 1e-9;  // eps in cell units, rounding margin
  const double cell = kCellsPerEps * eps;
  const double eps2 = eps * eps;
  for (const int i : unique) {
    std::int64_t c[3];
    std::int64_t side[3];  // -1 or +1: the neighbour the ball reaches along this axis, or 0
    int corners = 0;       // bit k set: axis k has a neighbour to probe
    for (int k = 0; k < 3; ++k) {
      const double t = (v[i][k] - origin[k]) / cell;
      const double f = std::floor(t);
      c[k] = static_cast<std::int64_t>(f);
      side[k] = (t - f) <= kReach ? -1 : (f + 1.0 - t) <= kReach ? 1 : 0;
      if (side[k] != 0) corners |= 1 << k;
    }
    int best = -1;
    for (int corner = 0; corner < 8; ++corner) {
      if ((corner & corners) != corner) continue;
      const std::uint64_t b = hash_cell(c[0] + ((corner & 1) ? side[0] : 0),
                                        c[1] + ((corner & 2) ? side[1] : 0),
                                        c[2] + ((corner & 4) ? side[2] : 0)) &
                              mask;
      for (int r = head[b]; r >= 0; r = next[r]) {
        if ((best < 0 || r < best) && (v[r] - v[i]).squaredNorm() <= eps2) best = r;
      }
    }
    if (best >= 0) {
      rep[i] = best;
    } else {
      const std::uint64_t b = hash_cell(c[0], c[1], c[2]) & mask;
      next[i] = head[b];
      head[b] = i;
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (used[i] && rep[i] != static_cast<int>(i)) rep[i] = rep[rep[i]];  // copies follow
  }
  return rep;
}

// Items grouped by a small integer key (a vertex index) in O(n + keys), stable: returns the
// item order and the start of each key's run (size keys + 1).
void bucket_by(const std::vector<int>& key, std::size_t num_keys, std::vector<int>& order,
               std::vector<int>& start) {
  start.assign(num_keys + 1, 0);
  for (const int k : key) ++start[k + 1];
  for (std::size_t k = 0; k < num_keys; ++k) start[k + 1] += start[k];
  order.resize(key.size());
  std::vector<int> fill(start.begin(), start.end() - 1);
  for (std::size_t i = 0; i < key.size(); ++i) order[fill[key[i]]++] = static_cast<int>(i);
}

int find_root(std::vector<int>& parent, int x) {
  while (parent[x] != x) {
    parent[x] = parent[parent[x]];
    x = parent[x];
  }
  return x;
}

// The units check (see MeshReport::suggested_scale in the header).
void check_units(double diag, MeshReport& report) {
  if (!(diag > 0.0)) return;
  const auto in_range = [](double d) { return d >= kObjectDiagMin && d <= kObjectDiagMax; };
  const std::string size = "bounding box diagonal " + fmt(diag, 4) + " m";
  if (diag > kTooLargeDiag) {
    std::string unit;
    if (diag > 150.0 && in_range(diag * 0.001)) {
      report.suggested_scale = 0.001;
      unit = "millimetres";
    } else if (in_range(diag * 0.01)) {
      report.suggested_scale = 0.01;
      unit = "centimetres";
    } else {
      // Larger than 1.5 m even in millimetres: most likely millimetres of a large part.
      report.suggested_scale = 0.001;
      unit = "millimetres";
    }
    std::string w = "size suggests " + unit + " given as metres: " + size + "; suggested scale " +
                    fmt(report.suggested_scale);
    if (!in_range(diag * report.suggested_scale)) {
      w += " (even so " + fmt(diag * report.suggested_scale, 4) +
           " m, larger than an everyday object)";
    }
    report.warnings.push_back(w);
  } else if (diag < kTooSmallDiag) {
    if (in_range(diag * 1000.0) && !in_range(diag * 100.0)) {
      report.suggested_scale = 1000.0;
    } else if (in_range(diag * 100.0)) {
      report.suggested_scale = 100.0;
    } else {
      report.suggested_scale = 1000.0;
    }
    std::string w = "size suggests a mesh already in metres scaled down as millimetres or "
                    "centimetres: " + size + ", smaller than an everyday object; suggested scale " +
                    fmt(report.suggested_scale);
    if (!in_range(diag * report.suggested_scale)) {
      w += " (even so " + fmt(diag * report.suggested_scale, 4) + " m)";
    }
    report.warnings.push_back(w);
  }
}

void put_u32(std::ostream& os, std::uint32_t x) {
  const char b[4] = {static_cast<char>(x & 0xff), static_cast<char>((x >> 8) & 0xff),
                     static_cast<char>((x >> 16) & 0xff), static_cast<char>((x >> 24) & 0xff)};
  os.write(b, 4);
}

void put_f32(std::ostream& os, float f) {
  std::uint32_t x;
  std::memcpy(&x, &f, sizeof x);
  put_u32(os, x);
}

char up_char(UpAxis up) { return up == UpAxis::kX ? 'x' : up == UpAxis::kY ? 'y' : 'z'; }

// The turn that takes the up axis to +z (a proper rotation; exact: it permutes and negates).
Eigen::Vector3d turn_up(const Eigen::Vector3d& p, char up) {
  if (up == 'y') return Eigen::Vector3d(p.x(), -p.z(), p.y());
  if (up == 'x') return Eigen::Vector3d(-p.z(), p.y(), p.x());
  return p;
}

// Round to the nearest float32 (the caller keeps the values within float32's range). Through a
// volatile: GCC 12.2's loop vectorizer (-O2, -O3) drops a plain double -> float -> double round
// trip in a loop, leaving the double unchanged (reproduced on this toolchain, Debian 12).
double to_float32(double x) {
  volatile float f = static_cast<float>(x);
  return static_cast<double>(f);
}
Eigen::Vector3d to_float32(const Eigen::Vector3d& p) {
  return Eigen::Vector3d(to_float32(p.x()), to_float32(p.y()), to_float32(p.z()));
}

std::string lower_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

// The up axis a file declares, and where that comes from. glTF 2.0: "glTF uses a right-handed
// coordinate system ... +Y is up" (specification, section 3.4 Coordinate System and Units).
// COLLADA 1.4.1: <asset><up_axis> is X_UP, Y_UP or Z_UP, "the default is Y_UP" (specification,
// chapter 5, <asset>). The element is read from the file itself (it sits in the <asset> at the
// top) rather than from assimp, whose COLLADA importer would otherwise bake a turn to ITS Y-up
// convention into the root node (AI_CONFIG_IMPORT_COLLADA_IGNORE_UP_DIRECTION is set, so it
// does not). Every other format: z, "no up axis declared".
std::pair<char, std::string> declared_up(const std::string& path) {
  const std::string ext = lower_extension(path);
  if (ext == ".gltf" || ext == ".glb") return {'y', "glTF: Y-up by specification"};
  if (ext == ".dae") {
    std::ifstream in(path, std::ios::binary);
    std::string head(1 << 16, '\0');
    in.read(head.data(), static_cast<std::streamsize>(head.size()));
    head.resize(static_cast<std::size_t>(in.gcount()));
    const std::size_t a = head.find("<up_axis>");
    if (a == std::string::npos) return {'y', "COLLADA without <up_axis>: Y_UP by default"};
    std::size_t b = a + 9;
    while (b < head.size() && std::isspace(static_cast<unsigned char>(head[b]))) ++b;
    const std::string v = head.substr(b, 4);
    if (v == "X_UP") return {'x', "COLLADA <up_axis>X_UP"};
    if (v == "Y_UP") return {'y', "COLLADA <up_axis>Y_UP"};
    if (v == "Z_UP") return {'z', "COLLADA <up_axis>Z_UP"};
    fail(path, "COLLADA <up_axis> must be X_UP, Y_UP or Z_UP, got \"" + head.substr(b, 12) + "\"");
  }
  return {'z', "no up axis declared (" + (ext.empty() ? std::string("no extension") : ext.substr(1)) +
                   "): z"};
}

}  // namespace

const char* to_string(UpAxis up) {
  switch (up) {
    case UpAxis::kX: return "x";
    case UpAxis::kY: return "y";
    case UpAxis::kFile: return "file";
    default: return "z";
  }
}

UpAxis parse_up_axis(const std::string& text) {
  std::string t = text;
  for (char& c : t) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (t == "file") return UpAxis::kFile;
  if (t == "x" || t == "x_up") return UpAxis::kX;
  if (t == "y" || t == "y_up") return UpAxis::kY;
  if (t == "z" || t == "z_up") return UpAxis::kZ;
  throw std::invalid_argument("up axis must be file, x, y or z, got '" + text.substr(0, 40) + "'");
}

std::pair<UpAxis, std::string> declared_up_axis(const std::string& path) {
  const auto [axis, why] = declared_up(path);
  return {axis == 'x' ? UpAxis::kX : axis == 'y' ? UpAxis::kY : UpAxis::kZ, why};
}

double Mesh::total_area() const {
  return std::accumulate(face_areas.begin(), face_areas.end(), 0.0);
}

Mesh build_mesh(std::vector<Eigen::Vector3d> vertices, std::vector<Eigen::Vector3i> triangles,
                const std::string& source, const MeshLoadOptions& options) {
  MeshReport report;
  report.source = source;
  report.input_vertices = vertices.size();
  report.input_triangles = triangles.size();

  check_options(source, options);
  check_triangle_limit(source, triangles.size(), options.max_triangles);
  if (triangles.empty()) fail(source, "contains no triangles");
  if (vertices.size() > static_cast<std::size_t>(std::numeric_limits<int>::max())) {
    fail(source, "has " + std::to_string(vertices.size()) +
                     " vertices, more than the largest index " +
                     std::to_string(std::numeric_limits<int>::max()));
  }
  const char up = up_char(options.up);
  for (std::size_t i = 0; i < vertices.size(); ++i) {
    if (!vertices[i].allFinite()) {
      fail(source, "vertex " + std::to_string(i) + " has a non-finite coordinate " +
                       fmt(vertices[i]) + "; every coordinate must be a finite number");
    }
    vertices[i] *= options.scale;
    if (!vertices[i].allFinite() ||
        vertices[i].cwiseAbs().maxCoeff() > double(std::numeric_limits<float>::max())) {
      fail(source, "vertex " + std::to_string(i) + " overflows when scaled by " +
                       fmt(options.scale) + "; coordinates must stay finite (within float32's " +
                       "range, 3.4e38)");
    }
    vertices[i] = turn_up(vertices[i], up);
    if (options.round_to_float32) vertices[i] = to_float32(vertices[i]);
  }
  report.up_axis = up;
  // Canonical vertex order: the referenced vertices in order of first use by the triangles
  // (unreferenced ones are dropped here), so that the same triangles with the same coordinates
  // give the same mesh whatever order the vertices came in (a PLY's own order, assimp's joined
  // order, an STL's triangle soup).
  {
    const std::size_t nv_in = vertices.size();
    std::vector<int> first(nv_in, -1);
    std::vector<Eigen::Vector3d> ordered;
    for (std::size_t t = 0; t < triangles.size(); ++t) {
      for (int k = 0; k < 3; ++k) {
        const int idx = triangles[t][k];
        if (idx < 0 || static_cast<std::size_t>(idx) >= nv_in) {
          fail(source, "triangle " + std::to_string(t) + " has vertex index " +
                           std::to_string(idx) + " out of range; " +
                           (nv_in == 0 ? std::string("the mesh has no vertices")
                                       : "valid indices are 0.." + std::to_string(nv_in - 1)));
        }
        if (first[idx] < 0) {
          first[idx] = static_cast<int>(ordered.size());
          ordered.push_back(vertices[idx]);
        }
        triangles[t][k] = first[idx];
      }
    }
    vertices = std::move(ordered);
  }
  const std::size_t nv = vertices.size();
  const std::vector<char> used(nv, 1);
  const std::size_t num_used = nv;

  // Bounding box of the referenced vertices sets the tolerances.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (std::size_t i = 0; i < nv; ++i) {
    if (!used[i]) continue;
    lo = lo.cwiseMin(vertices[i]);
    hi = hi.cwiseMax(vertices[i]);
  }
  const double diag0 = (hi - lo).norm();
  double eps = options.weld_tolerance * diag0;
  // A tolerance below ~1e-15 of the size is below double resolution: weld exact copies only.
  if (!(options.weld_tolerance > 1e-15) || !std::isfinite(eps)) eps = 0.0;
  const std::vector<int> rep = weld(vertices, used, num_used, eps, lo);
  for (std::size_t i = 0; i < nv; ++i) {
    if (used[i] && rep[i] != static_cast<int>(i)) ++report.welded_vertices;
  }

  // Remap, drop degenerate triangles.
  const double min_area = options.degenerate_area * diag0 * diag0;
  std::vector<Eigen::Vector3i> tris;
  tris.reserve(triangles.size());
  for (const Eigen::Vector3i& t0 : triangles) {
    const Eigen::Vector3i t(rep[t0[0]], rep[t0[1]], rep[t0[2]]);
    if (t[0] == t[1] || t[1] == t[2] || t[2] == t[0]) {
      ++report.degenerate_dropped;
      continue;
    }
    const double area =
        0.5 * (vertices[t[1]] - vertices[t[0]]).cross(vertices[t[2]] - vertices[t[0]]).norm();
    if (!(area > min_area)) {
      ++report.degenerate_dropped;
      continue;
    }
    tris.push_back(t);
  }
  triangles.clear();
  triangles.shrink_to_fit();

  // Drop exact duplicates (same vertex set, either orientation); the first one is kept.
  // Grouped by the smallest vertex, then a small sort per group by the other two.
  {
    std::vector<int> lowest(tris.size());
    for (std::size_t f = 0; f < tris.size(); ++f) lowest[f] = tris[f].minCoeff();
    std::vector<int> order, start;
    bucket_by(lowest, nv, order, start);
    lowest.clear();
    lowest.shrink_to_fit();
    const auto others = [&](int f) {
      const Eigen::Vector3i& t = tris[f];
      const int lo3 = t.minCoeff();
      const int hi3 = t.maxCoeff();
      return std::pair<int, int>(t.sum() - lo3 - hi3, hi3);
    };
    std::vector<char> dup(tris.size(), 0);
    for (std::size_t k = 0; k < nv; ++k) {
      const auto b = order.begin() + start[k];
      const auto e = order.begin() + start[k + 1];
      if (e - b < 2) continue;
      std::sort(b, e, [&](int x, int y) {
        const auto ox = others(x), oy = others(y);
        return ox != oy ? ox < oy : x < y;
      });
      for (auto it = b + 1; it < e; ++it) {
        if (others(*it) == others(*(it - 1))) dup[*it] = 1;
      }
    }
    std::size_t out = 0;
    for (std::size_t f = 0; f < tris.size(); ++f) {
      if (dup[f]) {
        ++report.duplicate_dropped;
      } else {
        tris[out++] = tris[f];
      }
    }
    tris.resize(out);
  }
  if (tris.empty()) {
    fail(source, "no non-degenerate triangles: all " + std::to_string(report.input_triangles) +
                     " triangles have zero area or repeat a vertex after welding" +
                     (options.scale != 1.0 ? " at scale " + fmt(options.scale) +
                                                 " (is the scale meant? a scale this small merges the vertices)"
                                           : std::string()));
  }

  // Keep the referenced representatives, in their original order.
  std::vector<int> new_index(nv, -1);
  for (const Eigen::Vector3i& t : tris) {
    for (int k = 0; k < 3; ++k) new_index[t[k]] = 0;
  }
  Mesh mesh;
  for (std::size_t i = 0; i < nv; ++i) {
    if (new_index[i] == 0) {
      new_index[i] = static_cast<int>(mesh.vertices.size());
      mesh.vertices.push_back(vertices[i]);
    }
  }
  vertices.clear();
  vertices.shrink_to_fit();
  report.unreferenced_dropped =
      report.input_vertices - report.welded_vertices - mesh.vertices.size();
  if (options.stand) {
    // After welding, so that a mesh that stands already (its lowest kept vertex at z = 0) is
    // left exactly as it is; rounded to float32 again (a difference of two floats may not be one).
    double zmin = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector3d& p : mesh.vertices) zmin = std::min(zmin, p.z());
    if (zmin != 0.0) {
      for (Eigen::Vector3d& p : mesh.vertices)
        p.z() = options.round_to_float32 ? to_float32(p.z() - zmin) : p.z() - zmin;
      report.stand_shift = -zmin;
    }
  }
  mesh.triangles.resize(tris.size());
  for (std::size_t f = 0; f < tris.size(); ++f) {
    mesh.triangles[f] = Eigen::Vector3i(new_index[tris[f][0]], new_index[tris[f][1]],
                                        new_index[tris[f][2]]);
  }
  tris.clear();
  tris.shrink_to_fit();

  const std::size_t nf = mesh.triangles.size();
  const std::size_t n = mesh.vertices.size();

  // Face normals and areas; area-weighted vertex normals (sum of the cross products).
  mesh.face_normals.resize(nf);
  mesh.face_areas.resize(nf);
  std::vector<Eigen::Vector3d> vsum(n, Eigen::Vector3d::Zero());
  std::vector<double> vweight(n, 0.0);
  for (std::size_t f = 0; f < nf; ++f) {
    const Eigen::Vector3i& t = mesh.triangles[f];
    const Eigen::Vector3d c = (mesh.vertices[t[1]] - mesh.vertices[t[0]])
                                  .cross(mesh.vertices[t[2]] - mesh.vertices[t[0]]);
    const double len = c.norm();
    mesh.face_areas[f] = 0.5 * len;
    mesh.face_normals[f] = c / len;
    for (int k = 0; k < 3; ++k) {
      vsum[t[k]] += c;
      vweight[t[k]] += len;
    }
  }
  mesh.vertex_normals.resize(n);
  std::vector<int> first_face(n, -1);
  for (std::size_t f = nf; f-- > 0;) {
    for (int k = 0; k < 3; ++k) first_face[mesh.triangles[f][k]] = static_cast<int>(f);
  }
  for (std::size_t i = 0; i < n; ++i) {
    const double len = vsum[i].norm();
    // Opposite faces cancelling (a sheet folded on itself): fall back to a face normal.
    mesh.vertex_normals[i] = len > 1e-12 * vweight[i] ? Eigen::Vector3d(vsum[i] / len)
                                                      : mesh.face_normals[first_face[i]];
  }

  // Edges: the 3F half-edges h = 3f + i, (v_i, v_(i+1)%3) of face f, grouped by their lower
  // vertex, then a small sort per group by the upper vertex (ties in h order: by face).
  mesh.face_adjacent.assign(nf, {-1, -1, -1});
  std::vector<std::pair<int, int>> pairs;
  pairs.reserve(3 * nf / 2);
  std::size_t chained_fans = 0;
  {
    const auto vert = [&](int h, int j) { return mesh.triangles[h / 3][(h % 3 + j) % 3]; };
    std::vector<int> lower(3 * nf);
    for (std::size_t h = 0; h < 3 * nf; ++h) {
      lower[h] = std::min(vert(static_cast<int>(h), 0), vert(static_cast<int>(h), 1));
    }
    std::vector<int> order, start;
    bucket_by(lower, n, order, start);
    lower.clear();
    lower.shrink_to_fit();
    const auto upper = [&](int h) { return std::max(vert(h, 0), vert(h, 1)); };
    for (std::size_t vtx = 0; vtx < n; ++vtx) {
      const auto gb = order.begin() + start[vtx];
      const auto ge = order.begin() + start[vtx + 1];
      std::sort(gb, ge, [&](int x, int y) {
        const int ux = upper(x), uy = upper(y);
        return ux != uy ? ux < uy : x < y;
      });
      for (auto s = gb; s < ge;) {
        auto e = s + 1;
        while (e < ge && upper(*e) == upper(*s)) ++e;
        const auto k = static_cast<std::size_t>(e - s);
        if (k == 1) {
          ++report.boundary_edges;
        } else if (k == 2) {
          const int x = *s, y = *(s + 1);
          mesh.face_adjacent[x / 3][x % 3] = y / 3;
          mesh.face_adjacent[y / 3][y % 3] = x / 3;
          pairs.push_back(std::minmax(x / 3, y / 3));
        } else {
          ++report.nonmanifold_edges;
          if (k <= kMaxFanPairs) {
            for (auto a = s; a < e; ++a) {
              for (auto b = a + 1; b < e; ++b) pairs.push_back(std::minmax(*a / 3, *b / 3));
            }
          } else {
            ++chained_fans;
            for (auto a = s; a + 1 < e; ++a) pairs.push_back(std::minmax(*a / 3, *(a + 1) / 3));
          }
        }
        s = e;
      }
    }
  }
  // Sorted and unique: grouped by the first face, then a small sort per group.
  {
    std::vector<int> first(pairs.size());
    for (std::size_t i = 0; i < pairs.size(); ++i) first[i] = pairs[i].first;
    std::vector<int> order, start;
    bucket_by(first, nf, order, start);
    first.clear();
    first.shrink_to_fit();
    mesh.face_pairs.reserve(pairs.size());
    std::vector<int> seconds;
    for (std::size_t f = 0; f < nf; ++f) {
      seconds.clear();
      for (int i = start[f]; i < start[f + 1]; ++i) seconds.push_back(pairs[order[i]].second);
      std::sort(seconds.begin(), seconds.end());
      seconds.erase(std::unique(seconds.begin(), seconds.end()), seconds.end());
      for (const int g : seconds) mesh.face_pairs.emplace_back(static_cast<int>(f), g);
    }
  }

  // Shells: union-find over the shared edges, numbered in order of their first face.
  {
    std::vector<int> parent(nf);
    std::iota(parent.begin(), parent.end(), 0);
    for (const auto& [f, g] : mesh.face_pairs) {
      const int rf = find_root(parent, f);
      const int rg = find_root(parent, g);
      if (rf != rg) parent[std::max(rf, rg)] = std::min(rf, rg);
    }
    std::vector<int> shell_of_root(nf, -1);
    mesh.shell_of_face.resize(nf);
    int shells = 0;
    for (std::size_t f = 0; f < nf; ++f) {
      const int r = find_root(parent, static_cast<int>(f));
      if (shell_of_root[r] < 0) shell_of_root[r] = shells++;
      mesh.shell_of_face[f] = shell_of_root[r];
    }
    report.shells = static_cast<std::size_t>(shells);
  }

  lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  hi = -lo;
  for (const Eigen::Vector3d& p : mesh.vertices) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  report.bbox_min = lo;
  report.bbox_max = hi;

  if (report.degenerate_dropped > 0) {
    report.warnings.push_back("dropped " + std::to_string(report.degenerate_dropped) +
                              " degenerate triangles (zero area or a repeated vertex)");
  }
  if (report.duplicate_dropped > 0) {
    report.warnings.push_back("dropped " + std::to_string(report.duplicate_dropped) +
                              " duplicate triangles");
  }
  if (report.boundary_edges > 0) {
    report.warnings.push_back("open surface: " + std::to_string(report.boundary_edges) +
                              " boundary edges");
  }
  if (report.nonmanifold_edges > 0) {
    std::string w = std::to_string(report.nonmanifold_edges) +
                    " non-manifold edges (shared by three or more triangles)";
    if (chained_fans > 0) {
      w += "; " + std::to_string(chained_fans) + " of them shared by more than " +
           std::to_string(kMaxFanPairs) + " triangles, paired in a chain";
    }
    report.warnings.push_back(w);
  }
  if (report.shells > 1) {
    report.warnings.push_back(std::to_string(report.shells) + " shells");
  }
  check_units((hi - lo).norm(), report);

  mesh.report = std::move(report);
  return mesh;
}

RawMesh import_with_assimp(const std::string& path, std::size_t max_triangles) {
  MeshLoadOptions options;
  options.max_triangles = max_triangles;
  Assimp::Importer importer;
  // SortByPType puts points and lines in meshes of their own, which are skipped below. (Letting
  // assimp remove them, AI_CONFIG_PP_SBP_REMOVE, turns a point cloud into the failure "No meshes
  // remaining" instead of "contains no triangles".) Keep the file's own axes: a COLLADA up_axis
  // is applied by build_mesh when options.up asks (declared_up), never by assimp. assimp logs
  // to its NullLogger unless the application created a logger.
  importer.SetPropertyBool(AI_CONFIG_IMPORT_COLLADA_IGNORE_UP_DIRECTION, true);
  const aiScene* scene = importer.ReadFile(
      path, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_SortByPType);
  if (scene == nullptr) {
    fail(path, std::string("cannot be read as a mesh: ") + importer.GetErrorString());
  }

  // Every mesh instance placed by a node, with the node's accumulated transformation.
  struct Instance {
    const aiMesh* mesh;
    Eigen::Matrix4d X;
    std::size_t triangles;  // its faces with 3 indices (points and lines are skipped)
  };
  std::vector<Instance> instances;
  if (scene->mRootNode != nullptr) {
    std::vector<std::pair<const aiNode*, Eigen::Matrix4d>> stack;
    stack.emplace_back(scene->mRootNode, Eigen::Matrix4d::Identity());
    while (!stack.empty()) {
      const auto [node, X_parent] = stack.back();
      stack.pop_back();
      Eigen::Matrix4d X_local;
      const aiMatrix4x4& m = node->mTransformation;
      X_local << m.a1, m.a2, m.a3, m.a4, m.b1, m.b2, m.b3, m.b4, m.c1, m.c2, m.c3, m.c4, m.d1,
          m.d2, m.d3, m.d4;
      const Eigen::Matrix4d X = X_parent * X_local;
      for (unsigned i = 0; i < node->mNumMeshes; ++i) {
        const unsigned mi = node->mMeshes[i];
        if (mi < scene->mNumMeshes && scene->mMeshes[mi] != nullptr) {
          instances.push_back({scene->mMeshes[mi], X, 0});
        }
      }
      for (unsigned c = node->mNumChildren; c-- > 0;) stack.emplace_back(node->mChildren[c], X);
    }
  }
  std::size_t num_triangles = 0;
  std::size_t num_vertices = 0;
  for (Instance& inst : instances) {
    for (unsigned f = 0; f < inst.mesh->mNumFaces; ++f) {
      if (inst.mesh->mFaces[f].mNumIndices == 3) ++inst.triangles;
    }
    num_triangles += inst.triangles;
    if (inst.triangles > 0) num_vertices += inst.mesh->mNumVertices;
  }
  if (num_triangles == 0) fail(path, "contains no triangles");
  check_triangle_limit(path, num_triangles, options.max_triangles);
  if (num_vertices > static_cast<std::size_t>(std::numeric_limits<int>::max())) {
    fail(path, "has " + std::to_string(num_vertices) + " vertices, more than the largest index " +
                     std::to_string(std::numeric_limits<int>::max()));
  }
  // Non-finite coordinates are reported as the file has them, before a transform smears them.
  {
    std::size_t index = 0;
    for (const Instance& inst : instances) {
      if (inst.triangles == 0) continue;
      for (unsigned i = 0; i < inst.mesh->mNumVertices; ++i, ++index) {
        const aiVector3D& q = inst.mesh->mVertices[i];
        const Eigen::Vector3d p(q.x, q.y, q.z);
        if (!p.allFinite()) {
          fail(path, "vertex " + std::to_string(index) + " has a non-finite coordinate " +
                         fmt(p) + "; every coordinate must be a finite number");
        }
      }
    }
  }

  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
  vertices.reserve(num_vertices);
  triangles.reserve(num_triangles);
  for (const Instance& inst : instances) {
    if (inst.triangles == 0) continue;
    const int base = static_cast<int>(vertices.size());
    const Eigen::Matrix3d R = inst.X.topLeftCorner<3, 3>();
    const Eigen::Vector3d p = inst.X.topRightCorner<3, 1>();
    for (unsigned i = 0; i < inst.mesh->mNumVertices; ++i) {
      const aiVector3D& q = inst.mesh->mVertices[i];
      vertices.push_back(R * Eigen::Vector3d(q.x, q.y, q.z) + p);
    }
    for (unsigned f = 0; f < inst.mesh->mNumFaces; ++f) {
      const aiFace& face = inst.mesh->mFaces[f];
      if (face.mNumIndices != 3) continue;
      triangles.emplace_back(base + static_cast<int>(face.mIndices[0]),
                             base + static_cast<int>(face.mIndices[1]),
                             base + static_cast<int>(face.mIndices[2]));
    }
  }
  importer.FreeScene();
  return RawMesh{std::move(vertices), std::move(triangles)};
}

Mesh load_mesh(const std::string& path, const MeshLoadOptions& options) {
  namespace fs = std::filesystem;
  check_options(path, options);
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec && ec != std::errc::no_such_file_or_directory) {
    fail(path, "cannot be accessed: " + ec.message());
  }
  if (!fs::exists(st)) {
    std::string where;
    if (fs::path(path).is_relative()) {
      const fs::path cwd = fs::current_path(ec);
      if (!ec) where = " (relative to the working directory " + cwd.string() + ")";
    }
    fail(path, "file not found" + where);
  }
  if (fs::is_directory(st)) fail(path, "is a directory, not a mesh file");
  if (!fs::is_regular_file(st)) fail(path, "is not a regular file");
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe) fail(path, std::string("cannot be opened for reading: ") + std::strerror(errno));
  }
  const auto size = fs::file_size(path, ec);
  if (!ec && size == 0) fail(path, "contains no triangles: the file is empty");

  std::string import_note;
  RawMesh raw = import_isolated(path, options.max_triangles, &import_note);
  std::vector<Eigen::Vector3d> vertices = std::move(raw.vertices);
  std::vector<Eigen::Vector3i> triangles = std::move(raw.triangles);
  MeshLoadOptions o = options;
  o.round_to_float32 = true;  // every file: the same coordinates as any other route gives
  std::string up_source = "given";
  if (options.up == UpAxis::kFile) std::tie(o.up, up_source) = declared_up_axis(path);
  Mesh mesh = build_mesh(std::move(vertices), std::move(triangles), path, o);  // scale, turn
  mesh.report.up_source = up_source;
  if (!import_note.empty()) mesh.report.warnings.push_back(import_note);
  return mesh;
}

void write_ply_face_colors(const std::string& path, const Mesh& mesh,
                           const std::vector<std::array<unsigned char, 3>>& face_rgb) {
  if (face_rgb.size() != mesh.num_faces()) {
    throw std::invalid_argument(quoted(path) + ": face_rgb has " +
                                std::to_string(face_rgb.size()) + " colours but the mesh has " +
                                std::to_string(mesh.num_faces()) +
                                " triangles; give one per triangle");
  }
  std::ofstream os(path, std::ios::binary | std::ios::trunc);
  if (!os) {
    throw std::runtime_error(quoted(path) + ": cannot be opened for writing: " +
                             std::strerror(errno));
  }
  os << "ply\nformat binary_little_endian 1.0\ncomment written by quadgrasp\n"
     << "element vertex " << mesh.vertices.size() << "\n"
     << "property float x\nproperty float y\nproperty float z\n"
     << "element face " << mesh.num_faces() << "\n"
     << "property list uchar int vertex_indices\n"
     << "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n";
  for (const Eigen::Vector3d& p : mesh.vertices) {
    for (int k = 0; k < 3; ++k) put_f32(os, static_cast<float>(p[k]));
  }
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    os.put(3);
    for (int k = 0; k < 3; ++k) put_u32(os, static_cast<std::uint32_t>(mesh.triangles[f][k]));
    os.write(reinterpret_cast<const char*>(face_rgb[f].data()), 3);
  }
  os.flush();
  if (!os) {
    throw std::runtime_error(quoted(path) + ": write failed: " + std::strerror(errno));
  }
  os.close();
  if (os.fail()) throw std::runtime_error(quoted(path) + ": write failed when closing the file");
}

}  // namespace quadgrasp
