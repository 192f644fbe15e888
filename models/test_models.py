"""Tests of the committed object models (models/objects/) and of models/generate.py.

Run:  .venv/bin/python -m pytest models/test_models.py
Needs numpy; the regeneration test also needs what generate.py needs (scikit-image,
fast-simplification; not matplotlib: the preview is not regenerated here).
"""
import hashlib
import importlib.util
import json
import os
import subprocess
import sys

import numpy as np
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
OBJ_DIR = os.path.join(HERE, "objects")

_spec = importlib.util.spec_from_file_location("quadgrasp_models_generate",
                                               os.path.join(HERE, "generate.py"))
gen = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(gen)

with open(os.path.join(OBJ_DIR, "manifest.json"), encoding="utf-8") as _fh:
    MANIFEST = json.load(_fh)

EXPECTED = ["bowl", "pet_bottle_1", "duck", "teapot", "cat", "pet_bottle_2", "tokkuri",
            "salt_shaker", "squeeze_bottle"]
# objects whose graspable constriction is the point of the model
WITH_PRIMARY = {"duck", "cat", "pet_bottle_2", "tokkuri", "salt_shaker", "squeeze_bottle"}
IDS = [e["name"] for e in MANIFEST]

_cache = {}


def load(entry):
    if entry["name"] not in _cache:
        _cache[entry["name"]] = gen.read_ply(os.path.join(OBJ_DIR, entry["file"]))
    return _cache[entry["name"]]


def test_manifest_lists_the_nine_objects():
    assert [e["name"] for e in MANIFEST] == EXPECTED
    for e in MANIFEST:
        assert e["file"] == e["name"] + ".ply"
        assert os.path.isfile(os.path.join(OBJ_DIR, e["file"]))
        for key in ("triangles", "vertices", "dimensions_m", "mass_kg", "closed",
                    "constrictions", "description"):
            assert key in e, (e["name"], key)


@pytest.mark.parametrize("entry", MANIFEST, ids=IDS)
def test_mesh_passes_self_check(entry):
    V, F = load(entry)
    assert V.dtype == np.float64 and F.shape[1] == 3
    assert gen.check_mesh(V, F) == []
    assert entry["closed"] is True
    # The same claims by another implementation than the generator's own checker (trimesh):
    # closed, consistently wound, facing outwards.
    import trimesh
    m = trimesh.Trimesh(V, F, process=False)
    assert m.is_watertight and m.is_winding_consistent, entry["name"]
    assert m.volume > 0, entry["name"]


@pytest.mark.parametrize("entry", MANIFEST, ids=IDS)
def test_counts_dimensions_and_placement(entry):
    V, F = load(entry)
    assert entry["triangles"] == len(F)
    assert entry["vertices"] == len(V)
    assert 2000 <= len(F) <= 20000
    lo, hi = V.min(axis=0), V.max(axis=0)
    assert np.allclose(hi - lo, entry["dimensions_m"], rtol=0, atol=1e-6)
    assert lo[2] == 0.0  # standing on z = 0
    assert abs(lo[0] + hi[0]) < 2e-6 and abs(lo[1] + hi[1]) < 2e-6  # centred on the z axis
    # real sizes in metres: 4 cm .. 25 cm
    assert 0.04 <= max(hi - lo) <= 0.25
    assert 0.0 < entry["mass_kg"] < 2.0
    st = gen.mesh_stats(V, F)
    assert st["genus"] == entry["genus"]
    assert abs(st["volume_m3"] - entry["volume_m3"]) <= 1e-5 * entry["volume_m3"]
    # The manifest's genus and volume, computed by the generator, against trimesh's (Euler
    # characteristic V - E + F = 2 - 2 genus of one closed shell; divergence-theorem volume).
    import trimesh
    m = trimesh.Trimesh(V, F, process=False)
    assert (2 - m.euler_number) // 2 == entry["genus"], (entry["name"], m.euler_number)
    assert abs(m.volume - entry["volume_m3"]) <= 1e-6 * entry["volume_m3"], (entry["name"], m.volume)


def test_paper_masses_and_sizes():
    m = {e["name"]: e for e in MANIFEST}
    assert m["tokkuri"]["mass_kg"] == 0.268
    assert m["pet_bottle_1"]["mass_kg"] == 0.35
    dx, dy, dz = m["pet_bottle_1"]["dimensions_m"]
    assert 0.060 <= dx <= 0.070 and 0.20 <= dz <= 0.22
    dx, dy, dz = m["tokkuri"]["dimensions_m"]
    assert 0.075 <= dx <= 0.085 and 0.14 <= dz <= 0.16
    dx, dy, dz = m["bowl"]["dimensions_m"]
    assert 0.12 <= dx <= 0.15 and 0.055 <= dz <= 0.065
    dx, dy, dz = m["salt_shaker"]["dimensions_m"]
    assert 0.04 <= dx <= 0.05 and 0.09 <= dz <= 0.10
    assert 0.14 <= m["teapot"]["dimensions_m"][0] <= 0.16
    assert m["teapot"]["genus"] == 1  # loop handle


