"""Bus client: load an object, plan it, take a snapshot (planner), run a pick trial
(executor: the simulator or a real driver), over LCM (docs/bus.md, docs/executor.md).

The start of the orchestrator's transport layer. Every call sends one request with a fresh
request_id, re-sends the identical bytes (same request_id) every `resend_s` until a reply with
that request_id arrives or `timeout` passes, and then raises BusTimeout: it never hangs and
never assumes delivery. Replies are the decoded messages; with check=True (the default) an
error status raises BusError carrying the status and the planner's message.

    from qgorch.client import PlannerClient
    with PlannerClient() as c:                        # LCM_DEFAULT_URL, or lcm_url=...
        c.wait_for_planner(timeout=10)
        st = c.load("bottle", uri="objects/pet_bottle_2.ply")
        plan = c.plan("bottle")
        png = c.snapshot("bottle", candidate_id=plan.candidates[0].candidate_id).data
        trial = c.execute("bottle", plan.candidates[0], uri="objects/pet_bottle_2.ply",
                          settings_msg=plan_settings, mass_kg=0.35, snapshot_phases=("LIFT",))
        trial.result.held, trial.result.max_torque_sustained_nm, trial.snapshots

A background thread runs lcm.handle_timeout; replies to other request ids are ignored.
"""
from __future__ import annotations

import itertools
import math
import os
import socket
import threading
import time

import lcm
import numpy as np
import quadgrasp
import qgbus

UNITS = {"auto": 0, "m": 1, "mm": 2, "cm": 3, "inch": 4}
UP_AXES = {"file": 0, "x": 1, "y": 2, "z": 3}  # object_load.UP_*


class BusError(RuntimeError):
    """A reply with an error status. .status (int), .status_name, .reply (the message)."""

    def __init__(self, what, reply):
        self.status = reply.status
        self.status_name = qgbus.status_name(reply.status)
        self.reply = reply
        super().__init__(f"{what}: {self.status_name}: {reply.message}")


class BusTimeout(TimeoutError):
    """No reply within the timeout."""


class ResponderLost(BusTimeout):
    """The targeted responder stopped sending heartbeats while a request waited for it."""


class ExecutorLost(ResponderLost):
    """The executor running a trial stopped sending heartbeats (died or left the bus)."""


PHASES = ("QUEUED", "PLANNING_PATH", "PRE_GRASP", "APPROACH", "CLOSE", "LIFT", "HOLD",
          "DISTURB", "DONE", "FAILED")
DISTURB = {"none": 0, "torque": 1, "tilt": 2, "force": 3}
REASONS = ("NONE", "UNREACHABLE", "COLLISION", "NO_CONTACT", "DROPPED_LIFT", "DROPPED_HOLD",
           "SIM_UNSTABLE", "TIMEOUT", "ERROR")


class Trial:
    """What one execute request produced: the trial_result and everything streamed before it
    (execute_status messages, snapshot messages, and arm_state messages when kept)."""

    def __init__(self, request_id):
        self.request_id = request_id
        self.result = None
        self.statuses = []
        self.snapshots = []
        self.arm_states = []
        self.responder = ""
        self.last_heard = time.monotonic()  # last status / arm state / snapshot of it

    @property
    def phases(self):
        return [PHASES[s.phase] if 0 <= s.phase < len(PHASES) else str(s.phase)
                for s in self.statuses]

    @property
    def reason(self):
        r = self.result.failure_reason if self.result else -1
        return REASONS[r] if 0 <= r < len(REASONS) else str(r)


def mesh_data(vertices, triangles):
    """quadgrasp.mesh_data from an (N,3) vertex array and an (M,3) triangle index array."""
    v = np.asarray(vertices, dtype=np.float64)
    t = np.asarray(triangles, dtype=np.int64)
    if v.ndim != 2 or v.shape[1] != 3 or t.ndim != 2 or t.shape[1] != 3:
        raise ValueError(f"vertices must be (N,3) and triangles (M,3); got {v.shape} and {t.shape}")
    if t.size and (t.min() < 0 or t.max() >= len(v)):
        raise ValueError("triangle indices out of range")
    m = quadgrasp.mesh_data()
    m.num_vertices = len(v)
    m.xyz = v.reshape(-1).tolist()
    m.num_coords = len(m.xyz)
    m.num_triangles = len(t)
    m.indices = t.reshape(-1).astype(int).tolist()
    m.num_indices = len(m.indices)
    return m


