// The planner as a service on bus messages (DESIGN.md sections 2 and 3; docs/bus.md): objects
// loaded by object_load (inline mesh or a URI inside the configured model roots), plans by
// plan_request -> grasp_plan (whole-plan cache per mesh hash and settings), snapshots by
// snapshot_request -> snapshot (PNG). This is what the plugin's C entry point (plugin.h) and
// the planner daemon serve; a Choreonoid-style host can use it directly too.
//
// Every call returns exactly one reply message that echoes request_id and sender and names
// the responder; a bad request is an error reply (status + readable message), never an
// exception. Thread-compatible: one call at a time per PlannerService.
#pragma once

#include "mesh/mesh.hpp"
#include "planner/planner.hpp"
#include "service/bundled.hpp"

#include <quadgrasp/grasp_candidate.hpp>
#include <quadgrasp/grasp_plan.hpp>
#include <quadgrasp/mesh_data.hpp>
#include <quadgrasp/object_load.hpp>
#include <quadgrasp/object_status.hpp>
#include <quadgrasp/plan_request.hpp>
#include <quadgrasp/planner_settings.hpp>
#include <quadgrasp/snapshot.hpp>
#include <quadgrasp/snapshot_request.hpp>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace quadgrasp {

/// A bad service configuration (create time). what() names the key.
class ServiceConfigError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

struct ServiceConfig {
  /// instance id written into every reply's `responder`.
  std::string instance_id = "planner";
  /// Folders a mesh URI may resolve into (absolute after canonicalization). Empty: no URI
  /// is accepted (every uri -> ERROR_FORBIDDEN).
  std::vector<std::string> model_roots;
  /// Gripper description; "" = the built-in defaults (models/gripper.json's values).
  std::string gripper_file;
  /// Largest mesh accepted (triangles as given), else ERROR_TOO_LARGE.
  std::size_t max_triangles = 300'000;
  /// Objects kept (the least recently used is forgotten first, with its plans).
  std::size_t max_objects = 64;
  /// Whole plans kept for reuse (same mesh hash and settings).
  std::size_t plan_cache = 32;
  /// Largest encoded reply in bytes (status.MAX_MESSAGE_BYTES by default): a bigger plan or
  /// image is answered ERROR_TOO_LARGE.
  std::size_t max_reply_bytes = 8'388'608;
  /// Largest snapshot side, px.
  int max_image_side = 2048;

  /// Build from JSON text (the plugin's create() argument), e.g.
  /// {"instance_id": "...", "model_roots": ["/a", "/b"], "max_triangles": 100000}.
  /// Unknown keys and wrong types are refused (ServiceConfigError naming the key).
  static ServiceConfig from_json(const std::string& text);
  void validate() const;
};

/// Resolve a mesh URI against the model roots: "relative/path.ply" (tried in each root, in
/// order) or "file:///abs/path". The result must lie inside a root after resolving "..",
/// symlinks and the like. Throws UriError with a status code (FORBIDDEN, NOT_FOUND, BAD_REQUEST).
class UriError : public std::runtime_error {
 public:
  UriError(int status, const std::string& what) : std::runtime_error(what), status_(status) {}
  int status() const { return status_; }
 private:
  int status_;
};
std::string resolve_model_uri(const std::string& uri, const std::vector<std::string>& roots);

/// A request (or a field of one) that cannot be served: a bus status code (status.ERROR_*) and
/// a message naming what was wrong. The services turn it into their error reply.
class RequestError : public std::runtime_error {
 public:
  RequestError(int8_t code, const std::string& what) : std::runtime_error(what), status(code), message(what) {}
  int8_t status;
  std::string message;
};

/// 1..64 characters of [A-Za-z0-9_.-] (object ids on the bus).
bool valid_object_id(const std::string& id);

/// Where a request's mesh comes from: a uri inside the model roots, else the inline mesh; scale
/// after the unit conversion (0 = 1); units = object_load.UNITS_* (AUTO guesses from the size);
/// up_axis = object_load.UP_* (FILE: as the file declares, z for an inline mesh).
struct MeshSource {
  std::string uri;
  const quadgrasp::mesh_data* mesh = nullptr;
  double scale = 0.0;
  int8_t units = 0;
  int8_t up_axis = 0;
};
struct MessageMesh {
  Mesh mesh;
  double total_scale = 1.0;       // factor applied to the coordinates
  int8_t units_used = 0;          // object_load.UNITS_* the coordinates were read in
  std::vector<std::string> warnings;
  std::string path;               // the resolved file of a uri, "" for an inline mesh
  /// A uri whose file a bundled manifest lists (service/bundled.hpp): its entry (the mass).
  std::optional<BundledObject> bundled;
  std::string turned;             // "" or what was done to the axes ("y up (glTF: ...) turned to z, stood on z = 0")
};
/// The mesh of an object_load / execute_request: resolved, loaded or copied from the message,
/// converted to metres, turned to z up (a mesh turned from x or y up is also stood on z = 0,
/// its lowest point at O's origin height) and validated (indices, finite coordinates, triangle
/// limit, a size of 0.005..3 m). The planner and the simulator's executor both load through it,
/// so the same fields give both the same object frame O. Throws RequestError with the status
/// and a message (a bad uri: the UriError's).
MessageMesh mesh_from_message(const MeshSource& source, const std::vector<std::string>& model_roots,
                              std::size_t max_triangles);

/// planner_settings (zero = default) over the defaults -> PlannerSettings, validated.
/// Throws PlanError naming the field.
PlannerSettings settings_from_message(const quadgrasp::planner_settings& m, const PlannerSettings& defaults);

class PlannerService {
 public:
  explicit PlannerService(ServiceConfig config);
  ~PlannerService();
  PlannerService(const PlannerService&) = delete;
  PlannerService& operator=(const PlannerService&) = delete;

  quadgrasp::object_status load(const quadgrasp::object_load& request);
  quadgrasp::grasp_plan plan(const quadgrasp::plan_request& request);
  quadgrasp::snapshot snapshot(const quadgrasp::snapshot_request& request);

  const ServiceConfig& config() const;
  std::size_t objects_loaded() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace quadgrasp
