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
  }
  return 0;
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

}  // namespace

std::vector<Candidate> generate_candidates(const SurfaceSet& set, const CandidateOptions& o) {
  std::vector<Candidate> out;
  for (const BoundedSurface& s : set.surfaces) {
    const Eigen::Matrix3d& R = s.form.axes;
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
