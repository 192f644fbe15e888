"""The planner daemon on the private bus (run through scripts/privbus; CTest planner_bus).

- load -> plan -> snapshot of bundled objects through the Python client, the PNGs decoded;
- a bus log written by lcm-logger and decoded afterwards;
- bad and hostile input, each answered with an error reply while the daemon keeps answering;
- kill -9 during a plan: the client times out (no hang), a restarted daemon serves the same
  request; SIGTERM/SIGINT stop it cleanly; channel prefixes; plugins of the wrong API version.
"""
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
import quadgrasp  # noqa: E402
import qgbus  # noqa: E402
import bus_procs  # noqa: E402
from bus_procs import planner_exe  # noqa: E402
from qgorch.client import BusError, BusTimeout, PlannerClient, ResponderLost, settings  # noqa: E402

MODELS = os.path.join(REPO, "models")
S = quadgrasp.status
FAST = dict(error_levels_m=[1e-3])  # one clustering level: quicker plans in tests


def require_privbus():
    bus_procs.require_privbus("test_planner_bus.py")


def Daemon(instance_id, *args):
    """A quadgrasp_planner with its log in a file."""
    return bus_procs.Daemon.of(planner_exe(), instance_id, *args)


@pytest.fixture(scope="module")
def daemon():
    require_privbus()
    d = Daemon("qgtest-planner", "--max-triangles", "20000", "--heartbeat-period", "0.2")
    yield d
    rc = d.stop()
    assert rc == 0, d.text()


@pytest.fixture
def client(daemon):
    c = PlannerClient(target=daemon.instance_id, resend_s=1.0)
    c.wait_for_planner(timeout=15, instance_id=daemon.instance_id)
    yield c
    c.close()


def test_load_plan_three_objects(client):
    for name in ("pet_bottle_2", "tokkuri", "duck"):
        st = client.load(name, uri=f"objects/{name}.ply")
        assert st.status == S.OK and st.num_triangles > 2000 and st.closed, st.message
        assert st.responder == "qgtest-planner" and st.sender == client.sender
        plan = client.plan(name, settings(**FAST))
        assert plan.status == S.OK, plan.message
        assert plan.object_id == name and plan.mesh_hash == st.mesh_hash
        assert plan.num_valid > 0 and plan.num_candidates == plan.num_valid
        ranks = [c.rank for c in plan.candidates]
        assert ranks == list(range(1, plan.num_valid + 1))
        scores = [c.score for c in plan.candidates]
        # by score, descending; scores within 1e-9 m are ties ranked by clearance
        assert all(a >= b - 1e-9 for a, b in zip(scores, scores[1:])), scores
        for c in plan.candidates:
            assert c.status == quadgrasp.grasp_candidate.VALID and c.reason == ""
            assert abs(math.hypot(*c.quaternion) - 1) < 1e-9
            assert c.num_contacts == 2 and all(a > 0 for a in c.contact_area_m2)
            assert c.stability_index > 0 and c.reachable
        # The same plan again comes from the whole-plan cache, identical.
        again = client.plan(name, settings(**FAST))
        assert again.cached and [c.candidate_id for c in again.candidates] == \
            [c.candidate_id for c in plan.candidates]
        # A snapshot of the best grasp: a real PNG with the object pinched between the pads.
        best = plan.candidates[0]
        snap = client.snapshot(name, candidate_id=best.candidate_id, plan_request_id=again.request_id,
                               width=480, height=360)
        assert snap.status == S.OK and snap.format == "png" and snap.size == len(snap.data)
        assert snap.candidate_id == best.candidate_id and snap.view == "grasp"
        img = decode_png(snap.data)
        assert img.shape[1] == snap.width == 480 and img.shape[0] == snap.height >= 360
        check_pinch(img, name)
        sheet = client.snapshot(name, view="sheet", width=900, height=260)
        img = decode_png(sheet.data)
        assert img.shape[1] >= 880
        assert nonwhite(img[:260, :290]) > 0.05 * 260 * 290, "cluster panel is empty"


