// Planner benchmarks for quadgrasp_bench (keys stability_us, handfit_ms, plan_s, plan_cached_ms).
#pragma once

#include "json.hpp"

#include <string>

namespace quadgrasp::tools {

/// Plans the bundled objects (models_dir/objects/*.ply), prints a table and returns the keys.
Json bench_planner(const std::string& models_dir, int runs, bool quick);

}  // namespace quadgrasp::tools
