#include "surfaces/profile.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace quadgrasp {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Eigen::Vector3d perpendicular(const Eigen::Vector3d& a) {
  const Eigen::Vector3d t = std::abs(a.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  return (t - t.dot(a) * a).normalized();
}

struct Slices {
  WidthProfile prof;
  int n = 0;
  // Per direction and slice: the smallest and largest projection and their points.
  std::vector<std::vector<double>> lo, hi;
  std::vector<std::vector<Eigen::Vector3d>> plo, phi;
};

Slices slice(const Mesh& mesh, const Eigen::Vector3d& axis_in, const ProfileOptions& o) {
  if (!(o.step > 0) || o.directions < 1 || o.directions > 64 || !(o.flat >= 0) || !(o.window > 0) || !(o.max_plateau >= 0) ||
      !(o.min_growth >= 0) || !(o.min_ratio >= 1) || !(o.max_width > 0) || !(o.end_margin >= 0) || o.max_slices < 8)
    throw std::invalid_argument("profile options: step, window and max_width must be positive, directions 1..64, "
                                "min_ratio >= 1, max_slices >= 8");
  if (!axis_in.allFinite() || !(axis_in.norm() > 0)) throw std::invalid_argument("profile: the axis is zero or not finite");
  Slices s;
  const Eigen::Vector3d a = axis_in.normalized();
  s.prof.axis = a;
  s.prof.ref = perpendicular(a);
  double hmin = INFINITY, hmax = -INFINITY;
  for (const auto& v : mesh.vertices) {
    hmin = std::min(hmin, a.dot(v));
    hmax = std::max(hmax, a.dot(v));
  }
  if (!(hmax > hmin)) return s;
  const double step = std::max(o.step, (hmax - hmin) / o.max_slices);
  s.prof.step = step;
  s.prof.h0 = hmin + 0.5 * step;
  s.n = static_cast<int>(std::floor((hmax - hmin) / step));
  const int nd = o.directions;
  s.prof.widths.assign(nd, std::vector<double>(s.n, kNaN));  // direction(d) needs the count
  std::vector<Eigen::Vector3d> dirs(nd);
  for (int d = 0; d < nd; ++d) dirs[d] = s.prof.direction(d);
  s.lo.assign(nd, std::vector<double>(s.n, INFINITY));
  s.hi.assign(nd, std::vector<double>(s.n, -INFINITY));
  s.plo.assign(nd, std::vector<Eigen::Vector3d>(s.n, Eigen::Vector3d::Zero()));
  s.phi = s.plo;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d* p[3] = {&mesh.vertices[t[0]], &mesh.vertices[t[1]], &mesh.vertices[t[2]]};
    double h[3] = {a.dot(*p[0]), a.dot(*p[1]), a.dot(*p[2])};
    // Sort the corners by height.
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 2 - i; ++j)
        if (h[j] > h[j + 1]) {
          std::swap(h[j], h[j + 1]);
          std::swap(p[j], p[j + 1]);
        }
    const int k0 = std::max(0, static_cast<int>(std::ceil((h[0] - s.prof.h0) / step)));
    const int k1 = std::min(s.n - 1, static_cast<int>(std::floor((h[2] - s.prof.h0) / step)));
    for (int k = k0; k <= k1; ++k) {
      const double z = s.prof.h0 + k * step;
      // The long edge 0-2 and the short edge 0-1 or 1-2.
      Eigen::Vector3d q[2];
      const auto on = [&](int i, int j) {
        const double den = h[j] - h[i];
        const double f = den > 0 ? (z - h[i]) / den : 0.0;
        return Eigen::Vector3d(*p[i] + f * (*p[j] - *p[i]));
      };
      q[0] = on(0, 2);
      q[1] = z <= h[1] ? on(0, 1) : on(1, 2);
      for (int d = 0; d < nd; ++d)
        for (const Eigen::Vector3d& x : q) {
          const double v = dirs[d].dot(x);
          if (v < s.lo[d][k]) {
            s.lo[d][k] = v;
            s.plo[d][k] = x;
          }
          if (v > s.hi[d][k]) {
            s.hi[d][k] = v;
            s.phi[d][k] = x;
          }
        }
    }
  }
  for (int d = 0; d < nd; ++d)
    for (int k = 0; k < s.n; ++k)
      if (s.hi[d][k] >= s.lo[d][k]) s.prof.widths[d][k] = s.hi[d][k] - s.lo[d][k];
  return s;
}

