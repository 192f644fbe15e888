"""The quadgrasp message types in Python: structure rules, round trips of every type, strict
decoding of truncated / foreign / corrupted data, the shared status codes, channel names, and
an in-process memq:// publish/subscribe. No network is used."""
import glob
import os
import re
import struct
import time

import lcm
import pytest

import quadgrasp
import qgbus
from qg_fill import PRIMITIVES, default_leaves, fill, plain, struct_class

LCMTYPES_DIR = os.path.join(os.path.dirname(__file__), "..", "..", "lcmtypes")

EXPECTED_TYPES = {
    "status", "mesh_data", "object_load", "object_status", "planner_settings", "plan_request",
    "grasp_candidate", "grasp_plan", "execute_request", "execute_status", "trial_result",
    "arm_state", "snapshot_request", "snapshot", "heartbeat",
}
REQUESTS = {"object_load", "plan_request", "execute_request", "snapshot_request"}
REPLIES = {"object_status", "grasp_plan", "execute_status", "trial_result", "arm_state", "snapshot"}
NESTED_ONLY = {"status", "mesh_data", "planner_settings", "grasp_candidate"}

ALL = sorted(EXPECTED_TYPES)


def cls_of(name):
    return getattr(quadgrasp, name)


# ---------------------------------------------------------------- structure

def test_every_type_generated_and_listed():
    lcm_files = {os.path.splitext(os.path.basename(p))[0]
                 for p in glob.glob(os.path.join(LCMTYPES_DIR, "*.lcm"))}
    assert lcm_files == EXPECTED_TYPES
    generated = {n for n in dir(quadgrasp) if hasattr(getattr(quadgrasp, n), "_get_packed_fingerprint")}
    assert generated == EXPECTED_TYPES
    assert set(qgbus.TYPE_NAMES) == EXPECTED_TYPES and len(qgbus.TYPE_NAMES) == len(EXPECTED_TYPES)
    cmake = open(os.path.join(LCMTYPES_DIR, "CMakeLists.txt")).read()
    listed = re.search(r"set\(QG_LCM_TYPES\s+([^)]*)\)", cmake).group(1).split()
    assert set(listed) == EXPECTED_TYPES


@pytest.mark.parametrize("name", ALL)
def test_structure_rules(name):
    cls = cls_of(name)
    assert cls.__slots__[0] == "utime" and cls.__typenames__[0] == "int64_t"
    for t in cls.__typenames__:  # e.g. `bool` instead of `boolean` would become quadgrasp.bool
        assert t in PRIMITIVES or (t.startswith("quadgrasp.") and
                                   t.split(".", 1)[1] in EXPECTED_TYPES), f"{name}: unknown type {t}"
    if name in REQUESTS:
        assert list(cls.__slots__[1:4]) == ["request_id", "sender", "target"]
    if name in REPLIES:
        assert list(cls.__slots__[1:4]) == ["request_id", "sender", "responder"]
    if name in REQUESTS | REPLIES:
        assert list(cls.__typenames__[1:4]) == ["string"] * 3


@pytest.mark.parametrize("name", ALL)
def test_status_constants_consistent(name):
    """Any OK / ERROR_* constant anywhere equals the shared one in quadgrasp.status."""
    for attr in dir(cls_of(name)):
        if attr == "OK" or attr.startswith("ERROR_"):
            assert getattr(cls_of(name), attr) == getattr(quadgrasp.status, attr), (name, attr)


def test_status_codes():
    codes = {a: getattr(quadgrasp.status, a) for a in dir(quadgrasp.status)
             if a == "OK" or a.startswith("ERROR_")}
    assert {"OK", "ERROR_BAD_REQUEST", "ERROR_NOT_FOUND", "ERROR_MESH", "ERROR_TOO_LARGE",
            "ERROR_DUPLICATE", "ERROR_INTERNAL"} <= set(codes)
    assert codes["OK"] == 0
    assert sorted(codes.values()) == list(range(len(codes)))  # distinct, dense
    for a, v in codes.items():
        assert qgbus.status_name(v) == a
    assert qgbus.status_name(99) == "UNKNOWN"
    assert quadgrasp.status.MAX_MESSAGE_BYTES == 8 * 1024 * 1024


def test_other_constant_groups_distinct():
    g = quadgrasp.grasp_candidate
    assert len({g.ELLIPSOID, g.CYLINDER, g.HYPERBOLOID, g.CONSTRICTION}) == 4
    assert len({g.PARABOLOID, g.PARABOLIC_CYLINDER, g.HYPERBOLIC_PARABOLOID}) == 3
    assert g.CC1 != g.CC2
    e = quadgrasp.execute_status
    phases = [e.QUEUED, e.PLANNING_PATH, e.PRE_GRASP, e.APPROACH, e.CLOSE, e.LIFT, e.HOLD,
              e.DISTURB, e.DONE, e.FAILED]
    assert phases == list(range(10))
    assert max(phases) < 31  # fits execute_request.snapshot_flags bits


# ---------------------------------------------------------------- round trips

@pytest.mark.parametrize("name", ALL)
def test_roundtrip_every_field(name):
    cls = cls_of(name)
    msg = fill(cls, seed=3)
    assert default_leaves(msg) == []  # the filler really set every field
    data = msg.encode()
    for decoded in (cls.decode(data), qgbus.decode(cls, data)):
        assert plain(decoded) == plain(msg)
        assert decoded.encode() == data


@pytest.mark.parametrize("name", ALL)
def test_roundtrip_defaults(name):
    cls = cls_of(name)
    data = cls().encode()
    assert plain(qgbus.decode(cls, data)) == plain(cls())


