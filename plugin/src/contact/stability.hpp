// Stage 7b, stability: a soft-finger force-closure index from the pads' contacts (section V-A,
// eq. (5)). In: contact points, inward unit normals and e_n (object frame), friction mu, the
// centre of mass and a length rho that makes forces and torques commensurate. Out: Q, the
// radius of the largest origin-centred ball inside the grasp wrench space (metres, i.e. N m of
// wrench per N of grip force), force closure, mu * sum(e_n), and the weakest wrench direction.
//
// Contact i at unit normal force: f = n_i + t (t perpendicular to n_i), tau = (p_i - c) x f +
// tau_n n_i, with the elliptic limit surface (5) |t|^2 + tau_n^2 / e_n_i^2 <= mu^2. Wrench
// coordinates (rho f, tau). Each pad presses with 0..1 N independently, so the grasp wrench
// space is the Minkowski sum over contacts of {lambda w : lambda in [0, 1], w as above} (the
// L-infinity GWS). Its support function is h(u) = sum_i max(0, u.w0_i + mu |M_i^T u|), and
// Q = min over unit u in R^6 of h(u) (docs/method.md says how it is minimised).
#pragma once

#include <Eigen/Core>

#include <vector>

namespace quadgrasp {

struct SoftContact {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();   // p_i in O (m)
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ(); // n_i, unit, into the object
  double e_n = 0.0;                                  // m, >= 0 (0: a hard point contact)
};

struct StabilityResult {
  bool force_closure = false;  // the origin is interior (Q > 1e-9 of the wrench scale)
  double q = 0.0;              // m (N m per N of grip force); 0 without force closure
  double mu_sum_e_n = 0.0;     // m: torsional capacity per newton of grip force
  /// The unit wrench direction (rho f, tau) where the ball touches the boundary: the grasp
  /// resists this direction least.
  Eigen::Matrix<double, 6, 1> direction = Eigen::Matrix<double, 6, 1>::Zero();
  int local_searches = 0;      // minimisations run from the best seeds
};

/// Q of the contacts about the centre of mass `com`, lengths scaled by rho (> 0; the planner
/// passes the object's largest distance from the centre of mass to its vertices). Throws
/// std::invalid_argument for mu < 0 or non-finite, rho <= 0, e_n < 0 or non-finite, a non-unit
/// normal, a non-finite point or com. No contacts: force_closure false, q 0.
StabilityResult stability_index(const std::vector<SoftContact>& contacts,
                                const Eigen::Vector3d& com, double rho, double mu);

/// The support function h(u) of the grasp wrench space (for tests and plots; u need not be
/// unit). Inputs as stability_index (not re-validated).
double wrench_space_support(const std::vector<SoftContact>& contacts, const Eigen::Vector3d& com,
                            double rho, double mu, const Eigen::Matrix<double, 6, 1>& u);

}  // namespace quadgrasp
