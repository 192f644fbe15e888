// quadgrasp_plan: plan grasps for meshes (stages 1-10 of DESIGN.md) and print, per object, the
// candidate counts, the best convex (ellipsoid, cylinder) and the best constriction
// (hyperboloid, two-surface) candidate with their contact areas, e_n and stability index.
// With --json, every candidate with its numbers. Exit status: 0 all meshes planned, 1 some
// mesh failed (its error is printed, the others still run), 2 bad command line.
#include "object_input.hpp"
#include "json.hpp"
#include "mesh/mesh.hpp"
#include "planner/planner.hpp"

#include <nlohmann/json.hpp>

#include <cerrno>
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
    "usage: quadgrasp_plan [MESH ...] [options]\n"
    "  Plan parallel-gripper grasps (quadric surfaces, constrictions, soft-finger stability)\n"
    "  for each mesh standing at the PA10's default placement. Without MESH: every bundled\n"
    "  object (models/objects/*.ply).\n"
    "options:\n"
    "  MESH is a file or a bundled object's name: duck, tokkuri, ... (models/objects) or\n"
    "  real/bottle_a, real/vase2, ... (models/real). A file a manifest lists (models/objects/*.ply,\n"
    "  models/real/*.obj) takes the manifest's scale, up axis and mass unless given here.\n"
    "  --scale S|auto    scale applied to the mesh coordinates (default 1: metres, or the manifest's;\n"
    "                    auto = the units check's suggestion, e.g. 0.01 for centimetres; the\n"
    "                    scale chosen is printed)\n"
    "  --up file|x|y|z   the mesh's up axis (default file: glTF is Y-up, a COLLADA file's\n"
    "                    <up_axis>, other formats z; or the manifest's); the mesh is turned so\n"
    "                    that it points up, and stood on the table (its lowest point at the top)\n"
    "  --level MM        clustering error level in millimetres; repeatable (default 0.5 1 2 5)\n"
    "  --mu MU           friction coefficient (default 0.5)\n"
    "  --mass KG         the object's mass for the lift check (valid grasps carry the weight\n"
    "                    at the planned press); default: the manifest's mass of a bundled\n"
    "                    object (models/objects or models/real),\n"
    "                    else none; 0 = no lift check\n"
    "  --depth MM        pad depth past first touch in millimetres (default 2)\n"
    "  --method M        e_n from: auto | closed | quadric | mesh (default auto = quadric)\n"
    "  --candidates C    search (default: the paper's patterns, approach directions about each\n"
    "                    closing axis, grasp points along the surfaces, planar pairs) | paper\n"
    "                    (the paper's fixed patterns only: ellipsoid 24, cylinder 24,\n"
    "                    hyperboloid 8, constriction 16)\n"
    "  --gripper FILE    gripper description (default models/gripper.json)\n"
    "  --no-table        no support plane; --no-reach: skip the PA10 reach check\n"
    "  --threads N       evaluate the candidates on N threads (default 0 = one per core, at\n"
    "                    most 8; 1 = serial); the plan is the same for any N\n"
    "  --json PATH       write every candidate as JSON to PATH ('-' for stdout)\n"
    "  --models-dir DIR  where the bundled models are (default: the source tree's models/)\n"
    "  -q, --quiet       no table\n";

[[noreturn]] void usage_error(const std::string& msg) {
  std::cerr << "quadgrasp_plan: " << msg << "\n(run with --help for usage)\n";
  std::exit(2);
}

double parse_number(const std::string& flag, const std::string& v) {
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !std::isfinite(d)) usage_error(flag + " wants a number, got '" + v + "'");
  return d;
}

Json vec3(const Eigen::Vector3d& v) { return Json(Json::Array{v.x(), v.y(), v.z()}); }


const char* stress_name(StressModel m) { return to_string(m); }

