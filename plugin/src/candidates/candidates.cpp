#include "candidates/candidates.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace quadgrasp {

const char* to_string(GraspSurface s) {
  switch (s) {
    case GraspSurface::kEllipsoid: return "ellipsoid";
    case GraspSurface::kCylinder: return "cylinder";
    case GraspSurface::kHyperboloid: return "hyperboloid";
    case GraspSurface::kConstriction: return "constriction";
    case GraspSurface::kPlanar: return "planar";
    case GraspSurface::kProfile: return "profile";
  }
  return "unknown";
}

int pattern_count(GraspSurface s) {
  switch (s) {
    case GraspSurface::kEllipsoid: return 24;
    case GraspSurface::kCylinder: return 24;
    case GraspSurface::kHyperboloid: return 8;
    case GraspSurface::kConstriction: return 16;
    case GraspSurface::kPlanar: return 0;
    case GraspSurface::kProfile: return 0;
  }
  return 0;
}

bool is_search_candidate(const Candidate& c) { return c.pattern >= pattern_count(c.surface); }

bool is_constriction(GraspSurface s) {
  return s == GraspSurface::kHyperboloid || s == GraspSurface::kConstriction || s == GraspSurface::kProfile;
}

Eigen::Isometry3d gripper_frame(const Eigen::Vector3d& grasp_point, const Eigen::Vector3d& approach,
                                const Eigen::Vector3d& closing) {
  if (!grasp_point.allFinite() || !approach.allFinite() || !closing.allFinite())
    throw std::invalid_argument("gripper_frame: non-finite grasp point or direction");
  const double na = approach.norm();
  if (!(na > 1e-12)) throw std::invalid_argument("gripper_frame: zero approach direction");
  const Eigen::Vector3d z = approach / na;
  const Eigen::Vector3d yc = closing - closing.dot(z) * z;
  if (!(yc.norm() > 1e-9 * std::max(1.0, closing.norm())))
    throw std::invalid_argument("gripper_frame: closing direction parallel to the approach");
  const Eigen::Vector3d y = yc.normalized();
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear().col(0) = y.cross(z);
  X.linear().col(1) = y;
  X.linear().col(2) = z;
  X.translation() = grasp_point;
  return X;
}

namespace {

std::string mm(double v) {
  std::ostringstream s;
  s.precision(3);
  s << v * 1e3 << " mm";
  return s.str();
}

// Does the bounded surface reach its quadric's contact points at +-radius along axis j of its
// canonical frame, from the point `at` (canonical coordinates of the grasp point)?
bool reaches(const BoundedSurface& s, int j, double radius, const Eigen::Vector3d& at,
             const CandidateOptions& o, std::string& why) {
  if (!(s.lo(j) <= at(j) - o.reach_fraction * radius && s.hi(j) >= at(j) + o.reach_fraction * radius)) {
    why = "cluster " + std::to_string(s.cluster) + " does not reach both contact points along axis " +
          std::to_string(j + 1) + " (extent " + mm(s.lo(j)) + " .. " + mm(s.hi(j)) + ", contacts at " +
          mm(at(j) - radius) + ", " + mm(at(j) + radius) + ")";
    return false;
  }
  for (int k = 0; k < 3; ++k) {
    if (k == j) continue;
    if (s.lo(k) > at(k) + o.reach_tolerance || s.hi(k) < at(k) - o.reach_tolerance) {
      why = "cluster " + std::to_string(s.cluster) + " does not extend to the grasp point along axis " +
            std::to_string(k + 1) + " (extent " + mm(s.lo(k)) + " .. " + mm(s.hi(k)) + ")";
      return false;
    }
  }
  return true;
}

void add(std::vector<Candidate>& out, Candidate c) { out.push_back(std::move(c)); }

// The canonical quadric sum q_i x_i^2 = 1 of a bounded surface along the line p + t d (both in
// canonical coordinates): its two crossings t0 < t1, or false.
bool crossings(const BoundedSurface& s, const Eigen::Vector3d& p, const Eigen::Vector3d& d, double& t0, double& t1) {
  const Eigen::Vector3d& q = s.form.q;
  const double a = (q.array() * d.array() * d.array()).sum();
  const double b = 2.0 * (q.array() * p.array() * d.array()).sum();
  const double c = (q.array() * p.array() * p.array()).sum() - 1.0;
  if (!(std::abs(a) > 0)) return false;
  const double disc = b * b - 4 * a * c;
  if (!(disc > 0)) return false;
  const double h = -0.5 * (b + std::copysign(std::sqrt(disc), b));
  t0 = h / a;
  t1 = c / h;
  if (t1 < t0) std::swap(t0, t1);
  return std::isfinite(t0) && std::isfinite(t1);
}

// Both points (canonical) within the cluster's extent grown by tol.
bool within(const BoundedSurface& s, const Eigen::Vector3d& a, const Eigen::Vector3d& b, double tol, std::string& why) {
  for (const Eigen::Vector3d* p : {&a, &b})
    for (int k = 0; k < 3; ++k)
      if ((*p)(k) < s.lo(k) - tol || (*p)(k) > s.hi(k) + tol) {
        why = "cluster " + std::to_string(s.cluster) + " does not reach the contact point " +
              (p == &a ? "0" : "1") + " along axis " + std::to_string(k + 1) + " (extent " + mm(s.lo(k)) +
              " .. " + mm(s.hi(k)) + ", contact at " + mm((*p)(k)) + ")";
        return false;
      }
  return true;
}

// A pose key to skip search candidates that repeat a paper pattern.
bool same_pose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm() < 1e-9 && (a.linear() - b.linear()).norm() < 1e-9;
}

