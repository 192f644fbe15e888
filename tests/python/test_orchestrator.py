"""The orchestrator end to end (CTest orchestrator, inside scripts/privbus): the `quadgrasp`
command runs trial scripts with its own planner and simulator on the private bus.

- a two-object trial: the run folder, its records and images;
- bad trial scripts: every kind of mistake reported with file:line: field, all at once;
- the simulator killed with -9 mid-trial: restarted, that trial failed with the reason, the
  next one runs;
- --resume after an interrupted run skips the finished trials;
- the fake driver in place of the simulator.
"""
import json
import os
import re
import signal
import subprocess
import sys
import textwrap
import threading
import time

import pytest

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(REPO, "orchestrator"))

import lcm  # noqa: E402
import qgbus  # noqa: E402
from quadgrasp import execute_status, heartbeat  # noqa: E402  (the LCM types)
from qgorch.client import PlannerClient  # noqa: E402
from qgorch.script import ScriptError, load_script  # noqa: E402

PY = sys.executable


def quadgrasp(*args, timeout=600, **kw):
    return subprocess.run([PY, "-m", "qgorch.cli", *args], capture_output=True, text=True, timeout=timeout,
                          cwd=REPO, **kw)


def records(run_dir, name="results.jsonl"):
    with open(os.path.join(run_dir, name)) as f:
        return [json.loads(line) for line in f if line.strip()]


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return str(p)


@pytest.fixture(autouse=True)
def private_bus():
    if not qgbus.in_private_bus():
        pytest.fail("run inside scripts/privbus (CTest orchestrator does)")


def test_two_objects_make_a_complete_run_folder(tmp_path):
    script = write(tmp_path, "two.yaml", """
        name: two
        trial: {grip_force_n: 10, hold_time_s: 0.5}
        objects:
          - mesh: duck
          - mesh: pet_bottle_2
        """)
    run = str(tmp_path / "run")
    p = quadgrasp("trial", script, "--run", run)
    assert p.returncode == 0, p.stdout + p.stderr
    res = records(run)
    assert [r["key"] for r in res] == ["duck/best-convex/r0", "duck/best-constriction/r0",
                                      "pet_bottle_2/best-convex/r0", "pet_bottle_2/best-constriction/r0"]
    for r in res:
        assert r["status"] == "OK", r
        assert r["kind"] == ("constriction" if "constriction" in r["key"] else "convex")
        assert r["held"] and r["torque_sustained_nm"] > 0 and r["stability_index_mm"] > 0
        assert r["executor"].startswith("qg-sim-")
        for phase in ("APPROACH", "LIFT", "HOLD", "DONE"):
            assert os.path.isfile(os.path.join(run, r["images"][phase])), (r["key"], phase)
    plans = records(run, "plans.jsonl")
    assert [x["object"] for x in plans] == ["duck", "pet_bottle_2"]
    assert all(os.path.isfile(os.path.join(run, x["sheet"])) for x in plans)
    assert os.path.getsize(os.path.join(run, "bus.lcmlog")) > 10000
    meta = json.load(open(os.path.join(run, "run.json")))
    assert meta["finished"] and not meta["interrupted"]
    assert os.path.isfile(os.path.join(run, "report.html"))
    assert "4 trials" in p.stdout  # the summary table's last line
    # Every picture and link of the report is there.
    from html.parser import HTMLParser

    class Refs(HTMLParser):
        refs = []

        def handle_starttag(self, tag, attrs):
            a = dict(attrs)
            for k in ("src", "href"):
                v = a.get(k)
                if v and not v.startswith(("#", "http:", "https:", "data:")):
                    self.refs.append(v)
    parser = Refs()
    parser.feed(open(os.path.join(run, "report.html")).read())
    imgs = [r for r in parser.refs if r.endswith(".png")]
    assert len(imgs) >= 4 * 4 + 2 + 2, imgs  # trial pictures, contact sheets, plots
    for r in parser.refs:
        assert os.path.exists(os.path.join(run, r)), r
    # The same folder again without --resume is refused (nothing is overwritten).
    again = quadgrasp("trial", script, "--run", run)
    assert again.returncode == 2 and "--resume" in again.stderr


