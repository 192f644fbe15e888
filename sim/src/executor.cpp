#include "executor.hpp"

#include "mesh/solid.hpp"

#include "planner/planner.hpp"
#include "render/render.hpp"
#include "scene_render.hpp"
#include "service/service.hpp"
#include "trial.hpp"

#include <quadgrasp/object_load.hpp>
#include <quadgrasp/status.hpp>
#include <qgbus_process.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <list>
#include <set>
#include <sstream>

namespace quadgrasp::sim {

namespace {

using qgbus::now_us;
using Status = quadgrasp::status;
using quadgrasp::execute_request;
using quadgrasp::execute_status;

std::string num(double v, int precision = 6) {
  std::ostringstream s;
  s.precision(precision);
  s << v;
  return s.str();
}

void quaternion_of(const Eigen::Matrix3d& R, double q[4]) {
  Eigen::Quaterniond e(R);
  e.normalize();
  if (e.w() < 0) e.coeffs() *= -1.0;
  q[0] = e.w(); q[1] = e.x(); q[2] = e.y(); q[3] = e.z();
}

/// A rotation from a (w,x,y,z) message quaternion: all zero = identity (when allowed); else
/// it must be unit within 1e-3 (then normalised).
Eigen::Matrix3d rotation_of(const double q_in[4], const std::string& field, bool zero_is_identity) {
  const Eigen::Vector4d q(q_in[0], q_in[1], q_in[2], q_in[3]);
  if (!q.allFinite()) throw RequestError(Status::ERROR_BAD_REQUEST, field + " is not finite (NaN or Inf)");
  if (q.isZero() && zero_is_identity) return Eigen::Matrix3d::Identity();
  if (std::abs(q.norm() - 1.0) > 1e-3)
    throw RequestError(Status::ERROR_BAD_REQUEST,
                       field + " must be a unit quaternion (w,x,y,z), its norm is " + num(q.norm()));
  return Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
}

Eigen::Vector3d vector_of(const double v[3], const std::string& field) {
  const Eigen::Vector3d p(v[0], v[1], v[2]);
  if (!p.allFinite()) throw RequestError(Status::ERROR_BAD_REQUEST, field + " is not finite (NaN or Inf)");
  return p;
}

void check_range(double v, double lo, double hi, const std::string& field, const std::string& note = "") {
  if (!std::isfinite(v) || v < lo || v > hi)
    throw RequestError(Status::ERROR_BAD_REQUEST,
                       field + " must be in [" + num(lo) + ", " + num(hi) + "]" + note + ", got " + num(v));
}

struct CachedObject {
  std::string key;  // object_id, or "uri:" + uri
  std::shared_ptr<const Mesh> mesh;
  double manifest_mass_kg = 0.0;  // a bundled object's manifest mass (uri of a listed file), else 0
};

}  // namespace

struct SimExecutor::Impl {
  ExecutorConfig config;
  std::list<CachedObject> objects;  // most recently used first
  std::unique_ptr<Renderer> renderer;
  int render_w = 0, render_h = 0;

  const CachedObject* find(const std::string& key) {
    for (auto it = objects.begin(); it != objects.end(); ++it)
      if (it->key == key) {
        objects.splice(objects.begin(), objects, it);
        return &*it;
      }
    return nullptr;
  }
  void put(const std::string& key, std::shared_ptr<const Mesh> mesh, double manifest_mass_kg) {
    objects.remove_if([&](const CachedObject& o) { return o.key == key; });
    objects.push_front({key, std::move(mesh), manifest_mass_kg});
    while (objects.size() > config.max_objects) objects.pop_back();
  }
  Renderer& renderer_for(int w, int h) {
    if (!renderer || w != render_w || h != render_h) {
      RenderOptions o;
      o.width = w;
      o.height = h;
      renderer = std::make_unique<Renderer>(o);
      render_w = w;
      render_h = h;
    }
    return *renderer;
  }

