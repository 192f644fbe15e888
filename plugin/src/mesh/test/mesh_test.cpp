// Tests for stage 1, mesh: every reader format on one generated closed mesh, every bad input with
// its message, the repairs and reports of build_mesh, the units check, and real third-party
// meshes (models/real/, see CREDITS.md there).
#include "mesh/mesh.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <random>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

namespace quadgrasp {
namespace {

namespace fs = std::filesystem;
using Eigen::Vector3d;
using Eigen::Vector3i;

// Message matchers (gmock is not available; these print the message on failure).
::testing::AssertionResult Contains(const std::string& text, const std::string& part) {
  if (text.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "\"" << text << "\" does not contain \"" << part << "\"";
}
::testing::AssertionResult StartsWith(const std::string& text, const std::string& prefix) {
  if (text.rfind(prefix, 0) == 0) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "\"" << text << "\" does not start with \"" << prefix
                                       << "\"";
}
::testing::AssertionResult Matches(const std::string& text, const std::string& regex) {
  if (std::regex_match(text, std::regex(regex))) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "\"" << text << "\" does not match /" << regex << "/";
}

// ---------------------------------------------------------------------------------------------
// Generated geometry.

struct RawMesh {
  std::vector<Vector3d> v;
  std::vector<Vector3i> t;
};

// Icosahedron subdivided `levels` times, projected on a sphere; counter-clockwise from outside.
// levels = 1: 42 vertices, 80 triangles.
RawMesh icosphere(double radius, int levels) {
  const double p = (1.0 + std::sqrt(5.0)) / 2.0;
  RawMesh m;
  m.v = {{-1, p, 0}, {1, p, 0}, {-1, -p, 0}, {1, -p, 0}, {0, -1, p}, {0, 1, p},
         {0, -1, -p}, {0, 1, -p}, {p, 0, -1}, {p, 0, 1}, {-p, 0, -1}, {-p, 0, 1}};
  m.t = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
         {11, 10, 2}, {10, 7, 6}, {7, 1, 8},   {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
         {3, 8, 9},  {4, 9, 5},  {2, 4, 11},  {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      m.v.push_back(0.5 * (m.v[a] + m.v[b]));
      return mid[key] = static_cast<int>(m.v.size()) - 1;
    };
    std::vector<Vector3i> next;
    for (const Vector3i& t : m.t) {
      const int a = midpoint(t[0], t[1]), b = midpoint(t[1], t[2]), c = midpoint(t[2], t[0]);
      next.insert(next.end(), {{t[0], a, c}, {t[1], b, a}, {t[2], c, b}, {a, b, c}});
    }
    m.t = next;
  }
  for (Vector3d& q : m.v) q = radius * q.normalized();
  return m;
}

// Axis-aligned box [lo, hi], 8 vertices, 12 triangles, counter-clockwise from outside.
// Triangles 2k and 2k+1 make face k: -x, +x, -y, +y, -z, +z.
RawMesh box(const Vector3d& lo, const Vector3d& hi) {
  RawMesh m;
  for (int i = 0; i < 8; ++i) {
    m.v.emplace_back((i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(),
                     (i & 4) ? hi.z() : lo.z());
  }
  m.t = {{0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}, {0, 1, 5}, {0, 5, 4},
         {2, 6, 7}, {2, 7, 3}, {0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}};
  return m;
}

RawMesh cube(double side) {
  return box(Vector3d::Constant(-side / 2), Vector3d::Constant(side / 2));
}

void append(RawMesh& a, const RawMesh& b) {
  const int base = static_cast<int>(a.v.size());
  a.v.insert(a.v.end(), b.v.begin(), b.v.end());
  for (const Vector3i& t : b.t) a.t.push_back(t + Vector3i::Constant(base));
}

double area_of(const RawMesh& m) {
  double a = 0;
  for (const Vector3i& t : m.t) {
    a += 0.5 * (m.v[t[1]] - m.v[t[0]]).cross(m.v[t[2]] - m.v[t[0]]).norm();
  }
  return a;
}

double signed_volume(const Mesh& m) {
  double vol = 0;
  for (const Vector3i& t : m.triangles) {
    vol += m.vertices[t[0]].dot(m.vertices[t[1]].cross(m.vertices[t[2]])) / 6.0;
  }
  return vol;
}

// A coordinate as build_mesh keeps it: rounded to float32 (through a volatile: GCC 12's loop
// vectorizer drops a plain double -> float -> double round trip).
double f32(double x) {
  volatile float g = static_cast<float>(x);
  return g;
}

// ---------------------------------------------------------------------------------------------
// Writers for every format, from code.

class TempDir {
 public:
  TempDir() {
    static std::atomic<int> counter{0};
    path_ = fs::temp_directory_path() /
            ("quadgrasp_mesh_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  fs::path path_;
};

void write_file(const std::string& path, const std::string& bytes) {
  std::ofstream os(path, std::ios::binary);
  os << bytes;
  ASSERT_TRUE(os.good()) << path;
}

void put_u32(std::string& s, std::uint32_t x) {
  for (int k = 0; k < 4; ++k) s.push_back(static_cast<char>((x >> (8 * k)) & 0xff));
}
void put_f32(std::string& s, float f) {
  std::uint32_t x;
  std::memcpy(&x, &f, 4);
  put_u32(s, x);
}

std::string stl_binary(const RawMesh& m) {
  std::string s(80, ' ');
  put_u32(s, static_cast<std::uint32_t>(m.t.size()));
  for (const Vector3i& t : m.t) {
    const Vector3d n = (m.v[t[1]] - m.v[t[0]]).cross(m.v[t[2]] - m.v[t[0]]).normalized();
    for (int k = 0; k < 3; ++k) put_f32(s, static_cast<float>(n[k]));
    for (int c = 0; c < 3; ++c) {
      for (int k = 0; k < 3; ++k) put_f32(s, static_cast<float>(m.v[t[c]][k]));
    }
    s += std::string(2, '\0');
  }
  return s;
}

std::string stl_ascii(const RawMesh& m) {
  std::ostringstream os;
  os.precision(17);
  os << "solid test\n";
  for (const Vector3i& t : m.t) {
    const Vector3d n = (m.v[t[1]] - m.v[t[0]]).cross(m.v[t[2]] - m.v[t[0]]).normalized();
    os << " facet normal " << n.x() << " " << n.y() << " " << n.z() << "\n  outer loop\n";
    for (int c = 0; c < 3; ++c) {
      const Vector3d& q = m.v[t[c]];
      os << "   vertex " << q.x() << " " << q.y() << " " << q.z() << "\n";
    }
    os << "  endloop\n endfacet\n";
  }
  os << "endsolid test\n";
  return os.str();
}

std::string obj(const RawMesh& m) {
  std::ostringstream os;
  os.precision(17);
  os << "# generated\nmtllib missing.mtl\no thing\n";
  for (const Vector3d& q : m.v) os << "v " << q.x() << " " << q.y() << " " << q.z() << "\n";
  for (const Vector3i& t : m.t) {
    os << "f " << t[0] + 1 << " " << t[1] + 1 << " " << t[2] + 1 << "\n";
  }
  return os.str();
}

std::string ply_ascii(const RawMesh& m) {
  std::ostringstream os;
  os.precision(17);
  os << "ply\nformat ascii 1.0\nelement vertex " << m.v.size()
     << "\nproperty float x\nproperty float y\nproperty float z\nelement face " << m.t.size()
     << "\nproperty list uchar int vertex_indices\nend_header\n";
  for (const Vector3d& q : m.v) os << q.x() << " " << q.y() << " " << q.z() << "\n";
  for (const Vector3i& t : m.t) os << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
  return os.str();
}

std::string off(const RawMesh& m) {
  std::ostringstream os;
  os.precision(17);
  os << "OFF\n" << m.v.size() << " " << m.t.size() << " 0\n";
  for (const Vector3d& q : m.v) os << q.x() << " " << q.y() << " " << q.z() << "\n";
  for (const Vector3i& t : m.t) os << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
  return os.str();
}

std::string base64(const std::string& in) {
  static const char* a = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  std::size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const std::uint32_t n =
        (std::uint8_t(in[i]) << 16) | (std::uint8_t(in[i + 1]) << 8) | std::uint8_t(in[i + 2]);
    for (int k = 3; k >= 0; --k) out.push_back(a[(n >> (6 * k)) & 63]);
  }
  if (i + 1 == in.size()) {
    const std::uint32_t n = std::uint8_t(in[i]) << 16;
    out += {a[(n >> 18) & 63], a[(n >> 12) & 63], '=', '='};
  } else if (i + 2 == in.size()) {
    const std::uint32_t n = (std::uint8_t(in[i]) << 16) | (std::uint8_t(in[i + 1]) << 8);
    out += {a[(n >> 18) & 63], a[(n >> 12) & 63], a[(n >> 6) & 63], '='};
  }
  return out;
}

// glTF 2.0 with an embedded base64 buffer; one node per translation, all using the one mesh.
std::string gltf(const RawMesh& m, const std::vector<Vector3d>& translations = {Vector3d::Zero()}) {
  std::string buf;
  Vector3d lo = Vector3d::Constant(1e300), hi = -lo;
  for (const Vector3d& q : m.v) {
    for (int k = 0; k < 3; ++k) put_f32(buf, static_cast<float>(q[k]));
    lo = lo.cwiseMin(q.cast<float>().cast<double>());
    hi = hi.cwiseMax(q.cast<float>().cast<double>());
  }
  const std::size_t pos_bytes = buf.size();
  for (const Vector3i& t : m.t) {
    for (int k = 0; k < 3; ++k) put_u32(buf, static_cast<std::uint32_t>(t[k]));
  }
  std::ostringstream os;
  os.precision(17);
  os << R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[)";
  for (std::size_t i = 0; i < translations.size(); ++i) os << (i ? "," : "") << i;
  os << R"(]}],"nodes":[)";
  for (std::size_t i = 0; i < translations.size(); ++i) {
    const Vector3d& d = translations[i];
    os << (i ? "," : "") << R"({"mesh":0,"translation":[)" << d.x() << "," << d.y() << ","
       << d.z() << "]}";
  }
  os << R"(],"meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1,"mode":4}]}],)"
     << R"("buffers":[{"byteLength":)" << buf.size()
     << R"(,"uri":"data:application/octet-stream;base64,)" << base64(buf) << R"("}],)"
     << R"("bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":)" << pos_bytes
     << R"(,"target":34962},{"buffer":0,"byteOffset":)" << pos_bytes
     << R"(,"byteLength":)" << buf.size() - pos_bytes << R"(,"target":34963}],)"
     << R"("accessors":[{"bufferView":0,"componentType":5126,"count":)" << m.v.size()
     << R"(,"type":"VEC3","min":[)" << lo.x() << "," << lo.y() << "," << lo.z() << R"(],"max":[)"
     << hi.x() << "," << hi.y() << "," << hi.z() << R"(]},)"
     << R"({"bufferView":1,"componentType":5125,"count":)" << 3 * m.t.size()
     << R"(,"type":"SCALAR"}]})";
  return os.str();
}

