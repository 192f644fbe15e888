#include "planner/planner.hpp"

#include "clustering/approximate.hpp"
#include "clustering/cluster.hpp"
#include "collision/collision.hpp"
#include "contact/stability.hpp"
#include "handfit/handfit.hpp"
#include "quadric/moments.hpp"
#include "surfaces/planar.hpp"
#include "surfaces/profile.hpp"
#include "surfaces/surfaces.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <deque>
#include <exception>
#include <list>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <system_error>
#include <thread>
#include <tuple>

namespace quadgrasp {

const char* to_string(CandidateStatus s) {
  switch (s) {
    case CandidateStatus::kValid: return "valid";
    case CandidateStatus::kCollision: return "collision";
    case CandidateStatus::kUnreachable: return "unreachable";
    case CandidateStatus::kStroke: return "stroke";
    case CandidateStatus::kNoContact: return "no_contact";
    case CandidateStatus::kUnstable: return "unstable";
    case CandidateStatus::kHandFit: return "handfit";
    case CandidateStatus::kOther: return "other";
  }
  return "unknown";
}

const char* to_string(CandidateMode m) { return m == CandidateMode::kPaper ? "paper" : "search"; }

const char* to_string(PlanStatus s) {
  switch (s) {
    case PlanStatus::kOk: return "ok";
    case PlanStatus::kNoUsableSurface: return "no_usable_surface";
    case PlanStatus::kNoValidCandidate: return "no_valid_candidate";
  }
  return "unknown";
}

const PlanCandidate* PlanResult::best(GraspSurface s) const {
  for (const PlanCandidate& c : candidates)
    if (c.status == CandidateStatus::kValid && c.surface == s) return &c;  // sorted by rank
  return nullptr;
}

namespace {

using Clock = std::chrono::steady_clock;

constexpr double kGravity = 9.81;  // m/s^2, as the simulator's sim/config/physics.json

std::string num(double v, int precision = 4) {
  std::ostringstream o;
  o.precision(precision);
  o << v;
  return o.str();
}

bool finite_positive(double v) { return std::isfinite(v) && v > 0; }

void require(bool ok, const std::string& field, double value, const std::string& rule) {
  if (!ok) throw PlanError("planner settings: " + field + " " + rule + ", got " + num(value));
}

}  // namespace

void PlannerSettings::validate() const {
  if (error_levels.empty()) throw PlanError("planner settings: error_levels is empty");
  if (error_levels.size() > 16)
    throw PlanError("planner settings: at most 16 error_levels, got " + std::to_string(error_levels.size()));
  for (double l : error_levels)
    require(finite_positive(l) && l <= 0.1, "error_levels", l, "must be in (0, 0.1] m");
  require(finite_positive(pad_depth) && pad_depth <= 0.02, "pad_depth", pad_depth, "must be in (0, 0.02] m");
  require(std::isfinite(friction_mu) && friction_mu >= 0 && friction_mu <= 5, "friction_mu", friction_mu,
          "must be in [0, 5]");
  require(finite_positive(grip_force) && grip_force <= 1e4, "grip_force", grip_force, "must be in (0, 1e4] N");
  require(std::isfinite(object_mass_kg) && object_mass_kg >= 0, "object_mass_kg", object_mass_kg,
          "must be finite and >= 0 kg (0 = no lift check)");
  require(candidates == CandidateMode::kSearch || candidates == CandidateMode::kPaper, "candidates",
          static_cast<int>(candidates), "must be 0 (search) or 1 (paper)");
  require(search_angles >= 4 && search_angles <= 32 && search_angles % 4 == 0, "search_angles", search_angles,
          "must be a multiple of 4 in 4..32");
  require(search_fits >= 1 && search_fits <= 1000, "search_fits", search_fits, "must be in 1..1000");
  require(static_cast<int>(stress_method) >= 0 && static_cast<int>(stress_method) <= 3, "stress_method",
          static_cast<int>(stress_method), "must be 0..3");
  require(finite_positive(approach_margin) && approach_margin <= 0.05, "approach_margin", approach_margin,
          "must be in (0, 0.05] m");
  require(contact_grid >= 4 && contact_grid <= 256, "contact_grid", contact_grid, "must be in 4..256");
  require(handfit_grid >= 2 && handfit_grid <= 64, "handfit_grid", handfit_grid, "must be in 2..64");
  require(handfit_max_evaluations >= 1 && handfit_max_evaluations <= 10000, "handfit_max_evaluations",
          handfit_max_evaluations, "must be in 1..10000");
  require(finite_positive(handfit_tolerance), "handfit_tolerance", handfit_tolerance, "must be > 0");
  require(max_candidates >= 0, "max_candidates", max_candidates, "must be >= 0");
  require(surface_types >= 0 && surface_types < 128, "surface_types", surface_types,
          "must be a bitmask of 1 << 1..6");
  require(threads >= 0 && threads <= 64, "threads", threads, "must be in 0..64 (0 = one per core, at most 8)");
  if (!X_WO.matrix().allFinite()) throw PlanError("planner settings: the placement X_WO is not finite");
  const Eigen::Matrix3d R = X_WO.linear();
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-6 || R.determinant() < 0)
    throw PlanError("planner settings: the placement rotation is not a rotation");
  require(std::isfinite(support_plane_height), "support_plane_height", support_plane_height, "must be finite");
  try {
    gripper.validate("planner settings: gripper");
  } catch (const GripperError& e) {
    throw PlanError(e.what());
  }
  try {
    validate_arm(arm);
  } catch (const std::exception& e) {
    throw PlanError(std::string("planner settings: arm: ") + e.what());
  }
}

int planner_threads(int setting) {
  if (setting > 0) return setting;
  return static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1u, 8u));
}

namespace {

// Everything per mesh that does not depend on the settings: the merge tree (the expensive
// part), the cuts per level, the centre of mass and the collision scene.
struct ObjectData {
  std::string hash;
  MergeTree tree;
  std::map<double, Approximation> approx;
  std::map<double, SurfaceSet> surfaces;
  std::vector<PlanarRegion> planar;  // the flat regions (surfaces/planar.hpp)
  Eigen::Vector3d com = Eigen::Vector3d::Zero();
  double rho = 0.0;
  std::unique_ptr<CollisionScene> scene;
};

// The gripper's boxes against a half-space (the table: solid where (x - p).n < 0): smallest
// signed distance of any box corner from the plane, over the given parts.
double plane_clearance(const GripperModel& g, const Eigen::Isometry3d& X_OG, double opening,
                       const Eigen::Vector3d& p, const Eigen::Vector3d& n) {
  double best = INFINITY;
  for (const GripperBox& b : gripper_boxes(g, opening)) {
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector3d c((k & 1 ? 0.5 : -0.5) * b.size.x(), (k & 2 ? 0.5 : -0.5) * b.size.y(),
                              (k & 4 ? 0.5 : -0.5) * b.size.z());
      best = std::min(best, (X_OG * (b.X_GB * c) - p).dot(n));
    }
  }
  return best;
}

// Normal curvature of a quadric surface at p along unit tangent t, positive when convex
// towards the pad whose inward normal is n.
double normal_curvature(const Quadric& q, const Eigen::Vector3d& p, const Eigen::Vector3d& t,
                        const Eigen::Vector3d& n) {
  const double den = q.gradient(p).dot(-n);
  if (std::abs(den) < 1e-300) return 0.0;
  return 2.0 * t.dot(q.A * t) / den;
}

