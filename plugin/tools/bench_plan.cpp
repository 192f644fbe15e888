// Planner benchmarks (issue 3): stability evaluation per candidate (closed form, numeric on the
// fitted quadric, numeric on the mesh; the stability index), hand fit per candidate, and the
// whole plan of the bundled ~10k-triangle objects, cold (clustering recomputed) and cached, on
// the default threads (plan_s, plan_cached_ms) and serial (threads = 1: plan_serial_s,
// plan_serial_cached_ms, measured interleaved with them; plan_serial_ratio = serial / default);
// the paper's fixed patterns (candidates = paper) timed cold in the same runs as the default grasp
// search (plan_paper_s, plan_search_paper_ratio, plan_candidates: issue 14). bench_real plans the
// third-party suite of models/real/manifest.json as quadgrasp_plan loads it (real_plan_s,
// real_plan_paper_s).
#include "bench_plan.hpp"
#include "object_input.hpp"

#include "contact/contact.hpp"
#include "contact/stability.hpp"
#include "gripper/gripper.hpp"
#include "handfit/handfit.hpp"
#include "mesh/mesh.hpp"
#include "planner/planner.hpp"
#include "service/bundled.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <stdexcept>

namespace quadgrasp::tools {

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

template <class F>
double time_us(F&& f, int reps) {
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < reps; ++i) f();
  return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() / reps;
}

volatile double sink = 0;

}  // namespace

