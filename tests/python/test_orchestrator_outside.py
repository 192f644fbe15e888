"""The quadgrasp command run from outside a private bus (CTest orchestrator_outside, NOT inside
scripts/privbus): it brings up a private bus of its own; Ctrl-C (SIGINT to its process group,
as a terminal sends it) stops the run, keeps the finished trials and the report, and leaves no
process behind."""
import json
import os
import signal
import subprocess
import sys
import textwrap
import time

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(REPO, "orchestrator"))

import qgbus  # noqa: E402


def leftovers(tag):
    # -ww: the whole command line (without it, ps cuts lines to 80 columns when not on a terminal,
    # and a path late in a command line would never match)
    out = subprocess.run(["ps", "-eww", "-o", "pid,args"], capture_output=True, text=True).stdout
    return [line for line in out.splitlines() if tag in line and "ps -eww" not in line]


def start_long_run(tmp_path, results_before=1):
    """`quadgrasp trial` of a long script (40 trials of 20 s holds) from outside a private bus;
    returns (process, script path, run folder) once `results_before` trials are recorded."""
    script = tmp_path / "long.yaml"
    script.write_text(textwrap.dedent("""
        name: long
        trial: {grip_force_n: 10, hold_time_s: 20, max_sim_time_s: 60, disturb: none}
        select: [{best: convex}]
        objects:
          - mesh: duck
            trial: {repeats: 40}
        """))
    run = tmp_path / "run"
    p = subprocess.Popen([sys.executable, "-m", "qgorch.cli", "trial", str(script), "--run", str(run)], cwd=REPO,
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    results = run / "results.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (results.exists() and
                                               len(results.read_text().splitlines()) >= results_before):
        time.sleep(0.05)
    return p, script, run


def test_ctrl_c_from_a_terminal_stops_cleanly(tmp_path):
    assert not qgbus.in_private_bus(), "this test runs outside scripts/privbus"
    p, script, run = start_long_run(tmp_path, results_before=2)
    results = run / "results.jsonl"
    os.killpg(p.pid, signal.SIGINT)
    out, _ = p.communicate(timeout=60)
    lines = [json.loads(x) for x in results.read_text().splitlines() if x.strip()]
    assert 2 <= len(lines) < 40, out
    assert p.returncode == 1 and "--resume" in out, out
    assert (run / "report.html").exists()
    meta = json.loads((run / "run.json").read_text())
    assert meta["interrupted"] is True
    time.sleep(0.5)
    assert not leftovers(str(run)), leftovers(str(run))  # lcm-logger wrote into the run folder
    for role in ("planner", "sim"):
        instance = meta["processes"][role]["instance_id"]
        assert not leftovers(instance), leftovers(instance)


def test_the_run_killed_by_a_signal_is_reported_with_the_signal(tmp_path):
    """The run's own process (inside the private bus the command brings up) killed with SIGKILL:
    the command says which signal and exits 128 + 9, and the run's planner, simulator and
    logger die with it (issue 17 item 6)."""
    p, script, run = start_long_run(tmp_path)
    inner = [int(line.split()[0]) for line in leftovers(str(script))
             if "qgorch.cli trial" in line and int(line.split()[0]) != p.pid and "privbus" not in line]
    assert inner, leftovers(str(script))
    os.kill(inner[-1], signal.SIGKILL)
    out, _ = p.communicate(timeout=60)
    assert p.returncode == 128 + 9, (p.returncode, out)
    assert "ended by SIGKILL (signal 9)" in out, out
    time.sleep(1.0)
    assert not leftovers(str(run)), leftovers(str(run))  # lcm-logger wrote into the run folder
    meta = json.loads((run / "run.json").read_text())
    for role in ("planner", "sim"):
        instance = meta["processes"][role]["instance_id"]
        assert not leftovers(instance), leftovers(instance)


def test_scripts_demo_on_one_object(tmp_path):
    """The README's main command, on one object (issue 16 item 7): scripts/demo with the duck
    approximates it, plans it and runs `quadgrasp demo --objects duck` on a private bus of its own;
    every output it names is there."""
    out = tmp_path / "out"
    env = dict(os.environ, QG_OUT=str(out), QG_DEMO_OBJECTS="duck")
    p = subprocess.run([os.path.join(REPO, "scripts", "demo"), os.path.join(REPO, "models", "objects", "duck.ply")],
                       cwd=REPO, env=env, capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    approx = json.loads((out / "approx" / "approximation.json").read_text())
    assert [o["object"] for o in approx["objects"]] == ["duck"], approx.keys()
    assert list((out / "approx").glob("*.png")), "no picture of the clustering"
    plan = json.loads((out / "plan" / "plan.json").read_text())
    assert [o["name"] for o in plan] == ["duck"] and plan[0]["status"] == "ok", plan[0].get("message")
    runs = list((out / "runs").glob("demo-*"))
    assert len(runs) == 1, runs
    res = [json.loads(x) for x in (runs[0] / "results.jsonl").read_text().splitlines() if x.strip()]
    assert [r["key"].split("/")[1] for r in res] == ["best-convex", "best-constriction"], res
    assert all(r["status"] == "OK" for r in res), res
    assert (runs[0] / "report.html").exists() and (runs[0] / "bus.lcmlog").exists()
