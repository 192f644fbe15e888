"""The simulator daemon on the private bus (run through scripts/privbus; CTest sim_bus).

- a planned tokkuri constriction grasp executed through the Python client: one trial_result,
  the phases in order, the echoed ids, the arm_state stream, four PNG snapshots;
- the same trial twice gives the same numbers; an object kept by id; an unknown id;
- bad and hostile input, each answered by one error result while the daemon keeps answering;
- an unreachable placement (a trial that ran: status OK, REASON_UNREACHABLE);
- a second request while one runs: queued (default queue) or refused (--queue 1);
- repeats answered from the stored result, the same id with other content ERROR_DUPLICATE;
- kill -9 during a trial: the client raises ExecutorLost quickly; a restarted sim serves;
- SIGTERM with one running and one queued: both ERROR_CANCELLED, exit 0;
- the multicast guard (exit 2 in a namespace with an interface besides lo).
"""
import io
import math
import os
import signal
import subprocess
import sys
import threading
import time

import pytest

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(REPO, "orchestrator"))

import lcm  # noqa: E402
import numpy as np  # noqa: E402
import quadgrasp  # noqa: E402
import qgbus  # noqa: E402
import bus_procs  # noqa: E402
from bus_procs import Daemon, planner_exe, sim_exe  # noqa: E402
from qgorch.client import PHASES, ExecutorLost, BusTimeout, PlannerClient, settings  # noqa: E402

MODELS = os.path.join(REPO, "models")
S = quadgrasp.status
ES = quadgrasp.execute_status
TR = quadgrasp.trial_result
FAST = dict(error_levels_m=[1e-3])  # one clustering level: quicker plans in tests
TOKKURI = dict(uri="objects/tokkuri.ply", mass_kg=0.268)
PLANNER_ID = "qgtest-planner"
SIM_ID = "qgtest-sim"
RUN_PHASES = ["QUEUED", "PLANNING_PATH", "PRE_GRASP", "APPROACH", "CLOSE", "LIFT", "HOLD",
              "DISTURB", "DONE"]


def require_privbus():
    bus_procs.require_privbus("test_sim_bus.py")


def Sim(instance_id, *args):
    return Daemon.of(sim_exe(), instance_id, "--heartbeat-period", "0.2", *args)


class Raw:
    """Publishes raw bytes; collects every trial_result, execute_status and heartbeat."""

    def __init__(self):
        self.lc = lcm.LCM()
        self.lock = threading.Lock()
        self.results, self.statuses = [], []
        self.beats = {}  # instance_id -> [(receive time, heartbeat)]
        self.lc.subscribe("QG_TRIAL_RESULT", self._handler(quadgrasp.trial_result, self.results))
        self.lc.subscribe("QG_EXECUTE_STATUS", self._handler(quadgrasp.execute_status, self.statuses))
        self.lc.subscribe("QG_HEARTBEAT", self._on_beat)
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._loop, daemon=True)
        self.thread.start()
        time.sleep(0.1)  # let the subscriptions settle

    def _handler(self, cls, into):
        def h(_ch, data):
            msg = qgbus.decode(cls, data)  # every reply decodes strictly
            with self.lock:
                into.append(msg)
        return h

    def _on_beat(self, _ch, data):
        hb = qgbus.decode(quadgrasp.heartbeat, data)
        with self.lock:
            self.beats.setdefault(hb.instance_id, []).append((time.monotonic(), hb))

    def _loop(self):
        while not self.stop.is_set():
            self.lc.handle_timeout(50)

    def results_for(self, rid, sender=None):
        with self.lock:
            return [r for r in self.results if r.request_id == rid and (sender is None or r.sender == sender)]

    def statuses_for(self, rid, sender=None):
        with self.lock:
            return [s for s in self.statuses if s.request_id == rid and (sender is None or s.sender == sender)]

    def send(self, data, rid=None, sender="raw", timeout=10.0, channel="QG_EXECUTE_REQUEST"):
        """Publishes data; with rid, waits for the new trial_result(s) of (sender, rid)."""
        before = len(self.results_for(rid, sender)) if rid is not None else 0
        self.lc.publish(channel, data)
        if rid is None:
            return []
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if len(self.results_for(rid, sender)) > before:
                time.sleep(0.3)  # a second reply would be a bug: give it the chance to show
                return self.results_for(rid, sender)[before:]
            time.sleep(0.02)
        return []

    def heartbeat(self, iid, after=None, timeout=5.0):
        """The first heartbeat of iid received after `after` (monotonic time; default now)."""
        after = time.monotonic() if after is None else after
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                got = [hb for t, hb in self.beats.get(iid, []) if t > after]
            if got:
                return got[0]
            time.sleep(0.02)
        raise AssertionError(f"no heartbeat from {iid} within {timeout} s")

    def close(self):
        self.stop.set()
        self.thread.join(2)


