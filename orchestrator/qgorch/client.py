"""Planner client: load an object, plan it, take a snapshot, over LCM (docs/bus.md).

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


class BusError(RuntimeError):
    """A reply with an error status. .status (int), .status_name, .reply (the message)."""

    def __init__(self, what, reply):
        self.status = reply.status
        self.status_name = qgbus.status_name(reply.status)
        self.reply = reply
        super().__init__(f"{what}: {self.status_name}: {reply.message}")


class BusTimeout(TimeoutError):
    """No reply within the timeout."""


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
        self.sender = sender or f"client-{socket.gethostname()}-{os.getpid()}-{id(self) & 0xffff:x}"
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
        for base, cls in (("QG_OBJECT_STATUS", quadgrasp.object_status),
                          ("QG_GRASP_PLAN", quadgrasp.grasp_plan),
                          ("QG_SNAPSHOT", quadgrasp.snapshot)):
            self._subs.append(self.lc.subscribe(self.channel(base), self._reply_handler(cls)))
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
                if msg.sender == self.sender and msg.request_id in self._waiting \
                        and msg.request_id not in self._replies:
                    self._replies[msg.request_id] = msg
                    self._lock.notify_all()
                else:
                    self.ignored += 1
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

    def request(self, base_channel, msg, timeout, what, check=True):
        """Publish `msg` (its request_id, sender, target set here when empty) and wait for the
        reply with its request_id, re-sending the same bytes every resend_s."""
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
        with self._lock:
            self._waiting.add(rid)
        try:
            while True:
                self.lc.publish(self.channel(base_channel), data)
                next_send = min(deadline, time.monotonic() + self.resend_s)
                with self._lock:
                    while rid not in self._replies and time.monotonic() < next_send:
                        self._lock.wait(max(0.0, next_send - time.monotonic()))
                    reply = self._replies.pop(rid, None)
                if reply is not None:
                    break
                if time.monotonic() >= deadline:
                    raise BusTimeout(f"{what}: no reply to request {rid} from "
                                     f"{self.target or 'any planner'} within {timeout:g} s")
        finally:
            with self._lock:
                self._waiting.discard(rid)
                self._replies.pop(rid, None)
        if check and reply.status != quadgrasp.status.OK:
            raise BusError(what, reply)
        return reply

    # -- the planner's requests
    def load(self, object_id, vertices=None, triangles=None, uri="", units="m", scale=0.0,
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

    # -- who is there
    def planners(self, max_age_s=None):
        """instance_id -> latest heartbeat of the planners heard within 3 periods."""
        now = time.monotonic()
        with self._lock:
            out = {}
            for iid, (t, hb) in self.heartbeats.items():
                age = max_age_s if max_age_s is not None else 3 * max(hb.period_s, 0.05)
                if hb.role == "planner" and now - t <= age:
                    out[iid] = hb
            return out

    def wait_for_planner(self, timeout=10.0, instance_id=None):
        """The first planner heartbeat (of instance_id, when given) heard within timeout."""
        deadline = time.monotonic() + timeout
        with self._lock:
            while True:
                for iid, (_t, hb) in self.heartbeats.items():
                    if hb.role == "planner" and (instance_id is None or iid == instance_id):
                        if hb.types_hash != qgbus.types_hash():
                            raise RuntimeError(f"planner {iid} speaks other message types "
                                               f"(types_hash {hb.types_hash:#x})")
                        return hb
                left = deadline - time.monotonic()
                if left <= 0:
                    raise BusTimeout(f"no planner heartbeat within {timeout:g} s on {self.url or 'the default bus'}")
                self._lock.wait(left)


