// The mesh import in a child process (mesh.hpp import_isolated): posix_spawn of the helper
// quadgrasp_mesh_import, its answer on a pipe (a binary stream: "QGMI1\n", then the vertex and
// triangle counts and arrays), its error on another; the child's end (exit status or signal) and
// a deadline decide what the caller is told.
#include "mesh/mesh.hpp"

#include <dlfcn.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

extern char** environ;

namespace quadgrasp {

namespace {

std::string quoted(const std::string& s) { return "\"" + s + "\""; }

// A message that may quote a hostile file's bytes: valid UTF-8 kept, anything else (control
// bytes, broken sequences) as \xNN, so that it can go into a terminal, a JSON and a message.
std::string printable(const std::string& s) {
  std::string out;
  const auto* u = reinterpret_cast<const unsigned char*>(s.data());
  const std::size_t n = s.size();
  char hex[8];
  for (std::size_t i = 0; i < n;) {
    const unsigned char c = u[i];
    std::size_t len = c < 0x80 ? 1 : (c >> 5) == 0x6 ? 2 : (c >> 4) == 0xe ? 3 : (c >> 3) == 0x1e ? 4 : 0;
    bool ok = len > 0 && i + len <= n && !(len == 1 && (c < 0x20 || c == 0x7f) && c != '\t');
    for (std::size_t k = 1; ok && k < len; ++k) ok = (u[i + k] >> 6) == 0x2;
    if (ok) {
      out.append(s, i, len);
      i += len;
    } else {
      std::snprintf(hex, sizeof hex, "\\x%02x", c);
      out += hex;
      ++i;
    }
  }
  return out;
}

[[noreturn]] void fail(const std::string& path, const std::string& problem) {
  throw MeshError(quoted(path) + ": " + printable(problem));
}

std::string helper_path() {
  namespace fs = std::filesystem;
  if (const char* e = std::getenv("QG_MESH_IMPORT_HELPER"); e && *e) return e;
  static const int anchor = 0;  // an object of this library: dladdr names the file it is in
  Dl_info info{};
  if (dladdr(&anchor, &info) && info.dli_fname) {
    const fs::path lib = fs::path(info.dli_fname).parent_path();
    for (const fs::path& p : {lib / "quadgrasp_mesh_import", lib / ".." / "libexec" / "quadgrasp" / "quadgrasp_mesh_import"}) {
      std::error_code ec;
      if (fs::is_regular_file(p, ec)) return p.string();
    }
  }
  return "";
}

// The PLY header's element counts against the limit and the file's size (a binary face takes
// at least 13 bytes, a vertex 12; an ASCII one at least 6 and 6), before anything is imported.
void check_ply_header(const std::string& path, std::size_t max_triangles) {
  std::ifstream in(path, std::ios::binary);
  std::string magic;
  if (!std::getline(in, magic) || magic.rfind("ply", 0) != 0) return;
  const auto size = std::filesystem::file_size(path);
  bool binary = false;
  std::string line;
  for (int n = 0; n < 200 && std::getline(in, line); ++n) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ls(line);
    std::string word, what, count;
    ls >> word;
    if (word == "format") {
      ls >> what;
      binary = what.rfind("binary", 0) == 0;
    } else if (word == "element") {
      ls >> what >> count;
      char* end = nullptr;
      errno = 0;
      const double c = std::strtod(count.c_str(), &end);
      if (count.empty() || end == count.c_str() || *end != '\0' || !(c >= 0) || c != static_cast<double>(static_cast<long long>(c)) || errno == ERANGE)
        fail(path, "cannot be read as a mesh: its PLY header gives element " + what + " the count \"" + count +
                       "\", not a whole number");
      const double per = what == "face" ? (binary ? 13.0 : 6.0) : (binary ? 12.0 : 6.0);
      if (what == "face" && c > static_cast<double>(max_triangles))
        throw MeshTooLargeError(quoted(path) + ": has " + count + " faces in its PLY header, more than the limit of " +
                                std::to_string(max_triangles) + " triangles");
      if (c * per > static_cast<double>(size))
        fail(path, "cannot be read as a mesh: its PLY header announces " + count + " " + what + " elements, more than its " +
                       std::to_string(size) + " bytes can hold (the file is truncated or corrupt)");
    } else if (word == "end_header") {
      return;
    }
  }
}

}  // namespace