@pytest.fixture(scope="module")
def planner():
    require_privbus()
    d = Daemon.of(planner_exe(), PLANNER_ID, "--heartbeat-period", "0.2")
    yield d
    rc = d.stop()
    assert rc == 0, d.text()


@pytest.fixture(scope="module")
def planned(planner):
    """(best constriction candidate of tokkuri, the settings it was planned with)."""
    with PlannerClient(target=PLANNER_ID, resend_s=1.0) as c:
        c.wait_for_planner(timeout=15, instance_id=PLANNER_ID)
        st = c.load("tokkuri", uri="objects/tokkuri.ply")
        assert st.status == S.OK and st.closed, st.message
        sm = settings(**FAST)
        plan = c.plan("tokkuri", sm)
    assert plan.status == S.OK and plan.num_valid > 0, plan.message
    narrow = [x for x in plan.candidates if x.surface_type in (quadgrasp.grasp_candidate.HYPERBOLOID,
                                                              quadgrasp.grasp_candidate.CONSTRICTION)]
    assert narrow, f"no constriction candidate for tokkuri: {[x.surface_type for x in plan.candidates]}"
    best = min(narrow, key=lambda x: x.rank)
    assert best.reachable and best.status == quadgrasp.grasp_candidate.VALID
    return best, sm


@pytest.fixture(scope="module")
def sim():
    require_privbus()
    d = Sim(SIM_ID)
    yield d
    rc = d.stop()
    assert rc == 0, d.text()


def sim_client(iid):
    c = PlannerClient(target=iid, resend_s=1.0)
    c.wait_for_executor(timeout=15, instance_id=iid)
    return c


@pytest.fixture
def client(sim):
    c = sim_client(SIM_ID)
    yield c
    c.close()


@pytest.fixture
def raw():
    r = Raw()
    yield r
    r.close()


def copy_candidate(c, **fields):
    out = quadgrasp.grasp_candidate.decode(c.encode())
    for k, v in fields.items():
        setattr(out, k, v)
    return out


def tokkuri(client, planned, **kw):
    cand, sm = planned
    args = dict(TOKKURI, settings_msg=sm)
    args.update(kw)
    return client.execute("tokkuri", args.pop("candidate", cand), **args)


def request_msg(rid, planned, sender="raw", target=SIM_ID, **fields):
    """An execute_request of the tokkuri candidate, built by hand (for raw publishing)."""
    cand, sm = planned
    r = quadgrasp.execute_request()
    r.utime = int(time.time() * 1e6)
    r.request_id, r.sender, r.target = rid, sender, target
    r.object_id, r.uri, r.mass_kg = "tokkuri", TOKKURI["uri"], TOKKURI["mass_kg"]
    r.disturb_kind = quadgrasp.execute_request.DISTURB_TORQUE  # as the client's default
    r.settings = sm
    r.candidate = cand
    for k, v in fields.items():
        setattr(r, k, v)
    return r


def decode_png(data):
    from PIL import Image
    im = Image.open(io.BytesIO(bytes(data)))
    assert im.format == "PNG"
    return np.asarray(im.convert("RGB")).astype(int)


def check_echo(msg, rid, sender, cand_id, object_id="tokkuri", responder=SIM_ID):
    assert (msg.request_id, msg.sender, msg.responder) == (rid, sender, responder), \
        (type(msg).__name__, msg.request_id, msg.sender, msg.responder)
    if hasattr(msg, "candidate_id"):
        assert msg.candidate_id == cand_id and msg.object_id == object_id, (msg.candidate_id, msg.object_id)


