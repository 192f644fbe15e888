"""The planner on the nine bundled objects (quadgrasp_plan, path in QG_PLAN), at the PA10's
default placement with the bundled gripper:

- every object gets at least one valid grasp (the gripper's defaults grasp everything somewhere);
- PET bottle 2 and the squeeze bottle get hyperboloid candidates, PET bottle 1 cylinder ones, the
  duck and the tokkuri two-surface constriction candidates; valid hyperboloid grasps sit at the
  manifest's waists, and the tokkuri's valid two-surface grasps at its neck;
- every candidate is accounted for (valid + excluded by reason == generated), excluded ones say
  why, valid ones carry their contact numbers;
- the result is deterministic (two runs, identical JSON), and the same serial (--threads 1) as
  on the default threads.

Whether the best constriction grasp outranks the best convex one is a measured outcome, written
to docs/planning.md by scripts/plan_table.py, not asserted here object by object."""
import json
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(os.environ.get("QG_SOURCE_DIR", Path(__file__).resolve().parents[2]))
MODELS = ROOT / "models" / "objects"


def run_plan(*args):
    exe = os.environ.get("QG_PLAN")
    assert exe and Path(exe).exists(), "set QG_PLAN to the quadgrasp_plan binary (CTest does)"
    return subprocess.run([exe, *args], capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def plans():
    manifest = json.loads((MODELS / "manifest.json").read_text())
    out = run_plan("--json", "-", "-q")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    by = {o["name"]: o for o in doc}
    assert set(by) == {m["name"] for m in manifest}
    return {m["name"]: m for m in manifest}, by, out.stdout


def valid(o, surface=None):
    return [c for c in o["candidates"] if c["status"] == "valid" and (surface is None or c["surface"] == surface)]


def test_every_object_has_a_valid_grasp(plans):
    _, by, _ = plans
    for name, o in by.items():
        assert "error" not in o, (name, o.get("error"))
        assert valid(o), f"{name}: {o['message']}"


def test_expected_candidate_types(plans):
    _, by, _ = plans
    assert by["pet_bottle_2"]["generated"]["hyperboloid"] > 0
    assert by["squeeze_bottle"]["generated"]["hyperboloid"] > 0
    assert valid(by["pet_bottle_2"], "hyperboloid") and valid(by["squeeze_bottle"], "hyperboloid")
    assert by["pet_bottle_1"]["generated"]["cylinder"] > 0 and valid(by["pet_bottle_1"], "cylinder")
    assert by["duck"]["generated"]["constriction"] > 0
    # The tokkuri's creased neck lies between two convex surfaces (the paper's "Ellipsoids").
    assert by["tokkuri"]["generated"]["constriction"] > 0 and valid(by["tokkuri"], "constriction")


def test_waist_grasps_sit_at_the_manifest_constrictions(plans):
    manifest, by, _ = plans
    for name, surface in (("pet_bottle_2", "hyperboloid"), ("squeeze_bottle", "hyperboloid"),
                          ("tokkuri", "constriction")):
        heights = [c["z_m"] for c in manifest[name]["constrictions"]]
        hyp = valid(by[name], surface)
        assert hyp, name
        best = hyp[0]  # sorted by rank
        z = best["position_m"][2]
        assert min(abs(z - h) for h in heights) < 0.012, (name, z, heights)
    # The salt shaker's waist is 51 mm above the table: the paper's hyperboloid patterns
    # (pattern < 8, approach horizontal) are excluded as unreachable, because with a horizontal
    # approach the PA10's wrist (link 6, 55 mm radius) would be in the table or the pose is out of
    # reach (docs/method.md 9). The search's approaches about the closing axis find the waist from
    # above: every valid hyperboloid grasp is a search pattern approaching downwards.
    waist = manifest["salt_shaker"]["constrictions"][0]["z_m"]
    hyp = [c for c in by["salt_shaker"]["candidates"] if c["surface"] == "hyperboloid"]
    assert hyp and all(abs(c["position_m"][2] - waist) < 0.012 for c in hyp)
    paper = [c for c in hyp if c["pattern"] < 8]
    assert len(paper) == 8 and all(c["status"] == "unreachable" for c in paper)
    assert any("arm link 6 would be" in c["reason"] and "into the table" in c["reason"] for c in paper)
    found = [c for c in hyp if c["status"] == "valid"]
    assert found and all(c["pattern"] >= 8 and c["approach"][2] < -0.9 for c in found)

def test_every_candidate_accounted_for(plans):
    _, by, _ = plans
    for name, o in by.items():
        gen = sum(o["generated"].values())
        assert len(o["candidates"]) == gen, name
        assert sum(o["valid"].values()) + sum(o["excluded"].values()) == gen, name
        ranks = [c["rank"] for c in o["candidates"] if c["status"] == "valid"]
        assert ranks == list(range(1, len(ranks) + 1)), name
        for c in o["candidates"]:
            if c["status"] == "valid":
                assert c["reason"] == ""
                assert c["stability_index_m"] > 0 and c["handfit_converged"] and c["reachable"]
                # The arm's solution at the grasp and pre-grasp poses, clear of the table.
                assert len(c["ik_joints_rad"]) == 7 and len(c["pregrasp_joints_rad"]) == 7
                assert c["ik_joints_rad"] != c["pregrasp_joints_rad"]
                assert c["arm_clearance_m"] >= 0 and 1 <= c["arm_clearance_link"] <= 7
                assert c["ik_limit_margin_rad"] >= 0
            elif c["status"] == "unreachable" and "into the table" in c["reason"]:
                assert c["arm_clearance_m"] < 0 and c["ik_joints_rad"] is None, (name, c["reason"])
                for p in c["pads"]:
                    assert p["area_m2"] > 0 and p["e_n_m"] > 0 and p["force_n"] > 0
                assert c["mu_sum_e_n_m"] == pytest.approx(0.5 * sum(p["e_n_m"] for p in c["pads"]), rel=1e-8)
            else:
                assert c["reason"], (name, c["surface"], c["status"])
        scores = [c["stability_index_m"] for c in o["candidates"] if c["status"] == "valid"]
        # By index; ties within 1e-9 m are broken by clearance, then reach margin.
        assert all(b <= a + 1e-9 for a, b in zip(scores, scores[1:])), name


def test_deterministic(plans):
    _, _, first = plans
    # The first run on the default threads (one per core), this one serial.
    again = run_plan("--json", "-", "-q", "--threads", "1", str(MODELS / "tokkuri.ply"), str(MODELS / "duck.ply"))
    assert again.returncode == 0
    a = {o["name"]: o for o in json.loads(first)}
    b = {o["name"]: o for o in json.loads(again.stdout)}
    for name in b:
        ka = [{k: v for k, v in c.items()} for c in a[name]["candidates"]]
        kb = [{k: v for k, v in c.items()} for c in b[name]["candidates"]]
        assert ka == kb, name


def test_the_lift_check_uses_the_manifest_masses(plans):
    """Each bundled object is planned with its manifest mass: every valid grasp carries the
    weight at the planned press (lift margin >= 1), every one excluded for it says so with a
    margin below 1; --mass 0 turns the check off, and those grasps are valid again."""
    manifest, by, _ = plans
    excluded = 0
    for name, o in by.items():
        assert o["object_mass_kg"] == manifest[name]["mass_kg"], name
        for c in o["candidates"]:
            if c["status"] == "valid":
                assert c["lift_margin"] >= 1 and c["lift_force_needed_n"] > 0, (name, c["id"])
            elif "cannot carry its weight" in c["reason"]:
                excluded += 1
                assert c["status"] == "unstable" and c["lift_margin"] < 1, (name, c["id"], c["reason"])
    assert excluded > 0, "no grasp of the nine objects fails the lift check: the test shows nothing"
    out = run_plan(str(MODELS / "pet_bottle_1.ply"), "--mass", "0", "--json", "-", "-q")
    assert out.returncode == 0, out.stderr
    (free,) = json.loads(out.stdout)
    assert free["object_mass_kg"] == 0
    status = {c["id"]: c["status"] for c in free["candidates"]}
    lost = [c["id"] for c in by["pet_bottle_1"]["candidates"] if "cannot carry its weight" in c["reason"]]
    assert lost and all(status[i] == "valid" for i in lost), lost
    assert all(c["lift_margin"] == 0 for c in free["candidates"])


def test_bad_command_lines():
    r = run_plan("--mu", "-1")
    assert r.returncode == 2 and "friction_mu must be in [0, 5], got -1" in r.stderr
    r = run_plan("--method", "magic")
    assert r.returncode == 2 and "--method must be auto, closed, quadric or mesh" in r.stderr
    r = run_plan("--gripper", "/nonexistent/gripper.json")
    assert r.returncode == 2 and "/nonexistent/gripper.json" in r.stderr
    for bad in ("-1", "65", "two", "1.5", ""):
        r = run_plan("--threads", bad)
        assert r.returncode == 2 and f"--threads wants a whole number of threads in 0..64 (0 = one per core), got '{bad}'" in r.stderr
    r = run_plan("/nonexistent/mesh.ply")
    assert r.returncode == 1 and "/nonexistent/mesh.ply" in r.stderr
    r = run_plan("--mass", "-0.1")
    assert r.returncode == 2 and "--mass must be >= 0 kg (0 = no lift check)" in r.stderr
    r = run_plan("--mass", "heavy")
    assert r.returncode == 2 and "--mass wants a number, got 'heavy'" in r.stderr


def test_real_meshes_in_centimetres_y_up():
    """The third-party meshes (models/real: cm, Y-up, open, multi-shell) stood on the table."""
    # The six files in centimetres (the others' units are arbitrary: models/real/manifest.json).
    real = [ROOT / "models" / "real" / f"{n}.obj" for n in
            ("candle", "cocktailGlass", "medicoscopia_bottle", "medicoscopia_bottle2", "plasticCup", "woodToy")]
    out = run_plan("--json", "-", "-q", "--scale", "auto", "--up", "y", *map(str, real))
    assert out.returncode == 0, out.stderr
    for o in json.loads(out.stdout):
        assert "error" not in o, (o["name"], o.get("error"))
        assert valid(o), f"{o['name']}: {o['message']}"
        for c in valid(o):  # standing on the table, not lying in it
            assert c["position_m"][2] > 0


def test_bad_up_axis():
    r = run_plan("--up", "w")
    assert r.returncode == 2 and "--up must be x, y or z, got 'w'" in r.stderr
