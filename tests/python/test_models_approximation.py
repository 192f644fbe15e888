"""The approximation of the nine bundled objects at the working level (1 mm) gives the surfaces a
person expects: a one-sheet hyperboloid at every declared waist/neck constriction (at the
manifest's height and radius) except the tokkuri's creased neck, where two convex surfaces meet, a cylinder body for the straight PET bottle, head and body
ellipsoids on the duck and the cat, ellipsoid walls on the bowl.

Runs the real command-line tool (quadgrasp_approx, path in QG_APPROX) on the committed models."""
import json
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(os.environ.get("QG_SOURCE_DIR", Path(__file__).resolve().parents[2]))
MODELS = ROOT / "models" / "objects"
LEVEL_MM = 1.0


@pytest.fixture(scope="module")
def approx():
    exe = os.environ.get("QG_APPROX")
    assert exe and Path(exe).exists(), "set QG_APPROX to the quadgrasp_approx binary (CTest does)"
    manifest = json.loads((MODELS / "manifest.json").read_text())
    files = [str(MODELS / m["file"]) for m in manifest]
    out = subprocess.run([exe, *files, "--level", str(LEVEL_MM), "--level", "10", "--json", "-", "-q"],
                         check=True, capture_output=True, text=True, timeout=300)
    doc = json.loads(out.stdout)
    by_name = {o["object"]: o for o in doc["objects"]}
    assert set(by_name) == {m["name"] for m in manifest}
    return manifest, by_name


def clusters(obj, level_mm=LEVEL_MM):
    lv = next(l for l in obj["levels"] if abs(l["level_m"] * 1000 - level_mm) < 1e-9)
    return lv["clusters_detail"]


def test_every_object_approximated(approx):
    manifest, by = approx
    for m in manifest:
        o = by[m["name"]]
        assert o["ok"], o.get("error")
        assert o["triangles"] == m["triangles"]
        # Coarser level, fewer (or as many) clusters.
        n1, n10 = len(clusters(o, 1.0)), len(clusters(o, 10.0))
        assert n10 <= n1


def test_hyperboloid_at_each_waist_and_neck(approx):
    manifest, by = approx
    checked = 0
    for m in manifest:
        for c in m["constrictions"]:
            if not c.get("primary") or m["name"] == "tokkuri":
                continue
            hyps = [k for k in clusters(by[m["name"]]) if k["type"] == "one_sheet_hyperboloid"]
            ok = []
            for k in hyps:
                cx, cy, cz = k["center_m"]
                ax, ay, az = k["axes"][2]
                near = (abs(cz - c["z_m"]) < 0.010
                        and abs(cx - c["axis_xy_m"][0]) < 0.010 and abs(cy - c["axis_xy_m"][1]) < 0.010)
                radius_ok = abs(k["radii_m"][0] - c["radius_m"]) < 0.2 * c["radius_m"]
                # Revolution objects: the hyperboloid's axis is the object's axis (z).
                axis_ok = c["kind"] == "two-surface" or abs(az) > 0.9
                ok.append(near and radius_ok and axis_ok)
            assert any(ok), (f"{m['name']}: no one-sheet hyperboloid at its {c['kind']} "
                             f"(z {c['z_m']}, r {c['radius_m']}); hyperboloids: "
                             f"{[(h['center_m'], h['radii_m']) for h in hyps]}")
            checked += 1
    assert checked >= 5  # pet bottle 2, salt shaker, squeeze bottle, duck, cat


def test_straight_pet_bottle_has_a_cylinder_body(approx):
    manifest, by = approx
    m = next(x for x in manifest if x["name"] == "pet_bottle_1")
    body_r = m["dimensions_m"][0] / 2
    total = sum(k["area_m2"] for k in clusters(by["pet_bottle_1"]))
    cyl = [k for k in clusters(by["pet_bottle_1"]) if k["type"] == "elliptic_cylinder"
           and abs(k["axes"][2][2]) > 0.99 and abs(k["radii_m"][0] - body_r) < 0.05 * body_r]
    assert cyl and max(k["area_m2"] for k in cyl) > 0.3 * total


@pytest.mark.parametrize("name", ["duck", "cat"])
def test_head_and_body_ellipsoids_either_side_of_the_neck(approx, name):
    manifest, by = approx
    m = next(x for x in manifest if x["name"] == name)
    neck_z = next(c for c in m["constrictions"] if c.get("primary"))["z_m"]
    total = sum(k["area_m2"] for k in clusters(by[name]))
    ell = [k for k in clusters(by[name]) if k["type"] == "ellipsoid" and k["area_m2"] > 0.05 * total]
    assert any(k["center_m"][2] > neck_z for k in ell), f"{name}: no head ellipsoid"
    assert any(k["center_m"][2] < neck_z for k in ell), f"{name}: no body ellipsoid"


def test_bowl_is_mostly_ellipsoids(approx):
    _, by = approx
    cl = clusters(by["bowl"])
    total = sum(k["area_m2"] for k in cl)
    assert sum(k["area_m2"] for k in cl if k["type"] == "ellipsoid") > 0.6 * total


def test_tokkuri_neck_is_where_two_convex_surfaces_meet(approx):
    """The tokkuri's neck is a crease between its shoulder and its mouth bulb (models/README.md):
    no one-sheet hyperboloid covers it; convex surfaces lie below it and above it. (The planner's
    two-surface candidates there are checked in test_plan_models.py.)"""
    manifest, by = approx
    neck = next(m for m in manifest if m["name"] == "tokkuri")["constrictions"][0]
    assert neck["kind"] == "two-surface"
    ks = clusters(by["tokkuri"])
    assert not [k for k in ks if k["type"] == "one_sheet_hyperboloid" and abs(k["center_m"][2] - neck["z_m"]) < 0.02]
    convex = [k for k in ks if k["type"] in ("ellipsoid", "two_sheet_hyperboloid") and k["faces"] > 500]
    assert any(k["type"] == "ellipsoid" and k["center_m"][2] < neck["z_m"] - 0.02 for k in convex), ks
    assert any(k["type"] == "ellipsoid" and neck["z_m"] + 0.01 < k["center_m"][2] < neck["z_m"] + 0.045
               for k in convex), ks