// Search candidates on one surface: for each closing axis j (both signs), grasp points p'
// (canonical) and the approach turned about the closing axis from axis `ref` towards axis `side`.
void search_surface(std::vector<Candidate>& out, std::size_t first, const BoundedSurface& s, GraspSurface type,
                    const std::vector<int>& closing_axes, const std::vector<std::vector<Eigen::Vector3d>>& points,
                    const CandidateOptions& o) {
  const Eigen::Matrix3d& R = s.form.axes;
  int pattern = pattern_count(type);
  for (std::size_t jj = 0; jj < closing_axes.size(); ++jj) {
    const int j = closing_axes[jj];
    const int ref = j == 0 ? 1 : 0, side = 3 - j - ref;
    for (const Eigen::Vector3d& p : points[jj]) {
      double t0, t1;
      if (!crossings(s, p, Eigen::Vector3d::Unit(j), t0, t1)) continue;
      const Eigen::Vector3d c0 = p + t0 * Eigen::Vector3d::Unit(j), c1 = p + t1 * Eigen::Vector3d::Unit(j);
      const Eigen::Vector3d mid = 0.5 * (c0 + c1);
      std::string why;
      const bool on = within(s, c0, c1, o.reach_tolerance, why);
      for (int sc = 0; sc < 2; ++sc)
        for (int a = 0; a < o.angles; ++a) {
          const double th = 2.0 * M_PI * a / o.angles;
          Candidate c;
          c.surface = type;
          c.clusters = {s.cluster};
          c.nodes = {s.node};
          c.X_OG = gripper_frame(s.form.center + R * mid, std::cos(th) * R.col(ref) + std::sin(th) * R.col(side),
                                 (sc ? -1.0 : 1.0) * R.col(j));
          bool dup = false;
          for (std::size_t k = first; k < out.size() && !dup; ++k) dup = same_pose(out[k].X_OG, c.X_OG);
          if (dup) continue;
          c.pattern = pattern++;
          c.width = t1 - t0;
          c.on_surface = on;
          c.reason = on ? "" : why;
          add(out, std::move(c));
        }
    }
  }
}

}  // namespace

