#include "service/service.hpp"

#include "clustering/cluster.hpp"
#include "gripper/gripper.hpp"
#include "mesh/properties.hpp"
#include "render/render.hpp"
#include "service/snapshot_render.hpp"

#include <nlohmann/json.hpp>
#include <quadgrasp/grasp_candidate.hpp>
#include <quadgrasp/status.hpp>

#include <Eigen/Geometry>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <list>
#include <map>
#include <sstream>
#include <tuple>
#include <unordered_map>

namespace quadgrasp {
namespace fs = std::filesystem;
using Status = quadgrasp::status;

namespace {

int64_t now_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch()).count();
}

std::string num(double v, int precision = 6) {
  std::ostringstream s;
  s.precision(precision);
  s << v;
  return s.str();
}

/// A request that cannot be served: status code + message, turned into the error reply.
using Refusal = RequestError;

void check_object_id(const std::string& id) {
  if (!valid_object_id(id))
    throw Refusal{Status::ERROR_BAD_REQUEST,
                  "object_id \"" + id.substr(0, 80) + "\" must be 1..64 characters of [A-Za-z0-9_.-]"};
}

bool is_inside(const fs::path& p, const fs::path& root) {
  auto r = root.begin(), q = p.begin();
  for (; r != root.end(); ++r, ++q) {
    if (r->empty()) continue;  // a trailing separator
    if (q == p.end() || *q != *r) return false;
  }
  return true;
}

double units_factor(int8_t units) {
  switch (units) {
    case quadgrasp::object_load::UNITS_M: return 1.0;
    case quadgrasp::object_load::UNITS_MM: return 1e-3;
    case quadgrasp::object_load::UNITS_CM: return 1e-2;
    case quadgrasp::object_load::UNITS_INCH: return 0.0254;
    default: return 0.0;
  }
}

void quaternion_of(const Eigen::Matrix3d& R, double q[4]) {
  Eigen::Quaterniond e(R);
  e.normalize();
  if (e.w() < 0) e.coeffs() *= -1.0;
  q[0] = e.w(); q[1] = e.x(); q[2] = e.y(); q[3] = e.z();
}

template <class Msg>
std::string encode_to_string(const Msg& m) {
  std::string out(static_cast<std::size_t>(m.getEncodedSize()), '\0');
  m.encode(out.data(), 0, static_cast<int>(out.size()));
  return out;
}

}  // namespace

// ------------------------------------------------------------------------------------------
// Configuration and URIs

ServiceConfig ServiceConfig::from_json(const std::string& text) {
  ServiceConfig c;
  if (text.empty()) return c;
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const std::exception& e) {
    throw ServiceConfigError(std::string("planner configuration: not valid JSON: ") + e.what());
  }
  if (!j.is_object()) throw ServiceConfigError("planner configuration: must be a JSON object");
  auto want = [](const nlohmann::json& v, bool ok, const std::string& key, const char* what) {
    if (!ok) throw ServiceConfigError("planner configuration: \"" + key + "\" must be " + what + ", got " + v.dump());
  };
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& k = it.key();
    const nlohmann::json& v = it.value();
    if (k == "instance_id") {
      want(v, v.is_string(), k, "a string");
      c.instance_id = v.get<std::string>();
    } else if (k == "model_roots") {
      want(v, v.is_array(), k, "an array of folder paths");
      c.model_roots.clear();
      for (const auto& r : v) {
        want(r, r.is_string(), k, "an array of folder paths");
        c.model_roots.push_back(r.get<std::string>());
      }
    } else if (k == "gripper_file") {
      want(v, v.is_string(), k, "a string");
      c.gripper_file = v.get<std::string>();
    } else if (k == "max_triangles" || k == "max_objects" || k == "plan_cache" || k == "max_reply_bytes" ||
               k == "max_image_side") {
      want(v, v.is_number_integer() && v.get<long long>() > 0, k, "a positive integer");
      const auto n = v.get<long long>();
      if (k == "max_triangles") c.max_triangles = static_cast<std::size_t>(n);
      else if (k == "max_objects") c.max_objects = static_cast<std::size_t>(n);
      else if (k == "plan_cache") c.plan_cache = static_cast<std::size_t>(n);
      else if (k == "max_reply_bytes") c.max_reply_bytes = static_cast<std::size_t>(n);
      else c.max_image_side = static_cast<int>(std::min<long long>(n, 1 << 15));
    } else {
      throw ServiceConfigError("planner configuration: unknown key \"" + k +
                               "\" (known: instance_id, model_roots, gripper_file, max_triangles, max_objects, "
                               "plan_cache, max_reply_bytes, max_image_side)");
    }
  }
  c.validate();
  return c;
}

void ServiceConfig::validate() const {
  if (instance_id.empty()) throw ServiceConfigError("planner configuration: instance_id is empty");
  for (const std::string& r : model_roots) {
    std::error_code ec;
    if (r.empty() || !fs::is_directory(r, ec))
      throw ServiceConfigError("planner configuration: model root \"" + r + "\" is not a folder");
  }
  if (max_triangles == 0 || max_objects == 0 || plan_cache == 0 || max_reply_bytes < 1024 || max_image_side < 16)
    throw ServiceConfigError("planner configuration: limits must be positive (max_reply_bytes >= 1024, "
                             "max_image_side >= 16)");
}

