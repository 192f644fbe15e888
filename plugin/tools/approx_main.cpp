// quadgrasp_approx: the quadric-surface approximation of meshes (stages 1-3 of DESIGN.md).
// Approximates every bundled object (or the mesh files named), prints a table per error level,
// writes a per-face coloured PLY of each clustering and, with --json, all the numbers.
// Exit status: 0 all meshes done, 1 some mesh failed (its error is printed, the others still
// run), 2 bad command line.
#include "clustering/approximate.hpp"
#include "clustering/cluster.hpp"
#include "json.hpp"
#include "mesh/mesh.hpp"
#include "object_input.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#ifndef QG_MODELS_DIR
#define QG_MODELS_DIR "models"
#endif

namespace fs = std::filesystem;
using namespace quadgrasp;
using tools::Json;

namespace {

const char* kUsage =
    "usage: quadgrasp_approx [MESH ...] [options]\n"
    "  Approximate meshes with bounded quadric surfaces (Taubin fit + greedy face clustering)\n"
    "  and print, per error level, the clusters by type. Without MESH: every bundled object\n"
    "  (models/objects/*.ply) and the third-party meshes (models/real/*.obj, with the scale\n"
    "  and up axis of models/real/manifest.json; a file it does not list: scale auto).\n"
    "  MESH is a file or a bundled name (duck, real/bottle_a, ...); a file a manifest lists\n"
    "  takes the manifest's scale and up axis unless --scale / --up are given.\n"
    "options:\n"
    "  --level MM        error level (mean distance threshold) in millimetres; repeatable\n"
    "                    (default: 10, the paper's level, and 2 and 1)\n"
    "  --scale S|auto    scale applied to the mesh coordinates (default 1 for named meshes;\n"
    "                    auto = the scale the units check suggests, e.g. 0.01 for centimetres;\n"
    "                    the scale chosen is printed)\n"
    "  --up file|x|y|z   the mesh's up axis, turned to z (default file: glTF is Y-up, a COLLADA\n"
    "                    file's <up_axis>, other formats z; or the manifest's)\n"
    "  --out DIR         write <object>_<level>mm.ply (faces coloured by cluster) into DIR\n"
    "  --json PATH       write every number as JSON to PATH ('-' for stdout)\n"
    "  --max-triangles N refuse meshes with more triangles (default 2000000)\n"
    "  --tie-band B      merge costs within a factor 1+B count as ties, smaller merge first\n"
    "                    (default 0.2; 0 = strict cheapest-first order)\n"
    "  --models-dir DIR  where the bundled models are (default: the source tree's models/)\n"
    "  -q, --quiet       no table\n"
    "colours in the PLY: ellipsoids red/orange, elliptic cylinders blue, one-sheet hyperboloids\n"
    "green, other quadrics grey.\n";

struct Input {
  std::string path;
  std::string scale;  // number, "auto", or "" (the manifest's, else 1)
};

[[noreturn]] void usage_error(const std::string& msg) {
  std::cerr << "quadgrasp_approx: " << msg << "\n(run with --help for usage)\n";
  std::exit(2);
}

double parse_number(const std::string& flag, const std::string& v) {
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !std::isfinite(d))
    usage_error(flag + " wants a number, got '" + v + "'");
  return d;
}

Json vec3(const Eigen::Vector3d& v) { return Json(Json::Array{v.x(), v.y(), v.z()}); }