def test_the_loaded_mass_sets_the_lift_check(client):
    """object_load's mass is the weight the planner's valid grasps must carry at the planned
    press (docs/method.md section 7): the same mesh loaded heavy and light plans differently,
    not from one cache entry, and the heavy plan's lost candidates say why."""
    plans = {}
    for oid, mass in (("pb_light", 0.001), ("pb_heavy", 3.0)):
        st = client.load(oid, uri="objects/pet_bottle_2.ply", mass_kg=mass)
        assert st.status == S.OK and abs(st.mass_kg - mass) < 1e-12, st.message
        plans[oid] = client.plan(oid, settings(include_excluded=True, **FAST))
        assert plans[oid].status == S.OK, plans[oid].message
    light, heavy = plans["pb_light"], plans["pb_heavy"]
    assert light.mesh_hash == heavy.mesh_hash and not heavy.cached
    assert 0 < heavy.num_valid < light.num_valid, (heavy.num_valid, light.num_valid)
    valid_light = {c.candidate_id for c in light.candidates if c.status == quadgrasp.grasp_candidate.VALID}
    lost = [c for c in heavy.candidates if c.candidate_id in valid_light and
            c.status != quadgrasp.grasp_candidate.VALID]
    assert len(lost) == light.num_valid - heavy.num_valid
    for c in lost:
        assert c.status == quadgrasp.grasp_candidate.EXCLUDED_UNSTABLE, c.reason
        assert "cannot carry its weight at the planned press" in c.reason and "3000 g" in c.reason, c.reason


def test_a_bundled_object_keeps_its_manifest_mass(client):
    """Loaded by uri with mass_kg 0, a bundled object weighs its manifest mass (not density x
    volume: 0.389 kg for the tokkuri), and object_status says where the mass came from."""
    import json
    man = {o["name"]: o for o in json.load(open(os.path.join(MODELS, "objects", "manifest.json")))}
    st = client.load("tok_manifest", uri="objects/tokkuri.ply")
    assert st.status == S.OK, st.message
    assert st.mass_kg == man["tokkuri"]["mass_kg"] == 0.268, st.mass_kg
    assert "mass 0.268 kg from the manifest " in st.message and "objects/manifest.json (tokkuri)" in st.message
    given = client.load("tok_given", uri="objects/tokkuri.ply", mass_kg=0.5)
    assert given.mass_kg == 0.5 and "mass 0.5 kg given" in given.message, given.message
    # The same mesh inline is no bundled file: density x volume, and the message says so.
    import trimesh
    m = trimesh.load(os.path.join(MODELS, "objects", "tokkuri.ply"), force="mesh", process=False)
    inl = client.load("tok_inline", vertices=m.vertices, triangles=m.faces)
    assert inl.status == S.OK and inl.mesh_hash == st.mesh_hash, inl.message
    assert abs(inl.mass_kg - 1000 * inl.volume_m3) < 1e-9 and "density 1000 kg/m^3 x volume" in inl.message
    real = client.load("real_bottle", uri="real/medicoscopia_bottle.obj", units="cm", up="y")
    assert real.status == S.OK, real.message
    assert real.mass_kg == 0.08 and "real/manifest.json (real/medicoscopia_bottle)" in real.message, real.message


def test_the_same_mesh_inline_plans_as_by_uri(client):
    """File by uri and the same arrays inline (the PLY's own vertex order, doubles): the same
    mesh hash and the same plan, candidate by candidate."""
    import trimesh
    m = trimesh.load(os.path.join(MODELS, "objects", "tokkuri.ply"), force="mesh", process=False)
    a = client.load("tok_a", uri="objects/tokkuri.ply", mass_kg=0.268)
    b = client.load("tok_b", vertices=m.vertices, triangles=m.faces, mass_kg=0.268)
    assert a.status == S.OK and b.status == S.OK and a.mesh_hash == b.mesh_hash
    pa = client.plan("tok_a", settings(include_excluded=True, include_unreachable=True, include_colliding=True, **FAST))
    pb = client.plan("tok_b", settings(include_excluded=True, include_unreachable=True, include_colliding=True, **FAST))
    assert pa.status == S.OK and pb.status == S.OK
    assert (pa.num_generated, pa.num_valid) == (pb.num_generated, pb.num_valid) and pa.num_valid > 0
    key = lambda c: (c.candidate_id, c.status, c.rank, c.surface_type, tuple(c.position_m), c.stability_index)  # noqa: E731
    assert [key(c) for c in pa.candidates] == [key(c) for c in pb.candidates]


