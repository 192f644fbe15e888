// Placeholder until the renderer (stage 11) is wired in: snapshots are refused clearly.
#include "service/snapshot_render.hpp"

#include <stdexcept>

namespace quadgrasp {
SnapshotOutput render_snapshot(const SnapshotInput&) {
  throw std::runtime_error("snapshots are not available in this build yet (the renderer is not wired in)");
}
}  // namespace quadgrasp