  std::shared_ptr<const Mesh> object_of(const execute_request& r, std::string& how, double& manifest_mass_kg);
};

std::shared_ptr<const Mesh> SimExecutor::Impl::object_of(const execute_request& r, std::string& how,
                                                          double& manifest_mass_kg) {
  manifest_mass_kg = 0.0;
  if (!r.object_id.empty() && !valid_object_id(r.object_id))
    throw RequestError(Status::ERROR_BAD_REQUEST,
                       "object_id \"" + r.object_id.substr(0, 80) + "\" must be 1..64 characters of [A-Za-z0-9_.-]");
  const bool inline_mesh = r.mesh.num_vertices > 0 || r.mesh.num_triangles > 0;
  if (r.uri.empty() && !inline_mesh) {
    if (r.object_id.empty())
      throw RequestError(Status::ERROR_BAD_REQUEST,
                         "the request names no object: give a uri, an inline mesh, or the object_id of a mesh sent before");
    const CachedObject* m = find(r.object_id);
    if (!m)
      throw RequestError(Status::ERROR_NOT_FOUND, "unknown object_id \"" + r.object_id +
                                                      "\": this executor has no mesh under that id (send a uri or "
                                                      "an inline mesh with it once)");
    how = "mesh kept from an earlier request";
    manifest_mass_kg = m->manifest_mass_kg;
    return m->mesh;
  }
  // A uri's mesh is kept under the resolved file (with its size, time and the scale and units)
  // and the id; an inline mesh only under its id.
  std::string file_key;
  if (!r.uri.empty()) {
    const std::string path = resolve_model_uri(r.uri, config.model_roots);  // UriError: refused
    std::error_code ec;
    const auto size = std::filesystem::file_size(path, ec);
    const auto time = std::filesystem::last_write_time(path, ec);
    if (!ec) {
      file_key = "file:" + path + "|" + std::to_string(size) + "|" +
                 std::to_string(time.time_since_epoch().count()) + "|" + num(r.scale, 17) + "|" +
                 std::to_string(r.units) + "|" + std::to_string(r.up_axis);
      if (const CachedObject* m = find(file_key)) {
        const auto mesh = m->mesh;
        manifest_mass_kg = m->manifest_mass_kg;
        if (!r.object_id.empty()) put(r.object_id, mesh, manifest_mass_kg);
        how = "mesh from " + r.uri + " (kept from an earlier request)";
        return mesh;
      }
    }
  }
  MessageMesh got = mesh_from_message(MeshSource{r.uri, &r.mesh, r.scale, r.units, r.up_axis}, config.model_roots,
                                      config.max_triangles);
  manifest_mass_kg = got.bundled ? got.bundled->mass_kg : 0.0;
  // Open, multi-shell or inconsistently wound meshes are simulated (mesh/solid.hpp); only a
  // mesh with no solid stand-in at all (flat: its convex hull encloses nothing) is refused.
  try {
    (void)mass_properties(got.mesh, 1000.0);
  } catch (const MassPropertiesError& e) {
    throw RequestError(Status::ERROR_MESH, std::string("the object mesh cannot be simulated: ") + e.what());
  }
  auto mesh = std::make_shared<const Mesh>(std::move(got.mesh));
  how = r.uri.empty() ? "inline mesh" : "mesh from " + r.uri;
  if (!r.object_id.empty()) put(r.object_id, mesh, manifest_mass_kg);
  if (!file_key.empty()) put(file_key, mesh, manifest_mass_kg);
  return mesh;
}

SimExecutor::SimExecutor(ExecutorConfig config) : impl_(std::make_unique<Impl>()) {
  impl_->config = std::move(config);
}
SimExecutor::~SimExecutor() = default;
const ExecutorConfig& SimExecutor::config() const { return impl_->config; }
std::size_t SimExecutor::meshes_cached() const {
  std::set<const Mesh*> distinct;  // an entry per id and per file: count the meshes
  for (const CachedObject& o : impl_->objects) distinct.insert(o.mesh.get());
  return distinct.size();
}

quadgrasp::trial_result SimExecutor::error_result(const execute_request& r, int8_t status,
                                                  const std::string& message) const {
  quadgrasp::trial_result out{};
  out.utime = now_us();
  out.request_id = r.request_id;
  out.sender = r.sender;
  out.responder = impl_->config.instance_id;
  out.object_id = r.object_id;
  out.candidate_id = r.candidate.candidate_id;
  out.status = status;
  out.message = message;
  out.failure_reason = quadgrasp::trial_result::REASON_ERROR;
  out.failure_message = message;
  out.phase_reached = execute_status::FAILED;
  return out;
}

quadgrasp::trial_result SimExecutor::execute(const execute_request& r, const ExecutorSink& sink,
                                             const std::atomic<bool>* cancel) {
  const auto t0 = std::chrono::steady_clock::now();
  auto wall = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  auto send_status = [&](int8_t phase, int8_t status, const std::string& message, double progress, double sim_t) {
    if (!sink.status) return;
    execute_status s{};
    s.utime = now_us();
    s.request_id = r.request_id;
    s.sender = r.sender;
    s.responder = impl_->config.instance_id;
    s.object_id = r.object_id;
    s.candidate_id = r.candidate.candidate_id;
    s.phase = phase;
    s.status = status;
    s.message = message;
    s.progress = progress;
    s.sim_time_s = sim_t;
    s.wall_time_s = wall();
    sink.status(s);
  };
  auto fail = [&](int8_t status, const std::string& message) {
    send_status(execute_status::FAILED, status, message, 1.0, 0.0);
    auto out = error_result(r, status, message);
    out.wall_time_s = wall();
    return out;
  };

  try {
    // --- The request, field by field. ---
    std::string how;
    double manifest_mass_kg = 0.0;
    const std::shared_ptr<const Mesh> mesh = impl_->object_of(r, how, manifest_mass_kg);
    check_range(r.mass_kg, 0, 100, "mass_kg", " (0 = density x volume)");
    check_range(r.density_kg_m3, 0, 1e5, "density_kg_m3", " (0 = 1000)");
    check_range(r.friction, 0, 5, "friction", " (0 = 0.5)");
    PlannerSettings planned;
    try {
      PlannerSettings own;
      own.gripper = impl_->config.gripper;  // the simulator's gripper unless the request sends one
      planned = settings_from_message(r.settings, own);
    } catch (const std::exception& e) {
      throw RequestError(Status::ERROR_BAD_REQUEST, std::string("settings: ") + e.what());
    }
    Eigen::Isometry3d X_WO = planned.X_WO;
    {
      const Eigen::Vector3d p = vector_of(r.placement_position_m, "placement_position_m");
      const Eigen::Matrix3d R = rotation_of(r.placement_quaternion, "placement_quaternion", true);
      const bool given = !p.isZero() || !Eigen::Vector4d(r.placement_quaternion[0], r.placement_quaternion[1],
                                                         r.placement_quaternion[2], r.placement_quaternion[3]).isZero();
      if (given) {
        X_WO.linear() = R;
        if (!p.isZero()) X_WO.translation() = p;
      }
    }
    const quadgrasp::grasp_candidate& c = r.candidate;
    Eigen::Isometry3d X_OG = Eigen::Isometry3d::Identity();
    X_OG.translation() = vector_of(c.position_m, "candidate.position_m");
    X_OG.linear() = rotation_of(c.quaternion, "candidate.quaternion", true);  // all zero = identity (docs/bus.md)
    {
      const Eigen::Vector3d a = vector_of(c.approach, "candidate.approach");
      const Eigen::Vector3d cl = vector_of(c.closing, "candidate.closing");
      if (!a.isZero() && (a.normalized() - X_OG.linear().col(2)).norm() > 1e-3)
        throw RequestError(Status::ERROR_BAD_REQUEST,
                           "candidate.approach disagrees with candidate.quaternion (z axis of G) by more than 1e-3");
      if (!cl.isZero() && (cl.normalized() - X_OG.linear().col(1)).norm() > 1e-3)
        throw RequestError(Status::ERROR_BAD_REQUEST,
                           "candidate.closing disagrees with candidate.quaternion (y axis of G) by more than 1e-3");
    }
    const GripperModel& gripper = planned.gripper;
    if (!std::isfinite(c.opening_m) || c.opening_m <= 0)
      throw RequestError(Status::ERROR_BAD_REQUEST, "candidate.opening_m must be finite and > 0, got " + num(c.opening_m));
    if (c.opening_m > gripper.stroke.max_opening_m + 1e-9)
      throw RequestError(Status::ERROR_BAD_REQUEST,
                         "candidate.opening_m " + num(c.opening_m) + " m is wider than the gripper's stroke (" +
                             num(gripper.stroke.max_opening_m) + " m): this gripper cannot open that far");
    if (!std::isfinite(c.contact_width_m) || c.contact_width_m < 0 || c.contact_width_m > c.opening_m + 1e-9)
      throw RequestError(Status::ERROR_BAD_REQUEST, "candidate.contact_width_m must be in [0, opening_m = " +
                                                        num(c.opening_m) + "], got " + num(c.contact_width_m));

    TrialRequest tr;
    tr.mesh = mesh.get();
    tr.X_WO = X_WO;
    tr.mass_kg = r.mass_kg > 0 ? r.mass_kg : manifest_mass_kg;  // as the planner service does
    tr.density_kg_m3 = r.density_kg_m3 == 0 ? 1000.0 : r.density_kg_m3;
    tr.friction_mu = r.friction == 0 ? 0.5 : r.friction;
    tr.X_OG = X_OG;
    tr.opening_m = c.opening_m;
    tr.contact_width_m = c.contact_width_m;
    if (c.reachable) {
      JointVector q;
      for (int i = 0; i < 7; ++i) q[i] = c.ik_joints_rad[i];
      if (q.allFinite() && !q.isZero()) tr.ik_hint = q;
    }
    tr.candidate_id = c.candidate_id;
    tr.table_top_z = planned.support_plane_height;
    tr.gripper = gripper;
    tr.arm = planned.arm;
    tr.physics = impl_->config.physics;
    TrialSettings& ts = tr.settings;
    ts.pad_depth_m = planned.pad_depth;
    auto or_default = [](double v, double d) { return v == 0 ? d : v; };
    check_range(r.lift_height_m, 0, 0.5, "lift_height_m", " m (0 = 0.10)");
    ts.lift_height_m = or_default(r.lift_height_m, 0.10);
    check_range(r.hold_time_s, 0, 60, "hold_time_s", " s (0 = 1)");
    ts.hold_time_s = or_default(r.hold_time_s, 1.0);
    check_range(r.grip_force_n, 0, gripper.grip.max_force_n, "grip_force_n",
                " N, the gripper's force range (0 = its maximum)");
    ts.grip_force_n = r.grip_force_n;
    if (r.disturb_kind < 0 || r.disturb_kind > 3)
      throw RequestError(Status::ERROR_BAD_REQUEST,
                         "disturb_kind must be DISTURB_NONE..DISTURB_FORCE (0..3), got " + std::to_string(r.disturb_kind));
    ts.disturb = static_cast<Disturbance>(r.disturb_kind);
    const bool tilt = ts.disturb == Disturbance::kTilt;
    check_range(r.disturb_rate, 0, 1e3, "disturb_rate", " (0 = the default rate)");
    // 0 = the default rate: the struct's default (0.2, the torque's) for torque and force; for
    // the tilt 0 goes to the trial, which maps it to TrialSettings::kTiltDefaultRate.
    if (r.disturb_rate != 0 || tilt) ts.disturb_rate = r.disturb_rate;
    if (tilt) check_range(r.disturb_max, 0, M_PI, "disturb_max", " rad, a tilt (0 = pi/2)");
    else check_range(r.disturb_max, 0, 1e4, "disturb_max", " (0 = until slip or drop)");
    ts.disturb_max = r.disturb_max;
    check_range(r.slip_limit_mm, 0, 100, "slip_limit_mm", " mm (0 = 5)");
    ts.slip_limit_mm = or_default(r.slip_limit_mm, 5.0);
    check_range(r.slip_limit_deg, 0, 90, "slip_limit_deg", " deg (0 = 5)");
    ts.slip_limit_deg = or_default(r.slip_limit_deg, 5.0);
    check_range(r.max_sim_time_s, 0, 600, "max_sim_time_s", " s (0 = 30)");
    ts.max_sim_time_s = or_default(r.max_sim_time_s, 30.0);
    ts.seed = static_cast<std::uint64_t>(r.seed);
    if (!std::isfinite(r.arm_state_rate_hz) || r.arm_state_rate_hz > 1000)
      throw RequestError(Status::ERROR_BAD_REQUEST, "arm_state_rate_hz must be at most 1000 Hz (0 = 50, < 0 = none), got " +
                                                        num(r.arm_state_rate_hz));
    ts.state_rate_hz = r.arm_state_rate_hz == 0 ? 50.0 : r.arm_state_rate_hz;
    const int32_t all_phases = (1 << (execute_status::FAILED + 1)) - 1;
    if (r.snapshot_flags & ~all_phases)
      throw RequestError(Status::ERROR_BAD_REQUEST, "snapshot_flags must be a mask of 1 << execute_status phase (0..9), got " +
                                                        std::to_string(r.snapshot_flags));
    const int max_side = impl_->config.max_image_side;
    const int snap_w = r.snapshot_width == 0 ? 640 : r.snapshot_width;
    const int snap_h = r.snapshot_height == 0 ? 480 : r.snapshot_height;
    if (r.snapshot_flags != 0 && (snap_w < 16 || snap_h < 16 || snap_w > max_side || snap_h > max_side))
      throw RequestError(Status::ERROR_BAD_REQUEST, "snapshot size " + std::to_string(snap_w) + "x" +
                                                        std::to_string(snap_h) + " must be 16.." +
                                                        std::to_string(max_side) + " px a side");
    try {
      ts.validate();
    } catch (const std::exception& e) {
      throw RequestError(Status::ERROR_BAD_REQUEST, e.what());
    }

    // --- The trial, streaming. ---
    auto phase_name = [](TrialPhase p) {
      static const char* names[] = {"QUEUED", "PLANNING_PATH", "PRE_GRASP", "APPROACH", "CLOSE",
                                    "LIFT",   "HOLD",          "DISTURB",   "DONE",     "FAILED"};
      const int i = static_cast<int>(p);
      return (i >= 0 && i < 10) ? names[i] : "?";
    };
    auto arm_state_of = [&](const TrialState& s) {
      quadgrasp::arm_state a{};
      a.utime = now_us();
      a.request_id = r.request_id;
      a.sender = r.sender;
      a.responder = impl_->config.instance_id;
      a.sim_time_s = s.sim_time_s;
      a.phase = static_cast<int8_t>(s.phase);
      for (int i = 0; i < 7; ++i) {
        a.joint_position_rad[i] = s.q[i];
        a.joint_velocity_rad_s[i] = s.qd[i];
        a.joint_torque_nm[i] = s.tau[i];
      }
      // Travel from fully open: the approach opening's offset plus the travel since.
      const double from_open = 0.5 * (gripper.stroke.max_opening_m - c.opening_m);
      for (int f = 0; f < 2; ++f) {
        a.finger_position_m[f] = from_open + s.finger_travel_m[static_cast<std::size_t>(f)];
        a.finger_force_n[f] = s.finger_force_n[static_cast<std::size_t>(f)];
      }
      const Eigen::Vector3d pg = s.X_WG.translation(), po = s.X_WO.translation();
      for (int i = 0; i < 3; ++i) {
        a.gripper_position_m[i] = pg[i];
        a.object_position_m[i] = po[i];
      }
      quaternion_of(s.X_WG.linear(), a.gripper_quaternion);
      quaternion_of(s.X_WO.linear(), a.object_quaternion);
      a.object_pose_valid = true;
      return a;
    };
    auto snapshot_of = [&](const TrialState& s) {
      quadgrasp::snapshot out{};
      out.request_id = r.request_id;
      out.sender = r.sender;
      out.responder = impl_->config.instance_id;
      out.object_id = r.object_id;
      out.candidate_id = c.candidate_id;
      out.phase = phase_name(s.phase);
      out.view = "scene";
      out.sim_time_s = s.sim_time_s;
      out.format = "png";
      std::ostringstream cap;
      cap << (r.object_id.empty() ? std::string("object") : r.object_id) << " #" << c.candidate_id << "  "
          << out.phase << "  t = " << num(s.sim_time_s, 3) << " s";
      if (!s.message.empty()) cap << "  " << s.message.substr(0, 80);
      out.caption = cap.str();
      try {
        SceneState scene;
        scene.object = mesh.get();
        scene.X_WO = s.X_WO;
        scene.X_WG = s.X_WG;
        scene.opening_m = s.opening_m > 0 ? s.opening_m : c.opening_m;
        scene.q = s.q;
        scene.table_top_z = tr.table_top_z;
        scene.gripper = gripper;
        scene.arm = tr.arm;
        const Image img = render_scene(impl_->renderer_for(snap_w, snap_h), scene, out.caption);
        const std::vector<uint8_t> png = encode_png(img, 6);
        out.status = Status::OK;
        out.width = img.width;
        out.height = img.height;
        out.data = png;
        out.size = static_cast<int32_t>(png.size());
      } catch (const std::exception& e) {
        out.status = Status::ERROR_INTERNAL;
        out.message = std::string("the snapshot could not be drawn: ") + e.what();
        out.size = 0;
        out.data.clear();
      }
      out.utime = now_us();
      return out;
    };

    TrialCallbacks cb;
    cb.cancel = cancel;
    cb.on_state = [&](const TrialState& s) {
      if (sink.arm_state && r.arm_state_rate_hz >= 0) sink.arm_state(arm_state_of(s));
    };
    cb.on_phase = [&](const TrialState& s) {
      const bool terminal = s.phase == TrialPhase::kDone || s.phase == TrialPhase::kFailed;
      // The runner's FAILED means the grasp failed (a result with status OK follows); the bus's
      // FAILED phase says the same, with status OK unless the request itself was refused.
      send_status(static_cast<int8_t>(s.phase), Status::OK, s.message, terminal ? 1.0 : s.progress, s.sim_time_s);
      if (sink.snapshot && (r.snapshot_flags & (1 << static_cast<int>(s.phase)))) sink.snapshot(snapshot_of(s));
      if (sink.arm_state && r.arm_state_rate_hz >= 0) sink.arm_state(arm_state_of(s));
    };

    const TrialResult res = TrialRunner().run(tr, cb);

    quadgrasp::trial_result out = error_result(r, Status::OK, "");  // the echoed fields; the rest below
    const bool cancelled = cancel && cancel->load() && res.failure_reason == FailureReason::kTimeout;
    out.status = cancelled ? Status::ERROR_CANCELLED : Status::OK;
    out.message = (cancelled ? "cancelled: the executor is shutting down; " : "") + res.message + " (" + how + ")";
    out.held = res.held;
    out.dropped = res.dropped;
    out.slip_mm = res.slip_mm;
    out.slip_deg = res.slip_deg;
    out.max_torque_sustained_nm = res.max_disturbance_sustained;
    out.contact_count = res.contact_count;
    out.grip_force_n = res.grip_force_n;
    out.phase_reached = static_cast<int8_t>(res.phase_reached);
    out.sim_time_s = res.sim_time_s;
    out.wall_time_s = wall();
    out.failure_reason = static_cast<int8_t>(res.failure_reason);
    out.failure_message = res.failure_message;
    out.mass_model = res.mass_model;
    out.gripper_name = gripper.name;
    out.gripper_hash = gripper_hash(gripper);
    return out;
  } catch (const RequestError& e) {
    return fail(e.status, e.message);
  } catch (const UriError& e) {
    return fail(static_cast<int8_t>(e.status()), e.what());
  } catch (const TrialError& e) {
    return fail(Status::ERROR_BAD_REQUEST, e.what());
  } catch (const MeshTooLargeError& e) {  // the planner's status for the same file
    return fail(Status::ERROR_TOO_LARGE, e.what());
  } catch (const MeshError& e) {
    return fail(Status::ERROR_MESH, e.what());
  } catch (const std::exception& e) {
    return fail(Status::ERROR_INTERNAL, std::string("internal error: ") + e.what());
  }
}

}  // namespace quadgrasp::sim
