// quadgrasp_render: plan grasps for meshes (as quadgrasp_plan does, default settings) and draw
// them (stage 11 of DESIGN.md): per mesh, <name>_clusters.png (faces coloured by cluster),
// <name>_<surface>.png for the best valid grasp of each surface type, and <name>_sheet.png
// (clusters | best convex | best constriction, one row of the paper's Fig. 10).
// Exit status: 0 all meshes drawn, 1 some mesh failed in planning or drawing (the others still
// run), 2 bad command line or bad input (missing file, not a mesh), one line on stderr.
#include "object_input.hpp"
#include "clustering/cluster.hpp"
#include "mesh/mesh.hpp"
#include "planner/planner.hpp"
#include "render/render.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#ifndef QG_MODELS_DIR
#define QG_MODELS_DIR "models"
#endif

namespace fs = std::filesystem;
using namespace quadgrasp;

namespace {

const char* kUsage =
    "usage: quadgrasp_render [MESH|NAME ...] --out DIR [options]\n"
    "  Plan grasps for each mesh (the planner's default settings, the mesh standing at the PA10's\n"
    "  default placement, as quadgrasp_plan) and write into DIR:\n"
    "    <name>_clusters.png   faces coloured by cluster\n"
    "    <name>_<surface>.png  the best valid grasp per surface type (ellipsoid, cylinder,\n"
    "                          hyperboloid, constriction, planar, profile)\n"
    "    <name>_sheet.png      clusters | best convex | best constriction grasp\n"
    "  NAME: a bundled object (duck, real/bottle_a, ...), with its manifest's scale and up axis.\n"
    "  Without MESH: every bundled object (models/objects/*.ply). The lift check is off.\n"
    "options:\n"
    "  --out DIR         output folder (created if missing); required\n"
    "  --scale S|auto    scale applied to the mesh coordinates (default 1: metres, or the\n"
    "                    manifest's; auto = the units check's suggestion)\n"
    "  --up file|x|y|z   the mesh's up axis (default file: glTF is Y-up, a COLLADA file's\n"
    "                    <up_axis>, else z; or the manifest's)\n"
    "  --level MM        clustering level of the cluster view in millimetres (default: the level\n"
    "                    of the best constriction grasp, else of the best convex grasp, else the\n"
    "                    coarsest planner level; planar and profile grasps have none)\n"
    "  --size WxH        size of the single pictures' 3-D view (default 640x480)\n"
    "  --panel WxH       size of each contact-sheet panel's 3-D view (default 320x240)\n"
    "  --sheet-only      write only <name>_sheet.png\n"
    "  --gripper FILE    gripper description (default models/gripper.json)\n"
    "  --models-dir DIR  where the bundled models are (default: the source tree's models/)\n"
    "  -q, --quiet       print nothing but errors\n";

[[noreturn]] void fail(const std::string& msg) {
  std::cerr << "quadgrasp_render: " << msg << "\n";
  std::exit(2);
}

double parse_number(const std::string& flag, const std::string& v) {
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !std::isfinite(d)) fail(flag + " wants a number, got '" + v + "'");
  return d;
}

void parse_size(const std::string& flag, const std::string& v, int* w, int* h) {
  const auto x = v.find('x');
  char* e1 = nullptr;
  char* e2 = nullptr;
  if (x == std::string::npos) fail(flag + " wants WxH (e.g. 640x480), got '" + v + "'");
  const std::string a = v.substr(0, x), b = v.substr(x + 1);
  const long lw = std::strtol(a.c_str(), &e1, 10), lh = std::strtol(b.c_str(), &e2, 10);
  if (a.empty() || b.empty() || *e1 || *e2 || lw < 8 || lh < 8 || lw > 4096 || lh > 4096)
    fail(flag + " wants WxH with 8 ..= 4096 pixels each, got '" + v + "'");
  *w = static_cast<int>(lw);
  *h = static_cast<int>(lh);
}

