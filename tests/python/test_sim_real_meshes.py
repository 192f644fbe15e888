"""The simulator on meshes as users bring them, through the orchestrator on the private bus
(CTest sim_real_meshes, inside scripts/privbus; issue 15):

- one run of a trial script over an open mesh (the medicine box of the real suite), a single-
  sided open shell (a cylindrical sleeve with no caps and no thickness), a mesh whose triangles
  are not consistently wound (the tokkuri with every third triangle turned), a multi-shell object
  (the Rubik's cube, 18 shells) and a 46k-triangle object (PET bottle 2 subdivided): each planned
  and executed with a result (status OK, held or not, the torque), the simulator's process the
  same throughout (one pid in its heartbeats, no restart), the mass model saying which solid;
- a custom gripper file (pads 30 mm wide) in the script reaches both processes: the plan and the
  trial name its hash, the plan differs from the default gripper's (the simulated contact of
  one candidate under both grippers: sim/test/executor_test.cpp);
- a gripper file the simulator cannot read: exit 2 naming it.
"""
import json
import os
import sys
import subprocess

import numpy as np
import pytest

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(REPO, "orchestrator"))

import lcm  # noqa: E402
import qgbus  # noqa: E402
import trimesh  # noqa: E402
from quadgrasp import heartbeat  # noqa: E402

PY = sys.executable


@pytest.fixture(autouse=True)
def private_bus():
    if not qgbus.in_private_bus():
        pytest.fail("run inside scripts/privbus (CTest sim_real_meshes does)")


def quadgrasp(*args, timeout=600):
    return subprocess.run([PY, "-m", "qgorch.cli", *args], capture_output=True, text=True, timeout=timeout, cwd=REPO)


def records(run_dir, name="results.jsonl"):
    with open(os.path.join(run_dir, name)) as f:
        return [json.loads(line) for line in f if line.strip()]


def sim_pids(run_dir):
    """The pids in the simulator's heartbeats over the whole run (bus.lcmlog)."""
    pids = set()
    for ev in lcm.EventLog(os.path.join(run_dir, "bus.lcmlog"), "r"):
        if ev.channel.endswith("HEARTBEAT"):
            hb = heartbeat.decode(ev.data)
            if hb.role == "sim":
                pids.add(hb.pid)
    return pids


def sleeve(path):
    """An open cylindrical sleeve, r 30 mm, 120 mm tall, no caps, one layer: single-sided."""
    n, rows, r, h = 64, 24, 0.03, 0.12
    v = [(r * np.cos(2 * np.pi * i / n), r * np.sin(2 * np.pi * i / n), h * j / rows)
         for j in range(rows + 1) for i in range(n)]
    f = []
    for j in range(rows):
        for i in range(n):
            a, b = j * n + i, j * n + (i + 1) % n
            f += [(a, b, b + n), (a, b + n, a + n)]
    trimesh.Trimesh(np.array(v), np.array(f), process=False).export(path)


def mixed_winding(path):
    m = trimesh.load(os.path.join(REPO, "models", "objects", "tokkuri.ply"), force="mesh", process=False)
    f = np.array(m.faces)
    f[::3] = f[::3, ::-1]
    trimesh.Trimesh(np.array(m.vertices), f, process=False).export(path)
    return len(f) // 3 + (1 if len(f) % 3 else 0)


def subdivided(path):
    m = trimesh.load(os.path.join(REPO, "models", "objects", "pet_bottle_2.ply"), force="mesh", process=False)
    v, f = trimesh.remesh.subdivide(np.array(m.vertices), np.array(m.faces))
    trimesh.Trimesh(v, f, process=False).export(path)
    return len(f)


