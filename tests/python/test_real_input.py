"""Real input everywhere (issue 14, part 2), on the command-line tools and the trial script:

- one naming scheme for bundled objects (`duck`, `real/medicoscopia_bottle`) in quadgrasp_plan,
  quadgrasp_sim_trial and the trial script, with the manifests' scale, up axis and mass (said
  in the output), and a file the manifest lists given by its path treated the same;
- `--up file|x|y|z` (glTF Y-up and a COLLADA up_axis honoured by "file") and `up:` in scripts,
  with clear errors;
- `--scale auto` prints the scale it chose.
Runs the real binaries (QG_PLAN, QG_SIM_TRIAL; CTest sets them)."""
import base64
import json
import os
import struct
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(os.environ.get("QG_SOURCE_DIR", Path(__file__).resolve().parents[2]))
sys.path.insert(0, str(ROOT / "orchestrator"))

from qgorch.script import ScriptError, load_script  # noqa: E402

OBJECTS = {o["name"]: o for o in json.loads((ROOT / "models" / "objects" / "manifest.json").read_text())}
REAL = {o["name"]: o for o in json.loads((ROOT / "models" / "real" / "manifest.json").read_text())["objects"]}


def run(env, *args, timeout=600):
    exe = os.environ.get(env)
    assert exe and Path(exe).exists(), f"set {env} to the binary (CTest does)"
    return subprocess.run([exe, *map(str, args)], capture_output=True, text=True, timeout=timeout)


def plan_json(*args):
    r = run("QG_PLAN", "--json", "-", *args)
    assert r.returncode == 0, r.stderr
    text = r.stdout[r.stdout.index("\n[") + 1:] if not r.stdout.startswith("[") else r.stdout
    return json.loads(text), r.stdout


def test_plan_takes_bundled_names_and_the_manifests():
    doc, out = plan_json("duck", "real/medicoscopia_bottle")
    duck, bottle = doc
    assert duck["name"] == "duck" and duck["path"].endswith("models/objects/duck.ply")
    assert duck["object_mass_kg"] == OBJECTS["duck"]["mass_kg"] and duck["up"] == "z" and duck["scale"] == 1
    m = REAL["medicoscopia_bottle"]
    assert bottle["name"] == "real/medicoscopia_bottle" and bottle["path"].endswith("models/real/medicoscopia_bottle.obj")
    assert (bottle["scale"], bottle["up"], bottle["object_mass_kg"]) == (m["scale"], m["up"], m["mass_kg"])
    note = f"scale {m['scale']:g}, up {m['up']}, mass {m['mass_kg']:g} kg from "
    assert any(n.startswith(note) and n.endswith("models/real/manifest.json") for n in bottle["notes"]), bottle["notes"]
    assert f"real/medicoscopia_bottle: {note}" in out  # said in the table too
    assert any(c["status"] == "valid" for c in bottle["candidates"]), bottle["message"]  # upright
    # The same file by its path: the same object, the same plan.
    (by_path,), _ = plan_json(ROOT / "models" / "real" / "medicoscopia_bottle.obj", "-q")
    assert by_path["mesh_hash"] == bottle["mesh_hash"] and by_path["notes"] == bottle["notes"]
    assert [c["id"] for c in by_path["candidates"]] == [c["id"] for c in bottle["candidates"]]
    # What the command line gives wins over the manifest.
    (given,), _ = plan_json("real/medicoscopia_bottle", "--level", "1", "--scale", "0.01", "--up", "y",
                            "--mass", "0.5", "-q")
    assert given["notes"] == [] and given["object_mass_kg"] == 0.5


def test_plan_scale_auto_prints_its_choice(tmp_path):
    copy = tmp_path / "bottle_cm.obj"  # no manifest lists it
    copy.write_bytes((ROOT / "models" / "real" / "medicoscopia_bottle.obj").read_bytes())
    r = run("QG_PLAN", copy, "--scale", "auto", "--up", "y", "--level", "1")
    assert r.returncode == 0, r.stderr
    assert "bottle_cm: --scale auto chose 0.01 (the units check's suggestion)" in r.stdout, r.stdout
    r = run("QG_PLAN", "nonesuch_object", "-q")
    assert r.returncode == 1 and "no such mesh file or bundled object 'nonesuch_object' (bundled: bowl, " in r.stderr
    assert "real/medicoscopia_bottle" in r.stderr


