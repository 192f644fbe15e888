"""The pictures of the main job: scripts/render_clusters.py turns quadgrasp_approx's PLY + JSON
into per-object PNGs and a sheet per level, and the pictures show the object in its cluster
colours (not blank, more than one colour where there is more than one cluster)."""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(os.environ.get("QG_SOURCE_DIR", Path(__file__).resolve().parents[2]))


def test_pictures_of_a_clustering(tmp_path):
    exe = os.environ.get("QG_APPROX")
    assert exe and Path(exe).exists(), "set QG_APPROX to the quadgrasp_approx binary (CTest does)"
    mesh = ROOT / "models" / "objects" / "salt_shaker.ply"
    subprocess.run([exe, mesh, "--level", "1", "--level", "10", "--out", tmp_path,
                    "--json", tmp_path / "a.json", "-q"], check=True, timeout=120)
    subprocess.run([sys.executable, ROOT / "scripts" / "render_clusters.py", tmp_path / "a.json",
                    "--out", tmp_path], check=True, timeout=120)
    import matplotlib.image as mpimg

    for name, min_colours in [("salt_shaker_clusters.png", 3), ("clusters_1mm.png", 3),
                              ("clusters_10mm.png", 1)]:
        img = mpimg.imread(tmp_path / name)[..., :3]
        assert img.shape[0] > 100 and img.shape[1] > 100, name
        # The object covers a fair part of the picture (the background is white).
        covered = (img.sum(axis=2) < 2.9).mean()
        assert covered > 0.05, f"{name}: only {covered:.1%} of the picture is drawn"
        # Saturated colours = clusters of the three graspable types (grey is "other").
        hsv_s = img.max(axis=2) - img.min(axis=2)
        hues = np.round(np.degrees(np.arctan2(np.sqrt(3) * (img[..., 1] - img[..., 2]),
                                              2 * img[..., 0] - img[..., 1] - img[..., 2])) / 30)
        distinct = len(np.unique(hues[hsv_s > 0.25]))
        assert distinct >= min_colours, f"{name}: {distinct} hues"
