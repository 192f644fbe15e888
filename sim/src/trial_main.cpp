// quadgrasp_sim_trial: plan grasps for one mesh with the planner library, pick a candidate and
// run one simulated pick trial on it (sim/src/trial.hpp), printing the result. With --bench the
// trial runs 5 times and the median sim_rtf (simulated seconds per wall second) is printed.
// Exit status: 0 the trial ran (whatever the grasp did), 1 the planner found no such candidate,
// 2 bad command line or bad input (one line on stderr).
#include "mesh/mesh.hpp"
#include "planner/planner.hpp"
#include "trial.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#ifndef QG_MODELS_DIR
#define QG_MODELS_DIR "models"
#endif

namespace fs = std::filesystem;
using namespace quadgrasp;
using namespace quadgrasp::sim;

namespace {

const char* kUsage =
    "usage: quadgrasp_sim_trial MESH [options]\n"
    "  Plan grasps for MESH (a file, or the name of a bundled object such as tokkuri) standing at\n"
    "  the PA10's default placement, then run one simulated pick trial of a candidate: lift, hold,\n"
    "  and a torque ramp about the grasp axis until the object slips.\n"
    "options:\n"
    "  --candidate C     best | best-convex | best-constriction | ID (default best)\n"
    "  --mass KG         object mass (default: the bundled manifest's, else density 1000 kg/m^3)\n"
    "  --mu MU           pad friction (default 0.5)\n"
    "  --grip N          finger force limit, N (default: the gripper's max force)\n"
    "  --rate R          torque ramp rate, N*m/s (default 0.2); --no-disturb: lift and hold only\n"
    "  --physics FILE    physics config (default sim/config/physics.json)\n"
    "  --json PATH       write the result as JSON ('-' for stdout)\n"
    "  --executable      with best*: walk down the ranking until a candidate's trial runs (skip\n"
    "                    the ones the arm cannot reach or that collide on the way in)\n"
    "  --bench           run the trial 5 times and print sim_rtf (median)\n"
    "  --models-dir DIR  bundled models (default: the source tree's models/)\n";

[[noreturn]] void fail(const std::string& msg) {
  std::cerr << "quadgrasp_sim_trial: " << msg << "\n";
  std::exit(2);
}

double number(const std::string& flag, const std::string& v) {
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !std::isfinite(d)) fail(flag + " wants a number, got '" + v + "'");
  return d;
}

bool constriction(GraspSurface s) { return s == GraspSurface::kHyperboloid || s == GraspSurface::kConstriction; }

}  // namespace