# --------------------------------------------------------------------------------------------
def test_happy_path_planned_constriction_grasp(planned, client, raw):
    cand, sm = planned
    size = (640, 480)
    trial = tokkuri(client, planned, snapshot_phases=("APPROACH", "LIFT", "HOLD", "DONE"),
                    snapshot_size=size, keep_arm_states=True)
    rid = trial.request_id
    time.sleep(0.3)
    results = raw.results_for(rid, client.sender)
    assert len(results) == 1, f"expected exactly one trial_result, got {len(results)}"
    r = trial.result
    assert r.status == S.OK, r.message
    check_echo(r, rid, client.sender, cand.candidate_id)
    assert r.held and not r.dropped and r.failure_reason == TR.REASON_NONE, (r.message, r.failure_message)
    # The torque it sustains is what the plan predicts for the grip it got, mu sum(e_n) x grip,
    # within 40 % (the creased neck at 2 mm: about 10 N and 0.06 N*m).
    predicted = cand.mu_sum_e_n_m * r.grip_force_n
    assert 0.6 * predicted < r.max_torque_sustained_nm < 1.4 * predicted, (predicted, r.message)
    assert r.contact_count > 0 and r.grip_force_n > 0 and r.sim_time_s > 0 and r.wall_time_s > 0
    assert r.phase_reached == ES.DONE
    assert "mesh from objects/tokkuri.ply" in r.message

    # Progress: every phase once, in order, each message echoing the request.
    assert trial.phases == RUN_PHASES, trial.phases
    for st in trial.statuses:
        check_echo(st, rid, client.sender, cand.candidate_id)
        assert st.status == S.OK, st.message
    prog = [st.progress for st in trial.statuses]
    assert prog == sorted(prog) and prog[-1] == 1.0, prog
    assert len(raw.statuses_for(rid, client.sender)) == len(RUN_PHASES)

    # The arm_state stream: about 50 Hz of simulated time, monotonic, unit quaternions, the
    # fingers pressing while holding.
    arms = trial.arm_states
    expect = r.sim_time_s * 50
    assert 0.8 * expect <= len(arms) <= 1.2 * expect, (len(arms), r.sim_time_s)
    for a in arms:
        check_echo(a, rid, client.sender, cand.candidate_id)
        assert abs(math.sqrt(sum(x * x for x in a.gripper_quaternion)) - 1) < 1e-6, a.gripper_quaternion
        assert a.object_pose_valid
        assert abs(math.sqrt(sum(x * x for x in a.object_quaternion)) - 1) < 1e-6, a.object_quaternion
        assert all(math.isfinite(x) for x in list(a.joint_position_rad) + list(a.finger_force_n))
    t = [a.sim_time_s for a in arms]
    assert all(b >= a for a, b in zip(t, t[1:])), "arm_state sim_time_s goes backwards"
    assert t[0] <= 0.1 and abs(t[-1] - r.sim_time_s) < 0.05, (t[0], t[-1], r.sim_time_s)
    ph = [a.phase for a in arms]
    assert ph == sorted(ph), "arm_state phases out of order"
    hold = [a for a in arms if a.phase == ES.HOLD]
    assert len(hold) > 10, len(hold)
    assert all(a.finger_force_n[0] > 0 and a.finger_force_n[1] > 0 for a in hold), \
        min(min(a.finger_force_n) for a in hold)

    # The pictures: four PNGs of the requested width (a caption strip under the view of the
    # requested height), phases right; the object and both pads visible when lifting.
    snaps = trial.snapshots
    assert [s.phase for s in snaps] == ["APPROACH", "LIFT", "HOLD", "DONE"], [s.phase for s in snaps]
    images = {}
    for s in snaps:
        check_echo(s, rid, client.sender, cand.candidate_id)
        assert s.status == S.OK and s.format == "png" and s.size == len(s.data) > 1000, s.message
        img = decode_png(s.data)
        assert img.shape[1] == s.width == size[0], (img.shape, s.width)
        assert img.shape[0] == s.height >= size[1], (img.shape, s.height)
        assert s.phase in s.caption and s.sim_time_s >= 0
        images[s.phase] = img
    times = [s.sim_time_s for s in snaps]
    assert times == sorted(times) and times[-1] == pytest.approx(r.sim_time_s, abs=0.05), times
    view = images["LIFT"][: size[1]]
    red, green, blue = view[..., 0], view[..., 1], view[..., 2]
    # The object is light grey (shaded 100..240; the gripper's housing is darker than 90, the
    # background white): at least 0.5 % of the view, though the gripper hides part of it.
    grey = (abs(red - green) < 14) & (abs(green - blue) < 14) & (red > 100) & (red < 240)
    pad0 = (red > 150) & (green < 90) & (blue < 90)
    pad1 = (blue > 150) & (red < 90) & (green < 140)
    assert grey.sum() > 0.005 * size[0] * size[1], f"object not visible ({grey.sum()} light grey px)"
    assert pad0.sum() >= 8 and pad1.sum() >= 8, f"pads not visible ({pad0.sum()} red, {pad1.sum()} blue px)"