Json bench_planner(const std::string& models_dir, int runs, bool quick) {
  std::vector<std::string> names = {"bowl", "pet_bottle_1", "duck", "teapot", "cat",
                                    "pet_bottle_2", "tokkuri", "salt_shaker", "squeeze_bottle"};
  if (quick) names = {"pet_bottle_2", "tokkuri"};
  Json out = Json::object();
  Json plan_by = Json::object(), plan_cached_by = Json::object(), tris = Json::object();
  Json serial_by = Json::object(), serial_cached_by = Json::object(), ratio_by = Json::object();
  std::vector<double> cold_all, cached_all, serial_all, serial_cached_all, ratio_all;
  Json paper_by = Json::object(), sp_ratio_by = Json::object(), cands_by = Json::object();
  std::vector<double> paper_all, sp_ratio_all;
  std::vector<std::string> paper_rows;  // the search against the paper table, printed after this one
  std::string worst_search_name, worst_paper_name;
  double worst_search = -1, worst_paper = -1;
  const int threads = planner_threads(PlannerSettings{}.threads);
  std::vector<double> closed_us, ref_us, local_us, quad_us, in_plan_us, mesh_us, index_us, handfit_ms;
  std::printf("\nplanner (bundled objects, default settings: %d threads; medians of %d; baseline in the same run:\n"
              "serial = threads 1, the runs interleaved; x = serial_s / plan_s)\n", threads, runs);
  std::printf("%-15s %9s %10s %11s %7s %7s %12s %10s %9s %6s %11s\n", "object", "triangles", "plan_s", "cached_ms",
              "cands", "valid", "handfit_ms", "contact_us", "serial_s", "x", "ser_cach_ms");
  for (const std::string& name : names) {
    const Mesh mesh = load_mesh(models_dir + "/objects/" + name + ".ply");
    Planner planner;
    PlanRequest req;
    req.mesh = &mesh;
    req.no_cache = true;
    PlanRequest serial = req;  // the baseline: the candidates one after the other
    serial.settings.threads = 1;
    PlanRequest paper = req;  // the paper's fixed patterns, on the default threads
    paper.settings.candidates = CandidateMode::kPaper;
    PlanResult r = planner.plan(req);  // warm-up
    const PlanResult rp = planner.plan(paper);  // warm-up (and the paper's candidate counts)
    std::vector<double> cold, cached, cold1, cached1, cold_p;
    // Default, serial and (cold only) paper interleaved, taking turns at going first, so that
    // all meet the same machine.
    // (The default plans' contact_us, the pads' grid as timed inside the plan, are kept.)
    std::vector<double> cu;
    const auto runs_of = [&](bool no_cache, std::vector<double>& def, std::vector<double>& ser,
                             std::vector<double>* pap, double scale) {
      req.no_cache = serial.no_cache = paper.no_cache = no_cache;
      for (int i = 0; i < runs; ++i) {
        for (int k = 0; k < 3; ++k) {
          const int which = (i + k) % 3;  // run i starts with the default, the serial, the paper in turn
          if (which == 0) {
            const PlanResult d = planner.plan(req);
            def.push_back(d.total_ms * scale);
            for (const PlanCandidate& c : d.candidates)
              if (c.contact_us > 0) cu.push_back(c.contact_us);
          } else if (which == 1) {
            ser.push_back(planner.plan(serial).total_ms * scale);
          } else if (pap) {
            pap->push_back(planner.plan(paper).total_ms * scale);
          }
        }
      }
    };
    runs_of(true, cold, cold1, &cold_p, 1e-3);
    runs_of(false, cached, cached1, nullptr, 1.0);
    std::vector<double> hf;
    for (const PlanCandidate& c : r.candidates) {
      if (c.handfit_ms > 0) { hf.push_back(c.handfit_ms); handfit_ms.push_back(c.handfit_ms); }
      if (c.status != CandidateStatus::kValid) continue;
      // Re-evaluate this candidate's two pads with each method (same pose), and the index.
      const PadSpec pad{req.settings.gripper.pad.width_m, req.settings.gripper.pad.length_m};
      ContactOptions co;
      co.depth = req.settings.pad_depth;
      co.stiffness = req.settings.gripper.pad.stiffness_pa_per_m;
      co.grid = req.settings.contact_grid;
      const int reps = 20;
      // The local model (Table II) of each pad from the fitted quadric's curvatures at the
      // contact. closed_form: eq. (10) / the exact paraboloid value / eq. (12) on its
      // semi-axes, for the candidates whose model has one (paraboloid, parabolic cylinder);
      // reference: the numeric integral of (7)/(8) over the pad for the model's field;
      // local_model: model + e_n as the planner's closed-form method does it (the reference
      // integral where the pad clips the region or no closed form exists).
      LocalModel lm[2];
      for (int i = 0; i < 2; ++i) lm[i] = local_model(c.pads[i].kappa_u, c.pads[i].kappa_v, pad, co);
      if (lm[0].model == StressModel::kParaboloid || lm[0].model == StressModel::kParabolicCylinder) {
        closed_us.push_back(time_us([&] {
          for (int i = 0; i < 2; ++i)
            sink = sink + (lm[i].model == StressModel::kParaboloid
                               ? en_exact_paraboloid(lm[i].a, lm[i].b) + en_closed_form_paraboloid(lm[i].a, lm[i].b)
                               : en_closed_form_parabolic_cylinder(lm[i].a, lm[i].b));
        }, 2000));
      }
      if (lm[0].model != StressModel::kOther && lm[1].model != StressModel::kOther)
        ref_us.push_back(time_us([&] {
          for (int i = 0; i < 2; ++i) sink = sink + integrate_local_model(lm[i]).e_n;
        }, 200));
      local_us.push_back(time_us([&] {
        for (int i = 0; i < 2; ++i) {
          const LocalModel m = local_model(c.pads[i].kappa_u, c.pads[i].kappa_v, pad, co);
          sink = sink + local_model_en(m);
        }
      }, 200));
      // The general numeric e_n as the planner computes it: the pad grid on the candidate's
      // bounded surface(s) (contact_from_patches, the area, force, centroid and regions too).
      quad_us.push_back(time_us([&] {
        for (int i = 0; i < 2; ++i)
          sink = sink + contact_from_patches(c.surface_patches, pad_frame(c.X_OG, c.opening, i), pad, co).e_n;
      }, reps));
      mesh_us.push_back(time_us([&] {
        for (int i = 0; i < 2; ++i) sink = sink + contact_from_mesh(mesh, pad_frame(c.X_OG, c.opening, i), pad, co).e_n;
      }, reps));
      std::vector<SoftContact> sc;
      for (const PadResult& p : c.pads) sc.push_back({p.point, p.normal, p.e_n});
      index_us.push_back(time_us([&] { sink = sink + stability_index(sc, r.com, r.rho, 0.5).q; }, reps));
    }
    for (double v : cu) in_plan_us.push_back(v);
    const double mc = median(cold), mk = median(cached), ms = median(cold1), msk = median(cached1);
    cold_all.push_back(mc);
    cached_all.push_back(mk);
    serial_all.push_back(ms);
    serial_cached_all.push_back(msk);
    ratio_all.push_back(ms / mc);
    plan_by.set(name, mc);
    plan_cached_by.set(name, mk);
    serial_by.set(name, ms);
    serial_cached_by.set(name, msk);
    ratio_by.set(name, ms / mc);
    tris.set(name, static_cast<long>(mesh.num_faces()));
    std::printf("%-15s %9zu %10.3f %11.1f %7d %7d %12.2f %10.1f %9.3f %6.2f %11.1f\n", name.c_str(),
                mesh.num_faces(), mc, mk, r.generated, r.valid, median(hf), median(cu), ms, ms / mc, msk);
    const double mp = median(cold_p);
    if (mc > worst_search) { worst_search = mc; worst_search_name = name; }
    if (mp > worst_paper) { worst_paper = mp; worst_paper_name = name; }
    paper_all.push_back(mp);
    sp_ratio_all.push_back(mc / mp);
    paper_by.set(name, mp);
    sp_ratio_by.set(name, mc / mp);
    cands_by.set(name, Json(Json::Object{
                           {"search", Json(Json::Object{{"generated", r.generated}, {"valid", r.valid}})},
                           {"paper", Json(Json::Object{{"generated", rp.generated}, {"valid", rp.valid}})}}));
    char line[256];
    std::snprintf(line, sizeof line, "%-15s %9zu %9.3f %9.3f %6.2f %10d %9d %10d %9d\n", name.c_str(),
                  mesh.num_faces(), mc, mp, mc / mp, r.generated, r.valid, rp.generated, rp.valid);
    paper_rows.push_back(line);
  }
  Json st = Json::object();
  st.set("closed_form", median(closed_us));
  st.set("reference_integral", median(ref_us));
  st.set("local_model", median(local_us));
  st.set("numeric_quadric_grid", median(quad_us));
  st.set("numeric_quadric_grid_in_plan", median(in_plan_us));
  st.set("numeric_mesh", median(mesh_us));
  st.set("index", median(index_us));
  std::printf("\nstability_us per candidate (two pads, medians over the valid candidates, each method timed "
              "alone on the same poses): closed form %.2f (%zu candidates with one), reference integral %.1f, "
              "local model as planned %.1f, grid on the fitted surface(s) %.1f (%d x %d, as planned: the "
              "default method), grid on the mesh %.0f; stability index %.1f\n"
              "  the grid as timed inside the plans (contact_us, %d threads, each candidate once, cache "
              "cold): %.1f\n",
              median(closed_us), closed_us.size(), median(ref_us), median(local_us), median(quad_us),
              PlannerSettings{}.contact_grid, PlannerSettings{}.contact_grid, median(mesh_us),
              median(index_us), threads, median(in_plan_us));
  std::printf("handfit_ms per candidate (median over %zu fits): %.2f\n", handfit_ms.size(), median(handfit_ms));
  std::printf("plan_s (median over objects of the per-object medians): %.3f, worst %.3f; cached %.1f ms\n",
              median(cold_all), *std::max_element(cold_all.begin(), cold_all.end()), median(cached_all));
  out.set("stability_us", st);
  out.set("handfit_ms", median(handfit_ms));
  out.set("plan_s", Json(Json::Object{{"median", median(cold_all)},
                                      {"worst", *std::max_element(cold_all.begin(), cold_all.end())},
                                      {"by_object", plan_by}}));
  out.set("plan_cached_ms", Json(Json::Object{{"median", median(cached_all)}, {"by_object", plan_cached_by}}));
  std::printf("serial (threads=1) baseline, same run: plan_s %.3f, worst %.3f; cached %.1f ms; the default "
              "(%d threads) %.2fx faster (median over objects of serial_s / plan_s)\n",
              median(serial_all), *std::max_element(serial_all.begin(), serial_all.end()),
              median(serial_cached_all), threads, median(ratio_all));
  out.set("plan_serial_s", Json(Json::Object{{"median", median(serial_all)},
                                             {"worst", *std::max_element(serial_all.begin(), serial_all.end())},
                                             {"by_object", serial_by}}));
  out.set("plan_serial_cached_ms", Json(Json::Object{{"median", median(serial_cached_all)},
                                                     {"by_object", serial_cached_by}}));
  out.set("plan_serial_ratio", Json(Json::Object{{"median", median(ratio_all)}, {"by_object", ratio_by}}));
  // The grasp search (the default) against the paper's fixed patterns, the same cold runs.
  std::printf("\nthe grasp search (default, candidates: search) against the paper's fixed patterns "
              "(candidates: paper), same runs, cold, interleaved, %d threads; medians of %d; x = search_s / "
              "paper_s; candidates generated and valid in each mode\n", threads, runs);
  std::printf("%-15s %9s %9s %9s %6s %10s %9s %10s %9s\n", "object", "triangles", "search_s", "paper_s", "x",
              "search_gen", "search_ok", "paper_gen", "paper_ok");
  for (const std::string& row : paper_rows) std::fputs(row.c_str(), stdout);
  std::printf("search plan_s median %.3f, worst %.3f (%s); paper plan_s median %.3f, worst %.3f (%s); "
              "search / paper median %.2fx\n"
              "  target (issue 14): plan_s <= 0.5 s worst with the search on 2 threads: %.3f s on %d threads, %s\n",
              median(cold_all), worst_search, worst_search_name.c_str(), median(paper_all), worst_paper,
              worst_paper_name.c_str(), median(sp_ratio_all), worst_search, threads,
              worst_search <= 0.5 ? "met" : "not met");
  out.set("plan_paper_s", Json(Json::Object{{"median", median(paper_all)}, {"worst", worst_paper},
                                            {"by_object", paper_by}}));
  out.set("plan_search_paper_ratio", Json(Json::Object{{"median", median(sp_ratio_all)}, {"by_object", sp_ratio_by}}));
  out.set("plan_candidates", Json(Json::Object{{"by_object", cands_by}}));
  out.set("plan_threads", threads);
  out.set("plan_triangles", tris);
  out.set("plan_runs", runs);
  return out;
}