// COLLADA 1.4.1, one geometry, one node per translation.
std::string dae(const RawMesh& m, const std::vector<Vector3d>& translations = {Vector3d::Zero()},
                const std::string& up_axis = "Y_UP") {
  std::ostringstream os;
  os.precision(17);
  os << R"(<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="meter" meter="1"/><up_axis>)" << up_axis << R"(</up_axis></asset>
  <library_geometries>
    <geometry id="g" name="g"><mesh>
      <source id="g-pos"><float_array id="g-pos-array" count=")" << 3 * m.v.size() << "\">";
  for (const Vector3d& q : m.v) os << q.x() << " " << q.y() << " " << q.z() << " ";
  os << R"(</float_array>
        <technique_common><accessor source="#g-pos-array" count=")"
     << m.v.size() << R"(" stride="3">
          <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
        </accessor></technique_common></source>
      <vertices id="g-vtx"><input semantic="POSITION" source="#g-pos"/></vertices>
      <triangles count=")"
     << m.t.size() << R"("><input semantic="VERTEX" source="#g-vtx" offset="0"/><p>)";
  for (const Vector3i& t : m.t) os << t[0] << " " << t[1] << " " << t[2] << " ";
  os << R"(</p></triangles>
    </mesh></geometry>
  </library_geometries>
  <library_visual_scenes><visual_scene id="s">)";
  for (std::size_t i = 0; i < translations.size(); ++i) {
    const Vector3d& d = translations[i];
    os << "<node id=\"n" << i << "\"><translate>" << d.x() << " " << d.y() << " " << d.z()
       << "</translate><instance_geometry url=\"#g\"/></node>";
  }
  os << R"(</visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#s"/></scene>
</COLLADA>
)";
  return os.str();
}

// Runs f, expects MeshError, returns its message.
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const MeshError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no MeshError thrown";
  return "";
}

bool has_warning(const Mesh& m, const std::string& part) {
  return std::any_of(m.report.warnings.begin(), m.report.warnings.end(),
                     [&](const std::string& w) { return w.find(part) != std::string::npos; });
}

std::string warnings_of(const Mesh& m) {
  std::string s;
  for (const std::string& w : m.report.warnings) s += "[" + w + "] ";
  return s;
}

// ---------------------------------------------------------------------------------------------
// Every format reads back as the same closed mesh.

struct Format {
  std::string name;
  std::string file;
  std::function<std::string(const RawMesh&)> write;
};

void PrintTo(const Format& f, std::ostream* os) { *os << f.name; }

class FormatTest : public ::testing::TestWithParam<Format> {};

TEST_P(FormatTest, ReadsTheSameClosedMesh) {
  const RawMesh sphere = icosphere(0.05, 1);
  ASSERT_EQ(sphere.v.size(), 42u);
  ASSERT_EQ(sphere.t.size(), 80u);
  TempDir dir;
  const std::string path = dir.file(GetParam().file);
  write_file(path, GetParam().write(sphere));

  ::testing::internal::CaptureStdout();
  const Mesh m = load_mesh(path);
  const std::string out = ::testing::internal::GetCapturedStdout();
  EXPECT_EQ(out, "") << "assimp must not print to stdout";

  EXPECT_EQ(m.report.source, path);
  EXPECT_EQ(m.report.input_triangles, 80u);
  EXPECT_EQ(m.num_faces(), 80u);
  EXPECT_EQ(m.vertices.size(), 42u);
  EXPECT_EQ(m.report.input_vertices - m.report.welded_vertices - m.report.unreferenced_dropped,
            42u);
  EXPECT_NEAR(m.total_area(), area_of(sphere), 1e-6 * area_of(sphere));
  EXPECT_TRUE(m.report.closed());
  EXPECT_EQ(m.report.boundary_edges, 0u);
  EXPECT_EQ(m.report.nonmanifold_edges, 0u);
  EXPECT_EQ(m.report.shells, 1u);
  EXPECT_EQ(m.report.degenerate_dropped, 0u);
  EXPECT_EQ(m.report.duplicate_dropped, 0u);
  EXPECT_EQ(m.report.suggested_scale, 1.0);
  EXPECT_TRUE(m.report.warnings.empty()) << warnings_of(m);
  EXPECT_EQ(m.face_pairs.size(), 120u);
  // Orientation kept: outward normals, positive volume.
  EXPECT_GT(signed_volume(m), 0.0);
  for (std::size_t f = 0; f < m.num_faces(); ++f) {
    const Vector3i& t = m.triangles[f];
    const Vector3d c = (m.vertices[t[0]] + m.vertices[t[1]] + m.vertices[t[2]]) / 3.0;
    EXPECT_GT(m.face_normals[f].dot(c), 0.0) << "face " << f;
  }
  EXPECT_NEAR(m.report.bbox_max.maxCoeff(), 0.05, 1e-6);
  EXPECT_NEAR(m.report.bbox_min.minCoeff(), -0.05, 1e-6);
}

INSTANTIATE_TEST_SUITE_P(
    AllFormats, FormatTest,
    ::testing::Values(Format{"StlBinary", "sphere.stl", stl_binary},
                      Format{"StlAscii", "sphere_ascii.stl", stl_ascii},
                      Format{"Obj", "sphere.obj", obj}, Format{"Ply", "sphere.ply", ply_ascii},
                      Format{"Off", "sphere.off", off},
                      Format{"Gltf", "sphere.gltf", [](const RawMesh& m) { return gltf(m); }},
                      Format{"Dae", "sphere.dae", [](const RawMesh& m) { return dae(m); }}),
    [](const ::testing::TestParamInfo<Format>& param) { return param.param.name; });

TEST(LoadMesh, NodeTransformsAreApplied) {
  const RawMesh sphere = icosphere(0.05, 1);
  TempDir dir;
  const std::vector<Vector3d> at = {{0.2, 0, 0}, {0, 0.3, -0.1}};
  for (const std::string name : {"two.gltf", "two.dae"}) {
    const std::string path = dir.file(name);
    write_file(path, name == std::string("two.gltf") ? gltf(sphere, at) : dae(sphere, at));
    const Mesh m = load_mesh(path);
    EXPECT_EQ(m.num_faces(), 160u) << name;
    EXPECT_EQ(m.vertices.size(), 84u) << name;
    EXPECT_EQ(m.report.shells, 2u) << name;
    EXPECT_TRUE(m.report.closed()) << name;
    EXPECT_TRUE(has_warning(m, "2 shells")) << name;
    EXPECT_TRUE(m.report.bbox_min.isApprox(Vector3d(-0.05, -0.05, -0.15), 1e-5))
        << name << m.report.bbox_min;
    EXPECT_TRUE(m.report.bbox_max.isApprox(Vector3d(0.25, 0.35, 0.05), 1e-5))
        << name << m.report.bbox_max;
  }
}