def test_determinism(planned, client):
    fields = ("held", "dropped", "max_torque_sustained_nm", "slip_mm", "slip_deg", "contact_count",
              "grip_force_n", "sim_time_s", "phase_reached", "failure_reason")
    a = tokkuri(client, planned).result
    b = tokkuri(client, planned).result
    assert a.request_id != b.request_id
    assert a.status == b.status == S.OK
    got = [(f, getattr(a, f), getattr(b, f)) for f in fields]
    assert all(x == y for _f, x, y in got), [g for g in got if g[1] != g[2]]


def test_object_by_id(planned, client):
    first = tokkuri(client, planned).result
    assert first.status == S.OK and "mesh from objects/tokkuri.ply" in first.message
    cand, sm = planned
    again = client.execute("tokkuri", cand, settings_msg=sm, mass_kg=0.268)  # no uri, no mesh
    r = again.result
    assert r.status == S.OK and "kept" in r.message, r.message
    assert r.held == first.held and r.max_torque_sustained_nm == first.max_torque_sustained_nm
    unknown = client.execute("never_sent", cand, settings_msg=sm, mass_kg=0.268, check=False)
    u = unknown.result
    assert u.status == S.ERROR_NOT_FOUND and "never_sent" in u.message, u.message
    assert u.failure_reason == TR.REASON_ERROR and not u.held
    assert client.executors()[SIM_ID].objects_loaded >= 1


def open_box():
    """A 5 cm cube with its top face missing."""
    v = np.array([[x, y, z] for z in (0.0, 0.05) for y in (0.0, 0.05) for x in (0.0, 0.05)])
    quads = [(0, 4, 6, 2), (1, 3, 7, 5), (0, 1, 5, 4), (2, 6, 7, 3), (0, 2, 3, 1)]  # no (4, 5, 7, 6)
    t = [tri for q in quads for tri in ((q[0], q[1], q[2]), (q[0], q[2], q[3]))]
    return v, np.array(t)


