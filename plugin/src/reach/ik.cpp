// solve_ik: Levenberg-Marquardt with projected joint limits over deterministic seeds (see
// pa10.hpp for the promise).
#include "reach/pa10.hpp"

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>
#include <vector>

namespace quadgrasp {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kRotationCheck = 1e-6;   // |R^T R - I| and |det R - 1| allowed in a request
constexpr double kLambdaStart = 1e-3;
constexpr double kLambdaMin = 1e-12;
constexpr double kLambdaMax = 1e6;        // a seed whose steps all fail beyond this is stuck
constexpr double kLimitEps = 1e-12;       // "at the limit", rad
constexpr double kRandomShrink = 0.02;    // random seeds keep this fraction of the range off
                                          // each limit (a seed on a limit starts frozen)

// Seeds in degrees for a PA10-like arm (bent elbow, various shoulder/wrist postures), clamped
// into the limits of the arm at hand. None is singular (the zero configuration is).
constexpr double kFixedSeedsDeg[][kArmJoints] = {
    {0, 30, 0, 60, 0, 60, 0},     {0, -30, 0, -60, 0, -60, 0},  {0, 45, 0, 90, 0, -45, 0},
    {90, 30, 0, 60, 0, 60, 0},    {-90, 30, 0, 60, 0, 60, 0},   {0, 60, 90, 60, -90, 45, 0},
    {0, 20, 0, 110, 0, 30, 90},   {150, -30, 0, -60, 0, -60, 0}, {-150, -30, 0, -60, 0, -60, 0},
    {0, 60, -90, 60, 90, -45, 0},
};
constexpr int kNumFixedSeeds = sizeof(kFixedSeedsDeg) / sizeof(kFixedSeedsDeg[0]);

std::string fmt(double v, int digits = 3) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << v;
  return s.str();
}

void check_pose(const Eigen::Isometry3d& X, const char* name) {
  if (!X.matrix().allFinite()) {
    throw std::invalid_argument(std::string("solve_ik: ") + name + " is not finite");
  }
  const Eigen::Matrix3d R = X.linear();
  const double orth = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  const double det = R.determinant();
  if (orth > kRotationCheck || std::abs(det - 1.0) > kRotationCheck) {
    throw std::invalid_argument(std::string("solve_ik: ") + name +
                                " rotation is not orthonormal with determinant 1 (|R^T R - I| = " +
                                std::to_string(orth) + ", det = " + std::to_string(det) + ")");
  }
  if (!X.matrix().row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1))) {
    throw std::invalid_argument(std::string("solve_ik: ") + name +
                                " is not a rigid transform (bottom row is not 0 0 0 1)");
  }
}

void check_request(const IkRequest& r) {
  check_pose(r.X_WT, "X_WT");
  check_pose(r.X_FT, "X_FT");
  if (!(r.position_tolerance > 0) || !std::isfinite(r.position_tolerance)) {
    throw std::invalid_argument("solve_ik: position_tolerance must be > 0 and finite, got " +
                                std::to_string(r.position_tolerance));
  }
  if (!(r.rotation_tolerance > 0) || !std::isfinite(r.rotation_tolerance)) {
    throw std::invalid_argument("solve_ik: rotation_tolerance must be > 0 and finite, got " +
                                std::to_string(r.rotation_tolerance));
  }
  if (r.num_seeds < 1) {
    throw std::invalid_argument("solve_ik: num_seeds must be >= 1, got " +
                                std::to_string(r.num_seeds));
  }
  if (r.max_iterations < 1) {
    throw std::invalid_argument("solve_ik: max_iterations must be >= 1, got " +
                                std::to_string(r.max_iterations));
  }
  if (r.solutions_to_compare < 1) {
    throw std::invalid_argument("solve_ik: solutions_to_compare must be >= 1, got " +
                                std::to_string(r.solutions_to_compare));
  }
  if (r.preferred && !r.preferred->allFinite()) {
    throw std::invalid_argument("solve_ik: preferred configuration is not finite");
  }
  if (r.floor_z && !std::isfinite(*r.floor_z)) {
    throw std::invalid_argument("solve_ik: floor_z is not finite");
  }
  if (!(r.floor_margin >= 0) || !std::isfinite(r.floor_margin)) {
    throw std::invalid_argument("solve_ik: floor_margin must be >= 0 and finite, got " +
                                std::to_string(r.floor_margin));
  }
}

