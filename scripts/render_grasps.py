#!/usr/bin/env python3
"""Draw the best convex and the best constriction grasp of every object of a planner JSON.

Input: the JSON written by `quadgrasp_plan --json PATH` (a list of objects, each with its mesh
file, best_convex and best_constriction candidate). Output, in --out:
  <name>_grasps.png  two panels, best convex | best constriction, each with a caption line
                     (surface, contact condition, contact area per pad in cm2, e_n per pad in mm,
                     stability index in mm);
  grasps.png         the same panels for all (selected) objects, one row per object.

The mesh is drawn light grey and shaded, pad 0 red, pad 1 blue (at the contact width, i.e. at
first touch), fingers and palm as semi-transparent dark boxes (from models/gripper.json), the
pads' pressure centres as yellow dots (always drawn on top). Everything goes into one
Poly3DCollection so that matplotlib's per-polygon depth sort orders mesh and gripper together.

Camera: the view direction is kept perpendicular to the closing axis (both pads side by side,
their contact faces seen edge-on, so the pinch shows in silhouette) and is rotated about that
axis to the angle where the fewest pad sample points are hidden by the mesh (ray casting; the
palm counts as half hidden), with a mild preference for looking down at about 20 degrees.

usage: render_grasps.py PLAN_JSON --out DIR [--objects a,b] [--gripper FILE]
Exit status 0, or 2 on a bad input (one line naming the file and the problem).
"""
import argparse
import importlib.util
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_GRIPPER = ROOT / "models" / "gripper.json"

PAD_RGB = [(0.90, 0.08, 0.08), (0.08, 0.25, 0.95)]  # pad 0 red, pad 1 blue
MESH_GREY = 0.85
MAX_FACES = 12000


class InputError(Exception):
    """A bad input: the message names the file and the problem (one line)."""


# ------------------------------------------------------------------------------------------
# Inputs
# ------------------------------------------------------------------------------------------
_read_ply = None