TEST(LoadMesh, ColladaUpAxisIsNotAppliedByDefault) {
  // The library's default keeps the file's own coordinates: a Z_UP file is not rotated to Y up
  // (as assimp would without AI_CONFIG_IMPORT_COLLADA_IGNORE_UP_DIRECTION) nor anything else.
  const RawMesh b = box(Vector3d(0, 0, 0), Vector3d(0.1, 0.2, 0.3));
  TempDir dir;
  for (const std::string axis : {"Z_UP", "Y_UP", "X_UP"}) {
    const std::string path = dir.file("box_" + axis + ".dae");
    write_file(path, dae(b, {Vector3d::Zero()}, axis));
    const Mesh m = load_mesh(path);
    EXPECT_TRUE(m.report.bbox_max.isApprox(Vector3d(0.1, 0.2, 0.3), 1e-6)) << axis << m.report.bbox_max;
    EXPECT_TRUE(m.report.bbox_min.isZero(1e-12)) << axis << m.report.bbox_min;
    EXPECT_EQ(m.report.up_axis, 'z') << axis;
    EXPECT_EQ(m.report.up_source, "given") << axis;
  }
}

// A tall box (20 x 30 x 250 mm along the up axis `up`, 40 x 60 mm across) written as the file.
RawMesh tall_box(char up) {
  Vector3d hi(0.04, 0.06, 0.05);
  if (up == 'x') hi = Vector3d(0.25, 0.04, 0.06);
  if (up == 'y') hi = Vector3d(0.04, 0.25, 0.06);
  if (up == 'z') hi = Vector3d(0.04, 0.06, 0.25);
  return box(Vector3d::Zero(), hi);
}

Vector3d extent(const Mesh& m) { return m.report.bbox_max - m.report.bbox_min; }

TEST(LoadMesh, ColladaUpAxisIsHonouredWhenAsked) {
  // UpAxis::kFile: the file's <up_axis> is turned to z (COLLADA 1.4.1: X_UP, Y_UP, Z_UP; Y_UP
  // when the element is absent). A proper rotation: the volume stays positive.
  TempDir dir;
  struct Case { std::string axis; char up; std::string source; };
  for (const Case& c : {Case{"X_UP", 'x', "COLLADA <up_axis>X_UP"}, Case{"Y_UP", 'y', "COLLADA <up_axis>Y_UP"},
                        Case{"Z_UP", 'z', "COLLADA <up_axis>Z_UP"}, Case{"", 'y', "COLLADA without <up_axis>"}}) {
    const std::string path = dir.file("tall_" + (c.axis.empty() ? std::string("none") : c.axis) + ".dae");
    std::string text = dae(tall_box(c.up), {Vector3d::Zero()}, c.axis.empty() ? "Y_UP" : c.axis);
    if (c.axis.empty()) {
      const std::string tag = "<up_axis>Y_UP</up_axis>";
      text.erase(text.find(tag), tag.size());
    }
    write_file(path, text);
    MeshLoadOptions o;
    o.up = UpAxis::kFile;
    const Mesh m = load_mesh(path, o);
    EXPECT_NEAR(extent(m).z(), 0.25, 1e-6) << path << "\n" << extent(m);
    EXPECT_LT(extent(m).x(), 0.1) << path;
    EXPECT_LT(extent(m).y(), 0.1) << path;
    EXPECT_EQ(m.report.up_axis, c.up) << path;
    EXPECT_NE(m.report.up_source.find(c.source), std::string::npos) << m.report.up_source;
    EXPECT_GT(signed_volume(m), 0.0) << path;
    EXPECT_TRUE(m.report.closed());
  }
}

TEST(LoadMesh, GltfIsYUpByTheSpecification) {
  const RawMesh b = tall_box('y');
  TempDir dir;
  const std::string path = dir.file("tall.gltf");
  write_file(path, gltf(b));
  EXPECT_NEAR(extent(load_mesh(path)).y(), 0.25, 1e-6);  // the default keeps the axes
  MeshLoadOptions o;
  o.up = UpAxis::kFile;
  const Mesh m = load_mesh(path, o);
  EXPECT_NEAR(extent(m).z(), 0.25, 1e-6) << extent(m);
  EXPECT_EQ(m.report.up_axis, 'y');
  EXPECT_NE(m.report.up_source.find("glTF: Y-up"), std::string::npos) << m.report.up_source;
  EXPECT_GT(signed_volume(m), 0.0);
  // y up: (x, y, z) -> (x, -z, y); the box [0, 0.04] x [0, 0.25] x [0, 0.06] -> y in [-0.06, 0].
  EXPECT_TRUE(m.report.bbox_min.isApprox(Vector3d(0, -0.06, 0), 1e-6)) << m.report.bbox_min;
}

TEST(LoadMesh, UpAxisOfOtherFormatsIsZAndAGivenAxisIsTurned) {
  TempDir dir;
  const std::string path = dir.file("tall_x.obj");
  write_file(path, obj(tall_box('x')));
  MeshLoadOptions o;
  o.up = UpAxis::kFile;
  const Mesh kept = load_mesh(path, o);
  EXPECT_EQ(kept.report.up_axis, 'z');
  EXPECT_NE(kept.report.up_source.find("no up axis declared (obj)"), std::string::npos) << kept.report.up_source;
  EXPECT_NEAR(extent(kept).x(), 0.25, 1e-6);
  o.up = UpAxis::kX;
  const Mesh turned = load_mesh(path, o);
  EXPECT_NEAR(extent(turned).z(), 0.25, 1e-6) << extent(turned);
  EXPECT_EQ(turned.report.up_axis, 'x');
  EXPECT_EQ(turned.report.up_source, "given");
  EXPECT_GT(signed_volume(turned), 0.0);
}

TEST(LoadMeshErrors, ColladaUpAxisThatIsNoAxis) {
  TempDir dir;
  const std::string path = dir.file("w.dae");
  write_file(path, dae(tall_box('z'), {Vector3d::Zero()}, "W_UP"));
  MeshLoadOptions o;
  o.up = UpAxis::kFile;
  try {
    load_mesh(path, o);
    FAIL() << "no error";
  } catch (const MeshError& e) {
    EXPECT_NE(std::string(e.what()).find("COLLADA <up_axis> must be X_UP, Y_UP or Z_UP, got \"W_UP"),
              std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("w.dae"), std::string::npos) << e.what();
  }
}

TEST(UpAxis, ParseAndName) {
  EXPECT_EQ(parse_up_axis("file"), UpAxis::kFile);
  EXPECT_EQ(parse_up_axis("Y"), UpAxis::kY);
  EXPECT_EQ(parse_up_axis("Z_UP"), UpAxis::kZ);
  EXPECT_EQ(parse_up_axis("x"), UpAxis::kX);
  EXPECT_STREQ(to_string(UpAxis::kY), "y");
  EXPECT_STREQ(to_string(UpAxis::kFile), "file");
  try {
    parse_up_axis("up");
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "up axis must be file, x, y or z, got 'up'");
  }
}

TEST(BuildMesh, CoordinatesAreRoundedToFloat32SoEveryCopyIsTheSame) {
  // round_to_float32: doubles that are not float32 values come out as their nearest float32;
  // the same mesh sent as float32 (an inline mesh, a binary STL) gives bit-identical vertices
  // and triangles.
  RawMesh s = icosphere(0.0731234567891, 2);
  for (Vector3d& p : s.v) p += Vector3d(0.1234567891234, -0.0456789123456, 0.0314159265358);
  RawMesh f = s;
  for (Vector3d& p : f.v) p = Vector3d(f32(p.x()), f32(p.y()), f32(p.z()));
  ASSERT_NE(s.v[5], f.v[5]);  // the input really differs below float32 resolution
  MeshLoadOptions o;
  o.round_to_float32 = true;  // as load_mesh and the planner service's inline meshes do
  const Mesh a = build_mesh(s.v, s.t, "double", o);
  const Mesh b = build_mesh(f.v, f.t, "float32 copy", o);
  // Without the option, arrays keep their doubles (analytic shapes, closed-form checks).
  const Mesh exact = build_mesh(s.v, s.t, "double");
  EXPECT_NE(exact.vertices, a.vertices);
  ASSERT_EQ(a.vertices.size(), b.vertices.size());
  for (std::size_t i = 0; i < a.vertices.size(); ++i) {
    ASSERT_EQ(a.vertices[i], b.vertices[i]) << i;  // bit-identical
    for (int k = 0; k < 3; ++k) ASSERT_EQ(f32(a.vertices[i][k]), a.vertices[i][k]);
  }
  EXPECT_EQ(a.triangles, b.triangles);
  EXPECT_EQ(a.face_pairs, b.face_pairs);
}