def test_bad_input_each_answered_once_and_the_sim_stays_up(planned, sim, client, raw):
    cand, sm = planned
    before = raw.heartbeat(SIM_ID)
    nan_pos = copy_candidate(cand, position_m=[cand.position_m[0], math.nan, cand.position_m[2]])
    long_q = copy_candidate(cand, quaternion=[1.3 * x for x in cand.quaternion])
    wide = copy_candidate(cand, opening_m=0.2)
    sheet_v = np.array([[0.0, 0.0, 0.0], [0.05, 0.0, 0.0], [0.05, 0.05, 0.0], [0.0, 0.05, 0.0]])
    sheet_t = np.array([[0, 1, 2], [0, 2, 3]])
    cases = [  # (label, execute() arguments, status, words the message must contain)
        ("nan", dict(candidate=nan_pos), S.ERROR_BAD_REQUEST, ("candidate.position_m", "not finite")),
        ("quat", dict(candidate=long_q), S.ERROR_BAD_REQUEST, ("candidate.quaternion", "unit quaternion")),
        ("wide", dict(candidate=wide), S.ERROR_BAD_REQUEST, ("opening_m", "stroke")),
        ("flat", dict(uri="", vertices=sheet_v, triangles=sheet_t), S.ERROR_MESH,
         ("cannot be simulated", "span no volume")),
        ("forbidden", dict(uri="../../../../etc/passwd"), S.ERROR_FORBIDDEN, ("outside the model roots",)),
        ("forbidden2", dict(uri="file:///etc/passwd"), S.ERROR_FORBIDDEN, ("/etc/passwd",)),
        ("missing", dict(uri="objects/no_such_object.ply"), S.ERROR_NOT_FOUND, ("no_such_object.ply",)),
        ("disturb", dict(disturb=9), S.ERROR_BAD_REQUEST, ("disturb_kind",)),
        ("grip", dict(grip_force_n=500.0), S.ERROR_BAD_REQUEST, ("grip_force_n", "100")),
    ]
    errors = 0
    for label, kw, status, words in cases:
        trial = tokkuri(client, planned, check=False, **kw)
        r = trial.result
        assert r.status == status, (label, qgbus.status_name(r.status), r.message)
        assert all(w in r.message for w in words), (label, r.message)
        check_echo(r, trial.request_id, client.sender, kw.get("candidate", cand).candidate_id)
        assert r.failure_reason == TR.REASON_ERROR and not r.held and r.phase_reached == ES.FAILED, label
        assert trial.phases == ["QUEUED", "FAILED"], (label, trial.phases)
        assert trial.statuses[-1].status == status and trial.statuses[-1].message == r.message
        time.sleep(0.1)
        assert len(raw.results_for(trial.request_id, client.sender)) == 1, label
        errors += 1

    # Raw bytes: garbage, a truncated request (its request_id readable, then cut short), one cut
    # before its request_id, a message of another type, an empty request_id.
    raw.send(b"\x01\x02\x03")
    raw.send(b"\xff" * 64)
    full = request_msg("bad-trunc", planned).encode()
    got = raw.send(full[: len(full) - 7], "bad-trunc")
    assert len(got) == 1, f"truncated request: {len(got)} results"
    assert got[0].status == S.ERROR_BAD_REQUEST and "truncated" in got[0].message, got[0].message
    check_echo(got[0], "bad-trunc", "raw", 0, object_id="")
    raw.send(full[:20])  # cut inside the request_id: unreadable, so ignored (and logged)
    pr = quadgrasp.plan_request()
    pr.request_id, pr.sender, pr.target, pr.object_id = "bad-type", "raw", SIM_ID, "tokkuri"
    got = raw.send(pr.encode(), "bad-type")
    assert len(got) == 1 and got[0].status == S.ERROR_BAD_REQUEST and "wrong fingerprint" in got[0].message, \
        [(g.status, g.message) for g in got]
    got = raw.send(request_msg("", planned, sender="raw-empty").encode(), "", sender="raw-empty")
    assert len(got) == 1 and got[0].status == S.ERROR_BAD_REQUEST and "request_id" in got[0].message, \
        [(g.status, g.message) for g in got]
    errors += 3
    time.sleep(0.3)

    # Still up and answering: a heartbeat counting the failures, then a good trial.
    assert sim.alive(), sim.text()
    after = raw.heartbeat(SIM_ID)
    assert after.pid == before.pid
    assert after.requests_failed - before.requests_failed == errors, (before.requests_failed, after.requests_failed)
    assert "ignored an unreadable execute request" in sim.text()
    good = tokkuri(client, planned).result
    assert good.status == S.OK and good.held, good.message


def test_unreachable_placement(planned, client):
    trial = tokkuri(client, planned, placement=((3.0, 0.0, 0.1), (1.0, 0.0, 0.0, 0.0)))
    r = trial.result
    assert r.status == S.OK, r.message  # the trial ran; the grasp could not
    assert r.failure_reason == TR.REASON_UNREACHABLE, (trial.reason, r.failure_message)
    assert not r.held and "reach" in r.failure_message, r.failure_message
    assert trial.phases[0] == "QUEUED" and trial.phases[-1] == "FAILED", trial.phases
    assert "DONE" not in trial.phases and "CLOSE" not in trial.phases
    assert trial.statuses[-1].status == S.OK


def test_second_request_is_queued(planned, sim):
    """Two executes at once from two clients: one starts, the other is queued behind it;
    both get their own result. (The trials hold 60 s simulated, 0.7 s of wall time on a fast
    day: the second request, however late its thread, arrives while the first still runs.)"""
    clients = [sim_client(SIM_ID), sim_client(SIM_ID)]
    try:
        barrier = threading.Barrier(2)
        out = [None, None]

        def run(i):
            barrier.wait()
            out[i] = tokkuri(clients[i], planned, hold_time_s=60, max_sim_time_s=90, timeout=60, check=False)

        threads = [threading.Thread(target=run, args=(i,)) for i in range(2)]
        for th in threads:
            th.start()
        for th in threads:
            th.join(150)
        assert not any(th.is_alive() for th in threads), "an execute hung"
        for t in out:
            assert t.result.status == S.OK and t.result.held, t.result.message
            assert t.result.request_id == t.request_id
            assert t.phases == RUN_PHASES, t.phases
        first_msgs = [t.statuses[0].message for t in out]
        started = [i for i in range(2) if first_msgs[i].startswith("accepted")]
        assert len(started) == 1, f"expected one started and one queued: {first_msgs}"
        a, b = out[started[0]], out[1 - started[0]]
        q = b.statuses[0]
        assert q.phase == ES.QUEUED and "queued" in q.message and a.request_id in q.message, q.message
        assert b.result.utime > a.result.utime and b.statuses[1].utime >= a.result.utime
    finally:
        for c in clients:
            c.close()