std::string resolve_model_uri(const std::string& uri, const std::vector<std::string>& roots) {
  if (uri.empty()) throw UriError(Status::ERROR_BAD_REQUEST, "empty mesh URI");
  if (uri.size() > 4096) throw UriError(Status::ERROR_BAD_REQUEST, "mesh URI longer than 4096 characters");
  if (uri.find('\0') != std::string::npos)
    throw UriError(Status::ERROR_BAD_REQUEST, "mesh URI contains a NUL character");
  if (roots.empty())
    throw UriError(Status::ERROR_FORBIDDEN, "mesh URI \"" + uri + "\" refused: this planner has no model roots "
                                             "(start it with --model-root DIR)");
  std::string path = uri;
  bool absolute = false;
  if (uri.rfind("file://", 0) == 0) {
    path = uri.substr(7);
    if (path.empty() || path[0] != '/')
      throw UriError(Status::ERROR_BAD_REQUEST, "mesh URI \"" + uri + "\": file:// needs an absolute path (file:///...)");
    absolute = true;
  } else if (uri.find("://") != std::string::npos) {
    throw UriError(Status::ERROR_UNSUPPORTED, "mesh URI \"" + uri + "\": only relative paths and file:/// are supported");
  } else if (!uri.empty() && uri[0] == '/') {
    absolute = true;
  }
  std::vector<fs::path> canon_roots;
  for (const std::string& r : roots) {
    std::error_code ec;
    fs::path c = fs::canonical(r, ec);
    if (!ec) canon_roots.push_back(c);
  }
  auto inside_any = [&](const fs::path& p) {
    for (const fs::path& r : canon_roots)
      if (is_inside(p, r)) return true;
    return false;
  };
  std::vector<fs::path> tries;
  if (absolute) tries.push_back(fs::path(path));
  else
    for (const fs::path& r : canon_roots) tries.push_back(r / path);
  bool forbidden = false;
  for (const fs::path& t : tries) {
    // Resolve "..", "." and symlinks as far as the path exists, then check the containment.
    std::error_code ec;
    const fs::path w = fs::weakly_canonical(t, ec);
    if (ec) continue;
    if (!inside_any(w)) {
      forbidden = true;
      continue;
    }
    if (fs::is_regular_file(w, ec)) return w.string();
  }
  if (forbidden)
    throw UriError(Status::ERROR_FORBIDDEN, "mesh URI \"" + uri + "\" resolves outside the model roots: refused");
  throw UriError(Status::ERROR_NOT_FOUND, "mesh URI \"" + uri + "\": no such file in the model roots");
}

// ------------------------------------------------------------------------------------------
// Settings

PlannerSettings settings_from_message(const quadgrasp::planner_settings& m, const PlannerSettings& defaults) {
  PlannerSettings s = defaults;
  auto finite = [](double v, const char* field) {
    if (!std::isfinite(v)) throw PlanError(std::string("planner settings: ") + field + " is not finite");
  };
  if (m.num_error_levels < 0) throw PlanError("planner settings: num_error_levels is negative");
  if (m.num_error_levels > 0) {
    s.error_levels.assign(m.error_levels_m.begin(), m.error_levels_m.end());
    for (std::size_t i = 0; i < s.error_levels.size(); ++i) {
      const double e = s.error_levels[i];
      if (!(e > 0 && e <= 0.1))
        throw PlanError("planner settings: error_levels_m[" + std::to_string(i) + "] must be in (0, 0.1] m, got " + num(e));
      if (i > 0 && !(e > s.error_levels[i - 1]))
        throw PlanError("planner settings: error_levels_m must be finest first (increasing), got " + num(s.error_levels[i - 1]) +
                        " then " + num(e));
    }
  }
  finite(m.pad_depth_m, "pad_depth_m");
  if (m.pad_depth_m != 0) s.pad_depth = m.pad_depth_m;
  finite(m.friction_mu, "friction_mu");
  if (m.friction_mu != 0) s.friction_mu = m.friction_mu;
  finite(m.grip_force_n, "grip_force_n");
  if (m.grip_force_n != 0) s.grip_force = m.grip_force_n;
  if (m.stress_method < 0 || m.stress_method > 3)
    throw PlanError("planner settings: stress_method must be 0..3, got " + std::to_string(m.stress_method));
  if (m.stress_method != 0) s.stress_method = static_cast<StressMethod>(m.stress_method);
  if (m.candidates != quadgrasp::planner_settings::CANDIDATES_SEARCH &&
      m.candidates != quadgrasp::planner_settings::CANDIDATES_PAPER)
    throw PlanError("planner settings: candidates must be 0 (search) or 1 (paper), got " + std::to_string(m.candidates));
  s.candidates = static_cast<CandidateMode>(m.candidates);
  // A whole gripper description, then the overrides on top of it.
  if (m.gripper_json.size() > 65536)
    throw PlanError("planner settings: gripper_json is " + std::to_string(m.gripper_json.size()) +
                    " bytes, more than a gripper description needs (at most 65536)");
  if (!m.gripper_json.empty()) {
    try {
      s.gripper = parse_gripper(m.gripper_json, "planner settings: gripper_json");
    } catch (const GripperError& e) {
      throw PlanError(e.what());
    }
  }
  // Gripper overrides: a negative or non-finite value is an error, not "default".
  const std::pair<double, const char*> overrides[] = {{m.stroke_m, "stroke_m"},
                                                      {m.pad_width_m, "pad_width_m"},
                                                      {m.pad_length_m, "pad_length_m"},
                                                      {m.pad_stiffness_pa_m, "pad_stiffness_pa_m"},
                                                      {m.max_force_n, "max_force_n"}};
  for (const auto& [v, field] : overrides) {
    finite(v, field);
    if (v < 0) throw PlanError(std::string("planner settings: ") + field + " must be >= 0 (0 = default), got " + num(v));
  }
  if (m.stroke_m != 0) s.gripper.stroke.max_opening_m = m.stroke_m;
  if (m.pad_width_m != 0) s.gripper.pad.width_m = m.pad_width_m;
  if (m.pad_length_m != 0) {
    // The finger must stay at least as long as the pad plus its tip extension.
    s.gripper.pad.length_m = m.pad_length_m;
    s.gripper.finger.length_m = std::max(s.gripper.finger.length_m, m.pad_length_m + s.gripper.finger.tip_extension_m);
    // Keep the palm's front face at the finger roots.
    const double root = s.gripper.finger_tip_z() - s.gripper.finger.length_m;
    s.gripper.palm.center_m.z() = root - 0.5 * s.gripper.palm.size_m.z();
  }
  if (m.pad_stiffness_pa_m != 0) s.gripper.pad.stiffness_pa_per_m = m.pad_stiffness_pa_m;
  if (m.max_force_n != 0) s.gripper.grip.max_force_n = m.max_force_n;
  if (s.gripper.stroke.max_opening_m > 2.0)
    throw PlanError("planner settings: stroke_m must be at most 2 m, got " + num(s.gripper.stroke.max_opening_m));
  if (s.gripper.pad.width_m > 0.5 || s.gripper.pad.length_m > 0.5)
    throw PlanError("planner settings: pad_width_m and pad_length_m must be at most 0.5 m");
  if (m.max_candidates < 0)
    throw PlanError("planner settings: max_candidates must be >= 0, got " + std::to_string(m.max_candidates));
  s.max_candidates = 0;  // the service trims the reply itself (see plan())
  s.seed = static_cast<std::uint64_t>(m.seed);
  if (m.surface_types != 0) {
    if (m.surface_types & ~0x7e)
      throw PlanError("planner settings: surface_types must be a mask of 1 << 1..6, got " +
                      std::to_string(m.surface_types));
    s.surface_types = m.surface_types;
  }
  s.support_plane = !m.no_support_plane;
  finite(m.support_plane_height_m, "support_plane_height_m");
  if (std::abs(m.support_plane_height_m) > 10.0)
    throw PlanError("planner settings: support_plane_height_m must be within 10 m of the arm's base, got " +
                    num(m.support_plane_height_m));
  if (m.support_plane_height_m != 0) s.support_plane_height = m.support_plane_height_m;
  for (int i = 0; i < 3; ++i) {
    finite(m.placement_position_m[i], "placement_position_m");
    if (std::abs(m.placement_position_m[i]) > 10.0)
      throw PlanError("planner settings: placement_position_m must be within 10 m of the arm's base (the PA10 reaches "
                      "about 1 m), got " + num(m.placement_position_m[i]) + " in component " + std::to_string(i));
  }
  for (int i = 0; i < 4; ++i) finite(m.placement_quaternion[i], "placement_quaternion");
  const Eigen::Vector3d p(m.placement_position_m[0], m.placement_position_m[1], m.placement_position_m[2]);
  const Eigen::Vector4d q(m.placement_quaternion[0], m.placement_quaternion[1], m.placement_quaternion[2],
                          m.placement_quaternion[3]);
  if (!p.isZero() || !q.isZero()) {
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    if (!q.isZero()) {
      if (std::abs(q.norm() - 1.0) > 1e-3)
        throw PlanError("planner settings: placement_quaternion must be a unit quaternion (w,x,y,z), norm " +
                        num(q.norm()));
      X.linear() = Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
    }
    // An all-zero position with a rotation keeps the default position.
    X.translation() = p.isZero() ? defaults.X_WO.translation() : p;
    s.X_WO = X;
  }
  s.validate();
  return s;
}