Json candidate_json(const PlanCandidate& c) {
  Json j = Json::object();
  j.set("id", c.id);
  j.set("rank", c.rank);
  j.set("surface", to_string(c.surface));
  j.set("pattern", c.pattern);
  Json cl = Json::array();
  for (int k : c.clusters) cl.push(k);
  j.set("clusters", cl);
  j.set("level_m", c.level);
  j.set("status", to_string(c.status));
  j.set("reason", c.reason);
  j.set("position_m", vec3(c.X_OG.translation()));
  j.set("approach", vec3(c.X_OG.linear().col(2)));
  j.set("closing", vec3(c.X_OG.linear().col(1)));
  j.set("nominal_width_m", c.nominal_width);
  j.set("opening_m", c.opening);
  j.set("contact_width_m", c.contact_width);
  j.set("stress_model", stress_name(c.stress_model));
  j.set("contact_condition", c.contact_condition);
  Json pads = Json::array();
  for (const PadResult& p : c.pads) {
    Json pj = Json::object();
    pj.set("area_m2", p.area);
    pj.set("force_n", p.force);
    pj.set("e_n_m", p.e_n);
    pj.set("max_torque_nm", p.max_torque);
    pj.set("regions", p.regions);
    Json ra = Json::array();
    for (double a : p.region_areas) ra.push(a);
    pj.set("region_areas_m2", ra);
    pj.set("point_m", vec3(p.point));
    pads.push(pj);
  }
  j.set("pads", pads);
  j.set("stability_index_m", c.stability_index);
  j.set("mu_sum_e_n_m", c.mu_sum_e_n);
  j.set("lift_force_needed_n", c.lift_force_needed);  // 0: no lift check (no mass)
  j.set("lift_margin", c.lift_margin);
  j.set("clearance_m", std::isfinite(c.clearance) ? Json(c.clearance) : Json(nullptr));
  j.set("collision_flags", c.collision_flags);
  j.set("reachable", c.reachable);
  if (c.reach_checked) {
    // The PA10's joints at the grasp and the pre-grasp pose (null unless both were solved), and
    // its links' clearance of the table (null when the table is off or no solution got that far).
    auto joints = [](const JointVector& q) {
      Json a = Json::array();
      for (int i = 0; i < q.size(); ++i) a.push(q(i));
      return a;
    };
    j.set("ik_joints_rad", c.reachable ? joints(c.ik_joints) : Json(nullptr));
    j.set("pregrasp_joints_rad", c.reachable ? joints(c.pregrasp_joints) : Json(nullptr));
    j.set("ik_limit_margin_rad", c.ik_limit_margin);
    j.set("arm_clearance_m", std::isfinite(c.arm_clearance) ? Json(c.arm_clearance) : Json(nullptr));
    j.set("arm_clearance_link", std::isfinite(c.arm_clearance) ? Json(c.arm_clearance_link) : Json(nullptr));
  }
  j.set("handfit_converged", c.handfit_converged);
  j.set("handfit_residual_m", c.handfit_residual);
  j.set("handfit_iterations", c.handfit_iterations);
  return j;
}

std::string fmt(double v, int prec) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

