#!/usr/bin/env python3
"""Render the clusterings written by quadgrasp_approx (PLY with one colour per face) to PNG.

Reads the approximation JSON, and for every object writes <object>_clusters.png (one panel per
error level, faces shaded by their cluster colour) and, for all objects together, one contact
sheet per level: clusters_<level>mm.png. Painter's-algorithm rendering with matplotlib's 2-D
PolyCollection: no OpenGL needed (the OSMesa renderer comes with the planner daemon).

Colours: ellipsoids red/orange, elliptic cylinders blue, one-sheet hyperboloids green, other grey.
"""
import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np


def read_face_colored_ply(path):
    """(vertices (n,3) float64, faces (m,3) int64, colours (m,3) uint8) of quadgrasp's PLY."""
    data = Path(path).read_bytes()
    end = data.find(b"end_header\n")
    if not data.startswith(b"ply") or end < 0:
        raise ValueError(f"{path}: not a PLY file")
    header = data[:end].decode("ascii").splitlines()
    nv = nf = None
    for line in header:
        tok = line.split()
        if tok[:2] == ["element", "vertex"]:
            nv = int(tok[2])
        elif tok[:2] == ["element", "face"]:
            nf = int(tok[2])
    if "format binary_little_endian 1.0" not in header or nv is None or nf is None:
        raise ValueError(f"{path}: not a binary PLY written by quadgrasp_approx")
    body = data[end + len(b"end_header\n"):]
    v = np.frombuffer(body, dtype="<f4", count=3 * nv).reshape(nv, 3).astype(np.float64)
    fdt = np.dtype([("n", "u1"), ("i", "<i4", 3), ("rgb", "u1", 3)])
    f = np.frombuffer(body, dtype=fdt, count=nf, offset=12 * nv)
    if np.any(f["n"] != 3):
        raise ValueError(f"{path}: not a triangle mesh")
    return v, f["i"].astype(np.int64), f["rgb"]


def draw(ax, v, f, rgb, up, title):
    from matplotlib.collections import PolyCollection

    if up == "y":  # Y-up files: rotate to Z-up
        v = v[:, [0, 2, 1]] * np.array([1, -1, 1])
    v = v - v.mean(axis=0)
    az, el = math.radians(35), math.radians(20)
    right = np.array([math.cos(az), math.sin(az), 0.0])
    fwd = np.array([-math.sin(az) * math.cos(el), math.cos(az) * math.cos(el), math.sin(el)])
    upv = np.cross(right, fwd)
    view = -fwd  # towards the camera
    tri = v[f]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True) + 1e-300
    light = view + 0.6 * upv - 0.3 * right
    light /= np.linalg.norm(light)
    shade = 0.35 + 0.65 * np.abs(n @ light)  # two-sided: open meshes show their inside too
    depth = (tri.mean(axis=1) @ fwd)
    order = np.argsort(-depth)  # far first
    xy = np.stack([tri @ right, tri @ upv], axis=-1)[order]
    col = (rgb[order] / 255.0) * shade[order, None]
    ax.add_collection(PolyCollection(xy, facecolors=np.clip(col, 0, 1), edgecolors="none",
                                     antialiased=False))
    lo, hi = xy.reshape(-1, 2).min(0), xy.reshape(-1, 2).max(0)
    c, r = (lo + hi) / 2, (hi - lo).max() / 2 * 1.05
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title(title, fontsize=8)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("json", help="approximation JSON written by quadgrasp_approx --json")
    ap.add_argument("--out", required=True, help="folder for the PNGs")
    args = ap.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    try:
        doc = json.loads(Path(args.json).read_text())
    except (OSError, ValueError) as e:
        print(f"render_clusters: cannot read {args.json}: {e}", file=sys.stderr)
        return 1
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    objs = [o for o in doc["objects"] if o.get("ok")]
    levels = doc["levels_m"]

    def label(o, lv):
        c = lv["counts"]
        return (f"{o['object']} @ {lv['level_m'] * 1000:g} mm\n{lv['clusters']} clusters: "
                f"{c['ellipsoid']} ell, {c['elliptic_cylinder']} cyl, "
                f"{c['one_sheet_hyperboloid']} hyp, {c['other']} other")

    meshes = {}
    for o in objs:
        up = "y" if "/real/" in o["file"].replace("\\", "/") else "z"
        fig, axes = plt.subplots(1, len(o["levels"]), figsize=(3 * len(o["levels"]), 3.3), dpi=90)
        axes = np.atleast_1d(axes)
        for ax, lv in zip(axes, o["levels"]):
            v, f, rgb = read_face_colored_ply(lv["ply"])
            meshes[(o["object"], lv["level_m"])] = (v, f, rgb, up)
            draw(ax, v, f, rgb, up, label(o, lv))
        fig.tight_layout()
        fig.savefig(out / f"{o['object']}_clusters.png")
        plt.close(fig)
    for level in levels:
        cols = 5
        rows = max(1, math.ceil(len(objs) / cols))
        fig, axes = plt.subplots(rows, cols, figsize=(2.6 * cols, 2.9 * rows), dpi=80)
        axes = np.atleast_1d(axes).ravel()
        for ax in axes:
            ax.axis("off")
        for ax, o in zip(axes, objs):
            lv = next(l for l in o["levels"] if l["level_m"] == level)
            v, f, rgb, up = meshes[(o["object"], level)]
            draw(ax, v, f, rgb, up, label(o, lv))
        fig.suptitle(f"quadric-surface clusters at {level * 1000:g} mm (red ellipsoid, blue "
                     "cylinder, green one-sheet hyperboloid, grey other)", fontsize=9)
        fig.tight_layout()
        fig.savefig(out / f"clusters_{level * 1000:g}mm.png")
        plt.close(fig)
    print(f"render_clusters: wrote {len(objs)} object pictures and {len(levels)} sheets to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