// ------------------------------------------------------------------------------------------
// The service

namespace {

struct Object {
  std::string id, name;
  std::shared_ptr<const Mesh> mesh;
  std::string hash;
  double friction = 0.0;        // 0 = default
  double mass = 0.0, volume = 0.0;
  double lift_mass = 0.0;        // the planner's lift check: mass, or 0 (open mesh, no mass given)
  Eigen::Vector3d com = Eigen::Vector3d::Zero();
  quadgrasp::object_status status;  // the reply it was loaded with (request fields blank)
  std::shared_ptr<const MergeTree> tree;  // made on the first snapshot that needs clusters
  // Plans of this object by plan request id (for snapshots), latest last.
  std::list<std::pair<std::string, std::string>> plans;  // (request id, plan cache key)
};

struct PlanEntry {
  quadgrasp::grasp_plan reply;  // request fields blank
  std::shared_ptr<const PlanResult> result;
  PlannerSettings settings;
};

}  // namespace

struct PlannerService::Impl {
  ServiceConfig config;
  PlannerSettings defaults;
  Planner planner;
  SnapshotRenderer renderer;
  std::list<Object> objects;  // most recently used first
  std::list<std::pair<std::string, std::shared_ptr<PlanEntry>>> plan_cache;  // most recent first

  Object* find_object(const std::string& id) {
    for (auto it = objects.begin(); it != objects.end(); ++it)
      if (it->id == id) {
        objects.splice(objects.begin(), objects, it);
        return &objects.front();
      }
    return nullptr;
  }
  std::shared_ptr<PlanEntry> find_plan(const std::string& key) {
    for (auto it = plan_cache.begin(); it != plan_cache.end(); ++it)
      if (it->first == key) {
        plan_cache.splice(plan_cache.begin(), plan_cache, it);
        return it->second;
      }
    return nullptr;
  }
  void put_plan(const std::string& key, std::shared_ptr<PlanEntry> e) {
    plan_cache.remove_if([&](const auto& p) { return p.first == key; });  // a no_cache re-plan replaces it
    plan_cache.emplace_front(key, std::move(e));
    while (plan_cache.size() > config.plan_cache) plan_cache.pop_back();
  }

};

PlannerService::PlannerService(ServiceConfig config) : impl_(std::make_unique<Impl>()) {
  config.validate();
  impl_->config = std::move(config);
  if (!impl_->config.gripper_file.empty()) {
    try {
      impl_->defaults.gripper = load_gripper(impl_->config.gripper_file);
    } catch (const std::exception& e) {
      throw ServiceConfigError(std::string("planner configuration: gripper_file: ") + e.what());
    }
  }
  impl_->defaults.validate();
  impl_->planner.set_cache_capacity(std::max<std::size_t>(4, std::min<std::size_t>(impl_->config.max_objects, 16)));
}

PlannerService::~PlannerService() = default;
const ServiceConfig& PlannerService::config() const { return impl_->config; }
std::size_t PlannerService::objects_loaded() const { return impl_->objects.size(); }