def tall_box_gltf(path):
    """A 40 x 250 x 60 mm box, tall along y (glTF's up), as a glTF 2.0 file."""
    hx, hy, hz = 0.04, 0.25, 0.06
    v = [(x, y, z) for z in (0, hz) for y in (0, hy) for x in (0, hx)]
    t = [(0, 4, 6), (0, 6, 2), (1, 3, 7), (1, 7, 5), (0, 1, 5), (0, 5, 4),
         (2, 6, 7), (2, 7, 3), (0, 2, 3), (0, 3, 1), (4, 5, 7), (4, 7, 6)]
    vb = b"".join(struct.pack("<3f", *p) for p in v)
    ib = b"".join(struct.pack("<3I", *f) for f in t)
    buf = vb + ib
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
           "buffers": [{"byteLength": len(buf),
                        "uri": "data:application/octet-stream;base64," + base64.b64encode(buf).decode()}],
           "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": len(vb)},
                           {"buffer": 0, "byteOffset": len(vb), "byteLength": len(ib)}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": 8, "type": "VEC3",
                          "min": [0, 0, 0], "max": [hx, hy, hz]},
                         {"bufferView": 1, "componentType": 5125, "count": 36, "type": "SCALAR"}]}
    path.write_text(json.dumps(doc))


def test_plan_turns_a_gltf_y_up_by_default(tmp_path):
    box = tmp_path / "tall.gltf"
    tall_box_gltf(box)
    (o,), out = plan_json(box, "--level", "1")
    assert o["up"] == "y" and "tall: up y (glTF: Y-up by specification)" in out, out
    # Upright and standing on the table: the centre of mass half way up the 250 mm.
    assert abs(o["com_m"][2] - 0.125) < 1e-6, o["com_m"]
    (z,), _ = plan_json(box, "--level", "1", "--up", "z", "-q")
    assert z["up"] == "z" and abs(z["com_m"][2] - 0.03) < 1e-6, z["com_m"]  # lying on its side
    r = run("QG_PLAN", box, "--up", "w")
    assert r.returncode == 2 and "--up must be x, y or z, got 'w' (or file: the axis the file declares)" in r.stderr


def test_sim_trial_takes_the_same_names():
    for arg in ("duck", ROOT / "models" / "objects" / "duck.ply"):
        r = run("QG_SIM_TRIAL", arg, "--candidate", "best", "--no-disturb", "--json", "-")
        assert r.returncode == 0, r.stderr
        assert f"duck: scale 1, up z, mass {OBJECTS['duck']['mass_kg']:g} kg from " in r.stdout, r.stdout
        j = json.loads(r.stdout[r.stdout.index("\n{") + 1:])
        assert abs(j["object_mass_kg"] - OBJECTS["duck"]["mass_kg"]) < 1e-9, j["object_mass_kg"]
    r = run("QG_SIM_TRIAL", "real/nonesuch")
    assert r.returncode == 2 and "no such mesh file or bundled object 'real/nonesuch'" in r.stderr


def script(tmp_path, body):
    p = tmp_path / "s.yaml"
    p.write_text("name: s\nobjects:\n" + body)
    return p


