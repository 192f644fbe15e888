"""The executor side of the bus, for drivers written in Python (docs/executor.md).

A real gripper/arm driver replaces the simulator by answering QG_EXECUTE_REQUEST with the same
messages. ExecutorServer does the protocol: heartbeats (role "driver"), decoding, the
(sender, request_id) dedup with stored results, one trial at a time with a bounded queue
(QUEUED status, or an ERROR_BUSY result that says it was refused), exactly one trial_result
per request, cancellation on stop, and the multicast guard. A driver supplies only
`run_trial(request, report)`:

    class MyDriver(ExecutorServer):
        role = "driver"
        def run_trial(self, req, report):
            report.phase("PLANNING_PATH", "IK to the pre-grasp pose")
            ...                                   # move the arm, close, lift, hold, disturb
            report.arm_state(q=[...], fingers=(a, b), forces=(fa, fb), X_WG=(pos, quat))
            report.snapshot("LIFT", png_bytes, width, height, caption="lifted")
            return dict(held=True, grip_force_n=12.0, contact_count=2, ...)

`run_trial` returns the trial_result's fields (held, dropped, slip_mm, slip_deg,
max_torque_sustained_nm, contact_count, grip_force_n, failure_reason, failure_message,
message); the server fills request_id, sender, responder, object_id, candidate_id, times and
phase_reached. Raise TrialRefused(status, message) for a request the driver cannot run (the
result is then that error with REASON_ERROR); any other exception is answered ERROR_INTERNAL
and the server stays up. `report.cancelled` turns true when the server stops: finish early
and return (the result is then ERROR_CANCELLED).
"""
from __future__ import annotations

import collections
import os
import socket
import threading
import time

import lcm
import quadgrasp
import qgbus

from .client import PHASES

S = quadgrasp.status
ES = quadgrasp.execute_status
TR = quadgrasp.trial_result


class TrialRefused(Exception):
    """The request cannot be run: answered with `status` (status.ERROR_*) and `message`."""

    def __init__(self, status, message):
        super().__init__(message)
        self.status = status
        self.message = message


def _now_us():
    return int(time.time() * 1e6)


def _content_hash(data):
    # As qgbus_process.hpp: the utime (bytes 8..15) does not count, a retry may refresh it.
    b = bytearray(data)
    if len(b) >= 16:
        b[8:16] = b"\0" * 8
    return hash(bytes(b))


class Report:
    """What run_trial uses to stream progress for one request."""

    def __init__(self, server, req):
        self._server = server
        self._req = req
        self._t0 = time.monotonic()
        self.last_phase = ES.QUEUED
        self.cancelled = False

    def elapsed(self):
        return time.monotonic() - self._t0

    def phase(self, name, message="", progress=None):
        code = PHASES.index(name) if isinstance(name, str) else int(name)
        self.last_phase = code
        self._server._status(self._req, code, S.OK, message,
                             progress if progress is not None else code / ES.DONE,
                             self.elapsed(), self.elapsed())

    def arm_state(self, q=(0.0,) * 7, qd=(0.0,) * 7, tau=(0.0,) * 7, fingers=(0.0, 0.0),
                  forces=(0.0, 0.0), X_WG=((0, 0, 0), (1, 0, 0, 0)), X_WO=None):
        a = quadgrasp.arm_state()
        a.utime = _now_us()
        a.request_id, a.sender = self._req.request_id, self._req.sender
        a.responder = self._server.instance_id
        a.sim_time_s = self.elapsed()
        a.phase = self.last_phase
        a.joint_position_rad, a.joint_velocity_rad_s, a.joint_torque_nm = list(q), list(qd), list(tau)
        a.finger_position_m, a.finger_force_n = list(fingers), list(forces)
        a.gripper_position_m, a.gripper_quaternion = list(X_WG[0]), list(X_WG[1])
        if X_WO is not None:
            a.object_pose_valid = True
            a.object_position_m, a.object_quaternion = list(X_WO[0]), list(X_WO[1])
        else:
            a.object_quaternion = [1.0, 0.0, 0.0, 0.0]
        self._server._publish("QG_ARM_STATE", a)

    def snapshot(self, phase, png, width, height, caption=""):
        s = quadgrasp.snapshot()
        s.utime = _now_us()
        s.request_id, s.sender = self._req.request_id, self._req.sender
        s.responder = self._server.instance_id
        s.status = S.OK
        s.object_id = self._req.object_id
        s.candidate_id = self._req.candidate.candidate_id
        s.phase = phase if isinstance(phase, str) else PHASES[phase]
        s.view = "camera"
        s.sim_time_s = self.elapsed()
        s.width, s.height = int(width), int(height)
        s.format = "png"
        s.data = bytes(png)
        s.size = len(s.data)
        s.caption = caption
        self._server._publish("QG_SNAPSHOT", s)