bool valid_object_id(const std::string& id) {
  if (id.empty() || id.size() > 64) return false;
  for (char c : id)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.' || c == '-')) return false;
  return true;
}

MessageMesh mesh_from_message(const MeshSource& r, const std::vector<std::string>& model_roots,
                              std::size_t max_triangles) {
  MessageMesh out;
  if (!std::isfinite(r.scale) || r.scale < 0)
    throw Refusal{Status::ERROR_BAD_REQUEST, "scale must be positive and finite (0 = 1), got " + num(r.scale)};
  const double user_scale = r.scale == 0 ? 1.0 : r.scale;
  if (r.units != quadgrasp::object_load::UNITS_AUTO && units_factor(r.units) == 0)
    throw Refusal{Status::ERROR_BAD_REQUEST, "units must be one of UNITS_AUTO..UNITS_INCH (0..4), got " +
                                                 std::to_string(r.units)};
  if (r.up_axis < quadgrasp::object_load::UP_FILE || r.up_axis > quadgrasp::object_load::UP_Z)
    throw Refusal{Status::ERROR_BAD_REQUEST, "up_axis must be one of UP_FILE, UP_X, UP_Y, UP_Z (0..3), got " +
                                                 std::to_string(r.up_axis)};
  MeshLoadOptions lo;
  lo.max_triangles = max_triangles;
  lo.scale = user_scale * (r.units == quadgrasp::object_load::UNITS_AUTO ? 1.0 : units_factor(r.units));
  lo.up = r.up_axis == quadgrasp::object_load::UP_X   ? UpAxis::kX
          : r.up_axis == quadgrasp::object_load::UP_Y ? UpAxis::kY
          : r.up_axis == quadgrasp::object_load::UP_Z ? UpAxis::kZ
                                                      : UpAxis::kFile;

  auto build = [&](const MeshLoadOptions& o) -> Mesh {
    if (!r.uri.empty()) {
      std::string& path = out.path;
      try {
        path = resolve_model_uri(r.uri, model_roots);
      } catch (const UriError& e) {
        throw Refusal{static_cast<int8_t>(e.status()), e.what()};
      }
      std::error_code ec;
      const auto bytes = fs::file_size(path, ec);
      if (!ec && bytes > (std::uintmax_t(1) << 30))
        throw Refusal{Status::ERROR_TOO_LARGE, "mesh file \"" + r.uri + "\" is over 1 GiB"};
      // A turned mesh is stood on z = 0.
      MeshLoadOptions fo = o;
      std::string why;
      if (fo.up == UpAxis::kFile) std::tie(fo.up, why) = declared_up_axis(path);
      fo.stand = fo.up != UpAxis::kZ;
      Mesh m = load_mesh(path, fo);
      if (!why.empty()) m.report.up_source = why;
      return m;
    }
    static const quadgrasp::mesh_data kNoMesh{};
    const quadgrasp::mesh_data& m = r.mesh ? *r.mesh : kNoMesh;
    if (m.num_vertices <= 0 || m.num_triangles <= 0)
      throw Refusal{Status::ERROR_MESH, "the object has neither a uri nor an inline mesh (empty mesh: " +
                                            std::to_string(m.num_vertices) + " vertices, " +
                                            std::to_string(m.num_triangles) + " triangles)"};
    if (static_cast<std::size_t>(m.num_triangles) > max_triangles)
      throw Refusal{Status::ERROR_TOO_LARGE, "inline mesh has " + std::to_string(m.num_triangles) +
                                                 " triangles, more than this planner's limit of " +
                                                 std::to_string(max_triangles) +
                                                 " (send it by uri, or simplify it)"};
    if (static_cast<long long>(m.num_coords) != 3LL * m.num_vertices)
      throw Refusal{Status::ERROR_BAD_REQUEST, "mesh.num_coords (" + std::to_string(m.num_coords) +
                                                   ") must be 3 * num_vertices (" + std::to_string(m.num_vertices) + ")"};
    if (static_cast<long long>(m.num_indices) != 3LL * m.num_triangles)
      throw Refusal{Status::ERROR_BAD_REQUEST, "mesh.num_indices (" + std::to_string(m.num_indices) +
                                                   ") must be 3 * num_triangles (" + std::to_string(m.num_triangles) + ")"};
    std::vector<Eigen::Vector3d> v(static_cast<std::size_t>(m.num_vertices));
    for (std::size_t i = 0; i < v.size(); ++i) {
      v[i] = Eigen::Vector3d(m.xyz[3 * i], m.xyz[3 * i + 1], m.xyz[3 * i + 2]);
      if (!v[i].allFinite())
        throw Refusal{Status::ERROR_MESH, "inline mesh: vertex " + std::to_string(i) + " is not finite"};
    }
    std::vector<Eigen::Vector3i> t(static_cast<std::size_t>(m.num_triangles));
    for (std::size_t i = 0; i < t.size(); ++i) {
      for (int k = 0; k < 3; ++k) {
        const int32_t idx = m.indices[3 * i + static_cast<std::size_t>(k)];
        if (idx < 0 || idx >= m.num_vertices)
          throw Refusal{Status::ERROR_BAD_REQUEST, "inline mesh: triangle " + std::to_string(i) + " has vertex index " +
                                                       std::to_string(idx) + ", outside 0.." +
                                                       std::to_string(m.num_vertices - 1)};
        t[i][k] = idx;
      }
    }
    MeshLoadOptions io = o;
    io.stand = io.up == UpAxis::kX || io.up == UpAxis::kY;
    io.round_to_float32 = true;  // as load_mesh does: the same mesh as its file gives
    return build_mesh(std::move(v), std::move(t), "inline mesh", io);
  };

  Mesh mesh = build(lo);
  double& total_scale = out.total_scale;
  int8_t& units_used = out.units_used;
  std::vector<std::string>& warnings = out.warnings;
  total_scale = lo.scale;
  units_used = r.units == quadgrasp::object_load::UNITS_AUTO ? quadgrasp::object_load::UNITS_M : r.units;
  if (r.units == quadgrasp::object_load::UNITS_AUTO && mesh.report.suggested_scale != 1.0) {
    const double f = mesh.report.suggested_scale;
    lo.scale *= f;
    mesh = build(lo);
    total_scale = lo.scale;
    units_used = std::abs(f - 1e-3) < 1e-12   ? quadgrasp::object_load::UNITS_MM
                 : std::abs(f - 1e-2) < 1e-12 ? quadgrasp::object_load::UNITS_CM
                                              : quadgrasp::object_load::UNITS_M;
    warnings.push_back("units guessed from the size: coordinates multiplied by " + num(f) +
                       " (set units to say what they are)");
  }
  if (mesh.report.up_axis != 'z') {
    out.turned = std::string(1, mesh.report.up_axis) + " up (" + mesh.report.up_source + ") turned to z, stood on z = 0";
    if (mesh.report.stand_shift != 0) out.turned += " (z + " + num(mesh.report.stand_shift) + " m)";
  }
  if (!out.path.empty()) {
    try {
      out.bundled = bundled_by_path(out.path);
    } catch (const ManifestError& e) {
      warnings.push_back(std::string("the bundled manifest beside the mesh cannot be read: ") + e.what());
    }
  }
  const double diag = mesh.bbox_diagonal();
  if (!(diag >= 0.005 && diag <= 3.0))
    throw Refusal{Status::ERROR_MESH, "absurd size after units and scale: bounding-box diagonal " + num(diag) +
                                          " m (a graspable object is 0.005..3 m; set units or scale)"};
  out.mesh = std::move(mesh);
  return out;
}