std::vector<Candidate> generate_candidates(const SurfaceSet& set, const CandidateOptions& o) {
  if (o.search && (o.angles < 4 || o.angles > 32 || o.angles % 4 != 0 || !(o.pad_width > 0)))
    throw std::invalid_argument("candidate options: angles must be a multiple of 4 in 4..32, pad_width > 0");
  std::vector<Candidate> out;
  for (const BoundedSurface& s : set.surfaces) {
    const Eigen::Matrix3d& R = s.form.axes;
    const std::size_t first = out.size();
    if (s.type == QuadricType::kEllipsoid) {
      // IV-A: 6 approach directions x 4 closing directions.
      int pattern = 0;
      for (int i = 0; i < 3; ++i)
        for (int sa = 0; sa < 2; ++sa)
          for (int j = 0; j < 3; ++j) {
            if (j == i) continue;
            for (int sc = 0; sc < 2; ++sc) {
              Candidate c;
              c.surface = GraspSurface::kEllipsoid;
              c.pattern = pattern++;
              c.clusters = {s.cluster};
              c.nodes = {s.node};
              c.X_OG = gripper_frame(s.form.center, (sa ? -1.0 : 1.0) * R.col(i),
                                     (sc ? -1.0 : 1.0) * R.col(j));
              c.width = 2.0 * s.form.radii(j);
              c.on_surface = reaches(s, j, s.form.radii(j), Eigen::Vector3d::Zero(), o, c.reason);
              add(out, std::move(c));
            }
          }
      if (o.search) {
        // At the centre. (Grasp points moved towards a partial cluster's centroid were tried:
        // on the teapot's handle loop they gave grasps the simulator could not close on, the
        // handle swinging away from the second pad; docs/method.md.)
        std::vector<std::vector<Eigen::Vector3d>> pts(3, {Eigen::Vector3d::Zero()});
        search_surface(out, first, s, GraspSurface::kEllipsoid, {0, 1, 2}, pts, o);
      }
    } else if (s.type == QuadricType::kEllipticCylinder) {
      // IV-B: middle and +-l/4 along the generatrix x 4 approach x 2 closing.
      const double offsets[3] = {0.0, 0.25 * s.length, -0.25 * s.length};
      const double zmid = 0.5 * (s.lo.z() + s.hi.z());
      int pattern = 0;
      for (double off : offsets)
        for (int i = 0; i < 2; ++i)
          for (int sa = 0; sa < 2; ++sa)
            for (int sc = 0; sc < 2; ++sc) {
              const int j = 1 - i;
              Candidate c;
              c.surface = GraspSurface::kCylinder;
              c.pattern = pattern++;
              c.clusters = {s.cluster};
              c.nodes = {s.node};
              c.X_OG = gripper_frame(s.middle + off * R.col(2), (sa ? -1.0 : 1.0) * R.col(i),
                                     (sc ? -1.0 : 1.0) * R.col(j));
              c.width = 2.0 * s.form.radii(j);
              c.on_surface = reaches(s, j, s.form.radii(j), Eigen::Vector3d(0, 0, zmid + off), o,
                                     c.reason);
              add(out, std::move(c));
            }
      if (o.search) {
        // The middle and +-max(pad, l/4) along the generatrix, kept within the cluster.
        const double step = std::max(o.pad_width, 0.25 * s.length);
        std::vector<Eigen::Vector3d> along;
        for (double off : {0.0, -step, step}) {
          const double z = zmid + off;
          if (off == 0.0 || (z - 0.5 * o.pad_width >= s.lo.z() && z + 0.5 * o.pad_width <= s.hi.z()))
            along.emplace_back(0, 0, z);
        }
        search_surface(out, first, s, GraspSurface::kCylinder, {0, 1}, {along, along}, o);
      }
    } else if (s.type == QuadricType::kOneSheetHyperboloid) {
      if (!s.waist_inside) continue;  // no smallest section on the surface: no constriction
      int pattern = 0;
      const double radius[2] = {s.waist_r1, s.waist_r2};
      for (int i = 0; i < 2; ++i)
        for (int sa = 0; sa < 2; ++sa)
          for (int sc = 0; sc < 2; ++sc) {
            const int j = 1 - i;
            Candidate c;
            c.surface = GraspSurface::kHyperboloid;
            c.pattern = pattern++;
            c.clusters = {s.cluster};
            c.nodes = {s.node};
            c.X_OG = gripper_frame(s.waist_center, (sa ? -1.0 : 1.0) * R.col(i),
                                   (sc ? -1.0 : 1.0) * R.col(j));
            c.width = 2.0 * radius[j];
            c.on_surface = reaches(s, j, radius[j], Eigen::Vector3d::Zero(), o, c.reason);
            add(out, std::move(c));
          }
      if (o.search) {
        // The waist and +-pad/2 along the axis ("a little higher up the neck").
        std::vector<Eigen::Vector3d> along;
        for (double off : {0.0, -0.5 * o.pad_width, 0.5 * o.pad_width})
          if (off == 0.0 || (off >= s.lo.z() && off <= s.hi.z())) along.emplace_back(0, 0, off);
        search_surface(out, first, s, GraspSurface::kHyperboloid, {0, 1}, {along, along}, o);
      }
    }
  }
  for (std::size_t b = 0; b < set.boundaries.size(); ++b) {
    const Boundary& bd = set.boundaries[b];
    if (!bd.constriction) continue;
    int pattern = 0;
    for (const Section* sec : {&bd.section_a, &bd.section_b}) {
      const Eigen::Vector3d axes[2] = {sec->axis1, sec->axis2};
      const double radius[2] = {sec->r1, sec->r2};
      for (int i = 0; i < 2; ++i)
        for (int sa = 0; sa < 2; ++sa)
          for (int sc = 0; sc < 2; ++sc) {
            const int j = 1 - i;
            Candidate c;
            c.surface = GraspSurface::kConstriction;
            c.pattern = pattern++;
            c.clusters = {bd.cluster_a, bd.cluster_b};
            c.nodes = {set.surfaces[bd.cluster_a].node, set.surfaces[bd.cluster_b].node};
            c.boundary = static_cast<int>(b);
            c.X_OG = gripper_frame(sec->center, (sa ? -1.0 : 1.0) * axes[i],
                                   (sc ? -1.0 : 1.0) * axes[j]);
            c.width = 2.0 * radius[j];
            add(out, std::move(c));
          }
    }
    if (!o.search) continue;
    // The CCP's section, and the sections pad/2 into each surface along the CCP normal, closed
    // along each axis of the CCP ellipse, the approach turned about the closing axis from the
    // other ellipse axis towards the CCP normal (90 degrees: along the neck).
    const std::size_t first = out.size() - 16;
    const Eigen::Vector3d n = bd.ccp_normal;
    for (int side = 0; side < 3; ++side) {
      const double off = side == 0 ? 0.0 : side == 1 ? -0.5 * o.pad_width : 0.5 * o.pad_width;
      const BoundedSurface& s = set.surfaces[off <= 0 ? bd.cluster_a : bd.cluster_b];
      const Section& sec = off <= 0 ? bd.section_a : bd.section_b;
      const Eigen::Vector3d axes[2] = {sec.axis1, sec.axis2};
      const Eigen::Vector3d at = sec.center + off * n;
      const Eigen::Matrix3d& R = s.form.axes;
      for (int j = 0; j < 2; ++j) {
        const Eigen::Vector3d pc = R.transpose() * (at - s.form.center), dc = R.transpose() * axes[j];
        double t0, t1;
        if (!crossings(s, pc, dc, t0, t1)) continue;
        const Eigen::Vector3d mid = s.form.center + R * (pc + 0.5 * (t0 + t1) * dc);
        for (int sc = 0; sc < 2; ++sc)
          for (int a = 0; a < o.angles; ++a) {
            const double th = 2.0 * M_PI * a / o.angles;
            Candidate c;
            c.surface = GraspSurface::kConstriction;
            c.clusters = {bd.cluster_a, bd.cluster_b};
            c.nodes = {set.surfaces[bd.cluster_a].node, set.surfaces[bd.cluster_b].node};
            c.boundary = static_cast<int>(b);
            c.X_OG = gripper_frame(mid, std::cos(th) * axes[1 - j] + std::sin(th) * n, (sc ? -1.0 : 1.0) * axes[j]);
            bool dup = false;
            for (std::size_t k = first; k < out.size() && !dup; ++k) dup = same_pose(out[k].X_OG, c.X_OG);
            if (dup) continue;
            c.pattern = static_cast<int>(out.size() - first);
            c.width = t1 - t0;
            add(out, std::move(c));
          }
      }
    }
  }
  return out;
}