def test_bad_scripts_name_the_line_and_the_field(tmp_path):
    script = write(tmp_path, "bad.yaml", """
        name: "bad name!"
        seed: 1.5
        trial:
          grip_force_n: lots
          disturb: shake
          snapshots: [LIFT, LANDED]
          holdtime_s: 3
        select:
          - best: round
          - top: 0
        objects:
          - mesh: duck
            mass_kg: -1
          - mesh: no/such/file.ply
          - name: duck
            mesh: tokkuri
            placement: {position_m: [0.7, 0.0]}
            units: furlong
        """)
    with pytest.raises(ScriptError) as e:
        load_script(script)
    msg = str(e.value)
    expected = [
        "bad.yaml:2: name: must be 1..64 characters",
        "bad.yaml:3: seed: must be a whole number, got 1.5",
        "bad.yaml:5: trial.grip_force_n: must be a number, got 'lots'",
        "bad.yaml:6: trial.disturb: must be one of none, torque, tilt, force, got 'shake'",
        "bad.yaml:7: trial.snapshots: must be a list of phases",
        "bad.yaml:8: trial.holdtime_s: unknown field (did you mean hold_time_s?)",
        "bad.yaml:10: select[0].best: must be one of",
        "bad.yaml:11: select[1].top: must be in [1, 200], got 0",
        "bad.yaml:14: objects[0].mass_kg: must be > 0, got -1",
        "bad.yaml:15: objects[1].mesh: no such file",
        "bad.yaml:16: objects[2].name: 'duck' is used twice",
        "bad.yaml:18: objects[2].placement.position_m: must be three numbers",
        "bad.yaml:19: objects[2].units: must be one of auto, m, mm, cm, inch, got 'furlong'",
    ]
    for x in expected:
        assert x in msg, f"missing {x!r} in:\n{msg}"
    assert f"{len(expected)} mistakes" in msg
    # Not YAML at all, and not a mapping.
    with pytest.raises(ScriptError, match=r"bad2.yaml:5: not valid YAML"):
        load_script(write(tmp_path, "bad2.yaml", "name: x\nobjects:\n  - mesh: duck\n    mass_kg: 0.1\n   trial: 2\n"))
    with pytest.raises(ScriptError, match="a trial script is a YAML mapping"):
        load_script(write(tmp_path, "bad3.yaml", "- just\n- a list\n"))
    with pytest.raises(ScriptError, match="objects: must be a non-empty list"):
        load_script(write(tmp_path, "bad4.yaml", "name: x\n"))
    # The command says the same and exits 2 before starting anything.
    p = quadgrasp("trial", script, "--out", str(tmp_path / "runs"))
    assert p.returncode == 2 and "bad.yaml:14: objects[0].mass_kg" in p.stderr
    assert not (tmp_path / "runs").exists()