quadgrasp::object_status PlannerService::load(const quadgrasp::object_load& r) {
  const auto t0 = std::chrono::steady_clock::now();
  quadgrasp::object_status st{};
  st.request_id = r.request_id;
  st.sender = r.sender;
  st.responder = impl_->config.instance_id;
  st.object_id = r.object_id;
  auto fail = [&](int8_t code, const std::string& message) {
    st.status = code;
    st.message = message;
    st.mesh_hash.clear();
    st.num_warnings = 0;
    st.warnings.clear();
    st.utime = now_us();
    return st;
  };
  try {
    check_object_id(r.object_id);
    if (!std::isfinite(r.mass_kg) || r.mass_kg < 0 || r.mass_kg > 1e4)
      throw Refusal{Status::ERROR_BAD_REQUEST, "mass_kg must be in [0, 1e4] (0 = from density), got " + num(r.mass_kg)};
    if (!std::isfinite(r.density_kg_m3) || r.density_kg_m3 < 0 || r.density_kg_m3 > 1e5)
      throw Refusal{Status::ERROR_BAD_REQUEST, "density_kg_m3 must be in [0, 1e5] (0 = 1000), got " + num(r.density_kg_m3)};
    if (!std::isfinite(r.friction) || r.friction < 0 || r.friction > 5)
      throw Refusal{Status::ERROR_BAD_REQUEST, "friction must be in [0, 5] (0 = 0.5), got " + num(r.friction)};
    MessageMesh got = mesh_from_message(MeshSource{r.uri, &r.mesh, r.scale, r.units, r.up_axis},
                                        impl_->config.model_roots, impl_->config.max_triangles);
    std::vector<std::string> warnings = std::move(got.warnings);
    const double total_scale = got.total_scale;
    const int8_t units = got.units_used;
    Mesh mesh = std::move(got.mesh);
    for (const std::string& w : mesh.report.warnings) warnings.push_back(w);
    const std::string hash = mesh_hash(mesh);

    if (Object* old = impl_->find_object(r.object_id)) {
      if (old->hash == hash && !r.replace) {
        quadgrasp::object_status again = old->status;
        again.request_id = r.request_id;
        again.sender = r.sender;
        again.responder = impl_->config.instance_id;
        again.message = "already loaded with the same mesh: " + again.message;
        again.utime = now_us();
        return again;
      }
      if (!r.replace)
        throw Refusal{Status::ERROR_DUPLICATE, "object_id \"" + r.object_id +
                                                   "\" is already loaded with another mesh (set replace to replace it)"};
      impl_->objects.pop_front();  // find_object moved it to the front
    }

    Object obj;
    obj.id = r.object_id;
    obj.name = r.name;
    obj.hash = hash;
    obj.friction = r.friction;
    bool solid = false;
    obj.com = center_of_mass(mesh, &solid);
    obj.volume = mesh_volume(mesh);
    const double density = r.density_kg_m3 == 0 ? 1000.0 : r.density_kg_m3;
    // The mass: given, else a bundled object's manifest mass (its file is listed in the
    // manifest.json beside it: identified by the resolved path, see docs/bus.md), else density x
    // volume. The lift check needs a weight that means something: one of the first two, or of a
    // closed mesh's volume.
    const double manifest_mass = got.bundled ? got.bundled->mass_kg : 0.0;
    std::string mass_source;
    if (r.mass_kg > 0) {
      obj.mass = r.mass_kg;
      mass_source = "given";
    } else if (manifest_mass > 0) {
      obj.mass = manifest_mass;
      mass_source = "from the manifest " + got.bundled->manifest + " (" + got.bundled->name + ")";
    } else {
      obj.mass = density * obj.volume;
      mass_source = "density " + num(density) + " kg/m^3 x volume";
    }
    obj.lift_mass = r.mass_kg > 0 || manifest_mass > 0 || mesh.report.closed() ? obj.mass : 0.0;
    if (!mesh.report.closed()) warnings.push_back("open or non-manifold mesh: centre of mass from the surface");

    st.status = Status::OK;
    st.mesh_hash = hash;
    st.num_vertices = static_cast<int32_t>(mesh.vertices.size());
    st.num_triangles = static_cast<int32_t>(mesh.triangles.size());
    st.closed = mesh.report.closed();
    st.units = units;
    st.scale = total_scale;
    for (int i = 0; i < 3; ++i) {
      st.bbox_min_m[i] = mesh.report.bbox_min[i];
      st.bbox_max_m[i] = mesh.report.bbox_max[i];
      st.com_m[i] = obj.com[i];
    }
    st.volume_m3 = obj.volume;
    st.mass_kg = obj.mass;
    st.warnings = warnings;
    st.num_warnings = static_cast<int32_t>(warnings.size());
    std::ostringstream msg;
    msg << "loaded " << (r.name.empty() ? r.object_id : r.name) << ": " << st.num_triangles << " triangles, "
        << (st.closed ? "closed" : "open") << ", " << num(1e3 * (st.bbox_max_m[2] - st.bbox_min_m[2]), 4)
        << " mm tall, mass " << num(obj.mass, 4) << " kg " << mass_source;
    if (!got.turned.empty()) msg << "; " << got.turned;
    st.message = msg.str();
    st.load_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    st.utime = now_us();
    obj.mesh = std::make_shared<const Mesh>(std::move(mesh));
    obj.status = st;
    obj.status.request_id.clear();
    obj.status.sender.clear();
    impl_->objects.push_front(std::move(obj));
    while (impl_->objects.size() > impl_->config.max_objects) impl_->objects.pop_back();
    return st;
  } catch (const Refusal& e) {
    return fail(e.status, e.message);
  } catch (const MeshTooLargeError& e) {
    return fail(Status::ERROR_TOO_LARGE, e.what());
  } catch (const MeshError& e) {
    return fail(Status::ERROR_MESH, e.what());
  } catch (const std::bad_alloc&) {
    return fail(Status::ERROR_TOO_LARGE, "out of memory while loading the mesh");
  } catch (const std::exception& e) {
    return fail(Status::ERROR_INTERNAL, std::string("internal error while loading: ") + e.what());
  }
}