std::string level_tag(double level_m) {
  std::ostringstream s;
  s << level_m * 1000;
  return s.str();
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<Input> inputs;
  std::vector<double> levels;
  std::string out_dir, json_path, models_dir;
  std::string scale_opt, up_opt;
  std::size_t max_tris = MeshLoadOptions{}.max_triangles;
  bool quiet = false;
  ClusterOptions cluster_options;
  if (const char* e = std::getenv("QG_MODELS_DIR")) models_dir = e;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const std::string& flag) -> std::string {
      if (i + 1 >= argc) usage_error(flag + " needs a value");
      return argv[++i];
    };
    if (a == "-h" || a == "--help") {
      std::cout << kUsage;
      return 0;
    } else if (a == "--level") {
      const double mm = parse_number(a, value(a));
      if (!(mm > 0)) usage_error("--level must be positive (millimetres), got " + std::to_string(mm));
      levels.push_back(mm / 1000.0);
    } else if (a == "--scale") {
      scale_opt = value(a);
      if (scale_opt != "auto" && !(parse_number(a, scale_opt) > 0))
        usage_error("--scale must be positive or 'auto', got '" + scale_opt + "'");
    } else if (a == "--up") {
      up_opt = value(a);
      if (up_opt != "x" && up_opt != "y" && up_opt != "z" && up_opt != "file")
        usage_error("--up must be x, y or z, got '" + up_opt + "' (or file: the axis the file declares)");
    } else if (a == "--out") {
      out_dir = value(a);
    } else if (a == "--json") {
      json_path = value(a);
    } else if (a == "--models-dir") {
      models_dir = value(a);
    } else if (a == "--max-triangles") {
      const double n = parse_number(a, value(a));
      if (!(n >= 1)) usage_error("--max-triangles must be at least 1");
      max_tris = static_cast<std::size_t>(n);
    } else if (a == "--tie-band") {
      const double b = parse_number(a, value(a));
      if (!(b >= 0) || b > 10) usage_error("--tie-band must be between 0 and 10, got " + std::to_string(b));
      cluster_options.tie_band = b;
    } else if (a == "-q" || a == "--quiet") {
      quiet = true;
    } else if (!a.empty() && a[0] == '-') {
      usage_error("unknown option '" + a + "'");
    } else {
      inputs.push_back({a, ""});
    }
  }
  if (levels.empty()) levels = {0.010, 0.002, 0.001};
  std::sort(levels.begin(), levels.end(), std::greater<>());
  for (auto& in : inputs) in.scale = scale_opt;
  if (inputs.empty()) {
    if (models_dir.empty()) models_dir = QG_MODELS_DIR;
    std::vector<std::string> own, real;
    for (const auto& [dir, list] : {std::pair{"objects", &own}, std::pair{"real", &real}}) {
      std::error_code ec;
      for (const auto& e : fs::directory_iterator(fs::path(models_dir) / dir, ec)) {
        const std::string ext = e.path().extension().string();
        if (ext == ".ply" || ext == ".obj") list->push_back(e.path().string());
      }
    }
    if (own.empty())
      usage_error("no bundled models found in '" + models_dir +
                  "/objects' (set --models-dir or QG_MODELS_DIR)");
    std::sort(own.begin(), own.end());
    std::sort(real.begin(), real.end());
    for (const auto& p : own) inputs.push_back({p, scale_opt});
    // The suite's files are in arbitrary units: the manifest's scale, else the units check's.
    for (const auto& p : real) {
      std::optional<BundledObject> b;
      try {
        b = bundled_by_path(p);
      } catch (const ManifestError& e) {
        usage_error(e.what());
      }
      inputs.push_back({p, !scale_opt.empty() ? scale_opt : b ? "" : "auto"});
    }
  }
  if (!out_dir.empty()) {
    std::error_code ec;
    fs::create_directories(out_dir, ec);
    if (ec) usage_error("cannot create --out folder '" + out_dir + "': " + ec.message());
  }

  Json results = Json::array();
  int failures = 0;
  if (!quiet) {
    std::printf("%-22s %7s %6s %5s %5s %5s %5s %5s %10s %8s\n", "object", "tris", "level", "clus",
                "ell", "cyl", "hyp", "other", "worst_mm", "time_s");
  }
  for (const Input& in : inputs) {
    const std::string name = fs::path(in.path).stem().string();
    Json rec = Json::object();
    rec.set("object", name).set("file", in.path);
    try {
      tools::ObjectOptions oo;
      oo.max_triangles = max_tris;
      oo.stand = false;  // the approximation keeps the coordinates where they are (turned only)
      oo.mass_kg = 0.0;
      if (in.scale == "auto") oo.scale_auto = true;
      else if (!in.scale.empty()) oo.scale = std::stod(in.scale);
      if (!up_opt.empty()) oo.up = parse_up_axis(up_opt);
      tools::ObjectInput obj = tools::resolve_object(in.path, models_dir.empty() ? QG_MODELS_DIR : models_dir, oo);
      const Mesh mesh = tools::load_object(obj);
      if (!quiet)
        for (const std::string& note : obj.notes) std::printf("%s: %s\n", name.c_str(), note.c_str());
      Json notes = Json::array();
      for (const std::string& note : obj.notes) notes.push(note);
      rec.set("scale", obj.load.scale).set("up", std::string(1, mesh.report.up_axis)).set("notes", notes);
      rec.set("triangles", static_cast<long>(mesh.num_faces()));
      Json warn = Json::array();
      for (const auto& w : mesh.report.warnings) warn.push(w);
      rec.set("warnings", warn)
          .set("closed", mesh.report.closed())
          .set("shells", static_cast<long>(mesh.report.shells));
      const auto t0 = std::chrono::steady_clock::now();
      const MergeTree tree = build_merge_tree(mesh, cluster_options);
      const double tree_s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      rec.set("cluster_s", tree_s);
      Json lv = Json::array();
      for (double level : levels) {
        const auto t1 = std::chrono::steady_clock::now();
        const Approximation ap = approximate(mesh, tree, level);
        const double cut_s =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
        const auto& tc = ap.type_counts;
        const int ell = tc[int(QuadricType::kEllipsoid)], cyl = tc[int(QuadricType::kEllipticCylinder)],
                  hyp = tc[int(QuadricType::kOneSheetHyperboloid)];
        const int other = static_cast<int>(ap.clusters.size()) - ell - cyl - hyp;
        if (!quiet)
          std::printf("%-22s %7zu %6g %5zu %5d %5d %5d %5d %10.3f %8.3f\n", name.c_str(),
                      mesh.num_faces(), level * 1000, ap.clusters.size(), ell, cyl, hyp, other,
                      ap.worst_mean_distance() * 1000, tree_s + cut_s);
        Json l = Json::object();
        l.set("level_m", level).set("clusters", static_cast<long>(ap.clusters.size()));
        Json counts = Json::object();
        counts.set("ellipsoid", ell).set("elliptic_cylinder", cyl).set("one_sheet_hyperboloid", hyp).set("other", other);
        l.set("counts", counts).set("worst_mean_distance_m", ap.worst_mean_distance()).set("time_s", tree_s + cut_s);
        Json cl = Json::array();
        for (const auto& c : ap.clusters) {
          Json j = Json::object();
          j.set("type", to_string(c.form.type))
              .set("faces", static_cast<long>(c.faces.size()))
              .set("area_m2", c.area)
              .set("taubin_rms_m", c.fit.rms_distance)
              .set("mean_distance_m", c.mean_distance)
              .set("max_distance_m", c.max_distance)
              .set("center_m", vec3(c.form.center))
              .set("q_per_m2", vec3(c.form.q))
              .set("radii_m", vec3(c.form.radii))
              .set("axes", Json(Json::Array{vec3(c.form.axes.col(0)), vec3(c.form.axes.col(1)),
                                            vec3(c.form.axes.col(2))}));
          const auto coef = c.fit.quadric.coefficients();
          Json a = Json::array();
          for (double x : coef) a.push(x);
          j.set("coefficients", a);
          cl.push(j);
        }
        l.set("clusters_detail", cl);
        if (!out_dir.empty()) {
          const std::string ply = (fs::path(out_dir) / (name + "_" + level_tag(level) + "mm.ply")).string();
          write_ply_face_colors(ply, mesh, cluster_face_colors(ap));
          l.set("ply", ply);
        }
        lv.push(l);
      }
      rec.set("levels", lv).set("ok", true);
    } catch (const std::exception& e) {
      ++failures;
      std::fprintf(stderr, "quadgrasp_approx: %s\n", e.what());
      if (!quiet) std::printf("%-22s  error: %s\n", name.c_str(), e.what());
      rec.set("ok", false).set("error", e.what());
    }
    results.push(rec);
  }
  if (!json_path.empty()) {
    const std::string text = Json(Json::Object{{"levels_m", [&] {
                                                  Json a = Json::array();
                                                  for (double l : levels) a.push(l);
                                                  return a;
                                                }()},
                                               {"objects", results}})
                                 .dump();
    if (json_path == "-") {
      std::cout << text;
    } else {
      std::ofstream f(json_path);
      if (!(f << text)) {
        std::cerr << "quadgrasp_approx: cannot write " << json_path << "\n";
        return 1;
      }
    }
  }
  return failures ? 1 : 0;
}