def _watch_sim_and_kill(stop, state, run, sig=signal.SIGKILL):
    """Send `sig` to the run's simulator as soon as its second trial starts holding (SIGKILL: it
    dies; SIGSTOP: it hangs, heartbeats and all): the first trial's record is written and the
    simulator announces the HOLD phase (execute_status). Triggered by the simulator's own phase
    message, not by its heartbeats, so it does not depend on how fast the machine runs a trial;
    the hold (60 s simulated) lasts long enough to be inside it."""
    path = os.path.join(run, "results.jsonl")
    lc = lcm.LCM()  # the private bus (LCM_DEFAULT_URL)
    sim_pid, holding = [], []

    def on_heartbeat(_channel, data):
        try:
            hb = qgbus.decode(heartbeat, data)
        except ValueError:
            return
        if hb.role == "sim":
            sim_pid[:] = [hb.pid]

    def on_status(_channel, data):
        try:
            st = qgbus.decode(execute_status, data)
        except ValueError:
            return
        if st.phase == execute_status.HOLD:
            holding.append(st.request_id)

    subs = [lc.subscribe(qgbus.channel("QG_HEARTBEAT"), on_heartbeat),
            lc.subscribe(qgbus.channel("QG_EXECUTE_STATUS"), on_status)]
    try:
        while not stop.is_set() and "killed" not in state:
            lc.handle_timeout(20)
            while holding and "killed" not in state:
                request = holding.pop(0)
                done = len(records(run)) if os.path.exists(path) else 0
                if done == 1 and sim_pid:
                    os.kill(sim_pid[0], sig)
                    state["killed"] = request
    finally:
        for sub in subs:
            lc.unsubscribe(sub)


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGSTOP], ids=["killed", "hung"])
def test_a_killed_or_hung_simulator_is_restarted_and_the_run_goes_on(tmp_path, sig):
    script = write(tmp_path, "kill.yaml", """
        name: kill
        trial: {grip_force_n: 10, hold_time_s: 60, max_sim_time_s: 100, disturb: none}
        select:
          - best: constriction
        objects:
          - mesh: pet_bottle_2
            trial: {repeats: 3}
        """)
    stop, state = threading.Event(), {}
    run = str(tmp_path / "run")
    th = threading.Thread(target=_watch_sim_and_kill, args=(stop, state, run, sig), daemon=True)
    th.start()
    try:
        p = quadgrasp("trial", script, "--run", run)
    finally:
        stop.set()
        th.join(5)
    assert "killed" in state, "the simulator's second trial was never seen holding"
    res = records(run)
    assert [r["key"] for r in res] == ["pet_bottle_2/best-constriction/r0", "pet_bottle_2/best-constriction/r1",
                                      "pet_bottle_2/best-constriction/r2"], res
    assert res[0]["status"] == "OK" and res[0]["held"]
    assert res[1]["status"] == "ORCHESTRATOR_EXECUTOR_LOST" and not res[1]["held"], res[1]
    assert "restarted" in res[1]["failure_message"]
    assert res[2]["status"] == "OK" and res[2]["held"], res[2]
    assert res[2]["executor"] == res[0]["executor"]  # the same instance id, a new process
    meta = json.load(open(os.path.join(run, "run.json")))
    assert any(e["role"] == "sim" and "restarted" in e["what"] for e in meta["events"]), meta["events"]
    assert os.path.isfile(os.path.join(run, "logs", "sim.2.log"))
    assert p.returncode == 0, p.stdout + p.stderr


def test_resume_after_an_interrupted_run_skips_what_finished(tmp_path):
    script = write(tmp_path, "res.yaml", """
        name: res
        trial: {grip_force_n: 10, hold_time_s: 0.5, disturb: none}
        select:
          - best: convex
        objects:
          - mesh: duck
            trial: {repeats: 4}
        """)
    run = str(tmp_path / "run")
    proc = subprocess.Popen([PY, "-m", "qgorch.cli", "trial", script, "--run", run], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    path = os.path.join(run, "results.jsonl")
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (os.path.exists(path) and len(records(run)) >= 1):
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=60)
    first = records(run)
    assert 1 <= len(first) < 4, out
    assert proc.returncode != 0 and "--resume" in out, out
    meta1 = json.load(open(os.path.join(run, "run.json")))
    logs1 = {f: open(os.path.join(run, "logs", f)).read() for f in os.listdir(os.path.join(run, "logs"))}
    bus1 = open(os.path.join(run, "bus.lcmlog"), "rb").read()
    p = quadgrasp("trial", script, "--run", run, "--resume")
    assert p.returncode == 0, p.stdout + p.stderr
    # --resume appends (issue 17 item 5): the first part's record, logs and bus log are intact.
    meta = json.load(open(os.path.join(run, "run.json")))
    assert [x["part"] for x in meta["parts"]] == [1, 2], meta
    assert meta["parts"][0]["interrupted"] and not meta["parts"][1]["interrupted"], meta["parts"]
    assert meta["parts"][0]["started"] == meta1["parts"][0]["started"] == meta["started"]
    assert "--resume" not in meta["parts"][0]["command"] and "--resume" in meta["parts"][1]["command"]
    assert meta["resumed"] and meta["parts"][1]["bus_log"] == "bus.2.lcmlog"
    for f, text in logs1.items():
        assert open(os.path.join(run, "logs", f)).read() == text, f
    assert os.path.isfile(os.path.join(run, "logs", "planner.p2.log"))
    assert open(os.path.join(run, "bus.lcmlog"), "rb").read() == bus1
    assert os.path.getsize(os.path.join(run, "bus.2.lcmlog")) > 1000
    res = records(run)
    keys = [r["key"] for r in res]
    assert sorted(keys) == [f"duck/best-convex/r{i}" for i in range(4)], keys
    assert len(set(keys)) == 4
    assert res[:len(first)] == first  # what finished before is kept as it was
    assert p.stdout.count("done in an earlier run") == len(first)