std::vector<Candidate> generate_profile_candidates(const std::vector<ProfileConstriction>& constrictions, int angles) {
  if (angles < 1 || angles > 64) throw std::invalid_argument("profile candidates: angles must be in 1..64");
  std::vector<Candidate> out;
  for (std::size_t k = 0; k < constrictions.size(); ++k) {
    const ProfileConstriction& pc = constrictions[k];
    const Eigen::Vector3d mid = 0.5 * (pc.point0 + pc.point1), side = pc.axis.cross(pc.closing).normalized();
    for (int sc = 0; sc < 2; ++sc)
      for (int a = 0; a < angles; ++a) {
        const double th = 2.0 * M_PI * a / angles;
        Candidate c;
        c.surface = GraspSurface::kProfile;
        c.pattern = sc * angles + a;
        c.profile = static_cast<int>(k);
        c.X_OG = gripper_frame(mid, std::cos(th) * side - std::sin(th) * pc.axis, (sc ? -1.0 : 1.0) * pc.closing);
        c.width = pc.width;
        add(out, std::move(c));
      }
  }
  return out;
}

std::vector<Candidate> generate_planar_candidates(const std::vector<PlanarPair>& pairs,
                                                  const PlanarCandidateOptions& o) {
  if (!(o.pad_width > 0) || !(o.pad_length > 0) || o.angles < 1 || o.angles > 64 || o.positions < 1 ||
      o.positions > 16 || !(o.spacing > 0) || !(o.min_separation >= 0) || !(o.cover > 0 && o.cover <= 1))
    throw std::invalid_argument("planar candidate options: pad sizes and spacing must be positive, angles 1..64, positions 1..16, cover in (0, 1]");
  std::vector<Candidate> out;
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const PlanarPair& p = pairs[k];
    const PlanarFootprint& fp = p.overlap;
    const Eigen::Vector3d mid = 0.5 * (p.point_a + p.point_b);
    // The overlap's centroid moved onto the mid-plane, and the lattice about it.
    Eigen::Vector3d c0 = fp.centroid();
    c0 -= (c0 - mid).dot(p.normal) * p.normal;
    const int ni = static_cast<int>(std::ceil(fp.nu * fp.cell / o.spacing)) + 1;
    const int nj = static_cast<int>(std::ceil(fp.nv * fp.cell / o.spacing)) + 1;
    for (int a = 0; a < o.angles; ++a) {
      const double th = 2.0 * M_PI * a / o.angles;
      const Eigen::Vector3d z = std::cos(th) * fp.u + std::sin(th) * fp.v;
      const Eigen::Vector3d x = p.normal.cross(z);  // y = normal for sign 0
      struct Spot {
        double d;
        int order;
        Eigen::Vector3d at;
      };
      std::vector<Spot> fits;
      int order = 0;
      for (int j = -nj; j <= nj; ++j)
        for (int i = -ni; i <= ni; ++i, ++order) {
          const Eigen::Vector3d at = c0 + i * o.spacing * fp.u + j * o.spacing * fp.v;
          if (fp.covers(at, x, 0.5 * o.cover * o.pad_width, z, 0.5 * o.cover * o.pad_length))
            fits.push_back({(at - c0).norm(), order, at});
        }
      // The most central point first; then, so that a tall face is also grasped near the side
      // the gripper comes from (its palm clear of the object), the points nearest that side
      // (smallest depth along z), the more central across first.
      std::stable_sort(fits.begin(), fits.end(), [](const Spot& l, const Spot& r) {
        if (std::abs(l.d - r.d) > 1e-9) return l.d < r.d;
        return l.order < r.order;
      });
      std::vector<Eigen::Vector3d> kept;
      const auto keep = [&](const Spot& s) {
        if (static_cast<int>(kept.size()) >= o.positions) return;
        bool far = true;
        for (const Eigen::Vector3d& q : kept) far = far && (q - s.at).norm() >= o.min_separation;
        if (far) kept.push_back(s.at);
      };
      if (!fits.empty()) keep(fits.front());
      std::vector<Spot> shallow = fits;
      std::stable_sort(shallow.begin(), shallow.end(), [&](const Spot& l, const Spot& r) {
        const double dl = (l.at - c0).dot(z), dr = (r.at - c0).dot(z);
        if (std::abs(dl - dr) > 1e-9) return dl < dr;
        const double xl = std::abs((l.at - c0).dot(x)), xr = std::abs((r.at - c0).dot(x));
        if (std::abs(xl - xr) > 1e-9) return xl < xr;
        return l.order < r.order;
      });
      for (const Spot& s : shallow) keep(s);
      for (std::size_t q = 0; q < kept.size(); ++q)
        for (int sc = 0; sc < 2; ++sc) {
          Candidate c;
          c.surface = GraspSurface::kPlanar;
          c.pattern = (a * o.positions + static_cast<int>(q)) * 2 + sc;
          c.clusters = {p.region_a, p.region_b};
          c.planar_pair = static_cast<int>(k);
          c.X_OG = gripper_frame(kept[q], z, (sc ? -1.0 : 1.0) * p.normal);
          c.width = p.width;
          add(out, std::move(c));
        }
    }
  }
  return out;
}

}  // namespace quadgrasp