def test_the_up_axis_turns_and_stands_the_mesh(client):
    """object_load.up_axis: a Y-up file turned to z and stood on z = 0; a bad value refused."""
    st = client.load("bottle_y", uri="real/medicoscopia_bottle.obj", units="cm", up="y")
    assert st.status == S.OK, st.message
    assert st.bbox_min_m[2] == 0.0 and abs(st.bbox_max_m[2] - 0.0867) < 0.001, (st.bbox_min_m, st.bbox_max_m)
    assert "y up (given) turned to z, stood on z = 0" in st.message, st.message
    lying = client.load("bottle_z", uri="real/medicoscopia_bottle.obj", units="cm", up="z")
    assert abs(lying.bbox_max_m[1] - lying.bbox_min_m[1] - 0.0867) < 0.001  # as the file has it
    bad = client.load("bottle_w", uri="real/medicoscopia_bottle.obj", units="cm", up=9, check=False)
    assert bad.status == S.ERROR_BAD_REQUEST
    assert bad.message == "up_axis must be one of UP_FILE, UP_X, UP_Y, UP_Z (0..3), got 9"


def test_bus_log_written_and_decoded(daemon, tmp_path):
    log = tmp_path / "bus.lcmlog"
    logger = subprocess.Popen(["lcm-logger", "-q", "-f", str(log)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(0.5)  # let the logger subscribe
        with PlannerClient(target=daemon.instance_id) as c:
            c.wait_for_planner(timeout=15, instance_id=daemon.instance_id)
            c.load("salt", uri="objects/salt_shaker.ply")
            plan = c.plan("salt", settings(**FAST))
            rid = plan.request_id
        time.sleep(0.5)
    finally:
        logger.send_signal(signal.SIGINT)
        logger.wait(10)
    seen = {}
    for ev in lcm.EventLog(str(log), "r"):
        cls = qgbus.CHANNELS.get(ev.channel)
        if cls is None:
            continue
        msg = qgbus.decode(cls, ev.data)  # every logged message decodes strictly
        seen.setdefault(ev.channel, []).append(msg)
    assert any(m.request_id == rid for m in seen["QG_PLAN_REQUEST"])
    replies = [m for m in seen["QG_GRASP_PLAN"] if m.request_id == rid]
    assert len(replies) == 1 and replies[0].num_valid == plan.num_valid
    assert any(m.object_id == "salt" for m in seen["QG_OBJECT_STATUS"])
    assert any(h.instance_id == daemon.instance_id for h in seen["QG_HEARTBEAT"])


def decode_png(data):
    import io
    import numpy as np
    from PIL import Image
    im = Image.open(io.BytesIO(bytes(data)))
    assert im.format == "PNG"
    return np.asarray(im.convert("RGB")).astype(int)


def nonwhite(img):
    return int(((img < 235).any(axis=2)).sum())


def check_pinch(img, name):
    """Both pads are drawn (pad 0 red, pad 1 blue), apart, and the object lies between them."""
    import numpy as np
    view = img[:, : int(img.shape[1] * 0.8)]  # the pressure insets are at the right
    r, g, b = view[..., 0], view[..., 1], view[..., 2]
    red = (r > 150) & (g < 90) & (b < 90)
    blue = (b > 150) & (r < 90) & (g < 140)
    assert red.sum() > 40 and blue.sum() > 40, f"{name}: pads not visible ({red.sum()} red, {blue.sum()} blue px)"
    ry, rx = np.argwhere(red).mean(axis=0)
    by, bx = np.argwhere(blue).mean(axis=0)
    assert abs(rx - bx) > 15, f"{name}: the pads overlap in the picture"
    # Along the segment between the pad centres, most pixels are the object (not white).
    t = np.linspace(0.2, 0.8, 25)
    xs = (rx + t * (bx - rx)).astype(int)
    ys = (ry + t * (by - ry)).astype(int)
    between = view[ys, xs]
    covered = ((between < 235).any(axis=1)).mean()
    assert covered > 0.8, f"{name}: only {covered:.0%} of the line between the pads is the object"


class Raw:
    """Publishes raw bytes and collects the replies by request id."""

    def __init__(self):
        self.lc = lcm.LCM()
        self.replies = []
        self.lock = threading.Lock()
        self.subs = [self.lc.subscribe(base, self._handler(qgbus.CHANNELS[base]))
                     for base in ("QG_OBJECT_STATUS", "QG_GRASP_PLAN", "QG_SNAPSHOT")]
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._loop, daemon=True)
        self.thread.start()

    def _handler(self, cls):
        def h(_ch, data):
            with self.lock:
                self.replies.append(qgbus.decode(cls, data))
        return h

    def _loop(self):
        while not self.stop.is_set():
            self.lc.handle_timeout(50)

    def send(self, channel, data, request_id, timeout=10.0):
        self.lc.publish(channel, data)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                got = [r for r in self.replies if r.request_id == request_id]
            if got:
                time.sleep(0.2)  # a second reply would be a bug: give it the chance to show
                with self.lock:
                    return [r for r in self.replies if r.request_id == request_id]
            time.sleep(0.02)
        return []

    def close(self):
        self.stop.set()
        self.thread.join(2)


def plan_bytes(rid, object_id, **fields):
    r = quadgrasp.plan_request()
    r.request_id, r.sender, r.target, r.object_id = rid, "raw", "qgtest-planner", object_id
    r.settings = settings(**fields)
    return r.encode()


def load_bytes(rid, object_id, uri="", mesh=None):
    r = quadgrasp.object_load()
    r.request_id, r.sender, r.target, r.object_id, r.uri = rid, "raw", "qgtest-planner", object_id, uri
    if mesh is not None:
        r.mesh = mesh
    r.units = quadgrasp.object_load.UNITS_M
    return r.encode()


def test_hostile_input_gets_error_replies_and_the_daemon_stays_up(daemon, client):
    client.load("bowl", uri="objects/bowl.ply")
    raw = Raw()
    try:
        def one(channel, data, rid):
            got = raw.send(channel, data, rid)
            assert len(got) == 1, f"{rid}: expected exactly one reply, got {len(got)}"
            assert got[0].sender == "raw" and got[0].responder == "qgtest-planner"
            return got[0]

        # truncated message
        full = load_bytes("h-trunc", "bowl2", uri="objects/bowl.ply")
        r = one("QG_OBJECT_LOAD", full[: len(full) - 7], "h-trunc")
        assert r.status == S.ERROR_BAD_REQUEST and "truncated" in r.message
        # lengths that lcm-gen's C++ decoder trusted (lcmtypes/harden.cmake): a string of length
        # INT_MIN (it read 2 GB past the buffer: SIGSEGV), a mesh claiming 2^31 - 1 coordinates
        # in a 100-byte message (it allocated and zeroed 16 GB before reading them)
        import struct
        good = load_bytes("h-strlen", "bowl3", uri="objects/bowl.ply")
        # fingerprint, utime, request_id, sender, target: object_id's length next (the request's
        # prefix still reads, so the reply can be addressed)
        at = 8 + 8 + sum(4 + len(x) + 1 for x in ("h-strlen", "raw", "qgtest-planner"))
        bad = good[:at] + struct.pack(">i", -2 ** 31) + good[at + 4:]
        r = one("QG_OBJECT_LOAD", bad, "h-strlen")
        assert r.status == S.ERROR_BAD_REQUEST, r.message
        m = quadgrasp.object_load.decode(load_bytes("h-coords", "bowl4"))
        m.mesh.num_vertices = 0x11223344  # a marker: num_coords follows it
        enc = bytearray(m.encode())
        nv = enc.find(struct.pack(">i", 0x11223344))
        enc[nv:nv + 8] = struct.pack(">ii", 2 ** 31 - 1, 2 ** 31 - 1)
        r = one("QG_OBJECT_LOAD", bytes(enc), "h-coords")
        assert r.status == S.ERROR_BAD_REQUEST, r.message
        # wrong fingerprint: a plan_request on the object_load channel
        r = one("QG_OBJECT_LOAD", plan_bytes("h-fp", "bowl"), "h-fp")
        assert r.status == S.ERROR_BAD_REQUEST and "wrong fingerprint" in r.message
        # unknown object id
        r = one("QG_PLAN_REQUEST", plan_bytes("h-unknown", "no_such_object", **FAST), "h-unknown")
        assert r.status == S.ERROR_NOT_FOUND and "no_such_object" in r.message
        # NaN pose
        r = one("QG_PLAN_REQUEST", plan_bytes("h-nan", "bowl", placement_position_m=[0.7, math.nan, 0.1], **FAST),
                "h-nan")
        assert r.status == S.ERROR_BAD_REQUEST and "placement" in r.message
        # a URI outside the model roots
        r = one("QG_OBJECT_LOAD", load_bytes("h-uri", "passwd", uri="../../../../etc/passwd"), "h-uri")
        assert r.status == S.ERROR_FORBIDDEN and "outside the model roots" in r.message
        r = one("QG_OBJECT_LOAD", load_bytes("h-uri2", "passwd", uri="file:///etc/passwd"), "h-uri2")
        assert r.status == S.ERROR_FORBIDDEN
        # a mesh over the size limit (the daemon runs with --max-triangles 20000)
        import numpy as np
        from qgorch.client import mesh_data
        n = 25000
        tri = np.arange(3 * n).reshape(n, 3)
        verts = np.random.default_rng(0).normal(size=(3 * n, 3)) * 0.05
        r = one("QG_OBJECT_LOAD", load_bytes("h-big", "big", mesh=mesh_data(verts, tri)), "h-big")
        assert r.status == S.ERROR_TOO_LARGE and "20000" in r.message
        # absurd planner settings
        for rid, fields in (("h-mu", dict(friction_mu=-1)), ("h-stroke", dict(stroke_m=1e6)),
                            ("h-depth", dict(pad_depth_m=4.0)), ("h-levels", dict(error_levels_m=[50.0])),
                            ("h-mask", dict(surface_types=1 << 12))):
            r = one("QG_PLAN_REQUEST", plan_bytes(rid, "bowl", **fields), rid)
            assert r.status == S.ERROR_BAD_REQUEST, (rid, r.message)
        # duplicate request id: the same content is answered again from the stored reply (not
        # redone, and said so); other content under the same id is ERROR_DUPLICATE
        first = one("QG_PLAN_REQUEST", plan_bytes("h-dup", "bowl", **FAST), "h-dup")
        assert first.status == S.OK
        with raw.lock:
            raw.replies.clear()
        again = one("QG_PLAN_REQUEST", plan_bytes("h-dup", "bowl", **FAST), "h-dup")
        assert again.status == S.OK and again.message.startswith("repeat of an answered request")
        assert [c.candidate_id for c in again.candidates] == [c.candidate_id for c in first.candidates]
        with raw.lock:
            raw.replies.clear()
        other = one("QG_PLAN_REQUEST", plan_bytes("h-dup", "bowl", pad_depth_m=0.001, **FAST), "h-dup")
        assert other.status == S.ERROR_DUPLICATE and "other content" in other.message
        # garbage nobody can answer: ignored, logged
        raw.lc.publish("QG_PLAN_REQUEST", b"\x01\x02\x03")
        raw.lc.publish("QG_SNAPSHOT_REQUEST", os.urandom(40))
        time.sleep(0.3)
    finally:
        raw.close()
    # still up and answering
    assert daemon.alive()
    plan = client.plan("bowl", settings(**FAST))
    assert plan.status == S.OK and plan.num_valid > 0
    hb = client.planners()[daemon.instance_id]
    assert hb.requests_failed >= 12 and hb.objects_loaded >= 1
    assert "ignored an unreadable" in daemon.text()


def test_client_errors_are_raised_with_the_status(client):
    with pytest.raises(BusError) as e:
        client.plan("never_loaded", settings(**FAST))
    assert e.value.status == S.ERROR_NOT_FOUND and "never_loaded" in str(e.value)
    reply = client.plan("never_loaded", check=False)
    assert reply.status == S.ERROR_NOT_FOUND


def test_kill9_during_plan_then_restart(tmp_path):
    require_privbus()
    iid = "qgtest-victim"
    d = Daemon(iid, "--heartbeat-period", "0.05")
    try:
        with PlannerClient(target=iid, resend_s=0.5) as c:
            c.wait_for_planner(timeout=15, instance_id=iid)
            c.load("squeeze", uri="objects/squeeze_bottle.ply")
            rid = c.new_request_id()
            result = {}

            def ask():
                try:
                    # A generous wait: only the heartbeat watch can end it this early.
                    result["reply"] = c.plan("squeeze", no_cache=True, timeout=60.0, request_id=rid)
                except BusTimeout as e:
                    result["timeout"] = e

            th = threading.Thread(target=ask)
            th.start()
            # Kill it while its heartbeat says it is working on our request.
            deadline = time.monotonic() + 5
            while time.monotonic() < deadline:
                hb = c.planners().get(iid)
                if hb is not None and hb.busy and hb.current_request_id == rid:
                    break
                time.sleep(0.01)
            else:
                pytest.fail("the planner never reported being busy with the plan")
            d.proc.send_signal(signal.SIGKILL)
            d.proc.wait(5)
            th.join(30)
            assert not th.is_alive(), "the client hung"
            # The mechanism, not a clock: the client gave up because the planner's heartbeats
            # stopped (ResponderLost), long before its 60 s wait ran out.
            assert isinstance(result.get("timeout"), ResponderLost), f"expected the planner lost, got {result}"
            assert iid in str(result["timeout"]) and "sent no heartbeat" in str(result["timeout"])

            d = Daemon(iid, "--heartbeat-period", "0.05")
            c.wait_for_planner(timeout=15, instance_id=iid)
            # The restarted planner starts empty: load again, then the same request id.
            deadline = time.monotonic() + 5
            while c.planners().get(iid) is None or c.planners()[iid].uptime_s > 5:
                assert time.monotonic() < deadline
                time.sleep(0.05)
            c.load("squeeze", uri="objects/squeeze_bottle.ply")
            plan = c.plan("squeeze", no_cache=True, timeout=30.0, request_id=rid)
            assert plan.status == S.OK and plan.request_id == rid and plan.num_valid > 0
    finally:
        assert d.stop() == 0, d.text()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_clean_shutdown(sig):
    require_privbus()
    d = Daemon(f"qgtest-stop-{int(sig)}")
    with PlannerClient(target=d.instance_id) as c:
        c.wait_for_planner(timeout=15, instance_id=d.instance_id)
    assert d.stop(sig) == 0
    assert "down" in d.text()


def test_channel_prefix():
    require_privbus()
    d = Daemon("qgtest-rig2", "--channel-prefix", "RIG2_")
    try:
        with PlannerClient(prefix="RIG2_", target="qgtest-rig2") as c2:
            c2.wait_for_planner(timeout=15, instance_id="qgtest-rig2")
            assert c2.load("bowl", uri="objects/bowl.ply").status == S.OK
        with PlannerClient(prefix="", target="qgtest-rig2") as c0:
            with pytest.raises(BusTimeout):
                c0.load("bowl", uri="objects/bowl.ply", timeout=1.5)
    finally:
        assert d.stop() == 0


def test_plugin_of_another_api_version_is_refused():
    for env, expect in (("QG_FAKE_PLUGIN_V99", "speaks plugin API version 99; this daemon needs version 1"),
                        ("QG_FAKE_PLUGIN_NONE", "is not a quadgrasp planner plugin"),
                        (None, "cannot load plugin")):
        path = os.environ.get(env, "") if env else "/nonexistent/libquadgrasp.so"
        assert path, f"{env} is not set (CTest sets it)"
        r = subprocess.run([planner_exe(), "--plugin", path, "--lcm-url", "memq://"],
                           capture_output=True, text=True, timeout=30)
        assert r.returncode == 3, r.stderr
        assert expect in r.stderr, r.stderr


def test_bad_options_and_the_network_guard():
    r = subprocess.run([planner_exe(), "--queue", "zero"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "--queue" in r.stderr
    r = subprocess.run([planner_exe(), "--frobnicate"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "unknown option '--frobnicate'" in r.stderr
    # The network guard: in a namespace with an interface besides lo (a veth pair inside a
    # nested private namespace, so nothing can leave), the daemon refuses UDP multicast
    # before it opens the bus; with --allow-network it would go on.
    privbus = os.path.join(REPO, "scripts", "privbus")
    r = subprocess.run([privbus, "--new", "sh", "-c",
                        "ip link add qgv0 type veth peer name qgv1 && exec \"$0\" --lcm-url "
                        "'udpm://239.255.76.67:7667?ttl=0'", planner_exe()],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2, r.stderr
    assert "refusing UDP multicast" in r.stderr and "qgv0" in r.stderr, r.stderr


def test_shutdown_answers_the_queue():
    """SIGTERM while a plan runs and two wait: the running one finishes, the queued ones are
    answered ERROR_CANCELLED, the daemon exits 0."""
    require_privbus()
    iid = "qgtest-shutdown"
    d = Daemon(iid, "--heartbeat-period", "0.05")
    raw = Raw()
    try:
        with PlannerClient(target=iid) as c:
            c.wait_for_planner(timeout=15, instance_id=iid)
            c.load("squeeze", uri="objects/squeeze_bottle.ply")
            for i in range(3):
                r = quadgrasp.plan_request()
                r.request_id, r.sender, r.target, r.object_id, r.no_cache = f"q{i}", "raw", iid, "squeeze", True
                raw.lc.publish("QG_PLAN_REQUEST", r.encode())
            deadline = time.monotonic() + 5
            while time.monotonic() < deadline:
                hb = c.planners().get(iid)
                if hb is not None and hb.busy and hb.queue_length == 3:
                    break
                time.sleep(0.01)
            else:
                pytest.fail("the planner never had one running and two queued")
            d.proc.send_signal(signal.SIGTERM)
            assert d.proc.wait(30) == 0, d.text()
        time.sleep(0.3)
        with raw.lock:
            by_id = {}
            for m in raw.replies:
                if m.sender == "raw":
                    by_id.setdefault(m.request_id, []).append(m)
        assert sorted(by_id) == ["q0", "q1", "q2"], by_id.keys()
        assert all(len(v) == 1 for v in by_id.values())
        assert by_id["q0"][0].status == S.OK
        for q in ("q1", "q2"):
            assert by_id[q][0].status == S.ERROR_CANCELLED and "shutting down" in by_id[q][0].message
    finally:
        raw.close()
        if d.alive():
            d.stop()


def test_a_burst_of_1000_requests_gets_1000_replies(daemon, client):
    """LCM drops what its per-subscription queue (30 by default) cannot hold before any handler
    sees it; the daemon raises it, so a burst is answered in full: OK, or BUSY past the daemon's
    own queue (issue 17 item 3)."""
    client.load("bowl", uri="objects/bowl.ply")
    client.plan("bowl", settings(**FAST))  # cached: the burst's plans are quick
    raw = Raw()
    for s in raw.subs:
        s.set_queue_capacity(4096)
    try:
        ids = [f"burst-{k}" for k in range(1000)]
        msgs = [plan_bytes(rid, "bowl", **FAST) for rid in ids]
        t0 = time.monotonic()
        for m in msgs:
            raw.lc.publish("QG_PLAN_REQUEST", m)
        sent_s = time.monotonic() - t0
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            with raw.lock:
                got = {r.request_id: r for r in raw.replies if r.request_id.startswith("burst-")}
            if len(got) == len(ids):
                break
            time.sleep(0.1)
        time.sleep(0.5)  # a second reply to one would be a bug: give it the chance to show
        with raw.lock:
            replies = [r for r in raw.replies if r.request_id.startswith("burst-")]
        statuses = {}
        for r in replies:
            statuses[r.status] = statuses.get(r.status, 0) + 1
        print(f"burst of {len(ids)} sent in {1e3 * sent_s:.0f} ms: {len(replies)} replies, statuses {statuses}")
        assert sorted(r.request_id for r in replies) == sorted(ids), (len(replies), statuses)
        assert set(statuses) <= {S.OK, S.ERROR_BUSY}, statuses
        assert statuses.get(S.OK, 0) > 0
    finally:
        raw.close()


def test_a_file_that_crashes_the_importer_is_an_error_reply(tmp_path):
    """An object_load naming a file inside a model root that crashes assimp: an ERROR_MESH reply,
    the daemon up (issue 17 item 1: the import runs in a helper process)."""
    require_privbus()
    (tmp_path / "crash.ply").write_bytes(open(os.path.join(MODELS, "objects", "teapot.ply"), "rb").read()[:271442])
    d = Daemon("qgtest-crash", "--model-root", str(tmp_path), "--heartbeat-period", "0.2")
    raw = Raw()
    try:
        c = PlannerClient(target=d.instance_id, resend_s=1.0)
        c.wait_for_planner(timeout=15, instance_id=d.instance_id)
        msg = quadgrasp.object_load.decode(load_bytes("crash-1", "crash", uri="crash.ply"))
        msg.target = d.instance_id
        got = raw.send("QG_OBJECT_LOAD", msg.encode(), "crash-1", timeout=60)
        assert len(got) == 1 and got[0].status == S.ERROR_MESH, [(g.status, g.message) for g in got]
        assert "the importer (assimp) crashed on it" in got[0].message, got[0].message
        assert d.proc.poll() is None, d.text()
        c.close()
    finally:
        raw.close()
        assert d.stop() == 0, d.text()
