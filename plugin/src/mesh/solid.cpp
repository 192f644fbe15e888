#include "mesh/solid.hpp"

extern "C" {
#include <libqhull_r/qhull_ra.h>
}

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <sstream>

namespace quadgrasp {

namespace {

std::string num(double v) {
  std::ostringstream s;
  s.precision(4);
  s << v;
  return s.str();
}

// Whether face g runs the edge a -> b the same way as the face it was reached from (which runs
// a -> b): then one of the two must be turned.
bool same_direction(const Eigen::Vector3i& g, int a, int b) {
  for (int j = 0; j < 3; ++j)
    if (g[j] == a) return g[(j + 1) % 3] == b;
  return false;
}

// Crossings of the ray p + t d (t > 0) with the triangles (Moller-Trumbore), for inside tests.
int crossings(const Eigen::Vector3d& p, const Eigen::Vector3d& d, const std::vector<Eigen::Vector3d>& V,
              const std::vector<Eigen::Vector3i>& T, const std::vector<int>& faces) {
  int n = 0;
  for (int f : faces) {
    const Eigen::Vector3d &a = V[T[f][0]], &b = V[T[f][1]], &c = V[T[f][2]];
    const Eigen::Vector3d e1 = b - a, e2 = c - a, h = d.cross(e2);
    const double det = e1.dot(h);
    if (std::abs(det) < 1e-300) continue;
    const double inv = 1.0 / det;
    const Eigen::Vector3d s = p - a;
    const double u = s.dot(h) * inv;
    if (u < 0 || u > 1) continue;
    const Eigen::Vector3d q = s.cross(e1);
    const double v = d.dot(q) * inv;
    if (v < 0 || u + v > 1) continue;
    if (e2.dot(q) * inv > 0) ++n;
  }
  return n;
}

double signed_volume(const std::vector<Eigen::Vector3d>& V, const std::vector<Eigen::Vector3i>& T,
                     const std::vector<int>& faces) {
  double v = 0;
  for (int f : faces) v += V[T[f][0]].dot(V[T[f][1]].cross(V[T[f][2]]));
  return v / 6.0;
}

}  // namespace

OrientedShells orient_shells(const Mesh& mesh) {
  OrientedShells out;
  const int nf = static_cast<int>(mesh.triangles.size());
  out.triangles = mesh.triangles;
  out.two_sided.assign(nf, 0);
  if (nf == 0) return out;
  const bool derived = static_cast<int>(mesh.face_adjacent.size()) == nf && static_cast<int>(mesh.shell_of_face.size()) == nf;
  if (!derived) throw MassPropertiesError("orient_shells: the mesh has no adjacency (not built by build_mesh)");
  const int shells = static_cast<int>(mesh.report.shells);
  std::vector<std::vector<int>> faces_of(shells);
  for (int f = 0; f < nf; ++f) faces_of[mesh.shell_of_face[f]].push_back(f);
  // 0/1: turned; -1 not reached yet.
  std::vector<signed char> turn(nf, -1);
  std::vector<unsigned char> closed(shells, 1), orientable(shells, 1);
  for (int s = 0; s < shells; ++s) {
    // A shell can be edge-connected only through non-manifold edges, which the walk does not
    // cross: every face not reached starts a walk of its own.
    for (int start : faces_of[s]) {
      if (turn[start] >= 0) continue;
      turn[start] = 0;
      std::deque<int> todo{start};
      while (!todo.empty()) {
        const int f = todo.front();
        todo.pop_front();
        const Eigen::Vector3i& t = mesh.triangles[f];
        for (int i = 0; i < 3; ++i) {
          const int g = mesh.face_adjacent[f][i];
          if (g < 0) {
            closed[s] = 0;
            continue;
          }
          // f as turned runs this edge a -> b; g must run it b -> a once turned.
          int a = t[i], b = t[(i + 1) % 3];
          if (turn[f]) std::swap(a, b);
          const bool want = same_direction(mesh.triangles[g], a, b);
          if (turn[g] < 0) {
            turn[g] = want ? 1 : 0;
            todo.push_back(g);
          } else if (static_cast<bool>(turn[g]) != want) {
            orientable[s] = 0;
          }
        }
      }
    }
  }
  for (int f = 0; f < nf; ++f)
    if (turn[f] == 1) std::swap(out.triangles[f][1], out.triangles[f][2]);
  // Closed shells outwards, then cavities inwards.
  std::vector<int> closed_ids;
  for (int s = 0; s < shells; ++s) {
    if (!closed[s]) {
      ++out.open_shells;
    } else if (!orientable[s]) {
      ++out.nonorientable_shells;
    } else {
      ++out.closed_shells;
      closed_ids.push_back(s);
      if (signed_volume(mesh.vertices, out.triangles, faces_of[s]) < 0)
        for (int f : faces_of[s]) std::swap(out.triangles[f][1], out.triangles[f][2]);
      continue;
    }
    for (int f : faces_of[s]) out.two_sided[f] = 1;
  }
  if (closed_ids.size() > 1) {
    const Eigen::Vector3d d = Eigen::Vector3d(0.5773, 0.5774, 0.5775).normalized();  // no axis, no diagonal
    for (int s : closed_ids) {
      const Eigen::Vector3d& p = mesh.vertices[mesh.triangles[faces_of[s].front()][0]];
      int depth = 0;
      for (int o : closed_ids)
        if (o != s && crossings(p, d, mesh.vertices, out.triangles, faces_of[o]) % 2 == 1) ++depth;
      if (depth % 2 == 1) {
        ++out.cavities;
        for (int f : faces_of[s]) std::swap(out.triangles[f][1], out.triangles[f][2]);
      }
    }
  }
  for (int f = 0; f < nf; ++f) out.reversed += out.triangles[f] != mesh.triangles[f];
  return out;
}

Hull convex_hull(const std::vector<Eigen::Vector3d>& points) {
  if (points.size() < 4)
    throw MassPropertiesError("the convex hull needs at least 4 points, got " + std::to_string(points.size()));
  std::vector<coordT> coords;
  coords.reserve(3 * points.size());
  for (const auto& p : points) {
    if (!p.allFinite()) throw MassPropertiesError("the convex hull: a point is not finite");
    coords.insert(coords.end(), {p.x(), p.y(), p.z()});
  }
  qhT qh_qh;
  qhT* qh = &qh_qh;
  FILE* devnull = std::fopen("/dev/null", "w");
  FILE* err = devnull ? devnull : stderr;
  qh_zero(qh, err);
  char options[] = "qhull Qt";
  const int exitcode = qh_new_qhull(qh, 3, static_cast<int>(points.size()), coords.data(), False, options,
                                    nullptr, err);
  Hull hull;
  if (exitcode == 0) {
    std::vector<int> index_of(points.size(), -1);
    facetT* facet;
    vertexT *vertex, **vertexp;
    FORALLfacets {
      Eigen::Vector3i t;
      int k = 0;
      FOREACHvertex_(facet->vertices) {
        if (k == 3) break;
        const int id = qh_pointid(qh, vertex->point);
        if (id < 0 || id >= static_cast<int>(points.size())) continue;
        if (index_of[id] < 0) {
          index_of[id] = static_cast<int>(hull.vertices.size());
          hull.vertices.push_back(points[id]);
        }
        t[k++] = index_of[id];
      }
      if (k != 3) continue;
      const Eigen::Vector3d n(facet->normal[0], facet->normal[1], facet->normal[2]);
      const Eigen::Vector3d& a = hull.vertices[t[0]];
      if ((hull.vertices[t[1]] - a).cross(hull.vertices[t[2]] - a).dot(n) < 0) std::swap(t[1], t[2]);
      hull.triangles.push_back(t);
    }
  }
  qh_freeqhull(qh, !qh_ALL);
  int curlong = 0, totlong = 0;
  qh_memfreeshort(qh, &curlong, &totlong);
  if (devnull) std::fclose(devnull);
  if (exitcode != 0 || hull.triangles.size() < 4)
    throw MassPropertiesError("the points span no volume (all on a plane or a line): no convex hull (qhull exit " +
                              std::to_string(exitcode) + ")");
  return hull;
}

bool valid_rigid_body(double mass, const Eigen::Matrix3d& I) {
  if (!(mass > 0) || !std::isfinite(mass) || !I.allFinite()) return false;
  if ((I - I.transpose()).cwiseAbs().maxCoeff() > 1e-9 * I.cwiseAbs().maxCoeff()) return false;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(I, Eigen::EigenvaluesOnly);
  const Eigen::Vector3d e = es.eigenvalues();
  return e.minCoeff() > 1e-9 * e.maxCoeff() && e.maxCoeff() > 0;
}

MassProperties solid_mass_properties(const std::vector<Eigen::Vector3d>& V, const std::vector<Eigen::Vector3i>& T,
                                     double density, double mass_kg) {
  // Eberly's integrals: 1, x, y, z, x^2, y^2, z^2, xy, yz, zx over the solid.
  double in[10] = {0};
  auto sub = [](double w0, double w1, double w2, double& f1, double& f2, double& f3, double& g0, double& g1,
                double& g2) {
    const double t0 = w0 + w1;
    f1 = t0 + w2;
    const double t1 = w0 * w0, t2 = t1 + w1 * t0;
    f2 = t2 + w2 * f1;
    f3 = w0 * t1 + w1 * t2 + w2 * f2;
    g0 = f2 + w0 * (f1 + w0);
    g1 = f2 + w1 * (f1 + w1);
    g2 = f2 + w2 * (f1 + w2);
  };
  // About a point inside the bounds (the integrals lose digits far from the origin).
  Eigen::Vector3d o = Eigen::Vector3d::Zero();
  if (!V.empty()) {
    Eigen::Vector3d lo = V[0], hi = V[0];
    for (const auto& v : V) {
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
    o = 0.5 * (lo + hi);
  }
  for (const Eigen::Vector3i& t : T) {
    const Eigen::Vector3d p0 = V[t[0]] - o, p1 = V[t[1]] - o, p2 = V[t[2]] - o;
    const Eigen::Vector3d d = (p1 - p0).cross(p2 - p0);
    double f1x, f2x, f3x, g0x, g1x, g2x, f1y, f2y, f3y, g0y, g1y, g2y, f1z, f2z, f3z, g0z, g1z, g2z;
    sub(p0.x(), p1.x(), p2.x(), f1x, f2x, f3x, g0x, g1x, g2x);
    sub(p0.y(), p1.y(), p2.y(), f1y, f2y, f3y, g0y, g1y, g2y);
    sub(p0.z(), p1.z(), p2.z(), f1z, f2z, f3z, g0z, g1z, g2z);
    in[0] += d.x() * f1x;
    in[1] += d.x() * f2x;
    in[2] += d.y() * f2y;
    in[3] += d.z() * f2z;
    in[4] += d.x() * f3x;
    in[5] += d.y() * f3y;
    in[6] += d.z() * f3z;
    in[7] += d.x() * (p0.y() * g0x + p1.y() * g1x + p2.y() * g2x);
    in[8] += d.y() * (p0.z() * g0y + p1.z() * g1y + p2.z() * g2y);
    in[9] += d.z() * (p0.x() * g0z + p1.x() * g1z + p2.x() * g2z);
  }
  const double mult[10] = {1.0 / 6, 1.0 / 24, 1.0 / 24, 1.0 / 24, 1.0 / 60,
                           1.0 / 60, 1.0 / 60, 1.0 / 120, 1.0 / 120, 1.0 / 120};
  for (int i = 0; i < 10; ++i) in[i] *= mult[i];
  MassProperties m;
  m.volume = in[0];
  if (!(m.volume > 1e-12))
    throw MassPropertiesError("the solid encloses no volume (" + num(m.volume) + " m^3)");
  const double rho = mass_kg > 0 ? mass_kg / m.volume : density;
  m.mass = rho * m.volume;
  const Eigen::Vector3d c(in[1] / m.volume, in[2] / m.volume, in[3] / m.volume);
  m.com = c + o;
  // Second moments about o, then shifted to the centre of mass (per unit density).
  const double xx = in[4] - m.volume * c.x() * c.x();
  const double yy = in[5] - m.volume * c.y() * c.y();
  const double zz = in[6] - m.volume * c.z() * c.z();
  const double xy = in[7] - m.volume * c.x() * c.y();
  const double yz = in[8] - m.volume * c.y() * c.z();
  const double zx = in[9] - m.volume * c.z() * c.x();
  m.inertia << yy + zz, -xy, -zx, -xy, xx + zz, -yz, -zx, -yz, xx + yy;
  m.inertia *= rho;
  return m;
}

MassProperties mass_properties(const Mesh& mesh, double density, double mass_kg) {
  const std::string src = mesh.report.source.empty() ? "mesh" : mesh.report.source;
  if (!(mass_kg >= 0 && std::isfinite(mass_kg)))
    throw MassPropertiesError(src + ": mass must be finite and >= 0 (0 = from density), got " + num(mass_kg));
  if (mass_kg == 0 && !(density > 0 && std::isfinite(density)))
    throw MassPropertiesError(src + ": density must be finite and > 0, got " + num(density));
  const OrientedShells o = orient_shells(mesh);
  const std::string shells = std::to_string(mesh.report.shells) + (mesh.report.shells == 1 ? " shell" : " shells");
  std::string why_hull;
  if (o.all_closed()) {
    try {
      MassProperties m = solid_mass_properties(mesh.vertices, o.triangles, density, mass_kg);
      if (valid_rigid_body(m.mass, m.inertia)) {
        m.solid = SolidSource::kMesh;
        m.reversed_triangles = o.reversed;
        m.solid_note = "the mesh (closed, " + shells;
        if (o.reversed) m.solid_note += ", " + std::to_string(o.reversed) + " triangles turned to face outwards";
        if (o.cavities) m.solid_note += ", " + std::to_string(o.cavities) + " inner shells taken as cavities";
        m.solid_note += ")";
        return m;
      }
      why_hull = "the mesh's shells as solids give no valid inertia (overlapping or cancelling shells)";
    } catch (const MassPropertiesError&) {
      why_hull = "the mesh's shells enclose no volume";
    }
  } else {
    why_hull = "the mesh is open (" + std::to_string(mesh.report.boundary_edges) + " boundary and " +
               std::to_string(mesh.report.nonmanifold_edges) + " non-manifold edges; " +
               std::to_string(o.open_shells + o.nonorientable_shells) + " of " + shells + " without an inside)";
  }
  Hull h;
  try {
    h = convex_hull(mesh.vertices);
  } catch (const MassPropertiesError& e) {
    throw MassPropertiesError(src + ": no solid to simulate: " + why_hull + ", and " + e.what());
  }
  MassProperties m;
  try {
    m = solid_mass_properties(h.vertices, h.triangles, density, mass_kg);
  } catch (const MassPropertiesError& e) {
    throw MassPropertiesError(src + ": no solid to simulate: " + why_hull + ", and its convex hull: " + e.what());
  }
  if (!valid_rigid_body(m.mass, m.inertia))
    throw MassPropertiesError(src + ": no solid to simulate: " + why_hull +
                              ", and its convex hull is too thin for a rigid body's inertia");
  m.solid = SolidSource::kConvexHull;
  m.reversed_triangles = o.reversed;
  m.solid_note = "the convex hull (" + num(m.volume * 1e6) + " cm^3): " + why_hull;
  return m;
}

}  // namespace quadgrasp