namespace {

quadgrasp::grasp_candidate candidate_message(const PlanCandidate& c, int64_t utime) {
  quadgrasp::grasp_candidate m{};
  m.utime = utime;
  m.rank = c.rank;
  m.candidate_id = c.id;
  m.surface_type = static_cast<int8_t>(c.surface);
  m.pattern_index = static_cast<int8_t>(c.pattern);
  m.cluster_ids.assign(c.clusters.begin(), c.clusters.end());
  m.num_clusters = static_cast<int8_t>(m.cluster_ids.size());
  m.error_level_m = c.level;
  const Eigen::Vector3d p = c.X_OG.translation();
  for (int i = 0; i < 3; ++i) {
    m.position_m[i] = p[i];
    m.approach[i] = c.X_OG.linear()(i, 2);
    m.closing[i] = c.X_OG.linear()(i, 1);
  }
  quaternion_of(c.X_OG.linear(), m.quaternion);
  m.opening_m = c.opening;
  m.contact_width_m = c.contact_width;
  switch (c.stress_model) {
    case StressModel::kParaboloid: m.stress_model = quadgrasp::grasp_candidate::PARABOLOID; break;
    case StressModel::kParabolicCylinder: m.stress_model = quadgrasp::grasp_candidate::PARABOLIC_CYLINDER; break;
    case StressModel::kHyperbolicParaboloid: m.stress_model = quadgrasp::grasp_candidate::HYPERBOLIC_PARABOLOID; break;
    case StressModel::kFlat: m.stress_model = quadgrasp::grasp_candidate::FLAT; break;
    default: m.stress_model = 0;
  }
  m.contact_condition = static_cast<int8_t>(c.contact_condition);
  // One contact per pad that touches (a CC2 pad's two regions are one contact here: its e_n
  // is that of the whole pressure field; contact_condition says CC2).
  for (int f = 0; f < 2; ++f) {
    const PadResult& pad = c.pads[static_cast<std::size_t>(f)];
    if (!(pad.area > 0)) continue;
    m.contact_finger.push_back(static_cast<int8_t>(f));
    m.contact_area_m2.push_back(pad.area);
    m.contact_e_n_m.push_back(pad.e_n);
    m.contact_max_torque_nm.push_back(pad.max_torque);
    m.contact_point_m.push_back({pad.point.x(), pad.point.y(), pad.point.z()});
    m.contact_normal.push_back({pad.normal.x(), pad.normal.y(), pad.normal.z()});
  }
  m.num_contacts = static_cast<int8_t>(m.contact_finger.size());
  m.stability_index = c.stability_index;
  m.mu_sum_e_n_m = c.mu_sum_e_n;
  m.score = c.score;
  m.clearance_m = std::isfinite(c.clearance) ? c.clearance : 0.0;
  m.collision_flags = c.collision_flags;
  m.reachable = c.reachable;
  for (int i = 0; i < 7; ++i) m.ik_joints_rad[i] = c.reachable ? c.ik_joints[i] : 0.0;
  m.handfit_converged = c.handfit_converged;
  m.handfit_residual = std::isfinite(c.handfit_residual) ? c.handfit_residual : 0.0;
  m.handfit_iterations = c.handfit_iterations;
  m.status = static_cast<int8_t>(c.status);
  m.reason = c.reason;
  return m;
}

}  // namespace