// A binary STL: an 80-byte header, a uint32 triangle count, 50 bytes per triangle. The count
// against the limit, and against the size when the file is binary (an ASCII STL starts with
// "solid" and has no count; a binary one may too, so only a size that matches decides).
static void check_stl_header(const std::string& path, std::size_t max_triangles) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext != ".stl") return;
  const auto size = std::filesystem::file_size(path);
  std::ifstream in(path, std::ios::binary);
  char head[84];
  if (size < 84 || !in.read(head, 84)) return;
  std::uint32_t n = 0;
  std::memcpy(&n, head + 80, 4);  // little-endian by the format; this machine's order too (x86, ARM)
  const bool ascii = std::string(head, 5) == "solid" && 84 + 50ull * n != size;
  if (ascii) return;
  if (n > max_triangles)
    throw MeshTooLargeError(quoted(path) + ": has " + std::to_string(n) + " triangles, more than the limit of " +
                            std::to_string(max_triangles) + "; raise max_triangles or simplify the mesh");  // as after an import
  if (84 + 50ull * n > size)
    fail(path, "cannot be read as a mesh: its binary STL header announces " + std::to_string(n) +
                   " triangles, more than its " + std::to_string(size) + " bytes hold (the file is truncated)");
}

// An OFF file ([C][N][4]OFF, then "nv nf ne", comments after '#'): the counts must be whole and
// non-negative, the faces within the limit, and an ASCII file must be big enough for them (a
// vertex takes at least 6 bytes, "0 0 0\n", a face 8, "3 0 0 0\n"). Binary OFF is assimp's to refuse.
static void check_off_header(const std::string& path, std::size_t max_triangles) {
  std::ifstream in(path, std::ios::binary);
  std::string magic;
  if (!(in >> magic)) return;
  const std::size_t at = magic.find("OFF");
  if (at == std::string::npos || magic.find_first_not_of("CN4ST") < at || at + 3 != magic.size()) return;
  const auto size = std::filesystem::file_size(path);
  std::string tok;
  std::vector<std::string> counts;
  while (counts.size() < 2 && in >> tok) {
    if (tok[0] == '#') {
      std::string rest;
      std::getline(in, rest);
      continue;
    }
    if (tok == "BINARY") return;
    counts.push_back(tok);
  }
  if (counts.size() < 2) fail(path, "cannot be read as a mesh: its OFF header has no vertex and face counts");
  double c[2];
  for (int i = 0; i < 2; ++i) {
    char* end = nullptr;
    errno = 0;
    c[i] = std::strtod(counts[i].c_str(), &end);
    if (end == counts[i].c_str() || *end != '\0' || !(c[i] >= 0) || errno == ERANGE ||
        c[i] != static_cast<double>(static_cast<long long>(c[i])))
      fail(path, std::string("cannot be read as a mesh: its OFF header gives the ") + (i ? "face" : "vertex") +
                     " count \"" + counts[i] + "\", not a whole number");
  }
  if (c[1] > static_cast<double>(max_triangles))
    throw MeshTooLargeError(quoted(path) + ": has " + counts[1] + " faces in its OFF header, more than the limit of " +
                            std::to_string(max_triangles) + " triangles");
  if (6.0 * c[0] + 8.0 * c[1] > static_cast<double>(size))
    fail(path, "cannot be read as a mesh: its OFF header announces " + counts[0] + " vertices and " + counts[1] +
                   " faces, more than its " + std::to_string(size) + " bytes can hold (the file is truncated or corrupt)");
}

void check_mesh_header(const std::string& path, std::size_t max_triangles) {
  check_ply_header(path, max_triangles);
  check_stl_header(path, max_triangles);
  check_off_header(path, max_triangles);
}

