// Renderer benchmark for quadgrasp_bench (keys render_ms, render_sheet_ms, render_context_ms).
#pragma once

#include "json.hpp"

#include <string>

namespace quadgrasp::tools {

/// Renders the best grasp and the contact sheet of a few bundled objects; prints a table.
Json bench_render(const std::string& models_dir, int runs, bool quick);

}  // namespace quadgrasp::tools
