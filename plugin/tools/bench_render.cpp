// Benchmark of the renderer (stage 11): one snapshot of a planned grasp (render_candidate at
// 640x480, drawn at 2x, plus PNG encoding: what a QG_SNAPSHOT costs the planner), and one
// contact sheet (3 panels of 320x240). Medians over the bundled objects' best grasps.
#include "bench_render.hpp"

#include "clustering/cluster.hpp"
#include "mesh/mesh.hpp"
#include "planner/planner.hpp"
#include "render/render.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>

namespace quadgrasp::tools {

namespace {
double med(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n == 0 ? 0.0 : (n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]));
}
}  // namespace

Json bench_render(const std::string& models_dir, int runs, bool quick) {
  std::vector<std::string> names = {"duck", "pet_bottle_2", "tokkuri"};
  if (quick) names = {"duck"};
  const int reps = std::max(3, 2 * runs);
  std::vector<double> snap_all, sheet_all, context;
  std::printf("\nrenderer (OSMesa llvmpipe; best grasp of each object; medians of %d)\n", reps);
  std::printf("%-15s %10s %14s %14s %12s\n", "object", "triangles", "snapshot_ms", "sheet_ms", "png_kb");
  Renderer big;    // 640 x 480
  RenderOptions so;
  so.width = 320;
  so.height = 240;
  Renderer small(so);
  for (const std::string& name : names) {
    const Mesh mesh = load_mesh(models_dir + "/objects/" + name + ".ply");
    Planner planner;
    PlanRequest req;
    req.mesh = &mesh;
    const PlanResult r = planner.plan(req);
    const PlanCandidate* c = best_constriction(r);
    if (!c) c = best_convex(r);
    if (!c) continue;
    const Cut cut = build_merge_tree(mesh).cut_at_level(c->level);
    const GripperModel& g = req.settings.gripper;
    auto t0 = std::chrono::steady_clock::now();
    big.ensure_context();
    context.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    std::vector<double> snap, sheet;
    std::size_t png_bytes = 0;
    big.render_candidate(mesh, *c, g, name);  // warm-up
    for (int i = 0; i < reps; ++i) {
      t0 = std::chrono::steady_clock::now();
      const Image im = big.render_candidate(mesh, *c, g, name);
      png_bytes = encode_png(im, 6).size();
      snap.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      t0 = std::chrono::steady_clock::now();
      const Image sh = small.contact_sheet(mesh, cut.face_cluster, r, g, name);
      (void)encode_png(sh, 6);
      sheet.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
    snap_all.push_back(med(snap));
    sheet_all.push_back(med(sheet));
    std::printf("%-15s %10zu %14.1f %14.1f %12.0f\n", name.c_str(), mesh.num_faces(), med(snap), med(sheet),
                png_bytes / 1024.0);
  }
  std::printf("render_ms (640x480 grasp snapshot incl. PNG), median over objects: %.1f\n", med(snap_all));
  Json out = Json::object();
  out.set("render_ms", med(snap_all));
  out.set("render_sheet_ms", med(sheet_all));
  out.set("render_context_ms", med(context));
  return out;
}

}  // namespace quadgrasp::tools