std::string level_text(double level_m) {
  char b[32];
  std::snprintf(b, sizeof b, "%g mm", level_m * 1e3);
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> inputs;
  std::string out_dir, models_dir, gripper_path;
  double level_mm = 0.0;
  bool quiet = false, sheet_only = false;
  tools::ObjectOptions object_options;  // given on the command line, else a manifest's, else metres, z up
  RenderOptions single, panel;
  panel.width = 320;
  panel.height = 240;
  if (const char* e = std::getenv("QG_MODELS_DIR")) models_dir = e;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const std::string& flag) -> std::string {
      if (i + 1 >= argc) fail(flag + " needs a value (run with --help for usage)");
      return argv[++i];
    };
    if (a == "-h" || a == "--help") {
      std::cout << kUsage;
      return 0;
    } else if (a == "--out") {
      out_dir = value(a);
    } else if (a == "--scale") {
      const std::string v = value(a);
      if (v == "auto") {
        object_options.scale_auto = true;
        object_options.scale.reset();
      } else {
        const double scale = parse_number(a, v);
        if (!(scale > 0)) fail("--scale must be positive or 'auto', got '" + v + "'");
        object_options.scale = scale;
        object_options.scale_auto = false;
      }
    } else if (a == "--up") {
      const std::string v = value(a);
      if (v != "x" && v != "y" && v != "z" && v != "file")
        fail("--up must be x, y or z, got '" + v + "' (or file: the axis the file declares)");
      object_options.up = parse_up_axis(v);
    } else if (a == "--level") {
      level_mm = parse_number(a, value(a));
      if (!(level_mm > 0)) fail("--level must be positive (millimetres), got '" + std::string(argv[i]) + "'");
    } else if (a == "--size") {
      parse_size(a, value(a), &single.width, &single.height);
    } else if (a == "--panel") {
      parse_size(a, value(a), &panel.width, &panel.height);
    } else if (a == "--sheet-only") {
      sheet_only = true;
    } else if (a == "--gripper") {
      gripper_path = value(a);
    } else if (a == "--models-dir") {
      models_dir = value(a);
    } else if (a == "-q" || a == "--quiet") {
      quiet = true;
    } else if (!a.empty() && a[0] == '-') {
      fail("unknown option " + a + " (run with --help for usage)");
    } else {
      inputs.push_back(a);
    }
  }
  if (out_dir.empty()) fail("--out DIR is required (run with --help for usage)");
  if (models_dir.empty()) models_dir = QG_MODELS_DIR;
  PlannerSettings settings;
  try {
    settings.gripper = load_gripper(gripper_path.empty() ? models_dir + "/gripper.json" : gripper_path);
    settings.validate();
  } catch (const std::exception& e) {
    fail(e.what());
  }
  if (inputs.empty()) {
    const fs::path dir = fs::path(models_dir) / "objects";
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir, ec))
      if (e.path().extension() == ".ply") inputs.push_back(e.path().string());
    if (inputs.empty()) fail("no meshes given and none found in " + dir.string());
    std::sort(inputs.begin(), inputs.end());
  }
  // Every input resolved before anything is drawn: a file, or a bundled name (duck,
  // real/bottle_a) with its manifest's scale and up axis.
  std::vector<tools::ObjectInput> objects;
  object_options.mass_kg = 0.0;  // the pictures show the grasps without the lift check
  for (const std::string& p : inputs) {
    std::error_code ec;
    if (fs::is_directory(p, ec)) fail(p + ": is a directory, not a mesh file");
    try {
      objects.push_back(tools::resolve_object(p, models_dir, object_options));
    } catch (const std::exception& e) {
      fail(e.what());
    }
    if (!fs::exists(objects.back().path, ec)) fail(p + ": no such file");
  }
  {
    std::error_code ec;
    fs::create_directories(out_dir, ec);
    if (ec || !fs::is_directory(out_dir)) fail("--out " + out_dir + ": cannot create the folder (" + ec.message() + ")");
  }

  Planner planner;
  Renderer big(single), small(panel);
  int status = 0;
  std::vector<double> render_ms, sheet_ms;
  for (tools::ObjectInput& in : objects) {
    // A bundled real object is named after its manifest entry (real/bottle_a -> bottle_a).
    const std::string name = fs::path(in.name).filename().string();
    Mesh mesh;
    try {
      mesh = tools::load_object(in);
      if (!quiet)
        for (const std::string& n : in.notes) std::cout << name << ": " << n << "\n";
    } catch (const std::exception& e) {
      std::cerr << "quadgrasp_render: " << e.what() << "\n";
      status = 2;
      continue;
    }
    try {
      PlanRequest req;
      req.mesh = &mesh;
      req.settings = settings;
      const PlanResult r = planner.plan(req);
      const PlanCandidate* cv = best_convex(r);
      const PlanCandidate* cc = best_constriction(r);
      double level = level_mm > 0 ? level_mm / 1e3 : 0.0;
      // Planar pairs and width-profile constrictions come from the mesh, not a clustering level
      // (level 0): then the other kind's level, else the coarsest planner level.
      if (level == 0) level = cc && cc->level > 0 ? cc->level : cv && cv->level > 0 ? cv->level : 0.0;
      if (level == 0) level = *std::max_element(r.error_levels.begin(), r.error_levels.end());
      // The planner caches its merge tree privately; the same deterministic tree again.
      const MergeTree tree = build_merge_tree(mesh);
      const Cut cut = tree.cut_at_level(level);
      const std::string note = level_text(level) + " level";
      std::vector<std::string> written;
      auto save = [&](const std::string& file, const Image& im, Renderer& rr) {
        const std::string p = (fs::path(out_dir) / file).string();
        write_png(p, im);
        written.push_back(file);
        render_ms.push_back(rr.last_stats().render_ms);
      };
      if (!sheet_only)
        save(name + "_clusters.png",
             big.render_clusters(mesh, cut.face_cluster,
                                 name + ": " + std::to_string(cut.nodes.size()) + " clusters, " + note),
             big);
      for (GraspSurface s : {GraspSurface::kEllipsoid, GraspSurface::kCylinder, GraspSurface::kHyperboloid,
                             GraspSurface::kConstriction, GraspSurface::kPlanar, GraspSurface::kProfile}) {
        const PlanCandidate* b = sheet_only ? nullptr : r.best(s);
        if (!b) continue;
        save(name + "_" + to_string(s) + ".png",
             big.render_candidate(mesh, *b, settings.gripper, name + ": best " + to_string(s) + " grasp"), big);
      }
      const Image sheet = small.contact_sheet(mesh, cut.face_cluster, r, settings.gripper, name, note);
      const std::string sp = (fs::path(out_dir) / (name + "_sheet.png")).string();
      write_png(sp, sheet);
      written.push_back(name + "_sheet.png");
      sheet_ms.push_back(small.last_stats().render_ms);
      if (!quiet) {
        std::cout << name << ": " << r.message << "; wrote";
        for (const auto& w : written) std::cout << " " << w;
        std::cout << "\n";
      }
    } catch (const std::exception& e) {
      std::cerr << "quadgrasp_render: " << in.path << ": " << e.what() << "\n";
      if (status == 0) status = 1;
    }
  }
  if (!quiet && !(render_ms.empty() && sheet_ms.empty())) {
    auto median = [](std::vector<double> v) {
      std::sort(v.begin(), v.end());
      return v.empty() ? 0.0 : v[v.size() / 2];
    };
    std::printf("render:");
    if (!render_ms.empty()) std::printf(" %zu pictures, median %.1f ms each;", render_ms.size(), median(render_ms));
    std::printf(" %zu contact sheets, median %.1f ms each\n", sheet_ms.size(), median(sheet_ms));
  }
  return status;
}
