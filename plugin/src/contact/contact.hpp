// Stage 7a, contact: the pressure field under one soft pad pressed onto the object, and its
// eccentricity e_n = max(tau_n) / max(f_t) (eqs. (6)-(8); mu cancels).
// In: a pad (rectangle in its frame P) and the object near it: a fitted Quadric, two quadrics
// split by a cutting plane (a constriction), or the mesh itself; or just the two principal
// curvatures of a local quadratic model (Table II). Out: contact area, total normal force,
// pressure centroid, e_n, the connected contact regions, and the pressure grid.
//
// Physics (docs/method.md, "Contact and stability"): Winkler foundation. The object surface is
// at gap g(x, y) >= 0 above pad point (x, y) along the pad normal n; the pad first touches at
// g_min and is pressed depth d further; pressure s = k max(d - (g - g_min), 0).
//
// Three evaluations, each checked against the others in the tests:
//  - closed forms: eq. (10) (an approximation), the exact paraboloid value, eq. (12);
//  - integrate_quadratic_field: the reference integral of (7)/(8) for s = p0 + alpha x^2 +
//    beta y^2 over the pad rectangle (polar coordinates, closed-form radial integrals,
//    adaptive Gauss-Kronrod in the angle; about 1e-12 relative);
//  - contact_from_quadric / contact_from_constriction / contact_from_mesh: a height field on a
//    grid over the pad (rays along n), integrated exactly for the piecewise-linear pressure.
#pragma once

#include "mesh/mesh.hpp"
#include "quadric/fit.hpp"

#include <Eigen/Core>

#include <vector>

