"""The planner on the real-object suite (models/real: 27 third-party meshes as shipped, open and
multi-shell, Y-up, in centimetres or arbitrary units), each planned as a user would plan it:
`quadgrasp_plan real/NAME` (path in QG_PLAN) with the manifest's scale, up axis and mass, the
default grasp search, the PA10's default placement and the bundled gripper. What must hold,
from models/real/manifest.json:

- every object whose narrowest part fits the stroke (fits_stroke) has a valid grasp, and the one
  that does not gets a plan saying where its narrowest section is;
- every box-like object (box) has a valid planar-pair grasp;
- every constriction the manifest lists as planned has a valid constriction-kind grasp
  (hyperboloid, two-surface or width-profile) whose grasp point lies in its height band (1 cm
  of slack); the ones listed as not planned (gap: the measured reason why the bundled gripper's
  flat pads cannot pinch them) have none there, and the plan's message names that neck or groove
  in the band and why (a neck shorter than the pad, a groove shallower than the press), so that
  the manifest and docs/real_objects.md stay true when the planner improves;
- every object stands on the table (its lowest point at z = 0) and every candidate is
  accounted for.

docs/real_objects.md (scripts/real_table.py) shows the contact sheets and the ranks."""
import json
import os
import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(os.environ.get("QG_SOURCE_DIR", Path(__file__).resolve().parents[2]))
MANIFEST = json.loads((ROOT / "models" / "real" / "manifest.json").read_text())
OBJECTS = {o["name"]: o for o in MANIFEST["objects"]}
CONSTRICTION_KINDS = ("hyperboloid", "constriction", "profile")
SLACK_M = 0.01


@pytest.fixture(scope="module")
def plans():
    exe = os.environ.get("QG_PLAN")
    assert exe and Path(exe).exists(), "set QG_PLAN to the quadgrasp_plan binary (CTest does)"
    names = ["real/" + n for n in OBJECTS]
    out = subprocess.run([exe, *names, "--json", "-", "-q"], capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    by = {o["name"].split("/")[-1]: o for o in doc}
    assert set(by) == set(OBJECTS)
    return by


def valid(o, kinds=None):
    return [c for c in o["candidates"] if c["status"] == "valid" and (kinds is None or c["surface"] in kinds)]


def test_the_suite_is_complete():
    assert MANIFEST["format"] == "quadgrasp-real-manifest-1"
    assert len(OBJECTS) == 27
    for name, m in OBJECTS.items():
        assert (ROOT / "models" / "real" / m["file"]).is_file(), name
        for c in m["constrictions"]:
            assert isinstance(c["planned"], bool), name
            assert c["planned"] or len(c.get("gap", "")) > 20, f"{name}: a constriction not planned says why"


@pytest.mark.parametrize("name", sorted(OBJECTS))
def test_object(plans, name):
    m, o = OBJECTS[name], plans[name]
    assert "error" not in o, o.get("error")
    gen = sum(o["generated"].values())
    assert len(o["candidates"]) == gen
    assert sum(o["valid"].values()) + sum(o["excluded"].values()) == gen
    for c in o["candidates"]:
        assert (c["status"] == "valid") == (c["reason"] == ""), (c["id"], c["status"], c["reason"])

    if m["fits_stroke"]:
        assert valid(o), f"{name} fits the stroke but has no valid grasp: {o['message']}"
    else:
        assert not valid(o)
        assert "narrowest section across the table normal" in o["message"], o["message"]

    if m["box"]:
        assert valid(o, ("planar",)), f"{name} is a box but has no valid planar grasp: {o['message']}"

    for cst in m["constrictions"]:
        lo, hi = (h / 100 for h in cst["height_cm"])
        there = [c for c in valid(o, CONSTRICTION_KINDS) if lo - SLACK_M <= c["position_m"][2] <= hi + SLACK_M]
        if cst["planned"]:
            assert there, f"{name}: no valid constriction grasp at its {cst['kind']} ({lo:.3f}-{hi:.3f} m)"
        else:
            # A gap the manifest records: when the planner closes it, this fails until the
            # manifest (and docs/real_objects.md) say so.
            assert not there, (f"{name}: its {cst['kind']} now has valid constriction grasps "
                               f"(ranks {[c['rank'] for c in there]}): set planned: true in the manifest")
            assert explained(o["message"], lo - SLACK_M, hi + SLACK_M), (
                f"{name}: its {cst['kind']} gets no grasp and the plan does not say why: {o['message']}")


def explained(message, lo, hi):
    """Whether the plan's message names a neck shorter than the pad or a groove shallower than the
    press between heights lo and hi (m)."""
    for m in re.finditer(r"(the neck|a groove) ([0-9.e+]+) mm up \(([0-9.e+]+) mm across\) ([^;]*)", message):
        z = float(m.group(2)) / 1e3
        why = m.group(4)
        if lo <= z <= hi and ("less than the pad's" in why or "less than the pads'" in why):
            return True
    return False


def test_objects_stand_on_the_table(plans):
    # Y-up files turned z-up and stood on z = 0: no valid grasp point below the table, and the
    # tall objects' grasps reach well above it (a file planned lying on its side would not).
    for name, o in plans.items():
        zs = [c["position_m"][2] for c in valid(o)]
        assert not zs or min(zs) > 0, name
    for name in ("candle", "wine_bottle_b", "spray-bottle"):
        h = OBJECTS[name]["height_m_at_scale"]
        assert max(c["position_m"][2] for c in valid(plans[name])) > 0.5 * h, name