def test_requests_back_to_back_are_queued_in_order(planned, sim, raw):
    """Three requests published back to back (the second often arrives before the worker has
    taken the first off the queue): the first starts, the others are queued behind it, in
    order, and run in that order."""
    for k in range(3):
        ids = [f"b2b-{k}-{i}" for i in range(3)]
        for rid in ids:
            raw.lc.publish("QG_EXECUTE_REQUEST", request_msg(rid, planned, hold_time_s=0.5).encode())
        deadline = time.monotonic() + 30
        while not all(raw.results_for(rid, "raw") for rid in ids):
            assert time.monotonic() < deadline, "not every request was answered"
            time.sleep(0.02)
        time.sleep(0.2)
        first = [raw.statuses_for(rid, "raw")[0] for rid in ids]
        assert [f.phase for f in first] == [ES.QUEUED] * 3
        assert first[0].message == "accepted: starting now", first[0].message
        for pos in (1, 2):
            assert first[pos].message == f'queued: position {pos} behind the running request "{ids[0]}"', \
                (pos, first[pos].message)
        results = [raw.results_for(rid, "raw") for rid in ids]
        assert all(len(r) == 1 and r[0].status == S.OK for r in results), [[x.message for x in r] for r in results]
        assert results[0][0].utime < results[1][0].utime < results[2][0].utime


def test_second_request_refused_with_queue_1(planned, raw):
    require_privbus()
    iid = "qgtest-sim-q1"
    d = Sim(iid, "--queue", "1")
    try:
        c1, c2 = sim_client(iid), sim_client(iid)
        try:
            running = threading.Event()
            out = {}

            def first():
                out["t"] = tokkuri(c1, planned, hold_time_s=30, max_sim_time_s=60, check=False,
                                   on_status=lambda st: st.phase >= ES.PLANNING_PATH and running.set())

            th = threading.Thread(target=first)
            th.start()
            assert running.wait(15), "the first trial never started"
            second = tokkuri(c2, planned, check=False)
            th.join(60)
            assert not th.is_alive()
            r = second.result
            assert r.status == S.ERROR_BUSY and "refused" in r.message, (qgbus.status_name(r.status), r.message)
            assert out["t"].request_id in r.message and second.statuses == []
            assert len(raw.results_for(second.request_id, c2.sender)) == 1
            assert out["t"].result.status == S.OK and out["t"].result.held, out["t"].result.message
        finally:
            c1.close()
            c2.close()
    finally:
        assert d.stop() == 0, d.text()


def test_repeat_and_duplicate(planned, sim, raw):
    req = request_msg("dup-1", planned)
    data = req.encode()
    got = raw.send(data, "dup-1")
    assert len(got) == 1 and got[0].status == S.OK and got[0].held, [(g.status, g.message) for g in got]
    first = got[0]
    n_status = len(raw.statuses_for("dup-1", "raw"))
    assert [PHASES[st.phase] for st in raw.statuses_for("dup-1", "raw")] == RUN_PHASES
    time.sleep(0.3)
    done_before = raw.heartbeat(SIM_ID).requests_done
    got = raw.send(data, "dup-1")  # the identical bytes again
    assert len(got) == 1, f"{len(got)} results to the repeat"
    again = got[0]
    assert again.status == S.OK and again.message.startswith("repeat"), again.message
    for f in ("held", "max_torque_sustained_nm", "slip_mm", "slip_deg", "contact_count", "grip_force_n",
              "sim_time_s", "wall_time_s"):
        assert getattr(again, f) == getattr(first, f), f
    time.sleep(0.5)
    assert raw.heartbeat(SIM_ID).requests_done == done_before, "the repeat was run again"
    # The repeat re-sends what the requester may have lost with the result: the last status
    # (DONE, the very message of the run: same time stamp), and the pictures (none asked here);
    # no new run streams.
    sts = raw.statuses_for("dup-1", "raw")
    assert len(sts) == n_status + 1, [PHASES[st.phase] for st in sts]
    assert PHASES[sts[-1].phase] == "DONE" and sts[-1].utime == sts[n_status - 1].utime, \
        [(PHASES[st.phase], st.utime) for st in sts]
    other = request_msg("dup-1", planned, hold_time_s=2.0)
    got = raw.send(other.encode(), "dup-1")
    assert len(got) == 1 and got[0].status == S.ERROR_DUPLICATE and "other content" in got[0].message, \
        [(g.status, g.message) for g in got]
    assert sim.alive()


