// The planner's phases (phases.hpp): generate, precheck, the search's budgets and the twins,
// the hand fit and evaluation, postcheck with the lift check, collect and rank.
#include "planner/phases.hpp"

#include "contact/stability.hpp"
#include "quadric/moments.hpp"

#include <cmath>
#include <set>
#include <sstream>
#include <tuple>

namespace quadgrasp::planner_detail {

namespace {

constexpr double kGravity = 9.81;  // m/s^2, as the simulator's sim/config/physics.json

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

void exclude(Item& it, CandidateStatus s, std::string why) { it.ex = Exclusion{s, std::move(why)}; }

// The surface (quadric) of the target at a point: for a constriction, the one on the point's
// side of the cutting plane.
const Quadric& quadric_at(const Item& it, const Eigen::Vector3d& p) {
  return !it.two || it.cons.plane_normal.dot(p - it.cons.plane_point) <= 0 ? (it.two ? it.cons.first : *it.q1)
                                                                           : it.cons.second;
}

// Search candidates by their first-touch e_n (descending; within 1e-12 m by generation order).
void sort_by_proxy(const std::vector<Item>& items, std::vector<std::size_t>& list) {
  std::stable_sort(list.begin(), list.end(), [&](std::size_t a, std::size_t b) {
    if (std::abs(items[a].proxy - items[b].proxy) > 1e-12) return items[a].proxy > items[b].proxy;
    return a < b;
  });
}

}  // namespace

std::string num(double v, int precision) {
  std::ostringstream o;
  o.precision(precision);
  o << v;
  return o.str();
}

// ---- generate ----

Generated generate(const Mesh& mesh, const PlannerSettings& S, const ObjectData& obj,
                   const std::vector<double>& levels, const Eigen::Vector3d& up) {
  const GripperModel& G = S.gripper;
  Generated gen;
  std::vector<Work>& work = gen.work;
  {
    std::set<std::vector<int>> seen;  // (surface type, pattern, nodes...)
    CandidateOptions co;
    co.search = S.candidates == CandidateMode::kSearch;
    co.angles = S.search_angles;
    co.pad_width = G.pad.width_m;
    for (double l : levels) {
      for (Candidate& c : generate_candidates(obj.surfaces.at(l), co)) {
        std::vector<int> key{static_cast<int>(c.surface), c.pattern};
        key.insert(key.end(), c.nodes.begin(), c.nodes.end());
        if (!seen.insert(key).second) continue;
        if (S.surface_types && !(S.surface_types & (1 << static_cast<int>(c.surface)))) continue;
        work.push_back({std::move(c), l});
      }
    }
  }
  // Planar pairs (not a clustering level: level 0), after the quadric surfaces.
  if (S.candidates == CandidateMode::kSearch &&
      (!S.surface_types || (S.surface_types & (1 << static_cast<int>(GraspSurface::kPlanar))))) {
    gen.planar_pairs = find_planar_pairs(mesh, obj.planar, G.stroke.max_opening_m);
    PlanarCandidateOptions po;
    po.pad_width = G.pad.width_m;
    po.pad_length = G.pad.length_m;
    po.spacing = 0.5 * G.pad.width_m;
    po.min_separation = G.pad.length_m;
    for (Candidate& c : generate_planar_candidates(gen.planar_pairs, po)) work.push_back({std::move(c), 0.0});
  }
  // Constrictions from the width profile along the vertical (not a clustering level: level 0),
  // each with a local quadric fitted on either side where the pads touch.
  if (S.candidates == CandidateMode::kSearch &&
      (!S.surface_types || (S.surface_types & (1 << static_cast<int>(GraspSurface::kProfile))))) {
    ProfileOptions po;
    po.max_width = G.stroke.max_opening_m - 2 * S.approach_margin;
    po.press_depth = S.pad_depth;
    std::vector<ProfileConstriction> grooves;
    std::vector<ProfileConstriction> found = find_profile_constrictions(mesh, up, po, &grooves), kept;
    for (const ProfileConstriction& pc : found) {
      ProfileTarget t;
      if (!profile_target(mesh, pc, G.pad.width_m, G.pad.length_m, t)) continue;
      t.neck = pc;
      gen.profile_targets.push_back(std::move(t));
      kept.push_back(pc);
    }
    // A groove under a pad's width of a neck is that neck's flank, not a groove of its own.
    const double pad_short = std::min(G.pad.width_m, G.pad.length_m);
    for (const ProfileConstriction& g : grooves)
      if (std::none_of(found.begin(), found.end(),
                       [&](const ProfileConstriction& c) { return std::abs(c.height - g.height) < pad_short; }))
        gen.shallow_grooves.push_back(g);
    for (Candidate& c : generate_profile_candidates(kept, S.search_angles)) work.push_back({std::move(c), 0.0});
  }
  return gen;
}

// ---- the context of the per-candidate phases ----

PlanContext::PlanContext(const Mesh& mesh_, const PlannerSettings& settings, const ObjectData& obj_, Generated gen_,
                         const Eigen::Vector3d& plane_p_, const Eigen::Vector3d& plane_n_)
    : mesh(mesh_),
      mesh_index(mesh_),
      S(settings),
      G(settings.gripper),
      pad{settings.gripper.pad.width_m, settings.gripper.pad.length_m},
      obj(obj_),
      gen(std::move(gen_)),
      plane_p(plane_p_),
      plane_n(plane_n_) {
  fit_opts.depth = S.pad_depth;
  fit_opts.stiffness = G.pad.stiffness_pa_per_m;
  fit_opts.grid = S.handfit_grid;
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
  creq.check_pads = false;          // pads press into the target by design
  creq.compute_clearance = true;

  // One target slot per (level, clusters, profile).
  const std::vector<Work>& work = gen.work;
  slot_of_.resize(work.size());
  std::map<std::tuple<double, std::vector<int>, int>, std::size_t> slots;
  for (std::size_t i = 0; i < work.size(); ++i) {
    auto [at, inserted] =
        slots.emplace(std::make_tuple(work[i].level, work[i].cand.clusters, work[i].cand.profile), target_slots_.size());
    if (inserted) target_slots_.emplace_back();
    slot_of_[i] = at->second;
  }
}

const std::vector<int>& PlanContext::target_of(std::size_t i) const {
  TargetSlot& s = target_slots_[slot_of_[i]];
  const Work& w = gen.work[i];
  std::call_once(s.once, [&] {
    if (w.cand.surface == GraspSurface::kPlanar) {
      for (int k : w.cand.clusters) s.faces.insert(s.faces.end(), obj.planar[k].faces.begin(), obj.planar[k].faces.end());
    } else if (w.cand.surface == GraspSurface::kProfile) {
      s.faces = gen.profile_targets[w.cand.profile].faces;
    } else {
      const Approximation& ap = obj.approx.at(w.level);
      for (int k : w.cand.clusters)
        s.faces.insert(s.faces.end(), ap.clusters[k].faces.begin(), ap.clusters[k].faces.end());
    }
    std::sort(s.faces.begin(), s.faces.end());
  });
  return s.faces;
}

CollisionResult PlanContext::gripper_hits(const Eigen::Isometry3d& X, double opening, double allowance, bool approach,
                                          const std::vector<int>& target) const {
  CollisionRequest rigid;
  rigid.check_pads = false;
  rigid.check_approach = approach;
  CollisionResult r = obj.scene->check(G, X, opening, none, rigid);
  CollisionRequest pads;
  pads.check_palm = pads.check_fingers = false;
  pads.pad_allowance_m = allowance;
  pads.check_approach = approach;
  const CollisionResult rp = obj.scene->check(G, X, opening, target, pads);
  if (!r.collides && rp.collides) r.part = rp.part;
  r.flags |= rp.flags;
  r.collides = r.collides || rp.collides;
  r.object_triangles_hit += rp.object_triangles_hit;
  return r;
}

PadContact PlanContext::press(const Item& it, const PadFrame& f, const ContactOptions& co) const {
  return contact_from_patches(it.patches, f, pad, co);
}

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

std::string surface_key(const Work& w) {
  std::ostringstream k;
  k << static_cast<int>(w.cand.surface) << ':' << w.level << ':' << w.cand.planar_pair << ':' << w.cand.profile;
  for (int c : w.cand.clusters) k << ':' << c;
  return k.str();
}

// ---- precheck ----

void approach_check(const PlanContext& ctx, std::size_t i, Item& it) {
  PlanCandidate& pc = it.pc;
  it.target = &ctx.target_of(i);
  const auto t0 = Clock::now();
  {
    const CollisionResult cr = ctx.gripper_hits(pc.X_OG, pc.opening, 0.0, true, *it.target);
    it.ms_collision += ms_since(t0);
    if (cr.collides) {
      pc.collision_flags |= cr.flags;
      exclude(it, CandidateStatus::kCollision, cr.part.empty() ? std::string("gripper collides")
                                                              : "the " + cr.part + " hits the object " +
                                                                    ((cr.flags & 4) && !(cr.flags & 1)
                                                                         ? "on the approach path"
                                                                         : "outside the target surface"));
      return;
    }
  }
  it.fit = true;
}

void precheck(const PlanContext& ctx, std::size_t i, Item& it) {
  const PlannerSettings& S = ctx.S;
  const GripperModel& G = ctx.G;
  const Work& w = ctx.gen.work[i];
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

  // Stroke and bounded surface.
  if (!c.on_surface) {
    exclude(it, CandidateStatus::kOther, "contact points outside the bounded surface: " + c.reason);
    return;
  }
  if (pc.opening > G.stroke.max_opening_m || c.width < G.stroke.min_opening_m) {
    exclude(it, CandidateStatus::kStroke, "object " + num(c.width * 1e3, 3) + " mm wide at the grasp (" +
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
    double cl = std::min(plane_clearance(G, pc.X_OG, pc.opening, ctx.plane_p, ctx.plane_n),
                         plane_clearance(G, X_pre, pc.opening, ctx.plane_p, ctx.plane_n));
    // A search grasp coming down towards the table whose finger tips would reach it is
    // raised along the approach until they clear it by 1 mm, as long as the grasp point stays
    // on the pads (at most 0.4 pad length): an object lying on the table (a tool, a
    // bottle on its side) is pinched above its equator instead of not at all.
    const Eigen::Vector3d a = pc.X_OG.linear().col(2);
    if (cl < 0 && is_search_candidate(c) && a.dot(ctx.plane_n) < -0.5) {
      const double lift = (1e-3 - cl) / -a.dot(ctx.plane_n);
      if (lift <= 0.4 * G.pad.length_m) {
        Eigen::Isometry3d X = pc.X_OG;
        X.translation() -= lift * a;
        Eigen::Isometry3d Xp = X;
        Xp.translation() -= G.approach.distance_m * a;
        const double cl2 = std::min(plane_clearance(G, X, pc.opening, ctx.plane_p, ctx.plane_n),
                                    plane_clearance(G, Xp, pc.opening, ctx.plane_p, ctx.plane_n));
        if (cl2 >= 0) {
          pc.X_OG = pc.X_OG_initial = X;
          cl = cl2;
        }
      }
    }
    if (cl < 0) {
      pc.collision_flags |= 2;
      pc.clearance = cl;
      it.ms_collision += ms_since(t0);
      exclude(it, CandidateStatus::kCollision, "the gripper goes " + num(-cl * 1e3, 3) +
                                                 " mm into the support plane on the approach");
      return;
    }
  }
  it.ms_collision += ms_since(t0);

  // The object model the pads press on: the target quadric(s).
  const double bound_tol = 0.002;
  if (c.surface == GraspSurface::kPlanar) {
    // Two planes, each on its side of the mid-plane, bounded by the overlap's extent.
    const PlanarPair& pp = ctx.gen.planar_pairs[c.planar_pair];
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
    const ProfileTarget& t = ctx.gen.profile_targets[c.profile];
    it.two = true;
    it.cons = t.cons;
    it.q1 = &it.cons.first;
    it.patches = t.patches;
    pc.surface_patches = it.patches;
  } else {
    const Approximation& ap = ctx.obj.approx.at(w.level);
    const SurfaceSet& ss = ctx.obj.surfaces.at(w.level);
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
    const PadContact p0 = ctx.press(it, pad_frame(pc.X_OG, probe, 0), ctx.fit_opts);
    const PadContact p1 = ctx.press(it, pad_frame(pc.X_OG, probe, 1), ctx.fit_opts);
    if (p0.status != ContactStatus::kOk || p1.status != ContactStatus::kOk) {
      exclude(it, CandidateStatus::kNoContact, "a pad does not touch the target surface within the stroke");
      return;
    }
    pc.contact_width = probe - p0.gap_min - p1.gap_min;
    pc.opening = pc.contact_width + 2 * S.approach_margin;
    it.proxy = p0.e_n + p1.e_n;
    if (pc.opening > G.stroke.max_opening_m || pc.contact_width < G.stroke.min_opening_m) {
      exclude(it, CandidateStatus::kStroke, "object " + num(pc.contact_width * 1e3, 3) +
                                              " mm wide under the pads (" + num(pc.opening * 1e3, 3) +
                                              " mm with the approach margin); stroke " +
                                              num(G.stroke.min_opening_m * 1e3, 3) + ".." +
                                              num(G.stroke.max_opening_m * 1e3, 3) + " mm");
      return;
    }
  }

  it.tkey = twin_key(c, w.level);
  it.search = is_search_candidate(c);
  it.probed = true;
  if (!it.search) approach_check(ctx, i, it);
}

// ---- hand fit and evaluation ----

std::optional<Exclusion> fit_and_evaluate(const PlanContext& ctx, Item& it) {
  const PlannerSettings& S = ctx.S;
  const GripperModel& G = ctx.G;
  PlanCandidate& pc = it.pc;
  HandFitObject hobj;
  // A width-profile constriction is pressed on the mesh itself: its local fits only seed the
  // search (a short neck between a cap and a shoulder is no quadric a pad's size across).
  const bool on_mesh = pc.surface == GraspSurface::kProfile;
  hobj.press = [&](const PadFrame& f) {
    return on_mesh ? contact_from_mesh(ctx.mesh_index, f, ctx.pad, ctx.fit_opts) : ctx.press(it, f, ctx.fit_opts);
  };
  if (!on_mesh)
    hobj.normal = [&](const Eigen::Vector3d& p) { return Eigen::Vector3d(quadric_at(it, p).gradient(p).normalized()); };
  hobj.clearance = [&](const Eigen::Isometry3d& X, double opening) {
    const CollisionResult r = ctx.obj.scene->check(G, X, opening, ctx.none, ctx.creq);
    double cl = r.clearance_m;
    if (S.support_plane) cl = std::min(cl, plane_clearance(G, X, opening, ctx.plane_p, ctx.plane_n));
    return cl;
  };

  // Hand fit.
  auto t0 = Clock::now();
  const HandFitResult hf = fit_hand(pc.X_OG, pc.opening, ctx.pad, hobj, ctx.hopt);
  pc.handfit_ms = ms_since(t0);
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
  ContactOptions co = ctx.fit_opts;
  co.grid = S.contact_grid;
  std::vector<SoftContact> soft;
  bool contact_ok = true;
  int regions = 0;
  for (int i = 0; i < 2; ++i) {
    const PadFrame f = pad_frame(pc.X_OG, pc.opening, i);
    // A planar pair's final contact is the mesh's own: the flat face as it is under the pad
    // (its planes' patches are only bounded by the overlap's rectangle).
    PadContact pcon = S.stress_method == StressMethod::kNumericMesh || pc.surface == GraspSurface::kPlanar || on_mesh
                          ? contact_from_mesh(ctx.mesh_index, f, ctx.pad, co)
                          : ctx.press(it, f, co);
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
      const LocalModel lm = local_model(pr.kappa_u, pr.kappa_v, ctx.pad, co);
      if (lm.model != StressModel::kOther) pr.e_n = local_model_en(lm);
    }
    pr.max_torque = S.friction_mu * S.grip_force * pr.e_n;
    pr.contact = std::move(pcon);
    soft.push_back({pr.point, pr.normal, pr.e_n});
  }
  if (!contact_ok) {
    it.ms_contact += ms_since(t0);
    return Exclusion{CandidateStatus::kNoContact, "a pad makes no contact at the fitted pose"};
  }
  if (pc.stress_model == StressModel::kHyperbolicParaboloid) pc.contact_condition = regions >= 2 ? 2 : 1;
  pc.contact_us = 1e3 * ms_since(t0);
  const auto t_index = Clock::now();
  const StabilityResult st = stability_index(soft, ctx.obj.com, ctx.obj.rho, S.friction_mu);
  pc.index_us = 1e3 * ms_since(t_index);
  it.ms_contact += ms_since(t0);
  pc.stability_index = st.q;
  pc.mu_sum_e_n = st.mu_sum_e_n;
  pc.score = st.q;
  if (!st.force_closure) {
    return Exclusion{CandidateStatus::kUnstable, "no force closure (mu = " + num(S.friction_mu) + ")"};
  }
  // The lift margin (checked last, in postcheck).
  if (S.object_mass_kg > 0) lift_margin(pc, ctx.obj.com, ctx.plane_n, S.object_mass_kg, S.friction_mu, G.grip.max_force_n);
  return std::nullopt;
}

// ---- postcheck ----

void postcheck(const PlanContext& ctx, Item& it) {
  const PlannerSettings& S = ctx.S;
  const GripperModel& G = ctx.G;
  PlanCandidate& pc = it.pc;
  // Final collision check at the fitted pose and the contact width (pads pressing the target).
  auto t0 = Clock::now();
  {
    // Pressed: the pads pad_depth past first touch (into the target by design, into nothing
    // else by more than that); then the way in at the approach opening.
    const double pressed = std::max(G.stroke.min_opening_m, pc.contact_width - 2 * S.pad_depth);
    CollisionResult cr = ctx.gripper_hits(pc.X_OG, pressed, S.pad_depth + 1e-4, false, *it.target);
    if (!cr.collides) cr = ctx.gripper_hits(pc.X_OG, pc.opening, 0.0, true, *it.target);
    double cl = S.support_plane ? std::min(plane_clearance(G, pc.X_OG, pressed, ctx.plane_p, ctx.plane_n),
                                           plane_clearance(G, pc.X_OG, pc.opening, ctx.plane_p, ctx.plane_n))
                                : INFINITY;
    it.ms_collision += ms_since(t0);
    if (cr.collides || cl < 0) {
      pc.collision_flags |= cr.flags | (cl < 0 ? 2 : 0);
      exclude(it, CandidateStatus::kCollision,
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
    ContactOptions mo = ctx.fit_opts;
    mo.grid = S.handfit_grid;
    double worst = 0;
    int worst_pad = 0;
    for (int i = 0; i < 2; ++i) {
      const PadFrame f = pad_frame(pc.X_OG, pc.opening, i);
      const PadContact m = contact_from_mesh(ctx.mesh_index, f, ctx.pad, mo);
      const double gq = 0.5 * (pc.opening - pc.contact_width);  // the model's first-touch gap
      const double d = m.status == ContactStatus::kOk ? std::abs(m.gap_min - gq) : INFINITY;
      if (d > worst) {
        worst = d;
        worst_pad = i;
      }
    }
    pc.mesh_gap_error = worst;
    it.ms_contact += ms_since(t0);
    if (worst > S.pad_depth) {
      exclude(it, CandidateStatus::kOther,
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
      it.ms_reach += ms_since(t0);
      exclude(it, CandidateStatus::kUnreachable, "PA10 at the grasp pose: " + ir.reason);
      return;
    }
    IkRequest pre = ik;
    pre.X_WT = ik.X_WT * Eigen::Translation3d(0, 0, -G.approach.distance_m);
    pre.preferred = ir.q;
    const IkResult pr = solve_ik(S.arm, pre);
    it.ms_reach += ms_since(t0);
    pc.pregrasp_joints = pr.q;
    note_clearance(pr);
    if (!pr.ok) {
      pc.reachable = false;
      exclude(it, CandidateStatus::kUnreachable, "PA10 at the pre-grasp pose (" +
                                                   num(G.approach.distance_m * 1e3, 3) +
                                                   " mm back along the approach): " + pr.reason);
      return;
    }
  }
  // The lift check, last: a grasp that passes everything else but cannot carry the weight.
  if (std::optional<Exclusion> e = lift_check(pc, S.object_mass_kg, G.grip.max_force_n)) it.ex = std::move(e);
}

void lift_margin(PlanCandidate& pc, const Eigen::Vector3d& com, const Eigen::Vector3d& up, double mass_kg,
                 double mu, double max_force) {
  // Each pad's elliptic limit surface (5) with the weight across the grasp axis shared by the two
  // pads' friction and its torque about the grasp axis (the line through the pressure centroids)
  // by their torsion, in proportion to e_n: F_need = sqrt((W_t / 2 mu)^2 + (T / mu (e_1 + e_2))^2).
  const Eigen::Vector3d weight = -mass_kg * kGravity * up;
  const Eigen::Vector3d mid = 0.5 * (pc.pads[0].point + pc.pads[1].point);
  const Eigen::Vector3d axis = (pc.pads[1].point - pc.pads[0].point).normalized();
  const double torque = std::abs((com - mid).cross(weight).dot(axis));
  const double across = (weight - weight.dot(axis) * axis).norm();
  const double e_sum = pc.pads[0].e_n + pc.pads[1].e_n;
  const double need = std::hypot(across / (2 * mu), e_sum > 0 ? torque / (mu * e_sum) : INFINITY);
  const double have = std::min({pc.pads[0].force, pc.pads[1].force, max_force});
  pc.lift_force_needed = need;
  pc.lift_margin = need > 0 ? have / need : INFINITY;
}

std::optional<Exclusion> lift_check(const PlanCandidate& pc, double mass_kg, double max_force) {
  if (!(mass_kg > 0) || pc.lift_margin >= 1.0) return std::nullopt;
  const double have = std::min({pc.pads[0].force, pc.pads[1].force, max_force});
  return Exclusion{CandidateStatus::kUnstable, "cannot carry its weight at the planned press: the pads give " +
                                                   num(have, 3) + " N, carrying " + num(mass_kg * 1e3, 4) +
                                                   " g needs " + num(pc.lift_force_needed, 3) +
                                                   " N per pad (lift margin " + num(pc.lift_margin, 2) + ")"};
}

// ---- the search's budgets and the twins ----

std::vector<std::size_t> probe_budget(std::vector<Item>& items, const std::vector<Work>& work,
                                      std::size_t first_error, int search_fits) {
  std::map<std::string, std::vector<std::size_t>> by_surface;
  for (std::size_t i = 0; i < first_error; ++i) {
    const Item& it = items[i];
    if (!it.search || !it.probed || it.ex) continue;
    by_surface[surface_key(work[i])].push_back(i);
  }
  std::vector<std::size_t> next;
  for (auto& [key, list] : by_surface) {
    sort_by_proxy(items, list);
    std::set<std::string> keys;
    for (std::size_t i : list) {
      Item& it = items[i];
      if (keys.count(it.tkey) || static_cast<int>(keys.size()) < 2 * search_fits) {
        keys.insert(it.tkey);
        next.push_back(i);
      } else {
        it.ex = Exclusion{CandidateStatus::kOther, "not checked: " + std::to_string(2 * search_fits) +
                                                       " search grasps on this surface have a larger e_n at first "
                                                       "touch (" + num(it.proxy * 1e3, 3) + " mm here)"};
      }
    }
  }
  std::sort(next.begin(), next.end());
  return next;
}

void pick_primaries(std::vector<Item>& items, std::size_t first_error, std::vector<std::size_t>& primaries,
                    std::vector<std::size_t>& twins) {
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

void fit_budget(std::vector<Item>& items, const std::vector<Work>& work, std::vector<std::size_t>& primaries,
                int search_fits) {
  std::map<std::string, std::vector<std::size_t>> by_surface;
  for (std::size_t i : primaries) {
    const Item& it = items[i];
    if (!it.search) continue;
    by_surface[surface_key(work[i])].push_back(i);
  }
  std::set<std::size_t> capped;
  for (auto& [key, list] : by_surface) {
    if (static_cast<int>(list.size()) <= search_fits) continue;
    sort_by_proxy(items, list);
    for (std::size_t r = search_fits; r < list.size(); ++r) {
      Item& it = items[list[r]];
      it.fit_ex = Exclusion{CandidateStatus::kOther,
                            "not fitted: " + std::to_string(search_fits) + " search candidates on this surface have a "
                            "larger e_n at first touch (" + num(it.proxy * 1e3, 3) + " mm here)"};
      it.ex = it.fit_ex;
      it.fitted = it.pc;
      capped.insert(list[r]);
    }
  }
  primaries.erase(std::remove_if(primaries.begin(), primaries.end(), [&](std::size_t i) { return capped.count(i) > 0; }),
                  primaries.end());
}

void mirror_twin(const PlanCandidate& t, PlanCandidate& pc) {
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
}

void evaluate_twin(const PlanContext& ctx, const Item& primary, Item& it) {
  mirror_twin(primary.fitted, it.pc);
  it.ex = primary.fit_ex;
  if (it.ex)
    it.ex->reason += " (as its finger-swapped twin #" + std::to_string(primary.fitted.id) + ")";
  else
    postcheck(ctx, it);
}

// ---- collect and rank ----

void collect(std::vector<Item>& items, PlanResult& res) {
  double ms_collision = 0, ms_contact = 0, ms_handfit = 0, ms_reach = 0;
  res.candidates.reserve(items.size());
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
}

void rank_candidates(std::vector<PlanCandidate>& candidates, int max_candidates) {
  std::stable_sort(candidates.begin(), candidates.end(), [](const PlanCandidate& a, const PlanCandidate& b) {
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
  for (PlanCandidate& c : candidates)
    if (c.status == CandidateStatus::kValid) c.rank = rank++;
  if (max_candidates > 0 && static_cast<int>(candidates.size()) > max_candidates) candidates.resize(max_candidates);
}

std::string plan_message(const PlanResult& res, const Mesh& mesh, const Eigen::Vector3d& up, double stroke) {
  std::ostringstream m;
  m << res.valid << " valid of " << res.generated << " candidates";
  if (res.valid == 0) {
    m << "; excluded:";
    for (int s = 1; s < 8; ++s)
      if (res.excluded_by_status[s]) m << " " << to_string(static_cast<CandidateStatus>(s)) << " " << res.excluded_by_status[s];
    // Whether any part fits between the fingers: the narrowest section across the table normal.
    const WidthProfile wp = width_profile(mesh, up);
    double narrowest = INFINITY, at = 0.0, base = INFINITY;
    for (const Eigen::Vector3d& v : mesh.vertices) base = std::min(base, up.dot(v));
    for (const auto& w : wp.widths)
      for (std::size_t k = 0; k < w.size(); ++k)
        if (w[k] < narrowest) {
          narrowest = w[k];
          at = wp.h0 + k * wp.step - base;
        }
    if (std::isfinite(narrowest)) {
      if (narrowest > stroke)
        m << "; no part of the object is narrower than the gripper's " << num(stroke * 1e3, 3) << " mm stroke (its "
          << "narrowest section across the table normal is " << num(narrowest * 1e3, 3) << " mm, " << num(at * 1e3, 3)
          << " mm up)";
      else
        m << "; its narrowest section across the table normal, " << num(narrowest * 1e3, 3) << " mm at "
          << num(at * 1e3, 3) << " mm up, fits the gripper's " << num(stroke * 1e3, 3) << " mm stroke";
    }
  }
  return m.str();
}

}  // namespace quadgrasp::planner_detail

namespace quadgrasp::planner_detail {

std::string neck_notes(const PlanContext& ctx, const std::vector<Item>& items, const Mesh& mesh,
                       const Eigen::Vector3d& up) {
  const Generated& gen = ctx.gen;
  const double pad_short = std::min(ctx.G.pad.width_m, ctx.G.pad.length_m), press = ctx.S.pad_depth;
  double base = INFINITY;
  for (const Eigen::Vector3d& v : mesh.vertices) base = std::min(base, up.dot(v));
  std::vector<std::string> notes;
  // One note per neck (its closing directions share a height), in the order found.
  std::vector<double> heights;
  for (const ProfileTarget& t : gen.profile_targets)
    if (std::none_of(heights.begin(), heights.end(), [&](double h) { return std::abs(h - t.neck.height) < 1e-9; }))
      heights.push_back(t.neck.height);
  for (double h : heights) {
    bool any_valid = false, flanks = true;
    double touch_lo = INFINITY, touch_hi = -INFINITY;
    const ProfileConstriction* neck = nullptr;
    for (std::size_t i = 0; i < items.size(); ++i) {
      const Candidate& c = gen.work[i].cand;
      if (c.surface != GraspSurface::kProfile) continue;
      const ProfileConstriction& pc = gen.profile_targets[c.profile].neck;
      if (std::abs(pc.height - h) >= 1e-9) continue;
      if (!neck || pc.width < neck->width) neck = &pc;
      if (!items[i].ex) any_valid = true;
      if (items[i].probed && items[i].pc.contact_width > 0) {
        touch_lo = std::min(touch_lo, items[i].pc.contact_width);
        touch_hi = std::max(touch_hi, items[i].pc.contact_width);
        flanks = flanks && items[i].pc.contact_width > pc.width + 2 * press;
      }
    }
    if (any_valid || !neck) continue;
    std::ostringstream m;
    m << "the neck " << num((h - base) * 1e3, 3) << " mm up (" << num(neck->width * 1e3, 3)
      << " mm across) has no valid grasp: it stays within the pads' " << num(press * 1e3, 3) << " mm press over "
      << num(neck->within_press * 1e3, 3) << " mm of its height";
    if (neck->within_press < pad_short) m << ", less than the pad's " << num(pad_short * 1e3, 3) << " mm";
    if (touch_lo <= touch_hi) {
      m << ", so the pads first touch it " << num(touch_lo * 1e3, 3);
      if (touch_hi - touch_lo > 5e-4) m << "-" << num(touch_hi * 1e3, 3);
      m << " mm apart";
      if (flanks) m << " (on its flanks: wider than it by more than the press)";
    }
    notes.push_back(m.str());
  }
  for (const ProfileConstriction& g : gen.shallow_grooves) {
    std::ostringstream m;
    m << "a groove " << num((g.height - base) * 1e3, 3) << " mm up (" << num(g.width * 1e3, 3) << " mm across) is "
      << num(g.depth * 1e3, 2) << " mm deep per side, less than the pads' " << num(press * 1e3, 3)
      << " mm press: no constriction to a pad, so no grasp is planned on it";
    notes.push_back(m.str());
  }
  std::ostringstream out;
  const std::size_t shown = std::min<std::size_t>(notes.size(), 4);
  for (std::size_t i = 0; i < shown; ++i) out << (i ? "; " : "") << notes[i];
  if (notes.size() > shown) out << "; and " << notes.size() - shown << " more";
  return out.str();
}

}  // namespace quadgrasp::planner_detail
