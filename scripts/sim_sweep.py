#!/usr/bin/env python3
"""Every grasp the planner finds valid without its lift check, on the nine bundled objects,
through the simulator (lift and hold, no disturbance), and write docs/sim_sweep.md: how many the
simulated arm picks up and holds, which it drops, and what the planner's lift check (the
manifest's masses; docs/method.md section 7) says of each. The planner against the simulator,
over all its valid answers rather than the best of each. A docs generator, not a test: about
2 minutes on 2 cores.

usage: scripts/sim_sweep.py [--trial quadgrasp_sim_trial] [--plan quadgrasp_plan]
                            [--out docs/sim_sweep.md] [--json out/sim_sweep.json] [--jobs 2]"""
import argparse
import concurrent.futures
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def plan_all(exe, *args):
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "plan.json")
        p = subprocess.run([exe, "--json", path, "-q", *args], capture_output=True, text=True)
        if p.returncode != 0:
            sys.exit(f"sim_sweep: {exe} failed (exit {p.returncode}): {p.stderr.strip()}")
        return json.load(open(path))


def trial(exe, name, cid):
    cmd = [exe, name, "--candidate", str(cid), "--no-disturb", "--json", "-"]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"sim_sweep: {' '.join(cmd)} failed (exit {p.returncode}): {p.stderr.strip()}")
    return json.loads(p.stdout[p.stdout.index("\n{") + 1:])


def approach(c):
    z = c["approach"][2]
    return "from above" if z < -0.9 else "from below" if z > 0.9 else "horizontal" if abs(z) < 0.1 else "oblique"


