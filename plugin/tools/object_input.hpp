// Shared by the command-line tools that take an object mesh (quadgrasp_plan, quadgrasp_render,
// quadgrasp_approx, quadgrasp_sim_trial): a mesh argument is a file or a bundled name ("duck",
// "real/bottle_a"; service/bundled.hpp); a file that a manifest lists (models/objects/*.ply,
// models/real/*.obj) takes the manifest's scale, up axis and mass unless the command line gives
// them. The mesh is loaded with that scale (or the units check's suggestion, --scale auto), its
// up axis turned to z and, for planning, stood on z = 0 (the table top at the placement), all in
// one load_mesh pass (mesh/mesh.hpp). What was chosen and why goes to ObjectInput::notes, which
// the tools print.
#pragma once

#include "mesh/mesh.hpp"
#include "service/bundled.hpp"

#include <cstdio>
#include <filesystem>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace quadgrasp::tools {

/// What the command line says about the object (given or not).
struct ObjectOptions {
  std::optional<double> scale;      // --scale S
  bool scale_auto = false;          // --scale auto
  std::optional<UpAxis> up;         // --up x|y|z|file
  std::optional<double> mass_kg;    // --mass KG
  bool stand = true;                // stand it on z = 0
  std::size_t max_triangles = MeshLoadOptions{}.max_triangles;
};

struct ObjectInput {
  std::string arg;                       // as given
  std::string name;                      // the bundled name, else the file's stem
  std::string path;                      // the mesh file
  std::optional<BundledObject> bundled;  // the manifest entry, when a manifest lists the file
  MeshLoadOptions load;                  // scale, up, stand (after load_object: the scale used)
  bool scale_auto = false;
  double mass_kg = 0.0;                  // given, else the manifest's, else 0 (none)
  std::vector<std::string> notes;        // "scale 0.01, up y, mass 0.08 kg from models/real/manifest.json"
};

inline std::string format_number(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

/// Resolve a mesh argument: an existing file, else a bundled name, else (a name with an
/// extension) a file that load_mesh will report missing. Throws std::runtime_error "no such
/// mesh file or bundled object 'X' (bundled: duck, ..., real/bottle_a, ...)" for a name that is
/// neither, and ManifestError for a broken manifest.
inline ObjectInput resolve_object(const std::string& arg, const std::string& models_dir,
                                  const ObjectOptions& opt) {
  namespace fs = std::filesystem;
  ObjectInput in;
  in.arg = arg;
  std::error_code ec;
  if (fs::is_regular_file(arg, ec)) {
    in.path = arg;
    in.bundled = bundled_by_path(arg);
  } else if (auto b = bundled_by_name(models_dir, arg)) {
    in.bundled = b;
    in.path = b->path;
  } else if (fs::exists(arg, ec) || fs::path(arg).has_extension()) {
    in.path = arg;  // a directory, a missing file: load_mesh says what is wrong with it
  } else {
    throw std::runtime_error("no such mesh file or bundled object '" + arg + "' (bundled: " +
                             bundled_names(models_dir) + ")");
  }
  in.name = in.bundled ? in.bundled->name : fs::path(in.path).stem().string();
  in.load.max_triangles = opt.max_triangles;
  in.load.stand = opt.stand;
  in.scale_auto = opt.scale_auto;
  std::vector<std::string> from_manifest;
  if (opt.scale) {
    in.load.scale = *opt.scale;
  } else if (in.bundled && !opt.scale_auto) {
    in.load.scale = in.bundled->scale;
    from_manifest.push_back("scale " + format_number(in.load.scale));
  }
  if (opt.up) {
    in.load.up = *opt.up;
  } else if (in.bundled) {
    in.load.up = in.bundled->up;
    from_manifest.push_back(std::string("up ") + to_string(in.load.up));
  } else {
    in.load.up = UpAxis::kFile;
  }
  if (opt.mass_kg) {
    in.mass_kg = *opt.mass_kg;
  } else if (in.bundled && in.bundled->mass_kg > 0) {
    in.mass_kg = in.bundled->mass_kg;
    from_manifest.push_back("mass " + format_number(in.mass_kg) + " kg");
  }
  if (!from_manifest.empty()) {
    std::string s;
    for (const std::string& f : from_manifest) s += (s.empty() ? "" : ", ") + f;
    in.notes.push_back(s + " from " + in.bundled->manifest);
  }
  return in;
}

/// Load the object as resolved; with scale_auto, load again with the units check's suggestion.
/// Adds notes on the chosen scale (auto) and the up axis a file declared. Throws MeshError.
inline Mesh load_object(ObjectInput& in) {
  Mesh mesh = load_mesh(in.path, in.load);
  if (in.scale_auto) {
    const double suggested = mesh.report.suggested_scale;
    if (suggested != 1.0) {
      in.load.scale *= suggested;
      mesh = load_mesh(in.path, in.load);
    }
    in.notes.push_back("--scale auto chose " + format_number(in.load.scale) +
                       (suggested != 1.0 ? " (the units check's suggestion)" : " (the size looks like metres)"));
  }
  if (in.load.up == UpAxis::kFile && mesh.report.up_source.rfind("no up axis", 0) != 0)
    in.notes.push_back(std::string("up ") + mesh.report.up_axis + " (" + mesh.report.up_source + ")");
  return mesh;
}

}  // namespace quadgrasp::tools