def read_mesh(path):
    """(vertices (n,3), faces (m,3)) via models/generate.py's read_ply (binary or ASCII PLY)."""
    global _read_ply
    if _read_ply is None:
        spec = importlib.util.spec_from_file_location("qg_generate", ROOT / "models" / "generate.py")
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        _read_ply = mod.read_ply
    try:
        v, f = _read_ply(str(path))
    except FileNotFoundError:
        raise InputError(f"{path}: mesh file not found") from None
    except (OSError, ValueError, KeyError, IndexError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: cannot read the mesh ({e})") from None
    if len(f) == 0 or f.min() < 0 or f.max() >= len(v):
        raise InputError(f"{path}: not a usable triangle mesh")
    return v, f


def decimate(v, f, max_faces=MAX_FACES):
    """Vertex-clustering decimation to at most about max_faces triangles (no-op if fewer)."""
    if len(f) <= max_faces:
        return v, f
    span = float((v.max(0) - v.min(0)).max())
    cell = span / 400.0
    while True:
        key = np.floor((v - v.min(0)) / cell).astype(np.int64)
        _, inv = np.unique(key, axis=0, return_inverse=True)
        inv = inv.ravel()
        g = inv[f]
        keep = (g[:, 0] != g[:, 1]) & (g[:, 1] != g[:, 2]) & (g[:, 0] != g[:, 2])
        g = np.unique(np.sort(g[keep], axis=1), axis=0, return_index=True)[1]
        ff = inv[f][keep][np.sort(g)]
        if len(ff) <= max_faces:
            n = inv.max() + 1
            vv = np.zeros((n, 3))
            np.add.at(vv, inv, v)
            vv /= np.bincount(inv, minlength=n)[:, None]
            return vv, ff
        cell *= 1.25


def _vec3(c, key, where):
    x = c.get(key)
    if not (isinstance(x, list) and len(x) == 3 and all(isinstance(t, (int, float)) for t in x)):
        raise InputError(f"{where}: '{key}' is not a 3-vector")
    return np.asarray(x, dtype=float)


def check_candidate(c, where):
    if not isinstance(c, dict):
        raise InputError(f"{where}: not a candidate object")
    for k in ("position_m", "approach", "closing"):
        _vec3(c, k, where)
    if not isinstance(c.get("contact_width_m"), (int, float)):
        raise InputError(f"{where}: no contact_width_m")
    pads = c.get("pads")
    if not (isinstance(pads, list) and len(pads) == 2 and all(isinstance(p, dict) for p in pads)):
        raise InputError(f"{where}: 'pads' is not a list of two pads")


def load_plan(path):
    p = Path(path)
    try:
        text = p.read_text()
    except FileNotFoundError:
        raise InputError(f"{path}: file not found") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a directory, not a planner JSON file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: cannot read ({e})") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise InputError(f"{path}: not JSON ({e})") from None
    need = "a list of objects with name, path, best_convex, best_constriction"
    if not isinstance(doc, list):
        raise InputError(f"{path}: not a planner JSON (expected {need}, "
                         f"got a {type(doc).__name__})")
    if not doc:
        raise InputError(f"{path}: planner JSON without objects")
    for i, o in enumerate(doc):
        if not (isinstance(o, dict) and isinstance(o.get("name"), str)
                and isinstance(o.get("path"), str)
                and "best_convex" in o and "best_constriction" in o):
            raise InputError(f"{path}: not a planner JSON (entry {i} is not an object with "
                             "name, path, best_convex, best_constriction)")
        for k in ("best_convex", "best_constriction"):
            if o[k] is not None:
                check_candidate(o[k], f"{path}: {o['name']}.{k}")
    return doc


def load_gripper(path):
    try:
        g = json.loads(Path(path).read_text())
        geo = {
            "pad_w": g["pad"]["width_m"], "pad_l": g["pad"]["length_m"],
            "pad_t": g["pad"]["thickness_m"],
            "fin_t": g["finger"]["thickness_m"], "fin_w": g["finger"].get("width_m",
                                                                           g["pad"]["width_m"]),
            "fin_l": g["finger"]["length_m"], "tip": g["finger"]["tip_extension_m"],
            "palm_size": np.asarray(g["palm"]["size_m"], float),
            "palm_center": np.asarray(g["palm"]["center_m"], float),
        }
    except FileNotFoundError:
        raise InputError(f"{path}: gripper file not found") from None
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise InputError(f"{path}: not a gripper description ({e})") from None
    return geo


# ------------------------------------------------------------------------------------------
# Geometry
# ------------------------------------------------------------------------------------------
def grasp_frame(c):
    """(R, p): columns of R are G's x, y (closing), z (approach) in the object frame."""
    z = np.asarray(c["approach"], float)
    z /= np.linalg.norm(z)
    y = np.asarray(c["closing"], float)
    y = y - (y @ z) * z
    y /= np.linalg.norm(y)
    return np.column_stack([np.cross(y, z), y, z]), np.asarray(c["position_m"], float)


def gripper_boxes(c, geo):
    """[(part, lo_G, hi_G)] axis-aligned boxes in G, pads at the contact width."""
    w = float(c["contact_width_m"])
    pw, pl, pt = geo["pad_w"], geo["pad_l"], geo["pad_t"]
    tip_z = pl / 2 + geo["tip"]
    boxes = []
    for k, s in enumerate((-1.0, 1.0)):
        y0, y1 = s * w / 2, s * (w / 2 + pt)
        boxes.append((f"pad{k}", np.array([-pw / 2, min(y0, y1), -pl / 2]),
                      np.array([pw / 2, max(y0, y1), pl / 2])))
        f0, f1 = s * (w / 2 + pt), s * (w / 2 + pt + geo["fin_t"])
        boxes.append((f"finger{k}", np.array([-geo["fin_w"] / 2, min(f0, f1), tip_z - geo["fin_l"]]),
                      np.array([geo["fin_w"] / 2, max(f0, f1), tip_z])))
    h = geo["palm_size"] / 2
    boxes.append(("palm", geo["palm_center"] - h, geo["palm_center"] + h))
    return boxes


def box_quads(lo, hi, cell):
    """The six faces of a box, each split into quads of about `cell` size (better depth sort).
    Returns (quads (n,4,3), outward normals (n,3)) in the box's frame."""
    quads, normals = [], []
    for ax in range(3):
        u, v = [a for a in range(3) if a != ax]
        nu = max(1, int(math.ceil((hi[u] - lo[u]) / cell)))
        nv = max(1, int(math.ceil((hi[v] - lo[v]) / cell)))
        us = np.linspace(lo[u], hi[u], nu + 1)
        vs = np.linspace(lo[v], hi[v], nv + 1)
        for side, val in ((-1, lo[ax]), (1, hi[ax])):
            for i in range(nu):
                for j in range(nv):
                    q = np.zeros((4, 3))
                    q[:, ax] = val
                    q[:, u] = [us[i], us[i + 1], us[i + 1], us[i]]
                    q[:, v] = [vs[j], vs[j], vs[j + 1], vs[j + 1]]
                    quads.append(q)
                    n = np.zeros(3)
                    n[ax] = side
                    normals.append(n)
    return np.array(quads), np.array(normals)


def ray_hits_mesh(origins, d, tri, tmin=1e-4):
    """Bool per origin: does the ray origin + t d (t > tmin) hit a triangle (Moller-Trumbore)."""
    # Cull triangles whose projection (onto the plane normal to d) misses all origins' bbox.
    e1 = np.cross(d, [1.0, 0, 0]) if abs(d[0]) < 0.9 else np.cross(d, [0, 1.0, 0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(d, e1)
    o2 = np.stack([origins @ e1, origins @ e2], -1)
    t2 = np.stack([tri @ e1, tri @ e2], -1)  # (m,3,2)
    lo, hi = o2.min(0), o2.max(0)
    keep = np.all(t2.max(1) >= lo, axis=1) & np.all(t2.min(1) <= hi, axis=1)
    keep &= (tri @ d).max(1) > (origins @ d).min() + tmin
    t = tri[keep]
    hit = np.zeros(len(origins), bool)
    if len(t) == 0:
        return hit
    a, b, c = t[:, 0], t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
    pv = np.cross(d, c)
    det = np.einsum("ij,ij->i", b, pv)
    ok = np.abs(det) > 1e-18
    a, b, c, pv, det = a[ok], b[ok], c[ok], pv[ok], det[ok]
    inv = 1.0 / det
    for i in range(0, len(origins), 16):
        o = origins[i:i + 16]
        s = o[:, None, :] - a[None]
        u = np.einsum("rij,ij->ri", s, pv) * inv
        q = np.cross(s, b[None])
        v = (q @ d) * inv
        tt = np.einsum("rij,ij->ri", q, c) * inv
        h = (u >= 0) & (v >= 0) & (u + v <= 1) & (tt > tmin)
        hit[i:i + 16] = h.any(1)
    return hit


def ray_hits_box(origins, d, lo, hi):
    """Bool per origin: does the ray origin + t d (t > 0) pass through the box [lo, hi]."""
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / np.where(np.abs(d) < 1e-12, 1e-12, d)
        t0 = (lo - origins) * inv
        t1 = (hi - origins) * inv
    tn = np.minimum(t0, t1).max(1)
    tf = np.maximum(t0, t1).min(1)
    return (tf >= np.maximum(tn, 0.0)) & (tf > 0)


def pad_samples(c, geo, n=(5, 7)):
    """Sample points (object frame) on the mid-thickness plane of both pads: (2*n0*n1, 3)."""
    R, p = grasp_frame(c)
    w = float(c["contact_width_m"])
    xs = np.linspace(-geo["pad_w"] / 2, geo["pad_w"] / 2, n[0])
    zs = np.linspace(-geo["pad_l"] / 2, geo["pad_l"] / 2, n[1])
    X, Z = np.meshgrid(xs, zs)
    pts = []
    for s in (-1, 1):
        Y = np.full_like(X, s * (w / 2 + geo["pad_t"] / 2))
        pts.append(np.stack([X, Y, Z], -1).reshape(-1, 3))
    return np.concatenate(pts) @ R.T + p


def view_of(d, up_hint=None):
    """(elev, azim) in degrees for a camera in direction d (from the scene to the eye)."""
    d = d / np.linalg.norm(d)
    elev = math.degrees(math.asin(max(-1.0, min(1.0, d[2]))))
    if math.hypot(d[0], d[1]) > 0.1 or up_hint is None:
        azim = math.degrees(math.atan2(d[1], d[0]))
    else:  # looking (almost) straight down or up: put up_hint (closing) across the screen
        azim = math.degrees(math.atan2(-up_hint[0], up_hint[1]))
    return elev, azim


def choose_view(c, geo, tri, steps=24, prefer_elev=20.0):
    """Direction d (unit, towards the camera) perpendicular to the closing axis, maximising the
    visible fraction of the pads' sample points, with a slight preference for `prefer_elev`."""
    R, p = grasp_frame(c)
    x, z = R[:, 0], R[:, 2]
    pts = pad_samples(c, geo)
    half = len(pts) // 2
    palm = [b for b in gripper_boxes(c, geo) if b[0] == "palm"][0]
    pts_g = np.vstack([(pts - p) @ R, [0.0, 0.0, 0.0]])  # palm test in G, + the grasp point
    best = None
    for k in range(steps):
        th = 2 * math.pi * k / steps
        d = math.cos(th) * x + math.sin(th) * z
        hidden = np.concatenate([ray_hits_mesh(pts[:half], d, tri),
                                 ray_hits_mesh(pts[half:], d, tri)])
        behind_palm = ray_hits_box(pts_g, R.T @ d, palm[1], palm[2])
        vis = np.where(hidden, 0.0, np.where(behind_palm[:-1], 0.5, 1.0)).mean()
        vis -= 0.3 * behind_palm[-1]  # the palm in front of the grasp point
        elev = math.degrees(math.asin(max(-1.0, min(1.0, d[2]))))
        score = vis - 0.004 * abs(elev - prefer_elev)
        if best is None or score > best[0] + 1e-9:
            best = (score, d, vis)
    return best[1], best[2]


def pad_gaps(c, geo, tri):
    """Per pad: gap (m) from its contact face (at the contact width) to the mesh along the
    closing axis over the pad's footprint: the distance to the outermost object point between
    the pad layers (|y| <= w/2 + pad thickness). ~0 at first touch; > 0: the pad floats off
    the surface; < 0: the object reaches into the pad. nan: nothing under the pad."""
    R, p = grasp_frame(c)
    w = float(c["contact_width_m"])
    lim = w / 2 + geo["pad_t"]
    xs = np.linspace(-geo["pad_w"] / 2, geo["pad_w"] / 2, 9)
    zs = np.linspace(-geo["pad_l"] / 2, geo["pad_l"] / 2, 13)
    tg = (tri - p) @ R  # triangles in G
    ys = np.array([y for x in xs for z in zs for y in _line_y_hits(x, z, tg)])
    out = []
    for s in (-1, 1):
        side = ys[(ys * s > 0) & (np.abs(ys) <= lim)] if len(ys) else ys
        out.append(float(w / 2 - np.abs(side).max()) if len(side) else float("nan"))
    return out


def mesh_in_gripper(c, geo, v, tol=1e-4):
    """{part: (vertices inside, depth m)} for the mesh vertices inside a gripper box."""
    R, p = grasp_frame(c)
    vg = (v - p) @ R
    res = {}
    for part, lo, hi in gripper_boxes(c, geo):
        m = np.all((vg > lo + tol) & (vg < hi - tol), axis=1)
        if m.any():
            res[part] = (int(m.sum()), float(np.minimum(vg[m] - lo, hi - vg[m]).min(1).max()))
    return res


def _line_y_hits(x, z, tg):
    """y coordinates where the line {(x, t, z)} crosses triangles tg (in G)."""
    a, b, c = tg[:, 0], tg[:, 1], tg[:, 2]
    # 2-D barycentric in the (x, z) plane
    ax, az, bx, bz, cx, cz = a[:, 0], a[:, 2], b[:, 0], b[:, 2], c[:, 0], c[:, 2]
    den = (bz - cz) * (ax - cx) + (cx - bx) * (az - cz)
    ok = np.abs(den) > 1e-18
    with np.errstate(divide="ignore", invalid="ignore"):
        l1 = ((bz - cz) * (x - cx) + (cx - bx) * (z - cz)) / den
        l2 = ((cz - az) * (x - cx) + (ax - cx) * (z - cz)) / den
    l3 = 1 - l1 - l2
    m = ok & (l1 >= 0) & (l2 >= 0) & (l3 >= 0)
    return list(l1[m] * a[m, 1] + l2[m] * b[m, 1] + l3[m] * c[m, 1])


# ------------------------------------------------------------------------------------------
# Drawing
# ------------------------------------------------------------------------------------------
def caption(c):
    if c is None:
        return "no valid grasp"
    s = str(c.get("surface", "?"))
    cc = c.get("contact_condition")
    if cc:
        s += f", CC{cc}"
    pads = c["pads"]
    area = "/".join(f"{p.get('area_m2', float('nan')) * 1e4:.2f}" for p in pads)
    en = "/".join(f"{p.get('e_n_m', float('nan')) * 1e3:.2f}" for p in pads)
    si = c.get("stability_index_m")
    si = f"{si * 1e3:.2f} mm" if isinstance(si, (int, float)) else "?"
    return f"{s} | area {area} cm2 | e_n {en} mm | index {si}"


def _shade(normals, light, lo=0.35):
    n = normals / (np.linalg.norm(normals, axis=1, keepdims=True) + 1e-300)
    return lo + (1 - lo) * np.abs(n @ light)  # two-sided


def panel_view(mesh, c, geo):
    """(elev, azim, d) of the camera for a panel (c None: a default three-quarter view)."""
    if c is None:
        elev, azim = 20.0, -60.0
        e, a = math.radians(elev), math.radians(azim)
        return elev, azim, np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a),
                                     math.sin(e)])
    v, f = mesh
    d, _ = choose_view(c, geo, v[f])
    elev, azim = view_of(d, up_hint=grasp_frame(c)[0][:, 1])
    return elev, azim, d


