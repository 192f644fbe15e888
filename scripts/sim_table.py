#!/usr/bin/env python3
"""Run the simulated pick trial (quadgrasp_sim_trial) on every bundled object with a constriction
and write docs/sim.md: the best executable constriction grasp against the best executable convex
grasp, pads pressed to the planned 2 mm depth and at a 10 N force limit, with a torque ramp about
the grasp axis and (at 2 mm) a wrist tilt; then the paper's section VI-B pair, the tokkuri at its
neck against the PET bottle at its cap. A docs generator, not a test: about 1-2 minutes.

usage: scripts/sim_table.py [--trial PATH-TO-quadgrasp_sim_trial] [--out docs/sim.md]"""
import argparse
import json
import math
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONSTRICTION = ("hyperboloid", "constriction")
# The PET bottle's cap (pet_bottle_1: radius 15.2 mm, z 0.188-0.206 m), grasped at its middle from
# the side like the paper's experiment; as in sim/test/paper_test.cpp.
CAP = "0.197,0.0152"


def trial(exe, name, *args):
    """One quadgrasp_sim_trial run; its JSON, or None when there is no such candidate (exit 1)."""
    cmd = [exe, name, *args, "--json", "-"]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode == 1:
        return None
    if p.returncode != 0:
        sys.exit(f"sim_table: {' '.join(cmd)} failed (exit {p.returncode}): {p.stderr.strip()}")
    out = p.stdout
    return json.loads(out[out.index("\n{") + 1:])


def outcome(r):
    if r is None:
        return "-"
    if r["failure_reason"] != "none":
        return {"dropped_lift": "dropped while lifting", "dropped_hold": "dropped while holding",
                "collision": "collision", "unreachable": "unreachable"}.get(r["failure_reason"], r["failure_reason"])
    if r["slipped"]:
        return "held, slipped"
    if r["dropped"]:
        return "held, dropped in the ramp"
    return "held through the ramp"


def torque(r):
    if r is None or r["failure_reason"] != "none":
        return "-"
    return f"{r['max_torque_sustained_nm']:.3f}"


def grip(r):
    if r is None or r["failure_reason"] != "none":
        return "-"
    return f"{r['grip_force_n']:.1f}"


def tilt(r):
    if r is None or r["failure_reason"] != "none":
        return "-"
    s = f"{math.degrees(r['max_disturbance_sustained']):.0f}"
    if r["slipped"]:
        s += " (slipped)"
    elif r["dropped"]:
        s += " (dropped)"
    elif r["max_disturbance_sustained"] >= r["disturbance_limit"] - 1e-9:
        s += " (held)"
    else:
        s += " (onset only)"
    if r["disturbance_note"]:
        s += f", arm stops at {math.degrees(r['disturbance_limit']):.0f}"
    return s


def ratio(x, y):
    return x["max_torque_sustained_nm"] / y["max_torque_sustained_nm"] - 1


def ran(r):
    return r is not None and r["failure_reason"] == "none"