def test_large_mesh_roundtrip_and_size():
    """A 100k-triangle inline mesh is about 2.4 MB: under the 8 MB limit."""
    m = quadgrasp.object_load()
    m.request_id, m.sender, m.object_id = "r1", "test", "big"
    v, t = 50002, 100000
    m.mesh.num_vertices, m.mesh.num_coords = v, 3 * v
    m.mesh.xyz = [k * 1e-3 for k in range(3 * v)]
    m.mesh.num_triangles, m.mesh.num_indices = t, 3 * t
    m.mesh.indices = [k % v for k in range(3 * t)]
    data = m.encode()
    assert 2_000_000 < len(data) < quadgrasp.status.MAX_MESSAGE_BYTES
    back = qgbus.decode(quadgrasp.object_load, data)
    assert list(back.mesh.xyz) == m.mesh.xyz and list(back.mesh.indices) == m.mesh.indices


# ---------------------------------------------------------------- malformed data

def _prefix_lengths(n):
    if n <= 2000:
        return range(n)
    return sorted(set(range(0, 200)) | set(range(200, n, 7)) | set(range(n - 50, n)))


@pytest.mark.parametrize("name", ALL)
def test_truncated_raises_value_error(name):
    cls = cls_of(name)
    data = fill(cls, seed=5).encode()
    for n in _prefix_lengths(len(data)):
        with pytest.raises(ValueError):
            qgbus.decode(cls, data[:n])
    # the generated decoder alone raises for truncation inside numbers, strings' length...
    with pytest.raises((ValueError, struct.error)):
        cls.decode(data[:12])


@pytest.mark.parametrize("name", ALL)
def test_wrong_fingerprint_raises_value_error(name):
    cls = cls_of(name)
    data = fill(cls, seed=6).encode()
    for i in range(8):
        bad = bytearray(data)
        bad[i] ^= 0x5A
        with pytest.raises(ValueError):
            cls.decode(bytes(bad))
        with pytest.raises(ValueError):
            qgbus.decode(cls, bytes(bad))


def test_other_types_bytes_raise_value_error():
    data = fill(quadgrasp.heartbeat).encode()
    with pytest.raises(ValueError):
        quadgrasp.object_load.decode(data)
    with pytest.raises(ValueError):
        qgbus.decode(quadgrasp.object_load, data)


def test_trailing_bytes_and_bad_sizes_raise_value_error():
    m = fill(quadgrasp.mesh_data)
    data = m.encode()
    with pytest.raises(ValueError):
        qgbus.decode(quadgrasp.mesh_data, data + b"\0")
    # fingerprint(8) utime(8) num_vertices(4) num_coords(4)
    for bad_count in (-1, 1 << 30, len(m.xyz) + 1):
        bad = data[:20] + struct.pack(">i", bad_count) + data[24:]
        with pytest.raises(ValueError):
            qgbus.decode(quadgrasp.mesh_data, bad)
    # a snapshot whose byte array is cut short (the generated decoder accepts it silently)
    s = fill(quadgrasp.snapshot)
    s.data = bytes(range(1, 201))
    s.size = 200
    s.caption = ""
    cut = s.encode()[:-60]
    with pytest.raises(ValueError):
        qgbus.decode(quadgrasp.snapshot, cut)
    for garbage in (b"", b"\0" * 7, b"\xff" * 64):
        with pytest.raises(ValueError):
            qgbus.decode(quadgrasp.grasp_plan, garbage)


# ---------------------------------------------------------------- helpers

def test_channel_names(monkeypatch):
    monkeypatch.delenv("QG_CHANNEL_PREFIX", raising=False)
    monkeypatch.delenv("QG_CHANNEL_SUFFIX", raising=False)
    assert qgbus.channel("QG_OBJECT_LOAD") == "QG_OBJECT_LOAD"
    assert qgbus.channel("QG_OBJECT_LOAD", "RIG2_", "_A") == "RIG2_QG_OBJECT_LOAD_A"
    monkeypatch.setenv("QG_CHANNEL_PREFIX", "LAB_")
    monkeypatch.setenv("QG_CHANNEL_SUFFIX", "_2")
    assert qgbus.channel("QG_HEARTBEAT") == "LAB_QG_HEARTBEAT_2"
    with pytest.raises(ValueError):
        qgbus.channel("QG_HEARTBEAT", prefix="lab-")
    for base, cls in qgbus.CHANNELS.items():
        assert re.fullmatch(r"QG_[A-Z0-9_]+", base)
    published = {cls.__name__ for cls in qgbus.CHANNELS.values()}
    assert published == EXPECTED_TYPES - NESTED_ONLY
    assert len(published) == len(qgbus.CHANNELS)


def test_types_hash_is_xor_of_fingerprints():
    h = 0
    for name in EXPECTED_TYPES:
        h ^= struct.unpack(">Q", cls_of(name)._get_packed_fingerprint())[0]
    assert qgbus.types_hash() == struct.unpack(">q", struct.pack(">Q", h))[0]
    hb = quadgrasp.heartbeat()
    hb.types_hash = qgbus.types_hash()
    hb.encode()  # fits int64_t


def test_memq_publish_subscribe_in_process():
    lc = lcm.LCM("memq://")
    got = []
    sub = lc.subscribe("QG_GRASP_PLAN", lambda ch, data: got.append(qgbus.decode(quadgrasp.grasp_plan, data)))
    sent = [fill(quadgrasp.grasp_plan, seed=s) for s in (1, 2, 3)]
    for m in sent:
        lc.publish("QG_GRASP_PLAN", m.encode())
    deadline = time.monotonic() + 5
    while len(got) < len(sent) and time.monotonic() < deadline:
        lc.handle_timeout(100)
    lc.unsubscribe(sub)
    assert [plain(m) for m in got] == [plain(m) for m in sent]
