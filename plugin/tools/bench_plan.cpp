// Planner benchmarks (issue 3): stability evaluation per candidate (closed form, numeric on the
// fitted quadric, numeric on the mesh; the stability index), hand fit per candidate, and the
// whole plan of the bundled ~10k-triangle objects, cold (clustering recomputed) and cached, on
// the default threads (plan_s, plan_cached_ms) and serial (threads = 1: plan_serial_s,
// plan_serial_cached_ms, measured interleaved with them; plan_serial_ratio = serial / default).
#include "bench_plan.hpp"

#include "contact/contact.hpp"
#include "contact/stability.hpp"
#include "handfit/handfit.hpp"
#include "mesh/mesh.hpp"
#include "planner/planner.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>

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
    PlanResult r = planner.plan(req);  // warm-up
    std::vector<double> cold, cached, cold1, cached1;
    // Default and serial interleaved, taking turns at going first, so that both meet the same
    // machine.
    // (The default plans' contact_us, the pads' grid as timed inside the plan, are kept.)
    std::vector<double> cu;
    const auto both = [&](bool no_cache, std::vector<double>& def, std::vector<double>& ser, double scale) {
      req.no_cache = serial.no_cache = no_cache;
      for (int i = 0; i < runs; ++i) {
        if (i % 2) ser.push_back(planner.plan(serial).total_ms * scale);
        const PlanResult d = planner.plan(req);
        def.push_back(d.total_ms * scale);
        for (const PlanCandidate& c : d.candidates)
          if (c.contact_us > 0) cu.push_back(c.contact_us);
        if (!(i % 2)) ser.push_back(planner.plan(serial).total_ms * scale);
      }
    };
    both(true, cold, cold1, 1e-3);
    both(false, cached, cached1, 1.0);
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
  out.set("plan_threads", threads);
  out.set("plan_triangles", tris);
  out.set("plan_runs", runs);
  return out;
}

}  // namespace quadgrasp::tools