int main(int argc, char** argv) {
  std::string mesh_arg, candidate = "best", json_path, physics_path, models_dir = QG_MODELS_DIR;
  double mass = -1, mu = 0.5, grip = 0, rate = 0.2;
  bool bench = false, disturb = true, executable = false;
  if (const char* e = std::getenv("QG_MODELS_DIR")) models_dir = e;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const std::string& f) -> std::string {
      if (i + 1 >= argc) fail(f + " needs a value");
      return argv[++i];
    };
    if (a == "-h" || a == "--help") {
      std::cout << kUsage;
      return 0;
    } else if (a == "--candidate") candidate = value(a);
    else if (a == "--mass") {
      mass = number(a, value(a));
      if (!(mass > 0)) fail("--mass must be > 0, got " + std::to_string(mass));
    }
    else if (a == "--mu") mu = number(a, value(a));
    else if (a == "--grip") grip = number(a, value(a));
    else if (a == "--rate") rate = number(a, value(a));
    else if (a == "--physics") physics_path = value(a);
    else if (a == "--json") json_path = value(a);
    else if (a == "--models-dir") models_dir = value(a);
    else if (a == "--bench") bench = true;
    else if (a == "--executable") executable = true;
    else if (a == "--no-disturb") disturb = false;
    else if (!a.empty() && a[0] == '-') fail("unknown option " + a + " (run with --help for usage)");
    else if (mesh_arg.empty()) mesh_arg = a;
    else fail("one mesh only, got a second: " + a);
  }
  if (mesh_arg.empty()) fail("no mesh given (run with --help for usage)");
  if (!(mu >= 0)) fail("--mu must be >= 0");
  if (!(grip >= 0)) fail("--grip must be >= 0");
  if (!(rate > 0)) fail("--rate must be > 0");

  // A bundled name -> models/objects/NAME.ply, with its manifest mass.
  std::string path = mesh_arg;
  if (!fs::exists(path) && fs::exists(fs::path(models_dir) / "objects" / (mesh_arg + ".ply")))
    path = (fs::path(models_dir) / "objects" / (mesh_arg + ".ply")).string();
  if (mass < 0) {
    std::ifstream mf(fs::path(models_dir) / "objects" / "manifest.json");
    if (mf) {
      try {
        const auto man = nlohmann::json::parse(mf);
        for (const auto& o : man)
          if (o.value("file", "") == fs::path(path).filename().string() &&
              fs::equivalent(fs::path(path).parent_path(), fs::path(models_dir) / "objects"))
            mass = o.at("mass_kg").get<double>();
      } catch (const std::exception&) {
      }
    }
  }
  try {
    const Mesh mesh = load_mesh(path);
    PhysicsConfig physics = physics_path.empty() ? load_physics_config(QG_SIM_CONFIG_DIR "/physics.json")
                                                 : load_physics_config(physics_path);
    if (!mesh.report.closed())
      fail(path + ": the mesh is open (" + std::to_string(mesh.report.boundary_edges) +
           " boundary edges): the simulator needs a closed mesh for the object's volume and mass");
    Planner planner;
    PlanRequest pr;
    pr.mesh = &mesh;
    pr.settings.friction_mu = mu;
    const PlanResult plan = planner.plan(pr);
    // The candidates to try, best first.
    std::vector<const PlanCandidate*> order;
    for (const PlanCandidate& k : plan.candidates) {
      if (k.status != CandidateStatus::kValid) continue;
      if ((candidate == "best") || (candidate == "best-convex" && !constriction(k.surface)) ||
          (candidate == "best-constriction" && constriction(k.surface)))
        order.push_back(&k);
    }
    if (candidate != "best" && candidate != "best-convex" && candidate != "best-constriction") {
      const int id = static_cast<int>(number("--candidate", candidate));
      order.clear();
      for (const PlanCandidate& k : plan.candidates)
        if (k.id == id) order.push_back(&k);
      if (order.empty())
        fail("--candidate " + candidate + ": no candidate with that id (the plan has " +
             std::to_string(plan.candidates.size()) + ")");
    }
    if (!executable && order.size() > 1) order.resize(1);
    const PlanCandidate* c = order.empty() ? nullptr : order.front();
    if (!c) {
      std::cerr << "quadgrasp_sim_trial: " << path << ": no valid " << candidate << " candidate ("
                << plan.valid << " valid of " << plan.generated << ")\n";
      return 1;
    }
    std::vector<double> rtf;
    TrialResult r;
    TrialRequest req;
    for (std::size_t k = 0; k < order.size(); ++k) {
    c = order[k];
    req = request_from_candidate(mesh, *c, pr.settings);
    req.physics = physics;
    req.mass_kg = mass > 0 ? mass : 0.0;
    req.settings.grip_force_n = grip;
    req.settings.disturb = disturb ? Disturbance::kTorque : Disturbance::kNone;
    req.settings.disturb_rate = rate;
    std::printf("%s: candidate #%d (rank %d, %s, index %.3f mm, mu*sum(e_n) %.2f mm, pad forces %.1f/%.1f N, "
                "planned torsion mu*F*sum(e_n) %.4f N*m, status %s)\n",
                fs::path(path).filename().c_str(), c->id, c->rank, to_string(c->surface), 1e3 * c->stability_index,
                1e3 * c->mu_sum_e_n, c->pads[0].force, c->pads[1].force,
                mu * (c->pads[0].force * c->pads[0].e_n + c->pads[1].force * c->pads[1].e_n),
                to_string(c->status));
    r = run_trial(req);
    if (r.failure_reason != FailureReason::kCollision && r.failure_reason != FailureReason::kUnreachable) break;
    if (k + 1 < order.size()) std::printf("  skipped: %s\n", r.message.c_str());
    }
    rtf.push_back(r.sim_time_s / std::max(1e-9, r.wall_time_s));
    for (int k = 1; k < (bench ? 5 : 1); ++k) {
      r = run_trial(req);
      rtf.push_back(r.sim_time_s / std::max(1e-9, r.wall_time_s));
    }
    std::printf("  %s\n  mass %.3f kg, reason %s, phase %s, pad contacts %d+%d, torsion capacity %.4f N*m\n",
                r.message.c_str(), r.object_mass_kg, to_string(r.failure_reason), to_string(r.phase_reached),
                r.pad_contacts[0], r.pad_contacts[1], r.torsion_capacity_nm);
    std::printf("  wall: path %.3f s, collision %.3f s, solver %.3f s, total %.3f s; %ld steps\n", r.wall_path_s,
                r.wall_collision_s, r.wall_solver_s, r.wall_time_s, r.steps);
    if (bench) {
      std::sort(rtf.begin(), rtf.end());
      std::printf("sim_rtf %.1f (median of 5 full trials; min %.1f, max %.1f)\n", rtf[2], rtf[0], rtf[4]);
    }
    if (!json_path.empty()) {
      nlohmann::json j;
      j["mesh"] = path;
      j["candidate_id"] = c->id;
      j["surface"] = to_string(c->surface);
      j["stability_index_m"] = c->stability_index;
      j["held"] = r.held;
      j["dropped"] = r.dropped;
      j["slipped"] = r.slipped;
      j["slip_mm"] = r.slip_mm;
      j["slip_deg"] = r.slip_deg;
      j["max_torque_sustained_nm"] = r.max_disturbance_sustained;
      j["torsion_capacity_nm"] = r.torsion_capacity_nm;
      j["contact_count"] = r.contact_count;
      j["grip_force_n"] = r.grip_force_n;
      j["phase_reached"] = to_string(r.phase_reached);
      j["failure_reason"] = to_string(r.failure_reason);
      j["failure_message"] = r.failure_message;
      j["sim_time_s"] = r.sim_time_s;
      j["wall_time_s"] = r.wall_time_s;
      j["object_mass_kg"] = r.object_mass_kg;
      if (bench) j["sim_rtf"] = rtf[2];
      if (json_path == "-") std::cout << j.dump(2) << "\n";
      else std::ofstream(json_path) << j.dump(2) << "\n";
    }
    return 0;
  } catch (const std::exception& e) {
    fail(e.what());
  }
}