def test_script_objects_take_up_and_bundled_real_names(tmp_path):
    s = load_script(script(tmp_path, "  - mesh: real/vase2\n  - mesh: duck\n"
                                      f"  - mesh: {ROOT / 'models' / 'real' / 'flacon.obj'}\n"
                                      "    up: z\n"))
    vase, duck, flacon = s.objects
    m = REAL["vase2"]
    assert vase.name == "real_vase2" and vase.bundled and vase.mesh_path.endswith("models/real/vase2.obj")
    assert (vase.scale, vase.up, vase.mass_kg, vase.units) == (m["scale"], "y", m["mass_kg"], "m")
    assert (duck.scale, duck.up, duck.mass_kg) == (1.0, "z", OBJECTS["duck"]["mass_kg"])
    f = REAL["flacon"]  # a listed file by its path: the manifest's scale and mass, the script's up
    assert flacon.bundled and (flacon.scale, flacon.up, flacon.mass_kg) == (f["scale"], "z", f["mass_kg"])
    with pytest.raises(ScriptError) as e:
        load_script(script(tmp_path, "  - mesh: duck\n    up: sideways\n"))
    assert "s.yaml:4: objects[0].up: must be one of file, x, y, z (the mesh's up axis" in str(e.value)
    assert "got 'sideways'" in str(e.value)
    with pytest.raises(ScriptError) as e:
        load_script(script(tmp_path, "  - mesh: real/nonesuch\n"))
    assert "objects[0].mesh: no such file" in str(e.value) and "real/vase2" in str(e.value)


def write_3mf(path, verts, tris, unit="millimeter"):
    """A minimal 3MF package (3MF Consortium core specification 1.x: an OPC zip with one model
    part): one object, one build item."""
    import zipfile
    v = "".join(f'<vertex x="{x}" y="{y}" z="{z}"/>' for x, y, z in verts)
    t = "".join(f'<triangle v1="{a}" v2="{b}" v3="{c}"/>' for a, b, c in tris)
    model = ('<?xml version="1.0" encoding="UTF-8"?>'
             f'<model unit="{unit}" xml:lang="en-US" '
             'xmlns="http://schemas.microsoft.com/3dmanufacturing/core/2015/02">'
             f'<resources><object id="1" type="model"><mesh><vertices>{v}</vertices><triangles>{t}</triangles>'
             '</mesh></object></resources><build><item objectid="1"/></build></model>')
    types = ('<?xml version="1.0" encoding="UTF-8"?>'
             '<Types xmlns="http://schemas.openxmlformats.org/package/2006/content-types">'
             '<Default Extension="rels" ContentType="application/vnd.openxmlformats-package.relationships+xml"/>'
             '<Default Extension="model" ContentType="application/vnd.ms-package.3dmanufacturing-3dmodel+xml"/>'
             '</Types>')
    rels = ('<?xml version="1.0" encoding="UTF-8"?>'
            '<Relationships xmlns="http://schemas.openxmlformats.org/package/2006/relationships">'
            '<Relationship Target="/3D/3dmodel.model" Id="rel0" '
            'Type="http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel"/></Relationships>')
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("[Content_Types].xml", types)
        z.writestr("_rels/.rels", rels)
        z.writestr("3D/3dmodel.model", model)


def test_a_3mf_file_plans_like_the_same_mesh_as_obj(tmp_path):
    # A 50 x 50 x 100 mm box (3MF's default unit is the millimetre), as 3MF and as OBJ.
    verts = [(x, y, z) for z in (0, 100) for y in (0, 50) for x in (0, 50)]
    tris = [(0, 2, 1), (1, 2, 3), (4, 5, 6), (5, 7, 6), (0, 1, 4), (1, 5, 4), (2, 6, 3), (3, 6, 7), (0, 4, 2),
            (2, 4, 6), (1, 3, 5), (3, 7, 5)]
    write_3mf(tmp_path / "box.3mf", verts, tris)
    (tmp_path / "box.obj").write_text("".join(f"v {x} {y} {z}\n" for x, y, z in verts) +
                                      "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in tris))
    a = plan_json(tmp_path / "box.3mf", "--scale", "0.001")[0][0]
    b = plan_json(tmp_path / "box.obj", "--scale", "0.001")[0][0]
    assert a["status"] == "ok" and a["triangles"] == 12, a
    assert a["valid"]["planar"] > 0, a["valid"]  # the box's parallel faces
    for k in ("generated", "valid", "mesh_hash", "com_m"):
        assert a[k] == b[k], (k, a[k], b[k])