std::string row(const char* label, const PlanCandidate* c) {
  if (!c) return std::string("  ") + label + ": none valid\n";
  std::ostringstream s;
  s << "  " << label << ": #" << c->rank << " " << to_string(c->surface) << " (" << stress_name(c->stress_model);
  if (c->contact_condition) s << ", CC" << c->contact_condition;
  s << ") area " << fmt(c->pads[0].area * 1e4, 2) << "/" << fmt(c->pads[1].area * 1e4, 2) << " cm2, e_n "
    << fmt(c->pads[0].e_n * 1e3, 2) << "/" << fmt(c->pads[1].e_n * 1e3, 2) << " mm, index "
    << fmt(c->stability_index * 1e3, 3) << " mm, mu*sum(e_n) " << fmt(c->mu_sum_e_n * 1e3, 2) << " mm";
  if (c->lift_margin > 0)
    s << ", pad forces " << fmt(c->pads[0].force, 1) << "/" << fmt(c->pads[1].force, 1) << " N, lift margin "
      << fmt(c->lift_margin, 2);
  s << "\n";
  return s.str();
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> inputs;
  std::string json_path, models_dir, gripper_path;
  tools::ObjectOptions object_options;
  bool quiet = false;
  PlannerSettings settings;
  std::vector<double> levels;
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
    } else if (a == "--scale") {
      const std::string v = value(a);
      if (v == "auto") {
        object_options.scale_auto = true;
        object_options.scale.reset();
      } else {
        const double scale = parse_number(a, v);
        if (!(scale > 0)) usage_error("--scale must be positive or 'auto', got '" + v + "'");
        object_options.scale = scale;
        object_options.scale_auto = false;
      }
    } else if (a == "--up") {
      const std::string v = value(a);
      if (v != "x" && v != "y" && v != "z" && v != "file")
        usage_error("--up must be x, y or z, got '" + v + "' (or file: the axis the file declares)");
      object_options.up = parse_up_axis(v);
    } else if (a == "--level") {
      const double mm = parse_number(a, value(a));
      if (!(mm > 0)) usage_error("--level must be positive (millimetres), got " + std::to_string(mm));
      levels.push_back(mm / 1000.0);
    } else if (a == "--mass") {
      const double mass = parse_number(a, value(a));
      if (!(mass >= 0)) usage_error("--mass must be >= 0 kg (0 = no lift check), got " + std::to_string(mass));
      object_options.mass_kg = mass;
    } else if (a == "--mu") {
      settings.friction_mu = parse_number(a, value(a));
    } else if (a == "--depth") {
      settings.pad_depth = parse_number(a, value(a)) / 1000.0;
    } else if (a == "--method") {
      const std::string m = value(a);
      if (m == "auto") settings.stress_method = StressMethod::kAuto;
      else if (m == "closed") settings.stress_method = StressMethod::kClosedForm;
      else if (m == "quadric") settings.stress_method = StressMethod::kNumericQuadric;
      else if (m == "mesh") settings.stress_method = StressMethod::kNumericMesh;
      else usage_error("--method must be auto, closed, quadric or mesh, got '" + m + "'");
    } else if (a == "--candidates") {
      const std::string m = value(a);
      if (m == "search") settings.candidates = CandidateMode::kSearch;
      else if (m == "paper") settings.candidates = CandidateMode::kPaper;
      else usage_error("--candidates must be search or paper, got '" + m + "'");
    } else if (a == "--gripper") {
      gripper_path = value(a);
    } else if (a == "--no-table") {
      settings.support_plane = false;
    } else if (a == "--no-reach") {
      settings.check_reach = false;
    } else if (a == "--threads") {
      const std::string v = value(a);
      char* end = nullptr;
      errno = 0;
      const long n = std::strtol(v.c_str(), &end, 10);
      if (v.empty() || *end != '\0' || errno == ERANGE || n < 0 || n > 64)
        usage_error("--threads wants a whole number of threads in 0..64 (0 = one per core), got '" + v + "'");
      settings.threads = static_cast<int>(n);
    } else if (a == "--json") {
      json_path = value(a);
    } else if (a == "--models-dir") {
      models_dir = value(a);
    } else if (a == "-q" || a == "--quiet") {
      quiet = true;
    } else if (!a.empty() && a[0] == '-') {
      usage_error("unknown option " + a);
    } else {
      inputs.push_back(a);
    }
  }
  if (!levels.empty()) settings.error_levels = levels;
  if (models_dir.empty()) models_dir = QG_MODELS_DIR;
  try {
    settings.gripper = load_gripper(gripper_path.empty() ? models_dir + "/gripper.json" : gripper_path);
    settings.validate();
  } catch (const std::exception& e) {
    usage_error(e.what());
  }
  if (inputs.empty()) {
    const fs::path dir = fs::path(models_dir) / "objects";
    std::error_code ec;
    std::vector<std::string> found;
    for (const auto& e : fs::directory_iterator(dir, ec))
      if (e.path().extension() == ".ply") found.push_back(e.path().string());
    if (found.empty()) usage_error("no meshes given and none found in " + dir.string());
    std::sort(found.begin(), found.end());
    inputs = found;
  }

  Planner planner;
  Json all = Json::array();
  int failures = 0;
  for (const std::string& arg : inputs) {
    std::string name = fs::path(arg).stem().string();
    std::string path = arg;
    try {
      tools::ObjectInput in = tools::resolve_object(arg, models_dir, object_options);
      name = in.name;
      path = in.path;
      const Mesh mesh = tools::load_object(in);
      PlanRequest req;
      req.mesh = &mesh;
      req.settings = settings;
      req.settings.object_mass_kg = in.mass_kg;
      const PlanResult r = planner.plan(req);
      const PlanCandidate* best_convex = nullptr;
      const PlanCandidate* best_cons = nullptr;
      for (const PlanCandidate& c : r.candidates) {
        if (c.status != CandidateStatus::kValid) continue;
        if (is_constriction(c.surface)) { if (!best_cons) best_cons = &c; }
        else if (!best_convex) best_convex = &c;
      }
      if (!quiet) {
        for (const std::string& note : in.notes) std::cout << name << ": " << note << "\n";
        std::cout << name << ": " << r.message << " (";
        if (req.settings.object_mass_kg > 0)
          std::cout << "lift check at " << fmt(req.settings.object_mass_kg * 1e3, 0) << " g; ";
        std::cout << fmt(r.total_ms, 0) << " ms";
        for (std::size_t i = 0; i < r.stage_names.size(); ++i)
          std::cout << (i ? ", " : "; ") << r.stage_names[i] << " " << fmt(r.stage_ms[i], 0);
        std::cout << ")\n  generated ell/cyl/hyp/con/pla/pro " << r.generated_by_type[1] << "/" << r.generated_by_type[2]
                  << "/" << r.generated_by_type[3] << "/" << r.generated_by_type[4] << "/" << r.generated_by_type[5] << "/"
                  << r.generated_by_type[6]
                  << ", valid " << r.valid_by_type[1] << "/" << r.valid_by_type[2] << "/" << r.valid_by_type[3] << "/"
                  << r.valid_by_type[4] << "/" << r.valid_by_type[5] << "/" << r.valid_by_type[6] << "; excluded";
        for (int s = 1; s < 8; ++s)
          if (r.excluded_by_status[s]) std::cout << " " << to_string(static_cast<CandidateStatus>(s)) << " " << r.excluded_by_status[s];
        std::cout << "\n" << row("best convex", best_convex) << row("best constriction", best_cons);
      }
      Json o = Json::object();
      o.set("name", name);
      o.set("path", path);
      o.set("scale", in.load.scale);
      o.set("up", std::string(1, mesh.report.up_axis));
      Json notes = Json::array();
      for (const std::string& note : in.notes) notes.push(note);
      o.set("notes", notes);
      o.set("status", to_string(r.status));
      o.set("message", r.message);
      o.set("mesh_hash", r.mesh_hash);
      o.set("triangles", static_cast<double>(mesh.triangles.size()));  // as planned (welded, cleaned)
      o.set("total_ms", r.total_ms);
      Json st = Json::object();
      for (std::size_t i = 0; i < r.stage_names.size(); ++i) st.set(r.stage_names[i], r.stage_ms[i]);
      o.set("stage_ms", st);
      o.set("com_m", vec3(r.com));
      o.set("object_mass_kg", req.settings.object_mass_kg);  // 0: no lift check
      o.set("rho_m", r.rho);
      Json lv = Json::array(), cp = Json::array();
      for (std::size_t i = 0; i < r.error_levels.size(); ++i) {
        lv.push(r.error_levels[i]);
        cp.push(r.clusters_per_level[i]);
      }
      o.set("error_levels_m", lv);
      o.set("clusters_per_level", cp);
      const char* names[7] = {"", "ellipsoid", "cylinder", "hyperboloid", "constriction", "planar", "profile"};
      Json gen = Json::object(), val = Json::object(), exc = Json::object();
      for (int t = 1; t <= 6; ++t) {
        gen.set(names[t], r.generated_by_type[t]);
        val.set(names[t], r.valid_by_type[t]);
      }
      for (int s = 1; s < 8; ++s) exc.set(to_string(static_cast<CandidateStatus>(s)), r.excluded_by_status[s]);
      o.set("generated", gen);
      o.set("valid", val);
      o.set("excluded", exc);
      o.set("best_convex", best_convex ? candidate_json(*best_convex) : Json(nullptr));
      o.set("best_constriction", best_cons ? candidate_json(*best_cons) : Json(nullptr));
      Json cs = Json::array();
      for (const PlanCandidate& c : r.candidates) cs.push(candidate_json(c));
      o.set("candidates", cs);
      all.push(o);
    } catch (const std::exception& e) {
      ++failures;
      std::cerr << "quadgrasp_plan: " << arg << ": " << e.what() << "\n";
      Json o = Json::object();
      o.set("name", name);
      o.set("path", path);
      o.set("error", e.what());
      all.push(o);
    }
  }
  if (!json_path.empty()) {
    const std::string text = all.dump() + "\n";
    if (json_path == "-") {
      std::cout << text;
    } else {
      std::ofstream f(json_path);
      if (!f || !(f << text)) {
        std::cerr << "quadgrasp_plan: cannot write " << json_path << "\n";
        return 1;
      }
    }
  }
  return failures ? 1 : 0;
}
