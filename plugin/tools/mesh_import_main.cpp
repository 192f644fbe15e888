// quadgrasp_mesh_import PATH MAX_TRIANGLES: the mesh import helper (mesh.hpp import_isolated).
// Reads the file with assimp in this short-lived process, under a memory limit (address space,
// $QG_MESH_IMPORT_MEMORY_MB, default 4096), and writes the triangles to stdout: "QGMI1\n",
// uint64 vertex count, uint64 triangle count, the vertices (3 doubles each), the triangles
// (3 int32 each). Exit 0; 3 with the import's own error on stderr (6: over the triangle limit);
// 4 when out of memory;
// 2 on bad arguments. A crash here is the point: it is this process that goes.
#include "mesh/mesh.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <new>
#include <string>
#include <vector>

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: quadgrasp_mesh_import PATH MAX_TRIANGLES (the planner's mesh import helper)\n");
    return 2;
  }
  char* end = nullptr;
  const unsigned long long max = std::strtoull(argv[2], &end, 10);
  if (end == argv[2] || *end != '\0' || max == 0) {
    std::fprintf(stderr, "quadgrasp_mesh_import: MAX_TRIANGLES must be a positive integer, got '%s'\n", argv[2]);
    return 2;
  }
  long mb = 4096;
  if (const char* e = std::getenv("QG_MESH_IMPORT_MEMORY_MB"); e && std::atol(e) > 0) mb = std::atol(e);
  rlimit lim{};
  lim.rlim_cur = lim.rlim_max = static_cast<rlim_t>(mb) << 20;
  setrlimit(RLIMIT_AS, &lim);
  try {
    const quadgrasp::RawMesh raw = quadgrasp::import_with_assimp(argv[1], static_cast<std::size_t>(max));
    std::vector<char> out;
    const std::uint64_t nv = raw.vertices.size(), nt = raw.triangles.size();
    out.reserve(6 + 16 + nv * 24 + nt * 12);
    const char magic[] = "QGMI1\n";
    out.insert(out.end(), magic, magic + 6);
    auto put = [&out](const void* p, std::size_t n) {
      const char* c = static_cast<const char*>(p);
      out.insert(out.end(), c, c + n);
    };
    put(&nv, 8);
    put(&nt, 8);
    for (const auto& v : raw.vertices) put(v.data(), 24);
    for (const auto& t : raw.triangles) {
      const std::int32_t x[3] = {t[0], t[1], t[2]};
      put(x, 12);
    }
    for (std::size_t off = 0; off < out.size();) {
      const ssize_t w = write(1, out.data() + off, out.size() - off);
      if (w <= 0) return 5;
      off += static_cast<std::size_t>(w);
    }
    return 0;
  } catch (const quadgrasp::MeshTooLargeError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 6;
  } catch (const quadgrasp::MeshError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 3;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "the importer ran out of its %ld MB memory limit on it\n", mb);
    return 4;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "the importer failed: %s\n", e.what());
    return 4;
  }
}
