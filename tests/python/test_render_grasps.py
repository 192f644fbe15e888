"""scripts/render_grasps.py: pictures of the planner's best convex and best constriction grasp.

The planner binary (QG_PLAN) plans two bundled objects; the script draws them. The pictures must
decode, show the object (not blank), and show both pads (strongly red and strongly blue pixels)
in each panel that has a grasp; a missing grasp gives a panel without pads; bad inputs exit 2
with a one-line message naming the file and the problem."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(os.environ.get("QG_SOURCE_DIR", Path(__file__).resolve().parents[2]))
SCRIPT = ROOT / "scripts" / "render_grasps.py"
OBJECTS = ["bowl", "duck"]


def run(*args, timeout=180):
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONDONTWRITEBYTECODE="1")
    return subprocess.run([sys.executable, str(SCRIPT), *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, env=env)


@pytest.fixture(scope="module")
def plan(tmp_path_factory):
    exe = os.environ.get("QG_PLAN")
    assert exe and Path(exe).exists(), "set QG_PLAN to the quadgrasp_plan binary (CTest does)"
    out = tmp_path_factory.mktemp("plan") / "plan.json"
    meshes = [ROOT / "models" / "objects" / f"{n}.ply" for n in OBJECTS]
    subprocess.run([exe, "--json", out, "-q", *meshes], check=True, timeout=120)
    doc = json.loads(out.read_text())
    assert [o["name"] for o in doc] == OBJECTS
    # The pictures below: the duck has both grasps; the bowl has a convex grasp and, having no
    # constriction at all (its manifest lists none), no constriction grasp: the panel of a
    # missing grasp. (Not the cat, whose missing neck grasp is a shortcoming to be fixed.)
    by = {o["name"]: o for o in doc}
    assert by["duck"]["best_convex"] and by["duck"]["best_constriction"]
    manifest = {m["name"]: m for m in json.loads((ROOT / "models" / "objects" / "manifest.json").read_text())}
    assert not manifest["bowl"]["constrictions"]
    assert by["bowl"]["best_convex"] and by["bowl"]["best_constriction"] is None
    return out


def load(path):
    import matplotlib.image as mpimg

    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100, path
    return img[..., :3].astype(float)


def red(img):
    return (img[..., 0] > 0.55) & (img[..., 1] < 0.3) & (img[..., 2] < 0.3)


def blue(img):
    return (img[..., 2] > 0.55) & (img[..., 0] < 0.3) & (img[..., 1] < 0.45)


def drawn(img):
    return (img.sum(axis=2) < 2.85).mean()


def test_pictures(plan, tmp_path):
    r = run(plan, "--out", tmp_path)
    assert r.returncode == 0, r.stderr
    for name in OBJECTS:
        img = load(tmp_path / f"{name}_grasps.png")
        assert drawn(img) > 0.08, f"{name}: only {drawn(img):.1%} drawn"
        w = img.shape[1]
        for side, panel in (("convex", img[:, : w // 2]), ("constriction", img[:, w // 2:])):
            nr, nb = red(panel).sum(), blue(panel).sum()
            assert drawn(panel) > 0.06, f"{name} {side}: mostly blank"
            if name == "bowl" and side == "constriction":  # no grasp: the object without pads
                # (the red "no valid grasp" text is there; no blue pad)
                assert nb < 20, f"{name} {side}: a pad drawn for a missing grasp"
                continue
            assert nr > 150 and nb > 150, f"{name} {side}: {nr} red, {nb} blue pixels"
    sheet = load(tmp_path / "grasps.png")
    assert drawn(sheet) > 0.06
    h = sheet.shape[0]
    for k, name in enumerate(OBJECTS):  # one row per object, pads in each row (the bowl's
        # convex grasp has them)
        row = sheet[k * h // 2:(k + 1) * h // 2]
        assert red(row).sum() > 40 and blue(row).sum() > 40, f"grasps.png row {name}"
    assert (tmp_path / "grasps.png").stat().st_size < 1.5e6


def test_missing_grasp_and_selection(plan, tmp_path):
    doc = json.loads(plan.read_text())
    doc[1]["best_constriction"] = None  # the duck: it has both
    p = tmp_path / "partial.json"
    p.write_text(json.dumps(doc))
    r = run(p, "--out", tmp_path, "--objects", OBJECTS[1])
    assert r.returncode == 0, r.stderr
    assert not (tmp_path / f"{OBJECTS[0]}_grasps.png").exists()  # not selected
    img = load(tmp_path / f"{OBJECTS[1]}_grasps.png")
    w = img.shape[1]
    left, right = img[:, : w // 2], img[:, w // 2:]
    assert red(left).sum() > 150 and blue(left).sum() > 150
    assert blue(right).sum() < 20, "no grasp: no pads"
    assert drawn(right) > 0.05, "no grasp: the mesh is still drawn"


def test_bad_inputs(plan, tmp_path):
    notjson = tmp_path / "garbage.json"
    notjson.write_text("this is { not json")
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"objects": []}))
    badentry = tmp_path / "badentry.json"
    badentry.write_text(json.dumps([{"name": "x"}]))
    nomesh = tmp_path / "nomesh.json"
    doc = json.loads(plan.read_text())[:1]
    doc[0]["path"] = str(tmp_path / "gone.ply")
    nomesh.write_text(json.dumps(doc))
    cases = [
        (tmp_path / "missing.json", [], "missing.json", "not found"),
        (notjson, [], "garbage.json", "not JSON"),
        (other, [], "other.json", "not a planner JSON"),
        (badentry, [], "badentry.json", "not a planner JSON"),
        (nomesh, [], "gone.ply", "not found"),
        (plan, ["--objects", "nosuch"], "plan.json", "no object named nosuch"),
    ]
    for path, extra, name, what in cases:
        r = run(path, "--out", tmp_path / "o", *extra, timeout=60)
        assert r.returncode == 2, (path, r.returncode, r.stderr)
        msg = r.stderr.strip()
        assert len(msg.splitlines()) == 1, msg
        assert name in msg and what in msg, msg
    assert not list(tmp_path.glob("o/*.png")), "no pictures on a bad input"