// The section of the mesh at height z along axis a: its extent along dir (and the extreme points),
// or +infinity when the plane meets nothing.
double section_extent(const Mesh& mesh, const Eigen::Vector3d& a, double z, const Eigen::Vector3d& dir,
                      Eigen::Vector3d& p_lo, Eigen::Vector3d& p_hi) {
  double lo = INFINITY, hi = -INFINITY;
  for (const auto& t : mesh.triangles) {
    for (int e = 0; e < 3; ++e) {
      const Eigen::Vector3d& p = mesh.vertices[t[e]];
      const Eigen::Vector3d& q = mesh.vertices[t[(e + 1) % 3]];
      const double hp = a.dot(p) - z, hq = a.dot(q) - z;
      if ((hp > 0) == (hq > 0) || hp == hq) continue;
      const Eigen::Vector3d x = p + hp / (hp - hq) * (q - p);
      const double v = dir.dot(x);
      if (v < lo) {
        lo = v;
        p_lo = x;
      }
      if (v > hi) {
        hi = v;
        p_hi = x;
      }
    }
  }
  return hi >= lo ? hi - lo : INFINITY;
}

}  // namespace

Eigen::Vector3d WidthProfile::direction(int d) const {
  const int nd = static_cast<int>(widths.size());
  const double th = nd > 0 ? M_PI * d / nd : 0.0;
  return std::cos(th) * ref + std::sin(th) * axis.cross(ref);
}

WidthProfile width_profile(const Mesh& mesh, const Eigen::Vector3d& axis, const ProfileOptions& options) {
  return slice(mesh, axis, options).prof;
}

