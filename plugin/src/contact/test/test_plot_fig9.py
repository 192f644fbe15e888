"""scripts/plot_fig9.py draws both panels of Fig. 9 from the CLI's JSON, and says what is
wrong with a bad input file."""
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(os.environ.get("QG_SOURCE_DIR", Path(__file__).resolve().parents[4]))
SCRIPT = ROOT / "scripts" / "plot_fig9.py"


def test_plots_are_written(tmp_path):
    exe = os.environ.get("QG_CONTACT")
    assert exe and Path(exe).exists(), "set QG_CONTACT to the quadgrasp_contact binary (CTest does)"
    js = tmp_path / "fig9.json"
    subprocess.run([exe, "fig9", "--json", str(js)], check=True, timeout=60)
    r = subprocess.run([sys.executable, str(SCRIPT), str(js), "--out", str(tmp_path / "img")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    import matplotlib.image as mpimg

    for name in ("fig9a.png", "fig9b.png"):
        png = tmp_path / "img" / name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        h, w = mpimg.imread(png).shape[:2]
        assert 300 <= h <= 800 and 400 <= w <= 1000  # small and readable


def test_bad_input_is_reported(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"something": 1}')
    for path, needle in [(bad, "not the JSON of 'quadgrasp_contact fig9'"),
                         (tmp_path / "missing.json", "file not found")]:
        r = subprocess.run([sys.executable, str(SCRIPT), str(path), "--out", str(tmp_path)],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 1
        assert needle in r.stderr