def test_the_fake_driver_replaces_the_simulator(tmp_path):
    script = write(tmp_path, "fake.yaml", """
        name: fake
        trial: {grip_force_n: 10, hold_time_s: 1}
        objects:
          - mesh: pet_bottle_2
        """)
    run = str(tmp_path / "run")
    driver = f"{PY} {os.path.join(REPO, 'tests', 'python', 'fake_driver.py')} --heartbeat-period 0.2"
    p = quadgrasp("trial", script, "--run", run, "--executor", driver)
    assert p.returncode == 0, p.stdout + p.stderr
    res = records(run)
    assert len(res) == 2
    for r in res:
        assert r["status"] == "OK" and r["held"], r
        assert "fake trial" in r["message"] and r["executor"].startswith("qg-sim-")
        assert os.path.isfile(os.path.join(run, r["images"]["LIFT"]))


def test_up_status_join_down(tmp_path):
    """`up` leaves a planner and a simulator running on a bus of their own; `status` lists
    them; `trial --join` runs on them (meshes sent inline); `down` stops them."""
    state = str(tmp_path / "state")
    up = quadgrasp("up", "--state-dir", state, timeout=120)
    assert up.returncode == 0, up.stdout + up.stderr
    try:
        st = quadgrasp("status", "--state-dir", state, timeout=60)
        assert st.returncode == 0, st.stdout + st.stderr
        roles = [line.split()[0] for line in st.stdout.splitlines()[1:] if line.strip()]
        assert roles == ["planner", "sim"], st.stdout
        script = write(tmp_path, "join.yaml", """
            name: join
            trial: {grip_force_n: 10, hold_time_s: 0.5, disturb: none}
            select: [{best: convex}]
            objects:
              - mesh: duck
            """)
        run = str(tmp_path / "run")
        p = quadgrasp("trial", script, "--join", "--state-dir", state, "--run", run)
        assert p.returncode == 0, p.stdout + p.stderr
        res = records(run)
        assert len(res) == 1 and res[0]["status"] == "OK" and res[0]["held"], res
        assert res[0]["executor"].startswith("qg-sim-up-")
    finally:
        down = quadgrasp("down", "--state-dir", state, timeout=60)
    assert down.returncode == 0, down.stdout + down.stderr
    # Nothing up any more: inside this test's own private bus, status listens there and hears
    # nobody (outside a private bus it would say "nothing is up").
    gone = quadgrasp("status", "--state-dir", state, timeout=30)
    assert gone.returncode == 1 and "no process heard" in gone.stdout, gone.stdout + gone.stderr
    assert not os.path.exists(os.path.join(state, "up.json"))


def test_joining_a_bus_with_lcm_url_starts_nothing(tmp_path):
    """A planner and a simulator already on the bus (started here, as on a robot); the command
    joins with --lcm-url, starts no process of its own and sends the meshes inline."""
    url = os.environ["LCM_DEFAULT_URL"]
    from qgorch import paths
    logs = open(tmp_path / "procs.log", "w")
    procs = [subprocess.Popen([paths.planner_exe(), "--instance-id", "robot-planner", "--allow-network"],
                              stdout=logs, stderr=subprocess.STDOUT),
             subprocess.Popen([paths.sim_exe(), "--instance-id", "robot-sim", "--allow-network"],
                              stdout=logs, stderr=subprocess.STDOUT)]
    try:
        script = write(tmp_path, "join.yaml", """
            name: joined
            trial: {grip_force_n: 10, hold_time_s: 0.5, disturb: none}
            select: [{best: constriction}]
            objects:
              - mesh: duck
            """)
        run = str(tmp_path / "run")
        p = quadgrasp("trial", script, "--lcm-url", url, "--run", run, env=dict(os.environ, QG_ALLOW_NETWORK="1"))
        assert p.returncode == 0, p.stdout + p.stderr
        res = records(run)
        assert len(res) == 1 and res[0]["status"] == "OK" and res[0]["held"], res
        assert res[0]["executor"] == "robot-sim"
        meta = json.load(open(os.path.join(run, "run.json")))
        assert "processes" not in meta and meta["bus"] == url
        assert not os.path.exists(os.path.join(run, "logs"))  # no process of its own
    finally:
        for q in procs:
            q.terminate()
            q.wait(20)


