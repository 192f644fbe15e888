#!/usr/bin/env python3
"""The planner on a private bus (scripts/demo step 3; run inside scripts/privbus).

Starts lcm-logger and a quadgrasp_planner daemon, then through the Python client loads every
bundled object by URI, plans it and asks for its contact sheet (clusters | best convex | best
constriction). Writes into --out: <name>_sheet.png, plans.json (per object the best grasps and
the counts), bus.lcmlog (every message of the run), planner.log; prints a table.

usage: demo_bus.py --planner EXE --out DIR [--objects a,b,...]
"""
import argparse
import json
import os
import signal
import subprocess
import sys
import time

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
sys.path.insert(0, os.path.join(REPO, "orchestrator"))

import qgbus  # noqa: E402
from qgorch.client import BusError, PlannerClient  # noqa: E402

SURFACE = {1: "ellipsoid", 2: "cylinder", 3: "hyperboloid", 4: "constriction"}


def best_of(plan, constriction):
    for c in plan.candidates:  # ranked, best first
        if (c.surface_type in (3, 4)) == constriction:
            return c
    return None


def describe(c):
    if c is None:
        return None
    return {"candidate_id": c.candidate_id, "rank": c.rank, "surface": SURFACE.get(c.surface_type, "?"),
            "contact_area_cm2": [a * 1e4 for a in c.contact_area_m2], "e_n_mm": [e * 1e3 for e in c.contact_e_n_m],
            "stability_index_mm": c.stability_index * 1e3, "position_m": list(c.position_m)}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--planner", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--objects", default="")
    a = ap.parse_args()
    if not qgbus.in_private_bus():
        sys.exit("demo_bus.py: run inside scripts/privbus")
    with open(os.path.join(REPO, "models", "objects", "manifest.json")) as f:
        manifest = json.load(f)
    objects = [o["name"] for o in (manifest["objects"] if isinstance(manifest, dict) else manifest)]
    if a.objects:
        want = a.objects.split(",")
        unknown = [w for w in want if w not in objects]
        if unknown:
            sys.exit(f"demo_bus.py: unknown objects {unknown}; bundled: {', '.join(objects)}")
        objects = want
    os.makedirs(a.out, exist_ok=True)
    log_path = os.path.join(a.out, "bus.lcmlog")
    if os.path.exists(log_path):
        os.remove(log_path)
    logger = subprocess.Popen(["lcm-logger", "-q", "-f", log_path], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
    plog = open(os.path.join(a.out, "planner.log"), "w")
    iid = "demo-planner"
    d = subprocess.Popen([a.planner, "--instance-id", iid, "--model-root", os.path.join(REPO, "models")],
                         stdout=plog, stderr=subprocess.STDOUT)
    results, failures = [], 0
    try:
        time.sleep(0.3)  # let the logger subscribe
        with PlannerClient(target=iid, sender="demo") as c:
            hb = c.wait_for_planner(timeout=20, instance_id=iid)
            print(f"planner {hb.instance_id} (version {hb.version}, pid {hb.pid}) on the private bus")
            print(f"{'object':<15} {'tris':>6} {'valid':>6} {'plan_s':>7}  {'best convex':<34} {'best constriction':<34}")
            for name in objects:
                row = {"object": name}
                try:
                    st = c.load(name, uri=f"objects/{name}.ply", name=name)
                    t0 = time.perf_counter()
                    plan = c.plan(name, timeout=120)
                    row["plan_s"] = time.perf_counter() - t0
                    sheet = c.snapshot(name, view="sheet", width=960, height=300, plan_request_id=plan.request_id)
                    png = os.path.join(a.out, f"{name}_sheet.png")
                    with open(png + ".tmp", "wb") as f:
                        f.write(bytes(sheet.data))
                    os.replace(png + ".tmp", png)
                    row.update(triangles=st.num_triangles, valid=plan.num_valid, generated=plan.num_generated,
                               best_convex=describe(best_of(plan, False)),
                               best_constriction=describe(best_of(plan, True)), sheet=os.path.basename(png))

                    def cell(b):
                        if not b:
                            return "-"
                        return f"{b['surface']} Q {b['stability_index_mm']:.2f} mm (#{b['rank']})"
                    print(f"{name:<15} {st.num_triangles:>6} {plan.num_valid:>6} {row['plan_s']:>7.2f}  "
                          f"{cell(row['best_convex']):<34} {cell(row['best_constriction']):<34}")
                except (BusError, TimeoutError) as e:
                    failures += 1
                    row["error"] = str(e)
                    print(f"{name:<15} failed: {e}")
                results.append(row)
    finally:
        d.send_signal(signal.SIGTERM)
        d.wait(20)
        logger.send_signal(signal.SIGINT)
        logger.wait(10)
        plog.close()
    tmp = os.path.join(a.out, "plans.json.tmp")
    with open(tmp, "w") as f:
        json.dump(results, f, indent=2)
    os.replace(tmp, os.path.join(a.out, "plans.json"))
    print(f"output: {a.out} (<object>_sheet.png, plans.json, bus.lcmlog, planner.log)")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
