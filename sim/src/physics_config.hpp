// The simulator's physics parameters in one place (sim/config/physics.json, format
// "quadgrasp-sim-physics-1"): time step, solver, contact softness, the pad contact grid, the arm's
// link masses and servo gains, the gripper's masses and servo, the table, the motion speeds of a
// trial. The member defaults are the numbers of sim/config/physics.json (a test checks that they
// agree); field names are the JSON keys. sim/README.md explains every number and the derivation
// of the pad contacts' ERP/CFM from the gripper model's Winkler stiffness.
//
// Bad input (missing file, not JSON, a missing or unknown key, wrong type, a value out of range)
// throws PhysicsConfigError "<file>: <json key path> <what is wrong>, got <value>".
#pragma once

#include <Eigen/Core>

#include <array>
#include <stdexcept>
#include <string>

namespace quadgrasp::sim {

class PhysicsConfigError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

struct PhysicsConfig {
  double time_step_s = 0.004;
  double gravity_m_s2 = 9.81;            // along -z of W

  struct Solver {
    /// "quickstep": dWorldQuickStep (projected Gauss-Seidel, `iterations` sweeps); "step":
    /// dWorldStep (direct LCP, exact Coulomb pyramid; cost grows with rows^3).
    std::string type = "step";
    int iterations = 60;                 // dWorldQuickStep iterations
    double sor_w = 1.3;                  // over-relaxation
    double erp = 0.2;                    // joint error reduction (global)
    double cfm = 1e-9;                   // joint constraint force mixing (global)
  } solver;

  struct Contact {
    double max_correcting_vel_m_s = 0.5;
    double surface_layer_m = 1e-5;
    int max_per_pair = 32;               // ODE collider contacts per geom pair (not the pads)
    int table_max_contacts = 8;          // the object standing on the table
    double rigid_stiffness_n_per_m = 2e5;   // per contact point, table / rigid finger / palm / arm
    double rigid_damping_n_s_per_m = 200.0;
    double table_mu = 0.5;               // object-table friction
    double rigid_mu = 0.5;               // object against the rigid finger, palm, arm
    /// The object's collision mesh (pads, table, rigid parts): a mesh with more triangles is
    /// simplified (meshoptimizer) towards this many, moving no surface by more than
    /// collision_max_error_m; the full mesh stays for the mass properties and the pictures.
    int collision_max_triangles = 12000;
    double collision_max_error_m = 2e-5;
  } contact;

  struct Pad {
    /// Contact points across the pad width (x) and length (z): at most grid[0] x grid[1] ODE
    /// contacts per pad, each lumping subsamples x subsamples penetration samples.
    std::array<int, 2> grid{2, 2};
    int subsamples = 8;
    /// Kelvin-Voigt relaxation time c/k of the pad layer: damping per area = k * this.
    double damping_time_s = 0.002;
    /// Torsional friction per contact point (ODE rhoN, N*m per N), 0 = none: torsion about the
    /// pad normal comes from the distributed points' Coulomb friction (sim/README.md).
    double spinning_friction_m = 0.0;
    /// ODE bounds friction per contact in a box (|f1|, |f2| <= mu fn each), not a cone.
    /// "aligned": each point's first direction is that of its friction force in the previous
    /// step (initially perpendicular to its radius from the pad centre), which makes the limit
    /// the isotropic Coulomb |f| <= mu fn at equilibrium and couples torsion with the weight;
    /// "tangential": always perpendicular to the radius (exact for pure twisting, decoupled from
    /// the weight); "pyramid": ODE's default directions.
    std::string friction_directions = "aligned";
    /// "aligned": friction across the last direction, as a fraction of mu (0 < f <= 1).
    double aligned_cross_fraction = 0.2;
  } pad;

  struct Arm {
    /// Link masses J1..J7 (link i runs from joint i to joint i+1; link 7 is the wrist flange).
    std::array<double, 7> link_mass_kg{9.0, 8.0, 4.0, 3.5, 2.5, 1.5, 0.5};
    std::array<double, 7> link_radius_m{0.08, 0.08, 0.07, 0.065, 0.06, 0.055, 0.045};
    std::array<double, 7> max_torque_nm{400, 400, 200, 200, 80, 80, 80};
    double position_gain_1_s = 30.0;     // velocity command = qd_ref + gain * (q_ref - q)
    double max_joint_speed_rad_s = 2.0;
    /// "dynamic": every link a body, hinges with velocity motors (torque-limited) tracking the
    /// joint path; "kinematic": the links follow the joint path exactly (kinematic bodies: infinite
    /// mass for the contacts), no hinge constraints (sim/README.md: accuracy and speed).
    std::string drive = "kinematic";
  } arm;

  struct Gripper {
    double palm_mass_kg = 1.0;
    double finger_mass_kg = 0.08;        // each, with its pad
    double position_gain_1_s = 40.0;
    double max_finger_speed_m_s = 0.05;
  } gripper;

  struct Table {
    Eigen::Vector3d size_m{0.6, 1.0, 0.05};   // x, y, thickness
    Eigen::Vector2d center_xy_m{0.75, 0.0};   // in W; the top is at the trial's table height
  } table;

  struct Motion {
    double cartesian_speed_m_s = 0.15;   // pre-grasp move, approach, lift (peak of a smooth ramp)
    double waypoint_spacing_m = 0.01;    // IK waypoints along a straight line
    double ready_height_m = 0.10;        // start this far above the pre-grasp pose (if reachable)
    double settle_s = 0.2;               // after each motion
    double close_timeout_s = 2.0;
    double max_joint_step_rad = 0.25;    // a larger jump between waypoints: no continuous path
  } motion;

  /// Throws PhysicsConfigError "<source>: <key> <problem>, got <value>".
  void validate(const std::string& source = "physics config") const;
};

/// Read and validate (strict: every number required, unknown keys refused; "note" and
/// "sources" strings allowed anywhere).
PhysicsConfig load_physics_config(const std::string& path);

/// PhysicsConfig{} (the numbers of sim/config/physics.json).
PhysicsConfig default_physics_config();

}  // namespace quadgrasp::sim
