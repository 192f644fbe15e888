"""quadgrasp_render's command line (path in QG_RENDER), exit codes and files checked: a missing
file and an unknown name are refused with exit 2 and their message, writing nothing; a bundled
object, by file and by name, gets a contact sheet that is a real PNG of the sheet's size."""
import os
import subprocess
from pathlib import Path

from PIL import Image

ROOT = Path(os.environ.get("QG_SOURCE_DIR", Path(__file__).resolve().parents[2]))


def render(*args):
    exe = os.environ.get("QG_RENDER")
    assert exe and Path(exe).exists(), "set QG_RENDER to the quadgrasp_render binary (CTest does)"
    return subprocess.run([exe, *args], capture_output=True, text=True, timeout=300)


def test_missing_file_and_unknown_name_exit_2(tmp_path):
    out = tmp_path / "out"
    r = render(str(tmp_path / "no_such_mesh.ply"), "--out", str(out))
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert "quadgrasp_render: " in r.stderr and "no_such_mesh.ply: no such file" in r.stderr
    assert not out.exists() or not any(out.iterdir())
    r = render("nonesuch", "--out", str(out))
    assert r.returncode == 2 and "no such mesh file or bundled object 'nonesuch' (bundled: " in r.stderr
    assert "real/candle" in r.stderr
    r = render(str(ROOT / "models" / "objects" / "duck.ply"))
    assert r.returncode == 2 and "--out DIR is required" in r.stderr


def test_a_contact_sheet_by_file_and_by_name(tmp_path):
    for arg, name in ((str(ROOT / "models" / "objects" / "salt_shaker.ply"), "salt_shaker"),
                      ("real/cocktailGlass", "cocktailGlass")):
        r = render(arg, "--sheet-only", "--panel", "200x150", "--out", str(tmp_path))
        assert r.returncode == 0, (arg, r.stderr)
        assert f"{name}: " in r.stdout and f"wrote {name}_sheet.png" in r.stdout, r.stdout
        png = tmp_path / f"{name}_sheet.png"
        with Image.open(png) as im:
            assert im.format == "PNG"
            w, h = im.size
            # three panels of 200 x 150 side by side, captions below
            assert w >= 3 * 200 and h > 150, (name, im.size)
            assert len(set(im.convert("L").getdata())) > 20, "a blank picture"
    # the real object takes its manifest's scale and up axis, and says so
    assert "cocktailGlass: scale 0.01, up y from" in r.stdout
