"""Cross-process tests over the private bus (UDP multicast inside scripts/privbus).

Run through the private bus, never on the host network:
    scripts/privbus .venv/bin/python -m pytest tests/python/test_bus_crossprocess.py
(CTest's bus_crossprocess does exactly that). Outside it every test FAILS, on purpose.

- scripts/privbus isolates (only lo is up, multicast routed over lo) and passes exit statuses
- C++ qg_bus_probe -> Python: heartbeats, an object_load with a ~1 MB inline mesh, every type
- Python -> C++ echo (sender changed) -> Python, for every published type
- the C++ peer survives undecodable messages
"""
import os
import re
import socket
import subprocess
import sys
import tempfile
import time

import lcm
import numpy as np
import pytest

import quadgrasp
import qgbus
from conftest import PRIVBUS
from qg_fill import default_leaves, fill, plain

PROC_TIMEOUT = 20  # s, hard cap for any child process


def require_privbus():
    if not qgbus.in_private_bus():
        pytest.fail(
            "not inside the private bus: these tests use UDP multicast and must run through "
            "scripts/privbus, e.g.  scripts/privbus .venv/bin/python -m pytest "
            "tests/python/test_bus_crossprocess.py  (or: ctest -R bus_crossprocess)",
            pytrace=False)


def probe_path():
    p = os.environ.get("QG_BUS_PROBE", "")
    if not (p and os.access(p, os.X_OK)):
        pytest.fail("qg_bus_probe not found: build the project and set QG_BUS_PROBE "
                    "(CTest sets it), or QG_BUILD_DIR", pytrace=False)
    return p


def open_bus():
    """The private bus (LCM_DEFAULT_URL set by scripts/privbus); fails outside it, before any
    multicast socket is opened."""
    require_privbus()
    return lcm.LCM()


_chan_seq = iter(range(1, 1 << 30))


def fresh_channel(base):
    """A channel name no other test uses (the namespace is private, but tests share it)."""
    return f"{base}_T{os.getpid()}_{next(_chan_seq)}"


class Collector:
    """Subscribe before starting the peer; then wait() for n messages."""

    def __init__(self, lc, channel, cls):
        self.lc, self.cls, self.got, self.errors = lc, cls, [], []
        self.sub = lc.subscribe(channel, self._on)

    def _on(self, channel, data):
        try:
            self.got.append((qgbus.decode(self.cls, data), len(data)))
        except ValueError as e:
            self.errors.append(str(e))

    def wait(self, n, timeout=10.0):
        deadline = time.monotonic() + timeout
        while len(self.got) < n and time.monotonic() < deadline:
            self.lc.handle_timeout(50)
        self.lc.unsubscribe(self.sub)
        assert not self.errors, self.errors
        assert len(self.got) >= n, f"received {len(self.got)} of {n} {self.cls.__name__} messages"
        return self.got


def run_probe(*args, timeout=PROC_TIMEOUT):
    return subprocess.run([probe_path(), *args], capture_output=True, text=True, timeout=timeout)