// Uniform in [0, 1) from the top 53 bits of one mt19937_64 draw (the engine's output is fixed
// by the standard; std::uniform_real_distribution's is not).
double unit_draw(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

struct Solver {
  const ArmModel& arm;
  const IkRequest& req;
  JointVector lo, hi;
  Eigen::Isometry3d X_FT;
  Eigen::Vector3d p_target;
  Eigen::Matrix3d R_target;

  // Tool pose and, if J is given, the scaled tool Jacobian.
  Eigen::Isometry3d tool_pose(const JointVector& q, ArmJacobian* J) const {
    Eigen::Isometry3d cur = Eigen::Isometry3d::Identity();
    Eigen::Matrix<double, 3, kArmJoints> axes, origins;
    for (int i = 0; i < kArmJoints; ++i) {
      const ArmJoint& j = arm.joints[i];
      cur.translation() += cur.linear() * j.offset;
      cur.linear() = cur.linear() * Eigen::AngleAxisd(q[i], j.axis).toRotationMatrix();
      axes.col(i) = cur.linear() * j.axis;
      origins.col(i) = cur.translation();
    }
    cur.translation() += cur.linear() * arm.flange_offset;
    const Eigen::Isometry3d X_WT = cur * X_FT;
    if (J) {
      for (int i = 0; i < kArmJoints; ++i) {
        const Eigen::Vector3d a = axes.col(i);
        J->col(i).head<3>() = a.cross(X_WT.translation() - origins.col(i));
        J->col(i).tail<3>() = kIkRotationScale * a;
      }
    }
    return X_WT;
  }

  // Scaled residual [dp; L * dw] with dw the rotation vector of R_target * R^T (in W).
  Eigen::Matrix<double, 6, 1> residual(const Eigen::Isometry3d& X_WT) const {
    Eigen::Matrix<double, 6, 1> e;
    e.head<3>() = p_target - X_WT.translation();
    const Eigen::AngleAxisd aa(Eigen::Matrix3d(R_target * X_WT.linear().transpose()));
    e.tail<3>() = kIkRotationScale * aa.angle() * aa.axis();
    return e;
  }

  bool converged(const Eigen::Matrix<double, 6, 1>& e) const {
    return e.head<3>().norm() <= req.position_tolerance &&
           e.tail<3>().norm() / kIkRotationScale <= req.rotation_tolerance;
  }

  JointVector clamp(const JointVector& q) const { return q.cwiseMax(lo).cwiseMin(hi); }

  struct Run {
    JointVector q;
    Eigen::Matrix<double, 6, 1> e;
    bool ok = false;
    int iterations = 0;
  };

  Run run(const JointVector& seed) const {
    Run r;
    r.q = clamp(seed);
    ArmJacobian J;
    r.e = residual(tool_pose(r.q, &J));
    double cost = r.e.squaredNorm();
    double lambda = kLambdaStart;
    bool fresh_jacobian = true;
    while (true) {
      if (converged(r.e)) {
        r.ok = true;
        return r;
      }
      if (r.iterations >= req.max_iterations || lambda > kLambdaMax) return r;
      ++r.iterations;
      if (!fresh_jacobian) {
        tool_pose(r.q, &J);
        fresh_jacobian = true;
      }
      // Damped step over the free joints; a joint at a limit whose step points outward is
      // frozen and the step re-solved without it (at most kArmJoints rounds).
      std::array<bool, kArmJoints> frozen{};
      JointVector dq = JointVector::Zero();
      for (int round = 0; round <= kArmJoints; ++round) {
        ArmJacobian Jf = J;
        for (int i = 0; i < kArmJoints; ++i) {
          if (frozen[i]) Jf.col(i).setZero();
        }
        Eigen::Matrix<double, kArmJoints, kArmJoints> A = Jf.transpose() * Jf;
        A.diagonal().array() += lambda;
        dq = A.llt().solve(Jf.transpose() * r.e);
        bool changed = false;
        for (int i = 0; i < kArmJoints; ++i) {
          if (frozen[i]) {
            dq[i] = 0;
            continue;
          }
          if ((r.q[i] <= lo[i] + kLimitEps && dq[i] < 0) ||
              (r.q[i] >= hi[i] - kLimitEps && dq[i] > 0)) {
            frozen[i] = true;
            changed = true;
          }
        }
        if (!changed) break;
      }
      const JointVector qn = clamp(r.q + dq);
      const Eigen::Matrix<double, 6, 1> en = residual(tool_pose(qn, nullptr));
      const double cn = en.squaredNorm();
      if (cn < cost) {
        r.q = qn;
        r.e = en;
        cost = cn;
        lambda = std::max(lambda * 0.1, kLambdaMin);
        fresh_jacobian = false;
      } else {
        lambda *= 10;
      }
    }
  }
};

double limit_margin(const ArmModel& arm, const JointVector& q) {
  double m = std::numeric_limits<double>::infinity();
  for (int i = 0; i < kArmJoints; ++i) {
    m = std::min({m, q[i] - arm.joints[i].lower, arm.joints[i].upper - q[i]});
  }
  return m;
}

}  // namespace

