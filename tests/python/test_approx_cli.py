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


def test_units_check_and_scale_auto(tmp_path):
    # A copy outside models/real: no manifest lists it, so only the units check speaks.
    real = tmp_path / "medicoscopia_bottle.obj"  # centimetres
    real.write_bytes((ROOT / "models" / "real" / "medicoscopia_bottle.obj").read_bytes())
    r = run(real, "--level", "1", "--json", "-", "-q")
    assert r.returncode == 0, r.stderr
    (o,) = json.loads(r.stdout)["objects"]
    assert o["scale"] == 1 and any("suggested scale 0.01" in w for w in o["warnings"])
    r = run(real, "--level", "1", "--scale", "auto", "--json", "-", "-q")
    assert r.returncode == 0, r.stderr
    (o,) = json.loads(r.stdout)["objects"]
    assert o["scale"] == 0.01 and not any("suggested scale" in w for w in o["warnings"])
    assert "--scale auto chose 0.01 (the units check's suggestion)" in o["notes"], o["notes"]
    r = run(real, "--level", "1", "--scale", "auto")  # the table run prints the chosen scale
    assert r.returncode == 0, r.stderr
    assert "medicoscopia_bottle: --scale auto chose 0.01" in r.stdout, r.stdout


def test_a_manifest_file_takes_the_manifests_scale_and_up_axis():
    """models/real/manifest.json is the suite's truth: a listed file (by path or by its bundled
    name) gets the manifest's scale and up axis unless --scale/--up say otherwise."""
    man = json.loads((ROOT / "models" / "real" / "manifest.json").read_text())
    vase = next(o for o in man["objects"] if o["name"] == "vase2")  # arbitrary units, y up
    for arg in (ROOT / "models" / "real" / "vase2.obj", "real/vase2"):
        r = run(arg, "--level", "2", "--json", "-", "-q")
        assert r.returncode == 0, r.stderr
        (o,) = json.loads(r.stdout)["objects"]
        assert o["scale"] == vase["scale"] and o["up"] == "y", o
        assert any(n.startswith(f"scale {vase['scale']:g}, up y from ") and n.endswith("real/manifest.json")
                   for n in o["notes"]), o["notes"]
        assert not any("suggested scale" in w for w in o["warnings"]), o["warnings"]
    r = run("real/vase2", "--level", "2", "--scale", "1", "--up", "z", "--json", "-", "-q")
    (o,) = json.loads(r.stdout)["objects"]
    assert o["scale"] == 1 and o["up"] == "z" and o["notes"] == []
    r = run("real/nonesuch", "-q")
    assert r.returncode == 1 and "no such mesh file or bundled object 'real/nonesuch' (bundled: bowl" in r.stderr


def test_the_default_run_uses_the_manifest_for_the_real_suite():
    r = run("--level", "10", "--json", "-", "-q", timeout=600)
    assert r.returncode == 0, r.stderr
    man = {o["file"]: o for o in json.loads((ROOT / "models" / "real" / "manifest.json").read_text())["objects"]}
    by = {Path(o["file"]).name: o for o in json.loads(r.stdout)["objects"]}
    for f, m in man.items():
        assert by[f]["ok"] and by[f]["scale"] == m["scale"] and by[f]["up"] == m["up"], (f, by[f].get("scale"))
        h = by[f]["levels"][0]
        assert h["clusters"] > 0