quadgrasp::grasp_plan PlannerService::plan(const quadgrasp::plan_request& r) {
  const auto t0 = std::chrono::steady_clock::now();
  quadgrasp::grasp_plan out{};
  out.request_id = r.request_id;
  out.sender = r.sender;
  out.responder = impl_->config.instance_id;
  out.object_id = r.object_id;
  auto fail = [&](int8_t code, const std::string& message) {
    quadgrasp::grasp_plan e{};
    e.request_id = r.request_id;
    e.sender = r.sender;
    e.responder = impl_->config.instance_id;
    e.object_id = r.object_id;
    e.status = code;
    e.message = message;
    e.utime = now_us();
    return e;
  };
  try {
    check_object_id(r.object_id);
    Object* obj = impl_->find_object(r.object_id);
    if (!obj) throw Refusal{Status::ERROR_NOT_FOUND, "unknown object_id \"" + r.object_id + "\": load it first"};
    PlannerSettings settings;
    try {
      settings = settings_from_message(r.settings, impl_->defaults);
      if (r.settings.friction_mu == 0 && obj->friction > 0) settings.friction_mu = obj->friction;
      settings.object_mass_kg = obj->lift_mass;
    } catch (const PlanError& e) {
      throw Refusal{Status::ERROR_BAD_REQUEST, e.what()};
    }
    // The cache key: mesh, every setting as sent (utime cleared), the object's friction and mass.
    quadgrasp::planner_settings key_settings = r.settings;
    key_settings.utime = 0;
    const std::string key = obj->hash + "|" + encode_to_string(key_settings) + "|" + num(obj->friction, 17) +
                            "|" + num(obj->lift_mass, 17);
    std::shared_ptr<PlanEntry> entry = r.no_cache ? nullptr : impl_->find_plan(key);
    const bool cached = entry != nullptr;
    if (!entry) {
      PlanRequest pr;
      pr.mesh = obj->mesh.get();
      pr.settings = settings;
      pr.no_cache = r.no_cache;
      auto result = std::make_shared<PlanResult>(impl_->planner.plan(pr));
      entry = std::make_shared<PlanEntry>();
      entry->settings = settings;
      quadgrasp::grasp_plan& g = entry->reply;
      const int64_t ut = now_us();
      g.status = Status::OK;
      g.message = result->status == PlanStatus::kNoUsableSurface ? "no usable surface: " + result->message
                                                                  : result->message;
      g.mesh_hash = result->mesh_hash;
      g.gripper_name = settings.gripper.name;
      g.gripper_hash = gripper_hash(settings.gripper);
      g.stage_names = result->stage_names;
      g.stage_ms = result->stage_ms;
      g.num_stages = static_cast<int8_t>(g.stage_names.size());
      g.error_levels_m = result->error_levels;
      g.num_error_levels = static_cast<int8_t>(g.error_levels_m.size());
      g.clusters_per_level.assign(result->clusters_per_level.begin(), result->clusters_per_level.end());
      for (int i = 0; i < 3; ++i) g.com_m[i] = result->com[i];
      g.num_generated = result->generated;
      g.num_valid = result->valid;
      g.generated_ellipsoid = result->generated_by_type[1];
      g.generated_cylinder = result->generated_by_type[2];
      g.generated_hyperboloid = result->generated_by_type[3];
      g.generated_constriction = result->generated_by_type[4];
      g.valid_ellipsoid = result->valid_by_type[1];
      g.valid_cylinder = result->valid_by_type[2];
      g.valid_hyperboloid = result->valid_by_type[3];
      g.valid_constriction = result->valid_by_type[4];
      g.generated_planar = result->generated_by_type[5];
      g.valid_planar = result->valid_by_type[5];
      g.generated_profile = result->generated_by_type[6];
      g.valid_profile = result->valid_by_type[6];
      g.excluded_collision = result->excluded_by_status[1];
      g.excluded_unreachable = result->excluded_by_status[2];
      g.excluded_stroke = result->excluded_by_status[3];
      g.excluded_no_contact = result->excluded_by_status[4];
      g.excluded_unstable = result->excluded_by_status[5];
      g.excluded_handfit = result->excluded_by_status[6];
      g.excluded_other = result->excluded_by_status[7];
      // Ranked candidates (at most max_candidates), then the excluded ones asked for.
      int kept_valid = 0;
      for (const PlanCandidate& c : result->candidates) {
        if (c.status == CandidateStatus::kValid) {
          if (r.settings.max_candidates > 0 && kept_valid >= r.settings.max_candidates) continue;
          ++kept_valid;
        } else {
          const bool want = c.status == CandidateStatus::kUnreachable ? r.settings.include_unreachable
                            : c.status == CandidateStatus::kCollision ? r.settings.include_colliding
                                                                      : r.settings.include_excluded;
          if (!want) continue;
        }
        g.candidates.push_back(candidate_message(c, ut));
      }
      g.num_candidates = static_cast<int32_t>(g.candidates.size());
      entry->result = std::move(result);
      impl_->put_plan(key, entry);
    }
    out = entry->reply;
    out.request_id = r.request_id;
    out.sender = r.sender;
    out.responder = impl_->config.instance_id;
    out.object_id = r.object_id;
    out.cached = cached;
    out.total_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    out.utime = now_us();
    const auto bytes = static_cast<std::size_t>(out.getEncodedSize()) + 8;
    if (bytes > impl_->config.max_reply_bytes)
      throw Refusal{Status::ERROR_TOO_LARGE, "the plan with " + std::to_string(out.num_candidates) + " candidates is " +
                                                 std::to_string(bytes) + " bytes, over the limit of " +
                                                 std::to_string(impl_->config.max_reply_bytes) +
                                                 "; ask for fewer (settings.max_candidates)"};
    // Remember the plan under its request id for snapshots.
    auto& plans = obj->plans;
    plans.remove_if([&](const auto& p) { return p.first == r.request_id; });
    plans.emplace_back(r.request_id, key);
    while (plans.size() > 16) plans.pop_front();
    return out;
  } catch (const Refusal& e) {
    return fail(e.status, e.message);
  } catch (const PlanError& e) {
    return fail(Status::ERROR_BAD_REQUEST, e.what());
  } catch (const MeshError& e) {
    return fail(Status::ERROR_MESH, e.what());
  } catch (const std::bad_alloc&) {
    return fail(Status::ERROR_INTERNAL, "out of memory while planning");
  } catch (const std::exception& e) {
    return fail(Status::ERROR_INTERNAL, std::string("internal error while planning: ") + e.what());
  }
}