def test_a_hung_planner_is_restarted_and_the_object_planned(tmp_path):
    """The planner stops (SIGSTOP) after the first object: the next load/plan gives up on it
    when its heartbeats stop, the planner is restarted and the object planned."""
    script = write(tmp_path, "hang.yaml", """
        name: hang
        trial: {grip_force_n: 10, hold_time_s: 0.5, disturb: none}
        select: [{best: convex}]
        objects:
          - mesh: duck
          - mesh: cat
        """)
    run = str(tmp_path / "run")
    stop, state = threading.Event(), {}

    def watch():
        with PlannerClient(resend_s=1.0) as c:
            path = os.path.join(run, "plans.jsonl")
            while not stop.is_set() and "stopped" not in state:
                if os.path.exists(path) and len(records(run, "plans.jsonl")) >= 1:
                    for _t, hb in list(c.heartbeats.values()):
                        if hb.role == "planner":
                            os.kill(hb.pid, signal.SIGSTOP)
                            state["stopped"] = hb.pid
                            break
                time.sleep(0.02)
    th = threading.Thread(target=watch, daemon=True)
    th.start()
    try:
        p = quadgrasp("trial", script, "--run", run, timeout=300)
    finally:
        stop.set()
        th.join(5)
        if "stopped" in state:
            try:
                os.kill(state["stopped"], signal.SIGKILL)
            except OSError:
                pass
    assert "stopped" in state
    assert p.returncode == 0, p.stdout + p.stderr
    plans = records(run, "plans.jsonl")
    assert [x["object"] for x in plans] == ["duck", "cat"] and all(x["status"] == "OK" for x in plans), plans
    assert "planner_restarted" in plans[1] and "no heartbeat" in plans[1]["planner_restarted"]
    assert all(r["status"] == "OK" for r in records(run))
    meta = json.load(open(os.path.join(run, "run.json")))
    assert any(e["role"] == "planner" and "restarted" in e["what"] for e in meta["events"]), meta["events"]