def test_a_repeat_gets_the_pictures_and_the_last_status_again(planned, sim, client):
    """A requester that lost the stream (it asks again with the same request) gets the stored
    result and, with it, the trial's pictures and its last status as they were (issue 17 item 8)."""
    first = tokkuri(client, planned, request_id="pic-1", snapshot_phases=("LIFT", "DONE"))
    assert first.result.status == S.OK and len(first.snapshots) == 2, first.result.message
    again = tokkuri(client, planned, request_id="pic-1", snapshot_phases=("LIFT", "DONE"))
    assert again.result.message.startswith("repeat"), again.result.message
    assert [s.phase for s in again.snapshots] == [s.phase for s in first.snapshots]
    assert [bytes(s.data) for s in again.snapshots] == [bytes(s.data) for s in first.snapshots]
    assert again.statuses and PHASES[again.statuses[-1].phase] == "DONE"


def test_kill9_during_trial_then_restart(planned):
    require_privbus()
    iid = "qgtest-victim"
    d = Sim(iid)
    try:
        with PlannerClient(target=iid, resend_s=1.0) as c:
            c.wait_for_executor(timeout=15, instance_id=iid)
            killed = []

            def kill_at_hold(st):
                if st.phase == ES.HOLD and not killed:
                    d.proc.send_signal(signal.SIGKILL)
                    killed.append(time.monotonic())

            t0 = time.monotonic()
            with pytest.raises(ExecutorLost) as e:
                tokkuri(c, planned, hold_time_s=60, max_sim_time_s=90, timeout=60, on_status=kill_at_hold)
            lost = time.monotonic()
            assert killed, f"the sim was never killed (raised after {lost - t0:.1f} s)"
            assert isinstance(e.value, BusTimeout)
            # The mechanism, not a clock: the heartbeat watch fired (ExecutorLost, saying so), not
            # the 60 s timeout.
            assert iid in str(e.value) and "went silent" in str(e.value) and "no heartbeat" in str(e.value)
            d.proc.wait(5)

            d = Sim(iid)
            deadline = time.monotonic() + 15
            while True:
                hb = c.heartbeats.get(iid)
                if hb is not None and hb[1].pid == d.proc.pid:
                    break
                assert time.monotonic() < deadline, "the restarted sim sent no heartbeat"
                time.sleep(0.05)
            r = tokkuri(c, planned).result
            assert r.status == S.OK and r.held and r.responder == iid, r.message
    finally:
        assert d.stop() == 0, d.text()


def test_an_executor_dead_before_queued_is_lost_not_timed_out(planned):
    """An executor that stops before it acknowledges (here: stopped with SIGSTOP, alive but
    silent) is ExecutorLost from its heartbeats, not the request's timeout (issue 17 item 4)."""
    require_privbus()
    iid = "qgtest-frozen"
    d = Sim(iid)
    try:
        with PlannerClient(target=iid, resend_s=1.0) as c:
            c.wait_for_executor(timeout=15, instance_id=iid)
            d.proc.send_signal(signal.SIGSTOP)
            with pytest.raises(ExecutorLost) as e:
                tokkuri(c, planned, timeout=60)
            # The mechanism: the heartbeat watch before QUEUED fired, not the 60 s timeout.
            assert iid in str(e.value) and "has not acknowledged" in str(e.value), str(e.value)
    finally:
        d.proc.send_signal(signal.SIGCONT)
        assert d.stop() == 0, d.text()


def test_sigterm_cancels_the_running_and_the_queued(planned, raw):
    require_privbus()
    iid = "qgtest-term"
    d = Daemon.of(sim_exe(), iid, "--heartbeat-period", "0.05")
    try:
        raw.heartbeat(iid, timeout=15)
        raw.send(request_msg("t-run", planned, target=iid, hold_time_s=60, max_sim_time_s=90).encode())
        raw.send(request_msg("t-queued", planned, target=iid).encode())
        deadline = time.monotonic() + 10
        while True:
            hb = raw.heartbeat(iid)
            if hb.busy and hb.queue_length == 2 and hb.current_request_id == "t-run":
                break
            assert time.monotonic() < deadline, "the sim never had one running and one queued"
        d.proc.send_signal(signal.SIGTERM)
        assert d.proc.wait(15) == 0, d.text()
        time.sleep(0.3)
        run, queued = raw.results_for("t-run", "raw"), raw.results_for("t-queued", "raw")
        assert len(run) == 1 and len(queued) == 1, (len(run), len(queued))
        assert run[0].status == S.ERROR_CANCELLED and "cancelled" in run[0].message, run[0].message
        assert run[0].responder == iid and not run[0].held
        assert queued[0].status == S.ERROR_CANCELLED and "cancelled before it ran" in queued[0].message, \
            queued[0].message
        assert "down" in d.text()
    finally:
        if d.alive():
            d.stop()


