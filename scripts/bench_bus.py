#!/usr/bin/env python3
"""The planner over the bus (scripts/bench runs this inside scripts/privbus).

A quadgrasp_planner daemon and a PlannerClient on the private bus; the 10k-triangle duck.
  bus_roundtrip_ms     a request answered without work (plan of an unknown object): the baseline
  bus_plan_cold_s      plan with no_cache (clustering and everything recomputed), median of 5
  bus_plan_cached_ms   the same plan again (whole-plan cache), median of 20
  bus_snapshot_ms      a 640x480 snapshot of the best candidate over the bus, median of 10
usage: bench_bus.py --planner EXE [--json PATH] [--quick]
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
sys.path.insert(0, os.path.join(REPO, "orchestrator"))

import qgbus  # noqa: E402
from qgorch.client import PlannerClient  # noqa: E402


def timed(f):
    t0 = time.perf_counter()
    r = f()
    return time.perf_counter() - t0, r


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--planner", required=True)
    ap.add_argument("--json")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--object", default="duck")
    a = ap.parse_args()
    if not qgbus.in_private_bus():
        sys.exit("bench_bus.py: run inside scripts/privbus")
    n_cold, n_cached, n_snap, n_rt = (2, 5, 3, 10) if a.quick else (5, 20, 10, 50)
    iid = "bench-planner"
    d = subprocess.Popen([a.planner, "--instance-id", iid, "--model-root", os.path.join(REPO, "models"), "-q"],
                         stderr=subprocess.DEVNULL)
    out = {}
    try:
        with PlannerClient(target=iid, resend_s=30.0) as c:
            c.wait_for_planner(timeout=20, instance_id=iid)
            st = c.load(a.object, uri=f"objects/{a.object}.ply")
            rt = [timed(lambda: c.plan("not_loaded", check=False))[0] * 1e3 for _ in range(n_rt)]
            cold, cached, snap = [], [], []
            plan = None
            for _ in range(n_cold):
                dt, plan = timed(lambda: c.plan(a.object, no_cache=True, timeout=120))
                cold.append(dt)
            for _ in range(n_cached):
                dt, p = timed(lambda: c.plan(a.object, timeout=60))
                assert p.cached, "expected a cached plan"
                cached.append(dt * 1e3)
            best = plan.candidates[0].candidate_id if plan.num_candidates else 0
            snap_err = ""
            for _ in range(n_snap):
                dt, s = timed(lambda: c.snapshot(a.object, candidate_id=best, check=False))
                if s.status != 0:
                    snap_err = s.message
                    break
                snap.append(dt * 1e3)
    finally:
        d.terminate()
        d.wait(10)
    med = statistics.median
    out["bus_object"] = {"name": a.object, "triangles": st.num_triangles}
    out["bus_roundtrip_ms"] = med(rt)
    out["bus_plan_cold_s"] = med(cold)
    out["bus_plan_cached_ms"] = med(cached)
    out["bus_plan_runs"] = {"cold": n_cold, "cached": n_cached, "roundtrip": n_rt, "snapshot": len(snap)}
    if snap:
        out["bus_snapshot_ms"] = med(snap)
    print(f"\nplanner over the bus ({a.object}, {st.num_triangles} triangles; private bus, medians)")
    print(f"  {'bus_roundtrip_ms':<20} {med(rt):10.2f}   (no work: the baseline; median of {n_rt})")
    print(f"  {'bus_plan_cold_s':<20} {med(cold):10.3f}   (target <= 0.5; median of {n_cold})")
    print(f"  {'bus_plan_cached_ms':<20} {med(cached):10.2f}   (target <= 20; {med(cached) / med(rt):.1f}x the "
          f"round trip; median of {n_cached})")
    if snap:
        print(f"  {'bus_snapshot_ms':<20} {med(snap):10.2f}   (640x480 PNG of the best grasp; median of {len(snap)})")
    else:
        print(f"  bus_snapshot_ms      not measured: {snap_err}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=2)


if __name__ == "__main__":
    main()
