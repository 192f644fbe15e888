#include "service/bundled.hpp"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>

namespace quadgrasp {
namespace fs = std::filesystem;

namespace {

constexpr const char* kRealFormat = "quadgrasp-real-manifest-1";

// The entries of a manifest file, nullopt when it does not exist or is of another format.
std::optional<std::vector<BundledObject>> read_manifest(const fs::path& file) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) return std::nullopt;
  std::ifstream in(file);
  if (!in) throw ManifestError(file.string() + ": cannot be read");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    throw ManifestError(file.string() + ": not valid JSON: " + e.what());
  }
  const fs::path dir = file.parent_path();
  const std::string folder = dir.filename().string();
  const std::string prefix = folder == "objects" ? "" : folder + "/";
  const nlohmann::json* list = nullptr;
  bool real = false;
  if (j.is_array()) {
    list = &j;  // models/objects: a list of entries
  } else if (j.is_object() && j.value("format", "") == kRealFormat && j.contains("objects") &&
             j["objects"].is_array()) {
    list = &j["objects"];
    real = true;
  } else {
    return std::nullopt;  // someone else's manifest.json
  }
  std::vector<BundledObject> out;
  for (std::size_t i = 0; i < list->size(); ++i) {
    const nlohmann::json& o = (*list)[i];
    const std::string where = file.string() + ": entry " + std::to_string(i);
    try {
      if (!o.is_object()) throw ManifestError(where + " is not an object");
      BundledObject b;
      b.name = prefix + o.at("name").get<std::string>();
      b.path = (dir / o.at("file").get<std::string>()).string();
      b.manifest = file.string();
      b.mass_kg = o.value("mass_kg", 0.0);
      if (real) {
        b.scale = o.at("scale").get<double>();
        b.up = parse_up_axis(o.at("up").get<std::string>());
      }
      if (!(b.scale > 0) || !(b.mass_kg >= 0))
        throw ManifestError(where + " (" + b.name + "): scale must be > 0 and mass_kg >= 0");
      out.push_back(std::move(b));
    } catch (const ManifestError&) {
      throw;
    } catch (const std::exception& e) {
      throw ManifestError(where + ": " + e.what());
    }
  }
  return out;
}

}  // namespace

std::vector<BundledObject> bundled_objects(const std::string& models_dir, const std::string& folder) {
  auto m = read_manifest(fs::path(models_dir) / folder / "manifest.json");
  return m ? *m : std::vector<BundledObject>{};
}

std::optional<BundledObject> bundled_by_name(const std::string& models_dir, const std::string& name) {
  const auto slash = name.find('/');
  const std::string folder = slash == std::string::npos ? "objects" : name.substr(0, slash);
  if (folder.empty() || folder == "." || folder == ".." || name.find('/', slash + 1) != std::string::npos ||
      (slash != std::string::npos && folder == "objects"))
    return std::nullopt;
  for (const BundledObject& b : bundled_objects(models_dir, folder))
    if (b.name == name) return b;
  return std::nullopt;
}

std::optional<BundledObject> bundled_by_path(const std::string& path) {
  std::error_code ec;
  const fs::path p = fs::weakly_canonical(fs::path(path), ec);
  if (ec) return std::nullopt;
  auto m = read_manifest(p.parent_path() / "manifest.json");
  if (!m) return std::nullopt;
  for (const BundledObject& b : *m) {
    std::error_code e2;
    if (fs::path(b.path).filename() == p.filename() && fs::equivalent(b.path, p, e2)) return b;
  }
  return std::nullopt;
}

std::string bundled_names(const std::string& models_dir) {
  std::string s;
  for (const char* folder : {"objects", "real"}) {
    std::vector<BundledObject> list;
    try {
      list = bundled_objects(models_dir, folder);
    } catch (const ManifestError&) {
      continue;
    }
    for (const BundledObject& b : list) s += (s.empty() ? "" : ", ") + b.name;
  }
  return s.empty() ? "none found in " + models_dir : s;
}

}  // namespace quadgrasp
