"""The executor contract (docs/executor.md), run against the simulator AND a fake driver.

The same client code (qgorch.client.PlannerClient.execute) and the same assertions pass with
either executor on the bus: that is the swap point a real driver plugs into. Run through
scripts/privbus (CTest executor_contract). tests/python/test_sim_bus.py tests the simulator's
own behaviour in more depth.
"""
import io
import math
import os
import sys
import threading
import time

import numpy as np
import pytest

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(REPO, "orchestrator"))

import lcm  # noqa: E402
import quadgrasp  # noqa: E402
import qgbus  # noqa: E402
import bus_procs  # noqa: E402
from bus_procs import Daemon, sim_exe  # noqa: E402
from qgorch.client import PHASES, BusError, PlannerClient  # noqa: E402

S = quadgrasp.status
ES = quadgrasp.execute_status


def cylinder(r=0.03, h=0.12, n=48):
    """A closed cylinder standing on z = 0 (vertices, triangles)."""
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
    v = np.vstack([np.c_[ring, np.zeros(n)], np.c_[ring, np.full(n, h)], [[0, 0, 0], [0, 0, h]]])
    t = []
    for i in range(n):
        j = (i + 1) % n
        t += [[i, j, n + j], [i, n + j, n + i], [2 * n, j, i], [2 * n + 1, n + i, n + j]]
    return v, np.array(t)


def quat_of(R):
    w = math.sqrt(max(0.0, 1 + R[0][0] + R[1][1] + R[2][2])) / 2
    x = math.copysign(math.sqrt(max(0.0, 1 + R[0][0] - R[1][1] - R[2][2])) / 2, R[2][1] - R[1][2])
    y = math.copysign(math.sqrt(max(0.0, 1 - R[0][0] + R[1][1] - R[2][2])) / 2, R[0][2] - R[2][0])
    z = math.copysign(math.sqrt(max(0.0, 1 - R[0][0] - R[1][1] + R[2][2])) / 2, R[1][0] - R[0][1])
    return [w, x, y, z]


def side_grasp(r=0.03, z=0.06):
    """The cylinder's side grasp at height z: approach +x, closing +y (G's x = -z of O)."""
    c = quadgrasp.grasp_candidate()
    c.candidate_id = 5
    c.surface_type = quadgrasp.grasp_candidate.CYLINDER
    c.position_m = [0.0, 0.0, z]
    R = [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]  # columns: x = (0,0,-1), y = (0,1,0), z = (1,0,0)
    c.quaternion = quat_of(R)
    c.approach = [1.0, 0.0, 0.0]
    c.closing = [0.0, 1.0, 0.0]
    c.opening_m = 2 * r + 0.01
    c.contact_width_m = 2 * r
    return c


def start(kind, iid, queue=4):
    bus_procs.require_privbus("test_executor_contract.py")
    if kind == "sim":
        return Daemon.of(sim_exe(), iid, "--queue", str(queue), "--heartbeat-period", "0.2")
    return Daemon([sys.executable, os.path.join(REPO, "tests", "python", "fake_driver.py"),
                   "--instance-id", iid, "--queue", str(queue), "--heartbeat-period", "0.2",
                   "--phase-s", "0.05"], iid)


class ResultCounter:
    """Counts QG_TRIAL_RESULT messages per request id straight off the bus."""

    def __init__(self):
        self.lc = lcm.LCM()
        self.counts = {}
        self.lc.subscribe("QG_TRIAL_RESULT", self._on)
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._loop, daemon=True)
        self._t.start()

    def _on(self, _ch, data):
        try:
            m = qgbus.decode(quadgrasp.trial_result, data)
        except ValueError:
            return
        self.counts[m.request_id] = self.counts.get(m.request_id, 0) + 1

    def _loop(self):
        while not self._stop.is_set():
            self.lc.handle_timeout(50)

    def close(self):
        self._stop.set()
        self._t.join(2)


@pytest.fixture(params=["sim", "driver"], scope="module")
def executor(request):
    p = start(request.param, f"contract-{request.param}")
    yield request.param, p
    rc = p.stop()
    assert rc == 0, p.text()


@pytest.fixture
def client(executor):
    kind, p = executor
    c = PlannerClient(target=p.instance_id, resend_s=1.0)
    hb = c.wait_for_executor(timeout=20, instance_id=p.instance_id)
    assert hb.role == ("sim" if kind == "sim" else "driver")
    yield c
    c.close()