def _fit(ax, pts, mid, half, fill=0.94):
    """Zoom and pan the (orthographic, equal-aspect) 3-D axes so that pts fill the axes."""
    from mpl_toolkits.mplot3d import proj3d

    zoom = 1.0
    for _ in range(3):
        ax.set_xlim(mid[0] - half[0], mid[0] + half[0])
        ax.set_ylim(mid[1] - half[1], mid[1] + half[1])
        ax.set_zlim(mid[2] - half[2], mid[2] + half[2])
        ax.set_box_aspect(tuple(2 * half), zoom=zoom)
        M = ax.get_proj()

        def to_px(q):
            x, y, _ = proj3d.proj_transform(q[:, 0], q[:, 1], q[:, 2], M)
            return ax.transData.transform(np.column_stack([x, y]))

        px = to_px(pts)
        lo, hi = px.min(0), px.max(0)
        bb = ax.bbox
        bc = np.array([bb.x0 + bb.width / 2, bb.y0 + bb.height / 2])
        # pixels per metre along x, y, z (the projection is linear): pan by the least-norm shift
        J = (to_px(mid + np.eye(3) * 1e-3) - to_px(mid[None]))[:, :].T / 1e-3  # (2, 3)
        mid = mid + np.linalg.pinv(J) @ ((lo + hi) / 2 - bc)
        zoom *= fill * min(bb.width / max(hi[0] - lo[0], 1e-9),
                           bb.height / max(hi[1] - lo[1], 1e-9))
    ax.set_xlim(mid[0] - half[0], mid[0] + half[0])
    ax.set_ylim(mid[1] - half[1], mid[1] + half[1])
    ax.set_zlim(mid[2] - half[2], mid[2] + half[2])
    ax.set_box_aspect(tuple(2 * half), zoom=zoom)