def test_bad_options_and_the_network_guard():
    r = subprocess.run([sim_exe(), "--queue", "zero"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "--queue" in r.stderr, r.stderr
    r = subprocess.run([sim_exe(), "--frobnicate"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "unknown option '--frobnicate'" in r.stderr, r.stderr
    # In a namespace with an interface besides lo (a veth pair inside a nested private
    # namespace, so nothing can leave), the sim refuses UDP multicast before it opens the bus.
    privbus = os.path.join(REPO, "scripts", "privbus")
    r = subprocess.run([privbus, "--new", "sh", "-c",
                        "ip link add qgv0 type veth peer name qgv1 && exec \"$0\" --lcm-url "
                        "'udpm://239.255.76.67:7667?ttl=0'", sim_exe()],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2, r.stderr
    assert "refusing UDP multicast" in r.stderr and "qgv0" in r.stderr and "privbus" in r.stderr, r.stderr


def test_hostile_mesh_files_through_the_simulators_uri_path(planned, tmp_path):
    """execute_requests whose uri names, inside a model root, the truncated teapot that crashes
    assimp and byte-mutated or truncated copies of the bundled PLYs (issue 17 item 1): each is
    answered with exactly one trial_result (a clean ERROR_MESH / ERROR_TOO_LARGE naming the file,
    or a trial when the mutant still reads as a mesh), and the simulator stays up and serves a
    good trial afterwards. The mesh import runs in the helper process for the simulator too."""
    import random
    require_privbus()
    (tmp_path / "crash.ply").write_bytes(open(os.path.join(MODELS, "objects", "teapot.ply"), "rb").read()[:271442])
    rng = random.Random(17)
    names = ["crash.ply"]
    for k in range(8):
        src = bytearray(open(os.path.join(MODELS, "objects", ("tokkuri", "duck", "teapot")[k % 3] + ".ply"), "rb").read())
        if k % 2 == 0:
            src = src[:rng.randrange(200, len(src))]
        else:
            for _ in range(rng.randrange(1, 40)):
                src[rng.randrange(0, 400)] = rng.randrange(256)
        (tmp_path / f"m{k}.ply").write_bytes(bytes(src))
        names.append(f"m{k}.ply")
    d = Sim("qgtest-sim-hostile", "--model-root", str(tmp_path), "--model-root", MODELS)
    raw = Raw()
    try:
        c = sim_client(d.instance_id)
        before = raw.heartbeat(d.instance_id)
        outcomes = {}
        for i, name in enumerate(names):
            cand, sm = planned
            trial = c.execute(f"hostile-{i}", cand, uri=name, mass_kg=0.2, settings_msg=sm, check=False)
            r = trial.result
            assert len(raw.results_for(trial.request_id, c.sender)) <= 1
            key = qgbus.status_name(r.status)
            outcomes[key] = outcomes.get(key, 0) + 1
            if r.status in (S.ERROR_MESH, S.ERROR_TOO_LARGE):
                assert name in r.message and r.failure_reason == TR.REASON_ERROR, (name, r.message)
            else:
                assert r.status == S.OK, (name, key, r.message)  # the mutant read as a mesh: a trial
            if name == "crash.ply":
                assert r.status == S.ERROR_MESH and "the importer (assimp) crashed on it" in r.message, r.message
            assert d.alive(), d.text()
        print(f"simulator, {len(names)} hostile mesh files by uri: {outcomes}")
        assert outcomes.get("ERROR_MESH", 0) >= len(names) // 3  # most mutants are broken
        after = raw.heartbeat(d.instance_id)
        assert after.pid == before.pid
        good = c.execute("tokkuri", planned[0], settings_msg=planned[1], **TOKKURI).result
        assert good.status == S.OK and good.held, good.message
        c.close()
    finally:
        raw.close()
        assert d.stop() == 0, d.text()
