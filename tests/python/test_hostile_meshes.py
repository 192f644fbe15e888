"""Hostile mesh files cannot take a process down (CTest hostile_meshes; issue 17, item 1): the
bundled binary PLYs, byte-mutated and truncated (a fixed seed), fed to quadgrasp_plan and
quadgrasp_approx: every case ends in a clean error line or a plan, never a signal; the importer's
crash is named; a header with an absurd face count is refused before any import."""
import os
import random
import subprocess
from pathlib import Path

import pytest

ROOT = Path(os.environ.get("QG_SOURCE_DIR", Path(__file__).resolve().parents[2]))
BUILD = Path(os.environ.get("QG_BUILD_DIR", ROOT / "build"))
PLAN = BUILD / "plugin" / "tools" / "quadgrasp_plan"
APPROX = BUILD / "plugin" / "tools" / "quadgrasp_approx"
SOURCES = ["teapot", "duck", "bowl", "tokkuri", "cat"]


def mutants(tmp_path, n, seed):
    rng = random.Random(seed)
    out = []
    for k in range(n):
        src = (ROOT / "models" / "objects" / f"{SOURCES[k % len(SOURCES)]}.ply").read_bytes()
        b = bytearray(src)
        kind = k % 3
        if kind == 0:  # truncated
            b = b[:rng.randrange(200, len(b))]
        else:  # bytes flipped, in the header or the body
            for _ in range(rng.randrange(1, 40)):
                i = rng.randrange(0, 400) if kind == 1 else rng.randrange(0, len(b))
                b[i] = rng.randrange(256)
        p = tmp_path / f"m{k:03d}.ply"
        p.write_bytes(bytes(b))
        out.append(p)
    return out


def test_the_teapot_that_crashed_assimp_is_a_clean_error(tmp_path):
    crash = tmp_path / "crash.ply"
    crash.write_bytes((ROOT / "models" / "objects" / "teapot.ply").read_bytes()[:271442])
    r = subprocess.run([str(PLAN), str(crash)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 1 and r.returncode >= 0, (r.returncode, r.stderr)
    assert "cannot be read as a mesh: the importer (assimp) crashed on it (signal" in r.stderr, r.stderr
    header = tmp_path / "huge.ply"
    header.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
                       b"property float y\nproperty float z\nelement face 1e-320\n"
                       b"property list uchar int vertex_indices\nend_header\n")
    r = subprocess.run([str(PLAN), str(header)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and 'gives element face the count "1e-320", not a whole number' in r.stderr, r.stderr
    many = tmp_path / "many.ply"
    many.write_bytes(b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                     b"property float z\nelement face 3000000\nproperty list uchar int vertex_indices\nend_header\n"
                     b"0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
    r = subprocess.run([str(PLAN), str(many)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and "has 3000000 faces in its PLY header, more than the limit of 2000000" in r.stderr, \
        r.stderr
    many.write_bytes(many.read_bytes().replace(b"face 3000000", b"face 1000000"))
    r = subprocess.run([str(PLAN), str(many)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and "announces 1000000 face elements, more than its 186 bytes can hold" in r.stderr, \
        r.stderr


N = int(os.environ.get("QG_FUZZ_MUTANTS", "0"))  # scripts/fuzz: more, and another seed
SEED = int(os.environ.get("QG_FUZZ_SEED", "0"))


@pytest.mark.parametrize("tool,n,seed", [(PLAN, 60, 1), (APPROX, 90, 2)], ids=["plan", "approx"])
def test_mutated_plys_never_crash_a_tool(tmp_path, tool, n, seed):
    n, seed = (N or n), (seed + SEED)
    files = mutants(tmp_path, n, seed)
    outcomes = {"error": 0, "ok": 0}
    for f in files:
        r = subprocess.run([str(tool), str(f)], capture_output=True, timeout=300)
        r.stdout, r.stderr = r.stdout.decode(), r.stderr.decode()  # the messages are valid UTF-8
        assert r.returncode >= 0, f"{tool.name} {f.name}: killed by signal {-r.returncode}: {r.stderr[-400:]}"
        assert r.returncode in (0, 1, 2), (tool.name, f.name, r.returncode, r.stderr[-400:])
        if tool == PLAN and r.returncode == 1:
            assert len(r.stderr.strip().splitlines()) == 1, r.stderr  # one line naming the problem
        text = r.stdout + r.stderr
        outcomes["error" if ("error" in text or r.returncode != 0) else "ok"] += 1
    print(f"{tool.name}: {n} mutated files, {outcomes}")
    assert outcomes["error"] > n // 3  # the mutations do break most files


@pytest.mark.parametrize("fmt", ["stl", "obj", "off"])
def test_other_formats_mutated_never_crash_the_planner(tmp_path, fmt):
    """The same for the other formats users bring (issue 17 item 2: each format): the duck and the
    teapot exported by trimesh, then byte-mutated and truncated."""
    import trimesh
    seeds = []
    for name in ("duck", "teapot"):
        m = trimesh.load(ROOT / "models" / "objects" / f"{name}.ply", force="mesh", process=False)
        seeds.append(m.export(file_type=fmt))
    rng = random.Random(5 + SEED)
    n = N or 30
    crashes = []
    for k in range(n):
        b = bytearray(seeds[k % 2] if isinstance(seeds[k % 2], bytes) else seeds[k % 2].encode())
        if k % 3 == 0:
            b = b[:rng.randrange(50, len(b))]
        else:
            for _ in range(rng.randrange(1, 40)):
                i = rng.randrange(0, 300) if k % 3 == 1 else rng.randrange(0, len(b))
                b[i] = rng.randrange(256)
        f = tmp_path / f"m{k:03d}.{fmt}"
        f.write_bytes(bytes(b))
        r = subprocess.run([str(PLAN), str(f)], capture_output=True, timeout=300)
        if r.returncode < 0:
            crashes.append((f.name, -r.returncode))
        assert r.returncode in (0, 1) or r.returncode < 0, (f.name, r.returncode, r.stderr[-300:])
    assert not crashes, crashes


def test_a_binary_stl_header_is_checked_before_the_import(tmp_path):
    import struct
    f = tmp_path / "huge.stl"
    f.write_bytes(b"\0" * 80 + struct.pack("<I", 3_000_000) + b"\0" * 50)
    r = subprocess.run([str(PLAN), str(f)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and "has 3000000 triangles, more than the limit of 2000000" in r.stderr, r.stderr
    f.write_bytes(b"\0" * 80 + struct.pack("<I", 1000) + b"\0" * 50)
    r = subprocess.run([str(PLAN), str(f)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and "announces 1000 triangles, more than its 134 bytes hold" in r.stderr, r.stderr