def draw_panel(ax, mesh, c, geo, title, view, fontsize=8):
    """One 3-D panel: mesh, and the grasp c (or 'no valid grasp' when c is None)."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    v, f = mesh
    tri = v[f]
    elev, azim, d = view
    # light from the camera, a bit from above and the left
    up = np.array([0.0, 0.0, 1.0]) - d[2] * d
    up = up / np.linalg.norm(up) if np.linalg.norm(up) > 1e-6 else np.array([1.0, 0, 0])
    right = np.cross(d, up)
    light = d + 0.5 * up - 0.3 * right
    light /= np.linalg.norm(light)

    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    sh = _shade(n, light)
    # all polygons as quads (triangles repeat their last corner): one (n, 4, 3) array, so
    # that mplot3d need not pad ragged polygons
    polys = [np.concatenate([tri, tri[:, 2:3]], axis=1)]
    cols = [np.column_stack([MESH_GREY * sh, MESH_GREY * sh, MESH_GREY * sh * 1.02,
                             np.ones(len(sh))]).clip(0, 1)]
    pts_all = [v]
    if c is not None:
        R, p = grasp_frame(c)
        for part, lo, hi in gripper_boxes(c, geo):
            # opaque pads: small quads for the depth sort; translucent boxes: one quad per
            # face (overlapping quad seams would show as dark lines)
            cell = 0.005 if part.startswith("pad") else 1.0
            q, nq = box_quads(lo, hi, cell)
            qw = q @ R.T + p
            s = _shade(nq @ R.T, light, lo=0.55)
            if part.startswith("pad"):
                rgb, alpha = np.asarray(PAD_RGB[int(part[-1])]), 1.0
            elif part == "palm":
                rgb, alpha = np.array([0.22, 0.22, 0.25]), 0.22
            else:
                rgb, alpha = np.array([0.18, 0.18, 0.2]), 0.45
            cols.append(np.column_stack([rgb[None] * s[:, None], np.full(len(s), alpha)]))
            polys.append(qw)
            pts_all.append(qw.reshape(-1, 3))
    pc = Poly3DCollection(np.concatenate(polys), facecolors=np.concatenate(cols), edgecolors="none",
                          linewidths=0, antialiased=False)
    ax.add_collection3d(pc, autolim=False)
    if c is not None:
        pcs = np.array([pd.get("point_m", [np.nan] * 3) for pd in c["pads"]], float)
        ax.scatter(pcs[:, 0], pcs[:, 1], pcs[:, 2], s=fontsize * 2.6, c="yellow",
                   edgecolors="black", linewidths=0.7, depthshade=False, zorder=10)
    allp = np.concatenate(pts_all)
    lo, hi = allp.min(0), allp.max(0)
    ax.set_proj_type("ortho")
    ax.view_init(elev=elev, azim=azim, roll=0)
    ax.set_axis_off()
    _fit(ax, allp, (lo + hi) / 2, np.maximum((hi - lo) / 2, 1e-3) * 1.02)
    ax.set_title(title, fontsize=fontsize, pad=0)
    ax.text2D(0.5, -0.01, caption(c), transform=ax.transAxes, ha="center", va="top",
              fontsize=fontsize * 0.85)
    if c is None:
        ax.text2D(0.5, 0.5, "no valid grasp", transform=ax.transAxes, ha="center",
                  va="center", fontsize=fontsize * 1.4, color="firebrick")


def new_axes(fig, rows, cols, index):
    return fig.add_subplot(rows, cols, index, projection="3d", computed_zorder=False)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("plan", help="JSON written by quadgrasp_plan --json")
    ap.add_argument("--out", required=True, help="folder for the PNGs")
    ap.add_argument("--objects", help="comma-separated object names (default: all)")
    ap.add_argument("--gripper", default=str(DEFAULT_GRIPPER), help="gripper description")
    ap.add_argument("--check", action="store_true",
                    help="also print, per grasp, the pad-to-mesh gaps at the contact width and "
                         "any mesh vertices inside the gripper boxes")
    args = ap.parse_args(argv)
    try:
        doc = load_plan(args.plan)
        geo = load_gripper(args.gripper)
        objs = doc
        if args.objects:
            want = [s.strip() for s in args.objects.split(",") if s.strip()]
            names = [o["name"] for o in doc]
            missing = [w for w in want if w not in names]
            if missing:
                raise InputError(f"{args.plan}: no object named {', '.join(missing)} "
                                 f"(has: {', '.join(names)})")
            objs = [o for o in doc if o["name"] in want]
        meshes = {}
        for o in objs:
            mp = Path(o["path"])
            if not mp.is_absolute() and not mp.exists():
                mp = Path(args.plan).resolve().parent / mp
            meshes[o["name"]] = decimate(*read_mesh(mp))
    except InputError as e:
        print(f"render_grasps: {e}", file=sys.stderr)
        return 2

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    kinds = [("best_convex", "best convex"), ("best_constriction", "best constriction")]

    def title(o, key, label):
        c = o[key]
        r = f" (rank {c['rank']})" if c is not None and "rank" in c else ""
        return f"{o['name']}: {label}{r}"

    views = {(o["name"], key): panel_view(meshes[o["name"]], o[key], geo)
             for o in objs for key, _ in kinds}
    if args.check:
        for o in objs:
            v, f = meshes[o["name"]]
            for key, _ in kinds:
                c = o[key]
                if c is None:
                    print(f"{o['name']} {key}: none")
                    continue
                gaps = pad_gaps(c, geo, v[f])
                inside = {k: f"{n} vertices, {dep * 1e3:.1f} mm deep"
                          for k, (n, dep) in mesh_in_gripper(c, geo, v).items()}
                print(f"{o['name']} {key} ({c.get('surface')}): contact width "
                      f"{c['contact_width_m'] * 1e3:.1f} mm, pad gaps "
                      f"{gaps[0] * 1e3:.2f}/{gaps[1] * 1e3:.2f} mm, mesh inside gripper: "
                      f"{inside or 'none'}")

    for o in objs:
        fig = plt.figure(figsize=(10, 5.4), dpi=100)
        # the layout first: the panels are fitted to their final size
        fig.subplots_adjust(left=0.01, right=0.99, top=0.93, bottom=0.07, wspace=0.04)
        for k, (key, label) in enumerate(kinds):
            ax = new_axes(fig, 1, 2, k + 1)
            draw_panel(ax, meshes[o["name"]], o[key], geo, title(o, key, label),
                       views[(o["name"], key)], fontsize=10)
        fig.savefig(out / f"{o['name']}_grasps.png")
        plt.close(fig)

    rows = len(objs)
    ph = 3.3  # inches per row
    top, bottom = 0.45, 0.15
    H = ph * rows + top + bottom
    fig = plt.figure(figsize=(7.6, H), dpi=100)
    fig.subplots_adjust(left=0.01, right=0.99, top=1 - top / H, bottom=bottom / H,
                        wspace=0.04, hspace=0.16)
    for i, o in enumerate(objs):
        for k, (key, label) in enumerate(kinds):
            ax = new_axes(fig, rows, 2, 2 * i + k + 1)
            draw_panel(ax, meshes[o["name"]], o[key], geo, title(o, key, label),
                       views[(o["name"], key)], fontsize=8)
    fig.suptitle("quadgrasp: best convex | best constriction grasp per object (pad 0 red, pad 1 "
                 "blue, pressure centres yellow)", fontsize=8.5, y=1 - 0.12 / H)
    fig.savefig(out / "grasps.png")
    plt.close(fig)
    print(f"render_grasps: wrote {len(objs)} object pictures and grasps.png to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