TEST(BuildMesh, StandPutsTheLowestVertexAtZeroAndKeepsAStandingMesh) {
  RawMesh s = icosphere(0.05, 1);
  for (Vector3d& p : s.v) p += Vector3d(0.01, 0.02, 0.0123456789);
  MeshLoadOptions o;
  o.stand = true;
  o.round_to_float32 = true;
  const Mesh a = build_mesh(s.v, s.t, "sphere", o);
  EXPECT_EQ(a.report.bbox_min.z(), 0.0);
  EXPECT_NEAR(a.report.bbox_max.z(), 0.1, 1e-6);
  EXPECT_NEAR(a.report.stand_shift, 0.05 - 0.0123456789, 1e-7);
  // Its own vertices again (as an inline copy of the standing mesh would be): unchanged.
  const Mesh b = build_mesh(a.vertices, a.triangles, "standing copy", o);
  EXPECT_EQ(b.report.stand_shift, 0.0);
  EXPECT_EQ(a.vertices, b.vertices);
  EXPECT_EQ(a.triangles, b.triangles);
}

TEST(LoadMesh, ColladaUnitAndNodeMatrixAreApplied) {
  // A tetrahedron in centimetres (<unit meter="0.01">), placed by a row-major node matrix
  // translating 5 cm along x.
  TempDir dir;
  const std::string path = dir.file("cm.dae");
  write_file(path, R"(<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="centimeter" meter="0.01"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries><geometry id="g"><mesh>
    <source id="p"><float_array id="pa" count="12">0 0 0 10 0 0 0 20 0 0 0 30</float_array>
      <technique_common><accessor source="#pa" count="4" stride="3"><param name="X" type="float"/>
        <param name="Y" type="float"/><param name="Z" type="float"/></accessor></technique_common>
    </source>
    <vertices id="v"><input semantic="POSITION" source="#p"/></vertices>
    <triangles count="4"><input semantic="VERTEX" source="#v" offset="0"/>
      <p>0 2 1 0 1 3 0 3 2 1 2 3</p></triangles>
  </mesh></geometry></library_geometries>
  <library_visual_scenes><visual_scene id="s"><node id="n">
    <matrix>1 0 0 5  0 1 0 0  0 0 1 0  0 0 0 1</matrix><instance_geometry url="#g"/>
  </node></visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#s"/></scene>
</COLLADA>
)");
  const Mesh m = load_mesh(path);
  EXPECT_TRUE(m.report.bbox_min.isApprox(Vector3d(0.05, 0, 0), 1e-6)) << m.report.bbox_min;
  EXPECT_TRUE(m.report.bbox_max.isApprox(Vector3d(0.15, 0.2, 0.3), 1e-6)) << m.report.bbox_max;
  EXPECT_TRUE(m.report.closed());
  EXPECT_GT(signed_volume(m), 0.0);
}

TEST(BuildMesh, ScaleOptionIsApplied) {
  const RawMesh c = cube(10.0);
  MeshLoadOptions o;
  o.scale = 0.01;
  const Mesh m = build_mesh(c.v, c.t, "cm cube", o);
  EXPECT_NEAR(m.total_area(), 0.06, 1e-15);
  EXPECT_TRUE(m.report.bbox_max.isApprox(Vector3d::Constant(0.05)));
  EXPECT_EQ(m.report.suggested_scale, 1.0);
  for (double bad : {0.0, -1.0, std::numeric_limits<double>::quiet_NaN()}) {
    o.scale = bad;
    EXPECT_TRUE(Matches(error_of([&] { build_mesh(c.v, c.t, "cm cube", o); }),
                        "\"cm cube\": scale -?[0-9a-z]+ is not allowed; it must be a positive "
                        "finite number .*"));
  }
}

TEST(LoadMesh, ScaleOptionIsApplied) {
  const RawMesh sphere = icosphere(0.05, 1);
  TempDir dir;
  const std::string path = dir.file("sphere.obj");
  write_file(path, obj(sphere));
  MeshLoadOptions o;
  o.scale = 2.0;
  const Mesh m = load_mesh(path, o);
  // assimp reads single precision: agree to ~1e-7 relative with the double-precision source.
  EXPECT_NEAR(m.total_area(), 4.0 * area_of(sphere), 1e-6 * area_of(sphere));
  EXPECT_NEAR(m.report.bbox_max.maxCoeff(), 0.1, 1e-7);
  EXPECT_NEAR(m.bbox_diagonal(), 2.0 * load_mesh(path).bbox_diagonal(), 1e-15);
}

// ---------------------------------------------------------------------------------------------
// Bad files: each message starts with the quoted path and says what is wrong.

TEST(LoadMeshErrors, MissingFile) {
  TempDir dir;
  const std::string path = dir.file("nothing_here.stl");
  const std::string msg = error_of([&] { load_mesh(path); });
  EXPECT_TRUE(StartsWith(msg, "\"" + path + "\": "));
  EXPECT_TRUE(Contains(msg, "file not found"));
}

TEST(LoadMeshErrors, RelativeMissingFileNamesTheWorkingDirectory) {
  const std::string msg = error_of([] { load_mesh("no/such/mesh.obj"); });
  EXPECT_TRUE(Matches(msg, "\"no/such/mesh.obj\": file not found \\(relative to the working "
                                "directory .*\\)"));
}

TEST(LoadMeshErrors, Directory) {
  TempDir dir;
  const std::string path = dir.file("a_dir.obj");
  fs::create_directories(path);
  const std::string msg = error_of([&] { load_mesh(path); });
  EXPECT_TRUE(StartsWith(msg, "\"" + path + "\": "));
  EXPECT_TRUE(Contains(msg, "is a directory, not a mesh file"));
}

TEST(LoadMeshErrors, TextFileThatIsNotAMesh) {
  TempDir dir;
  const std::string path = dir.file("notes.txt");
  write_file(path, "Shopping list:\n- milk\n- a mesh, maybe\n");
  const std::string msg = error_of([&] { load_mesh(path); });
  EXPECT_TRUE(StartsWith(msg, "\"" + path + "\": cannot be read as a mesh: "));
  EXPECT_GT(msg.size(), ("\"" + path + "\": cannot be read as a mesh: ").size() + 5)
      << "assimp's reason is included";
}

TEST(LoadMeshErrors, GarbageWithAMeshExtension) {
  TempDir dir;
  const std::string path = dir.file("broken.ply");
  write_file(path, "this is not a ply file at all\n");
  const std::string msg = error_of([&] { load_mesh(path); });
  EXPECT_TRUE(StartsWith(msg, "\"" + path + "\": cannot be read as a mesh: "));
}

TEST(LoadMeshErrors, EmptyFile) {
  TempDir dir;
  const std::string path = dir.file("empty.stl");
  write_file(path, "");
  const std::string msg = error_of([&] { load_mesh(path); });
  EXPECT_TRUE(StartsWith(msg, "\"" + path + "\": "));
  EXPECT_TRUE(Contains(msg, "contains no triangles"));
}

TEST(LoadMeshErrors, ObjWithoutFaces) {
  TempDir dir;
  const std::string path = dir.file("points.obj");
  write_file(path, "v 0 0 0\nv 1 0 0\nv 0 1 0\n");
  EXPECT_EQ(error_of([&] { load_mesh(path); }), "\"" + path + "\": contains no triangles");
}

TEST(LoadMeshErrors, PointOnlyPly) {
  TempDir dir;
  const std::string path = dir.file("cloud.ply");
  write_file(path,
             "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
             "property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n");
  const std::string msg = error_of([&] { load_mesh(path); });
  EXPECT_EQ(msg, "\"" + path + "\": contains no triangles");
}