namespace quadgrasp {

struct ContactOptions {
  /// How far the pad is pressed beyond first touch, d (m). > 0.
  double depth = 0.002;
  /// Winkler stiffness k (Pa/m): a 5 mm elastomer layer with E ~ 0.5 MPa. > 0. e_n does not
  /// depend on it; area does not either; force and pressure scale with it.
  double stiffness = 1e8;
  /// Grid cells per pad side for the height-field integration (n x n cells, (n+1)^2 rays).
  /// The error is O(1/n^2): measured at 32 at most 0.15 % on e_n, 0.1 % on area, 0.26 % on
  /// force (about 1.8x that at 24; docs/method.md). 2 ..= 1024.
  int grid = 24;
  /// Rays start this far behind the pad plane (m), so that where the object already crosses
  /// the pad plane (a pad placed at a waist whose ends flare out past it, or a pad placed a
  /// little inside) the surface is still seen: those gaps are negative, first touch moves
  /// there and the pad stops at gap_min (beyond its origin when negative). It must exceed the
  /// deepest such crossing; a ray that starts inside the object sees its far side instead.
  /// >= 0.
  double backoff = 0.02;
};

/// The pad's rectangle: |x| <= width/2 along u, |y| <= length/2 along v (m). Both > 0.
struct PadSpec {
  double width = 0.02;
  double length = 0.04;
};

/// Pad frame P in the object frame O: origin at the pad centre on the pad plane, u along the
/// width, v along the length, n the unit normal pointing INTO the object. Orthonormal.
struct PadFrame {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d u = Eigen::Vector3d::UnitX();
  Eigen::Vector3d v = Eigen::Vector3d::UnitY();
  Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
};

/// Table II: the stress distribution a grasped quadric gives. kOther: neither principal
/// curvature is convex towards the pad (flat or concave), not in Table II. kFlat (not in the
/// paper): a pad pressed flat onto a flat face (a planar pair), uniform pressure where they meet.
enum class StressModel { kParaboloid, kParabolicCylinder, kHyperbolicParaboloid, kOther, kFlat };
const char* to_string(StressModel model);

// ---- Closed forms (pressure profile only; e_n does not depend on p_max or k) ----

/// e_n of a paraboloid-of-revolution pressure field (9) on the ellipse with semi-axes a, b,
/// closed form (10) (paper's ref. [22]). An APPROXIMATION: exact for a circle (8a/15), about
/// 0.6 % high at aspect ratio 2, about 1.3 % at 4-8. a, b > 0, else std::invalid_argument.
double en_closed_form_paraboloid(double a, double b);
/// The exact e_n of field (9): (2/15) int_0^2pi R(theta)^3 dtheta / (pi a b / 2)
/// = 16 a E(1 - b^2/a^2) / (15 pi) with a >= b, i.e. 4/(15 pi) x the ellipse's perimeter
/// (E: complete elliptic integral of the second kind, by the AGM). a, b > 0.
double en_exact_paraboloid(double a, double b);
/// e_n of a parabolic-cylinder pressure field (11) over |x| <= a (pressure falls along x,
/// zero at x = +-a) and |y| <= b (constant along y), closed form (12). a, b > 0.
double en_closed_form_parabolic_cylinder(double a, double b);
/// Ciocarlie et al.'s e_n = 8/15 sqrt(a b) (paper's ref. [16]), for comparison (Fig. 9(b)).
double en_ciocarlie(double a, double b);

// ---- Reference integration of a quadratic pressure field ----

/// Integrals of s = p0 + alpha x^2 + beta y^2 over {|x| <= half_x, |y| <= half_y, s > 0}.
/// The field is even in x and y, so the pressure centroid is the origin and e_n is taken
/// about it. Units follow the inputs (Pa, Pa/m^2, m).
struct QuadraticFieldResult {
  bool contact = false;     // false when s <= 0 over the whole rectangle
  double area = 0.0;        // m^2
  double force = 0.0;       // int s (N)
  double moment = 0.0;      // int r s (N m)
  double e_n = 0.0;         // moment / force (m)
  int regions = 0;          // connected components of the contact
  std::vector<double> region_areas;  // m^2, one per region
};
/// Reference value of (7)/(8): polar coordinates about the origin, the radial integrals in
/// closed form, the angle split at every breakpoint (corners, where s = 0 meets the edges,
/// where alpha cos^2 + beta sin^2 changes sign) and integrated by adaptive Gauss-Kronrod
/// (7/15) to `rel_tol`. half_x, half_y > 0 and finite, else std::invalid_argument.
QuadraticFieldResult integrate_quadratic_field(double p0, double alpha, double beta,
                                               double half_x, double half_y,
                                               double rel_tol = 1e-13);

// ---- Local quadratic model (Table II) ----

/// The pad pressed onto g = kappa_u x^2/2 + kappa_v y^2/2 (principal curvatures along the pad
/// axes; positive = convex towards the pad), first touch at the minimum of g over the pad:
/// s = p0 + alpha x^2 + beta y^2 clipped by the pad. "a" is the semi-axis across which the
/// pressure falls to zero (along u when a_along_u); "b" is the other one: the paraboloid's
/// second semi-axis, or for the cylinder and the hyperbolic paraboloid the pad's half-extent
/// along the generatrix.
struct LocalModel {
  StressModel model = StressModel::kOther;
  bool cc2 = false;          // hyperbolic paraboloid with p_min < 0: two regions
  bool a_along_u = true;
  double a = 0.0, b = 0.0;   // m (0 when undefined: kOther)
  double p0 = 0.0;           // pressure at the pad centre (Pa), = p_min for the hyperboloid
  double alpha = 0.0;        // Pa/m^2, along u
  double beta = 0.0;         // Pa/m^2, along v
  double p_max = 0.0;        // k d (Pa)
  double half_u = 0.0, half_v = 0.0;  // pad half-extents (m)
};
/// A curvature counts as zero when it changes the gap by less than 1e-3 d across the pad
/// (|kappa| h^2 / 2 < 1e-3 d, h the pad half-extent along it). Throws std::invalid_argument
/// for bad pad/options or non-finite curvatures.
LocalModel local_model(double kappa_u, double kappa_v, const PadSpec& pad,
                       const ContactOptions& options = {});
/// e_n of a local model: the exact paraboloid value when the ellipse lies inside the pad,
/// (12) when the cylinder's region is the full rectangle |x| <= a_c, otherwise the reference
/// integral. 0 when there is no contact.
double local_model_en(const LocalModel& model);
/// The reference integral of the model's field over the pad.
QuadraticFieldResult integrate_local_model(const LocalModel& model);

// ---- Height-field integration from the object's geometry ----

enum class ContactStatus {
  kOk,
  kNoContact,  // every ray missed the surface (or it is entirely behind the pad)
};
const char* to_string(ContactStatus status);

/// Pressure at the grid nodes: (n+1) x (n+1), row-major with x (along u) fastest; node (i, j)
/// at x = -W/2 + i W/n, y = -L/2 + j L/n. Pa; 0 where there is no contact or the ray missed.
struct PressureGrid {
  int nx = 0, ny = 0;  // cells
  double width = 0.0, length = 0.0;
  std::vector<double> pressure;
  double at(int i, int j) const { return pressure[static_cast<std::size_t>(j) * (nx + 1) + i]; }
};

struct PadContact {
  ContactStatus status = ContactStatus::kNoContact;
  double area = 0.0;     // m^2
  double force = 0.0;    // N, int s
  double e_n = 0.0;      // m, int r s / int s, r from the pressure centroid
  double gap_min = 0.0;  // m, first-touch gap along n (negative: the pad started inside)
  /// Pressure centroid in P (x along u, y along v) and on the object's surface in O
  /// (origin + x u + y v + z n with z the pressure-weighted mean gap).
  Eigen::Vector2d centroid_P = Eigen::Vector2d::Zero();
  Eigen::Vector3d centroid_O = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal_O = Eigen::Vector3d::UnitZ();  // the pad's n (force direction)
  int regions = 0;
  std::vector<double> region_areas;  // m^2, largest first
  int misses = 0;                    // grid nodes whose ray missed the surface
  PressureGrid grid;
};

/// Pad on a fitted quadric: ray from each grid node along n, nearest root in front
/// (t >= -backoff; the linear case handled). Throws std::invalid_argument on bad input.
PadContact contact_from_quadric(const Quadric& quadric, const PadFrame& frame,
                                const PadSpec& pad, const ContactOptions& options = {});

/// A constriction of two quadrics cut by a common plane: quadric 1 is the surface where
/// plane_normal . (x - plane_point) <= 0, quadric 2 where it is > 0.
struct Constriction {
  Quadric first, second;
  Eigen::Vector3d plane_point = Eigen::Vector3d::Zero();
  Eigen::Vector3d plane_normal = Eigen::Vector3d::UnitZ();  // unit
};
PadContact contact_from_constriction(const Constriction& constriction, const PadFrame& frame,
                                     const PadSpec& pad, const ContactOptions& options = {});

/// A fitted quadric restricted to its bounded surface: points whose coordinates along `axes`
/// (columns, orthonormal) about `center` lie within [lo, hi], and, with `has_plane`, on the
/// side plane_normal . (x - plane_point) <= 0. The fitted quadric beyond its cluster (e.g. a
/// hyperboloid's far flare) is not the object; a ray meeting only that is a miss.
struct QuadricPatch {
  Quadric quadric;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(-1e300), hi = Eigen::Vector3d::Constant(1e300);
  bool has_plane = false;
  Eigen::Vector3d plane_point = Eigen::Vector3d::Zero();
  Eigen::Vector3d plane_normal = Eigen::Vector3d::UnitZ();  // unit
  bool contains(const Eigen::Vector3d& x) const;
};
/// Pad on one or more bounded patches: the nearest root in front on any patch, counted only
/// where it lies on that patch. One unbounded patch gives contact_from_quadric's result; two
/// half-space patches split at a plane give contact_from_constriction's.
PadContact contact_from_patches(const std::vector<QuadricPatch>& patches, const PadFrame& frame,
                                const PadSpec& pad, const ContactOptions& options = {});

/// Pad on the mesh itself: Moller-Trumbore along n against the triangles whose extent overlaps
/// the pad's footprint column, nearest hit in front.
PadContact contact_from_mesh(const Mesh& mesh, const PadFrame& frame, const PadSpec& pad,
                             const ContactOptions& options = {});

/// A box tree over a mesh's triangles for repeated contact_from_mesh calls (a hand fit presses
/// the same mesh hundreds of times): a call then reads only the triangles whose boxes reach into
/// the pad's footprint column, with the same result bit for bit (a triangle the tree leaves out
/// has all three vertices beyond one side of the column, which the plain call skips as well).
/// The mesh must outlive the index. Thread-safe for concurrent calls.
class MeshContactIndex {
 public:
  explicit MeshContactIndex(const Mesh& mesh);
  const Mesh& mesh() const { return *mesh_; }
  /// Appends the triangles whose boxes may meet the column {|x| <= hw, |y| <= hl, z >= zmin} of
  /// the frame (x along u, y along v, z along n from the origin), in the tree's order.
  void column(const PadFrame& frame, double hw, double hl, double zmin, std::vector<int>* out) const;

 private:
  struct Node {
    Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();
    int left = -1, right = -1, first = 0, count = 0;
  };
  int build(int first, int count, std::vector<Eigen::Vector3d>& tlo, std::vector<Eigen::Vector3d>& thi);
  const Mesh* mesh_;
  std::vector<Node> nodes_;
  std::vector<int> order_;
};
PadContact contact_from_mesh(const MeshContactIndex& index, const PadFrame& frame, const PadSpec& pad,
                             const ContactOptions& options = {});

/// The same integration from gaps given directly at the grid nodes (layout as PressureGrid;
/// NaN = miss). For tests and for callers with their own ray caster.
PadContact contact_from_gaps(const std::vector<double>& gaps, const PadFrame& frame,
                             const PadSpec& pad, const ContactOptions& options = {});

}  // namespace quadgrasp
