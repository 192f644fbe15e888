"""The command line of the main job (quadgrasp_approx): bad input gets a clear error and the exit
status says what happened; one bad mesh among good ones does not lose the others' results; the
JSON and the PLY files are written and readable."""
import json
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(os.environ.get("QG_SOURCE_DIR", Path(__file__).resolve().parents[2]))


def run(*args, timeout=120):
    exe = os.environ.get("QG_APPROX")
    assert exe and Path(exe).exists(), "set QG_APPROX to the quadgrasp_approx binary (CTest does)"
    return subprocess.run([exe, *map(str, args)], capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("args, needle", [
    (["--level"], "--level needs a value"),
    (["--level", "abc"], "--level wants a number, got 'abc'"),
    (["--level", "-1"], "--level must be positive"),
    (["--scale", "0"], "--scale must be positive or 'auto'"),
    (["--tie-band", "-0.5"], "--tie-band must be between 0 and 10"),
    (["--bogus"], "unknown option '--bogus'"),
    (["--models-dir", "/nonexistent-dir"], "no bundled models found in '/nonexistent-dir/objects'"),
])
def test_bad_command_lines_exit_2_with_a_message(args, needle):
    r = run(*args)
    assert r.returncode == 2, r
    assert needle in r.stderr


def test_bad_meshes_are_reported_and_the_good_ones_still_done(tmp_path):
    empty = tmp_path / "empty.obj"
    empty.write_text("")
    text = tmp_path / "notes.stl"
    text.write_text("this is not a mesh\n")
    nan = tmp_path / "nan.obj"
    nan.write_text("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n")
    good = ROOT / "models" / "objects" / "tokkuri.ply"
    out = tmp_path / "out"
    r = run(tmp_path / "missing.ply", empty, text, nan, good, "--level", "1", "--json",
            tmp_path / "a.json", "--out", out)
    assert r.returncode == 1  # some failed
    assert f'"{tmp_path / "missing.ply"}": file not found' in r.stderr
    assert f'"{empty}"' in r.stderr and "contains no triangles" in r.stderr
    assert f'"{text}"' in r.stderr
    assert f'"{nan}"' in r.stderr and "non-finite" in r.stderr
    doc = json.loads((tmp_path / "a.json").read_text())
    by = {Path(o["file"]).name: o for o in doc["objects"]}
    assert [by[n]["ok"] for n in ("missing.ply", "empty.obj", "notes.stl", "nan.obj")] == [False] * 4
    assert all(by[n]["error"] for n in ("missing.ply", "empty.obj", "notes.stl", "nan.obj"))
    tok = by["tokkuri.ply"]
    assert tok["ok"] and tok["triangles"] == 11136
    (lv,) = tok["levels"]
    ply = Path(lv["ply"])
    assert ply.exists() and ply.read_bytes().startswith(b"ply\n")
    assert sum(c["faces"] for c in lv["clusters_detail"]) == tok["triangles"]


def test_units_check_and_scale_auto():
    real = ROOT / "models" / "real" / "medicoscopia_bottle.obj"  # centimetres
    r = run(real, "--level", "1", "--json", "-", "-q")
    assert r.returncode == 0, r.stderr
    (o,) = json.loads(r.stdout)["objects"]
    assert o["scale"] == 1 and any("suggested scale 0.01" in w for w in o["warnings"])
    r = run(real, "--level", "1", "--scale", "auto", "--json", "-", "-q")
    (o,) = json.loads(r.stdout)["objects"]
    assert o["scale"] == 0.01 and not any("suggested scale" in w for w in o["warnings"])
