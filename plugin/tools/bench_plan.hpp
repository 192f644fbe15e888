// Planner benchmarks for quadgrasp_bench (keys stability_us, handfit_ms, plan_s, plan_cached_ms,
// plan_serial_*, plan_paper_s, plan_search_paper_ratio, plan_candidates; real_plan_s,
// real_plan_paper_s).
#pragma once

#include "json.hpp"

#include <string>

namespace quadgrasp::tools {

/// Plans the bundled objects (models_dir/objects/*.ply), prints a table and returns the keys.
Json bench_planner(const std::string& models_dir, int runs, bool quick);

/// Plans the third-party suite (models_dir/real/manifest.json; with quick a subset of four) as quadgrasp_plan loads real/NAME, the search and the paper's patterns, prints a
/// table and returns real_plan_s and real_plan_paper_s. A mesh that fails to load or plan is
/// printed and recorded ("error"), the others still run. Throws ManifestError for a broken
/// manifest, std::runtime_error when it lists nothing.
Json bench_real(const std::string& models_dir, int runs, bool quick);

}  // namespace quadgrasp::tools