RawMesh import_isolated(const std::string& path, std::size_t max_triangles, std::string* note) {
  check_mesh_header(path, max_triangles);
  const std::string helper = helper_path();
  if (helper.empty()) {
    if (note) *note = "imported in this process: the import helper quadgrasp_mesh_import was not found";
    return import_with_assimp(path, max_triangles);
  }
  int out[2], err[2];
  if (pipe2(out, O_CLOEXEC) != 0) fail(path, std::string("cannot start the import helper: pipe: ") + std::strerror(errno));
  if (pipe2(err, O_CLOEXEC) != 0) {
    close(out[0]);
    close(out[1]);
    fail(path, std::string("cannot start the import helper: pipe: ") + std::strerror(errno));
  }
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, out[1], 1);
  posix_spawn_file_actions_adddup2(&fa, err[1], 2);
  const std::string limit = std::to_string(max_triangles);
  std::vector<char*> argv{const_cast<char*>(helper.c_str()), const_cast<char*>(path.c_str()),
                          const_cast<char*>(limit.c_str()), nullptr};
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, helper.c_str(), &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  close(out[1]);
  close(err[1]);
  if (rc != 0) {
    close(out[0]);
    close(err[0]);
    fail(path, "cannot start the import helper " + helper + ": " + std::strerror(rc));
  }
  double timeout_s = 60.0;
  if (const char* e = std::getenv("QG_MESH_IMPORT_TIMEOUT_S"); e && std::atof(e) > 0) timeout_s = std::atof(e);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  std::string data, message;
  bool out_open = true, err_open = true, timed_out = false;
  char buf[1 << 16];
  while (out_open || err_open) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      timed_out = true;
      break;
    }
    pollfd fds[2] = {{out[0], POLLIN, 0}, {err[0], POLLIN, 0}};
    const int n = poll(fds, 2, static_cast<int>(std::min<long long>(left.count(), 1000)));
    if (n < 0 && errno != EINTR) break;
    for (int k = 0; k < 2; ++k) {
      if (!(fds[k].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      const ssize_t r = read(fds[k].fd, buf, sizeof buf);
      if (r > 0) {
        (k == 0 ? data : message).append(buf, static_cast<std::size_t>(r));
        if (k == 1 && message.size() > 65536) message.resize(65536);
      } else if (r == 0 || (r < 0 && errno != EINTR && errno != EAGAIN)) {
        (k == 0 ? out_open : err_open) = false;
      }
    }
  }
  if (timed_out) kill(pid, SIGKILL);
  close(out[0]);
  close(err[0]);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  while (!message.empty() && (message.back() == '\n' || message.back() == '\r')) message.pop_back();
  if (timed_out)
    fail(path, "cannot be read as a mesh: the importer took more than " + std::to_string(static_cast<int>(timeout_s)) +
                   " s on it and was stopped");
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    fail(path, "cannot be read as a mesh: the importer (assimp) crashed on it (signal " + std::to_string(sig) + ", " +
                   strsignal(sig) + "); the file is corrupt or of a form the importer mishandles");
  }
  const int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  if (code == 3) throw MeshError(printable(message));  // the import's own MeshError
  if (code == 6) throw MeshTooLargeError(printable(message));
  if (code == 4) fail(path, "cannot be read as a mesh: " + message);
  if (code != 0) fail(path, "cannot be read as a mesh: the import helper failed (exit " + std::to_string(code) + ")" +
                                (message.empty() ? "" : ": " + message));
  // The answer: "QGMI1\n", uint64 nv, uint64 nt, nv x 3 doubles, nt x 3 int32.
  const std::string magic = "QGMI1\n";
  if (data.size() < magic.size() + 16 || data.compare(0, magic.size(), magic) != 0)
    fail(path, "cannot be read as a mesh: the import helper gave an unreadable answer");
  std::uint64_t nv = 0, nt = 0;
  std::memcpy(&nv, data.data() + magic.size(), 8);
  std::memcpy(&nt, data.data() + magic.size() + 8, 8);
  const std::size_t need = magic.size() + 16 + nv * 24 + nt * 12;
  if (nv > (1ull << 31) || nt > (1ull << 31) || data.size() != need)
    fail(path, "cannot be read as a mesh: the import helper gave an unreadable answer");
  RawMesh raw;
  raw.vertices.resize(nv);
  raw.triangles.resize(nt);
  const char* p = data.data() + magic.size() + 16;
  for (std::size_t i = 0; i < nv; ++i, p += 24) std::memcpy(raw.vertices[i].data(), p, 24);
  for (std::size_t i = 0; i < nt; ++i, p += 12) {
    std::int32_t t[3];
    std::memcpy(t, p, 12);
    raw.triangles[i] = Eigen::Vector3i(t[0], t[1], t[2]);
  }
  return raw;
}

}  // namespace quadgrasp
