#!/usr/bin/env python3
"""Run the simulated pick trial (quadgrasp_sim_trial) on every bundled object with a constriction
and write docs/sim.md: the best executable constriction grasp against the best executable convex
grasp, pads pressed to the planned 2 mm depth and at a 10 N force limit, with a torque ramp about
the grasp axis and (at 10 N) a wrist tilt about the grasp axis, where gravity twists the grasp
against its torsional friction; then the paper's section VI-B pair, the tokkuri at its neck
against the PET bottle at its cap. A docs generator, not a test: about 1-2 minutes.

usage: scripts/sim_table.py [--trial PATH-TO-quadgrasp_sim_trial] [--out docs/sim.md]
                           [--objects NAME,...]  (a subset, to try the script; must include tokkuri)"""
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


G_M_S2 = 9.81  # sim/config/physics.json's gravity


def tilt_state(r):
    """How the tilt ended: slipped, dropped, held (to the end angle), stopped (a contact of the
    arm ended it), or onset only (moved 1 mm / 1 deg relative to G, then held)."""
    if r["slipped"]:
        return "slipped"
    if r["dropped"]:
        return "dropped"
    if "tilt stopped" in r["disturbance_note"]:
        return "stopped by a contact"
    if r["max_disturbance_sustained"] >= r["disturbance_limit"] - 1e-9:
        return "held"
    return "onset only"


def tilt(r):
    if r is None or r["failure_reason"] != "none":
        return "-"
    s = f"{math.degrees(r['max_disturbance_sustained']):.0f} ({tilt_state(r)})"
    if "by the arm" in r["disturbance_note"]:
        s += f", arm stops at {math.degrees(r['disturbance_limit']):.0f}"
    return s


def tilt_torque(r):
    """The weight's torque about the grasp axis at the tilt's onset of slip, m g d sin(onset), N*m
    (d: the centre of mass's distance from the grasp axis); None when the tilt did not run."""
    if r is None or r["failure_reason"] != "none":
        return None
    return r["object_mass_kg"] * G_M_S2 * r["com_from_grasp_axis_m"] * math.sin(r["max_disturbance_sustained"])


