// quadgrasp_sim_trial: plan grasps for one mesh with the planner library, pick a candidate and
// run one simulated pick trial on it (sim/src/trial.hpp), printing the result. With --bench the
// trial runs 5 times (--runs N) and the median sim_rtf (simulated seconds per wall second) is
// printed (and written under "bench" in the --json output).
// Exit status: 0 the trial ran (whatever the grasp did), 1 the planner found no such candidate,
// 2 bad command line or bad input (one line on stderr).
#include "mesh/solid.hpp"
#include "mesh/mesh.hpp"
#include "object_input.hpp"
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
    "  Plan grasps for MESH standing at the PA10's default placement, then run one simulated pick\n"
    "  trial of a candidate: lift, hold, and a disturbance ramp (default: a torque about the grasp\n"
    "  axis) until the object slips. MESH is a file or a bundled object's name: duck, tokkuri, ...\n"
    "  (models/objects) or real/bottle_a, real/vase2, ... (models/real). A file a manifest lists\n"
    "  takes the manifest's scale, up axis and mass unless given here.\n"
    "options:\n"
    "  --candidate C     best | best-convex | best-constriction | ID (default best)\n"
    "  --scale S|auto    scale applied to the mesh coordinates (default 1: metres, or the\n"
    "                    manifest's; auto = the units check's suggestion; the scale chosen is printed)\n"
    "  --up file|x|y|z   the mesh's up axis, turned to z (default file: glTF is Y-up, a COLLADA\n"
    "                    file's <up_axis>, other formats z; or the manifest's); the mesh is stood\n"
    "                    on the table (its lowest point at the table top)\n"
    "  --mass KG         object mass (default: the manifest's, else density 1000 kg/m^3)\n"
    "  --mu MU           pad friction (default 0.5)\n"
    "  --grip N          finger force limit, N (default: the gripper's max force)\n"
    "  --disturb KIND    torque (about G's closing axis y, on the object; default) | tilt (the arm\n"
    "                    turns the gripper about G's closing axis y through G's origin) | force\n"
    "                    (a pull along -z of W on the object) | none\n"
    "  --rate R          ramp rate: N*m/s (torque, default 0.2), rad/s (tilt, default 0.5), N/s\n"
    "                    (force, default 2); --no-disturb = --disturb none: lift and hold only\n"
    "  --max M           ramp end: N*m, rad or N (default: until slip or drop; tilt: pi/2 rad)\n"
    "  --physics FILE    physics config (default sim/config/physics.json)\n"
    "  --gripper FILE    gripper description for the plan and the trial (default models/gripper.json)\n"
    "  --json PATH       write the result as JSON ('-' for stdout)\n"
    "  --side-grasp Z,R  instead of a planned candidate: a side grasp at height Z (m, O's z) of a\n"
    "                    body of radius R (m) about O's z axis, approached along +x of W, closing\n"
    "                    along +y of W (sim/test/paper_test.cpp's PET-cap grasp); no planning\n"
    "  --executable      with best*: walk down the ranking until a candidate's trial runs (skip\n"
    "                    the ones the arm cannot reach or that collide on the way in)\n"
    "  --bench           run the trial 5 times and print sim_rtf (median); with --json the\n"
    "                    figures go under \"bench\": sim_rtf, sim_rtf_min, sim_rtf_max,\n"
    "                    sim_trial_wall_s, sim_trial_sim_s (medians), sim_bench_runs\n"
    "  --runs N          with --bench: N trials (default 5)\n"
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

bool constriction(GraspSurface s) { return is_constriction(s); }

}  // namespace