class ExecutorServer:
    role = "driver"
    version = "0.1.0"

    def __init__(self, lcm_url=None, instance_id=None, queue=4, heartbeat_period=1.0,
                 prefix=None, suffix=None):
        url = lcm_url if lcm_url is not None else os.environ.get("LCM_DEFAULT_URL", "")
        if (url == "" or url.startswith("udpm://")) and not qgbus.in_private_bus() \
                and os.environ.get("QG_ALLOW_NETWORK") != "1":
            raise RuntimeError("refusing UDP multicast outside a private bus: run inside "
                               "scripts/privbus, or set QG_ALLOW_NETWORK=1 on a robot's own network")
        if queue < 1:
            raise ValueError("queue must be >= 1")
        self.lc = lcm.LCM(url) if url else lcm.LCM()
        self.instance_id = instance_id or f"{self.role}-{socket.gethostname()}-{os.getpid()}"
        self.queue_limit = queue
        self.period = heartbeat_period
        self._prefix, self._suffix = prefix, suffix
        self._lock = threading.Condition()
        self._queue = collections.deque()
        self._seen = {}            # (sender, request_id) -> [hash, done, result bytes]
        self._current = ""
        self._busy = False
        self._stopping = False
        self._report = None
        self.done = 0
        self.failed = 0
        self._started = time.monotonic()
        sub = self.lc.subscribe(self._ch("QG_EXECUTE_REQUEST"), self._on_request)
        sub.set_queue_capacity(2048)  # LCM's default (30) drops a burst before the handler sees it

    # -- to override
    def run_trial(self, req, report):  # pragma: no cover - the driver's part
        raise TrialRefused(S.ERROR_UNSUPPORTED, "this executor runs no trials")

    # -- plumbing
    def _ch(self, base):
        return qgbus.channel(base, self._prefix, self._suffix)

    def _publish(self, base, msg):
        self.lc.publish(self._ch(base), msg.encode())

    def _status(self, req, phase, status, message, progress=0.0, sim_t=0.0, wall_t=0.0):
        s = quadgrasp.execute_status()
        s.utime = _now_us()
        s.request_id, s.sender, s.responder = req.request_id, req.sender, self.instance_id
        s.object_id, s.candidate_id = req.object_id, req.candidate.candidate_id
        s.phase, s.status, s.message = phase, status, message
        s.progress, s.sim_time_s, s.wall_time_s = progress, sim_t, wall_t
        self._publish("QG_EXECUTE_STATUS", s)

    def _result(self, req, status, message, reason=TR.REASON_ERROR, phase=ES.FAILED, **fields):
        r = quadgrasp.trial_result()
        r.utime = _now_us()
        r.request_id, r.sender, r.responder = req.request_id, req.sender, self.instance_id
        r.object_id, r.candidate_id = req.object_id, req.candidate.candidate_id
        r.status, r.message = status, message
        r.failure_reason = reason
        r.failure_message = message if status != S.OK else ""
        r.phase_reached = phase
        for k, v in fields.items():
            setattr(r, k, v)
        return r

    def _finish(self, key, req, result):
        data = result.encode()
        self.lc.publish(self._ch("QG_TRIAL_RESULT"), data)
        with self._lock:
            if result.status == S.OK:
                self.done += 1
            else:
                self.failed += 1
            if key in self._seen:
                self._seen[key][1] = True
                self._seen[key][2] = data

    def _refuse(self, req, status, message):
        self.lc.publish(self._ch("QG_TRIAL_RESULT"), self._result(req, status, message).encode())
        with self._lock:
            self.failed += 1

    def _on_request(self, _channel, data):
        try:
            self._handle(data)
        except Exception as e:  # noqa: BLE001 - the server stays up
            print(f"[{self.instance_id}] internal error handling a request: {e}", flush=True)

    def _handle(self, data):
        prefix = qgbus.read_request_prefix(data)
        try:
            req = qgbus.decode(quadgrasp.execute_request, data)
        except ValueError as e:
            if prefix and prefix.get("request_id"):
                req = quadgrasp.execute_request()
                req.request_id, req.sender = prefix["request_id"], prefix.get("sender", "")
                self._refuse(req, S.ERROR_BAD_REQUEST, f"the execute_request cannot be decoded: {e}")
            return
        if req.target and req.target != self.instance_id:
            return
        if not req.request_id:
            self._refuse(req, S.ERROR_BAD_REQUEST, "request_id is empty: every request needs one (docs/bus.md)")
            return
        key = (req.sender, req.request_id)
        h = _content_hash(data)
        with self._lock:
            seen = self._seen.get(key)
            if seen is not None:
                if seen[0] != h:
                    pass  # answered below, outside the lock
                elif not seen[1]:
                    return  # in progress: its one result will come
                else:
                    stored = quadgrasp.trial_result.decode(seen[2])
                    stored.message = "repeat of an answered request (not run again): " + stored.message
                    stored.utime = _now_us()
                    self.lc.publish(self._ch("QG_TRIAL_RESULT"), stored.encode())
                    return
            else:
                pending = len(self._queue) + (1 if self._busy else 0)
                # The request ahead of all others: the running one, or (the worker has not taken
                # it yet) the head of the queue.
                running = self._current if self._busy else (self._queue[0][1].request_id if self._queue else "")
                if pending >= self.queue_limit:
                    seen = "busy"
                else:
                    self._seen[key] = [h, False, b""]
                    msg = (f"queued: position {pending} behind the running request \"{running}\""
                           if pending else "accepted: starting now")
                    self._queue.append((key, req))
                    self._lock.notify_all()
                    self._status(req, ES.QUEUED, S.OK, msg)
                    return
        if seen == "busy":
            self._refuse(req, S.ERROR_BUSY, f"refused, not queued: the {self.role} is running request "
                         f"\"{running}\" (queue limit {self.queue_limit}); retry later")
        else:
            self._refuse(req, S.ERROR_DUPLICATE, f"request_id \"{req.request_id}\" from \"{req.sender}\" "
                         "was used before with other content: use a new request_id")

    def _work(self):
        while True:
            with self._lock:
                while not self._queue and not self._stopping:
                    self._lock.wait(0.2)
                if not self._queue:
                    return
                key, req = self._queue.popleft()
                self._busy, self._current = True, req.request_id
                report = self._report = Report(self, req)
            t0 = time.monotonic()
            try:
                fields = dict(self.run_trial(req, report) or {})
                cancelled = report.cancelled
                reason = fields.pop("failure_reason", TR.REASON_TIMEOUT if cancelled else TR.REASON_NONE)
                message = fields.pop("message", "done")
                reached = report.last_phase
                if not cancelled:
                    # The last status: DONE when the trial went through, FAILED when the grasp
                    # failed (the request was fine: status OK either way).
                    report.phase("DONE" if reason == TR.REASON_NONE else "FAILED", message, 1.0)
                    if reason == TR.REASON_NONE:
                        reached = ES.DONE
                fields.setdefault("phase_reached", reached)
                failure_message = fields.pop("failure_message", "")
                result = self._result(req, S.ERROR_CANCELLED if cancelled else S.OK,
                                      ("cancelled: the driver is stopping; " if cancelled else "") + message,
                                      reason=reason, phase=reached, **fields)
                result.failure_message = failure_message
            except TrialRefused as e:
                self._status(req, ES.FAILED, e.status, e.message, 1.0)
                result = self._result(req, e.status, e.message)
            except Exception as e:  # noqa: BLE001 - answered, and the server stays up
                self._status(req, ES.FAILED, S.ERROR_INTERNAL, str(e), 1.0)
                result = self._result(req, S.ERROR_INTERNAL, f"internal error: {e}")
            result.wall_time_s = time.monotonic() - t0
            if not result.sim_time_s:
                result.sim_time_s = result.wall_time_s
            self._finish(key, req, result)
            with self._lock:
                self._busy, self._current, self._report = False, "", None

    def _heartbeat(self):
        hb = quadgrasp.heartbeat()
        hb.utime = _now_us()
        hb.role, hb.instance_id, hb.version = self.role, self.instance_id, self.version
        hb.types_hash = qgbus.types_hash()
        hb.hostname, hb.pid = socket.gethostname(), os.getpid()
        hb.uptime_s = time.monotonic() - self._started
        hb.period_s = self.period
        with self._lock:
            hb.queue_length = len(self._queue) + (1 if self._busy else 0)
            hb.busy, hb.current_request_id = self._busy, self._current
            hb.requests_done, hb.requests_failed = self.done, self.failed
        self._publish("QG_HEARTBEAT", hb)

    def serve(self, stop_event):
        """Serve until stop_event is set; then cancel the running trial, answer the queued ones
        ERROR_CANCELLED, and return."""
        worker = threading.Thread(target=self._work, name=f"{self.instance_id}-work", daemon=True)
        worker.start()
        next_beat = time.monotonic()
        while not stop_event.is_set():
            if time.monotonic() >= next_beat:
                self._heartbeat()
                next_beat = time.monotonic() + self.period
            try:
                self.lc.handle_timeout(50)
            except OSError:  # a signal interrupted the wait (the stop request), or a bad read
                if not stop_event.is_set():
                    time.sleep(0.01)
        with self._lock:
            self._stopping = True
            left = list(self._queue)
            self._queue.clear()
            if self._report is not None:
                self._report.cancelled = True
            self._lock.notify_all()
        for key, req in left:
            self._finish(key, req, self._result(req, S.ERROR_CANCELLED,
                                                f"cancelled before it ran: the {self.role} is stopping"))
        worker.join()
        self._heartbeat()