def approach(r):
    if r is None:
        return ""
    z = r["approach_W"][2]
    return "from above" if z < -0.9 else "from below" if z > 0.9 else "horizontal" if abs(z) < 0.1 else "oblique"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--trial", default=str(ROOT / "build/sim/quadgrasp_sim_trial"))
    ap.add_argument("--out", default=str(ROOT / "docs/sim.md"))
    a = ap.parse_args()
    t0 = time.time()
    manifest = json.loads((ROOT / "models/objects/manifest.json").read_text())
    objects = [o for o in manifest if o.get("constrictions")]
    rows, pairs = [], []
    for o in objects:
        name = o["name"]
        per = {}
        for kind in ("constriction", "convex"):
            c = ["--candidate", f"best-{kind}", "--executable"]
            per[kind] = {
                "press": trial(a.trial, name, *c),
                "10n": trial(a.trial, name, *c, "--grip", "10"),
                "tilt": trial(a.trial, name, *c, "--disturb", "tilt"),
            }
            print(f"sim_table: {name} {kind}: {outcome(per[kind]['press'])} ({time.time() - t0:.0f} s)",
                  file=sys.stderr)
        pairs.append((o, per))
        for kind in ("constriction", "convex"):
            p = per[kind]["press"]
            if p is None:
                rows.append([name, f"{o['mass_kg'] * 1e3:.0f} g", kind, "no valid candidate"] + [""] * 9)
                continue
            ten, ti = per[kind]["10n"], per[kind]["tilt"]
            planned = f"{ten['mu_sum_e_n_m'] * ten['grip_force_n']:.3f}" if ran(ten) else "-"
            surface = {"constriction": "two-surface"}.get(p["surface"], p["surface"])
            rows.append([name, f"{p['object_mass_kg'] * 1e3:.0f} g", f"{kind}: {surface}, {approach(p)}",
                         f"#{p['candidate_id']} (rank {p['candidate_rank']})",
                         f"{p['stability_index_m'] * 1e3:.2f}",
                         grip(p), torque(p), outcome(p), tilt(ti), grip(ten), torque(ten), planned, outcome(ten)])

    # The paper's pair: tokkuri neck (best constriction) against the PET bottle's cap.
    neck = next(per["constriction"] for o, per in pairs if o["name"] == "tokkuri")
    cap = {
        "press": trial(a.trial, "pet_bottle_1", "--side-grasp", CAP),
        "10n": trial(a.trial, "pet_bottle_1", "--side-grasp", CAP, "--grip", "10"),
        "tilt": trial(a.trial, "pet_bottle_1", "--side-grasp", CAP, "--disturb", "tilt"),
    }
    elapsed = time.time() - t0

    # Verdicts from the numbers.
    press_conv, press_cons, ten_cons, ten_conv, ten_none = [], [], [], [], []
    agree_press, agree_ten, both = [], [], []
    for o, per in pairs:
        name = o["name"]
        cs, cv = per["constriction"], per["convex"]
        planner_cons = cs["press"] is not None and cv["press"] is not None and \
            cs["press"]["candidate_rank"] < cv["press"]["candidate_rank"]
        if ran(cs["press"]) and ran(cv["press"]):
            sim_cons = cs["press"]["max_torque_sustained_nm"] > cv["press"]["max_torque_sustained_nm"]
            (press_cons if sim_cons else press_conv).append(name)
            both.append(name)
            if sim_cons == planner_cons:
                agree_press.append(name)
        if ran(cs["10n"]) and ran(cv["10n"]):
            d = ratio(cs["10n"], cv["10n"])
            (ten_cons if d > 0 else ten_conv).append(
                f"{name} ({d * 100:+.0f} %, {cs['10n']['grip_force_n']:.1f} N against {cv['10n']['grip_force_n']:.1f} N)")
            if (d > 0) == planner_cons:
                agree_ten.append(name)
        else:
            why = []
            for k, r in (("constriction", cs["10n"]), ("convex", cv["10n"])):
                if r is None:
                    why.append(f"no valid {k} candidate")
                elif not ran(r):
                    why.append(f"{k} {outcome(r)}")
            ten_none.append(f"{name} ({', '.join(why)})")
    # Tilt: which grasps it loads at all, and which pressed at the force limit (stalled fingers).
    tilt_horizontal, tilt_loaded, stalled = [], [], []
    for o, per in pairs:
        for kind in ("constriction", "convex"):
            r, p = per[kind]["tilt"], per[kind]["press"]
            if not ran(r):
                continue
            label = f"{o['name']} {kind}"
            deg = f"{math.degrees(r['max_disturbance_sustained']):.0f} deg"
            if approach(r) == "horizontal":
                tilt_horizontal.append((label, r["max_disturbance_sustained"] >= r["disturbance_limit"] - 1e-9))
            else:
                tilt_loaded.append(f"{label} ({approach(r)}: {deg}, {tilt(r).split(' (')[1].split(')')[0]})")
            if ran(p) and p["grip_force_n"] >= 0.99 * p["grip_force_limit_n"]:
                stalled.append(f"{label} ({p['grip_force_n']:.0f} N, tilt onset at {deg})")

    def names(v):
        return ", ".join(v) if v else "none"

    L = []
    L.append("# The simulated pick trial: constriction against convex grasps\n")
    L.append("Generated by `scripts/sim_table.py` (do not edit by hand; re-run it). Every number below is one "
             "run of `quadgrasp_sim_trial` (sim/README.md) on this machine's build: the planner's candidates "
             "for the object at the PA10's default placement, the ODE trial with the default physics config "
             "(sim/config/physics.json), mu 0.5, the bundled manifest's mass. \"Executable\" walks down the "
             "planner's ranking past candidates the arm cannot reach on a straight line or that collide on "
             "the way in (`--executable`). The trials are deterministic: a re-run on the same build gives "
             "the same numbers.\n")
    L.append("Columns: the grasp (surface kind and approach direction in W), the candidate (planner id, rank "
             "among the valid candidates), the planner's stability index Q (mm: wrench per newton of grip, "
             "docs/method.md); then for the pads pressed to the planned 2 mm depth past first touch (force "
             "limit 100 N): the measured finger force, the largest torque about the grasp axis sustained "
             "before slip (torque ramp 0.2 N*m/s), the outcome, and the wrist tilt sustained (deg; tilt about "
             "G's x axis at 0.5 rad/s up to 90 deg, explained below); then the same torque trial with the "
             "finger force limited to 10 N, and the planner's torsion capacity mu sum(e_n) times that "
             "measured grip force (what the plan predicts for the same squeeze).\n")
    L.append("| object | mass | grasp | candidate | Q (mm) | grip, 2 mm (N) | torque, 2 mm (N*m) | outcome, 2 mm "
             "| tilt, 2 mm (deg) | grip, <= 10 N (N) | torque, <= 10 N (N*m) | planned mu sum(e_n) x grip (N*m) "
             "| outcome, <= 10 N |")
    L.append("|" + "---|" * 13)
    for r in rows:
        L.append("| " + " | ".join(r) + " |")
    L.append("")
    L.append("What the numbers say (generated from the table):\n")
    L.append(f"- Pressed to the same 2 mm depth, the convex grasp sustains more torque on {names(press_conv)}; "
             f"the constriction grasp on {names(press_cons)}. At the same depth the convex grasps press larger "
             "contact patches and so squeeze harder (the grip column), and the torque friction can resist "
             "grows with the normal force.")
    L.append(f"- At the same 10 N force limit, the comparison the paper's stability index makes (it is per "
             f"newton of grip), the constriction grasp sustains more on {names(ten_cons)}, and less on "
             f"{names(ten_conv)}. Not compared: {names(ten_none)}. A constriction grasp that reaches its "
             "2 mm depth below 10 N presses with less than its convex rival even here (the grip column).")
    L.append(f"- The planner's ranking (the better rank of the two) picks the grasp that sustains more torque "
             f"on {len(agree_ten)} of {len(both)} objects where both ran at 10 N ({names(agree_ten)}), and on "
             f"{len(agree_press)} of {len(both)} at the 2 mm press ({names(agree_press)}).")
    held_h = [l for l, h in tilt_horizontal if h]
    L.append("- The wrist tilt turns the gripper about G's x axis (the pad-width direction, perpendicular to "
             "the closing and the approach axis) through the grasp point. For a horizontal approach that axis "
             "is vertical: the tilt turns the object about the vertical, the weight's direction in G does not "
             "change, and nothing loads the grasp more as the angle grows. "
             f"{len(held_h)} of the {len(tilt_horizontal)} horizontal grasps held through the whole tilt. "
             "The tilt loads a grasp only when the approach is not horizontal: then the object swings out "
             "like a pendulum, its weight pulls along the closing axis and twists the grasp about G's x. "
             f"Those here: {names(tilt_loaded)}. \"Onset only\" means the object moved 1 mm or 1 deg relative "
             "to G (the onset rule) and then held to the end.")
    L.append(f"- Pressed at the force limit (fingers stalled before their 2 mm target): {names(stalled)}. With "
             "both fingers stalled, nothing holds the finger pair's common position (the two sliders are "
             "independent, each pressing with the force limit), so the first sideways push moves object and "
             "fingers together along the closing axis by 1-1.5 mm, which the onset rule counts although "
             "nothing slides on the pads (sim/test/tilt_test.cpp, "
             "StalledFingersLetTheObjectShiftAlongTheClosingAxis). For the same reason tilts at a 10 N force "
             "limit are not listed.")
    L.append("")
    L.append("## The paper's experiment: tokkuri neck against PET bottle cap\n")
    L.append("Tsuji et al. (IROS 2014) section VI-B grasp a tokkuri at its neck (a constriction) and a PET "
             "bottle at its cap (a convex cylinder). Here: the tokkuri (268 g) with the planner's best "
             "executable constriction candidate, the PET bottle 1 (350 g) with a side grasp at the middle of "
             f"its cap (`--side-grasp {CAP}`: z = 0.197 m, radius 15.2 mm, approached horizontally, as "
             "sim/test/paper_test.cpp; the planner's own constriction candidate of that bottle is a "
             "hyperboloid at the tamper band, which drops the bottle while lifting).\n")
    L.append("| grasp | grip, 2 mm (N) | torque, 2 mm (N*m) | torsion capacity, 2 mm (N*m) | outcome, 2 mm "
             "| tilt, 2 mm (deg) | grip, <= 10 N (N) | torque, <= 10 N (N*m) | outcome, <= 10 N |")
    L.append("|" + "---|" * 9)
    for label, g in ((f"tokkuri neck #{neck['press']['candidate_id']} ({neck['press']['surface']})", neck),
                     ("PET bottle 1 cap (side grasp)", cap)):
        p = g["press"]
        L.append(f"| {label} | {grip(p)} | {torque(p)} | "
                 f"{p['torsion_capacity_nm']:.3f} | {outcome(p)} | {tilt(g['tilt'])} | "
                 f"{grip(g['10n'])} | {torque(g['10n'])} | {outcome(g['10n'])} |")
    L.append("")
    L.append("(Torsion capacity: the pad contacts' sum of mu f_i r_i at the end of the hold, computed from the "
             "pads' penetration; what friction could resist about the grasp axis with no other load.)\n")
    if ran(neck["press"]) and ran(cap["press"]):
        d2 = ratio(neck["press"], cap["press"])
        s = (f"At the 2 mm press the neck sustains {neck['press']['max_torque_sustained_nm']:.3f} N*m and the cap "
             f"{cap['press']['max_torque_sustained_nm']:.3f} N*m ({d2 * 100:+.0f} % for the neck); the neck "
             f"squeezes with {neck['press']['grip_force_n']:.0f} N, the cap with "
             f"{cap['press']['grip_force_n']:.0f} N at the same depth.")
        d10 = None
        if ran(neck["10n"]) and ran(cap["10n"]):
            d10 = ratio(neck["10n"], cap["10n"])
            s += (f" At a 10 N force limit the neck sustains {neck['10n']['max_torque_sustained_nm']:.3f} N*m "
                  f"against the cap's {cap['10n']['max_torque_sustained_nm']:.3f} N*m ({d10 * 100:+.0f} %): per "
                  "newton of grip the neck's contacts resist " + ("more" if d10 > 0 else "less") + " twist.")
        held = [lbl for lbl, g in (("neck", neck), ("cap", cap)) if ran(g["press"]) and g["press"]["held"]]
        slipped = [lbl for lbl, g in (("neck", neck), ("cap", cap)) if ran(g["press"]) and g["press"]["slipped"]]
        s += f" Held through lift and hold: {names(held)}; slipped under the torque ramp: {names(slipped)}."
        flat = [lbl for lbl, g in (("neck", neck), ("cap", cap)) if ran(g["tilt"]) and approach(g["tilt"]) == "horizontal"]
        if flat:
            s += f" The tilt does not load {' or '.join(flat)} (horizontal approach, see above)."
        if d2 > 0 and (d10 is None or d10 > 0):
            s += (" So the paper's finding, the neck grasp resists a twist better than the cap grasp, holds here "
                  "for the torque to slip about the grasp axis, at equal depth and at equal force.")
        else:
            s += (" So the paper's finding, the neck grasp resists a twist better than the cap grasp, does NOT "
                  "hold here in every comparison (see the signs above).")
        s += (" What the simulator leaves out: the liquid in the paper's bottle, the pad's hysteresis and "
              "creep, the real tokkuri's glaze friction (mu is 0.5 everywhere).")
        L.append(s)
    L.append("")
    L.append(f"Generated in {elapsed:.0f} s.")
    Path(a.out).write_text("\n".join(L) + "\n")
    print(f"sim_table: wrote {a.out} ({elapsed:.0f} s)", file=sys.stderr)


if __name__ == "__main__":
    main()