def test_open_single_sided_mixed_multishell_and_heavy_meshes_all_run_on_one_simulator(tmp_path):
    sleeve(str(tmp_path / "sleeve.obj"))
    turned = mixed_winding(str(tmp_path / "tokkuri_mixed.ply"))
    heavy = subdivided(str(tmp_path / "pet_bottle_2_46k.ply"))
    assert heavy >= 40000
    script = tmp_path / "meshes.yaml"
    script.write_text(f"""
name: meshes
trial: {{grip_force_n: 10, hold_time_s: 0.5, disturb: torque, disturb_rate: 0.4}}
select:
  - best: convex
objects:
  - mesh: real/medicine_box
  - mesh: sleeve.obj
    mass_kg: 0.05
  - mesh: tokkuri_mixed.ply
    mass_kg: 0.268
  - mesh: real/rubiks_cube
  - mesh: pet_bottle_2_46k.ply
    mass_kg: 0.3
""")
    run = str(tmp_path / "run")
    p = quadgrasp("trial", str(script), "--run", run)
    assert p.returncode == 0, p.stdout + p.stderr
    plans = {x["object"]: x for x in records(run, "plans.jsonl")}
    res = {r["key"].split("/")[0]: r for r in records(run)}
    names = ["real_medicine_box", "sleeve", "tokkuri_mixed", "real_rubiks_cube", "pet_bottle_2_46k"]
    assert sorted(res) == sorted(names), list(res)
    assert plans["pet_bottle_2_46k"]["triangles"] == heavy
    for n in names:
        r = res[n]
        assert plans[n]["valid"] > 0, (n, plans[n])
        # Executed: a result with the outcome and the torque, not an error.
        assert r["status"] == "OK", (n, r)
        assert r["phase_reached"] in ("DONE", "FAILED") and r["sim_time_s"] > 0, (n, r)
        assert isinstance(r["held"], bool) and r["torque_sustained_nm"] >= 0, (n, r)
        assert r["reason"] != "ERROR", (n, r)
        assert r["mass_model"], (n, r)
    for n in ("real_medicine_box", "sleeve", "real_rubiks_cube"):
        assert res[n]["mass_model"].startswith("the convex hull") and "open" in res[n]["mass_model"], res[n]
    assert res["tokkuri_mixed"]["mass_model"] == \
        f"the mesh (closed, 1 shell, {turned} triangles turned to face outwards)", res["tokkuri_mixed"]
    assert res["pet_bottle_2_46k"]["mass_model"].startswith("the mesh (closed"), res["pet_bottle_2_46k"]
    # The sleeve and the bottles are held by a convex grasp at 10 N.
    for n in ("sleeve", "tokkuri_mixed", "pet_bottle_2_46k"):
        assert res[n]["held"] and res[n]["torque_sustained_nm"] > 0.01, (n, res[n])
    # One simulator process throughout: no restart, one pid on the bus.
    meta = json.load(open(os.path.join(run, "run.json")))
    assert not [e for e in meta["events"] if e["role"] == "sim"], meta["events"]
    assert len(sim_pids(run)) == 1, sim_pids(run)


def wide_pads(path):
    g = json.load(open(os.path.join(REPO, "models", "gripper.json")))
    g["name"] = "wide pads (30 mm)"
    g["pad"]["width_m"] = 0.030
    g["finger"]["width_m"] = 0.030
    json.dump(g, open(path, "w"), indent=1)


def test_a_gripper_in_the_script_reaches_the_planner_and_the_simulator(tmp_path):
    wide_pads(str(tmp_path / "wide.json"))
    out = {}
    for label, line in (("default", ""), ("wide", "gripper: wide.json\n")):
        script = tmp_path / f"{label}.yaml"
        script.write_text(f"""
name: {label}
{line}trial: {{grip_force_n: 10, hold_time_s: 0.5, disturb: torque, disturb_rate: 0.4}}
select:
  - best: convex
objects:
  - mesh: pet_bottle_2
""")
        run = str(tmp_path / label)
        p = quadgrasp("trial", str(script), "--run", run)
        assert p.returncode == 0, p.stdout + p.stderr
        out[label] = (records(run, "plans.jsonl")[0], records(run)[0])
    (pd, rd), (pw, rw) = out["default"], out["wide"]
    assert pw["gripper_name"] == "wide pads (30 mm)" and rw["gripper_name"] == "wide pads (30 mm)"
    assert pd["gripper_name"] == rd["gripper_name"] != pw["gripper_name"]
    # The same hash for the same gripper in both processes, another for the other gripper.
    assert pd["gripper_hash"] == rd["gripper_hash"] and pw["gripper_hash"] == rw["gripper_hash"]
    assert pd["gripper_hash"] != pw["gripper_hash"]
    # The plan changed (contact areas of the best convex grasp; the planner saw the pads) ...
    assert pd["best_convex"] != pw["best_convex"], (pd["best_convex"], pw["best_convex"])
    # Both executed (that the simulator's contact follows the pads: executor_test).
    # (what the grasp then does is an outcome: the wide pads' best convex grasp, on the bottle's
    # shoulder, may turn out of the pads at 10 N)
    assert rd["status"] == rw["status"] == "OK" and rd["reason"] != "ERROR" != rw["reason"], (rd, rw)
    assert rd["sim_time_s"] > 1 and rw["sim_time_s"] > 1, (rd, rw)


def test_the_simulator_refuses_a_gripper_file_it_cannot_read(tmp_path):
    sim = os.path.join(os.environ.get("QG_BUILD_DIR", os.path.join(REPO, "build")), "sim", "quadgrasp_sim")
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "quadgrasp-gripper-1", "name": "half"}')
    for path, words in ((str(tmp_path / "missing.json"), "cannot open the gripper file"),
                        (str(bad), "palm")):
        p = subprocess.run([sim, "--gripper", path, "--instance-id", "qgtest-badgripper", "--lcm-url", "memq://"], capture_output=True,
                           text=True, timeout=30)
        assert p.returncode == 2, (p.returncode, p.stderr)
        assert "--gripper" in p.stderr and words in p.stderr, p.stderr