def start_probe(*args):
    return subprocess.Popen([probe_path(), *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def finish(proc, timeout=PROC_TIMEOUT):
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        pytest.fail(f"probe did not exit in {timeout} s: {err}")
    return proc.returncode, out, err


def wait_ready(proc, timeout=10.0):
    """Wait for the probe's READY line (it is subscribed)."""
    import selectors
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if sel.select(timeout=max(0.0, deadline - time.monotonic())):
            line = proc.stdout.readline()
            if line.strip() == "READY":
                return
            if line == "":
                break
    proc.kill()
    _, err = proc.communicate()
    pytest.fail(f"probe never became ready: {err}")


def privbus(*args, env=None, timeout=PROC_TIMEOUT):
    return subprocess.run([PRIVBUS, *args], capture_output=True, text=True, timeout=timeout,
                          env=env)


# ---------------------------------------------------------------- scripts/privbus

def test_inside_only_lo_is_up():
    require_privbus()
    out = subprocess.run(["ip", "-o", "link"], capture_output=True, text=True, check=True).stdout
    links = {}
    for line in out.splitlines():
        m = re.match(r"\d+:\s+([^:@]+)[^<]*<([^>]*)>", line)
        assert m, line
        links[m.group(1)] = set(m.group(2).split(","))
    up = sorted(name for name, flags in links.items() if "UP" in flags)
    assert up == ["lo"], out
    assert sorted(links) == ["lo"], out  # no other interface exists at all
    route = subprocess.run(["ip", "route", "show", "224.0.0.0/4"], capture_output=True,
                           text=True, check=True).stdout
    assert "dev lo" in route
    assert os.environ["LCM_DEFAULT_URL"] == os.environ.get("QG_PRIVBUS_URL", qgbus.PRIVBUS_URL)


def test_privbus_exit_status_and_namespaces():
    require_privbus()
    ours = os.readlink("/proc/self/ns/net")
    # joining the current private bus
    r = privbus("--", "sh", "-c", "readlink /proc/self/ns/net; exit 7")
    assert r.returncode == 7 and r.stdout.strip() == ours
    # a new private bus, nested
    r = privbus("--new", "sh", "-c", "readlink /proc/self/ns/net; ip -o link; exit 3")
    assert r.returncode == 3, r.stderr
    lines = r.stdout.strip().splitlines()
    assert lines[0] != ours
    assert len(lines) == 2 and re.match(r"1: lo: <[^>]*\bUP\b", lines[1]), r.stdout
    # without "--" too, and exit 0
    assert privbus("true").returncode == 0
    assert privbus("--new", "false").returncode == 1
    # a command that does not exist
    assert privbus("--new", "/nonexistent/command").returncode == 127
    # --check
    assert privbus("--check").returncode == 0
    env = {k: v for k, v in os.environ.items() if k != "QG_PRIVBUS"}
    r = privbus("--check", env=env)
    assert r.returncode == 1 and "not inside" in r.stderr
    assert privbus("--url").stdout.strip() == os.environ.get("QG_PRIVBUS_URL", qgbus.PRIVBUS_URL)


def test_privbus_url_override():
    require_privbus()
    env = dict(os.environ, QG_PRIVBUS_URL="memq://")
    r = privbus("--new", "sh", "-c", 'echo "$LCM_DEFAULT_URL"', env=env)
    assert r.returncode == 0 and r.stdout.strip() == "memq://"


def test_privbus_reports_unshare_failure():
    require_privbus()
    # (not pytest's tmp_path: under --map-root-user we look like root, and /tmp/pytest-of-root
    # may belong to the real root)
    with tempfile.TemporaryDirectory() as d:
        fake = os.path.join(d, "unshare")
        with open(fake, "w") as f:
            f.write("#!/bin/sh\necho 'unshare: unshare failed: Operation not permitted' >&2\nexit 1\n")
        os.chmod(fake, 0o755)
        env = dict(os.environ, PATH=f"{d}:{os.environ['PATH']}")
        r = privbus("--new", "true", env=env)
    assert r.returncode == 125
    assert "cannot create a private network namespace" in r.stderr
    assert "Operation not permitted" in r.stderr


# ---------------------------------------------------------------- C++ -> Python

def test_types_hash_matches_cpp():
    require_privbus()
    r = run_probe("types-hash")
    assert r.returncode == 0, r.stderr
    assert int(r.stdout) == qgbus.types_hash()


def test_cpp_heartbeat_to_python():
    bus = open_bus()
    ch = fresh_channel("QG_HEARTBEAT")
    col = Collector(bus, ch, quadgrasp.heartbeat)
    proc = start_probe("publish", "--type", "heartbeat", "--channel", ch, "--count", "3",
                       "--interval-ms", "20", "--sender", "probe-hb")
    got = col.wait(3)
    rc, _, err = finish(proc)
    assert rc == 0, err
    for seq, (hb, _) in enumerate(got[:3]):
        assert hb.role == "sim"
        assert hb.instance_id == "probe-hb"
        assert hb.version == "0.1.0"
        assert hb.pid == proc.pid
        assert hb.hostname == socket.gethostname()
        assert hb.types_hash == qgbus.types_hash()
        assert hb.period_s == pytest.approx(0.02)
        assert hb.queue_length == seq and hb.requests_done == seq
        assert hb.busy == bool(seq % 2)
        assert hb.current_request_id == (f"req-{seq}" if seq % 2 else "")
        assert hb.uptime_s >= 0 and hb.utime > 1_600_000_000 * 10**6
    assert got[2][0].uptime_s >= got[0][0].uptime_s


def test_cpp_object_load_1mb_to_python():
    bus = open_bus()
    ch = fresh_channel("QG_OBJECT_LOAD")
    tri = 43690  # 21847 vertices: ~1.05 MB encoded
    col = Collector(bus, ch, quadgrasp.object_load)
    proc = start_probe("publish", "--type", "object_load", "--triangles", str(tri), "--channel", ch,
                       "--count", "2", "--interval-ms", "50", "--sender", "probe-ol")
    got = col.wait(2)
    rc, _, err = finish(proc)
    assert rc == 0, err
    v = tri // 2 + 2
    for seq, (m, size) in enumerate(got[:2]):
        assert 1_000_000 < size < 1_100_000
        assert (m.request_id, m.sender, m.target) == (f"probe-{seq}", "probe-ol", "")
        assert (m.object_id, m.name, m.uri) == ("probe_obj", "probe mesh", "")
        assert (m.scale, m.units, m.mass_kg, m.density_kg_m3, m.friction, m.replace) == \
            (1.0, quadgrasp.object_load.UNITS_M, 0.25, 1000.0, 0.5, True)
        mesh = m.mesh
        assert (mesh.num_vertices, mesh.num_coords, mesh.num_triangles, mesh.num_indices) == \
            (v, 3 * v, tri, 3 * tri)
        np.testing.assert_array_equal(np.asarray(mesh.xyz), np.arange(3 * v) * 1e-3 + seq)
        np.testing.assert_array_equal(np.asarray(mesh.indices), np.arange(3 * tri) % v)


@pytest.mark.parametrize("name", qgbus.TYPE_NAMES)
def test_cpp_filled_message_to_python(name):
    """Every type filled by the C++ side arrives with every field non-default (which also
    checks that the C++ test filler covers every field)."""
    bus = open_bus()
    cls = getattr(quadgrasp, name)
    ch = fresh_channel("QG_FILLED_" + name.upper())
    col = Collector(bus, ch, cls)
    proc = start_probe("publish", "--type", name, "--channel", ch, "--count", "1", "--seed", "4",
                       "--fill")
    got = col.wait(1)
    rc, _, err = finish(proc)
    assert rc == 0, err
    assert default_leaves(got[0][0]) == []


# ---------------------------------------------------------------- Python -> C++ -> Python

def _echo_field(cls):
    return "instance_id" if cls is quadgrasp.heartbeat else "sender"


def _big_object_load(seq):
    m = fill(quadgrasp.object_load, seed=seq)
    tri, v = 20000, 10002
    m.mesh.num_vertices, m.mesh.num_coords = v, 3 * v
    m.mesh.xyz = (np.arange(3 * v) * 0.5e-3 - seq).tolist()
    m.mesh.num_triangles, m.mesh.num_indices = tri, 3 * tri
    m.mesh.indices = (np.arange(3 * tri) % v).tolist()
    return m


@pytest.mark.parametrize("base", sorted(qgbus.CHANNELS))
def test_python_to_cpp_echo_to_python(base):
    bus = open_bus()
    cls = qgbus.CHANNELS[base]
    ch_in, ch_out = fresh_channel(base + "_IN"), fresh_channel(base + "_OUT")
    n = 2
    proc = start_probe("echo", "--type", cls.__name__, "--in", ch_in, "--out", ch_out,
                       "--count", str(n), "--timeout-ms", "8000", "--set-sender", "echoed-by-cpp")
    try:
        wait_ready(proc)
        col = Collector(bus, ch_out, cls)
        sent = [(_big_object_load(s) if cls is quadgrasp.object_load else fill(cls, seed=s))
                for s in range(1, n + 1)]
        for m in sent:
            bus.publish(ch_in, m.encode())
            time.sleep(0.01)
        got = col.wait(n)
    finally:
        rc, out, err = finish(proc)
    assert rc == 0, err
    field = _echo_field(cls)
    for m, (back, _) in zip(sent, got):
        assert getattr(back, field) == "echoed-by-cpp"
        assert getattr(m, field) != "echoed-by-cpp"
        expected = plain(m)
        expected[field] = "echoed-by-cpp"
        assert plain(back) == expected


def test_cpp_peer_survives_bad_messages():
    bus = open_bus()
    ch_in, ch_out = fresh_channel("QG_PLAN_REQUEST_IN"), fresh_channel("QG_PLAN_REQUEST_OUT")
    proc = start_probe("echo", "--type", "plan_request", "--in", ch_in, "--out", ch_out,
                       "--count", "1", "--timeout-ms", "8000")
    try:
        wait_ready(proc)
        col = Collector(bus, ch_out, quadgrasp.plan_request)
        msg = fill(quadgrasp.plan_request, seed=9)
        good = msg.encode()
        bad_fingerprint = bytes([good[0] ^ 0xFF]) + good[1:]
        # a negative array size inside the nested settings: the generated C++ decode throws
        # std::length_error on it, which qgbus::decode must catch
        at = 16 + sum(4 + len(x.encode()) + 1 for x in
                      (msg.request_id, msg.sender, msg.target, msg.object_id)) + 8
        assert good[at] == msg.settings.num_error_levels
        negative = good[:at] + b"\xff" + good[at + 1:]
        bad = (b"", b"\x00" * 5, good[:-3], bad_fingerprint, negative,
               fill(quadgrasp.heartbeat).encode(), good + b"\x00")
        for garbage in bad:
            bus.publish(ch_in, garbage)
        bus.publish(ch_in, good)
        got = col.wait(1)
    finally:
        rc, out, err = finish(proc)
    assert rc == 0, err
    assert got[0][0].sender == "qg_bus_probe_echo"
    assert err.count("undecodable") == len(bad), err


def test_probe_refuses_multicast_with_other_interfaces():
    """The probe's own guard: with any interface besides lo (here a veth pair in a fresh
    namespace) it refuses udpm:// but still accepts memq://."""
    require_privbus()
    probe = probe_path()
    script = ("ip link add qgv0 type veth peer name qgv1 || exit 99; "
              f"'{probe}' publish --type status --channel QG_GUARD --count 1; echo rc=$?; "
              f"'{probe}' publish --type status --channel QG_GUARD --count 1 --lcm-url memq://; echo rc=$?")
    r = privbus("--new", "sh", "-c", script)
    if r.returncode == 99:
        pytest.skip(f"cannot create a veth pair here: {r.stderr.strip()}")
    assert r.stdout.count("rc=") == 2, r.stdout + r.stderr
    assert "rc=4" in r.stdout and "refusing UDP multicast" in r.stderr
    assert r.stdout.strip().endswith("rc=0")


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-q"]))