std::vector<ProfileConstriction> find_profile_constrictions(const Mesh& mesh, const Eigen::Vector3d& axis,
                                                            const ProfileOptions& o,
                                                            std::vector<ProfileConstriction>* shallow) {
  if (!(o.press_depth >= 0) || !(o.groove_growth >= 0) || !(o.groove_min_depth >= 0))
    throw std::invalid_argument("profile options: press_depth, groove_growth and groove_min_depth must be >= 0");
  const Slices s = slice(mesh, axis, o);
  std::vector<ProfileConstriction> out;
  if (shallow) shallow->clear();
  if (s.n == 0) return out;
  const double step = s.prof.step;
  const int flat = static_cast<int>(std::round(o.flat / step));
  const int margin = static_cast<int>(std::ceil(o.end_margin / step));
  const int reach = static_cast<int>(std::round((o.max_plateau + o.window) / step));
  // Per slice, the direction of the smallest width that is a constriction there.
  struct Hit {
    int k, d;
    double w, below, above;
  };
  std::vector<Hit> hits, grooves;
  const int nd = o.directions;
  for (int k = margin; k < s.n - margin; ++k) {
    int best = -1, best_groove = -1;
    Hit h{}, g{};
    for (int d = 0; d < nd; ++d) {
      const std::vector<double>& w = s.prof.widths[d];
      if (!(w[k] <= o.max_width)) continue;
      bool minimum = true;
      for (int j = std::max(0, k - flat); j <= std::min(s.n - 1, k + flat) && minimum; ++j) minimum = !(w[j] < w[k]);
      if (!minimum) continue;
      // Walk away from k on each side through the neck's plateau (widths below `need`) until the
      // width grows to `need`: a stem or a long neck is one plateau, whatever its length. The
      // walk fails where the section is much narrower (that slice is the neck, tested itself),
      // where the mesh has no section, or beyond max_plateau + window.
      const auto grow = [&](int dir, double need) -> double {
        for (int j = k + dir, n = 1; j >= 0 && j < s.n && n <= reach; j += dir, ++n) {
          if (!(w[j] == w[j]) || w[j] < w[k] - o.min_growth) return -INFINITY;
          if (w[j] >= need) return w[j];
        }
        return -INFINITY;
      };
      const double need = std::max(w[k] + o.min_growth, w[k] * o.min_ratio);
      const double below = grow(-1, need), above = grow(+1, need);
      if (below >= need && above >= need) {
        if (best < 0 || w[k] < h.w) {
          best = d;
          h = Hit{k, d, w[k], below, above};
        }
        continue;
      }
      if (!shallow) continue;
      // A groove: it grows by groove_growth only (measured again finely below).
      const double gneed = w[k] + o.groove_growth;
      const double gb = grow(-1, gneed), ga = grow(+1, gneed);
      if (gb >= gneed && ga >= gneed && (best_groove < 0 || w[k] < g.w)) {
        best_groove = d;
        g = Hit{k, d, w[k], gb, ga};
      }
    }
    if (best >= 0)
      hits.push_back(h);
    else if (best_groove >= 0)
      grooves.push_back(g);
  }
  // How long the neck stays within the pads' press of its width, through slice k.
  const auto within_press = [&](int k, int d, double w0) {
    const std::vector<double>& w = s.prof.widths[d];
    int a = k, b = k;
    while (a > 0 && w[a - 1] <= w0 + 2 * o.press_depth) --a;
    while (b + 1 < s.n && w[b + 1] <= w0 + 2 * o.press_depth) ++b;
    return (b - a + 1) * step;
  };
  const auto make = [&](int k, int d, double below, double above) {
    ProfileConstriction c;
    c.axis = s.prof.axis;
    c.height = s.prof.h0 + k * step;
    c.closing = s.prof.direction(d);
    c.point0 = s.plo[d][k];
    c.point1 = s.phi[d][k];
    c.width = s.prof.widths[d][k];
    c.below = below;
    c.above = above;
    c.within_press = within_press(k, d, c.width);
    c.depth = 0.5 * (std::min(below, above) - c.width);
    return c;
  };
  // Runs of neighbouring slices are one neck: its middle slice, in the direction found there.
  const auto runs = [&](const std::vector<Hit>& list, const auto& emit) {
    for (std::size_t i = 0; i < list.size();) {
      std::size_t j = i;
      while (j + 1 < list.size() && list[j + 1].k - list[j].k <= std::max(1, flat)) ++j;
      emit(list[(i + j) / 2]);
      i = j + 1;
    }
  };
  runs(hits, [&](const Hit& m) {
    // Closed along the narrowest direction, and across it (another way for the arm to come).
    for (int d : {m.d, (m.d + nd / 2) % nd}) {
      if (d != m.d && (nd < 2 || !(s.prof.widths[d][m.k] <= o.max_width))) continue;
      out.push_back(make(m.k, d, m.below, m.above));
    }
  });
  if (shallow)
    runs(grooves, [&](const Hit& m) {
      // A groove may be narrower than the slices it falls between: its bottom, within a step,
      // at a tenth of the step; kept when it is groove_min_depth to press_depth deep per side there.
      // Its sides: the widest sections within 2 flat of it (the groove's rims).
      double below = -INFINITY, above = -INFINITY;
      const std::vector<double>& w = s.prof.widths[m.d];
      for (int j = std::max(0, m.k - 2 * flat); j < m.k; ++j)
        if (w[j] == w[j]) below = std::max(below, w[j]);
      for (int j = m.k + 1; j <= std::min(s.n - 1, m.k + 2 * flat); ++j)
        if (w[j] == w[j]) above = std::max(above, w[j]);
      ProfileConstriction c = make(m.k, m.d, std::max(below, m.below), std::max(above, m.above));
      for (int j = -10; j <= 10; ++j) {
        const double z = c.height + 0.1 * j * step;
        Eigen::Vector3d p0 = c.point0, p1 = c.point1;
        const double wz = section_extent(mesh, s.prof.axis, z, c.closing, p0, p1);
        if (wz < c.width) {
          c.width = wz;
          c.point0 = p0;
          c.point1 = p1;
          c.height = z;
        }
      }
      c.depth = 0.5 * (std::min(c.below, c.above) - c.width);
      if (c.depth >= o.groove_min_depth && c.depth < o.press_depth) shallow->push_back(c);
    });
  return out;
}

}  // namespace quadgrasp