int main(int argc, char** argv) {
  std::string mesh_arg, candidate = "best", json_path, physics_path, gripper_path, models_dir = QG_MODELS_DIR;
  tools::ObjectOptions object_options;
  double mass = -1, mu = 0.5, grip = 0, rate = -1, max = 0;
  int runs = 5;
  double side_z = NAN, side_r = NAN;
  bool bench = false, executable = false;
  Disturbance disturb = Disturbance::kTorque;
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
      object_options.mass_kg = mass;
    }
    else if (a == "--scale") {
      const std::string v = value(a);
      if (v == "auto") {
        object_options.scale_auto = true;
        object_options.scale.reset();
      } else {
        const double s = number(a, v);
        if (!(s > 0)) fail("--scale must be positive or 'auto', got '" + v + "'");
        object_options.scale = s;
        object_options.scale_auto = false;
      }
    }
    else if (a == "--up") {
      const std::string v = value(a);
      if (v != "x" && v != "y" && v != "z" && v != "file")
        fail("--up must be x, y or z, got '" + v + "' (or file: the axis the file declares)");
      object_options.up = parse_up_axis(v);
    }
    else if (a == "--mu") mu = number(a, value(a));
    else if (a == "--grip") grip = number(a, value(a));
    else if (a == "--rate") {
      rate = number(a, value(a));
      if (!(rate > 0)) fail("--rate must be > 0");
    }
    else if (a == "--max") {
      max = number(a, value(a));
      if (!(max >= 0)) fail("--max must be >= 0");
    }
    else if (a == "--runs") {
      const double n = number(a, value(a));
      if (!(n >= 1 && n <= 1000 && n == std::floor(n))) fail("--runs must be an integer in 1..1000");
      runs = static_cast<int>(n);
    }
    else if (a == "--disturb") {
      const std::string k = value(a);
      if (k == "torque") disturb = Disturbance::kTorque;
      else if (k == "tilt") disturb = Disturbance::kTilt;
      else if (k == "force") disturb = Disturbance::kForce;
      else if (k == "none") disturb = Disturbance::kNone;
      else fail("--disturb wants torque, tilt, force or none, got '" + k + "'");
    }
    else if (a == "--side-grasp") {
      const std::string v = value(a);
      const auto comma = v.find(',');
      if (comma == std::string::npos) fail("--side-grasp wants Z,R in metres, got '" + v + "'");
      side_z = number(a, v.substr(0, comma));
      side_r = number(a, v.substr(comma + 1));
      if (!(side_r > 0)) fail("--side-grasp: the radius must be > 0");
    }
    else if (a == "--physics") physics_path = value(a);
    else if (a == "--gripper") gripper_path = value(a);
    else if (a == "--json") json_path = value(a);
    else if (a == "--models-dir") models_dir = value(a);
    else if (a == "--bench") bench = true;
    else if (a == "--executable") executable = true;
    else if (a == "--no-disturb") disturb = Disturbance::kNone;
    else if (!a.empty() && a[0] == '-') fail("unknown option " + a + " (run with --help for usage)");
    else if (mesh_arg.empty()) mesh_arg = a;
    else fail("one mesh only, got a second: " + a);
  }
  if (mesh_arg.empty()) fail("no mesh given (run with --help for usage)");
  if (!(mu >= 0)) fail("--mu must be >= 0");
  if (!(grip >= 0)) fail("--grip must be >= 0");
  if (rate < 0) rate = disturb == Disturbance::kTilt ? TrialSettings::kTiltDefaultRate
                     : disturb == Disturbance::kForce ? 2.0 : 0.2;
  if (disturb == Disturbance::kTilt && max > M_PI) fail("--max: a tilt must be <= pi rad");

  // A file or a bundled name, with the manifest's scale, up axis and mass unless given.
  tools::ObjectInput object;
  try {
    object = tools::resolve_object(mesh_arg, models_dir, object_options);
  } catch (const std::exception& e) {
    fail(e.what());
  }
  const std::string path = object.path;
  if (object.mass_kg > 0) mass = object.mass_kg;
  try {
    const Mesh mesh = tools::load_object(object);
    for (const std::string& note : object.notes) std::printf("%s: %s\n", object.name.c_str(), note.c_str());
    PhysicsConfig physics = physics_path.empty() ? load_physics_config(QG_SIM_CONFIG_DIR "/physics.json")
                                                 : load_physics_config(physics_path);
    Planner planner;
    PlanRequest pr;
    pr.mesh = &mesh;
    pr.settings.friction_mu = mu;
    // One gripper for both: the plan and the trial (request_from_candidate copies it).
    pr.settings.gripper = load_gripper(gripper_path.empty() ? models_dir + "/gripper.json" : gripper_path);
    // The lift check with the trial's own mass (the simulator's default density when none).
    pr.settings.object_mass_kg = mass_properties(mesh, TrialRequest{}.density_kg_m3, mass > 0 ? mass : 0.0).mass;
    const bool side = std::isfinite(side_z);
    PlanResult plan;
    PlanCandidate side_candidate;
    if (side) {
      // The side grasp of sim/test/sim_test_util.hpp: G's z = +x of W, y = +y of W, x = -z of W.
      Eigen::Matrix3d R;
      R.col(2) = Eigen::Vector3d::UnitX();
      R.col(1) = Eigen::Vector3d::UnitY();
      R.col(0) = R.col(1).cross(R.col(2));
      side_candidate.X_OG.linear() = pr.settings.X_WO.linear().transpose() * R;
      side_candidate.X_OG.translation() = Eigen::Vector3d(0, 0, side_z);
      side_candidate.opening = 2 * side_r + 0.010;
      side_candidate.contact_width = 2 * side_r;
      side_candidate.status = CandidateStatus::kValid;
      side_candidate.surface = GraspSurface::kCylinder;
      plan.candidates.push_back(side_candidate);
      candidate = "best";
    } else {
      plan = planner.plan(pr);
    }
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
    std::vector<double> rtf, wall, simt;
    TrialResult r;
    TrialRequest req;
    for (std::size_t k = 0; k < order.size(); ++k) {
    c = order[k];
    req = request_from_candidate(mesh, *c, pr.settings);
    req.physics = physics;
    req.mass_kg = mass > 0 ? mass : 0.0;
    req.settings.grip_force_n = grip;
    req.settings.disturb = disturb;
    req.settings.disturb_rate = rate;
    req.settings.disturb_max = max;
    if (side)
      std::printf("%s: side grasp at z = %.4f m, radius %.4f m, opening %.1f mm (not planned)\n",
                  fs::path(path).filename().c_str(), side_z, side_r, 1e3 * c->opening);
    else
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
    auto record = [&] {
      rtf.push_back(r.sim_time_s / std::max(1e-9, r.wall_time_s));
      wall.push_back(r.wall_time_s);
      simt.push_back(r.sim_time_s);
    };
    record();
    for (int k = 1; k < (bench ? runs : 1); ++k) {
      r = run_trial(req);
      record();
    }
    std::printf("  gripper \"%s\" (%s); collision mesh %d of %zu triangles\n", req.gripper.name.c_str(),
                gripper_hash(req.gripper).c_str(), r.collision_triangles, mesh.triangles.size());
    std::printf("  %s\n  mass %.3f kg (inertia of %s), reason %s, phase %s, pad contacts %d+%d, torsion capacity %.4f N*m\n",
                r.message.c_str(), r.object_mass_kg, r.mass_model.c_str(), to_string(r.failure_reason), to_string(r.phase_reached),
                r.pad_contacts[0], r.pad_contacts[1], r.torsion_capacity_nm);
    std::printf("  wall: path %.3f s, collision %.3f s, solver %.3f s, total %.3f s; %ld steps\n", r.wall_path_s,
                r.wall_collision_s, r.wall_solver_s, r.wall_time_s, r.steps);
    auto median = [](std::vector<double> v) {
      std::sort(v.begin(), v.end());
      const std::size_t n = v.size();
      return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
    };
    const double rtf_med = median(rtf);
    const double rtf_min = *std::min_element(rtf.begin(), rtf.end());
    const double rtf_max = *std::max_element(rtf.begin(), rtf.end());
    if (bench)
      std::printf("sim_rtf %.1f (median of %d full trials; min %.1f, max %.1f; wall %.3f s, sim %.3f s)\n", rtf_med,
                  runs, rtf_min, rtf_max, median(wall), median(simt));
    if (!json_path.empty()) {
      nlohmann::json j;
      j["mesh"] = path;
      j["candidate_id"] = c->id;
      j["surface"] = side ? "side grasp" : to_string(c->surface);
      if (side) j["side_grasp_z_r_m"] = {side_z, side_r};
      j["stability_index_m"] = c->stability_index;
      j["held"] = r.held;
      j["dropped"] = r.dropped;
      j["slipped"] = r.slipped;
      j["slip_mm"] = r.slip_mm;
      j["slip_deg"] = r.slip_deg;
      // In the units of the disturbance (like the bus's trial_result.max_torque_sustained_nm).
      j["max_torque_sustained_nm"] = r.max_disturbance_sustained;
      j["disturb"] = disturb == Disturbance::kTorque ? "torque" : disturb == Disturbance::kTilt ? "tilt"
                     : disturb == Disturbance::kForce ? "force" : "none";
      j["disturb_units"] = disturb == Disturbance::kTorque ? "N*m" : disturb == Disturbance::kTilt ? "rad"
                           : disturb == Disturbance::kForce ? "N" : "";
      j["disturb_rate"] = rate;
      j["max_disturbance_sustained"] = r.max_disturbance_sustained;
      j["disturbance_at_end"] = r.disturbance_at_end;
      j["disturbance_limit"] = r.disturbance_limit;
      j["disturbance_note"] = r.disturbance_note;
      j["message"] = r.message;
      j["candidate_rank"] = c->rank;
      j["mu_sum_e_n_m"] = c->mu_sum_e_n;  // the planner's torsional capacity per newton of grip
      j["grip_force_limit_n"] = req.settings.grip_force_n > 0 ? req.settings.grip_force_n : req.gripper.grip.max_force_n;
      {
        const Eigen::Matrix3d R_WG = (req.X_WO * c->X_OG).linear();
        j["grasp_y_axis_W"] = {R_WG(0, 1), R_WG(1, 1), R_WG(2, 1)};   // the tilt axis
        j["approach_W"] = {R_WG(0, 2), R_WG(1, 2), R_WG(2, 2)};
        // d: the centre of mass's distance from the grasp axis (G's y through G's origin), the
        // weight's lever arm under the tilt (its torque about the axis is m g d sin(angle)).
        const MassProperties mp = mass_properties(*req.mesh, req.density_kg_m3, req.mass_kg);
        const Eigen::Vector3d c_G = req.X_OG.inverse() * mp.com;
        j["com_from_grasp_axis_m"] = std::hypot(c_G.x(), c_G.z());
      }
      j["planned_pad_forces_n"] = {c->pads[0].force, c->pads[1].force};
      j["torsion_capacity_nm"] = r.torsion_capacity_nm;
      j["contact_count"] = r.contact_count;
      j["grip_force_n"] = r.grip_force_n;
      j["phase_reached"] = to_string(r.phase_reached);
      j["failure_reason"] = to_string(r.failure_reason);
      j["failure_message"] = r.failure_message;
      j["sim_time_s"] = r.sim_time_s;
      j["wall_time_s"] = r.wall_time_s;
      j["object_mass_kg"] = r.object_mass_kg;
      j["mass_model"] = r.mass_model;
      j["collision_triangles"] = r.collision_triangles;
      j["gripper_name"] = req.gripper.name;
      j["gripper_hash"] = gripper_hash(req.gripper);
      if (bench) {
        j["sim_rtf"] = rtf_med;  // kept at the top level too (older readers)
        j["bench"] = {{"sim_rtf", rtf_med},
                      {"sim_rtf_min", rtf_min},
                      {"sim_rtf_max", rtf_max},
                      {"sim_trial_wall_s", median(wall)},
                      {"sim_trial_sim_s", median(simt)},
                      {"sim_bench_runs", runs},
                      {"sim_bench_trial", fs::path(path).stem().string() + " " + candidate + " #" +
                                              std::to_string(c->id) + " (" + to_string(c->surface) + ")"}};
      }
      if (json_path == "-") std::cout << j.dump(2) << "\n";
      else std::ofstream(json_path) << j.dump(2) << "\n";
    }
    return 0;
  } catch (const std::exception& e) {
    fail(e.what());
  }
}