@pytest.mark.parametrize("entry", MANIFEST, ids=IDS)
def test_constrictions_are_real(entry):
    V, F = load(entry)
    cons = entry["constrictions"]
    primaries = [c for c in cons if c["primary"]]
    if entry["name"] in WITH_PRIMARY:
        assert len(primaries) == 1
    else:
        assert primaries == []
    if entry["name"] == "bowl" or entry["name"] == "teapot":
        assert cons == []
    for c in cons:
        assert c["kind"] in ("waist", "neck", "two-surface")
        z0 = c["z_m"]
        r0, centre = gen.section_radius(V, F, z0)
        assert abs(r0 - c["radius_m"]) < 2e-4, (r0, c)
        assert np.allclose(centre, c["axis_xy_m"], atol=2e-4)
        r_above = gen.section_radius(V, F, z0 + 0.02)[0]
        r_below = gen.section_radius(V, F, z0 - 0.02)[0]
        # clearly narrower than the mesh 2 cm above and below it
        assert r_above >= 1.15 * r0, (r_above, r0)
        assert r_below >= 1.15 * r0, (r_below, r0)
        # and locally the narrowest section
        for dz in (-0.003, -0.0015, 0.0015, 0.003):
            assert gen.section_radius(V, F, z0 + dz)[0] >= r0 - 1e-4, dz


@pytest.mark.parametrize("entry", MANIFEST, ids=IDS)
def test_sha256_matches(entry):
    with open(os.path.join(OBJ_DIR, entry["file"]), "rb") as fh:
        assert hashlib.sha256(fh.read()).hexdigest() == entry["sha256"]


def test_output_sizes():
    total = sum(os.path.getsize(os.path.join(OBJ_DIR, f)) for f in os.listdir(OBJ_DIR))
    assert total < 6_000_000
    preview = os.path.join(OBJ_DIR, "preview.png")
    assert os.path.isfile(preview) and os.path.getsize(preview) < 300_000


def _octahedron(scale=1.0, offset=(0.0, 0.0, 0.0)):
    V = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]],
                 dtype=np.float64) * scale + np.asarray(offset)
    F = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4],
                  [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]], dtype=np.int64)
    return V, F


def test_check_mesh_detects_problems():
    V, F = _octahedron()
    ok = dict(min_triangles=1, max_triangles=100)
    assert gen.check_mesh(V, F, **ok) == []
    assert any("triangle count" in p for p in gen.check_mesh(V, F))
    assert any("opposite half-edge" in p for p in gen.check_mesh(V, F[:-1], **ok))
    G = F.copy()
    G[0] = G[0, ::-1]
    assert any("directed edges" in p for p in gen.check_mesh(V, G, **ok))
    assert any("signed volume" in p for p in gen.check_mesh(V, F[:, ::-1], **ok))
    V2 = np.concatenate([V, V[:1]])
    assert any("unreferenced" in p for p in gen.check_mesh(V2, F, **ok))
    V3 = V.copy()
    V3[5] = V3[4]
    assert any("degenerate" in p or "duplicate" in p for p in gen.check_mesh(V3, F, **ok))
    # two octahedra: disjoint (two shells) and pinched at one vertex (non-manifold vertex)
    W, G = _octahedron(1.0, (3.0, 0.0, 0.0))
    assert any("components" in p for p in gen.check_mesh(np.concatenate([V, W]),
                                                        np.concatenate([F, G + 6]), **ok))
    # pinch: a second octahedron whose vertex 1 (-1,0,0)+(2,0,0) is the first one's vertex 0
    W, G = _octahedron(1.0, (2.0, 0.0, 0.0))
    local = np.array([6, 0, 7, 8, 9, 10])  # second's local index -> combined index
    Vp = np.concatenate([V, W[[0, 2, 3, 4, 5]]])
    Fp = np.concatenate([F, local[G]])
    assert any("non-manifold vertices" in p for p in gen.check_mesh(Vp, Fp, **ok))


def test_ply_roundtrip(tmp_path):
    V, F = _octahedron(0.01)
    p = tmp_path / "o.ply"
    gen.write_ply(str(p), V, F)
    V2, F2 = gen.read_ply(str(p))
    assert np.array_equal(V, V2) and np.array_equal(F, F2)
    head = p.read_bytes()[:300]
    assert b"format binary_little_endian 1.0" in head
    assert b"property double x" in head
    assert b"property list uchar int vertex_indices" in head


def test_read_ascii_ply(tmp_path):
    V, F = _octahedron(0.01)
    lines = ["ply", "format ascii 1.0", "element vertex 6", "property float x",
             "property float y", "property float z", "property uchar red",
             "element face 8", "property list uchar int vertex_indices", "end_header"]
    lines += ["%g %g %g 255" % tuple(v) for v in V]
    lines += ["3 %d %d %d" % tuple(f) for f in F]
    p = tmp_path / "a.ply"
    p.write_text("\n".join(lines) + "\n")
    V2, F2 = gen.read_ply(str(p))
    assert np.allclose(V, V2) and np.array_equal(F, F2)


def test_regeneration_reproduces_the_committed_models(tmp_path):
    """The generator rebuilds every committed model: the same faces, every vertex within one
    rounding step (1e-9 m) of the committed file, and the same manifest apart from the files'
    checksums. Not byte for byte: numpy's elementary functions take a different SIMD path on a
    different CPU and may differ in the last bit, and a coordinate that lands on a rounding tie
    then moves by one step (with the pinned packages, one CI machine moved a few vertices of the
    bowl and the tokkuri by exactly 1e-9 m)."""
    out = tmp_path / "objects"
    subprocess.run([sys.executable, os.path.join(HERE, "generate.py"), "--out", str(out),
                    "--no-preview"], check=True, stdout=subprocess.DEVNULL)
    with open(out / "manifest.json", encoding="utf-8") as fh:
        regenerated = json.load(fh)
    strip = lambda m: [{k: v for k, v in e.items() if k != "sha256"} for e in m]
    assert strip(regenerated) == strip(MANIFEST)
    for e in MANIFEST:
        V, F = gen.read_ply(os.path.join(OBJ_DIR, e["file"]))
        V2, F2 = gen.read_ply(str(out / e["file"]))
        assert np.array_equal(F, F2), e["name"]
        assert V.shape == V2.shape and np.abs(V - V2).max() <= 1.5e-9, e["name"]
