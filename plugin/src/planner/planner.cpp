#include "planner/planner.hpp"

#include "planner/phases.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <list>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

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

using planner_detail::num;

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

using namespace planner_detail;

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

// The mesh stage's numbers and the clustering of a mesh not in the cache: the merge tree, the
// centre of mass, the flat regions ("clustering"), then the collision scene ("collision_scene";
// with threads built beside the tree, and then the wait for it).
template <class StageDone>
std::shared_ptr<ObjectData> build_object(const Mesh& mesh, const std::string& hash, int threads,
                                         const StageDone& stage_done) {
  auto obj = std::make_shared<ObjectData>();
  obj->hash = hash;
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
  if (threads > 1) {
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
  stage_done("collision_scene");
  return obj;
}

// The cut of the merge tree and its bounded surfaces at each level not cut yet.
void cut_levels(const Mesh& mesh, ObjectData& obj, const std::vector<double>& levels, double finger_width) {
  for (double l : levels) {
    if (obj.approx.count(l)) continue;
    obj.approx.emplace(l, approximate(mesh, obj.tree, l));
    SurfaceOptions so;
    so.finger_width = finger_width;
    obj.surfaces.emplace(l, bound_surfaces(mesh, obj.approx.at(l), so));
  }
}

std::string no_surface_message(const std::vector<double>& levels, const std::vector<int>& clusters, bool search) {
  std::ostringstream m;
  m << "no ellipsoid, elliptic cylinder, one-sheet hyperboloid or constriction among the clusters at";
  for (std::size_t i = 0; i < levels.size(); ++i)
    m << (i ? ", " : " ") << num(levels[i] * 1e3) << " mm (" << clusters[i] << " clusters)";
  // The search's kinds from the mesh itself (when the surface-type filter lets them in).
  if (search) m << "; no pair of opposite flat faces within the stroke and no constriction in the width profile";
  return m.str();
}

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

// The phases in order (phases.hpp); the candidates' phases on `threads` threads give the plan the
// serial loop would. An exception (bad input deep in a stage) is rethrown from the first
// candidate, in generation order, that raised one: the one the serial loop would have stopped at.
PlanResult Planner::plan(const PlanRequest& request) {
  const auto t_start = Clock::now();
  auto t_stage = t_start;
  PlanResult res;
  const auto stage_done = [&](const char* name) {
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
  const int threads = planner_threads(S.threads);

  // ---- the mesh stage and the clustering (cached per mesh hash) ----
  res.mesh_hash = mesh_hash(mesh);
  std::shared_ptr<ObjectData> obj = request.no_cache ? nullptr : impl_->find(res.mesh_hash);
  res.cached = obj != nullptr;
  if (obj) {
    stage_done("clustering");
    stage_done("collision_scene");
  } else {
    obj = build_object(mesh, res.mesh_hash, threads, stage_done);
    impl_->insert(obj);
  }
  res.com = obj->com;
  res.rho = obj->rho;
  std::vector<double> levels = S.error_levels;
  std::sort(levels.begin(), levels.end());
  levels.erase(std::unique(levels.begin(), levels.end()), levels.end());
  res.error_levels = levels;
  cut_levels(mesh, *obj, levels, S.gripper.pad.width_m);
  for (double l : levels) res.clusters_per_level.push_back(static_cast<int>(obj->approx.at(l).clusters.size()));
  stage_done("surfaces");

  // Support plane in O.
  const Eigen::Isometry3d X_OW = S.X_WO.inverse();
  const Eigen::Vector3d plane_p = X_OW * Eigen::Vector3d(0, 0, S.support_plane_height);
  const Eigen::Vector3d plane_n = X_OW.linear() * Eigen::Vector3d::UnitZ();

  // ---- generate ----
  const PlanContext ctx(mesh, S, *obj, generate(mesh, S, *obj, levels, plane_n), plane_p, plane_n);
  stage_done("candidates");
  const std::vector<Work>& work = ctx.gen.work;
  if (work.empty()) {
    res.status = PlanStatus::kNoUsableSurface;
    res.message = no_surface_message(levels, res.clusters_per_level, S.candidates == CandidateMode::kSearch);
    res.total_ms = ms_since(t_start);
    return res;
  }

  const std::size_t n = work.size();
  std::vector<Item> items(n);
  std::size_t first_error = n;  // the first item that raised; later phases skip those after it
  const auto phase = [&](const std::vector<std::size_t>& todo, const auto& body) {
    run_phase(threads, items, todo, first_error, body);
  };

  // ---- precheck, the probe's budget, approach check ----
  std::vector<std::size_t> all(n);
  for (std::size_t i = 0; i < n; ++i) all[i] = i;
  phase(all, [&](std::size_t i, Item& it) { precheck(ctx, i, it); });
  phase(probe_budget(items, work, first_error, S.search_fits),
        [&](std::size_t i, Item& it) { approach_check(ctx, i, it); });

  // ---- the primary of each twin key, the fit's budget ----
  std::vector<std::size_t> primaries, twins;
  pick_primaries(items, first_error, primaries, twins);
  fit_budget(items, work, primaries, S.search_fits);

  // ---- hand fit and evaluation, postcheck (with the lift check): the primaries ----
  phase(primaries, [&](std::size_t, Item& it) {
    it.fit_ex = fit_and_evaluate(ctx, it);
    if (it.has_twins) it.fitted = it.pc;  // as fitted, before the final checks
    if (it.fit_ex)
      it.ex = it.fit_ex;
    else
      postcheck(ctx, it);
  });

  // ---- the twins: their primary's fit mirrored, then postcheck ----
  twins.erase(std::remove_if(twins.begin(), twins.end(), [&](std::size_t i) { return i >= first_error; }),
              twins.end());
  phase(twins, [&](std::size_t, Item& it) { evaluate_twin(ctx, items[it.primary], it); });
  if (first_error < n) std::rethrow_exception(items[first_error].error);

  // ---- collect, rank ----
  const std::string notes = neck_notes(ctx, items, mesh, plane_n);
  collect(items, res);
  t_stage = Clock::now();
  rank_candidates(res.candidates, S.max_candidates);
  stage_done("rank");

  res.status = res.valid > 0 ? PlanStatus::kOk : PlanStatus::kNoValidCandidate;
  res.message = plan_message(res, mesh, plane_n, S.gripper.stroke.max_opening_m);
  if (!notes.empty()) res.message += "; " + notes;
  res.total_ms = ms_since(t_start);
  return res;
}

}  // namespace quadgrasp