Json bench_real(const std::string& models_dir, int runs, bool quick) {
  // The suite in manifest order, read by the one manifest reader (service/bundled.hpp); with
  // --quick a subset of four, one per kind of grasp the suite is there for: a neck (bottle_a), a
  // stem (cocktailGlass), flat faces (medicine_box), a plain cylinder (glass_b).
  const std::string manifest = models_dir + "/real/manifest.json";
  std::vector<BundledObject> suite = bundled_objects(models_dir, "real");
  if (suite.empty()) throw std::runtime_error("real suite: " + manifest + " lists no objects (or is missing)");
  const std::vector<std::string> quick_names = {"real/bottle_a", "real/cocktailGlass", "real/medicine_box",
                                                "real/glass_b"};
  if (quick) {
    std::vector<BundledObject> subset;
    for (const std::string& n : quick_names) {
      const auto it = std::find_if(suite.begin(), suite.end(), [&](const BundledObject& b) { return b.name == n; });
      if (it == suite.end()) throw std::runtime_error("real suite: the --quick subset's " + n + " is not in " + manifest);
      subset.push_back(*it);
    }
    suite = subset;
  }
  // Planned as quadgrasp_plan plans a bundled name: the manifest's scale, up axis and mass, stood
  // on the table, the gripper of models/gripper.json, otherwise the default settings.
  const GripperModel gripper = load_gripper(models_dir + "/gripper.json");
  const int threads = planner_threads(PlannerSettings{}.threads);
  std::string which;
  for (const BundledObject& b : suite) which += (which.empty() ? "" : ", ") + b.name.substr(b.name.find('/') + 1);
  std::printf("\nreal suite (%s: %s; %zu objects%s), loaded as quadgrasp_plan loads real/NAME (the manifest's "
              "scale, up axis and mass; models/gripper.json), default settings (the search, %d threads) and "
              "candidates: paper, cold, interleaved; medians of %d; x = search_s / paper_s; ell ... pro = the "
              "search's valid candidates by kind\n",
              manifest.c_str(), quick ? which.c_str() : "all", suite.size(), quick ? ", the --quick subset" : "",
              threads, runs);
  std::printf("%-22s %9s %9s %9s %6s %5s %5s %5s %5s %5s %5s\n", "object", "triangles", "search_s", "paper_s", "x",
              "ell", "cyl", "hyp", "con", "pla", "pro");
  Json objects = Json::array();
  std::vector<double> search_all, paper_all;
  double worst = -1, worst_le = -1, worst_paper = -1;
  std::string worst_name, worst_le_name;
  constexpr std::size_t kLe = 40000;  // the target: <= 1.0 s worst over meshes up to 40k triangles
  int failed = 0;
  for (const BundledObject& b : suite) {
    const std::string short_name = b.name.substr(b.name.find('/') + 1);
    Json o = Json::object();
    o.set("name", short_name);
    try {
      tools::ObjectInput in = tools::resolve_object(b.name, models_dir, tools::ObjectOptions{});
      const Mesh mesh = tools::load_object(in);
      Planner planner;
      PlanRequest req;
      req.mesh = &mesh;
      req.no_cache = true;
      req.settings.gripper = gripper;
      req.settings.object_mass_kg = in.mass_kg;
      PlanRequest paper = req;
      paper.settings.candidates = CandidateMode::kPaper;
      std::vector<double> ts, tp;
      PlanResult first;  // the search's plan (the same in every run): its valid counts
      for (int i = 0; i < runs; ++i) {
        for (int k = 0; k < 2; ++k) {
          if ((i + k) % 2 == 0) {
            PlanResult r = planner.plan(req);
            ts.push_back(r.total_ms * 1e-3);
            if (i == 0) first = std::move(r);
          } else {
            tp.push_back(planner.plan(paper).total_ms * 1e-3);
          }
        }
      }
      const double ms = median(ts), mp = median(tp);
      search_all.push_back(ms);
      paper_all.push_back(mp);
      if (ms > worst) { worst = ms; worst_name = short_name; }
      if (mesh.num_faces() <= kLe && ms > worst_le) { worst_le = ms; worst_le_name = short_name; }
      worst_paper = std::max(worst_paper, mp);
      Json valid = Json::object();
      for (int t = 1; t <= 6; ++t) valid.set(to_string(static_cast<GraspSurface>(t)), first.valid_by_type[t]);
      o.set("triangles", static_cast<long>(mesh.num_faces()));
      o.set("s", ms);
      o.set("paper_s", mp);
      o.set("valid", valid);
      const auto& v = first.valid_by_type;
      std::printf("%-22s %9zu %9.3f %9.3f %6.2f %5d %5d %5d %5d %5d %5d\n", short_name.c_str(), mesh.num_faces(), ms,
                  mp, ms / mp, v[1], v[2], v[3], v[4], v[5], v[6]);
    } catch (const std::exception& e) {
      // A mesh that does not load or plan is reported and left out of the figures, not hidden.
      ++failed;
      o.set("error", e.what());
      std::printf("%-22s failed: %s\n", short_name.c_str(), e.what());
      std::fprintf(stderr, "quadgrasp_bench: real suite: %s: %s\n", b.name.c_str(), e.what());
    }
    std::fflush(stdout);
    objects.push(o);
  }
  Json out = Json::object();
  if (search_all.empty()) {
    std::printf("real suite: no object planned (%d failed)\n", failed);
    out.set("real_plan_s", Json(Json::Object{{"objects", objects}, {"failed", failed}}));
    return out;
  }
  const std::string failures = failed ? ", " + std::to_string(failed) + " failed (above)" : "";
  std::printf("real_plan_s (search) median %.3f, worst %.3f (%s); paper median %.3f, worst %.3f; %zu planned%s\n",
              median(search_all), worst, worst_name.c_str(), median(paper_all), worst_paper, search_all.size(),
              failures.c_str());
  if (worst_le >= 0)
    std::printf("  target (issue 14): <= 1.0 s worst over the meshes up to 40k triangles: %.3f s (%s), %s\n",
                worst_le, worst_le_name.c_str(), worst_le <= 1.0 ? "met" : "not met");
  else
    std::printf("  target (issue 14): <= 1.0 s worst over the meshes up to 40k triangles: none planned\n");
  out.set("real_plan_s", Json(Json::Object{{"median", median(search_all)},
                                           {"worst", worst},
                                           {"worst_object", worst_name},
                                           {"worst_le_40k", worst_le >= 0 ? Json(worst_le) : Json(nullptr)},
                                           {"worst_le_40k_object", worst_le >= 0 ? Json(worst_le_name) : Json(nullptr)},
                                           {"threads", threads},
                                           {"runs", runs},
                                           {"quick_subset", quick},
                                           {"failed", failed},
                                           {"objects", objects}}));
  out.set("real_plan_paper_s", Json(Json::Object{{"median", median(paper_all)}, {"worst", worst_paper}}));
  return out;
}

}  // namespace quadgrasp::tools
