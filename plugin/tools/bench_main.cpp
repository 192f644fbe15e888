// quadgrasp_bench: the benchmark table of DESIGN.md section 7 (this issue: clustering).
// Prints one table and, with --json PATH, writes the figures as one JSON object (scripts/bench
// merges them into an existing file so later stages can add theirs). Medians of 5 runs, one
// thread (the planner's whole plans: its default threads, and serial, threads = 1, as the
// baseline of the same run, and the paper's fixed patterns against the default grasp search;
// then the third-party suite models/real: bench_plan.cpp).
//   cluster_s.{1000,10000,100000}   worst over the bench meshes, seconds (build of the merge tree
//                                    plus the cut at 10 mm)
//   cluster_s_by_mesh.<mesh>.<n>    per mesh
//   cluster_peak_mb                 peak resident memory of a process that loads and clusters
//                                    the 100k-triangle mesh (worst mesh), MB
//   cluster_baselines               the same clustering at 1k and 10k (a) with the full eigen-
//                                    solver for every candidate, (b) in strict cost order (no tie
//                                    rules: tie_floor = tie_band = 0)
//   plan_s, plan_cached_ms, plan_serial_s, plan_serial_cached_ms, plan_serial_ratio, plan_paper_s,
//   plan_search_paper_ratio, plan_candidates, stability_us, handfit_ms, plan_threads,
//   plan_triangles, plan_runs        the planner on the nine bundled objects (bench_plan.cpp)
//   real_plan_s, real_plan_paper_s   the planner on models/real (all objects, runs each; --quick:
//                                    four, one run each; --no-real skips it)
#include "clustering/cluster.hpp"
#include "bench_plan.hpp"
#include "bench_render.hpp"
#include "json.hpp"
#include "mesh/mesh.hpp"
#include "testing/shapes.hpp"

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

using namespace quadgrasp;
using tools::Json;