// The bounded surface of a cluster as a contact patch: its extent along the canonical axes,
// grown by `tol`.
QuadricPatch patch_of(const BoundedSurface& s, const Quadric& q, double tol) {
  QuadricPatch p;
  p.quadric = q;
  p.center = s.form.center;
  p.axes = s.form.axes;
  p.lo = s.lo - Eigen::Vector3d::Constant(tol);
  p.hi = s.hi + Eigen::Vector3d::Constant(tol);
  return p;
}

struct Work {
  Candidate cand;
  double level;
};

struct Exclusion {
  CandidateStatus status;
  std::string reason;
};

// The same key for a candidate and its finger-swapped twin (closing direction reversed).
std::string twin_key(const Candidate& c, double level) {
  std::ostringstream k;
  k << static_cast<int>(c.surface) << ':' << level;
  for (int n : c.nodes) k << ':' << n;
  k << ':' << c.planar_pair << ':' << c.profile;
  const Eigen::Vector3d p = c.X_OG.translation(), a = c.X_OG.linear().col(2);
  Eigen::Vector3d y = c.X_OG.linear().col(1);
  for (int i = 0; i < 3; ++i) {
    if (std::abs(y(i)) > 1e-9) {
      if (y(i) < 0) y = -y;
      break;
    }
  }
  for (int i = 0; i < 3; ++i) k << ':' << std::llround(p(i) * 1e8);
  for (int i = 0; i < 3; ++i) k << ':' << std::llround(a(i) * 1e8) << ':' << std::llround(y(i) * 1e8);
  return k.str();
}

// f(i) for every i in [0, n) on up to `threads` threads, the calling one among them; the
// indices are handed out one at a time in increasing order. f must not throw. A thread that
// cannot be started is done without (the others, at least the caller, take its share).
template <class F>
void parallel_for(int threads, std::size_t n, const F& f) {
  const std::size_t t = std::min(static_cast<std::size_t>(std::max(threads, 1)), n);
  if (t <= 1) {
    for (std::size_t i = 0; i < n; ++i) f(i);
    return;
  }
  std::atomic<std::size_t> next{0};
  const auto run = [&] {
    for (std::size_t i; (i = next.fetch_add(1, std::memory_order_relaxed)) < n;) f(i);
  };
  std::vector<std::thread> pool;
  pool.reserve(t - 1);
  for (std::size_t k = 1; k < t; ++k) {
    try {
      pool.emplace_back(run);
    } catch (...) {  // std::system_error: no more threads now
      break;
    }
  }
  run();
  for (std::thread& th : pool) th.join();
}

// A thread joined when it goes.
struct Joiner {
  std::thread t;
  Joiner() = default;
  Joiner(const Joiner&) = delete;
  Joiner& operator=(const Joiner&) = delete;
  ~Joiner() {
    if (t.joinable()) t.join();
  }
};

// One candidate on its way through the checks (Planner::plan): written by one thread at a
// time, read by the next phase after the threads have joined.
struct Item {
  PlanCandidate pc;
  std::optional<Exclusion> ex;       // the exclusion, once one check fails
  bool fit = false;                  // passed the checks before the hand fit
  std::string tkey;                  // its twin key (when `fit`)
  std::size_t primary = 0;           // the item whose hand fit it has (itself for a primary)
  bool has_twins = false;
  bool search = false;               // a search candidate (not one of the paper's patterns)
  bool probed = false;               // passed the checks up to the first-touch probe
  double proxy = 0.0;                // e_n sum of the first-touch probe at the generated pose, m
  std::optional<Exclusion> fit_ex;   // a primary's hand fit, contact and stability verdict
  PlanCandidate fitted;              // a primary with twins: its candidate as fitted
  // The object model the pads press on.
  bool two = false;                  // a constriction: two quadrics cut by a plane
  const Quadric* q1 = nullptr;       // the (first) target cluster's quadric
  Constriction cons;
  std::vector<QuadricPatch> patches;
  const std::vector<int>* target = nullptr;  // the target patch's faces (sorted)
  double ms_collision = 0, ms_contact = 0, ms_handfit = 0, ms_reach = 0;
  std::exception_ptr error;          // raised while evaluating it
};

// A width-profile constriction as the pads see it: on each side of the plane through the grasp
// point across the closing axis, the quadric fitted (Taubin) to the faces near the extreme
// section point, bounded by their extent; and those faces (the target).
struct ProfileTarget {
  Constriction cons;
  std::vector<QuadricPatch> patches;
  std::vector<int> faces;  // sorted
};

// The faces within the pad's half-diagonal (and the pad depth) of each extreme point, on its
// side; false when a side has too few faces for a fit.
bool profile_target(const Mesh& mesh, const ProfileConstriction& pc, double pad_w, double pad_l, ProfileTarget& t) {
  const Eigen::Vector3d mid = 0.5 * (pc.point0 + pc.point1);
  const double r = 0.5 * std::hypot(pad_w, pad_l) + 0.004;
  Quadric q[2];
  t.patches.assign(2, QuadricPatch{});
  for (int side = 0; side < 2; ++side) {
    const Eigen::Vector3d& p = side == 0 ? pc.point0 : pc.point1;
    const double sgn = side == 0 ? -1.0 : 1.0;
    Moments m;
    bool any = false;
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = Eigen::Vector3d::Constant(-INFINITY);
    int count = 0;
    for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
      const auto& tri = mesh.triangles[f];
      const Eigen::Vector3d c = (mesh.vertices[tri[0]] + mesh.vertices[tri[1]] + mesh.vertices[tri[2]]) / 3.0;
      if ((c - p).norm() > r || sgn * pc.closing.dot(c - mid) <= 0 || !(mesh.face_areas[f] > 0)) continue;
      const Moments mt = Moments::triangle(mesh.vertices[tri[0]], mesh.vertices[tri[1]], mesh.vertices[tri[2]]);
      m = any ? merge_about_first(m, mt) : mt;
      any = true;
      ++count;
      t.faces.push_back(static_cast<int>(f));
      for (int k = 0; k < 3; ++k) {
        lo = lo.cwiseMin(mesh.vertices[tri[k]] - p);
        hi = hi.cwiseMax(mesh.vertices[tri[k]] - p);
      }
    }
    if (count < 6) return false;
    const FitResult fit = fit_taubin(m);
    if (!fit.ok) return false;
    q[side] = fit.quadric;
    QuadricPatch& patch = t.patches[side];
    patch.quadric = fit.quadric;
    patch.center = p;
    patch.lo = lo - Eigen::Vector3d::Constant(0.002);
    patch.hi = hi + Eigen::Vector3d::Constant(0.002);
    patch.has_plane = true;
    patch.plane_point = mid;
    patch.plane_normal = -sgn * pc.closing;
  }
  t.cons.first = q[0];
  t.cons.second = q[1];
  t.cons.plane_point = mid;
  t.cons.plane_normal = pc.closing;
  std::sort(t.faces.begin(), t.faces.end());
  return true;
}

// The faces of one (level, clusters) target, built once by the first candidate that needs them.
struct TargetSlot {
  std::once_flag once;
  std::vector<int> faces;
};

}  // namespace

struct Planner::Impl {
  std::list<std::shared_ptr<ObjectData>> lru;  // most recent first
  std::size_t capacity = 8;

  std::shared_ptr<ObjectData> find(const std::string& hash) {
    for (auto it = lru.begin(); it != lru.end(); ++it)
      if ((*it)->hash == hash) {
        auto d = *it;
        lru.erase(it);
        lru.push_front(d);
        return d;
      }
    return nullptr;
  }
  void insert(std::shared_ptr<ObjectData> d) {
    lru.remove_if([&](const std::shared_ptr<ObjectData>& e) { return e->hash == d->hash; });
    lru.push_front(std::move(d));
    while (lru.size() > capacity) lru.pop_back();
  }
};