_CLIENT_SERIAL = itertools.count(1)


def settings(**fields):
    """quadgrasp.planner_settings with the given fields (zero = default for the rest).
    error_levels_m=[...] also sets num_error_levels."""
    s = quadgrasp.planner_settings()
    for k, v in fields.items():
        if not hasattr(s, k):
            raise ValueError(f"planner_settings has no field {k!r}")
        setattr(s, k, v)
    s.num_error_levels = len(s.error_levels_m)
    return s


class PlannerClient:
    def __init__(self, lcm_url=None, sender=None, target="", prefix=None, suffix=None,
                 resend_s=2.0):
        url = lcm_url if lcm_url is not None else os.environ.get("LCM_DEFAULT_URL", "")
        if url.startswith("udpm://") or url == "":
            if not qgbus.in_private_bus() and os.environ.get("QG_ALLOW_NETWORK") != "1":
                raise RuntimeError(
                    "refusing UDP multicast outside a private bus: run inside scripts/privbus, "
                    "pass lcm_url='memq://', or set QG_ALLOW_NETWORK=1 on a robot's own network")
        self.url = url
        self.lc = lcm.LCM(url) if url else lcm.LCM()
        # Unique per client in this process: id(self) alone repeats once a collected client's
        # memory is reused, and a new client's request ids (counted from 1) then collide with
        # the old one's in an executor's de-duplication window (ERROR_DUPLICATE).
        self.sender = sender or f"client-{socket.gethostname()}-{os.getpid()}-{next(_CLIENT_SERIAL)}"
        self.target = target
        self.resend_s = resend_s
        self._prefix, self._suffix = prefix, suffix
        self._counter = itertools.count(1)
        self._lock = threading.Condition()
        self._replies = {}       # request_id -> decoded reply
        self._waiting = set()    # request ids we wait for
        self.heartbeats = {}     # instance_id -> (receive time, heartbeat)
        self.ignored = 0         # replies for other request ids, undecodable messages
        self._subs = []
        self._trials = {}        # request_id -> Trial being collected
        self._keep_arm = set()   # request ids whose arm_state messages are kept
        for base, cls in (("QG_OBJECT_STATUS", quadgrasp.object_status),
                          ("QG_GRASP_PLAN", quadgrasp.grasp_plan),
                          ("QG_SNAPSHOT", quadgrasp.snapshot),
                          ("QG_TRIAL_RESULT", quadgrasp.trial_result)):
            self._subs.append(self.lc.subscribe(self.channel(base), self._reply_handler(cls)))
        for base, cls, kind in (("QG_EXECUTE_STATUS", quadgrasp.execute_status, "statuses"),
                                ("QG_ARM_STATE", quadgrasp.arm_state, "arm_states")):
            self._subs.append(self.lc.subscribe(self.channel(base), self._stream_handler(cls, kind)))
        self._subs.append(self.lc.subscribe(self.channel("QG_HEARTBEAT"), self._on_heartbeat))
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="qgorch-lcm", daemon=True)
        self._thread.start()

    # -- plumbing
    def channel(self, base):
        return qgbus.channel(base, self._prefix, self._suffix)

    def _loop(self):
        while not self._stop.is_set():
            try:
                self.lc.handle_timeout(50)
            except OSError:
                time.sleep(0.05)

    def _reply_handler(self, cls):
        def handle(_channel, data):
            try:
                msg = qgbus.decode(cls, data)
            except ValueError:
                self.ignored += 1
                return
            with self._lock:
                trial = self._trials.get(msg.request_id) if msg.sender == self.sender else None
                if trial is not None and cls is quadgrasp.snapshot:
                    trial.snapshots.append(msg)  # a trial picture, not a reply
                    trial.last_heard = time.monotonic()
                    self._lock.notify_all()
                elif msg.sender == self.sender and msg.request_id in self._waiting \
                        and msg.request_id not in self._replies:
                    self._replies[msg.request_id] = msg
                    self._lock.notify_all()
                else:
                    self.ignored += 1
        return handle

    def _stream_handler(self, cls, kind):
        def handle(_channel, data):
            try:
                msg = qgbus.decode(cls, data)
            except ValueError:
                self.ignored += 1
                return
            with self._lock:
                trial = self._trials.get(msg.request_id) if msg.sender == self.sender else None
                if trial is None:
                    return
                trial.last_heard = time.monotonic()
                if kind == "arm_states" and msg.request_id not in self._keep_arm:
                    return
                getattr(trial, kind).append(msg)
                trial.responder = msg.responder
                self._lock.notify_all()
        return handle

    def _on_heartbeat(self, _channel, data):
        try:
            hb = qgbus.decode(quadgrasp.heartbeat, data)
        except ValueError:
            self.ignored += 1
            return
        with self._lock:
            self.heartbeats[hb.instance_id] = (time.monotonic(), hb)
            self._lock.notify_all()

    def close(self):
        self._stop.set()
        self._thread.join(timeout=2)
        for s in self._subs:
            try:
                self.lc.unsubscribe(s)
            except Exception:  # noqa: BLE001 - closing anyway
                pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def new_request_id(self):
        return f"{self.sender}-{next(self._counter)}"

    def request(self, base_channel, msg, timeout, what, check=True, acked=None):
        """Publish `msg` (its request_id, sender, target set here when empty) and wait for the
        reply with its request_id, re-sending the same bytes every resend_s. With `acked` (a
        function of no arguments), re-sending slows down (every 5 resend_s) once it returns a
        true value (the responder has the request and says so), and it may raise to end the
        wait early."""
        if not msg.request_id:
            msg.request_id = self.new_request_id()
        if not msg.sender:
            msg.sender = self.sender
        if hasattr(msg, "target") and not msg.target:
            msg.target = self.target
        msg.utime = int(time.time() * 1e6)
        data = msg.encode()
        if len(data) > qgbus.MAX_MESSAGE_BYTES:
            raise ValueError(f"{what}: the request is {len(data)} bytes, over the bus limit of "
                             f"{qgbus.MAX_MESSAGE_BYTES} (send the mesh by uri)")
        rid = msg.request_id
        deadline = time.monotonic() + timeout
        if acked is None and getattr(msg, "target", ""):
            target = msg.target

            def acked():  # no acknowledgement to wait for; but a silent target is given up on
                hb = self.heartbeats.get(target)
                if hb is not None:
                    t, beat = hb
                    silent = time.monotonic() - t
                    if silent > 3 * max(beat.period_s, 0.05) + 1.0:
                        raise ResponderLost(f"{what}: {target} sent no heartbeat for {silent:.1f} s "
                                            f"while request {rid} waited (dead or hung)")
                return False
        with self._lock:
            self._waiting.add(rid)
        try:
            sent = False
            while True:
                with self._lock:
                    quiet = sent and acked is not None and acked()
                # Acknowledged: re-send only now and then, to fetch the stored reply again if
                # it was lost (a responder answers a repeat of a finished request from it).
                self.lc.publish(self.channel(base_channel), data)
                sent = True
                next_send = min(deadline, time.monotonic() + (max(5.0, 5 * self.resend_s) if quiet
                                                              else self.resend_s))
                with self._lock:
                    while rid not in self._replies and time.monotonic() < next_send:
                        self._lock.wait(max(0.0, min(0.5, next_send - time.monotonic())))
                        if acked is not None:
                            acked()  # may raise (e.g. ExecutorLost)
                    reply = self._replies.pop(rid, None)
                if reply is not None:
                    break
                if time.monotonic() >= deadline:
                    raise BusTimeout(f"{what}: no reply to request {rid} from "
                                     f"{self.target or 'any responder'} within {timeout:g} s")
        finally:
            with self._lock:
                self._waiting.discard(rid)
                self._replies.pop(rid, None)
        if check and reply.status != quadgrasp.status.OK:
            raise BusError(what, reply)
        return reply

    # -- the planner's requests
    def load(self, object_id, vertices=None, triangles=None, uri="", units="m", scale=0.0, up="file",
             name="", mass_kg=0.0, density=0.0, friction=0.0, replace=False, timeout=20.0,
             check=True, request_id=""):
        r = quadgrasp.object_load()
        r.request_id = request_id
        r.object_id = object_id
        r.name = name
        r.uri = uri
        if vertices is not None:
            r.mesh = mesh_data(vertices, triangles)
        elif not uri:
            raise ValueError("load needs a uri or vertices and triangles")
        r.units = UNITS[units] if isinstance(units, str) else int(units)
        r.up_axis = UP_AXES[up] if isinstance(up, str) else int(up)
        r.scale = float(scale)
        r.mass_kg = float(mass_kg)
        r.density_kg_m3 = float(density)
        r.friction = float(friction)
        r.replace = bool(replace)
        return self.request("QG_OBJECT_LOAD", r, timeout, f"load {object_id}", check)

    def plan(self, object_id, settings_msg=None, no_cache=False, timeout=60.0, check=True,
             request_id=""):
        r = quadgrasp.plan_request()
        r.request_id = request_id
        r.object_id = object_id
        if settings_msg is not None:
            r.settings = settings_msg
        r.no_cache = bool(no_cache)
        return self.request("QG_PLAN_REQUEST", r, timeout, f"plan {object_id}", check)

    def snapshot(self, object_id, candidate_id=0, plan_request_id="", view="iso", width=0,
                 height=0, show_clusters=False, show_contacts=True, caption="", timeout=30.0,
                 check=True, request_id=""):
        r = quadgrasp.snapshot_request()
        r.request_id = request_id
        r.object_id = object_id
        r.plan_request_id = plan_request_id
        r.candidate_id = int(candidate_id)
        r.view = view
        r.width = int(width)
        r.height = int(height)
        r.format = "png"
        r.show_clusters = bool(show_clusters)
        r.show_contacts = bool(show_contacts)
        r.caption = caption
        return self.request("QG_SNAPSHOT_REQUEST", r, timeout, f"snapshot {object_id}", check)

    # -- the executor's request
    def execute(self, object_id, candidate, settings_msg=None, uri="", vertices=None,
                triangles=None, units="m", scale=0.0, up="file", mass_kg=0.0, density=0.0, friction=0.0,
                placement=None, lift_height_m=0.0, hold_time_s=0.0, grip_force_n=0.0,
                disturb="torque", disturb_rate=0.0, disturb_max=0.0, slip_limit_mm=0.0,
                slip_limit_deg=0.0, max_sim_time_s=0.0, seed=0, snapshot_phases=(),
                snapshot_size=(0, 0), arm_state_rate_hz=0.0, keep_arm_states=False,
                timeout=120.0, check=True, request_id="", on_status=None):
        """Run one pick trial of `candidate` (a grasp_candidate message) on an executor and
        return a Trial (result + streamed messages). The object goes by uri, inline
        (vertices, triangles) or by an object_id the executor had before. `placement` =
        (position[3], quaternion wxyz[4]) or None (the settings' placement). Re-sending stops
        once the executor acknowledges (QUEUED); while the trial runs, an executor that stops
        sending heartbeats raises ExecutorLost. `on_status(execute_status)` is called for
        each progress message (from the calling thread, in order)."""
        r = quadgrasp.execute_request()
        r.request_id = request_id or self.new_request_id()
        r.object_id = object_id
        r.uri = uri
        if vertices is not None:
            r.mesh = mesh_data(vertices, triangles)
        r.units = UNITS[units] if isinstance(units, str) else int(units)
        r.up_axis = UP_AXES[up] if isinstance(up, str) else int(up)
        r.scale = float(scale)
        r.mass_kg = float(mass_kg)
        r.density_kg_m3 = float(density)
        r.friction = float(friction)
        if placement is not None:
            pos, quat = placement
            r.placement_position_m = [float(x) for x in pos]
            r.placement_quaternion = [float(x) for x in quat]
        if settings_msg is not None:
            r.settings = settings_msg
        r.candidate = candidate
        r.lift_height_m = float(lift_height_m)
        r.hold_time_s = float(hold_time_s)
        r.grip_force_n = float(grip_force_n)
        r.disturb_kind = DISTURB[disturb] if isinstance(disturb, str) else int(disturb)
        r.disturb_rate = float(disturb_rate)
        r.disturb_max = float(disturb_max)
        r.slip_limit_mm = float(slip_limit_mm)
        r.slip_limit_deg = float(slip_limit_deg)
        r.max_sim_time_s = float(max_sim_time_s)
        r.seed = int(seed)
        flags = 0
        for p in snapshot_phases:
            flags |= 1 << (PHASES.index(p) if isinstance(p, str) else int(p))
        r.snapshot_flags = flags
        r.snapshot_width, r.snapshot_height = (int(x) for x in snapshot_size)
        r.arm_state_rate_hz = float(arm_state_rate_hz)
        trial = Trial(r.request_id)
        seen = [0]

        def acked():
            # Called with the lock held: progress callbacks, and the executor's liveness.
            while seen[0] < len(trial.statuses):
                if on_status is not None:
                    on_status(trial.statuses[seen[0]])
                seen[0] += 1
            if not trial.statuses:
                # Not acknowledged yet: a targeted executor is watched from the moment the
                # request goes out, so one that died or hung before QUEUED is lost in seconds,
                # not at the timeout.
                hb = self.heartbeats.get(r.target) if r.target else None
                if hb is not None:
                    t, beat = hb
                    silent = time.monotonic() - t
                    if silent > 3 * max(beat.period_s, 0.05) + 1.0:
                        raise ExecutorLost(f"execute {object_id}: executor {r.target} sent no heartbeat for "
                                           f"{silent:.1f} s and has not acknowledged request {r.request_id} "
                                           f"(dead or hung)")
                return False
            hb = self.heartbeats.get(trial.responder)
            now = time.monotonic()
            if hb is not None:
                t, beat = hb
                silent, limit = now - max(t, trial.last_heard), 3 * max(beat.period_s, 0.05) + 1.0
            else:  # no heartbeat heard from it yet: its own messages are all there is
                silent, limit = now - trial.last_heard, 10.0
            if silent > limit:
                raise ExecutorLost(f"execute {object_id}: executor {trial.responder} went silent "
                                   f"for {silent:.1f} s (no heartbeat, no message) during request "
                                   f"{r.request_id}")
            return True

        with self._lock:
            self._trials[r.request_id] = trial
            if keep_arm_states:
                self._keep_arm.add(r.request_id)
        try:
            trial.result = self.request("QG_EXECUTE_REQUEST", r, timeout,
                                        f"execute {object_id} #{candidate.candidate_id}",
                                        check=False, acked=acked)
            # Stream messages published before the result may still be in the receive queue.
            time.sleep(0.05)
            with self._lock:
                acked_tail = list(trial.statuses[seen[0]:])
            if on_status is not None:
                for st in acked_tail:
                    on_status(st)
        finally:
            with self._lock:
                self._trials.pop(r.request_id, None)
                self._keep_arm.discard(r.request_id)
        trial.responder = trial.result.responder
        if check and trial.result.status != quadgrasp.status.OK:
            raise BusError(f"execute {object_id} #{candidate.candidate_id}", trial.result)
        return trial

    # -- who is there
    def live(self, role, max_age_s=None):
        """instance_id -> latest heartbeat of the processes of `role` ("planner", "sim",
        "driver", ...) heard within 3 periods."""
        now = time.monotonic()
        with self._lock:
            out = {}
            for iid, (t, hb) in self.heartbeats.items():
                age = max_age_s if max_age_s is not None else 3 * max(hb.period_s, 0.05)
                if hb.role == role and now - t <= age:
                    out[iid] = hb
            return out

    def planners(self, max_age_s=None):
        """instance_id -> latest heartbeat of the planners heard within 3 periods."""
        return self.live("planner", max_age_s)

    def executors(self, max_age_s=None):
        """instance_id -> latest heartbeat of the executors (roles "sim" and "driver")."""
        out = self.live("sim", max_age_s)
        out.update(self.live("driver", max_age_s))
        return out

    def wait_for(self, roles, timeout=10.0, instance_id=None):
        """The first heartbeat of a process with a role in `roles` (of instance_id, when
        given) heard within timeout; one speaking other message types raises."""
        roles = (roles,) if isinstance(roles, str) else tuple(roles)
        deadline = time.monotonic() + timeout
        with self._lock:
            while True:
                for iid, (_t, hb) in self.heartbeats.items():
                    if hb.role in roles and (instance_id is None or iid == instance_id):
                        if hb.types_hash != qgbus.types_hash():
                            raise RuntimeError(f"{hb.role} {iid} speaks other message types "
                                               f"(types_hash {hb.types_hash:#x})")
                        return hb
                left = deadline - time.monotonic()
                if left <= 0:
                    raise BusTimeout(f"no {' or '.join(roles)} heartbeat within {timeout:g} s on "
                                     f"{self.url or 'the default bus'}")
                self._lock.wait(left)

    def wait_for_planner(self, timeout=10.0, instance_id=None):
        """The first planner heartbeat (of instance_id, when given) heard within timeout."""
        return self.wait_for("planner", timeout, instance_id)

    def wait_for_executor(self, timeout=10.0, instance_id=None):
        """The first executor heartbeat (role "sim" or "driver") heard within timeout."""
        return self.wait_for(("sim", "driver"), timeout, instance_id)


BusClient = PlannerClient


