#include "gripper/gripper.hpp"

#include "common/strict_json.hpp"

#include <cmath>
#include <cstdint>
#include <cstdio>

namespace quadgrasp {
namespace {

using nlohmann::json;

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

// --- validation helpers (messages "<source>: <key> must be ..., got <value>") ---------------

void require_positive(const std::string& source, const std::string& key, double v) {
  if (!std::isfinite(v)) throw GripperError(source + ": " + key + " must be finite, got " + num(v));
  if (!(v > 0)) throw GripperError(source + ": " + key + " must be > 0, got " + num(v));
}

void require_non_negative(const std::string& source, const std::string& key, double v) {
  if (!std::isfinite(v)) throw GripperError(source + ": " + key + " must be finite, got " + num(v));
  if (!(v >= 0)) throw GripperError(source + ": " + key + " must be >= 0, got " + num(v));
}

void require_finite(const std::string& source, const std::string& key, double v) {
  if (!std::isfinite(v)) throw GripperError(source + ": " + key + " must be finite, got " + num(v));
}

using Reader = strict_json::Reader<GripperError>;

}  // namespace

Eigen::Isometry3d GripperModel::X_FG() const {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(flange.rotation_about_z_rad, Eigen::Vector3d::UnitZ()).matrix();
  X.translation() = Eigen::Vector3d(0, 0, flange.tool_length_m);
  return X;
}

void GripperModel::validate(const std::string& source) const {
  const char* axis[3] = {"[0]", "[1]", "[2]"};
  for (int i = 0; i < 3; ++i) require_positive(source, std::string("palm.size_m") + axis[i], palm.size_m[i]);
  for (int i = 0; i < 3; ++i) require_finite(source, std::string("palm.center_m") + axis[i], palm.center_m[i]);
  require_positive(source, "finger.thickness_m", finger.thickness_m);
  require_positive(source, "finger.width_m", finger.width_m);
  require_positive(source, "finger.length_m", finger.length_m);
  require_non_negative(source, "finger.tip_extension_m", finger.tip_extension_m);
  require_positive(source, "pad.width_m", pad.width_m);
  require_positive(source, "pad.length_m", pad.length_m);
  require_positive(source, "pad.thickness_m", pad.thickness_m);
  require_positive(source, "pad.stiffness_pa_per_m", pad.stiffness_pa_per_m);
  require_non_negative(source, "stroke.min_opening_m", stroke.min_opening_m);
  require_positive(source, "stroke.max_opening_m", stroke.max_opening_m);
  require_positive(source, "grip.max_force_n", grip.max_force_n);
  require_positive(source, "approach.distance_m", approach.distance_m);
  require_positive(source, "flange.tool_length_m", flange.tool_length_m);
  require_finite(source, "flange.rotation_about_z_rad", flange.rotation_about_z_rad);

  if (!(stroke.min_opening_m < stroke.max_opening_m))
    throw GripperError(source + ": stroke.min_opening_m must be < stroke.max_opening_m (" +
                       num(stroke.max_opening_m) + "), got " + num(stroke.min_opening_m));
  if (!(finger.length_m >= pad.length_m + finger.tip_extension_m))
    throw GripperError(source + ": finger.length_m must be >= pad.length_m + " +
                       "finger.tip_extension_m (" + num(pad.length_m + finger.tip_extension_m) +
                       ") so that the finger backs the whole pad, got " + num(finger.length_m));
  const double root_z = finger_tip_z() - finger.length_m;
  const double front_z = palm.center_m.z() + 0.5 * palm.size_m.z();
  if (std::abs(front_z - root_z) > 1e-6)
    throw GripperError(source + ": palm.center_m[2] must put the palm's front face at the finger " +
                       "roots, z = pad.length_m/2 + finger.tip_extension_m - finger.length_m = " +
                       num(root_z) + " (i.e. palm.center_m[2] = " +
                       num(root_z - 0.5 * palm.size_m.z()) + "), got front face z = " +
                       num(front_z));
}

bool operator==(const GripperModel& a, const GripperModel& b) {
  return a.name == b.name && a.palm.size_m == b.palm.size_m &&
         a.palm.center_m == b.palm.center_m && a.finger.thickness_m == b.finger.thickness_m &&
         a.finger.width_m == b.finger.width_m && a.finger.length_m == b.finger.length_m &&
         a.finger.tip_extension_m == b.finger.tip_extension_m && a.pad.width_m == b.pad.width_m &&
         a.pad.length_m == b.pad.length_m && a.pad.thickness_m == b.pad.thickness_m &&
         a.pad.stiffness_pa_per_m == b.pad.stiffness_pa_per_m &&
         a.pad.material == b.pad.material && a.stroke.min_opening_m == b.stroke.min_opening_m &&
         a.stroke.max_opening_m == b.stroke.max_opening_m &&
         a.grip.max_force_n == b.grip.max_force_n &&
         a.approach.distance_m == b.approach.distance_m &&
         a.flange.tool_length_m == b.flange.tool_length_m &&
         a.flange.rotation_about_z_rad == b.flange.rotation_about_z_rad;
}

namespace {
#define QG_GRIPPER_KEYS {"format", "name", "frame_G", "note", "palm", "finger", "pad", "stroke", "grip", "approach", "flange"}
GripperModel gripper_from_json(const Reader& r, const nlohmann::json& root, const std::string& path);
}  // namespace

GripperModel load_gripper(const std::string& path) {
  const Reader r(path);
  return gripper_from_json(r, r.parse_file("gripper file", QG_GRIPPER_KEYS), path);
}

GripperModel parse_gripper(const std::string& text, const std::string& source) {
  const Reader r(source);
  return gripper_from_json(r, r.parse_text(text, QG_GRIPPER_KEYS), source);
}

std::string gripper_hash(const GripperModel& m) {
  std::uint64_t h = 1469598103934665603ull;  // FNV-1a 64 over the name and every number
  auto feed = [&h](const void* data, std::size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) {
      h ^= p[i];
      h *= 1099511628211ull;
    }
  };
  feed(m.name.data(), m.name.size());
  const double v[] = {m.palm.size_m.x(), m.palm.size_m.y(), m.palm.size_m.z(), m.palm.center_m.x(),
                      m.palm.center_m.y(), m.palm.center_m.z(), m.finger.thickness_m, m.finger.width_m,
                      m.finger.length_m, m.finger.tip_extension_m, m.pad.width_m, m.pad.length_m,
                      m.pad.thickness_m, m.pad.stiffness_pa_per_m, m.stroke.min_opening_m,
                      m.stroke.max_opening_m, m.grip.max_force_n, m.approach.distance_m,
                      m.flange.tool_length_m, m.flange.rotation_about_z_rad};
  for (double x : v) {
    const double z = x == 0 ? 0.0 : x;  // -0 and +0 alike
    feed(&z, sizeof z);
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

namespace {
GripperModel gripper_from_json(const Reader& r, const nlohmann::json& root, const std::string& path) {
  const std::string format = r.text_or(root, "", "format", "");
  if (format != "quadgrasp-gripper-1")
    r.fail("format", "must be \"quadgrasp-gripper-1\", got \"" + format + "\"");

  GripperModel m;
  m.name = r.text_or(root, "", "name", "");
  const json& palm = r.section(root, "palm", {"size_m", "center_m", "sources", "note"});
  m.palm.size_m = r.vec<3>(palm, "palm.", "size_m");
  m.palm.center_m = r.vec<3>(palm, "palm.", "center_m");
  const json& finger = r.section(
      root, "finger",
      {"thickness_m", "width_m", "length_m", "tip_extension_m", "sources", "note"});
  m.finger.thickness_m = r.number(finger, "finger.", "thickness_m");
  m.finger.width_m = r.number(finger, "finger.", "width_m");
  m.finger.length_m = r.number(finger, "finger.", "length_m");
  m.finger.tip_extension_m = r.number(finger, "finger.", "tip_extension_m");
  const json& pad = r.section(root, "pad",
                              {"width_m", "length_m", "thickness_m", "stiffness_pa_per_m",
                               "material", "sources", "note"});
  m.pad.width_m = r.number(pad, "pad.", "width_m");
  m.pad.length_m = r.number(pad, "pad.", "length_m");
  m.pad.thickness_m = r.number(pad, "pad.", "thickness_m");
  m.pad.stiffness_pa_per_m = r.number(pad, "pad.", "stiffness_pa_per_m");
  m.pad.material = r.text_or(pad, "pad.", "material", "");
  const json& stroke =
      r.section(root, "stroke", {"min_opening_m", "max_opening_m", "sources", "note"});
  m.stroke.min_opening_m = r.number(stroke, "stroke.", "min_opening_m");
  m.stroke.max_opening_m = r.number(stroke, "stroke.", "max_opening_m");
  const json& grip = r.section(root, "grip", {"max_force_n", "sources", "note"});
  m.grip.max_force_n = r.number(grip, "grip.", "max_force_n");
  const json& approach = r.section(root, "approach", {"distance_m", "sources", "note"});
  m.approach.distance_m = r.number(approach, "approach.", "distance_m");
  const json& flange =
      r.section(root, "flange", {"tool_length_m", "rotation_about_z_rad", "sources", "note"});
  m.flange.tool_length_m = r.number(flange, "flange.", "tool_length_m");
  m.flange.rotation_about_z_rad = r.number(flange, "flange.", "rotation_about_z_rad");

  m.validate(path);
  return m;
}
#undef QG_GRIPPER_KEYS
}  // namespace

GripperModel default_gripper() { return GripperModel{}; }

std::vector<GripperBox> gripper_boxes(const GripperModel& model, double opening_m) {
  constexpr double kSlack = 1e-9;
  if (!std::isfinite(opening_m) || opening_m < model.stroke.min_opening_m - kSlack ||
      opening_m > model.stroke.max_opening_m + kSlack)
    throw std::invalid_argument("gripper_boxes: opening " + num(opening_m) +
                                " m is outside the stroke [" + num(model.stroke.min_opening_m) +
                                ", " + num(model.stroke.max_opening_m) + "] m");
  auto box = [](const char* part, const Eigen::Vector3d& centre, const Eigen::Vector3d& size) {
    GripperBox b;
    b.part = part;
    b.X_GB = Eigen::Isometry3d::Identity();
    b.X_GB.translation() = centre;
    b.size = size;
    return b;
  };
  const double half = 0.5 * opening_m;
  const double t_pad = model.pad.thickness_m, t_fin = model.finger.thickness_m;
  const double tip = model.finger_tip_z();
  const double finger_z = tip - 0.5 * model.finger.length_m;
  const Eigen::Vector3d pad_size(model.pad.width_m, t_pad, model.pad.length_m);
  const Eigen::Vector3d finger_size(model.finger.width_m, t_fin, model.finger.length_m);
  std::vector<GripperBox> out;
  out.reserve(5);
  out.push_back(box("palm", model.palm.center_m, model.palm.size_m));
  out.push_back(box("finger0", {0, -(half + t_pad + 0.5 * t_fin), finger_z}, finger_size));
  out.push_back(box("finger1", {0, +(half + t_pad + 0.5 * t_fin), finger_z}, finger_size));
  out.push_back(box("pad0", {0, -(half + 0.5 * t_pad), 0}, pad_size));
  out.push_back(box("pad1", {0, +(half + 0.5 * t_pad), 0}, pad_size));
  return out;
}

}  // namespace quadgrasp
