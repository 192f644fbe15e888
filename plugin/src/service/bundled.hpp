// The bundled models, read in one place: models/objects/manifest.json (the nine generated
// objects: a JSON list of {name, file, mass_kg, ...}, metres, z up) and models/real/manifest.json
// (format "quadgrasp-real-manifest-1": {objects: [{name, file, scale, up, mass_kg, ...}]}, the
// third-party suite in its files' own units and axes). Used by the command-line tools (names,
// scale, up axis and mass of a bundled object), the planner service and the simulator's
// executor (a bundled object's mass however it is loaded).
//
// Names: a generated object by its name ("duck"), a suite object by "real/" + its name
// ("real/bottle_a"); in general "<folder>/<name>" for a manifest in models/<folder>/ other than
// objects/.
#pragma once

#include "mesh/mesh.hpp"

#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace quadgrasp {

struct BundledObject {
  std::string name;      // "duck", "real/bottle_a"
  std::string path;      // the mesh file (models_dir/objects/duck.ply)
  std::string manifest;  // the manifest that lists it
  double scale = 1.0;    // factor to metres
  UpAxis up = UpAxis::kZ;
  double mass_kg = 0.0;  // 0 = the manifest gives none
};

/// A manifest that exists but cannot be read or is malformed: what() names it and the problem.
class ManifestError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The object a bundled name stands for ("duck", "real/bottle_a"), or nullopt when no manifest
/// under models_dir lists that name. Throws ManifestError.
std::optional<BundledObject> bundled_by_name(const std::string& models_dir, const std::string& name);

/// The manifest entry of a mesh file: the file's folder holds a manifest.json of one of the two
/// formats above that lists the file's name. nullopt when there is none (or the manifest is of
/// another format). Throws ManifestError when that manifest.json is not valid JSON or its entry
/// is malformed.
std::optional<BundledObject> bundled_by_path(const std::string& path);

/// Every object of models_dir/<folder>/manifest.json ("objects" or "real"), in manifest order;
/// empty when there is no manifest. Throws ManifestError.
std::vector<BundledObject> bundled_objects(const std::string& models_dir, const std::string& folder);

/// The names bundled_by_name accepts, for messages ("bowl, cat, ..., real/bottle_a, ...").
std::string bundled_names(const std::string& models_dir);

}  // namespace quadgrasp