quadgrasp::snapshot PlannerService::snapshot(const quadgrasp::snapshot_request& r) {
  quadgrasp::snapshot out{};
  out.request_id = r.request_id;
  out.sender = r.sender;
  out.responder = impl_->config.instance_id;
  out.object_id = r.object_id;
  out.candidate_id = r.candidate_id;
  out.view = r.view.empty() ? "iso" : r.view;
  out.format = "png";
  auto fail = [&](int8_t code, const std::string& message) {
    out.status = code;
    out.message = message;
    out.size = 0;
    out.data.clear();
    out.utime = now_us();
    return out;
  };
  try {
    check_object_id(r.object_id);
    if (!r.format.empty() && r.format != "png")
      throw Refusal{Status::ERROR_UNSUPPORTED, "format \"" + r.format.substr(0, 40) + "\" is not supported (only png)"};
    static const char* views[] = {"iso", "front", "side", "top", "grasp", "sheet"};
    if (std::find(std::begin(views), std::end(views), out.view) == std::end(views))
      throw Refusal{Status::ERROR_BAD_REQUEST, "view \"" + out.view.substr(0, 40) +
                                                   "\" must be one of iso, front, side, top, grasp, sheet"};
    const int w = r.width == 0 ? 640 : r.width, h = r.height == 0 ? 480 : r.height;
    if (w < 16 || h < 16 || w > impl_->config.max_image_side || h > impl_->config.max_image_side)
      throw Refusal{Status::ERROR_BAD_REQUEST, "image size " + std::to_string(w) + "x" + std::to_string(h) +
                                                   " must be within 16.." + std::to_string(impl_->config.max_image_side) +
                                                   " px per side"};
    if (!std::isfinite(r.error_level_m) || r.error_level_m < 0 || r.error_level_m > 0.1)
      throw Refusal{Status::ERROR_BAD_REQUEST, "error_level_m must be in [0, 0.1] m, got " + num(r.error_level_m)};
    if (r.candidate_id < 0)
      throw Refusal{Status::ERROR_BAD_REQUEST, "candidate_id must be >= 0, got " + std::to_string(r.candidate_id)};
    Object* obj = impl_->find_object(r.object_id);
    if (!obj) throw Refusal{Status::ERROR_NOT_FOUND, "unknown object_id \"" + r.object_id + "\": load it first"};

    SnapshotInput in;
    in.mesh = obj->mesh.get();
    in.name = obj->name.empty() ? obj->id : obj->name;
    in.width = w;
    in.height = h;
    in.view = out.view;
    in.show_clusters = r.show_clusters;
    in.caption = r.caption;
    in.gripper = impl_->defaults.gripper;
    const bool sheet = out.view == "sheet";
    std::shared_ptr<PlanEntry> entry;
    if (r.candidate_id > 0 || !r.plan_request_id.empty() || sheet) {
      std::string key;
      if (r.plan_request_id.empty()) {
        if (!obj->plans.empty()) key = obj->plans.back().second;
      } else {
        for (const auto& p : obj->plans)
          if (p.first == r.plan_request_id) key = p.second;
      }
      if (key.empty())
        throw Refusal{Status::ERROR_NOT_FOUND, r.plan_request_id.empty()
                                                   ? "object \"" + r.object_id + "\" has no plan yet: plan it first"
                                                   : "no plan \"" + r.plan_request_id + "\" of object \"" + r.object_id + "\""};
      entry = impl_->find_plan(key);
      if (!entry) throw Refusal{Status::ERROR_NOT_FOUND, "the plan of that request is no longer cached: plan again"};
      in.plan = entry->result.get();
      in.gripper = entry->settings.gripper;
      if (r.candidate_id > 0 && !sheet) {
        for (const PlanCandidate& c : entry->result->candidates)
          if (c.id == r.candidate_id) in.candidate = &c;
        if (!in.candidate)
          throw Refusal{Status::ERROR_NOT_FOUND, "candidate " + std::to_string(r.candidate_id) + " is not in that plan"};
      }
    }
    // Cluster labels: at error_level_m, else the level of the plan's best constriction (or best
    // convex) grasp, else its coarsest level, else 1 mm.
    std::vector<int> labels;
    if (r.show_clusters || sheet) {
      if (!obj->tree) obj->tree = std::make_shared<const MergeTree>(build_merge_tree(*obj->mesh));
      double level = r.error_level_m;
      if (level == 0 && in.plan) {
        const PlanCandidate* b = best_constriction(*in.plan);
        if (!b) b = best_convex(*in.plan);
        if (b) level = b->level;
        else if (!in.plan->error_levels.empty())
          level = *std::max_element(in.plan->error_levels.begin(), in.plan->error_levels.end());
      }
      if (level == 0) level = 1e-3;
      const Cut cut = obj->tree->cut_at_level(level);
      labels = cut.face_cluster;
      in.face_cluster = &labels;
      in.cluster_note = num(level * 1e3, 3) + " mm level, " + std::to_string(cut.nodes.size()) + " clusters";
    }
    SnapshotOutput img = impl_->renderer.render(in);
    out.status = Status::OK;
    out.view = img.view;
    out.width = img.width;
    out.height = img.height;
    out.caption = img.caption;
    out.data = std::move(img.png);
    out.size = static_cast<int32_t>(out.data.size());
    out.utime = now_us();
    if (static_cast<std::size_t>(out.getEncodedSize()) + 8 > impl_->config.max_reply_bytes)
      throw Refusal{Status::ERROR_TOO_LARGE, "the image is " + std::to_string(out.size) + " bytes, over the reply limit: "
                                                                                         "ask for a smaller one"};
    return out;
  } catch (const Refusal& e) {
    return fail(e.status, e.message);
  } catch (const RenderError& e) {
    return fail(Status::ERROR_INTERNAL, std::string("rendering failed: ") + e.what());
  } catch (const std::exception& e) {
    return fail(Status::ERROR_INTERNAL, std::string("internal error while rendering: ") + e.what());
  }
}

}  // namespace quadgrasp