def run(client, **kw):
    v, t = cylinder()
    candidate = kw.pop("candidate", side_grasp())
    args = dict(vertices=v, triangles=t, mass_kg=0.2, grip_force_n=30.0, disturb_rate=0.5,
                snapshot_phases=("LIFT",), snapshot_size=(160, 120), keep_arm_states=True)
    args.update(kw)
    return client.execute("cyl", candidate, **args)


def test_a_trial_streams_its_phases_and_ends_with_one_result(client, executor):
    counter = ResultCounter()
    try:
        trial = run(client)
        time.sleep(0.3)
        assert counter.counts.get(trial.request_id) == 1, counter.counts
    finally:
        counter.close()
    r = trial.result
    assert r.status == S.OK, r.message
    assert r.request_id == trial.request_id and r.sender == client.sender
    assert r.responder == executor[1].instance_id and r.candidate_id == 5 and r.object_id == "cyl"
    assert r.held and not r.dropped and r.failure_reason == 0, r.message
    assert r.max_torque_sustained_nm > 0 and r.grip_force_n > 0 and r.contact_count >= 2
    assert r.phase_reached == ES.DONE and r.sim_time_s > 0 and r.wall_time_s > 0
    assert trial.phases == list(PHASES[:9]), trial.phases  # QUEUED .. DONE, in order
    for s in trial.statuses:
        assert (s.request_id, s.sender, s.responder, s.candidate_id) == \
            (trial.request_id, client.sender, executor[1].instance_id, 5)
        assert s.status == S.OK
    assert trial.arm_states, "no arm_state streamed"
    for a in trial.arm_states:
        assert a.request_id == trial.request_id and len(a.joint_position_rad) == 7
        assert abs(math.sqrt(sum(x * x for x in a.gripper_quaternion)) - 1) < 1e-6
    from PIL import Image
    assert [s.phase for s in trial.snapshots] == ["LIFT"]
    img = Image.open(io.BytesIO(bytes(trial.snapshots[0].data)))
    assert img.format == "PNG" and img.size[0] == 160 and img.size[1] >= 120


def test_a_bad_pose_is_an_error_result_and_the_executor_stays_up(client):
    c = side_grasp()
    c.position_m = [0.0, float("nan"), 0.06]
    trial = run(client, candidate=c, check=False)
    assert trial.result.status == S.ERROR_BAD_REQUEST and trial.result.failure_reason == \
        quadgrasp.trial_result.REASON_ERROR
    assert "candidate.position_m" in trial.result.message
    assert trial.phases[-1] == "FAILED"
    c = side_grasp()
    c.opening_m = 0.5
    with pytest.raises(BusError) as e:
        run(client, candidate=c)
    assert e.value.status == S.ERROR_BAD_REQUEST and "stroke" in str(e.value)
    assert run(client).result.held  # still answering


def test_a_repeat_is_answered_from_the_stored_result(client):
    first = run(client)
    again = run(client, request_id=first.request_id)  # identical content, same id
    assert again.result.message.startswith("repeat"), again.result.message
    assert again.result.max_torque_sustained_nm == first.result.max_torque_sustained_nm
    # Not run again: no new progress; an executor may re-send the run's last status and its
    # pictures as they were (the simulator does, docs/executor.md), nothing else.
    assert len(again.statuses) <= 1, [st.phase for st in again.statuses]
    if again.statuses:
        assert (again.statuses[0].phase, again.statuses[0].utime) == (first.statuses[-1].phase,
                                                                       first.statuses[-1].utime)
    other = run(client, request_id=first.request_id, grip_force_n=20.0, check=False)
    assert other.result.status == S.ERROR_DUPLICATE, other.result.message


def test_a_second_request_is_queued_or_refused_and_says_which(executor):
    kind, _ = executor
    p = start(kind, f"contract-{kind}-q1", queue=1)
    try:
        with PlannerClient(target=p.instance_id, resend_s=1.0) as a, PlannerClient(target=p.instance_id, resend_s=1.0) as b:
            a.wait_for_executor(timeout=20, instance_id=p.instance_id)
            out = {}
            accepted = threading.Event()
            # A long hold (20 s simulated: about 0.5 s of the simulator's wall time, 1 s of the
            # fake driver's) so that the second request arrives while the first runs.
            th = threading.Thread(target=lambda: out.update(first=run(
                a, hold_time_s=20.0, max_sim_time_s=60.0, on_status=lambda s: accepted.set())))
            th.start()
            assert accepted.wait(20), "the first request was not acknowledged"
            second = run(b, check=False)
            th.join(60)
            assert second.result.status == S.ERROR_BUSY, second.result.message
            assert "refused" in second.result.message
            assert out["first"].result.status == S.OK
    finally:
        assert p.stop() == 0, p.text()
