// Gripper model (used by stages 6 collision, 7 contact and 8 handfit): a two-finger parallel
// gripper with flat soft pads, read from models/gripper.json. In: a JSON file (or the built-in
// default, the same numbers). Out: a GripperModel in SI units, and the gripper's parts as
// oriented boxes in the gripper frame G for a given opening.
//
// Frame G (bus contract): origin at the grasp point, midway between the two pad centres;
// z = approach direction (from the palm towards the object); y = closing direction (from finger
// 0's pad towards finger 1's pad); x = y cross z. Pad 0's contact face lies at y = -opening/2
// facing +y, pad 1's at y = +opening/2 facing -y; each pad is centred at x = 0, z = 0 and spans
// pad.width_m along x and pad.length_m along z. Behind each pad (larger |y|) is the pad layer
// (pad.thickness_m), then the rigid finger, which runs back along -z from its tip
// (z = pad.length_m/2 + finger.tip_extension_m) to the palm's front face. The palm is a box at
// negative z. X_FG (PA10 flange F to G) keeps G's z = F's z, G's origin tool_length_m along it.
//
// Bad input (missing file, not JSON, missing or unknown key, wrong type, a size <= 0 or not
// finite, min stroke >= max, a palm that does not meet the finger roots) throws GripperError
// with a message "<file>: <json key path> <what is wrong>, got <value>".
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <stdexcept>
#include <string>
#include <vector>

namespace quadgrasp {

/// Bad gripper description (file or struct). what() names the source and the JSON key.
class GripperError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The gripper in SI units. The member defaults are the numbers of models/gripper.json (a test
/// checks that they agree); the field names are the JSON keys, so messages name both.
struct GripperModel {
  std::string name = "generic two-finger parallel gripper with flat soft pads";

  struct Palm {
    Eigen::Vector3d size_m{0.06, 0.21, 0.06};    // box edge lengths along G's x, y, z
    Eigen::Vector3d center_m{0.0, 0.0, -0.11};   // box centre in G (front face meets fingers)
  } palm;

  struct Finger {
    double thickness_m = 0.010;      // along y, behind the pad layer
    double width_m = 0.020;          // along x
    double length_m = 0.100;         // along z, from the palm's front face to the tip
    double tip_extension_m = 0.005;  // how far the tip extends past the pad's far end (+z), >= 0
  } finger;

  struct Pad {
    double width_m = 0.020;          // along x
    double length_m = 0.030;         // along z
    double thickness_m = 0.005;      // soft layer, along y
    double stiffness_pa_per_m = 1.0e8;  // Winkler k: pressure = k * penetration
    std::string material = "silicone rubber, Shore A about 20-30, flat, bonded to the finger";
  } pad;

  struct Stroke {
    double min_opening_m = 0.0;      // pad face to pad face
    double max_opening_m = 0.15;
  } stroke;

  struct Grip {
    double max_force_n = 100.0;
  } grip;

  struct Approach {
    double distance_m = 0.10;        // pre-grasp pose = grasp pose moved by -distance_m along z
  } approach;

  struct Flange {
    double tool_length_m = 0.14;         // G's origin along the flange's z
    double rotation_about_z_rad = 0.0;   // G's x, y turned about the common z
  } flange;

  /// PA10 flange F to G: rotation about z by flange.rotation_about_z_rad, then tool_length_m
  /// along z. G's z equals F's z by construction.
  Eigen::Isometry3d X_FG() const;

  /// z of the finger tips in G: pad.length_m / 2 + finger.tip_extension_m.
  double finger_tip_z() const { return 0.5 * pad.length_m + finger.tip_extension_m; }

  /// Throws GripperError "<source>: <key> must be ..., got <value>" on the first bad field:
  /// every size > 0 and finite, finger.tip_extension_m >= 0, finger.length_m >=
  /// pad.length_m + tip_extension_m, palm front face (center z + size z / 2) at the finger roots
  /// (finger_tip_z() - finger.length_m) within 1e-6 m, 0 <= min opening < max opening,
  /// max force > 0, approach distance > 0, tool length > 0, rotation finite.
  void validate(const std::string& source = "gripper model") const;
};

/// Exact equality of every field (doubles compared with ==).
bool operator==(const GripperModel& a, const GripperModel& b);
inline bool operator!=(const GripperModel& a, const GripperModel& b) { return !(a == b); }

/// Read and validate a gripper file (models/gripper.json format "quadgrasp-gripper-1"). Every
/// numeric key is required; "sources", "note" and the descriptive strings are optional; unknown
/// keys are refused (a typo must not silently fall back to a default). Throws GripperError.
GripperModel load_gripper(const std::string& path);

/// The same from the file's text (a description that came in a message); `source` names it in
/// the messages.
GripperModel parse_gripper(const std::string& text, const std::string& source);

/// Content hash of a gripper (its name and every number): FNV-1a 64, 16 hex digits. The same
/// description gives the same hash whether it was read from a file or a message.
std::string gripper_hash(const GripperModel& model);

/// The built-in default: GripperModel{} (the same numbers as models/gripper.json).
GripperModel default_gripper();

/// One part of the gripper as an oriented box in G: the box spans +-size/2 about X_GB's origin
/// along X_GB's axes. Parts: "palm", "finger0", "finger1", "pad0", "pad1".
struct GripperBox {
  std::string part;
  Eigen::Isometry3d X_GB = Eigen::Isometry3d::Identity();
  Eigen::Vector3d size = Eigen::Vector3d::Zero();
};

/// The five parts at the given pad-to-pad opening, in the order palm, finger0, finger1, pad0,
/// pad1. All boxes are axis-aligned in G (X_GB is a pure translation). Pad i (s = -1 for i = 0,
/// +1 for i = 1) spans y from s*opening/2 to s*(opening/2 + pad.thickness_m); finger i spans the
/// next finger.thickness_m in |y| and z from finger_tip_z() - finger.length_m to finger_tip_z().
/// Throws std::invalid_argument unless opening is finite and within
/// [stroke.min_opening_m, stroke.max_opening_m] (1e-9 m slack): the stroke is what the jaws can
/// do, so an opening outside it is a caller's error, not a pose to check.
std::vector<GripperBox> gripper_boxes(const GripperModel& model, double opening_m);

}  // namespace quadgrasp
