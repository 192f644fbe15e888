// Stage 8, hand fit: NLopt adjusts a candidate's gripper pose X_OG so that both pads seat at
// the same depth, their contacts sit at the pad centres (so the two contact points face each
// other along the closing axis) and the surface normals there align with the pad normals, under
// a clearance constraint for the rigid parts (palm, finger backs) and the gripper's stroke.
// In: the initial pose, the probe opening the pads start from, the pad size, and callbacks for
// the object (pad pressing, surface normal, clearance). Out: the fitted pose, the residual (m),
// whether it converged, the iterations, and the contact width at first touch.
//
// Variables: a translation (3) and a rotation vector (3) applied in G, bounded by
// max_translation and max_rotation. Residual (m): sqrt((g0 - g1)^2 + |(C1 - C0) x y|^2 +
// sum_i (W/2 sin theta_i)^2), with g_i the first-touch gaps of the pads (same depth), C_i the
// pressure centroids in O (the two contact forces collinear along the closing axis y), theta_i
// the angle between pad i's normal and the pressure-weighted mean surface normal over its
// contact. Objective = residual^2 + centring_weight (|c0|^2 + |c1|^2) + regularization |delta|^2
// (c_i the centroids in the pad planes). Converged: the optimizer stopped on its tolerances (or
// on the evaluation budget with the residual <= tolerance), the pads seat within depth_tolerance of the same depth, both
// centroids lie at least 10 % of the pad size inside the pad edges (the contacts inside the pads), the stroke and
// clearance hold. The residual is reported as it is: a two-ridge contact (CC2) on an asymmetric
// neck cannot align both ridges' normals with a flat pad.
// Method: LN_COBYLA (derivative-free; the objective comes from ray casting). The clearance
// constraint is conservative and cheap: the FCL clearance c0 is measured once at the start, and
// since a distance is 1-Lipschitz under rigid motion, every pose with |t| + lever |r| <= c0 -
// min_clearance (t, r measured from the start) is at least min_clearance clear; the optimizer's
// variables are projected into that set before every evaluation, so every pose it visits, and
// the result, keep the clearance (one more FCL query reports the final one). Deterministic.
#pragma once

#include "contact/contact.hpp"

#include <Eigen/Geometry>

#include <functional>
#include <string>

namespace quadgrasp {

/// Pad i's frame for a gripper pose X_OG and pad-to-pad opening (bus convention: pad 0's face
/// at y = -opening/2 facing +y, pad 1's at +opening/2 facing -y; u x v = n).
PadFrame pad_frame(const Eigen::Isometry3d& X_OG, double opening, int pad);

struct HandFitObject {
  /// Press one pad (frame given): the planner binds the fitted quadric(s) or the mesh.
  std::function<PadContact(const PadFrame&)> press;
  /// Unit outward normal of the surface at a point near it; empty: the alignment term is 0.
  std::function<Eigen::Vector3d(const Eigen::Vector3d&)> normal;
  /// Clearance of palm and fingers (m, < 0 penetrating) at a pose and opening; empty: none.
  /// A function of its arguments: the fit asks again only for another pose or opening.
  std::function<double(const Eigen::Isometry3d&, double)> clearance;
};

struct HandFitOptions {
  double max_translation = 0.01;   // m, per axis
  double max_rotation = 0.25;      // rad, per rotation-vector component
  int max_evaluations = 150;
  /// The pads must seat within this of the same depth (m); otherwise one of them does not press
  /// the planned depth and the fit fails.
  double depth_tolerance = 2e-4;
  /// When the evaluation budget runs out, the fit still counts as converged if the residual is
  /// at or below this (m).
  double tolerance = 5e-4;
  double min_clearance = 0.0;      // m
  /// Largest distance of a point of the palm and fingers from G's origin (m): the Lipschitz
  /// constant of the clearance in the rotation (see the header comment).
  double clearance_lever = 0.2;
  double regularization = 1e-2;    // weight of |delta|^2 (delta in m and rad x pad width)
  double centring_weight = 0.1;    // weight of |c0|^2 + |c1|^2 (contacts towards the pad centres)
  double depth = 0.002;            // the pad depth and Winkler stiffness the press callback uses
  double stiffness = 1e8;          // (to recover the surface points from the pressure grid)
  double stroke_min = 0.0, stroke_max = 0.10;  // m, pad-to-pad
};

struct HandFitResult {
  bool converged = false;
  Eigen::Isometry3d X_OG = Eigen::Isometry3d::Identity();  // fitted (or the initial one)
  double residual = 0.0;           // m
  double depth_mismatch = 0.0;     // |g0 - g1| at the result, m
  double initial_residual = 0.0;   // m, before the fit
  int iterations = 0;              // objective evaluations
  double contact_width = 0.0;      // pad-to-pad opening at first touch, m
  double gap0 = 0.0, gap1 = 0.0;   // first-touch gaps from the probe opening, m
  double clearance = 0.0;          // at the fitted pose and the contact width (NaN: not computed)
  int nlopt_result = 0;            // nlopt::result code
  std::string reason;              // why not converged / excluded, "" when converged
};

/// Fit one candidate. Throws std::invalid_argument for a non-finite pose, probe opening <= 0,
/// bad pad or options, or an object without `press`.
HandFitResult fit_hand(const Eigen::Isometry3d& X_OG, double probe_opening, const PadSpec& pad,
                       const HandFitObject& object, const HandFitOptions& options = {});

}  // namespace quadgrasp