// The header checks before the import (check_mesh_header): counts that are not whole, beyond the
// limit or beyond what the file's size can hold are refused with what the header says; a
// header that fits passes, and so do files it does not recognise.
TEST(MeshHeader, PlyStlOffCounts) {
  TempDir dir;
  const auto refused = [&](const std::string& name, const std::string& bytes, std::size_t limit) {
    const std::string path = dir.file(name);
    write_file(path, bytes);
    try {
      check_mesh_header(path, limit);
    } catch (const MeshTooLargeError& e) {
      return "too large: " + std::string(e.what()).substr(path.size() + 4);
    } catch (const MeshError& e) {
      return std::string(e.what()).substr(path.size() + 4);
    }
    return std::string("passed");
  };
  const std::string off = "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  EXPECT_EQ(refused("a.off", off, 10), "passed");
  EXPECT_EQ(refused("b.off", "COFF # a comment\n300 1 0\n0 0 0\n", 10),
            "cannot be read as a mesh: its OFF header announces 300 vertices and 1 faces, more than its 31 bytes "
            "can hold (the file is truncated or corrupt)");
  EXPECT_EQ(refused("c.off", off, 0), "too large: has 1 faces in its OFF header, more than the limit of 0 triangles");
  EXPECT_EQ(refused("d.off", "OFF\n3 -1 0\n", 10),
            "cannot be read as a mesh: its OFF header gives the face count \"-1\", not a whole number");
  EXPECT_EQ(refused("e.off", "OFF\n1e400 1 0\n", 10),
            "cannot be read as a mesh: its OFF header gives the vertex count \"1e400\", not a whole number");
  EXPECT_EQ(refused("f.off", "OFF\n", 10), "cannot be read as a mesh: its OFF header has no vertex and face counts");
  EXPECT_EQ(refused("g.off", "OFF BINARY\n\x01\x02", 10), "passed");  // assimp's to refuse
  EXPECT_EQ(refused("h.txt", "OFFICE 1e9 1e9\n", 10), "passed");         // not an OFF header
  EXPECT_EQ(refused("a.ply", "ply\nformat ascii 1.0\nelement vertex 3\nelement face 1e9\nend_header\n", 2000000000),
            "cannot be read as a mesh: its PLY header announces 1e9 face elements, more than its 66 bytes can hold "
            "(the file is truncated or corrupt)");
  EXPECT_EQ(refused("b.ply", "ply\nformat ascii 1.0\nelement face 0.5\nend_header\n", 10),
            "cannot be read as a mesh: its PLY header gives element face the count \"0.5\", not a whole number");
  std::string stl(84, '\0');
  stl[80] = 7;  // 7 triangles announced, none there
  EXPECT_EQ(refused("a.stl", stl, 100),
            "cannot be read as a mesh: its binary STL header announces 7 triangles, more than its 84 bytes hold (the file is truncated)");
  EXPECT_EQ(refused("b.stl", stl, 5),
            "too large: has 7 triangles, more than the limit of 5; raise max_triangles or simplify the mesh");
}

TEST(LoadMeshErrors, LinesOnlyObj) {
  TempDir dir;
  const std::string path = dir.file("lines.obj");
  write_file(path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2\nl 2 3\n");
  EXPECT_EQ(error_of([&] { load_mesh(path); }), "\"" + path + "\": contains no triangles");
}

TEST(LoadMeshErrors, NanAndInfCoordinates) {
  TempDir dir;
  for (const std::string bad : {"nan", "inf", "-inf"}) {
    const std::string path = dir.file("bad_" + bad + ".obj");
    write_file(path, "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 " + bad + "\nf 1 2 3\nf 1 2 4\n");
    const std::string msg = error_of([&] { load_mesh(path); });
    EXPECT_TRUE(StartsWith(msg, "\"" + path + "\": ")) << bad;
    EXPECT_TRUE(Matches(msg, ".*vertex [0-9]+ has a non-finite coordinate \\(0, 0, " + bad +
                                  "\\).*"))
        << bad;
  }
}

TEST(LoadMeshErrors, TooManyTriangles) {
  const RawMesh sphere = icosphere(0.05, 1);
  TempDir dir;
  const std::string path = dir.file("sphere.stl");
  write_file(path, stl_binary(sphere));
  MeshLoadOptions o;
  o.max_triangles = 79;
  const std::string msg = error_of([&] { load_mesh(path, o); });
  EXPECT_EQ(msg, "\"" + path +
                     "\": has 80 triangles, more than the limit of 79; raise max_triangles or "
                     "simplify the mesh");
  o.max_triangles = 80;
  EXPECT_EQ(load_mesh(path, o).num_faces(), 80u);
}

// ---------------------------------------------------------------------------------------------
// build_mesh: validation.

TEST(BuildMeshErrors, NonFiniteCoordinates) {
  RawMesh c = cube(0.1);
  constexpr double kInf = std::numeric_limits<double>::infinity();
  for (double bad : {std::numeric_limits<double>::quiet_NaN(), kInf, -kInf}) {
    std::vector<Vector3d> v = c.v;
    v[3].y() = bad;
    const std::string msg = error_of([&] { build_mesh(v, c.t, "inline mesh"); });
    EXPECT_TRUE(Matches(msg, "\"inline mesh\": vertex 3 has a non-finite coordinate "
                                  "\\(0.05, -?(nan|inf), -0.05\\); every coordinate must be a "
                                  "finite number"));
  }
}

TEST(BuildMeshErrors, IndexOutOfRange) {
  RawMesh c = cube(0.1);
  c.t[5] = Vector3i(0, 8, 1);
  EXPECT_EQ(error_of([&] { build_mesh(c.v, c.t, "inline mesh"); }),
            "\"inline mesh\": triangle 5 has vertex index 8 out of range; valid indices are 0..7");
  c.t[5] = Vector3i(0, 1, -1);
  EXPECT_TRUE(Contains(error_of([&] { build_mesh(c.v, c.t, "inline mesh"); }),
                       "triangle 5 has vertex index -1 out of range"));
  EXPECT_TRUE(Matches(error_of([&] { build_mesh({}, {Vector3i(0, 1, 2)}, "msg 7"); }),
              "\"msg 7\": triangle 0 has vertex index 0 out of range; the mesh has "
                           "no vertices"));
}

TEST(BuildMeshErrors, NoTriangles) {
  EXPECT_EQ(error_of([] { build_mesh(cube(0.1).v, {}, "inline mesh"); }),
            "\"inline mesh\": contains no triangles");
}

TEST(BuildMeshErrors, OnlyDegenerateTriangles) {
  const std::vector<Vector3d> v = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {0, 1, 0}};
  const std::string msg =
      error_of([&] { build_mesh(v, {{0, 1, 2}, {0, 0, 3}}, "inline mesh"); });
  EXPECT_TRUE(StartsWith(msg, "\"inline mesh\": no non-degenerate triangles"));
  EXPECT_TRUE(Contains(msg, "all 2 triangles"));
  // Every vertex at one point.
  EXPECT_TRUE(
      Contains(error_of([] { build_mesh({{1, 1, 1}, {1, 1, 1}, {1, 1, 1}}, {{0, 1, 2}}, "x"); }),
               "no non-degenerate triangles"));
}

TEST(BuildMeshErrors, TooManyTriangles) {
  const RawMesh c = cube(0.1);
  MeshLoadOptions o;
  o.max_triangles = 5;
  EXPECT_EQ(error_of([&] { build_mesh(c.v, c.t, "inline mesh", o); }),
            "\"inline mesh\": has 12 triangles, more than the limit of 5; raise max_triangles or "
            "simplify the mesh");
}

// ---------------------------------------------------------------------------------------------
// build_mesh: repairs and reports.

TEST(BuildMesh, ClosedCube) {
  const RawMesh c = cube(0.1);
  const Mesh m = build_mesh(c.v, c.t, "inline mesh");
  EXPECT_EQ(m.num_faces(), 12u);
  EXPECT_EQ(m.vertices.size(), 8u);
  EXPECT_TRUE(m.report.closed());
  EXPECT_EQ(m.report.shells, 1u);
  EXPECT_EQ(m.face_pairs.size(), 18u);
  EXPECT_NEAR(m.total_area(), 0.06, 1e-15);
  EXPECT_NEAR(signed_volume(m), 1e-3, 1e-15);
  EXPECT_TRUE(m.report.warnings.empty()) << warnings_of(m);
  EXPECT_TRUE(m.report.bbox_min.isApprox(Vector3d::Constant(-0.05)));
  EXPECT_TRUE(m.report.bbox_max.isApprox(Vector3d::Constant(0.05)));
  EXPECT_NEAR(m.bbox_diagonal(), 0.1 * std::sqrt(3.0), 1e-15);
  for (double a : m.face_areas) EXPECT_NEAR(a, 0.005, 1e-15);
  for (const Vector3d& n : m.vertex_normals) {
    EXPECT_NEAR(n.norm(), 1.0, 1e-12);
  }
}

TEST(BuildMesh, TriangleSoupWeldsToTheIndexedMesh) {
  const RawMesh sphere = icosphere(0.05, 2);  // 320 triangles, 162 vertices
  RawMesh soup;
  for (const Vector3i& t : sphere.t) {
    const int base = static_cast<int>(soup.v.size());
    for (int k = 0; k < 3; ++k) soup.v.push_back(sphere.v[t[k]]);
    soup.t.emplace_back(base, base + 1, base + 2);
  }
  const Mesh m = build_mesh(soup.v, soup.t, "soup");
  const Mesh ref = build_mesh(sphere.v, sphere.t, "indexed");
  EXPECT_EQ(m.report.input_vertices, 960u);
  EXPECT_EQ(m.report.welded_vertices, 960u - 162u);
  EXPECT_EQ(m.vertices.size(), 162u);
  EXPECT_EQ(ref.vertices.size(), 162u);
  EXPECT_EQ(m.face_pairs, ref.face_pairs);
  EXPECT_TRUE(m.report.closed());
  EXPECT_EQ(m.report.shells, 1u);
  EXPECT_NEAR(m.total_area(), ref.total_area(), 1e-15);
}