def tilt_torque_cell(r):
    t = tilt_torque(r)
    if t is None:
        return "-"
    if tilt_state(r) in ("held", "stopped by a contact"):  # never slipped: a lower bound
        return f">= {t:.3f}"
    return f"{t:.3f}"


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
    ap.add_argument("--objects", default="", help="comma-separated subset of the bundled objects (default: all "
                    "with a constriction); the paper's pair needs tokkuri")
    a = ap.parse_args()
    t0 = time.time()
    manifest = json.loads((ROOT / "models/objects/manifest.json").read_text())
    objects = [o for o in manifest if o.get("constrictions")]
    if a.objects:
        want = a.objects.split(",")
        objects = [o for o in objects if o["name"] in want]
        if "tokkuri" not in want or len(objects) != len(want):
            sys.exit(f"sim_table: --objects {a.objects}: each must be a bundled object with a constriction, "
                     "and tokkuri among them")
    rows, pairs = [], []
    for o in objects:
        name = o["name"]
        per = {}
        for kind in ("constriction", "convex"):
            c = ["--candidate", f"best-{kind}", "--executable"]
            per[kind] = {
                "press": trial(a.trial, name, *c),
                "10n": trial(a.trial, name, *c, "--grip", "10"),
                "tilt": trial(a.trial, name, *c, "--grip", "10", "--disturb", "tilt"),
            }
            print(f"sim_table: {name} {kind}: {outcome(per[kind]['press'])} ({time.time() - t0:.0f} s)",
                  file=sys.stderr)
        pairs.append((o, per))
        for kind in ("constriction", "convex"):
            p = per[kind]["press"]
            if p is None:
                rows.append([name, f"{o['mass_kg'] * 1e3:.0f} g", kind, "no valid candidate"] + [""] * 10)
                continue
            ten, ti = per[kind]["10n"], per[kind]["tilt"]
            planned = f"{ten['mu_sum_e_n_m'] * ten['grip_force_n']:.3f}" if ran(ten) else "-"
            surface = {"constriction": "two-surface"}.get(p["surface"], p["surface"])
            rows.append([name, f"{p['object_mass_kg'] * 1e3:.0f} g", f"{kind}: {surface}, {approach(p)}",
                         f"#{p['candidate_id']} (rank {p['candidate_rank']})",
                         f"{p['stability_index_m'] * 1e3:.2f}",
                         grip(p), torque(p), outcome(p), grip(ten), torque(ten), planned, outcome(ten),
                         tilt(ti), f"{ti['com_from_grasp_axis_m'] * 1e3:.0f}" if ran(ti) else "-",
                         tilt_torque_cell(ti)])

    # The paper's pair: tokkuri neck (best constriction) against the PET bottle's cap.
    neck = next(per["constriction"] for o, per in pairs if o["name"] == "tokkuri")
    cap = {
        "press": trial(a.trial, "pet_bottle_1", "--side-grasp", CAP),
        "10n": trial(a.trial, "pet_bottle_1", "--side-grasp", CAP, "--grip", "10"),
        "tilt": trial(a.trial, "pet_bottle_1", "--side-grasp", CAP, "--grip", "10", "--disturb", "tilt"),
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
    # Tilt at 10 N: the weight's torque at the onset of slip against the torque ramp at 10 N.
    tilt_agree, tilt_off, tilt_held, tilt_other = [], [], [], []
    for o, per in pairs:
        for kind in ("constriction", "convex"):
            r, ten = per[kind]["tilt"], per[kind]["10n"]
            if not ran(r):
                continue
            label = f"{o['name']} {kind}"
            t, state = tilt_torque(r), tilt_state(r)
            if state == "held":
                mgd = r["object_mass_kg"] * G_M_S2 * r["com_from_grasp_axis_m"]
                tilt_held.append(f"{label} (m g d {mgd:.3f} N*m" +
                                 (f", torque ramp {ten['max_torque_sustained_nm']:.3f})" if ran(ten) else ")"))
            elif state in ("slipped", "onset only") and ran(ten) and ten["max_torque_sustained_nm"] > 0:
                q = t / ten["max_torque_sustained_nm"]
                (tilt_agree if abs(q - 1) <= 0.3 else tilt_off).append(
                    f"{label} ({t:.3f} against {ten['max_torque_sustained_nm']:.3f} N*m)")
            else:
                tilt_other.append(f"{label} ({state})")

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
             "before slip (torque ramp 0.2 N*m/s) and the outcome; then the same torque trial with the "
             "finger force limited to 10 N, and the planner's torsion capacity mu sum(e_n) times that "
             "measured grip force (what the plan predicts for the same squeeze); then, also at 10 N, the "
             "wrist tilt sustained before the onset of slip (deg; the gripper turned about the grasp axis "
             "at 0.5 rad/s up to 90 deg, explained below), the centre of mass's distance d from the grasp "
             "axis, and the weight's torque about the axis at that tilt, m g d sin(tilt) (\">=\" where the "
             "grasp held to 90 deg).\n")
    L.append("| object | mass | grasp | candidate | Q (mm) | grip, 2 mm (N) | torque, 2 mm (N*m) | outcome, 2 mm "
             "| grip, <= 10 N (N) | torque, <= 10 N (N*m) | planned mu sum(e_n) x grip (N*m) | outcome, <= 10 N "
             "| tilt, <= 10 N (deg) | d (mm) | m g d sin(tilt), <= 10 N (N*m) |")
    L.append("|" + "---|" * 15)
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
    L.append("- The wrist tilt turns the gripper about the grasp axis (G's closing axis y, through the point "
             "between the pads). An object whose centre of mass is a distance d off that axis swings up "
             "with the gripper like a pendulum, and its weight twists the grasp about the axis with "
             "m g d sin(tilt): the torsional load of the stability index, applied by gravity against the "
             "pads' friction. The weight's torque at the onset of slip agrees with the torque ramp at the "
             f"same 10 N within 30 % on {names(tilt_agree)}; not within 30 % on {names(tilt_off)}. Held "
             f"through 90 deg (the weight's largest torque m g d below what the grasp resists): "
             f"{names(tilt_held)}. Other: {names(tilt_other)}. \"Onset only\" means the object moved 1 mm "
             "or 1 deg relative to G (the onset rule) and then held to the end (sim/README.md, the wrist "
             "tilt; sim/test/tilt_test.cpp, OnsetTorqueAgreesWithTheTorqueRamp).")
    L.append("")
    L.append("## The paper's experiment: tokkuri neck against PET bottle cap\n")
    L.append("Tsuji et al. (IROS 2014) section VI-B grasp a tokkuri at its neck (a constriction) and a PET "
             "bottle at its cap (a convex cylinder). Here: the tokkuri (268 g) with the planner's best "
             "executable constriction candidate, the PET bottle 1 (350 g) with a side grasp at the middle of "
             f"its cap (`--side-grasp {CAP}`: z = 0.197 m, radius 15.2 mm, approached horizontally, as "
             "sim/test/paper_test.cpp; the planner's own constriction candidate of that bottle is a "
             "hyperboloid at the tamper band, which drops the bottle while lifting).\n")
    L.append("| grasp | grip, 2 mm (N) | torque, 2 mm (N*m) | torsion capacity, 2 mm (N*m) | outcome, 2 mm "
             "| grip, <= 10 N (N) | torque, <= 10 N (N*m) | outcome, <= 10 N | tilt, <= 10 N (deg) | d (mm) "
             "| m g d sin(tilt), <= 10 N (N*m) |")
    L.append("|" + "---|" * 11)
    for label, g in ((f"tokkuri neck #{neck['press']['candidate_id']} ({neck['press']['surface']})", neck),
                     ("PET bottle 1 cap (side grasp)", cap)):
        p = g["press"]
        ti = g["tilt"]
        L.append(f"| {label} | {grip(p)} | {torque(p)} | "
                 f"{p['torsion_capacity_nm']:.3f} | {outcome(p)} | "
                 f"{grip(g['10n'])} | {torque(g['10n'])} | {outcome(g['10n'])} | {tilt(ti)} | "
                 f"{ti['com_from_grasp_axis_m'] * 1e3:.0f} | {tilt_torque_cell(ti)} |" if ran(ti) else
                 f"| {label} | {grip(p)} | {torque(p)} | "
                 f"{p['torsion_capacity_nm']:.3f} | {outcome(p)} | "
                 f"{grip(g['10n'])} | {torque(g['10n'])} | {outcome(g['10n'])} | {tilt(ti)} | - | - |")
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
        if ran(neck["tilt"]) and ran(cap["tilt"]):
            tn, tc = neck["tilt"], cap["tilt"]
            s += (f" Tilted at 10 N, the neck starts to turn at {math.degrees(tn['max_disturbance_sustained']):.0f} "
                  f"deg ({tilt_state(tn)}), the cap at {math.degrees(tc['max_disturbance_sustained']):.0f} deg "
                  f"({tilt_state(tc)}); the tilt also depends on the weight's lever (d "
                  f"{tn['com_from_grasp_axis_m'] * 1e3:.0f} mm at "
                  f"{tn['object_mass_kg'] * 1e3:.0f} g against {tc['com_from_grasp_axis_m'] * 1e3:.0f} mm at "
                  f"{tc['object_mass_kg'] * 1e3:.0f} g), so compare the weight's torque at those tilts: "
                  f"{tilt_torque_cell(tn)} against {tilt_torque_cell(tc)} N*m (that torque grows at about "
                  f"{0.5 * tn['object_mass_kg'] * G_M_S2 * tn['com_from_grasp_axis_m']:.2f} and "
                  f"{0.5 * tc['object_mass_kg'] * G_M_S2 * tc['com_from_grasp_axis_m']:.2f} N*m/s, m g d x 0.5 rad/s; "
                  "a load that grows faster overshoots the friction limit further before the 1 deg onset, "
                  "sim/README.md).")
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