def plot(rows, names, path):
    """Each grasp's lift margin (log scale) on its object's row: held (green) or dropped (red),
    hollow where the lift check excludes it; the check's threshold at 1."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(8, 3.6), dpi=110)
    for k, n in enumerate(names):
        mine = [r for r in rows if r["object"] == n]
        for held in (True, False):
            pts = [r for r in mine if r["held"] == held]
            if not pts:
                continue
            # a small fixed spread per candidate id, so that equal margins stay visible
            ys = [k + ((r["id"] * 37) % 11 - 5) * 0.05 for r in pts]
            ax.scatter([max(r["margin"], 1e-2) for r in pts], ys, s=22,
                       facecolors=["none" if not r["passes_check"] else ("tab:green" if held else "tab:red")
                                   for r in pts],
                       edgecolors="tab:green" if held else "tab:red", linewidths=1.2,
                       label=("held" if held else "dropped while lifting"))
    ax.axvline(1.0, color="0.3", lw=1, ls="--")
    ax.text(1.05, len(names) - 0.5, "lift check: margin >= 1", fontsize=8, color="0.3", va="top")
    ax.set_xscale("log")
    ax.set_yticks(range(len(names)))
    ax.set_yticklabels(names, fontsize=8)
    ax.set_ylim(-0.7, len(names) - 0.3)
    ax.set_xlabel("lift margin from the plan: pad force at the 2 mm press / force carrying the weight needs")
    handles, labels = ax.get_legend_handles_labels()
    seen = {}
    for h, lab in zip(handles, labels):
        seen.setdefault(lab, h)
    ax.legend(seen.values(), [f"{k} (hollow: excluded by the check)" if k == "held" else k for k in seen],
              fontsize=8, loc="lower left")
    ax.set_title("Every grasp valid without the lift check, through the simulator (lift and hold)", fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--trial", default=str(ROOT / "build/sim/quadgrasp_sim_trial"))
    ap.add_argument("--plan", default=str(ROOT / "build/plugin/tools/quadgrasp_plan"))
    ap.add_argument("--out", default=str(ROOT / "docs/sim_sweep.md"))
    ap.add_argument("--json", default=str(ROOT / "out/sim_sweep.json"))
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    if a.jobs < 1:
        sys.exit(f"sim_sweep: --jobs must be >= 1, got {a.jobs}")
    t0 = time.time()
    manifest = {o["name"]: o for o in json.loads((ROOT / "models/objects/manifest.json").read_text())}
    plans = plan_all(a.plan, "--mass", "0")  # no lift check: every grasp valid but for it
    checked = {o["name"]: {c["id"]: c for c in o["candidates"]} for o in plan_all(a.plan)}  # the manifest's masses
    work = [(o, c) for o in plans for c in o["candidates"] if c["status"] == "valid"]
    with concurrent.futures.ThreadPoolExecutor(a.jobs) as pool:
        results = list(pool.map(lambda w: trial(a.trial, w[0]["name"], w[1]["id"]), work))
    rows = []
    for (o, c), r in zip(work, results):
        k = checked[o["name"]][c["id"]]
        force = min(p["force_n"] for p in k["pads"])
        rows.append({"object": o["name"], "id": c["id"], "rank": c["rank"], "surface": c["surface"],
                     "approach": approach(c), "mass_kg": manifest[o["name"]]["mass_kg"],
                     "planned_pad_force_n": force, "needed_pad_force_n": k["lift_force_needed_n"],
                     "margin": k["lift_margin"], "passes_check": k["status"] == "valid",
                     "check_reason": k["reason"], "failure_reason": r["failure_reason"], "held": r["held"],
                     "sim_grip_n": r["grip_force_n"], "message": r["message"]})
    wall = time.time() - t0
    Path(a.json).parent.mkdir(parents=True, exist_ok=True)
    json.dump(rows, open(a.json, "w"), indent=1)

    names = [o["name"] for o in plans]
    lines = ["# Every valid grasp in the simulator", "",
             "Generated by `scripts/sim_sweep.py`: the plans of `quadgrasp_plan --mass 0` (the defaults without "
             "the lift check), then one `quadgrasp_sim_trial --candidate ID --no-disturb` per valid candidate "
             "(approach, close to the planned 2 mm press under the gripper's 100 N force limit, lift 0.1 m, "
             "hold 1 s; the manifest's masses), and what the planner's lift check (docs/method.md section 7, "
             f"the same masses) says of each; {len(rows)} trials in {wall:.0f} s. docs/sim.md runs the best "
             "grasps with disturbances; this page asks whether every grasp the planner calls valid can be "
             "picked up at all.", "",
             "| object | mass | valid without the check | held | dropped while lifting | other failures | "
             "valid with the check | of those held |", "|---|---|---|---|---|---|---|---|"]

    def counts(mine):
        held = sum(r["held"] for r in mine)
        lift = sum(r["failure_reason"] == "dropped_lift" for r in mine)
        ok = [r for r in mine if r["passes_check"]]
        return [len(mine), held, lift, len(mine) - held - lift, len(ok), sum(r["held"] for r in ok)]
    for n in names:
        c = counts([r for r in rows if r["object"] == n])
        lines.append(f"| {n} | {manifest[n]['mass_kg'] * 1e3:.0f} g | " + " | ".join(map(str, c)) + " |")
    lines.append("| all | | " + " | ".join(map(str, counts(rows))) + " |")
    failed = [r for r in rows if not r["held"]]
    refused = [r for r in rows if not r["passes_check"]]
    refused_held = [r for r in refused if r["held"]]
    passed_failed = [r for r in rows if r["passes_check"] and not r["held"]]
    ok_margin = min((r["margin"] for r in rows if r["passes_check"]), default=float("nan"))
    lines += ["", "## The lift check against the simulator", "",
              "The planner's lift margin is min(pad forces at the planned press, gripper force) / F_need, "
              "F_need = sqrt((W_t / 2 mu)^2 + (T / mu (e_1 + e_2))^2) the pad force that carrying the weight "
              "needs with each pad's elliptic limit surface (5) (W_t: the weight across the grasp axis; T: its "
              "torque about the axis); below 1 the grasp is excluded.", "",
              f"- Not held by the simulator: {len(failed)} of {len(rows)}; the lift check excludes "
              f"{sum(not r['passes_check'] for r in failed)} of them.",
              f"- Passed by the check but not held: {len(passed_failed)}.",
              f"- Excluded by the check: {len(refused)}; the simulator held {len(refused_held)} of them anyway. "
              "Its pads close on the mesh, which there gives more force than the fitted surface: the plan counts "
              "only the target's bounded surface under a pad (a narrow band, e.g. a cap's edge, gives a fraction "
              "of a newton), the mesh around it carries the rest (sim grip below). The check is conservative.",
              f"- The smallest margin among the grasps that pass: {ok_margin:.2f}.",
              "", "Every grasp not held, and every one the check excludes:", "",
              "| object | candidate | rank without the check | surface | approach | F (plan) | F_need | margin | "
              "simulator | sim grip |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: r["margin"]):
        if r["passes_check"] and r["held"]:
            continue
        sim = "held" if r["held"] else r["failure_reason"].replace("_", " ")
        lines.append(f"| {r['object']} | #{r['id']} | {r['rank']} | {r['surface']} | {r['approach']} | "
                     f"{r['planned_pad_force_n']:.2f} N | {r['needed_pad_force_n']:.2f} N | {r['margin']:.2f} | "
                     f"{sim} | {r['sim_grip_n']:.2f} N |")
    lines += ["", "(sim grip: the fingers' force at the end of the trial, 0 when the object was dropped.)", ""]
    picture = Path(a.out).parent / "images" / "sim_sweep_margin.png"
    plot(rows, names, picture)
    lines[2:2] = [f"![lift margin against the simulator's outcome](images/{picture.name})", ""]
    Path(a.out).write_text("\n".join(lines))
    print(f"sim_sweep: {len(rows)} trials, {sum(r['held'] for r in rows)} held; wrote {a.out} and {a.json} ({wall:.0f} s)")


if __name__ == "__main__":
    main()
