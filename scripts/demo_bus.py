#!/usr/bin/env python3
"""The planner and the simulator on a private bus (scripts/demo step 3; run inside
scripts/privbus).

Starts lcm-logger, a quadgrasp_planner daemon and a quadgrasp_sim executor, then through the
Python client loads every bundled object by URI, plans it, asks for its contact sheet
(clusters | best convex | best constriction), and executes its best convex and best
constriction grasps on the simulator (lift, hold 1 s, then a torque about the grasp axis
ramped until slip), walking down the ranking past candidates the arm cannot reach or that
collide on the way in (at most 4 tries per kind). Writes into --out: <name>_sheet.png,
<name>_<convex|constriction>_trial.png (the trial at the pre-grasp pose, grasped, lifted and
after the disturbance, or where it failed), plans.json (per object the best grasps, the counts and the trials),
bus.lcmlog (every message of the run), planner.log, sim.log; prints a table.

usage: demo_bus.py --planner EXE --sim EXE --out DIR [--objects a,b,...]
"""
import io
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
from qgorch.client import REASONS, BusError, PlannerClient  # noqa: E402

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


TRIAL_PHASES = ("APPROACH", "LIFT", "HOLD", "DONE", "FAILED")


def strip(snapshots, path):
    """The trial's pictures side by side (Pillow), written atomically."""
    from PIL import Image
    ims = [Image.open(io.BytesIO(bytes(s.data))).convert("RGB") for s in snapshots if s.status == 0 and s.size]
    if not ims:
        return None
    out = Image.new("RGB", (sum(i.width for i in ims), max(i.height for i in ims)), "white")
    x = 0
    for i in ims:
        out.paste(i, (x, 0))
        x += i.width
    out.save(path + ".tmp", format="PNG")
    os.replace(path + ".tmp", path)
    return os.path.basename(path)


def try_trials(c, name, plan, constriction, mass, out_dir):
    """Execute the best candidate of a kind on the simulator; past unreachable/colliding ones."""
    kind = "constriction" if constriction else "convex"
    cands = [x for x in plan.candidates if (x.surface_type in (3, 4)) == constriction]
    tries = []
    for cand in cands[:4]:
        trial = c.execute(name, cand, uri=f"objects/{name}.ply", mass_kg=mass,
                          snapshot_phases=TRIAL_PHASES, snapshot_size=(320, 240), timeout=120)
        r = trial.result
        t = {"candidate_id": cand.candidate_id, "rank": cand.rank, "surface": SURFACE.get(cand.surface_type, "?"),
             "stability_index_mm": cand.stability_index * 1e3, "held": r.held, "dropped": r.dropped,
             "torque_sustained_nm": r.max_torque_sustained_nm, "grip_force_n": r.grip_force_n,
             "slip_mm": r.slip_mm, "slip_deg": r.slip_deg, "reason": REASONS[r.failure_reason],
             "failure": r.failure_message, "sim_s": r.sim_time_s, "wall_s": r.wall_time_s}
        tries.append(t)
        if REASONS[r.failure_reason] not in ("UNREACHABLE", "COLLISION"):
            t["picture"] = strip(trial.snapshots, os.path.join(out_dir, f"{name}_{kind}_trial.png"))
            break
    return tries


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--planner", required=True)
    ap.add_argument("--sim", required=True)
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
    slog = open(os.path.join(a.out, "sim.log"), "w")
    sid = "demo-sim"
    sim = subprocess.Popen([a.sim, "--instance-id", sid, "--model-root", os.path.join(REPO, "models"), "-q"],
                           stdout=slog, stderr=subprocess.STDOUT)
    masses = {o["name"]: o.get("mass_kg", 0.0) for o in (manifest["objects"] if isinstance(manifest, dict) else manifest)}
    results, failures = [], 0
    try:
        time.sleep(0.3)  # let the logger subscribe
        with PlannerClient(target=iid, sender="demo") as c, PlannerClient(target=sid, sender="demo-trials") as x:
            hb = c.wait_for_planner(timeout=20, instance_id=iid)
            print(f"planner {hb.instance_id} (version {hb.version}, pid {hb.pid}) on the private bus")
            hb = x.wait_for_executor(timeout=20, instance_id=sid)
            print(f"simulator {hb.instance_id} (role {hb.role}, pid {hb.pid}) on the private bus")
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
                    row["trials"] = {}
                    for constriction in (False, True):
                        tries = try_trials(x, name, plan, constriction, masses.get(name, 0.0), a.out)
                        row["trials"]["constriction" if constriction else "convex"] = tries
                        if tries:
                            t = tries[-1]
                            skipped = len(tries) - 1
                            what = ("held, sustained {:.3f} N*m (grip {:.0f} N)".format(t["torque_sustained_nm"],
                                                                                       t["grip_force_n"])
                                    if t["held"] else f"{t['reason'].lower()}: {t['failure'][:60]}")
                            print(f"{'':<15}   sim {'constriction' if constriction else 'convex':<12} "
                                  f"#{t['candidate_id']:<4} {what}" + (f" ({skipped} earlier not executable)"
                                                                       if skipped else ""))
                except (BusError, TimeoutError) as e:
                    failures += 1
                    row["error"] = str(e)
                    print(f"{name:<15} failed: {e}")
                results.append(row)
    finally:
        d.send_signal(signal.SIGTERM)
        sim.send_signal(signal.SIGTERM)
        d.wait(20)
        sim.wait(20)
        slog.close()
        logger.send_signal(signal.SIGINT)
        logger.wait(10)
        plog.close()
    tmp = os.path.join(a.out, "plans.json.tmp")
    with open(tmp, "w") as f:
        json.dump(results, f, indent=2)
    os.replace(tmp, os.path.join(a.out, "plans.json"))
    print(f"output: {a.out} (<object>_sheet.png, <object>_<kind>_trial.png, plans.json, bus.lcmlog, "
          "planner.log, sim.log)")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