TEST(BuildMesh, WeldToleranceMergesWithinAndNotBeyond) {
  // Two triangles over a shared edge; the second one has its own copies of the edge's vertices,
  // moved by a fraction of the tolerance. The diagonal of the bounding box is sqrt(5).
  MeshLoadOptions o;
  o.weld_tolerance = 1e-3;
  const double tol = 1e-3 * std::sqrt(5.0);
  const auto make = [&](double offset) {
    const std::vector<Vector3d> v = {{0, 0, 0},
                                     {1, 0, 0},
                                     {0, 1, 0},
                                     Vector3d(1, 0, 0) + Vector3d(0, 0, offset),
                                     Vector3d(0, 1, 0) + Vector3d(offset, 0, 0),
                                     {1, 2, 0}};
    return build_mesh(v, {{0, 1, 2}, {3, 5, 4}}, "two triangles", o);
  };
  const Mesh near_ = make(0.5 * tol);
  EXPECT_EQ(near_.vertices.size(), 4u);
  EXPECT_EQ(near_.report.welded_vertices, 2u);
  EXPECT_EQ(near_.face_pairs, (std::vector<std::pair<int, int>>{{0, 1}}));
  EXPECT_EQ(near_.report.shells, 1u);
  EXPECT_EQ(near_.report.boundary_edges, 4u);
  // The first vertex of a group represents it.
  EXPECT_EQ(near_.vertices[1], Vector3d(1, 0, 0));
  EXPECT_EQ(near_.vertices[2], Vector3d(0, 1, 0));

  const Mesh far_ = make(2.0 * tol);
  EXPECT_EQ(far_.vertices.size(), 6u);
  EXPECT_EQ(far_.report.welded_vertices, 0u);
  EXPECT_TRUE(far_.face_pairs.empty());
  EXPECT_EQ(far_.report.shells, 2u);
  EXPECT_EQ(far_.report.boundary_edges, 6u);
}

TEST(BuildMesh, WeldingIsDeterministicAcrossCells) {
  // Clusters of points straddling cell borders at random offsets: every point within tolerance
  // of an earlier representative must join the lowest-indexed one; compare with brute force.
  MeshLoadOptions o;
  o.weld_tolerance = 1e-2;
  std::vector<Vector3d> v;
  std::vector<Vector3i> t;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  auto rnd = [&] { return uniform(rng); };
  v.push_back({0, 0, 0});
  v.push_back({1, 1, 1});  // diagonal sqrt(3), tolerance 0.0173
  for (int i = 0; i < 600; ++i) v.push_back(Vector3d(rnd(), rnd(), rnd()));
  for (int i = 0; i < 300; ++i) {
    const Vector3d p = v[2 + i];
    v.push_back(p + 0.012 * Vector3d(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5));
  }
  v.push_back({0.5, 0.5, 0.5});  // 903 vertices, 301 triangles, all used
  for (int i = 0; i + 2 < static_cast<int>(v.size()); i += 3) t.emplace_back(i, i + 1, i + 2);
  const Mesh m = build_mesh(v, t, "cloud", o);
  Vector3d lo = v[0], hi = v[0];
  for (const Vector3d& q : v) {
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  const double eps = 1e-2 * (hi - lo).norm();
  std::vector<int> reps;
  std::size_t welded = 0;
  for (std::size_t i = 0; i < v.size(); ++i) {
    bool found = false;
    for (int r : reps) {
      if ((v[r] - v[i]).norm() <= eps) {
        found = true;
        break;
      }
    }
    if (found) {
      ++welded;
    } else {
      reps.push_back(static_cast<int>(i));
    }
  }
  EXPECT_EQ(m.report.welded_vertices, welded);
  EXPECT_GT(welded, 100u);
}

TEST(BuildMesh, DegenerateTrianglesAreDroppedAndCounted) {
  RawMesh c = cube(0.1);
  c.v.push_back(0.5 * (c.v[0] + c.v[1]));  // 8: on edge 0-1
  c.v.push_back(c.v[0]);                   // 9: a copy of vertex 0
  c.t.emplace_back(0, 1, 8);               // zero area
  c.t.emplace_back(2, 2, 3);               // repeated vertex
  c.t.emplace_back(9, 0, 4);               // repeated after welding
  const Mesh m = build_mesh(c.v, c.t, "inline mesh");
  EXPECT_EQ(m.report.input_triangles, 15u);
  EXPECT_EQ(m.report.degenerate_dropped, 3u);
  EXPECT_EQ(m.num_faces(), 12u);
  EXPECT_EQ(m.vertices.size(), 8u);
  EXPECT_EQ(m.report.welded_vertices, 1u);
  EXPECT_EQ(m.report.unreferenced_dropped, 1u);
  EXPECT_TRUE(m.report.closed());
  EXPECT_TRUE(has_warning(m, "dropped 3 degenerate triangles")) << warnings_of(m);
}

TEST(BuildMesh, TinyButRealTrianglesAreKept) {
  // A sliver far above degenerate_area * diagonal^2 stays.
  const std::vector<Vector3d> v = {{0, 0, 0}, {1, 0, 0}, {0.5, 1e-5, 0}};
  const Mesh m = build_mesh(v, {{0, 1, 2}}, "sliver");
  EXPECT_EQ(m.num_faces(), 1u);
  EXPECT_EQ(m.report.degenerate_dropped, 0u);
}

TEST(BuildMesh, DuplicateTrianglesAreDropped) {
  RawMesh c = cube(0.1);
  c.t.push_back(c.t[3]);                                      // same
  c.t.emplace_back(c.t[7][0], c.t[7][2], c.t[7][1]);          // same vertex set, flipped
  const Mesh m = build_mesh(c.v, c.t, "inline mesh");
  EXPECT_EQ(m.report.duplicate_dropped, 2u);
  EXPECT_EQ(m.num_faces(), 12u);
  EXPECT_TRUE(m.report.closed());
  EXPECT_NEAR(signed_volume(m), 1e-3, 1e-15) << "the first copy (and its orientation) is kept";
  EXPECT_TRUE(has_warning(m, "dropped 2 duplicate triangles")) << warnings_of(m);
}

TEST(BuildMesh, NonManifoldEdgeIsReportedAndUsable) {
  RawMesh c = cube(0.1);
  // A fin on cube edge 0-4 (x = y = -0.05), sticking out diagonally.
  c.v.emplace_back(-0.15, -0.15, 0.0);
  c.t.emplace_back(0, 4, 8);
  const Mesh m = build_mesh(c.v, c.t, "inline mesh");
  EXPECT_EQ(m.report.nonmanifold_edges, 1u);
  EXPECT_EQ(m.report.boundary_edges, 2u);
  EXPECT_FALSE(m.report.closed());
  EXPECT_EQ(m.report.shells, 1u);
  EXPECT_EQ(m.face_pairs.size(), 20u);  // 18 cube edges; the shared one pairs 3 faces: 3 pairs
  EXPECT_TRUE(has_warning(m, "1 non-manifold edges")) << warnings_of(m);
  EXPECT_TRUE(has_warning(m, "open surface: 2 boundary edges")) << warnings_of(m);
  // The fin's edge 0 (0 -> 4) is non-manifold: no unique neighbour there.
  EXPECT_EQ(m.face_adjacent[12][0], -1);
  for (std::size_t f = 0; f < m.num_faces(); ++f) {
    EXPECT_TRUE(m.face_normals[f].allFinite());
    EXPECT_NEAR(m.face_normals[f].norm(), 1.0, 1e-12);
  }
  for (const Vector3d& n : m.vertex_normals) EXPECT_NEAR(n.norm(), 1.0, 1e-12);
}

TEST(BuildMesh, ManyFacesOnOneEdgeArePairedInAChain) {
  // 40 triangles around the z axis, all sharing the edge (0,0,0)-(0,0,1).
  std::vector<Vector3d> v = {{0, 0, 0}, {0, 0, 1}};
  std::vector<Vector3i> t;
  for (int i = 0; i < 40; ++i) {
    const double a = 2 * 3.141592653589793 * i / 40;
    v.emplace_back(std::cos(a), std::sin(a), 0.5);
    t.emplace_back(0, 1, i + 2);
  }
  const Mesh m = build_mesh(v, t, "fan");
  EXPECT_EQ(m.report.nonmanifold_edges, 1u);
  EXPECT_EQ(m.face_pairs.size(), 39u);
  EXPECT_EQ(m.report.shells, 1u);
  EXPECT_TRUE(has_warning(m, "paired in a chain")) << warnings_of(m);
}

TEST(BuildMesh, OpenBoxReportsItsBoundary) {
  RawMesh c = cube(0.1);
  c.t.erase(c.t.begin() + 10, c.t.begin() + 12);  // the +z face
  const Mesh m = build_mesh(c.v, c.t, "inline mesh");
  EXPECT_EQ(m.report.boundary_edges, 4u);  // the missing square's rim; its diagonal is gone
  EXPECT_EQ(m.report.nonmanifold_edges, 0u);
  EXPECT_FALSE(m.report.closed());
  EXPECT_EQ(m.report.shells, 1u);
  EXPECT_EQ(m.face_pairs.size(), 13u);  // 18 edges - 1 diagonal - 4 rim
  EXPECT_TRUE(has_warning(m, "open surface: 4 boundary edges")) << warnings_of(m);
  int open_sides = 0;
  for (const auto& adj : m.face_adjacent) {
    open_sides += static_cast<int>(std::count(adj.begin(), adj.end(), -1));
  }
  EXPECT_EQ(open_sides, 4);

  // A finer grid: a 3x3-subdivided square as an open sheet has 12 rim edges.
  std::vector<Vector3d> v;
  std::vector<Vector3i> t;
  for (int j = 0; j <= 3; ++j) {
    for (int i = 0; i <= 3; ++i) v.emplace_back(0.1 * i, 0.1 * j, 0);
  }
  for (int j = 0; j < 3; ++j) {
    for (int i = 0; i < 3; ++i) {
      const int a = 4 * j + i;
      t.emplace_back(a, a + 1, a + 5);
      t.emplace_back(a, a + 5, a + 4);
    }
  }
  const Mesh sheet = build_mesh(v, t, "sheet");
  EXPECT_EQ(sheet.report.boundary_edges, 12u);
  EXPECT_TRUE(has_warning(sheet, "open surface: 12 boundary edges"));
}

TEST(BuildMesh, TwoDisjointCubesAreTwoShells) {
  RawMesh a = cube(0.1);
  append(a, box(Vector3d(0.2, 0, 0), Vector3d(0.3, 0.1, 0.1)));
  const Mesh m = build_mesh(a.v, a.t, "inline mesh");
  EXPECT_EQ(m.report.shells, 2u);
  EXPECT_TRUE(m.report.closed());
  EXPECT_TRUE(has_warning(m, "2 shells")) << warnings_of(m);
  for (int f = 0; f < 24; ++f) EXPECT_EQ(m.shell_of_face[f], f < 12 ? 0 : 1);
}

TEST(BuildMesh, AreaWeightedNormalAtABoxCorner) {
  // Corner tetrahedron O, a*ex, b*ey, c*ez: at O the faces x=0, y=0, z=0 have areas bc/2,
  // ac/2, ab/2, so the area-weighted normal is -(bc, ac, ab) normalised = -(6, 3, 2)/7.
  const double a = 0.01, b = 0.02, c = 0.03;
  const std::vector<Vector3d> v = {{0, 0, 0}, {a, 0, 0}, {0, b, 0}, {0, 0, c}};
  const Mesh m = build_mesh(v, {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}}, "corner");
  ASSERT_TRUE(m.report.closed());
  EXPECT_TRUE(m.vertex_normals[0].isApprox(-Vector3d(6, 3, 2) / 7.0, 1e-12)) << m.vertex_normals[0];
  EXPECT_TRUE(m.face_normals[0].isApprox(Vector3d(0, 0, -1), 1e-12));
  EXPECT_NEAR(m.face_areas[0], a * b / 2, 1e-18);
  // Unit cube corner (-,-,-): its three faces each touch it with triangles of equal area;
  // faces -x, -y and -z touch vertex 0 with 2, 2 and 2 triangles in this triangulation.
  const RawMesh k = cube(1.0);
  const Mesh mc = build_mesh(k.v, k.t, "cube");
  EXPECT_TRUE(mc.vertex_normals[0].isApprox(-Vector3d(1, 1, 1).normalized(), 1e-12))
      << mc.vertex_normals[0];
}