def test_plan_takes_bundled_names_with_their_manifests(tmp_path):
    """`quadgrasp plan real/NAME`: the suite's manifest gives the scale and up axis (sent in the
    object_load), the planner gives the manifest mass itself; a file no manifest lists with
    --units auto prints the scale the planner chose."""
    r = quadgrasp("plan", "real/medicoscopia_bottle", "--top", "3", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    assert "real_medicoscopia_bottle: scale 0.01, up y from models/real/manifest.json" in r.stdout, r.stdout
    assert "mass 0.08 kg from the manifest" in r.stdout and "y up (given) turned to z, stood on z = 0" in r.stdout
    assert os.path.exists(tmp_path / "real_medicoscopia_bottle_sheet.png")
    # --candidates paper: the paper's fixed patterns only, fewer candidates than the search's.
    generated = lambda out: int(re.search(r"(\d+) candidates generated", out).group(1))
    paper = quadgrasp("plan", "real/medicoscopia_bottle", "--candidates", "paper", "--top", "1", "--out",
                      str(tmp_path))
    assert paper.returncode == 0, paper.stderr
    assert 0 < generated(paper.stdout) < generated(r.stdout), (paper.stdout, r.stdout)
    copy = tmp_path / "bottle_cm.obj"
    with open(os.path.join(REPO, "models", "real", "medicoscopia_bottle.obj"), "rb") as f:
        copy.write_bytes(f.read())
    r = quadgrasp("plan", str(copy), "--up", "y", "--top", "1", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    assert "bottle_cm: --units auto chose scale 0.01 (guessed from the size)" in r.stdout, r.stdout
    r = quadgrasp("plan", "real/nonesuch", "--out", str(tmp_path))
    assert r.returncode == 2 and "no such mesh file or bundled object: real/nonesuch (bundled: " in r.stderr
    assert "real/vase2" in r.stderr


def test_demo_on_two_objects_and_report_rewrites_its_page(tmp_path):
    """`quadgrasp demo` (the bundled demo.yaml) on two of its objects, then `quadgrasp report`
    on the run folder (issue 16 item 7)."""
    from qgorch.script import load_script
    demo = load_script(os.path.join(REPO, "orchestrator", "qgorch", "data", "demo.yaml"))
    assert [o.name for o in demo.objects] == ["bowl", "pet_bottle_1", "duck", "teapot", "cat", "pet_bottle_2",
                                             "tokkuri", "salt_shaker", "squeeze_bottle"]
    bad = quadgrasp("demo", "--objects", "duck,nonesuch", "--run", str(tmp_path / "bad"))
    assert bad.returncode == 2 and "nonesuch not in the script" in bad.stderr, bad.stderr
    run = str(tmp_path / "run")
    p = quadgrasp("demo", "--objects", "duck,tokkuri", "--run", run)
    assert p.returncode == 0, p.stdout + p.stderr
    res = records(run)
    assert [r["key"].split("/")[0] for r in res] == ["duck", "duck", "tokkuri", "tokkuri"], res
    for r in res:
        assert r["status"] == "OK" and r["held"], r  # the demo's 10 N grasps of both hold (docs/sim.md)
        assert r["torque_sustained_nm"] > 0.01, r
    assert "4 trials" in p.stdout
    page = os.path.join(run, "report.html")
    assert os.path.isfile(page)
    os.remove(page)
    rep = quadgrasp("report", run)
    assert rep.returncode == 0, rep.stdout + rep.stderr
    assert os.path.isfile(page) and "4 trials" in rep.stdout, rep.stdout
    assert "tokkuri" in open(page).read()
    nothing = quadgrasp("report", str(tmp_path))
    assert nothing.returncode == 2 and "not a run folder" in nothing.stderr, nothing.stderr


def test_top_k_runs_the_plans_first_k_of_a_kind(tmp_path):
    """`select: top: k` on a bundled object's real plan (issue 16 item 7): the k best-ranked
    candidates of the kinds asked, in rank order, each executed once."""
    script = write(tmp_path, "top.yaml", """
        name: top
        trial: {grip_force_n: 10, hold_time_s: 0.3, disturb: none}
        select:
          - top: 3
            types: [ellipsoid, cylinder]
        objects:
          - mesh: pet_bottle_2
        """)
    run = str(tmp_path / "run")
    p = quadgrasp("trial", script, "--run", run)
    assert p.returncode == 0, p.stdout + p.stderr
    res = records(run)
    assert len(res) == 3, res
    ranks = [r["rank"] for r in res]
    assert ranks == sorted(ranks) and len(set(r["candidate_id"] for r in res)) == 3, res
    assert all(r["surface"] in ("ellipsoid", "cylinder") and r["status"] == "OK" for r in res), res
    # They are the plan's first three of those kinds: ask the planner for the same plan.
    plan = records(run, "plans.jsonl")[0]
    assert plan["status"] == "OK" and plan["valid"] >= 3
    assert res[0]["candidate_id"] == plan["best_convex"]["candidate_id"] or \
        plan["best_convex"]["surface"] not in ("ellipsoid", "cylinder"), (res[0], plan["best_convex"])


def _children(pid):
    """Pids whose parent is pid (from /proc)."""
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
                if int(fields[1]) == pid:
                    out.append(int(d))
            except (OSError, IndexError, ValueError):
                pass
    return out


def _alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_kill9_of_the_orchestrator_leaves_no_process_behind(tmp_path):
    """The run's planner, simulator and logger die with `quadgrasp trial` even when it is killed
    with SIGKILL (PR_SET_PDEATHSIG; issue 17 item 6)."""
    script = write(tmp_path, "long.yaml", """
        name: long
        trial: {grip_force_n: 10, hold_time_s: 60, max_sim_time_s: 100, disturb: none}
        select:
          - best: constriction
        objects:
          - mesh: pet_bottle_2
        """)
    run = str(tmp_path / "run")
    p = subprocess.Popen([PY, "-m", "qgorch.cli", "trial", script, "--run", run, "-q"], cwd=REPO,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        kids = []
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not os.path.exists(os.path.join(run, "plans.jsonl")):
            time.sleep(0.2)
        kids = _children(p.pid)
        assert len(kids) >= 3, kids  # planner, simulator, logger
        p.kill()
        p.wait(10)
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline and any(_alive(k) for k in kids):
            time.sleep(0.1)
        assert not [k for k in kids if _alive(k)], [open(f"/proc/{k}/cmdline").read() for k in kids if _alive(k)]
    finally:
        if p.poll() is None:
            p.kill()