Planner::Planner() : impl_(std::make_unique<Impl>()) {}
Planner::~Planner() = default;
std::size_t Planner::cache_size() const { return impl_->lru.size(); }
void Planner::clear_cache() { impl_->lru.clear(); }
void Planner::set_cache_capacity(std::size_t n) {
  impl_->capacity = std::max<std::size_t>(1, n);
  while (impl_->lru.size() > impl_->capacity) impl_->lru.pop_back();
}

PlanResult Planner::plan(const PlanRequest& request) {
  const auto t_start = Clock::now();
  auto t_stage = t_start;
  PlanResult res;
  auto stage_done = [&](const char* name) {
    const auto now = Clock::now();
    res.stage_names.push_back(name);
    res.stage_ms.push_back(std::chrono::duration<double, std::milli>(now - t_stage).count());
    t_stage = now;
  };
  if (!request.mesh) throw PlanError("plan request: no mesh");
  const Mesh& mesh = *request.mesh;
  if (mesh.num_faces() == 0) throw PlanError("plan request: the mesh is empty");
  const PlannerSettings& S = request.settings;
  S.validate();
  const GripperModel& G = S.gripper;
  const PadSpec pad{G.pad.width_m, G.pad.length_m};

  // ---- clustering (cached per mesh hash) ----
  res.mesh_hash = mesh_hash(mesh);
  std::shared_ptr<ObjectData> obj = request.no_cache ? nullptr : impl_->find(res.mesh_hash);
  res.cached = obj != nullptr;
  if (!obj) {
    obj = std::make_shared<ObjectData>();
    obj->hash = res.mesh_hash;
    // The collision scene does not need the merge tree: with threads it is built beside it
    // ("collision_scene" is then the wait for it after the tree).
    std::unique_ptr<CollisionScene> scene;
    std::exception_ptr scene_error;
    const auto build_scene = [&] {
      try {
        scene = std::make_unique<CollisionScene>(mesh);
      } catch (...) {
        scene_error = std::current_exception();
      }
    };
    Joiner scene_thread;  // joined before `scene` goes, also when the tree throws
    if (planner_threads(S.threads) > 1) {
      try {
        scene_thread.t = std::thread(build_scene);
      } catch (...) {  // no thread: built after the tree
      }
    }
    obj->tree = build_merge_tree(mesh);
    obj->com = center_of_mass(mesh);
    obj->planar = find_planar_regions(mesh);
    for (const auto& v : mesh.vertices) obj->rho = std::max(obj->rho, (v - obj->com).norm());
    stage_done("clustering");
    if (scene_thread.t.joinable())
      scene_thread.t.join();
    else
      build_scene();
    if (scene_error) std::rethrow_exception(scene_error);
    obj->scene = std::move(scene);
    impl_->insert(obj);
    stage_done("collision_scene");
  } else {
    stage_done("clustering");
    stage_done("collision_scene");
  }
  res.com = obj->com;
  res.rho = obj->rho;

  std::vector<double> levels = S.error_levels;
  std::sort(levels.begin(), levels.end());
  levels.erase(std::unique(levels.begin(), levels.end()), levels.end());
  res.error_levels = levels;
  for (double l : levels) {
    if (!obj->approx.count(l)) {
      obj->approx.emplace(l, approximate(mesh, obj->tree, l));
      SurfaceOptions so;
      so.finger_width = G.pad.width_m;
      obj->surfaces.emplace(l, bound_surfaces(mesh, obj->approx.at(l), so));
    }
    res.clusters_per_level.push_back(static_cast<int>(obj->approx.at(l).clusters.size()));
  }
  stage_done("surfaces");

  // Support plane in O.
  const Eigen::Isometry3d X_OW = S.X_WO.inverse();
  const Eigen::Vector3d plane_p = X_OW * Eigen::Vector3d(0, 0, S.support_plane_height);
  const Eigen::Vector3d plane_n = X_OW.linear() * Eigen::Vector3d::UnitZ();

  // ---- candidates, each surface once (the finest level it appears at) ----
  std::vector<Work> work;
  {
    std::set<std::vector<int>> seen;  // (surface type, pattern, nodes...)
    CandidateOptions co;
    co.search = S.candidates == CandidateMode::kSearch;
    co.angles = S.search_angles;
    co.pad_width = G.pad.width_m;
    for (double l : levels) {
      for (Candidate& c : generate_candidates(obj->surfaces.at(l), co)) {
        std::vector<int> key{static_cast<int>(c.surface), c.pattern};
        key.insert(key.end(), c.nodes.begin(), c.nodes.end());
        if (!seen.insert(key).second) continue;
        if (S.surface_types && !(S.surface_types & (1 << static_cast<int>(c.surface)))) continue;
        work.push_back({std::move(c), l});
      }
    }
  }
  // Planar pairs (not a clustering level: level 0), after the quadric surfaces.
  std::vector<PlanarPair> planar_pairs;
  if (S.candidates == CandidateMode::kSearch &&
      (!S.surface_types || (S.surface_types & (1 << static_cast<int>(GraspSurface::kPlanar))))) {
    planar_pairs = find_planar_pairs(mesh, obj->planar, G.stroke.max_opening_m);
    PlanarCandidateOptions po;
    po.pad_width = G.pad.width_m;
    po.pad_length = G.pad.length_m;
    po.spacing = 0.5 * G.pad.width_m;
    po.min_separation = G.pad.length_m;
    for (Candidate& c : generate_planar_candidates(planar_pairs, po)) work.push_back({std::move(c), 0.0});
  }
  // Constrictions from the width profile along the vertical (not a clustering level: level 0),
  // each with a local quadric fitted on either side where the pads touch.
  std::vector<ProfileTarget> profile_targets;
  if (S.candidates == CandidateMode::kSearch &&
      (!S.surface_types || (S.surface_types & (1 << static_cast<int>(GraspSurface::kProfile))))) {
    ProfileOptions po;
    po.max_width = G.stroke.max_opening_m - 2 * S.approach_margin;
    std::vector<ProfileConstriction> found = find_profile_constrictions(mesh, plane_n, po), kept;
    for (const ProfileConstriction& pc : found) {
      ProfileTarget t;
      if (!profile_target(mesh, pc, G.pad.width_m, G.pad.length_m, t)) continue;
      profile_targets.push_back(std::move(t));
      kept.push_back(pc);
    }
    for (Candidate& c : generate_profile_candidates(kept, S.search_angles)) work.push_back({std::move(c), 0.0});
  }
  stage_done("candidates");
  if (work.empty()) {
    res.status = PlanStatus::kNoUsableSurface;
    std::ostringstream m;
    m << "no ellipsoid, elliptic cylinder, one-sheet hyperboloid or constriction among the clusters at";
    for (std::size_t i = 0; i < levels.size(); ++i)
      m << (i ? ", " : " ") << num(levels[i] * 1e3) << " mm (" << res.clusters_per_level[i] << " clusters)";
    res.message = m.str();
    res.total_ms = std::chrono::duration<double, std::milli>(Clock::now() - t_start).count();
    return res;
  }


  auto since = [](Clock::time_point t) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
  };

  // Per-plan constants of the checks below.
  ContactOptions fit_opts;  // the pads during the first-touch probe and the hand fit
  fit_opts.depth = S.pad_depth;
  fit_opts.stiffness = G.pad.stiffness_pa_per_m;
  fit_opts.grid = S.handfit_grid;
  HandFitOptions hopt;
  hopt.max_evaluations = S.handfit_max_evaluations;
  hopt.depth_tolerance = S.handfit_tolerance;
  hopt.stroke_min = G.stroke.min_opening_m;
  hopt.stroke_max = G.stroke.max_opening_m;
  hopt.depth = S.pad_depth;
  hopt.stiffness = G.pad.stiffness_pa_per_m;
  hopt.clearance_lever = 0.0;
  for (const GripperBox& b : gripper_boxes(G, G.stroke.max_opening_m))
    if (b.part == "palm" || b.part == "finger0" || b.part == "finger1")
      hopt.clearance_lever = std::max(hopt.clearance_lever, b.X_GB.translation().norm() + 0.5 * b.size.norm());
  CollisionRequest creq;            // the hand fit's clearance
  creq.check_pads = false;          // pads press into the target by design
  creq.compute_clearance = true;
  const std::vector<int> none;      // the rigid parts may touch nothing, the target included

  // The candidates are evaluated in phases, each phase's items on `threads` threads; an item
  // only writes its own Item, and reads the shared object data (mesh, cuts, collision scene),
  // which nothing writes during the loop. The result is the same as evaluating the candidates
  // one after the other in generation order, for any number of threads:
  //   1. (parallel) per candidate the checks before the hand fit: stroke, support plane on the
  //      approach, first touch, collision at the approach opening;
  //   2. (serial) among those that pass, in generation order, the first of each twin key is
  //      the primary: it computes the hand fit, contact and stability; the later ones with the
  //      same key (its finger-swapped twins) mirror them;
  //   3. (parallel) the primaries' hand fit, contact and stability, then their final checks
  //      (collision at the fitted pose, mesh gap, reach);
  //   4. (parallel) the twins: the primary's fit mirrored, then their own final checks;
  //   5. (serial) the candidates in generation order with the counters.
  // An exception (bad input deep in a stage) is rethrown from the first candidate, in
  // generation order, that raised one: the one the serial loop would have stopped at.
  const int threads = planner_threads(S.threads);
  const std::size_t n = work.size();
  std::vector<Item> items(n);

  // The target patch (the faces the pads may touch) of each (level, clusters), built once, by
  // whichever candidate needs it first.
  std::deque<TargetSlot> target_slots;
  std::vector<std::size_t> slot_of(n);
  {
    std::map<std::tuple<double, std::vector<int>, int>, std::size_t> slots;
    for (std::size_t i = 0; i < n; ++i) {
      auto [at, inserted] =
          slots.emplace(std::make_tuple(work[i].level, work[i].cand.clusters, work[i].cand.profile), target_slots.size());
      if (inserted) target_slots.emplace_back();
      slot_of[i] = at->second;
    }
  }
  const auto target_of = [&](std::size_t i) -> const std::vector<int>& {
    TargetSlot& s = target_slots[slot_of[i]];
    std::call_once(s.once, [&] {
      if (work[i].cand.surface == GraspSurface::kPlanar) {
        for (int k : work[i].cand.clusters)
          s.faces.insert(s.faces.end(), obj->planar[k].faces.begin(), obj->planar[k].faces.end());
      } else if (work[i].cand.surface == GraspSurface::kProfile) {
        s.faces = profile_targets[work[i].cand.profile].faces;
      } else {
        const Approximation& ap = obj->approx.at(work[i].level);
        for (int k : work[i].cand.clusters)
          s.faces.insert(s.faces.end(), ap.clusters[k].faces.begin(), ap.clusters[k].faces.end());
      }
      std::sort(s.faces.begin(), s.faces.end());
    });
    return s.faces;
  };

  // The surface (quadric) of the target at a point: for a constriction, the one on the point's
  // side of the cutting plane.
  const auto quadric_at = [](const Item& it, const Eigen::Vector3d& p) -> const Quadric& {
    return !it.two || it.cons.plane_normal.dot(p - it.cons.plane_point) <= 0 ? (it.two ? it.cons.first : *it.q1)
                                                                             : it.cons.second;
  };
  // The pads press on the target's bounded surface(s).
  const auto press_with = [&pad](const Item& it, const PadFrame& f, const ContactOptions& co) {
    return contact_from_patches(it.patches, f, pad, co);
  };

  // The gripper against the object (Fig. 3): the rigid parts (palm, fingers) against all of
  // it, the pads against everything but the target patch (their contact faces set back by
  // `allowance`); with `approach`, along the approach path too.
  const auto gripper_hits = [&](const Eigen::Isometry3d& X, double opening, double allowance, bool approach,
                                const std::vector<int>& target) {
    CollisionRequest rigid;
    rigid.check_pads = false;
    rigid.check_approach = approach;
    CollisionResult r = obj->scene->check(G, X, opening, none, rigid);
    CollisionRequest pads;
    pads.check_palm = pads.check_fingers = false;
    pads.pad_allowance_m = allowance;
    pads.check_approach = approach;
    const CollisionResult rp = obj->scene->check(G, X, opening, target, pads);
    if (!r.collides && rp.collides) r.part = rp.part;
    r.flags |= rp.flags;
    r.collides = r.collides || rp.collides;
    r.object_triangles_hit += rp.object_triangles_hit;
    return r;
  };

  // Collision at the approach opening, and along the approach path (the last check before the
  // hand fit; for a search candidate only once it is among its surface's best by the probe).
  const auto approach_check = [&](std::size_t i, Item& it) {
    PlanCandidate& pc = it.pc;
    const auto exclude = [&it](CandidateStatus s, std::string why) { it.ex = Exclusion{s, std::move(why)}; };
    it.target = &target_of(i);
    const auto t0 = Clock::now();
    {
      const CollisionResult cr = gripper_hits(pc.X_OG, pc.opening, 0.0, true, *it.target);
      it.ms_collision += since(t0);
      if (cr.collides) {
        pc.collision_flags |= cr.flags;
        exclude(CandidateStatus::kCollision, cr.part.empty() ? std::string("gripper collides")
                                                              : "the " + cr.part + " hits the object " +
                                                                    ((cr.flags & 4) && !(cr.flags & 1)
                                                                         ? "on the approach path"
                                                                         : "outside the target surface"));
        return;
      }
    }
    it.fit = true;
  };

  // ---- phase 1: the checks before the hand fit ----
  const auto precheck = [&](std::size_t i, Item& it) {
    const Work& w = work[i];
    const Candidate& c = w.cand;
    PlanCandidate& pc = it.pc;
    pc.id = static_cast<int>(i) + 1;
    pc.surface = c.surface;
    pc.pattern = c.pattern;
    pc.clusters = c.clusters;
    pc.nodes = c.nodes;
    pc.level = w.level;
    pc.X_OG = pc.X_OG_initial = c.X_OG;
    pc.nominal_width = c.width;
    pc.opening = c.width + 2 * S.approach_margin;
    pc.stress_model = c.surface == GraspSurface::kEllipsoid   ? StressModel::kParaboloid
                      : c.surface == GraspSurface::kCylinder ? StressModel::kParabolicCylinder
                      : c.surface == GraspSurface::kPlanar   ? StressModel::kFlat
                                                             : StressModel::kHyperbolicParaboloid;
    const auto exclude = [&it](CandidateStatus s, std::string why) { it.ex = Exclusion{s, std::move(why)}; };

    // Stroke and bounded surface.
    if (!c.on_surface) {
      exclude(CandidateStatus::kOther, "contact points outside the bounded surface: " + c.reason);
      return;
    }
    if (pc.opening > G.stroke.max_opening_m || c.width < G.stroke.min_opening_m) {
      exclude(CandidateStatus::kStroke, "object " + num(c.width * 1e3, 3) + " mm wide at the grasp (" +
                                            num(pc.opening * 1e3, 3) + " mm with the approach margin); stroke " +
                                            num(G.stroke.min_opening_m * 1e3, 3) + ".." +
                                            num(G.stroke.max_opening_m * 1e3, 3) + " mm");
      return;
    }
    // The table: exact for boxes against a half-space, at the approach opening, over the path.
    auto t0 = Clock::now();
    if (S.support_plane) {
      Eigen::Isometry3d X_pre = pc.X_OG;
      X_pre.translation() -= G.approach.distance_m * pc.X_OG.linear().col(2);
      double cl = std::min(plane_clearance(G, pc.X_OG, pc.opening, plane_p, plane_n),
                           plane_clearance(G, X_pre, pc.opening, plane_p, plane_n));
      // A search grasp coming down towards the table whose finger tips would reach it is
      // raised along the approach until they clear it by 1 mm, as long as the grasp point stays
      // on the pads (at most 0.4 pad length): an object lying on the table (a tool, a
      // bottle on its side) is pinched above its equator instead of not at all.
      const Eigen::Vector3d a = pc.X_OG.linear().col(2);
      const bool is_search = c.surface == GraspSurface::kPlanar || c.surface == GraspSurface::kProfile ||
                             c.pattern >= pattern_count(c.surface);
      if (cl < 0 && is_search && a.dot(plane_n) < -0.5) {
        const double lift = (1e-3 - cl) / -a.dot(plane_n);
        if (lift <= 0.4 * G.pad.length_m) {
          Eigen::Isometry3d X = pc.X_OG;
          X.translation() -= lift * a;
          Eigen::Isometry3d Xp = X;
          Xp.translation() -= G.approach.distance_m * a;
          const double cl2 = std::min(plane_clearance(G, X, pc.opening, plane_p, plane_n),
                                      plane_clearance(G, Xp, pc.opening, plane_p, plane_n));
          if (cl2 >= 0) {
            pc.X_OG = pc.X_OG_initial = X;
            cl = cl2;
          }
        }
      }
      if (cl < 0) {
        pc.collision_flags |= 2;
        pc.clearance = cl;
        it.ms_collision += since(t0);
        exclude(CandidateStatus::kCollision, "the gripper goes " + num(-cl * 1e3, 3) +
                                                 " mm into the support plane on the approach");
        return;
      }
    }
    it.ms_collision += since(t0);

    // The object model the pads press on: the target quadric(s).
    const double bound_tol = 0.002;
    if (c.surface == GraspSurface::kPlanar) {
      // Two planes, each on its side of the mid-plane, bounded by the overlap's extent.
      const PlanarPair& pp = planar_pairs[c.planar_pair];
      const PlanarFootprint& fp = pp.overlap;
      const Eigen::Vector3d mid = 0.5 * (pp.point_a + pp.point_b);
      it.two = true;
      it.cons.first.b = -pp.normal;  // b's face, outward -normal
      it.cons.first.c = pp.normal.dot(pp.point_b);
      it.cons.second.b = pp.normal;  // a's face, outward +normal
      it.cons.second.c = -pp.normal.dot(pp.point_a);
      it.cons.plane_point = mid;
      it.cons.plane_normal = pp.normal;
      it.q1 = &it.cons.first;
      it.patches.resize(2);
      for (int k = 0; k < 2; ++k) {
        QuadricPatch& q = it.patches[k];
        q.quadric = k == 0 ? it.cons.first : it.cons.second;
        q.center = fp.origin;
        q.axes.col(0) = fp.u;
        q.axes.col(1) = fp.v;
        q.axes.col(2) = pp.normal;
        q.lo = Eigen::Vector3d(-bound_tol, -bound_tol, -pp.width);
        q.hi = Eigen::Vector3d(fp.nu * fp.cell + bound_tol, fp.nv * fp.cell + bound_tol, pp.width);
        q.has_plane = true;
        q.plane_point = mid;
        q.plane_normal = k == 0 ? pp.normal : Eigen::Vector3d(-pp.normal);
      }
      pc.surface_patches = it.patches;
    } else if (c.surface == GraspSurface::kProfile) {
      const ProfileTarget& t = profile_targets[c.profile];
      it.two = true;
      it.cons = t.cons;
      it.q1 = &it.cons.first;
      it.patches = t.patches;
      pc.surface_patches = it.patches;
    } else {
      const Approximation& ap = obj->approx.at(w.level);
      const SurfaceSet& ss = obj->surfaces.at(w.level);
      it.two = c.surface == GraspSurface::kConstriction;
      it.q1 = &ap.clusters[c.clusters[0]].fit.quadric;
      if (it.two) {
        const Boundary& bd = ss.boundaries[c.boundary];
        it.cons.first = ap.clusters[bd.cluster_a].fit.quadric;
        it.cons.second = ap.clusters[bd.cluster_b].fit.quadric;
        it.cons.plane_point = bd.ccp_point;
        it.cons.plane_normal = bd.ccp_normal;
      }
      // The pads press on the target's bounded surface(s) only (the fitted quadric beyond the
      // cluster, e.g. a hyperboloid's far flare, is not the object), grown by 2 mm.
      if (it.two) {
        const Boundary& bd = ss.boundaries[c.boundary];
        it.patches = {patch_of(ss.surfaces[bd.cluster_a], it.cons.first, bound_tol),
                      patch_of(ss.surfaces[bd.cluster_b], it.cons.second, bound_tol)};
        it.patches[0].has_plane = it.patches[1].has_plane = true;
        it.patches[0].plane_point = it.patches[1].plane_point = it.cons.plane_point;
        it.patches[0].plane_normal = it.cons.plane_normal;
        it.patches[1].plane_normal = -it.cons.plane_normal;
      } else {
        it.patches = {patch_of(ss.surfaces[c.clusters[0]], *it.q1, bound_tol)};
      }
      pc.surface_patches = it.patches;
    }

    // First touch: the pads pressed from the widest opening onto the target surface(s) give the
    // width the object really has under the pads (a neck's flanks, not only its section).
    {
      const double probe = G.stroke.max_opening_m;
      const PadContact p0 = press_with(it, pad_frame(pc.X_OG, probe, 0), fit_opts);
      const PadContact p1 = press_with(it, pad_frame(pc.X_OG, probe, 1), fit_opts);
      if (p0.status != ContactStatus::kOk || p1.status != ContactStatus::kOk) {
        exclude(CandidateStatus::kNoContact, "a pad does not touch the target surface within the stroke");
        return;
      }
      pc.contact_width = probe - p0.gap_min - p1.gap_min;
      pc.opening = pc.contact_width + 2 * S.approach_margin;
      it.proxy = p0.e_n + p1.e_n;
      if (pc.opening > G.stroke.max_opening_m || pc.contact_width < G.stroke.min_opening_m) {
        exclude(CandidateStatus::kStroke, "object " + num(pc.contact_width * 1e3, 3) +
                                              " mm wide under the pads (" + num(pc.opening * 1e3, 3) +
                                              " mm with the approach margin); stroke " +
                                              num(G.stroke.min_opening_m * 1e3, 3) + ".." +
                                              num(G.stroke.max_opening_m * 1e3, 3) + " mm");
        return;
      }
    }

    it.tkey = twin_key(c, w.level);
    it.search = c.surface == GraspSurface::kPlanar || c.pattern >= pattern_count(c.surface);
    it.probed = true;
    if (!it.search) approach_check(i, it);
  };

  // ---- the hand fit, contact and stability (a primary) ----
  const auto fit_and_evaluate = [&](Item& it) -> std::optional<Exclusion> {
    PlanCandidate& pc = it.pc;
    HandFitObject hobj;
    hobj.press = [&](const PadFrame& f) { return press_with(it, f, fit_opts); };
    hobj.normal = [&](const Eigen::Vector3d& p) { return Eigen::Vector3d(quadric_at(it, p).gradient(p).normalized()); };
    hobj.clearance = [&](const Eigen::Isometry3d& X, double opening) {
      const CollisionResult r = obj->scene->check(G, X, opening, none, creq);
      double cl = r.clearance_m;
      if (S.support_plane) cl = std::min(cl, plane_clearance(G, X, opening, plane_p, plane_n));
      return cl;
    };

    // Hand fit.
    auto t0 = Clock::now();
    const HandFitResult hf = fit_hand(pc.X_OG, pc.opening, pad, hobj, hopt);
    pc.handfit_ms = since(t0);
    it.ms_handfit += pc.handfit_ms;
    pc.handfit_converged = hf.converged;
    pc.handfit_residual = hf.residual;
    pc.handfit_iterations = hf.iterations;
    pc.X_OG = hf.X_OG;
    pc.contact_width = hf.contact_width;
    pc.opening = std::min(hf.contact_width + 2 * S.approach_margin, G.stroke.max_opening_m);
    pc.clearance = hf.clearance;
    if (!hf.converged) {
      const bool nocontact = hf.reason.find("no contact") != std::string::npos ||
                             hf.reason.find("lost contact") != std::string::npos;
      return Exclusion{nocontact ? CandidateStatus::kNoContact
                                 : hf.reason.find("stroke") != std::string::npos ? CandidateStatus::kStroke
                                                                                  : CandidateStatus::kHandFit,
                       "hand fit: " + hf.reason};
    }

    // Contact and stability at the fitted pose.
    t0 = Clock::now();
    ContactOptions co = fit_opts;
    co.grid = S.contact_grid;
    std::vector<SoftContact> soft;
    bool contact_ok = true;
    int regions = 0;
    for (int i = 0; i < 2; ++i) {
      const PadFrame f = pad_frame(pc.X_OG, pc.opening, i);
      // A planar pair's final contact is the mesh's own: the flat face as it is under the pad
      // (its planes' patches are only bounded by the overlap's rectangle).
      PadContact pcon = S.stress_method == StressMethod::kNumericMesh || pc.surface == GraspSurface::kPlanar
                            ? contact_from_mesh(mesh, f, pad, co)
                            : press_with(it, f, co);
      if (pcon.status != ContactStatus::kOk) {
        contact_ok = false;
        break;
      }
      PadResult& pr = pc.pads[i];
      pr.area = pcon.area;
      pr.force = pcon.force;
      pr.e_n = pcon.e_n;
      pr.point = pcon.centroid_O;
      pr.normal = f.n;
      pr.regions = pcon.regions;
      pr.region_areas = pcon.region_areas;
      regions = std::max(regions, pcon.regions);
      {
        const Quadric& qs = quadric_at(it, pcon.centroid_O);
        // At the surface: the pressure centroid (a mean of surface points, inside a convex
        // surface) moved onto the quadric by a few Newton steps along the gradient.
        Eigen::Vector3d ps = pcon.centroid_O;
        for (int step = 0; step < 4; ++step) {
          const Eigen::Vector3d g = qs.gradient(ps);
          const double gg = g.squaredNorm();
          if (!(gg > 0)) break;
          ps -= qs.value(ps) / gg * g;
        }
        pr.kappa_u = normal_curvature(qs, ps, f.u, f.n);
        pr.kappa_v = normal_curvature(qs, ps, f.v, f.n);
      }
      if (S.stress_method == StressMethod::kClosedForm && !it.two) {
        // The local quadratic model (Table II) at the contact, with the closed forms.
        const LocalModel lm = local_model(pr.kappa_u, pr.kappa_v, pad, co);
        if (lm.model != StressModel::kOther) pr.e_n = local_model_en(lm);
      }
      pr.max_torque = S.friction_mu * S.grip_force * pr.e_n;
      pr.contact = std::move(pcon);
      soft.push_back({pr.point, pr.normal, pr.e_n});
    }
    if (!contact_ok) {
      it.ms_contact += since(t0);
      return Exclusion{CandidateStatus::kNoContact, "a pad makes no contact at the fitted pose"};
    }
    if (pc.stress_model == StressModel::kHyperbolicParaboloid) pc.contact_condition = regions >= 2 ? 2 : 1;
    pc.contact_us = 1e3 * since(t0);
    const auto t_index = Clock::now();
    const StabilityResult st = stability_index(soft, obj->com, obj->rho, S.friction_mu);
    pc.index_us = 1e3 * since(t_index);
    it.ms_contact += since(t0);
    pc.stability_index = st.q;
    pc.mu_sum_e_n = st.mu_sum_e_n;
    pc.score = st.q;
    if (!st.force_closure) {
      return Exclusion{CandidateStatus::kUnstable, "no force closure (mu = " + num(S.friction_mu) + ")"};
    }
    if (S.object_mass_kg > 0) {
      // The lift margin (docs/method.md section 7; checked last, in postcheck): each pad's
      // elliptic limit surface (5) with
      // the weight across the grasp axis shared by the two pads' friction and its torque about
      // the grasp axis (the line through the pressure centroids) by their torsion, in
      // proportion to e_n: F_need = sqrt((W_t / 2 mu)^2 + (T / mu (e_1 + e_2))^2).
      const Eigen::Vector3d weight = -S.object_mass_kg * kGravity * plane_n;
      const Eigen::Vector3d mid = 0.5 * (pc.pads[0].point + pc.pads[1].point);
      const Eigen::Vector3d axis = (pc.pads[1].point - pc.pads[0].point).normalized();
      const double torque = std::abs((obj->com - mid).cross(weight).dot(axis));
      const double across = (weight - weight.dot(axis) * axis).norm();
      const double e_sum = pc.pads[0].e_n + pc.pads[1].e_n;
      const double mu = S.friction_mu;
      const double need = std::hypot(across / (2 * mu), e_sum > 0 ? torque / (mu * e_sum) : INFINITY);
      const double have = std::min({pc.pads[0].force, pc.pads[1].force, G.grip.max_force_n});
      pc.lift_force_needed = need;
      pc.lift_margin = need > 0 ? have / need : INFINITY;
    }
    return std::nullopt;
  };

  // ---- the checks after the hand fit (every candidate whose fit, or its twin's, holds) ----
  const auto postcheck = [&](Item& it) {
    PlanCandidate& pc = it.pc;
    const auto exclude = [&it](CandidateStatus s, std::string why) { it.ex = Exclusion{s, std::move(why)}; };
    // Final collision check at the fitted pose and the contact width (pads pressing the target).
    auto t0 = Clock::now();
    {
      // Pressed: the pads pad_depth past first touch (into the target by design, into nothing
      // else by more than that); then the way in at the approach opening.
      const double pressed = std::max(G.stroke.min_opening_m, pc.contact_width - 2 * S.pad_depth);
      CollisionResult cr = gripper_hits(pc.X_OG, pressed, S.pad_depth + 1e-4, false, *it.target);
      if (!cr.collides) cr = gripper_hits(pc.X_OG, pc.opening, 0.0, true, *it.target);
      double cl = S.support_plane ? std::min(plane_clearance(G, pc.X_OG, pressed, plane_p, plane_n),
                                             plane_clearance(G, pc.X_OG, pc.opening, plane_p, plane_n))
                                  : INFINITY;
      it.ms_collision += since(t0);
      if (cr.collides || cl < 0) {
        pc.collision_flags |= cr.flags | (cl < 0 ? 2 : 0);
        exclude(CandidateStatus::kCollision,
                "after the hand fit: " + (cr.collides ? "the " + cr.part + " hits the object" +
                                                            ((cr.flags & 4) && !(cr.flags & 1) ? " on the approach path" : "")
                                                      : std::string("the gripper touches the support plane")));
        return;
      }
    }

    // The surface model against the mesh under the pads: where the fitted quadric is more than
    // the pad depth off the mesh (a fit error, or another part of the object under the pad), the
    // pads would not press as planned.
    if (S.stress_method != StressMethod::kNumericMesh) {
      t0 = Clock::now();
      ContactOptions mo = fit_opts;
      mo.grid = S.handfit_grid;
      double worst = 0;
      int worst_pad = 0;
      for (int i = 0; i < 2; ++i) {
        const PadFrame f = pad_frame(pc.X_OG, pc.opening, i);
        const PadContact m = contact_from_mesh(mesh, f, pad, mo);
        const double gq = 0.5 * (pc.opening - pc.contact_width);  // the model's first-touch gap
        const double d = m.status == ContactStatus::kOk ? std::abs(m.gap_min - gq) : INFINITY;
        if (d > worst) {
          worst = d;
          worst_pad = i;
        }
      }
      pc.mesh_gap_error = worst;
      it.ms_contact += since(t0);
      if (worst > S.pad_depth) {
        exclude(CandidateStatus::kOther,
                std::isfinite(worst) ? "under pad " + std::to_string(worst_pad) + " the mesh is " + num(worst * 1e3, 3) +
                                           " mm from the fitted surface's first touch (more than the pad depth)"
                                     : "pad " + std::to_string(worst_pad) + " does not touch the mesh");
        return;
      }
    }

    // Reach: IK at the grasp pose and at the pre-grasp pose (the grasp pose moved back along
    // -z of G by the approach distance, where the simulator starts the approach), the latter
    // from the grasp solution. With the table, the arm's links must clear it at both poses.
    if (S.check_reach) {
      t0 = Clock::now();
      IkRequest ik;
      ik.X_WT = S.X_WO * pc.X_OG;
      ik.X_FT = G.X_FG();
      ik.seed = S.seed;
      if (S.support_plane) ik.floor_z = S.support_plane_height;
      const IkResult ir = solve_ik(S.arm, ik);
      pc.reach_checked = true;
      pc.reachable = ir.ok;
      pc.ik_joints = ir.q;
      pc.ik_limit_margin = ir.limit_margin_rad;
      // The arm's clearance of a solution, or of the refused one least into the table (not of a
      // failed attempt that never reached the pose).
      const auto note_clearance = [&pc](const IkResult& r) {
        if ((r.ok || r.floor_refused > 0) && r.floor_clearance_m < pc.arm_clearance) {
          pc.arm_clearance = r.floor_clearance_m;
          pc.arm_clearance_link = r.floor_link;
        }
      };
      note_clearance(ir);
      if (!ir.ok) {
        it.ms_reach += since(t0);
        exclude(CandidateStatus::kUnreachable, "PA10 at the grasp pose: " + ir.reason);
        return;
      }
      IkRequest pre = ik;
      pre.X_WT = ik.X_WT * Eigen::Translation3d(0, 0, -G.approach.distance_m);
      pre.preferred = ir.q;
      const IkResult pr = solve_ik(S.arm, pre);
      it.ms_reach += since(t0);
      pc.pregrasp_joints = pr.q;
      note_clearance(pr);
      if (!pr.ok) {
        pc.reachable = false;
        exclude(CandidateStatus::kUnreachable, "PA10 at the pre-grasp pose (" +
                                                   num(G.approach.distance_m * 1e3, 3) +
                                                   " mm back along the approach): " + pr.reason);
        return;
      }
    }
    // The lift check, last: a grasp that passes everything else but cannot carry the weight.
    if (S.object_mass_kg > 0 && !(pc.lift_margin >= 1.0)) {
      const double have = std::min({pc.pads[0].force, pc.pads[1].force, G.grip.max_force_n});
      exclude(CandidateStatus::kUnstable, "cannot carry its weight at the planned press: the pads give " +
                                              num(have, 3) + " N, carrying " + num(S.object_mass_kg * 1e3, 4) +
                                              " g needs " + num(pc.lift_force_needed, 3) +
                                              " N per pad (lift margin " + num(pc.lift_margin, 2) + ")");
      return;
    }
  };

  // Runs body(i, items[i]) for the listed items on the threads; an exception is kept with its
  // item, and later phases skip the items after the first one that raised.
  std::size_t first_error = n;
  const auto run_phase = [&](const std::vector<std::size_t>& todo, const auto& body) {
    parallel_for(threads, todo.size(), [&](std::size_t k) {
      Item& it = items[todo[k]];
      try {
        body(todo[k], it);
      } catch (...) {
        it.error = std::current_exception();
      }
    });
    for (std::size_t i : todo)
      if (items[i].error) first_error = std::min(first_error, i);
  };

  // The surface a candidate is on: its type, level and clusters (or planar pair).
  const auto surface_key = [&](std::size_t i) {
    std::ostringstream k;
    k << static_cast<int>(work[i].cand.surface) << ':' << work[i].level << ':' << work[i].cand.planar_pair << ':'
      << work[i].cand.profile;
    for (int c : work[i].cand.clusters) k << ':' << c;
    return k.str();
  };

  std::vector<std::size_t> todo(n);
  for (std::size_t i = 0; i < n; ++i) todo[i] = i;
  run_phase(todo, precheck);

  // ---- phase 1b: the search's budget for the collision check ----
  // Of each surface's search candidates that passed the probe, those of the 2 x search_fits twin
  // keys with the largest e_n at first touch go on to the collision check; the others are
  // excluded with that reason (the paper's patterns are all checked).
  {
    std::map<std::string, std::vector<std::size_t>> by_surface;
    for (std::size_t i = 0; i < first_error; ++i) {
      const Item& it = items[i];
      if (!it.search || !it.probed || it.ex) continue;
      by_surface[surface_key(i)].push_back(i);
    }
    std::vector<std::size_t> next;
    for (auto& [key, list] : by_surface) {
      std::stable_sort(list.begin(), list.end(), [&](std::size_t a, std::size_t b) {
        if (std::abs(items[a].proxy - items[b].proxy) > 1e-12) return items[a].proxy > items[b].proxy;
        return a < b;
      });
      std::set<std::string> keys;
      for (std::size_t i : list) {
        Item& it = items[i];
        if (keys.count(it.tkey) || static_cast<int>(keys.size()) < 2 * S.search_fits) {
          keys.insert(it.tkey);
          next.push_back(i);
        } else {
          it.ex = Exclusion{CandidateStatus::kOther, "not checked: " + std::to_string(2 * S.search_fits) +
                                                         " search grasps on this surface have a larger e_n at first "
                                                         "touch (" + num(it.proxy * 1e3, 3) + " mm here)"};
        }
      }
    }
    std::sort(next.begin(), next.end());
    run_phase(next, approach_check);
  }

  // ---- phase 2: the primary of each twin key ----
  // A candidate and its finger-swapped twin (the same grasp with the closing direction reversed,
  // i.e. turned by pi about the approach axis) give the same fit and contacts with the pads
  // exchanged: computed once (by the first in generation order), mirrored for the twin.
  std::vector<std::size_t> primaries, twins;
  {
    std::map<std::string, std::size_t> primary_of;
    for (std::size_t i = 0; i < first_error; ++i) {
      Item& it = items[i];
      if (!it.fit) continue;
      const auto [at, inserted] = primary_of.emplace(it.tkey, i);
      it.primary = at->second;
      if (inserted) {
        primaries.push_back(i);
      } else {
        items[at->second].has_twins = true;
        twins.push_back(i);
      }
    }
  }
  // ---- phase 2b: the search's budget ----
  // Of each surface's search candidates that passed the checks, the search_fits with the largest
  // e_n at first touch (the probe above, at the generated pose) go on to the hand fit; the
  // others are excluded with that reason. The paper's patterns are always fitted.
  {
    std::map<std::string, std::vector<std::size_t>> by_surface;
    for (std::size_t i : primaries) {
      const Item& it = items[i];
      if (!it.search) continue;
      by_surface[surface_key(i)].push_back(i);
    }
    std::set<std::size_t> capped;
    for (auto& [key, list] : by_surface) {
      if (static_cast<int>(list.size()) <= S.search_fits) continue;
      std::stable_sort(list.begin(), list.end(), [&](std::size_t a, std::size_t b) {
        if (std::abs(items[a].proxy - items[b].proxy) > 1e-12) return items[a].proxy > items[b].proxy;
        return a < b;
      });
      for (std::size_t r = S.search_fits; r < list.size(); ++r) {
        Item& it = items[list[r]];
        it.fit_ex = Exclusion{CandidateStatus::kOther,
                              "not fitted: " + std::to_string(S.search_fits) + " search candidates on this surface have a "
                              "larger e_n at first touch (" + num(it.proxy * 1e3, 3) + " mm here)"};
        it.ex = it.fit_ex;
        it.fitted = it.pc;
        capped.insert(list[r]);
      }
    }
    primaries.erase(std::remove_if(primaries.begin(), primaries.end(), [&](std::size_t i) { return capped.count(i) > 0; }),
                    primaries.end());
  }

  // ---- phase 3: the primaries ----
  run_phase(primaries, [&](std::size_t, Item& it) {
    it.fit_ex = fit_and_evaluate(it);
    if (it.has_twins) it.fitted = it.pc;  // as fitted, before the final checks
    if (it.fit_ex)
      it.ex = it.fit_ex;
    else
      postcheck(it);
  });

  // ---- phase 4: the twins ----
  twins.erase(std::remove_if(twins.begin(), twins.end(), [&](std::size_t i) { return i >= first_error; }),
              twins.end());
  run_phase(twins, [&](std::size_t, Item& it) {
    const Item& p = items[it.primary];
    const PlanCandidate& t = p.fitted;
    PlanCandidate& pc = it.pc;
    Eigen::Isometry3d flip = Eigen::Isometry3d::Identity();
    flip.linear() = Eigen::Vector3d(-1, -1, 1).asDiagonal();
    pc.X_OG = t.X_OG * flip;
    pc.contact_width = t.contact_width;
    pc.opening = t.opening;
    pc.clearance = t.clearance;
    pc.handfit_converged = t.handfit_converged;
    pc.handfit_residual = t.handfit_residual;
    pc.handfit_iterations = t.handfit_iterations;
    pc.pads = {t.pads[1], t.pads[0]};
    pc.contact_condition = t.contact_condition;
    pc.stability_index = t.stability_index;
    pc.mu_sum_e_n = t.mu_sum_e_n;
    pc.lift_force_needed = t.lift_force_needed;
    pc.lift_margin = t.lift_margin;
    pc.score = t.score;
    pc.twin_of = t.id;
    it.ex = p.fit_ex;
    if (it.ex)
      it.ex->reason += " (as its finger-swapped twin #" + std::to_string(t.id) + ")";
    else
      postcheck(it);
  });
  if (first_error < n) std::rethrow_exception(items[first_error].error);

  // ---- phase 5: the candidates in generation order ----
  double ms_collision = 0, ms_contact = 0, ms_handfit = 0, ms_reach = 0;
  res.candidates.reserve(n);
  for (Item& it : items) {
    PlanCandidate& pc = it.pc;
    res.generated++;
    res.generated_by_type[static_cast<int>(pc.surface)]++;
    if (it.ex) {
      pc.status = it.ex->status;
      pc.reason = std::move(it.ex->reason);
      res.excluded_by_status[static_cast<int>(pc.status)]++;
    } else {
      pc.status = CandidateStatus::kValid;
      res.valid++;
      res.valid_by_type[static_cast<int>(pc.surface)]++;
    }
    ms_collision += it.ms_collision;
    ms_contact += it.ms_contact;
    ms_handfit += it.ms_handfit;
    ms_reach += it.ms_reach;
    res.candidates.push_back(std::move(pc));
  }
  // Summed over the candidates (with several threads: thread time, more than the wall time).
  res.stage_names.insert(res.stage_names.end(), {"collision", "handfit", "contact", "reach"});
  res.stage_ms.insert(res.stage_ms.end(), {ms_collision, ms_handfit, ms_contact, ms_reach});
  t_stage = Clock::now();

  // ---- rank ----
  std::stable_sort(res.candidates.begin(), res.candidates.end(), [](const PlanCandidate& a, const PlanCandidate& b) {
    const bool va = a.status == CandidateStatus::kValid, vb = b.status == CandidateStatus::kValid;
    if (va != vb) return va;
    if (!va) return a.id < b.id;
    if (std::abs(a.score - b.score) > 1e-9) return a.score > b.score;
    const double ca = std::isfinite(a.clearance) ? a.clearance : 0, cb = std::isfinite(b.clearance) ? b.clearance : 0;
    if (std::abs(ca - cb) > 1e-9) return ca > cb;
    if (std::abs(a.ik_limit_margin - b.ik_limit_margin) > 1e-9) return a.ik_limit_margin > b.ik_limit_margin;
    return a.id < b.id;
  });
  int rank = 1;
  for (PlanCandidate& c : res.candidates)
    if (c.status == CandidateStatus::kValid) c.rank = rank++;
  if (S.max_candidates > 0 && static_cast<int>(res.candidates.size()) > S.max_candidates)
    res.candidates.resize(S.max_candidates);
  stage_done("rank");

  res.status = res.valid > 0 ? PlanStatus::kOk : PlanStatus::kNoValidCandidate;
  std::ostringstream m;
  m << res.valid << " valid of " << res.generated << " candidates";
  if (res.valid == 0) {
    m << "; excluded:";
    for (int s = 1; s < 8; ++s)
      if (res.excluded_by_status[s]) m << " " << to_string(static_cast<CandidateStatus>(s)) << " " << res.excluded_by_status[s];
    // Whether any part fits between the fingers: the narrowest section across the table normal.
    const WidthProfile wp = width_profile(mesh, plane_n);
    double narrowest = INFINITY, at = 0.0, base = INFINITY;
    for (const Eigen::Vector3d& v : mesh.vertices) base = std::min(base, plane_n.dot(v));
    for (const auto& w : wp.widths)
      for (std::size_t k = 0; k < w.size(); ++k)
        if (w[k] < narrowest) {
          narrowest = w[k];
          at = wp.h0 + k * wp.step - base;
        }
    if (std::isfinite(narrowest)) {
      const double stroke = G.stroke.max_opening_m;
      if (narrowest > stroke)
        m << "; no part of the object is narrower than the gripper's " << num(stroke * 1e3, 3) << " mm stroke (its "
          << "narrowest section across the table normal is " << num(narrowest * 1e3, 3) << " mm, " << num(at * 1e3, 3)
          << " mm up)";
      else
        m << "; its narrowest section across the table normal, " << num(narrowest * 1e3, 3) << " mm at "
          << num(at * 1e3, 3) << " mm up, fits the gripper's " << num(stroke * 1e3, 3) << " mm stroke";
    }
  }
  res.message = m.str();
  res.total_ms = std::chrono::duration<double, std::milli>(Clock::now() - t_start).count();
  return res;
}

}  // namespace quadgrasp
