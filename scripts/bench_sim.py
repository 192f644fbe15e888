#!/usr/bin/env python3
"""The simulator's collision mesh in the bench (scripts/bench; issue 15).

- sim_rtf_heavy: full trials (lift, hold, torque ramp) of the heaviest real-suite object's best
  grasp (real/thermometer, 28k triangles, 38 shells, open) with the default collision mesh
  (simplified above contact.collision_max_triangles), median of N; the same with the full mesh
  as the baseline (sim_rtf_heavy_full), measured in the same run.
- sim_simplified_torque_diff: on the nine bundled objects, best convex and best constriction
  grasp each, the torque sustained before slip with a collision mesh simplified as far as the
  error bound allows (collision_max_triangles 2000, the default error bound) against the full
  mesh: median and worst relative difference, with the triangle counts.

    python scripts/bench_sim.py --trial build/sim/quadgrasp_sim_trial [--runs 5] [--json PATH]
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
OBJECTS = ["bowl", "pet_bottle_1", "duck", "teapot", "cat", "pet_bottle_2", "tokkuri", "salt_shaker",
           "squeeze_bottle"]


def physics(tmp, name, max_triangles):
    cfg = json.load(open(os.path.join(REPO, "sim", "config", "physics.json")))
    cfg["contact"]["collision_max_triangles"] = max_triangles
    p = os.path.join(tmp, name)
    json.dump(cfg, open(p, "w"))
    return p


def trial(exe, obj, candidate, phys, extra=()):
    with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as f:
        out = f.name
    try:
        p = subprocess.run([exe, obj, "--candidate", candidate, "--grip", "10", "--physics", phys, "--json", out,
                            *extra], capture_output=True, text=True, timeout=600)
        if p.returncode == 1:
            return None  # no such candidate
        if p.returncode != 0:
            sys.exit(f"bench_sim: {obj} {candidate}: exit {p.returncode}: {p.stderr.strip()}")
        return json.load(open(out))
    finally:
        os.unlink(out)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--trial", required=True)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--json")
    a = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="qg-bench-sim-")
    default = os.path.join(REPO, "sim", "config", "physics.json")
    err_mm = 1e3 * json.load(open(default))["contact"]["collision_max_error_m"]
    full = physics(tmp, "full.json", 10_000_000)
    coarse = physics(tmp, "coarse.json", 2000)
    out = {}
    heavy = {}
    for label, ph in (("simplified", default), ("full", full)):
        j = trial(a.trial, "real/thermometer", "best", ph, ("--bench", "--runs", str(a.runs)))
        heavy[label] = j
    out["sim_rtf_heavy"] = heavy["simplified"]["bench"]["sim_rtf"]
    out["sim_rtf_heavy_full"] = heavy["full"]["bench"]["sim_rtf"]
    out["sim_rtf_heavy_speedup"] = out["sim_rtf_heavy"] / out["sim_rtf_heavy_full"]
    out["sim_rtf_heavy_triangles"] = [heavy["simplified"]["collision_triangles"], heavy["full"]["collision_triangles"]]
    out["sim_rtf_heavy_torque_nm"] = [heavy["simplified"]["max_disturbance_sustained"],
                                      heavy["full"]["max_disturbance_sustained"]]
    rows, diffs = [], []
    for obj in OBJECTS:
        for cand in ("best-convex", "best-constriction"):
            f = trial(a.trial, obj, cand, full)
            if f is None:
                continue
            c = trial(a.trial, obj, cand, coarse)
            tf, tc = f["max_disturbance_sustained"], c["max_disturbance_sustained"]
            d = abs(tc - tf) / tf if tf > 0 else (0.0 if tc == 0 else float("inf"))
            diffs.append(d)
            rows.append((obj, cand, f["collision_triangles"], c["collision_triangles"], tf, tc, d, f["held"], c["held"]))
    out["sim_simplified_torque_diff"] = statistics.median(diffs)
    out["sim_simplified_torque_diff_max"] = max(diffs)
    out["sim_simplified_trials"] = len(diffs)
    out["sim_collision_max_error_mm"] = err_mm
    print("\nthe collision mesh (contact.collision_max_*; full trials at 10 N, torque ramp)")
    print(f"  {'sim_rtf_heavy':<28} {out['sim_rtf_heavy']:8.1f}   (target >= 20; real/thermometer, collision mesh "
          f"{out['sim_rtf_heavy_triangles'][0]} of {out['sim_rtf_heavy_triangles'][1]} triangles, median of {a.runs})")
    print(f"  {'sim_rtf_heavy_full':<28} {out['sim_rtf_heavy_full']:8.1f}   (the full mesh: baseline; simplified "
          f"x{out['sim_rtf_heavy_speedup']:.2f}; torque {out['sim_rtf_heavy_torque_nm'][0]:.3f} vs "
          f"{out['sim_rtf_heavy_torque_nm'][1]:.3f} N*m)")
    print(f"  {'sim_simplified_torque_diff':<28} {100 * out['sim_simplified_torque_diff']:7.1f}%   (median over "
          f"{len(diffs)} grasps of the nine, simplified to the {err_mm:g} mm bound vs full; worst "
          f"{100 * out['sim_simplified_torque_diff_max']:.1f}%)")
    for r in rows:
        print(f"    {r[0]:<15} {r[1]:<18} {r[2]:6d} -> {r[3]:5d} triangles  {r[4]:.3f} -> {r[5]:.3f} N*m  "
              f"{100 * r[6]:5.1f}%  held {r[7]}/{r[8]}")
    out["sim_simplified_rows"] = [dict(object=r[0], candidate=r[1], triangles_full=r[2], triangles_simplified=r[3],
                                       torque_full_nm=r[4], torque_simplified_nm=r[5], diff=r[6]) for r in rows]
    if a.json:
        json.dump(out, open(a.json, "w"), indent=1)


if __name__ == "__main__":
    main()
