// Timing loop for stage 6 (not a test): checks per second on a bundled ~10k-triangle object.
// Usage: collision_bench [mesh.ply]   (default models/objects/tokkuri.ply)
#include "collision/collision.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

using namespace quadgrasp;
using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
  const std::string path =
      argc > 1 ? argv[1] : std::string(QG_SOURCE_DIR) + "/models/objects/tokkuri.ply";
  const Mesh mesh = load_mesh(path);
  const GripperModel g = default_gripper();
  const auto t0 = Clock::now();
  const CollisionScene scene(mesh, SupportPlane{Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ()});
  const double build_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  std::printf("%s: %zu triangles, scene build %.2f ms\n", path.c_str(), mesh.num_faces(), build_ms);

  // Candidates round the object's axis at several heights, approaching horizontally towards the
  // axis; the target is the faces within 25 mm of the grasp height on the closing axis' sides.
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> ang(0, 2 * M_PI), hz(0.3, 0.9);
  const double zmax = mesh.report.bbox_max.z();
  struct Cand {
    Eigen::Isometry3d X_OG;
    double opening;
    std::vector<int> target;
  };
  std::vector<Cand> cands;
  double z = 0;
  for (int i = 0; i < 200; ++i) {
    const double a = ang(rng);
    if (i % 10 == 0) z = hz(rng) * zmax;  // 20 target sets (heights), 10 approaches each
    const Eigen::Vector3d approach(std::cos(a), std::sin(a), 0), closing(-std::sin(a), std::cos(a), 0);
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.linear().col(0) = closing.cross(approach);
    X.linear().col(1) = closing;
    X.linear().col(2) = approach;
    X.translation() = Eigen::Vector3d(0, 0, z);
    double r = 0;  // section radius along the closing axis, from the vertices near z
    for (const auto& v : mesh.vertices)
      if (std::abs(v.z() - z) < 0.002) r = std::max(r, std::abs(v.dot(closing)));
    Cand c{X, std::clamp(2 * r - 0.004, 0.0, g.stroke.max_opening_m), {}};
    // The target: the band of faces within 20 mm of the grasp height (a cluster-like patch).
    for (int f = 0; f < static_cast<int>(mesh.num_faces()); ++f) {
      const auto& t = mesh.triangles[f];
      const Eigen::Vector3d m = (mesh.vertices[t[0]] + mesh.vertices[t[1]] + mesh.vertices[t[2]]) / 3;
      if (std::abs(m.z() - z) < 0.02) c.target.push_back(f);
    }
    cands.push_back(std::move(c));
  }
  auto run = [&](const char* label, const CollisionRequest& req, bool clear_each, int reps) {
    int colliding = 0;
    const auto s = Clock::now();
    for (int k = 0; k < reps; ++k)
      for (const Cand& c : cands) {
        if (clear_each) scene.clear_cache();
        colliding += scene.check(g, c.X_OG, c.opening, c.target, req).collides;
      }
    const double us =
        std::chrono::duration<double, std::micro>(Clock::now() - s).count() / (reps * cands.size());
    std::printf("%-48s %9.1f us/check  (%d of %zu collide)\n", label, us, colliding / reps,
                cands.size());
  };
  CollisionRequest plain;
  plain.pad_allowance_m = 0.0025;
  run("boolean, final pose", plain, false, 5);
  for (int part = 0; part < 3; ++part) {
    CollisionRequest only = plain;
    only.check_palm = part == 0;
    only.check_fingers = part == 1;
    only.check_pads = part == 2;
    run(part == 0 ? "  palm only" : part == 1 ? "  fingers only" : "  pads only", only, false, 5);
  }
  CollisionRequest appr = plain;
  appr.check_approach = true;
  run("boolean + approach (exact sweep)", appr, false, 5);
  appr.approach_steps = 10;
  run("boolean + approach (10 steps)", appr, false, 2);
  CollisionRequest clr = plain;
  clr.compute_clearance = true;
  run("clearance, new target set (complement build)", clr, true, 1);
  run("clearance, cached target set", clr, false, 5);
  run("boolean, final pose, complement cached", plain, false, 5);
  CollisionRequest appr2 = plain;
  appr2.check_approach = true;
  run("boolean + approach (exact), complement cached", appr2, false, 5);
  clr.check_approach = true;
  run("clearance + approach (exact), cached", clr, false, 5);
  return 0;
}