IkResult solve_ik(const ArmModel& arm, const IkRequest& request) {
  validate_arm(arm);
  check_request(request);

  Solver s{arm, request, arm.lower(), arm.upper(), request.X_FT,
           request.X_WT.translation(), request.X_WT.linear()};
  IkResult result;

  // Fast reject: the wrist centre (fixed in F) must be within reach of the shoulder. Slack for
  // the tolerances: the tool point may be off by position_tolerance and the wrist centre swings
  // by rotation_tolerance times its lever to the tool point.
  const ReachBound rb = reach_bound(arm);
  const Eigen::Isometry3d X_WF = request.X_WT * request.X_FT.inverse();
  const double d_wrist = (X_WF * rb.p_F_wrist - rb.p_W_shoulder).norm();
  const double lever = (rb.p_F_wrist - request.X_FT.translation()).norm();
  const double slack = request.position_tolerance + request.rotation_tolerance * lever;
  if (d_wrist > rb.reach + slack) {
    const double d_tool = (request.X_WT.translation() - rb.p_W_shoulder).norm();
    result.reason = "target out of reach: wrist centre " + fmt(d_wrist) +
                    " m from the shoulder, beyond the arm's reach of " + fmt(rb.reach) +
                    " m (tool point " + fmt(d_tool) + " m from the shoulder)";
    const Eigen::Matrix<double, 6, 1> e = s.residual(s.tool_pose(result.q, nullptr));
    result.position_error_m = e.head<3>().norm();
    result.rotation_error_rad = e.tail<3>().norm() / kIkRotationScale;
    result.limit_margin_rad = limit_margin(arm, result.q);
    return result;
  }

  // Seeds in a fixed order: preferred, the fixed list, random ones.
  std::mt19937_64 rng(request.seed);
  const auto seed_at = [&](int k) {
    if (request.preferred) {
      if (k == 0) return s.clamp(*request.preferred);
      --k;
    }
    JointVector q;
    if (k < kNumFixedSeeds) {
      for (int i = 0; i < kArmJoints; ++i) q[i] = kFixedSeedsDeg[k][i] * kPi / 180.0;
      return s.clamp(q);
    }
    for (int i = 0; i < kArmJoints; ++i) {
      const double span = s.hi[i] - s.lo[i];
      q[i] = s.lo[i] + span * (kRandomShrink + (1 - 2 * kRandomShrink) * unit_draw(rng));
    }
    return q;
  };

  const auto better = [&](const JointVector& a, const JointVector& b) {
    if (request.preferred) {
      const JointVector p = s.clamp(*request.preferred);
      return (a - p).squaredNorm() < (b - p).squaredNorm();
    }
    return limit_margin(arm, a) > limit_margin(arm, b);
  };

  bool have_best = false;
  Solver::Run best;             // best converged run (clear of the floor, if one is set)
  Solver::Run closest;          // lowest residual when none converged
  int closest_index = -1, best_index = -1;
  double closest_cost = std::numeric_limits<double>::infinity();
  bool have_refused = false;    // with a floor: converged, but a link below the floor + margin
  Solver::Run least_into;       // ... the one with the largest clearance
  ArmClearance least_into_cl, best_cl;
  int least_into_index = -1, accepted = 0;
  for (int k = 0; k < request.num_seeds; ++k) {
    const Solver::Run r = s.run(seed_at(k));
    result.iterations += r.iterations;
    result.seeds_tried = k + 1;
    if (r.ok) {
      ++result.solutions_found;
      ArmClearance cl;
      if (request.floor_z) {
        cl = arm_table_clearance(arm, r.q, *request.floor_z);
        if (!(cl.clearance_m >= request.floor_margin)) {
          ++result.floor_refused;
          if (!have_refused || cl.clearance_m > least_into_cl.clearance_m) {
            least_into = r;
            least_into_cl = cl;
            least_into_index = k;
            have_refused = true;
          }
          continue;  // another seed may find a clear branch
        }
      }
      ++accepted;
      if (!have_best || better(r.q, best.q)) {
        best = r;
        best_cl = cl;
        best_index = k;
        have_best = true;
      }
      if (accepted >= request.solutions_to_compare) break;
    } else if (r.e.squaredNorm() < closest_cost) {
      closest_cost = r.e.squaredNorm();
      closest = r;
      closest_index = k;
    }
  }

  const Solver::Run& chosen = have_best ? best : have_refused ? least_into : closest;
  result.ok = have_best;
  result.q = chosen.q;
  result.seed_index = have_best ? best_index : have_refused ? least_into_index : closest_index;
  result.position_error_m = chosen.e.head<3>().norm();
  result.rotation_error_rad = chosen.e.tail<3>().norm() / kIkRotationScale;
  result.limit_margin_rad = limit_margin(arm, chosen.q);
  if (request.floor_z) {
    const ArmClearance cl = have_best      ? best_cl
                            : have_refused ? least_into_cl
                                           : arm_table_clearance(arm, chosen.q, *request.floor_z);
    result.floor_clearance_m = cl.clearance_m;
    result.floor_link = cl.link;
  }
  if (!have_best && have_refused) {
    const double c = least_into_cl.clearance_m;
    const std::string where = "arm link " + std::to_string(least_into_cl.link) + " would be ";
    const std::string floor = " (floor z " + fmt(*request.floor_z) + " m)";
    result.reason = c < 0 ? where + fmt(-c * 1000, 1) + " mm into the table" + floor
                          : where + "only " + fmt(c * 1000, 1) + " mm above the table, less than the " +
                                fmt(request.floor_margin * 1000, 1) + " mm margin" + floor;
    result.reason += (c < 0 ? ", the least of the " : ", the clearest of the ") +
                     std::to_string(result.floor_refused) + " IK solutions found in " +
                     std::to_string(result.seeds_tried) + " seeds" +
                     (c < 0 ? " (all hit it)" : " (all within the margin)");
  } else if (!have_best) {
    result.reason = "no solution within joint limits after " + std::to_string(result.seeds_tried) +
                    " seeds (" + std::to_string(result.iterations) +
                    " iterations); best residual " + fmt(result.position_error_m * 1000, 2) +
                    " mm, " + fmt(result.rotation_error_rad * 180 / kPi, 2) +
                    " deg; wrist centre " + fmt(d_wrist) + " m from the shoulder (reach " +
                    fmt(rb.reach) + " m)";
  }
  return result;
}

}  // namespace quadgrasp