TEST(BuildMesh, FaceAdjacencyAndPairsAgree) {
  const RawMesh sphere = icosphere(0.05, 2);
  const Mesh m = build_mesh(sphere.v, sphere.t, "sphere");
  EXPECT_EQ(m.face_pairs.size(), 3 * m.num_faces() / 2);  // one pair per manifold edge
  EXPECT_TRUE(std::is_sorted(m.face_pairs.begin(), m.face_pairs.end()));
  EXPECT_EQ(std::adjacent_find(m.face_pairs.begin(), m.face_pairs.end()), m.face_pairs.end());
  std::set<std::pair<int, int>> from_adjacent;
  for (std::size_t f = 0; f < m.num_faces(); ++f) {
    for (int i = 0; i < 3; ++i) {
      const int g = m.face_adjacent[f][i];
      ASSERT_GE(g, 0);
      // Symmetric, and across the same edge.
      const auto& back = m.face_adjacent[g];
      const int j =
          static_cast<int>(std::find(back.begin(), back.end(), static_cast<int>(f)) - back.begin());
      ASSERT_LT(j, 3);
      const std::set<int> e1 = {m.triangles[f][i], m.triangles[f][(i + 1) % 3]};
      const std::set<int> e2 = {m.triangles[g][j], m.triangles[g][(j + 1) % 3]};
      EXPECT_EQ(e1, e2);
      from_adjacent.insert(std::minmax(static_cast<int>(f), g));
    }
  }
  const std::vector<std::pair<int, int>> pairs(from_adjacent.begin(), from_adjacent.end());
  EXPECT_EQ(pairs, m.face_pairs);
  for (const auto& [f, g] : m.face_pairs) EXPECT_LT(f, g);
}

// ---------------------------------------------------------------------------------------------
// The units check.

TEST(UnitsCheck, MillimetresGivenAsMetres) {
  const RawMesh c = cube(100.0);  // a 10 cm cube written in mm; diagonal 173
  const Mesh m = build_mesh(c.v, c.t, "mm cube");
  EXPECT_EQ(m.report.suggested_scale, 0.001);
  EXPECT_TRUE(has_warning(m, "size suggests millimetres given as metres: bounding box diagonal "
                             "173.2 m; suggested scale 0.001"))
      << warnings_of(m);
  MeshLoadOptions o;
  o.scale = 0.001;
  TempDir dir;
  const std::string path = dir.file("mm.stl");
  write_file(path, stl_binary(c));
  const Mesh scaled = load_mesh(path, o);
  EXPECT_EQ(scaled.report.suggested_scale, 1.0);
  EXPECT_TRUE(scaled.report.warnings.empty()) << warnings_of(scaled);
  EXPECT_NEAR(scaled.report.bbox_max.x(), 0.05, 1e-7);
}

TEST(UnitsCheck, CentimetresGivenAsMetres) {
  const RawMesh c = cube(10.0);  // diagonal 17.3
  const Mesh m = build_mesh(c.v, c.t, "cm cube");
  EXPECT_EQ(m.report.suggested_scale, 0.01);
  EXPECT_TRUE(has_warning(m, "size suggests centimetres given as metres: bounding box diagonal "
                             "17.32 m; suggested scale 0.01"))
      << warnings_of(m);
  // Just over the 3 m threshold (a 2 cm thing in cm is 3.46) is centimetres; 150 is still cm.
  EXPECT_EQ(build_mesh(cube(2.0).v, cube(2.0).t, "x").report.suggested_scale, 0.01);
  EXPECT_EQ(build_mesh(cube(80.0).v, cube(80.0).t, "x").report.suggested_scale, 0.01);
  EXPECT_EQ(build_mesh(cube(90.0).v, cube(90.0).t, "x").report.suggested_scale, 0.001);
}

TEST(UnitsCheck, EverydaySizesAreLeftAlone) {
  for (double side : {0.003, 0.02, 0.1, 0.8, 1.7}) {
    const RawMesh c = cube(side);
    const Mesh m = build_mesh(c.v, c.t, "x");
    EXPECT_EQ(m.report.suggested_scale, 1.0) << side;
    EXPECT_TRUE(m.report.warnings.empty()) << side << warnings_of(m);
  }
}

TEST(UnitsCheck, HugeAndTinySizes) {
  const Mesh huge = build_mesh(cube(5000.0).v, cube(5000.0).t, "huge");
  EXPECT_EQ(huge.report.suggested_scale, 0.001);
  EXPECT_TRUE(has_warning(huge, "larger than an everyday object")) << warnings_of(huge);

  // A 10 cm cube in metres, scaled by 0.001 by mistake: diagonal 0.17 mm.
  const Mesh tiny = build_mesh(cube(1e-4).v, cube(1e-4).t, "tiny");
  EXPECT_EQ(tiny.report.suggested_scale, 1000.0);
  EXPECT_TRUE(has_warning(tiny, "size suggests a mesh already in metres scaled down as millimetres "
                               "or centimetres: bounding box diagonal 0.0001732 m, smaller than an "
                               "everyday object; suggested scale 1000"))
      << warnings_of(tiny);
  // A 40 cm thing scaled by 0.01 by mistake: diagonal 4.2 mm; x1000 would be 4 m.
  const Mesh small = build_mesh(cube(0.0024).v, cube(0.0024).t, "small");
  EXPECT_EQ(small.report.suggested_scale, 100.0);
  EXPECT_TRUE(has_warning(small, "suggested scale 100")) << warnings_of(small);
}

// ---------------------------------------------------------------------------------------------
// PLY writer.