namespace {

Mesh bench_mesh(const std::string& kind, int triangles) {
  const testing::Soup s = kind == "sphere" ? testing::sphere(0.05, triangles)
                                           : testing::flat_bottle(triangles);
  return build_mesh(s.vertices, s.triangles, kind);
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double time_cluster(const Mesh& mesh, const ClusterOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  const MergeTree tree = build_merge_tree(mesh, opt);
  const Cut cut = tree.cut_at_level(0.010);
  const double s = seconds_since(t0);
  if (cut.face_cluster.size() != mesh.num_faces()) std::abort();
  return s;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Peak RSS (MB) of a child process that builds the mesh and clusters it.
double peak_mb(const std::string& kind, int triangles) {
  std::fflush(nullptr);
  const pid_t pid = fork();
  if (pid == 0) {
    const Mesh mesh = bench_mesh(kind, triangles);
    const MergeTree tree = build_merge_tree(mesh);
    _exit(tree.num_steps() > 0 ? 0 : 1);
  }
  int status = 0;
  struct rusage ru {};
  if (wait4(pid, &status, 0, &ru) < 0 || !WIFEXITED(status) || WEXITSTATUS(status) != 0) return -1;
  return ru.ru_maxrss / 1024.0;  // kB -> MB
}

}  // namespace

int main(int argc, char** argv) {
  std::string json_path;
  int runs = 5;
  bool baseline = true;
  bool plan = true, quick = false, real = true;
  std::vector<int> sizes = {1000, 10000, 100000};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--json" && i + 1 < argc) json_path = argv[++i];
    else if (a == "--runs" && i + 1 < argc) runs = std::max(1, std::atoi(argv[++i]));
    else if (a == "--quick") { sizes = {1000, 10000}; runs = 3; quick = true; }
    else if (a == "--no-plan") plan = false;
    else if (a == "--no-real") real = false;
    else if (a == "--no-baseline") baseline = false;
    else if (a == "-h" || a == "--help") {
      std::cout << "usage: quadgrasp_bench [--json PATH] [--runs N] [--quick] [--no-baseline] [--no-plan] "
                   "[--no-real]\n";
      return 0;
    } else {
      std::cerr << "quadgrasp_bench: unknown argument '" << a << "' (try --help)\n";
      return 2;
    }
  }
  const std::vector<std::string> kinds = {"sphere", "flat_bottle"};
  Json by_mesh = Json::object(), worst = Json::object(), tri_counts = Json::object();
  std::printf("%-12s %10s %10s %12s %10s\n", "mesh", "target", "triangles", "cluster_s", "peak_MB");
  double peak_worst = 0;
  std::vector<std::vector<double>> med(kinds.size());
  for (std::size_t k = 0; k < kinds.size(); ++k) {
    Json per = Json::object(), tris = Json::object();
    for (int n : sizes) {
      const Mesh mesh = bench_mesh(kinds[k], n);
      std::vector<double> t;
      time_cluster(mesh, {});  // warm-up, not timed
      for (int r = 0; r < runs; ++r) t.push_back(time_cluster(mesh, {}));
      const double m = median(t);
      med[k].push_back(m);
      const double peak = n >= 100000 ? peak_mb(kinds[k], n) : -1;
      if (peak > peak_worst) peak_worst = peak;
      per.set(std::to_string(n), m);
      tris.set(std::to_string(n), static_cast<long>(mesh.num_faces()));
      std::printf("%-12s %10d %10zu %12.4f %10s\n", kinds[k].c_str(), n, mesh.num_faces(), m,
                  peak > 0 ? std::to_string(static_cast<int>(peak)).c_str() : "-");
    }
    by_mesh.set(kinds[k], per);
    tri_counts.set(kinds[k], tris);
  }
  for (std::size_t i = 0; i < sizes.size(); ++i) {
    double w = 0;
    for (std::size_t k = 0; k < kinds.size(); ++k) w = std::max(w, med[k][i]);
    worst.set(std::to_string(sizes[i]), w);
  }
  // Baselines measured in the same run: the same clustering (1) evaluating every candidate with
  // the full eigen-solver, (2) without the tie rule.
  Json base = Json::object();
  if (baseline) {
    std::printf("\nbaselines (same run): full eigen-solver per candidate; strict order (no tie rules)\n");
    std::printf("%-12s %10s %12s %12s %8s %12s %8s\n", "mesh", "triangles", "cluster_s",
                "full_solv_s", "speedup", "strict_s", "ratio");
    ClusterOptions full, none;
    full.full_solver = true;
    none.tie_floor = 0.0;
    none.tie_band = 0.0;
    for (const std::string& kind : kinds) {
      Json per = Json::object();
      for (std::size_t i = 0; i < sizes.size() && sizes[i] <= 10000; ++i) {
        const Mesh mesh = bench_mesh(kind, sizes[i]);
        std::vector<double> tf, tn, tq;
        for (int r = 0; r < runs; ++r) {
          tq.push_back(time_cluster(mesh, {}));
          tf.push_back(time_cluster(mesh, full));
          tn.push_back(time_cluster(mesh, none));
        }
        const double q = median(tq), f = median(tf), n = median(tn);
        std::printf("%-12s %10zu %12.4f %12.4f %8.2f %12.4f %8.2f\n", kind.c_str(), mesh.num_faces(),
                    q, f, f / q, n, n / q);
        per.set(std::to_string(sizes[i]),
                Json(Json::Object{{"cluster_s", q}, {"full_solver_s", f}, {"speedup_vs_full_solver", f / q},
                                  {"strict_order_s", n}, {"ratio_strict_order", n / q}}));
      }
      base.set(kind, per);
    }
  }
  if (peak_worst > 0) std::printf("\ncluster_peak_mb (100k, worst mesh): %.0f\n", peak_worst);
  Json planner_keys = Json::object();
  try {
    if (plan) planner_keys.merge(tools::bench_planner(QG_MODELS_DIR, runs, quick));
    if (plan && real) planner_keys.merge(tools::bench_real(QG_MODELS_DIR, quick ? 1 : runs, quick));
  } catch (const std::exception& e) {
    std::cerr << "quadgrasp_bench: " << e.what() << "\n";
    return 1;
  }
  const Json render_keys = tools::bench_render(QG_MODELS_DIR, runs, quick);
  if (!json_path.empty()) {
    // This program writes its own keys only; scripts/bench merges them into an existing file so
    // that the keys of other stages' benchmarks are kept.
    Json out = Json::object();
    out.set("cluster_s", worst);
    out.set("cluster_s_by_mesh", by_mesh);
    out.set("cluster_triangles", tri_counts);
    if (peak_worst > 0) out.set("cluster_peak_mb", peak_worst);
    out.set("cluster_runs", runs);
    if (baseline) out.set("cluster_baselines", base);
    if (plan) out.merge(planner_keys);
    out.merge(render_keys);
    std::ofstream f(json_path);
    if (!(f << out.dump())) {
      std::cerr << "quadgrasp_bench: cannot write " << json_path << "\n";
      return 1;
    }
  }
  return 0;
}
