"""scripts/bench as users run it (CTest bench_quick; issue 16 item 7): `--quick --json PATH`
prints the table and merges its keys into PATH, keeping the keys of other benchmarks already
there. Speed targets are the bench's to report, not this test's: only the mechanism is checked
(the keys, their shape, the same-run baselines, the table)."""
import json
import os
import subprocess
from pathlib import Path

ROOT = Path(os.environ.get("QG_SOURCE_DIR", Path(__file__).resolve().parents[2]))


def test_bench_quick_prints_the_table_and_merges_the_json(tmp_path):
    out = tmp_path / "bench.json"
    out.write_text(json.dumps({"other_benchmark_key": 42}))
    p = subprocess.run([str(ROOT / "scripts" / "bench"), "--quick", "--json", str(out)], cwd=ROOT,
                       capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    j = json.loads(out.read_text())
    assert j["other_benchmark_key"] == 42  # kept
    for key in ("plan_s", "plan_paper_s", "real_plan_s"):
        assert {"median", "worst"} <= set(j[key]), (key, j[key])
        assert 0 < j[key]["median"] <= j[key]["worst"], (key, j[key])
    assert set(j["plan_s"]["by_object"]) == set(j["plan_paper_s"]["by_object"])  # the baseline, same objects
    assert j["plan_search_paper_ratio"]["median"] > 0
    for key in ("sim_rtf", "sim_rtf_heavy", "sim_rtf_heavy_full", "bus_plan_cold_s", "handfit_ms"):
        assert key in j, key
    assert j["sim_rtf_heavy_triangles"][0] < j["sim_rtf_heavy_triangles"][1]  # the collision mesh simplified
    assert j["sim_simplified_trials"] >= 10 and 0 <= j["sim_simplified_torque_diff"] <= j["sim_simplified_torque_diff_max"]
    for words in ("plan_s (median over objects", "sim_rtf ", "sim_rtf_heavy ", "sim_simplified_torque_diff"):
        assert words in p.stdout, words