TEST(WritePly, FaceColoursRoundTrip) {
  const RawMesh c = cube(0.1);
  const Mesh m = build_mesh(c.v, c.t, "cube");
  std::vector<std::array<unsigned char, 3>> rgb;
  for (std::size_t f = 0; f < m.num_faces(); ++f) {
    rgb.push_back({static_cast<unsigned char>(20 * f), 7, 255});
  }
  TempDir dir;
  const std::string path = dir.file("colours.ply");
  write_ply_face_colors(path, m, rgb);

  std::ifstream is(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(is)), std::istreambuf_iterator<char>());
  const std::size_t end = bytes.find("end_header\n");
  ASSERT_NE(end, std::string::npos);
  const std::string header = bytes.substr(0, end);
  EXPECT_TRUE(Contains(header, "format binary_little_endian 1.0"));
  EXPECT_TRUE(Contains(header, "element vertex 8\n"));
  EXPECT_TRUE(Contains(header, "element face 12\n"));
  EXPECT_TRUE(Contains(header, "property uchar red\nproperty uchar green\nproperty uchar blue"));
  const std::size_t body = end + std::strlen("end_header\n");
  ASSERT_EQ(bytes.size(), body + 8 * 12 + 12 * (1 + 12 + 3));
  // Last face: count 3, indices, then its colour.
  const std::size_t last = body + 8 * 12 + 11 * 16;
  EXPECT_EQ(static_cast<unsigned char>(bytes[last]), 3);
  std::int32_t idx[3];
  std::memcpy(idx, bytes.data() + last + 1, 12);
  EXPECT_EQ(Vector3i(idx[0], idx[1], idx[2]), m.triangles[11]);
  EXPECT_EQ(static_cast<unsigned char>(bytes[last + 13]), 220);
  EXPECT_EQ(static_cast<unsigned char>(bytes[last + 14]), 7);
  EXPECT_EQ(static_cast<unsigned char>(bytes[last + 15]), 255);

  const Mesh back = load_mesh(path);
  EXPECT_EQ(back.num_faces(), 12u);
  EXPECT_EQ(back.vertices.size(), 8u);
  EXPECT_TRUE(back.report.closed());
  EXPECT_NEAR(back.total_area(), 0.06, 1e-7);
}

TEST(WritePly, WrongColourCountAndUnwritablePath) {
  const RawMesh c = cube(0.1);
  const Mesh m = build_mesh(c.v, c.t, "cube");
  TempDir dir;
  try {
    write_ply_face_colors(dir.file("x.ply"), m, {{1, 2, 3}});
    ADD_FAILURE() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_TRUE(Contains(e.what(), "face_rgb has 1 colours but the mesh has 12 triangles"));
  }
  const std::string bad = dir.file("no_such_dir/x.ply");
  try {
    write_ply_face_colors(bad, m, std::vector<std::array<unsigned char, 3>>(12));
    ADD_FAILURE() << "no throw";
  } catch (const std::runtime_error& e) {
    EXPECT_TRUE(StartsWith(e.what(), "\"" + bad + "\": cannot be opened for writing"));
  }
}

// ---------------------------------------------------------------------------------------------
// Scale: a large soup welds and builds quickly (O(n log n)).

TEST(BuildMesh, LargeTriangleSoup) {
  // 200k-triangle grid as a soup of 600k vertices.
  const int n = 316;
  std::vector<Vector3d> v;
  std::vector<Vector3i> t;
  v.reserve(6 * n * n);
  auto p = [&](int i, int j) {
    return Vector3d(0.3 * i / n, 0.3 * j / n, 0.01 * std::sin(0.1 * (i + j)));
  };
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const int b = static_cast<int>(v.size());
      for (const Vector3d& q :
           {p(i, j), p(i + 1, j), p(i + 1, j + 1), p(i, j), p(i + 1, j + 1), p(i, j + 1)}) {
        v.push_back(q);
      }
      t.emplace_back(b, b + 1, b + 2);
      t.emplace_back(b + 3, b + 4, b + 5);
    }
  }
  const Mesh m = build_mesh(std::move(v), std::move(t), "grid");
  EXPECT_EQ(m.num_faces(), 2u * n * n);
  EXPECT_EQ(m.vertices.size(), static_cast<std::size_t>((n + 1) * (n + 1)));
  EXPECT_EQ(m.report.boundary_edges, 4u * n);
  EXPECT_EQ(m.report.shells, 1u);
}

// ---------------------------------------------------------------------------------------------
// Real third-party meshes (Sweet Home 3D furniture, in centimetres, Y up). See
// models/real/CREDITS.md. The facts asserted here were counted once from the files.

struct RealMesh {
  std::string file;
  std::size_t triangles;
  std::size_t degenerate;
  std::size_t shells;
  std::size_t boundary_edges;
  std::size_t nonmanifold_edges;
  Vector3d size_cm;  // catalogue width (x), height (y), depth (z)
};

void PrintTo(const RealMesh& r, std::ostream* os) { *os << r.file; }

class RealMeshTest : public ::testing::TestWithParam<RealMesh> {};

TEST_P(RealMeshTest, LoadsWithItsFacts) {
  const RealMesh& r = GetParam();
  const std::string path = std::string(QG_SOURCE_DIR) + "/models/real/" + r.file;
  ::testing::internal::CaptureStdout();
  const Mesh m = load_mesh(path);
  EXPECT_EQ(::testing::internal::GetCapturedStdout(), "");

  EXPECT_EQ(m.num_faces(), r.triangles);
  EXPECT_EQ(m.report.degenerate_dropped, r.degenerate);
  EXPECT_EQ(m.report.duplicate_dropped, 0u);
  EXPECT_EQ(m.report.shells, r.shells);
  EXPECT_EQ(m.report.boundary_edges, r.boundary_edges);
  EXPECT_EQ(m.report.nonmanifold_edges, r.nonmanifold_edges);
  EXPECT_EQ(m.report.closed(), r.boundary_edges == 0 && r.nonmanifold_edges == 0);
  EXPECT_EQ(m.report.suggested_scale, 0.01) << warnings_of(m);
  EXPECT_TRUE(has_warning(m, "centimetres given as metres")) << warnings_of(m);
  EXPECT_EQ(has_warning(m, std::to_string(r.shells) + " shells"), r.shells > 1);
  EXPECT_EQ(has_warning(m, "open surface"), r.boundary_edges > 0);

  MeshLoadOptions o;
  o.scale = 0.01;
  const Mesh s = load_mesh(path, o);
  EXPECT_EQ(s.report.suggested_scale, 1.0) << warnings_of(s);
  EXPECT_FALSE(has_warning(s, "size suggests"));
  const Vector3d size_m = s.report.bbox_max - s.report.bbox_min;
  const Vector3d expected_m = 0.01 * r.size_cm;
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(size_m[k], expected_m[k], 0.15 * expected_m[k]) << "axis " << k;
  }
  EXPECT_NEAR(s.total_area(), 1e-4 * m.total_area(), 1e-9 * m.total_area());
}

INSTANTIATE_TEST_SUITE_P(
    SweetHome3d, RealMeshTest,
    ::testing::Values(
        // file, triangles kept, degenerate dropped, shells, boundary edges, non-manifold edges,
        // catalogue width (x) x height (y) x depth (z) in cm. Counted once independently of
        // this code (exact-position welding of the OBJ's fan-triangulated faces):
        // - both bottles: body, cap and label groups share their seam vertices: one closed shell;
        // - candle: flame, wick, candle, holder: 4 closed shells; 18 zero-area triangles;
        // - plastic cup: inside and outside walls, each open at the rim (128 edges each), not
        //   joined; 512 zero-area triangles at the centres of the bottoms;
        // - cocktail glass: one closed shell;
        // - wooden toy: 10 parts, 8 of them open (324 rim edges in all).
        RealMesh{"medicoscopia_bottle.obj", 1792, 0, 1, 0, 0, Vector3d(4.3, 8.7, 4.3)},
        RealMesh{"medicoscopia_bottle2.obj", 1408, 0, 1, 0, 0, Vector3d(5.7, 13.9, 5.7)},
        RealMesh{"candle.obj", 2916, 18, 4, 0, 0, Vector3d(10.6, 43.6, 10.4)},
        RealMesh{"plasticCup.obj", 10748, 512, 2, 256, 0, Vector3d(7.9, 10.0, 7.9)},
        RealMesh{"cocktailGlass.obj", 7808, 0, 1, 0, 0, Vector3d(8.3, 13.1, 8.3)},
        RealMesh{"woodToy.obj", 3482, 0, 10, 324, 0, Vector3d(7.7, 11.7, 6.0)}),
    [](const ::testing::TestParamInfo<RealMesh>& param) {
      std::string n = param.param.file.substr(0, param.param.file.find('.'));
      n.erase(std::remove_if(n.begin(), n.end(),
                             [](char ch) { return !std::isalnum(static_cast<unsigned char>(ch)); }),
              n.end());
      return n;
    });

}  // namespace
}  // namespace quadgrasp
