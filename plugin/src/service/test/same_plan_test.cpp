// The same mesh gives the same plan however it arrives (issue 14; mesh/mesh.hpp's float32
// rounding and canonical vertex order): each of the nine bundled objects is planned
//   - from its file, loaded by uri through mesh_from_message as the planner service does;
//   - inline: the file's own vertex and face arrays (read here straight from the PLY, in the
//     file's vertex order, as the orchestrator sends them in a mesh_data), as they are (double)
//     and rounded to float32 (as a float32 exporter would give them);
//   - from an OBJ re-export written here (the float32 coordinates, 9 significant digits in
//     plain decimals);
//   - from a binary STL re-export written here (float32, a triangle soup);
// and the plans must be identical: the same vertices bit for bit, the same candidates in the
// same order with the same ids, statuses, ranks and numbers, the same valid count.
#include "planner/planner.hpp"
#include "service/bundled.hpp"
#include "service/service.hpp"

#include <quadgrasp/status.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace quadgrasp {
namespace {
namespace fs = std::filesystem;
using Eigen::Vector3d;
using Eigen::Vector3i;

const std::string kModels = std::string(QG_SOURCE_DIR) + "/models";

struct TempDir {
  fs::path path;
  TempDir() {
    char tmpl[] = "/tmp/qg_same_plan_XXXXXX";
    path = mkdtemp(tmpl);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

struct Arrays {
  std::vector<Vector3d> v;
  std::vector<Vector3i> t;
};

// The bundled PLYs' own layout: binary little-endian, double x y z, uchar/int face lists.
Arrays read_bundled_ply(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in) << path;
  std::string line;
  std::size_t nv = 0, nf = 0;
  int coord_bytes = 0;
  while (std::getline(in, line) && line != "end_header") {
    std::istringstream s(line);
    std::string a, b, c;
    s >> a >> b >> c;
    if (a == "element" && b == "vertex") nv = std::stoul(c);
    if (a == "element" && b == "face") nf = std::stoul(c);
    if (a == "property" && (c == "x" || c == "y" || c == "z")) coord_bytes = b == "double" ? 8 : b == "float" ? 4 : -1;
    if (a == "format") {
      EXPECT_EQ(b, "binary_little_endian") << path;
    }
    if (a == "property" && b == "list") {
      EXPECT_EQ(line, "property list uchar int vertex_indices") << path;
    }
  }
  EXPECT_TRUE(coord_bytes == 8 || coord_bytes == 4) << path;
  Arrays m;
  for (std::size_t i = 0; i < nv; ++i) {
    Vector3d p;
    for (int k = 0; k < 3; ++k) {
      if (coord_bytes == 8) {
        double d;
        in.read(reinterpret_cast<char*>(&d), 8);
        p[k] = d;
      } else {
        float f;
        in.read(reinterpret_cast<char*>(&f), 4);
        p[k] = f;
      }
    }
    m.v.push_back(p);
  }
  for (std::size_t i = 0; i < nf; ++i) {
    unsigned char n = 0;
    in.read(reinterpret_cast<char*>(&n), 1);
    EXPECT_EQ(n, 3) << path;
    int32_t idx[3];
    in.read(reinterpret_cast<char*>(idx), 12);
    m.t.emplace_back(idx[0], idx[1], idx[2]);
  }
  EXPECT_TRUE(in) << path << ": truncated";
  return m;
}

// Through a volatile: GCC 12's loop vectorizer drops a plain double -> float -> double.
double f32(double x) {
  volatile float f = static_cast<float>(x);
  return f;
}

// An OBJ of the float32 coordinates with 9 significant digits in plain decimals (enough to give
// every float32 back). Not of the double coordinates, nor in exponent notation: assimp parses
// OBJ numbers straight into float32 and is not correctly rounded for those (measured: with
// "%.9g", 3 % of small coordinates such as 1.81074483e-06 come back a float32 step off), and one
// such step changes the clustering (docs/method.md, "The same mesh, however it arrives").
void put_decimal(FILE* f, double x) {
  const int digits = x == 0 ? 9 : std::max(0, 8 - static_cast<int>(std::floor(std::log10(std::abs(x)))));
  std::fprintf(f, " %.*f", digits, x);
}

void write_obj(const fs::path& p, const Arrays& m) {
  FILE* f = std::fopen(p.c_str(), "w");
  ASSERT_NE(f, nullptr);
  for (const Vector3d& v : m.v) {
    std::fputc('v', f);
    for (int k = 0; k < 3; ++k) put_decimal(f, f32(v[k]));
    std::fputc('\n', f);
  }
  for (const Vector3i& t : m.t) std::fprintf(f, "f %d %d %d\n", t[0] + 1, t[1] + 1, t[2] + 1);
  ASSERT_EQ(std::fclose(f), 0);
}

void write_stl(const fs::path& p, const Arrays& m) {
  std::ofstream f(p, std::ios::binary);
  const std::string header(80, ' ');
  f.write(header.data(), 80);
  const auto n = static_cast<uint32_t>(m.t.size());
  f.write(reinterpret_cast<const char*>(&n), 4);
  for (const Vector3i& t : m.t) {
    const Vector3d nrm = (m.v[t[1]] - m.v[t[0]]).cross(m.v[t[2]] - m.v[t[0]]).normalized();
    float rec[12];
    for (int k = 0; k < 3; ++k) rec[k] = static_cast<float>(nrm[k]);
    for (int c = 0; c < 3; ++c)
      for (int k = 0; k < 3; ++k) rec[3 + 3 * c + k] = static_cast<float>(m.v[t[c]][k]);
    f.write(reinterpret_cast<const char*>(rec), sizeof rec);
    const uint16_t attr = 0;
    f.write(reinterpret_cast<const char*>(&attr), 2);
  }
  ASSERT_TRUE(f.good()) << p;
}

quadgrasp::mesh_data inline_copy(const Arrays& m, bool float32) {
  quadgrasp::mesh_data d{};
  d.num_vertices = static_cast<int32_t>(m.v.size());
  for (const Vector3d& v : m.v)
    for (int k = 0; k < 3; ++k) d.xyz.push_back(float32 ? f32(v[k]) : v[k]);
  d.num_coords = static_cast<int32_t>(d.xyz.size());
  d.num_triangles = static_cast<int32_t>(m.t.size());
  for (const Vector3i& t : m.t)
    for (int k = 0; k < 3; ++k) d.indices.push_back(t[k]);
  d.num_indices = static_cast<int32_t>(d.indices.size());
  return d;
}

Mesh by_uri(const std::string& uri, const std::vector<std::string>& roots) {
  MeshSource s;
  s.uri = uri;
  s.units = quadgrasp::object_load::UNITS_M;
  return mesh_from_message(s, roots, 300'000).mesh;
}

void expect_same_plan(const PlanResult& a, const PlanResult& b, const std::string& what) {
  EXPECT_EQ(a.mesh_hash, b.mesh_hash) << what;
  EXPECT_EQ(a.generated, b.generated) << what;
  EXPECT_EQ(a.valid, b.valid) << what;
  ASSERT_EQ(a.candidates.size(), b.candidates.size()) << what;
  for (std::size_t i = 0; i < a.candidates.size(); ++i) {
    const PlanCandidate& x = a.candidates[i];
    const PlanCandidate& y = b.candidates[i];
    ASSERT_EQ(x.id, y.id) << what << " candidate " << i;
    EXPECT_EQ(x.status, y.status) << what << " #" << x.id;
    EXPECT_EQ(x.rank, y.rank) << what << " #" << x.id;
    EXPECT_EQ(x.surface, y.surface) << what << " #" << x.id;
    EXPECT_EQ(x.reason, y.reason) << what << " #" << x.id;
    // Numbers equal, not close: the same vertices give the same arithmetic.
    EXPECT_EQ(x.stability_index, y.stability_index) << what << " #" << x.id;
    EXPECT_EQ(x.X_OG.matrix(), y.X_OG.matrix()) << what << " #" << x.id;
    EXPECT_EQ(x.opening, y.opening) << what << " #" << x.id;
  }
}

TEST(SamePlan, FileInlineObjAndStlGiveTheSamePlanForEveryBundledObject) {
  const std::vector<BundledObject> objects = bundled_objects(kModels, "objects");
  ASSERT_EQ(objects.size(), 9u);
  TempDir dir;
  const std::vector<std::string> roots = {kModels, dir.path.string()};
  Planner planner;
  PlannerSettings settings;
  settings.threads = 2;
  int total_valid = 0;
  for (const BundledObject& o : objects) {
    SCOPED_TRACE(o.name);
    const Arrays raw = read_bundled_ply(o.path);
    write_obj(dir.path / (o.name + ".obj"), raw);
    write_stl(dir.path / (o.name + ".stl"), raw);

    const Mesh file = by_uri("objects/" + fs::path(o.path).filename().string(), roots);
    const quadgrasp::mesh_data copy = inline_copy(raw, false), copy32 = inline_copy(raw, true);
    MeshSource inl;
    inl.mesh = &copy;
    inl.units = quadgrasp::object_load::UNITS_M;
    const Mesh inline_mesh = mesh_from_message(inl, roots, 300'000).mesh;
    inl.mesh = &copy32;
    const Mesh inline32 = mesh_from_message(inl, roots, 300'000).mesh;
    const Mesh obj = by_uri(o.name + ".obj", roots);
    const Mesh stl = by_uri(o.name + ".stl", roots);

    // The meshes themselves first: bit-identical vertices and the same triangles.
    for (const auto& [what, m] : {std::pair<const char*, const Mesh*>{"inline", &inline_mesh},
                                  {"inline float32", &inline32}, {"obj", &obj}, {"stl", &stl}}) {
      EXPECT_EQ(m->vertices, file.vertices) << what;
      EXPECT_EQ(m->triangles, file.triangles) << what;
    }
    PlanRequest req;
    req.settings = settings;
    req.settings.object_mass_kg = o.mass_kg;
    req.mesh = &file;
    const PlanResult base = planner.plan(req);
    EXPECT_GT(base.valid, 0);
    total_valid += base.valid;
    for (const auto& [what, m] : {std::pair<const char*, const Mesh*>{"inline", &inline_mesh},
                                  {"inline float32", &inline32}, {"obj", &obj}, {"stl", &stl}}) {
      req.mesh = m;
      req.no_cache = true;
      expect_same_plan(base, planner.plan(req), std::string(o.name) + " from " + what);
    }
  }
  EXPECT_GT(total_valid, 0);
}

TEST(SamePlan, AStandingZUpInlineCopyOfALoadedMeshIsTheSameMesh) {
  // The mesh quadgrasp_plan plans (loaded, stood on z = 0), sent on inline as float32: the same.
  MeshLoadOptions o;
  o.stand = true;
  o.up = UpAxis::kFile;
  const Mesh a = load_mesh(kModels + "/objects/tokkuri.ply", o);
  Arrays arr{a.vertices, a.triangles};
  const quadgrasp::mesh_data copy = inline_copy(arr, true);
  MeshSource inl;
  inl.mesh = &copy;
  const Mesh b = mesh_from_message(inl, {kModels}, 300'000).mesh;
  EXPECT_EQ(a.vertices, b.vertices);
  EXPECT_EQ(a.triangles, b.triangles);
  EXPECT_EQ(mesh_hash(a), mesh_hash(b));
}

TEST(SamePlan, TheUpAxisGivesTheSameObjectFrameByUriAndInline) {
  // A Y-up centimetre file of the suite, by uri and as inline arrays (its own coordinates as
  // read, in centimetres), both with UNITS_CM and UP_Y: turned to z up, stood on z = 0, the same
  // vertices. The simulator's executor loads through mesh_from_message too: the same O.
  const std::string file = kModels + "/real/medicoscopia_bottle.obj";
  MeshSource s;
  s.uri = "real/medicoscopia_bottle.obj";
  s.units = quadgrasp::object_load::UNITS_CM;
  s.up_axis = quadgrasp::object_load::UP_Y;
  const MessageMesh a = mesh_from_message(s, {kModels}, 300'000);
  EXPECT_EQ(a.mesh.report.up_axis, 'y');
  EXPECT_EQ(a.mesh.report.bbox_min.z(), 0.0);
  EXPECT_NEAR(a.mesh.report.bbox_max.z(), 0.0867, 0.001);  // the manifest's height
  EXPECT_NE(a.turned.find("y up (given) turned to z, stood on z = 0"), std::string::npos) << a.turned;
  ASSERT_TRUE(a.bundled.has_value());
  EXPECT_EQ(a.bundled->name, "real/medicoscopia_bottle");
  const Mesh raw = load_mesh(file);  // centimetres, y up, as the file has them
  const quadgrasp::mesh_data copy = inline_copy(Arrays{raw.vertices, raw.triangles}, false);
  MeshSource inl = s;
  inl.uri.clear();
  inl.mesh = &copy;
  const MessageMesh b = mesh_from_message(inl, {kModels}, 300'000);
  EXPECT_EQ(b.mesh.vertices, a.mesh.vertices);
  EXPECT_EQ(b.mesh.triangles, a.mesh.triangles);
  EXPECT_FALSE(b.bundled.has_value());
  // UP_FILE: an OBJ declares no up axis, so nothing is turned and nothing stood.
  s.up_axis = quadgrasp::object_load::UP_FILE;
  const MessageMesh c = mesh_from_message(s, {kModels}, 300'000);
  EXPECT_EQ(c.mesh.report.up_axis, 'z');
  EXPECT_TRUE(c.turned.empty());
  EXPECT_NEAR(c.mesh.report.bbox_max.y() - c.mesh.report.bbox_min.y(), 0.0867, 0.001);
  // A bad up_axis is refused with what would be right.
  s.up_axis = 7;
  try {
    mesh_from_message(s, {kModels}, 300'000);
    FAIL() << "no error";
  } catch (const RequestError& e) {
    EXPECT_EQ(e.status, quadgrasp::status::ERROR_BAD_REQUEST);
    EXPECT_EQ(e.message, "up_axis must be one of UP_FILE, UP_X, UP_Y, UP_Z (0..3), got 7");
  }
}

}  // namespace
}  // namespace quadgrasp
