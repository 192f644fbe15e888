#!/usr/bin/env python3
"""Deterministic generator of the nine everyday objects of Tsuji et al., IROS 2014, Fig. 10.

Writes, into models/objects/ (or --out DIR):
  <name>.ply       closed, 2-manifold, outward-oriented triangle meshes, metres, z up,
                   standing on z = 0, bounding box centred on the z axis;
                   binary little-endian PLY: vertex x,y,z double; face list uchar int
  manifest.json    one entry per object (see models/README.md)
  preview.png      3x3 shaded renders (needs matplotlib; skipped with --no-preview)

Surfaces of revolution (bowl, both PET bottles, tokkuri, salt shaker, squeeze bottle) are
made by revolving an adaptively sampled, filleted profile curve r(z).  The toy duck, the toy
cat and the teapot are implicit surfaces (smooth unions of ellipsoids, round cones and a
torus) polygonised with skimage.measure.marching_cubes, then relaxed tangentially and
projected back onto the implicit surface.

Nothing is random.  Coordinates are rounded to 1e-9 m before writing, so that running the
generator twice (on the same package versions) gives byte-identical files.

Usage:  python models/generate.py [--out DIR] [--no-preview] [--only NAME ...]
Importable helpers: read_ply, write_ply, check_mesh, mesh_stats, section_radius.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_OUT = os.path.join(HERE, "objects")

MIN_TRIANGLES = 2000
MAX_TRIANGLES = 20000
MIN_TRIANGLE_AREA = 1e-12  # m^2 (= 1e-6 mm^2); anything smaller counts as degenerate
COORD_DECIMALS = 9  # vertex coordinates are rounded to 1e-9 m
PROBE_M = 0.02  # a declared constriction must be narrower than the mesh this far above/below


# --------------------------------------------------------------------------------------
# PLY input / output
# --------------------------------------------------------------------------------------
_FACE_DTYPE = np.dtype([("n", "u1"), ("i", "<i4", (3,))])


def write_ply(path, vertices, faces, comment=None):
    """Binary little-endian PLY: vertex x,y,z as double, face as 'list uchar int'."""
    v = np.ascontiguousarray(vertices, dtype="<f8")
    f = np.asarray(faces, dtype=np.int64)
    assert v.ndim == 2 and v.shape[1] == 3 and f.ndim == 2 and f.shape[1] == 3
    header = ["ply", "format binary_little_endian 1.0"]
    if comment:
        header.append("comment " + comment)
    header += [
        "element vertex %d" % len(v),
        "property double x",
        "property double y",
        "property double z",
        "element face %d" % len(f),
        "property list uchar int vertex_indices",
        "end_header",
    ]
    rec = np.empty(len(f), dtype=_FACE_DTYPE)
    rec["n"] = 3
    rec["i"] = f.astype("<i4")
    with open(path, "wb") as fh:
        fh.write(("\n".join(header) + "\n").encode("ascii"))
        fh.write(v.tobytes())
        fh.write(rec.tobytes())


_PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}


def read_ply(path):
    """Tiny PLY reader (binary little-endian or ASCII) for triangle meshes.

    Supports a vertex element whose properties include x, y, z (any scalar type; other
    scalar properties are skipped) and a face element with a single list property of
    triangles.  Returns (vertices float64 (n,3), faces int64 (m,3)).
    """
    with open(path, "rb") as fh:
        data = fh.read()
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise ValueError("%s: not a PLY file" % path)
    body_start = data.index(b"\n", end) + 1
    lines = data[:end].decode("ascii").splitlines()
    fmt = None
    elements = []  # [name, count, [props]]; prop = (name, type) or (name, count_t, item_t)
    for line in lines[1:]:
        tok = line.split()
        if not tok or tok[0] in ("comment", "obj_info"):
            continue
        if tok[0] == "format":
            fmt = tok[1]
        elif tok[0] == "element":
            elements.append([tok[1], int(tok[2]), []])
        elif tok[0] == "property":
            if tok[1] == "list":
                elements[-1][2].append((tok[4], tok[2], tok[3]))
            else:
                elements[-1][2].append((tok[2], tok[1]))
    if fmt not in ("binary_little_endian", "ascii"):
        raise ValueError("%s: unsupported PLY format %r" % (path, fmt))
    verts = faces = None
    if fmt == "ascii":
        tokens = data[body_start:].split()
        pos = 0
        for name, count, props in elements:
            if name == "vertex":
                n = len(props)
                arr = np.array(tokens[pos:pos + n * count], dtype=np.float64).reshape(count, n)
                pos += n * count
                names = [p[0] for p in props]
                verts = arr[:, [names.index("x"), names.index("y"), names.index("z")]]
            elif name == "face":
                out = np.empty((count, 3), dtype=np.int64)
                for k in range(count):
                    c = int(tokens[pos])
                    if c != 3:
                        raise ValueError("%s: non-triangle face" % path)
                    out[k] = [int(t) for t in tokens[pos + 1:pos + 4]]
                    pos += 4
                faces = out
            else:
                pos += sum(1 for _ in props) * count  # scalar-only elements
        return verts, faces
    pos = body_start
    for name, count, props in elements:
        if any(len(p) == 3 for p in props):
            if len(props) != 1:
                raise ValueError("%s: only a single list property per element supported" % path)
            _, ct, it = props[0]
            dt = np.dtype([("n", "<" + _PLY_TYPES[ct]), ("i", "<" + _PLY_TYPES[it], (3,))])
            rec = np.frombuffer(data, dtype=dt, count=count, offset=pos)
            if count and not np.all(rec["n"] == 3):
                raise ValueError("%s: non-triangle face (or mixed face sizes)" % path)
            pos += dt.itemsize * count
            if name == "face":
                faces = rec["i"].astype(np.int64)
        else:
            dt = np.dtype([(p[0], "<" + _PLY_TYPES[p[1]]) for p in props])
            rec = np.frombuffer(data, dtype=dt, count=count, offset=pos)
            pos += dt.itemsize * count
            if name == "vertex":
                verts = np.stack([rec["x"], rec["y"], rec["z"]], axis=1).astype(np.float64)
    if verts is None or faces is None:
        raise ValueError("%s: missing vertex or face element" % path)
    return verts, faces


# --------------------------------------------------------------------------------------
# Mesh checks and statistics (numpy only)
# --------------------------------------------------------------------------------------
def _components(n_vertices, edges):
    """Connected-component label per vertex (min-label propagation + pointer jumping)."""
    lab = np.arange(n_vertices, dtype=np.int64)
    a, b = edges[:, 0], edges[:, 1]
    while True:
        m = np.minimum(lab[a], lab[b])
        new = lab.copy()
        np.minimum.at(new, a, m)
        np.minimum.at(new, b, m)
        new = new[new]
        new = new[new]
        if np.array_equal(new, lab):
            return lab
        lab = new


def _face_areas(v, f):
    e1 = v[f[:, 1]] - v[f[:, 0]]
    e2 = v[f[:, 2]] - v[f[:, 0]]
    return 0.5 * np.linalg.norm(np.cross(e1, e2), axis=1)


def signed_volume(vertices, faces):
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return float(np.sum(a * np.cross(b, c)) / 6.0)


def check_mesh(vertices, faces, min_triangles=MIN_TRIANGLES, max_triangles=MAX_TRIANGLES):
    """Return a list of problems (empty list == mesh is fine).

    Checks: array shapes/finite values/index range; triangle count range; no degenerate
    (repeated-index or area < MIN_TRIANGLE_AREA) triangles; no duplicate or unreferenced
    vertices; closed and edge-manifold with consistent orientation (every directed edge
    occurs exactly once and its reverse exactly once, i.e. every edge is shared by exactly
    two triangles traversing it in opposite directions); vertex-manifold (the triangles
    around each vertex form a single fan); one connected shell; signed volume > 0
    (outward normals).
    """
    problems = []
    v = np.asarray(vertices)
    f = np.asarray(faces)
    if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3:
        return ["bad array shapes: vertices %s faces %s" % (v.shape, f.shape)]
    v = v.astype(np.float64)
    f = f.astype(np.int64)
    nv, nf = len(v), len(f)
    if nf == 0 or nv == 0:
        return ["empty mesh"]
    if not np.all(np.isfinite(v)):
        problems.append("non-finite vertex coordinates")
    if f.min() < 0 or f.max() >= nv:
        return problems + ["face index out of range"]
    if not (min_triangles <= nf <= max_triangles):
        problems.append("triangle count %d outside [%d, %d]" % (nf, min_triangles, max_triangles))
    rep = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 0] == f[:, 2])
    if rep.any():
        problems.append("%d triangles with repeated vertex indices" % int(rep.sum()))
    area = _face_areas(v, f)
    small = area < MIN_TRIANGLE_AREA
    if small.any():
        problems.append("%d degenerate triangles (area < %g m^2, min %.3g)"
                        % (int(small.sum()), MIN_TRIANGLE_AREA, float(area.min())))
    if len(np.unique(v, axis=0)) != nv:
        problems.append("%d duplicate vertices" % (nv - len(np.unique(v, axis=0))))
    used = np.zeros(nv, dtype=bool)
    used[f.ravel()] = True
    if not used.all():
        problems.append("%d unreferenced vertices" % int((~used).sum()))
    # directed edges
    src = f.ravel()
    dst = f[:, [1, 2, 0]].ravel()
    key = src * nv + dst
    uk, cnt = np.unique(key, return_counts=True)
    if np.any(cnt > 1):
        problems.append("%d directed edges used more than once (non-manifold edge or "
                        "inconsistent orientation)" % int((cnt > 1).sum()))
    rkey = dst * nv + src
    pos = np.searchsorted(uk, rkey)
    pos[pos >= len(uk)] = 0
    has_rev = uk[pos] == rkey
    if not has_rev.all():
        problems.append("%d edges without an opposite half-edge (open boundary or "
                        "inconsistent orientation)" % int((~has_rev).sum()))
    # vertex manifoldness: link of each vertex is a single cycle
    if not problems or all("triangle count" in p for p in problems):
        corner_v = f.ravel()
        nxt = f[:, [1, 2, 0]].ravel()
        prv = f[:, [2, 0, 1]].ravel()
        order = np.argsort(corner_v, kind="stable")
        cv, cn, cp = corner_v[order], nxt[order], prv[order]
        starts = np.searchsorted(cv, np.arange(nv))
        ends = np.searchsorted(cv, np.arange(nv), side="right")
        bad = 0
        for i in range(nv):
            s, e = starts[i], ends[i]
            if e - s < 3:
                bad += 1
                continue
            succ = dict(zip(cn[s:e].tolist(), cp[s:e].tolist()))
            first = cn[s]
            cur = succ.get(first)
            steps = 1
            while cur is not None and cur != first and steps <= e - s:
                cur = succ.get(cur)
                steps += 1
            if cur != first or steps != e - s:
                bad += 1
        if bad:
            problems.append("%d non-manifold vertices (triangle fan is not a single disk)" % bad)
    edges = np.stack([src, dst], axis=1)
    lab = _components(nv, edges)
    ncomp = len(np.unique(lab[used])) if used.any() else 0
    if ncomp != 1:
        problems.append("%d connected components (want one shell)" % ncomp)
    vol = signed_volume(v, f)
    if not vol > 0:
        problems.append("signed volume %.3g <= 0 (normals not outward)" % vol)
    return problems


def mesh_stats(vertices, faces):
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    dv = np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0
    vol = float(dv.sum())
    centroid = ((a + b + c) / 4.0 * dv[:, None]).sum(axis=0) / vol
    und = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    n_edges = len(np.unique(und[:, 0] * len(v) + und[:, 1]))
    euler = len(v) - n_edges + len(f)
    lo, hi = v.min(axis=0), v.max(axis=0)
    return {
        "volume_m3": vol,
        "area_m2": float(_face_areas(v, f).sum()),
        "centroid_m": centroid,
        "bbox_min": lo,
        "bbox_max": hi,
        "genus": (2 - euler) // 2,
        "euler": euler,
    }


def section_points(vertices, faces, z):
    """Points where the mesh edges cross the horizontal plane at height z."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    s = v[:, 2] - z
    pos = s >= 0.0
    pf = pos[f]
    f = f[pf.any(axis=1) & ~pf.all(axis=1)]
    if len(f) == 0:
        return np.zeros((0, 2))
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    e = np.sort(e, axis=1)
    e = e[pos[e[:, 0]] != pos[e[:, 1]]]
    key = np.unique(e[:, 0] * len(v) + e[:, 1])
    a, b = key // len(v), key % len(v)
    sa, sb = s[a], s[b]
    t = sa / (sa - sb)
    p = v[a] + t[:, None] * (v[b] - v[a])
    return p[:, :2]


def section_radius(vertices, faces, z, n_dir=90):
    """Radius of the horizontal cross-section of the mesh at height z.

    Defined as half the mean caliper width of the section (mean over n_dir directions
    of max(p.u) - min(p.u) over the section points p): the radius for a circle, about the
    mean of the semi-axes for an ellipse, insensitive to holes (a hollow mouth).  Returns
    (radius, centre_xy) where centre_xy is the centre of the section's x/y extent;
    (0, None) if the plane misses the mesh.
    """
    p = section_points(vertices, faces, z)
    if len(p) < 3:
        return 0.0, None
    ang = np.arange(n_dir) * (np.pi / n_dir)
    u = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    proj = p @ u.T
    width = proj.max(axis=0) - proj.min(axis=0)
    centre = 0.5 * (p.min(axis=0) + p.max(axis=0))
    return float(width.mean() / 2.0), centre


# --------------------------------------------------------------------------------------
# Surfaces of revolution
# --------------------------------------------------------------------------------------
class Profile:
    """A dense (r, z) polyline from the axis back to the axis, with corners to fillet."""

    STEP = 5e-5  # dense sampling step, m

    def __init__(self, r, z):
        self.pts = [(float(r), float(z))]
        self.corners = {}

    @property
    def last(self):
        return self.pts[-1]

    def line_to(self, r, z):
        r0, z0 = self.last
        n = max(2, int(math.ceil(math.hypot(r - r0, z - z0) / self.STEP)))
        for k in range(1, n + 1):
            t = k / n
            self.pts.append((r0 + (r - r0) * t, z0 + (z - z0) * t))
        return self

    def curve(self, fn, t0, t1, n=None):
        """Append fn(t) for t in (t0, t1]; fn(t0) must be the current point."""
        p0 = fn(t0)
        assert abs(p0[0] - self.last[0]) < 1e-9 and abs(p0[1] - self.last[1]) < 1e-9, \
            ("curve does not start at the current point", p0, self.last)
        if n is None:
            # estimate length
            ts = np.linspace(t0, t1, 200)
            q = np.array([fn(t) for t in ts])
            length = float(np.sum(np.hypot(*np.diff(q, axis=0).T)))
            n = max(4, int(math.ceil(length / self.STEP)))
        for k in range(1, n + 1):
            t = t0 + (t1 - t0) * k / n
            r, z = fn(t)
            self.pts.append((float(r), float(z)))
        return self

    def r_of_z(self, fn, z1):
        """Append points (fn(z), z) for z from the current z to z1."""
        z0 = self.last[1]
        return self.curve(lambda zz: (fn(zz), zz), z0, z1)

    def arc(self, centre, radius, a0, a1):
        """Circular arc around centre (r,z) from angle a0 to a1 (radians)."""
        cr, cz = centre
        return self.curve(lambda a: (cr + radius * math.cos(a), cz + radius * math.sin(a)), a0, a1)

    def corner(self, size=0.0):
        """Mark the current point as a corner: size > 0 rounds it with a quadratic Bezier
        fillet of tangent length `size`; size == 0 keeps it sharp (a profile vertex is then
        placed exactly on it)."""
        self.corners[len(self.pts) - 1] = float(size)
        return self

    def build(self):
        p = np.array(self.pts, dtype=np.float64)
        seg = np.hypot(*np.diff(p, axis=0).T)
        keep = np.concatenate([[True], seg > 1e-12])
        # map corner indices through the removal of zero-length segments
        idx_map = np.cumsum(keep) - 1
        corners = {int(idx_map[i]): s for i, s in self.corners.items()}
        p = p[keep]
        sharp = np.zeros(len(p), dtype=bool)
        for ci in sorted(corners, reverse=True):
            t = corners[ci]
            if t == 0.0:
                sharp[ci] = True
                continue
            s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
            sc = s[ci]
            assert sc - t > 0 and sc + t < s[-1], "fillet too large"
            ia = np.searchsorted(s, sc - t)  # first index with s >= sc - t
            ib = np.searchsorted(s, sc + t, side="right") - 1  # last index with s <= sc + t
            A = np.array([np.interp(sc - t, s, p[:, 0]), np.interp(sc - t, s, p[:, 1])])
            B = np.array([np.interp(sc + t, s, p[:, 0]), np.interp(sc + t, s, p[:, 1])])
            C = p[ci]
            n = 60
            u = np.linspace(0.0, 1.0, n + 1)[:, None]
            bez = (1 - u) ** 2 * A + 2 * u * (1 - u) * C + u ** 2 * B
            p = np.concatenate([p[:ia], bez, p[ib + 1:]])
            sharp = np.concatenate([sharp[:ia], np.zeros(len(bez), dtype=bool), sharp[ib + 1:]])
            seg = np.hypot(*np.diff(p, axis=0).T)
            k = np.concatenate([[True], seg > 1e-12])
            p, sharp = p[k], sharp[k]
        assert abs(p[0, 0]) < 1e-12 and abs(p[-1, 0]) < 1e-12, "profile must start/end on axis"
        p[0, 0] = 0.0
        p[-1, 0] = 0.0
        assert np.all(p[1:-1, 0] > 1e-6), "profile touches the axis in between"
        # any remaining kink (a junction of pieces that was not filleted) is a sharp corner
        d = np.diff(p, axis=0)
        ang = np.arctan2(d[:, 1], d[:, 0])
        turn = np.abs((np.diff(ang) + np.pi) % (2 * np.pi) - np.pi)
        sharp[1:-1] |= turn > 0.1
        sharp[0] = sharp[-1] = True
        return p, np.flatnonzero(sharp)


def resample(profile, ds_max, dtheta, tol=6e-5):
    """Resample a dense profile (points, indices of sharp corners): each step covers at
    most ~ds_max of arc length, at most ~dtheta of turning and, where the curve is bent
    with radius rho, at most sqrt(8 tol / rho) of turning (a chordal error of about tol).
    Sharp corners (and both ends) are kept exactly."""
    p, keep = profile
    out = [p[:1]]
    for k0, k1 in zip(keep[:-1], keep[1:]):
        q = p[k0:k1 + 1]
        d = np.diff(q, axis=0)
        seg = np.hypot(d[:, 0], d[:, 1])
        cost_seg = seg / ds_max
        if len(q) > 2:
            ang = np.arctan2(d[:, 1], d[:, 0])
            turn = np.abs((np.diff(ang) + np.pi) % (2 * np.pi) - np.pi)  # interior vertices
            rho = 0.5 * (seg[1:] + seg[:-1]) / np.maximum(turn, 1e-15)
            cost_v = turn / np.minimum(dtheta, np.sqrt(8.0 * tol / rho))
            cost_seg[1:] += 0.5 * cost_v
            cost_seg[:-1] += 0.5 * cost_v
        c = np.concatenate([[0.0], np.cumsum(cost_seg)])
        n = max(1, int(math.ceil(c[-1] - 1e-9)))
        ct = np.linspace(0.0, c[-1], n + 1)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        st = np.interp(ct, c, s)
        r = np.stack([np.interp(st, s, q[:, 0]), np.interp(st, s, q[:, 1])], axis=1)
        r[-1] = q[-1]
        out.append(r[1:])
    return np.concatenate(out)


def assert_simple_polyline(q):
    """Raise if the (r, z) polyline crosses itself (then the revolved surface would)."""
    a, b = q[:-1], q[1:]
    n = len(a)
    for i in range(n):
        j = np.arange(i + 2, n)
        if i == 0:
            j = j[j != n - 1] if n > 2 else j
        if len(j) == 0:
            continue
        p, r = a[i], b[i] - a[i]
        qq, s = a[j], b[j] - a[j]
        den = r[0] * s[:, 1] - r[1] * s[:, 0]
        ok = np.abs(den) > 1e-18
        w = qq - p
        t = np.where(ok, (w[:, 0] * s[:, 1] - w[:, 1] * s[:, 0]) / np.where(ok, den, 1.0), -1.0)
        u = np.where(ok, (w[:, 0] * r[1] - w[:, 1] * r[0]) / np.where(ok, den, 1.0), -1.0)
        hit = ok & (t >= 0) & (t <= 1) & (u >= 0) & (u <= 1)
        if hit.any():
            raise RuntimeError("profile crosses itself at segment %d / %s" % (i, j[hit]))


def revolve(profile, n_theta):
    """Revolve an (r, z) polyline (axis -> ... -> axis) around z into a closed mesh."""
    prof = np.asarray(profile, dtype=np.float64)
    rings = prof[1:-1]
    m = len(rings)
    cs = np.array([math.cos(2.0 * math.pi * j / n_theta) for j in range(n_theta)])
    sn = np.array([math.sin(2.0 * math.pi * j / n_theta) for j in range(n_theta)])
    # exact symmetric values where they should be exact
    for j in range(n_theta):
        if (4 * j) % n_theta == 0:
            q = (4 * j) // n_theta
            cs[j], sn[j] = [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)][q]
    verts = [np.array([[0.0, 0.0, prof[0, 1]]])]
    for r, z in rings:
        verts.append(np.stack([r * cs, r * sn, np.full(n_theta, z)], axis=1))
    verts.append(np.array([[0.0, 0.0, prof[-1, 1]]]))
    V = np.concatenate(verts)
    j = np.arange(n_theta)
    jn = (j + 1) % n_theta
    faces = []
    ring = lambda k: 1 + k * n_theta  # noqa: E731
    faces.append(np.stack([np.zeros(n_theta, dtype=np.int64), ring(0) + jn, ring(0) + j], axis=1))
    for k in range(m - 1):
        a = ring(k) + j
        b = ring(k) + jn
        c = ring(k + 1) + jn
        d = ring(k + 1) + j
        faces.append(np.stack([a, b, c], axis=1))
        faces.append(np.stack([a, c, d], axis=1))
    top = len(V) - 1
    faces.append(np.stack([ring(m - 1) + j, ring(m - 1) + jn, np.full(n_theta, top)], axis=1))
    F = np.concatenate(faces).astype(np.int64)
    if signed_volume(V, F) < 0:
        F = F[:, ::-1].copy()
    return V, F


def hermite(knots):
    """C1 cubic Hermite spline r(z) through knots [(z, r, dr/dz), ...]."""
    kz = np.array([k[0] for k in knots], dtype=np.float64)
    kr = np.array([k[1] for k in knots], dtype=np.float64)
    km = np.array([k[2] for k in knots], dtype=np.float64)

    def fn(z):
        i = int(np.clip(np.searchsorted(kz, z, side="right") - 1, 0, len(kz) - 2))
        h = kz[i + 1] - kz[i]
        t = (z - kz[i]) / h
        h00 = 2 * t ** 3 - 3 * t ** 2 + 1
        h10 = t ** 3 - 2 * t ** 2 + t
        h01 = -2 * t ** 3 + 3 * t ** 2
        h11 = t ** 3 - t ** 2
        return float(h00 * kr[i] + h10 * h * km[i] + h01 * kr[i + 1] + h11 * h * km[i + 1])

    return fn


def _pet_neck_and_cap(p, z_neck):
    """PET bottle finish (PCO-1881-like), starting at the current point (r=0.0125, z_neck).

    neck r 12.5 mm, support ring r 16.5 mm, neck, tamper band, small step, cap r 15.2 mm.
    Returns the z of the cap top.
    """
    z = z_neck
    z += 0.0040
    p.line_to(0.0125, z).corner()                # short neck below the support ring
    p.line_to(0.0166, z).corner()                # support ring underside
    p.line_to(0.0166, z + 0.0016).corner()       # support ring edge
    p.line_to(0.0128, z + 0.0016).corner()       # support ring top
    p.line_to(0.0128, z + 0.0042).corner()       # neck between ring and cap
    p.line_to(0.0149, z + 0.0042).corner()       # tamper band bottom
    p.line_to(0.0149, z + 0.0072).corner()       # tamper band
    p.line_to(0.0144, z + 0.0072).corner()       # the small step (band/cap gap)
    p.line_to(0.0144, z + 0.0084).corner()
    p.line_to(0.0152, z + 0.0084).corner()       # cap skirt
    z_top = z + 0.0260
    p.line_to(0.0152, z_top).corner(0.0016)            # cap side, rounded top edge
    p.line_to(0.0, z_top)
    return z_top


def make_pet_bottle_1():
    R = 0.0325
    p = Profile(0.0, 0.0)
    p.line_to(R, 0.0).corner(0.0050)
    p.line_to(R, 0.136)
    shoulder = hermite([(0.136, R, 0.0), (0.158, 0.0262, -0.52), (0.176, 0.0125, -0.50)])
    p.r_of_z(shoulder, 0.176).corner(0.0015)
    _pet_neck_and_cap(p, 0.176)
    return p.build(), 64, 0.0050, 0.45


def make_pet_bottle_2():
    R = 0.0330
    rw, zw, L = 0.0235, 0.090, 0.037

    def waist(z):
        u = (z - zw) / L
        if abs(u) >= 1.0:
            return R
        return R - (R - rw) * 0.5 * (1.0 + math.cos(math.pi * u))

    p = Profile(0.0, 0.0)
    p.line_to(R, 0.0).corner(0.0050)
    p.line_to(R, zw - L)
    p.r_of_z(waist, zw + L)
    p.line_to(R, 0.141)
    shoulder = hermite([(0.141, R, 0.0), (0.163, 0.0265, -0.52), (0.181, 0.0125, -0.50)])
    p.r_of_z(shoulder, 0.181).corner(0.0015)
    _pet_neck_and_cap(p, 0.181)
    return p.build(), 64, 0.0055, 0.45


def make_tokkuri():
    # The shoulder rises to the neck as one convex taper and meets the mouth (a short convex
    # bulb) at a filleted crease: the neck is where two convex parts meet, as in the paper's
    # tokkuri, whose constriction its clustering found "constituted by two ellipsoids"
    # (Fig. 10). A smooth concave neck instead is one one-sheet hyperboloid at every level.
    p = Profile(0.0, 0.0)
    p.line_to(0.0255, 0.0).corner(0.0012)
    p.line_to(0.0262, 0.0040).corner(0.0012)       # low foot ring (kodai)
    body = hermite([
        (0.0040, 0.0262, 1.60),
        (0.0150, 0.0365, 0.45),
        (0.0380, 0.0400, 0.00),
        (0.0700, 0.0320, -0.55),
        (0.1000, 0.0120, -0.90),
    ])
    p.r_of_z(body, 0.1000).corner(0.0015)          # the neck: a crease rounded over ~1.5 mm
    mouth = hermite([
        (0.1000, 0.0120, 0.70),
        (0.1120, 0.0172, 0.20),
        (0.1220, 0.0182, 0.00),
        (0.1380, 0.0168, -0.20),
    ])
    p.r_of_z(mouth, 0.1380).corner(0.0012)
    p.line_to(0.0178, 0.1465)                      # the lip flares out a little
    # rounded lip: a half circle over the top, then the mouth going down inside
    c = (0.0158, 0.1465)
    p.arc(c, 0.0020, 0.0, math.pi)                  # lip top at z = 0.1485
    p.line_to(0.0122, 0.1405).corner(0.0010)       # mouth wall going down and in
    p.line_to(0.0, 0.1405)                         # flat disc closing the mouth (liquid level)
    return p.build(), 64, 0.0050, 0.45


def make_salt_shaker():
    p = Profile(0.0, 0.0)
    p.line_to(0.0212, 0.0).corner(0.0025)
    side = hermite([
        (0.000, 0.0212, 0.25),
        (0.016, 0.0225, 0.00),
        (0.034, 0.0198, -0.28),
        (0.051, 0.0145, 0.00),
        (0.063, 0.0172, 0.35),
        (0.0675, 0.0186, 0.15),
    ])
    p.r_of_z(side, 0.0675).corner(0.0006)
    p.line_to(0.0197, 0.0675).corner()      # cap skirt (small step out)
    p.line_to(0.0197, 0.0875)                     # cap side
    # domed top
    a, b, zc = 0.0197, 0.0075, 0.0875
    p.curve(lambda t: (a * math.cos(t), zc + b * math.sin(t)), 0.0, math.pi / 2)
    return p.build(), 64, 0.0030, 0.40


def make_squeeze_bottle():
    p = Profile(0.0, 0.0)
    p.line_to(0.0300, 0.0).corner(0.0050)
    side = hermite([
        (0.000, 0.0300, 0.00),
        (0.048, 0.0300, 0.00),
        (0.085, 0.0205, 0.00),
        (0.122, 0.0290, 0.00),
        (0.140, 0.0282, -0.10),
        (0.158, 0.0200, -0.50),
        (0.166, 0.0178, -0.05),
    ])
    p.r_of_z(side, 0.166).corner()
    p.line_to(0.0183, 0.166).corner()       # cap base (small step)
    p.line_to(0.0183, 0.178).corner(0.0020)       # cap side
    p.line_to(0.0060, 0.1905).corner(0.0020)      # conical nozzle cap
    p.line_to(0.0038, 0.1915).corner(0.0006)
    p.line_to(0.0038, 0.1965).corner(0.0012)      # nozzle tip
    p.line_to(0.0, 0.1965)
    return p.build(), 64, 0.0045, 0.45


def make_bowl():
    p = Profile(0.0, 0.0040)                       # underside centre, inside the foot ring
    p.line_to(0.0245, 0.0040).corner(0.0012)
    p.line_to(0.0262, 0.0).corner(0.0008)          # inner side of the foot ring
    p.line_to(0.0318, 0.0).corner(0.0008)          # foot ring, standing on z = 0
    # outer wall: ellipse r = ao sin t, z = zc - bo cos t
    ao, bo, zc = 0.0660, 0.0560, 0.0585
    r_start = 0.0350
    t0 = math.asin(r_start / ao)
    p.line_to(r_start, zc - bo * math.cos(t0)).corner(0.0015)   # outer side of the foot
    p.curve(lambda t: (ao * math.sin(t), zc - bo * math.cos(t)), t0, math.pi / 2)
    # rounded rim (3 mm wall): half circle over the top, rim top at z = 0.060
    p.arc((ao - 0.0015, zc), 0.0015, 0.0, math.pi)
    # inner wall: ellipse r = ai sin t, z = zc - bi cos t, back down to the axis
    ai, bi = ao - 0.0030, 0.0485
    p.curve(lambda t: (ai * math.sin(t), zc - bi * math.cos(t)), math.pi / 2, 0.0)
    return p.build(), 72, 0.0055, 0.45


# --------------------------------------------------------------------------------------
# Implicit surfaces (signed-distance-like functions, negative inside)
# --------------------------------------------------------------------------------------
def smin(a, b, k):
    if k <= 0:
        return np.minimum(a, b)
    h = np.maximum(k - np.abs(a - b), 0.0) / k
    return np.minimum(a, b) - h * h * k * 0.25


def smax(a, b, k):
    return -smin(-a, -b, k)


def sd_ellipsoid(x, y, z, c, r):
    px, py, pz = (x - c[0]) / r[0], (y - c[1]) / r[1], (z - c[2]) / r[2]
    k0 = np.sqrt(px * px + py * py + pz * pz)
    k1 = np.sqrt((px / r[0]) ** 2 + (py / r[1]) ** 2 + (pz / r[2]) ** 2)
    return k0 * (k0 - 1.0) / np.maximum(k1, 1e-30)


def sd_round_cone(x, y, z, a, b, r1, r2, scale=(1.0, 1.0, 1.0)):
    """Round cone (tapered capsule) from point a (radius r1) to b (radius r2).
    `scale` stretches space per axis (>1 flattens the cone along that axis)."""
    sx, sy, sz = scale
    ax, ay, az = a[0] * sx, a[1] * sy, a[2] * sz
    bx, by, bz = b[0] * sx, b[1] * sy, b[2] * sz
    px, py, pz = x * sx - ax, y * sy - ay, z * sz - az
    bax, bay, baz = bx - ax, by - ay, bz - az
    l2 = bax * bax + bay * bay + baz * baz
    rr = r1 - r2
    a2 = l2 - rr * rr
    il2 = 1.0 / l2
    yy = px * bax + py * bay + pz * baz
    zz = yy - l2
    qx, qy, qz = px * l2 - bax * yy, py * l2 - bay * yy, pz * l2 - baz * yy
    x2 = qx * qx + qy * qy + qz * qz
    y2 = yy * yy * l2
    z2 = zz * zz * l2
    k = (1.0 if rr > 0 else (-1.0 if rr < 0 else 0.0)) * rr * rr * x2
    d_b = np.sqrt(x2 + z2) * il2 - r2
    d_a = np.sqrt(x2 + y2) * il2 - r1
    d_m = (np.sqrt(x2 * a2 * il2) + yy * rr) * il2 - r1
    out = np.where(np.sign(yy) * a2 * y2 < k, d_a, d_m)
    out = np.where(np.sign(zz) * a2 * z2 > k, d_b, out)
    return out / max(sx, sy, sz)


def sd_chain(x, y, z, pts, radii, k):
    d = None
    for i in range(len(pts) - 1):
        di = sd_round_cone(x, y, z, pts[i], pts[i + 1], radii[i], radii[i + 1])
        d = di if d is None else smin(d, di, k)
    return d


def sd_torus_xz(x, y, z, c, R, r):
    """Torus whose ring lies in the x-z plane (axis along y) centred at c."""
    q = np.sqrt((x - c[0]) ** 2 + (z - c[2]) ** 2) - R
    return np.sqrt(q * q + (y - c[1]) ** 2) - r


DUCK_BOTTOM = 0.0090


def sdf_duck(x, y, z):
    body = sd_ellipsoid(x, y, z, (-0.005, 0.0, 0.032), (0.045, 0.032, 0.027))
    chest = sd_ellipsoid(x, y, z, (0.020, 0.0, 0.035), (0.023, 0.025, 0.021))
    d = smin(body, chest, 0.010)
    tail = sd_round_cone(x, y, z, (-0.034, 0.0, 0.038), (-0.057, 0.0, 0.049), 0.0120, 0.0035)
    d = smin(d, tail, 0.008)
    for s in (1.0, -1.0):
        wing = sd_ellipsoid(x, y, z, (-0.014, 0.027 * s, 0.040), (0.025, 0.0075, 0.0125))
        d = smin(d, wing, 0.004)
    neck = sd_round_cone(x, y, z, (0.016, 0.0, 0.050), (0.021, 0.0, 0.074), 0.0120, 0.0105)
    d = smin(d, neck, 0.006)
    head = sd_ellipsoid(x, y, z, (0.022, 0.0, 0.085), (0.0190, 0.0180, 0.0180))
    d = smin(d, head, 0.006)
    beak = sd_ellipsoid(x, y, z, (0.0445, 0.0, 0.0805), (0.0130, 0.0095, 0.0042))
    d = smin(d, beak, 0.003)
    return smax(d, DUCK_BOTTOM - z, 0.002)


CAT_SCALE = 0.90
CAT_BOTTOM = 0.0045


def sdf_cat(x, y, z):
    s = CAT_SCALE
    x, y, z = x / s, y / s, z / s
    body = sd_ellipsoid(x, y, z, (-0.005, 0.0, 0.033), (0.030, 0.029, 0.033))
    chest = sd_ellipsoid(x, y, z, (0.011, 0.0, 0.043), (0.020, 0.022, 0.023))
    d = smin(body, chest, 0.008)
    for sg in (1.0, -1.0):
        haunch = sd_ellipsoid(x, y, z, (-0.012, 0.018 * sg, 0.021), (0.026, 0.015, 0.020))
        d = smin(d, haunch, 0.006)
        leg = sd_round_cone(x, y, z, (0.016, 0.010 * sg, 0.040), (0.023, 0.011 * sg, 0.009),
                            0.0080, 0.0062)
        d = smin(d, leg, 0.004)
        paw = sd_ellipsoid(x, y, z, (0.028, 0.011 * sg, 0.0065), (0.0100, 0.0068, 0.0060))
        d = smin(d, paw, 0.003)
    tail = sd_chain(x, y, z,
                    [(-0.031, 0.000, 0.012), (-0.034, 0.016, 0.0075), (-0.020, 0.032, 0.0070),
                     (0.003, 0.036, 0.0068), (0.022, 0.028, 0.0066)],
                    [0.0060, 0.0056, 0.0053, 0.0050, 0.0046], 0.003)
    d = smin(d, tail, 0.004)
    neck = sd_round_cone(x, y, z, (0.000, 0.0, 0.060), (0.003, 0.0, 0.080), 0.0140, 0.0130)
    d = smin(d, neck, 0.006)
    head = sd_ellipsoid(x, y, z, (0.004, 0.0, 0.0935), (0.0205, 0.0235, 0.0190))
    d = smin(d, head, 0.006)
    muzzle = sd_ellipsoid(x, y, z, (0.0205, 0.0, 0.0880), (0.0080, 0.0110, 0.0070))
    d = smin(d, muzzle, 0.004)
    for sg in (1.0, -1.0):
        ear = sd_round_cone(x, y, z, (0.001, 0.0125 * sg, 0.1030), (-0.002, 0.0190 * sg, 0.1215),
                            0.0090, 0.0018, scale=(2.0, 1.0, 1.0))
        d = smin(d, ear, 0.003)
    d = smax(d, CAT_BOTTOM / s - z, 0.002)
    return d * s


TEAPOT_BOTTOM = 0.0085


def sdf_teapot(x, y, z):
    body = sd_ellipsoid(x, y, z, (0.0, 0.0, 0.040), (0.048, 0.048, 0.037))
    body = smax(body, z - 0.0700, 0.004)                         # flat shoulder round the lid
    lid = sd_ellipsoid(x, y, z, (0.0, 0.0, 0.0680), (0.0285, 0.0285, 0.0100))
    d = smin(body, lid, 0.002)
    # lid seam: a horizontal torus (ring axis along z) at z = 0.070, carved out
    groove = sd_torus_xz(x, z, y, (0.0, 0.0700, 0.0), 0.0295, 0.0016)
    d = smax(d, -groove, 0.001)
    stem = sd_round_cone(x, y, z, (0.0, 0.0, 0.0760), (0.0, 0.0, 0.0830), 0.0045, 0.0040)
    d = smin(d, stem, 0.002)
    knob = sd_ellipsoid(x, y, z, (0.0, 0.0, 0.0870), (0.0085, 0.0085, 0.0060))
    d = smin(d, knob, 0.002)
    spout = sd_chain(x, y, z, [(0.034, 0.0, 0.030), (0.058, 0.0, 0.046), (0.073, 0.0, 0.066)],
                     [0.0125, 0.0076, 0.0048], 0.004)
    d = smin(d, spout, 0.006)
    handle = sd_torus_xz(x, y, z, (-0.052, 0.0, 0.043), 0.0180, 0.0048)
    d = smin(d, handle, 0.006)
    return smax(d, TEAPOT_BOTTOM - z, 0.002)


def _grad(fn, p, h=1e-6):
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    gx = (fn(x + h, y, z) - fn(x - h, y, z)) / (2 * h)
    gy = (fn(x, y + h, z) - fn(x, y - h, z)) / (2 * h)
    gz = (fn(x, y, z + h) - fn(x, y, z - h)) / (2 * h)
    return np.stack([gx, gy, gz], axis=1)


def _project(fn, p, steps=3):
    for _ in range(steps):
        f = fn(p[:, 0], p[:, 1], p[:, 2])
        g = _grad(fn, p)
        gg = g[:, 0] * g[:, 0] + g[:, 1] * g[:, 1] + g[:, 2] * g[:, 2]
        p = p - (f / np.maximum(gg, 1e-12))[:, None] * g
    return p


def _clean(V, F):
    """Merge duplicate vertices, drop degenerate/duplicate faces, keep largest component."""
    key = np.round(V, 10)
    uq, inv = np.unique(key, axis=0, return_inverse=True)
    inv = inv.ravel()
    # representative position: first occurrence
    first = np.full(len(uq), -1, dtype=np.int64)
    order = np.arange(len(V))[::-1]
    first[inv[order]] = order
    V = V[first]
    F = inv[F]
    ok = (F[:, 0] != F[:, 1]) & (F[:, 1] != F[:, 2]) & (F[:, 0] != F[:, 2])
    F = F[ok]
    srt = np.sort(F, axis=1)
    _, keep = np.unique(srt, axis=0, return_index=True)
    F = F[np.sort(keep)]
    edges = np.concatenate([F[:, [0, 1]], F[:, [1, 2]]])
    lab = _components(len(V), edges)
    flab = lab[F[:, 0]]
    vals, cnt = np.unique(flab, return_counts=True)
    F = F[flab == vals[np.argmax(cnt)]]
    used = np.zeros(len(V), dtype=bool)
    used[F.ravel()] = True
    remap = np.cumsum(used) - 1
    return V[used], remap[F]


def implicit_mesh(fn, lo, hi, h, target_triangles, relax_iters=3):
    """Polygonise fn < 0 on a regular grid with marching cubes, decimate to about
    target_triangles (quadric edge collapse), project back onto the implicit surface and
    relax tangentially a little."""
    from skimage.measure import marching_cubes
    import fast_simplification

    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    n = np.ceil((hi - lo) / h).astype(int) + 1
    gx = lo[0] + h * np.arange(n[0])
    gy = lo[1] + h * np.arange(n[1])
    gz = lo[2] + h * np.arange(n[2])
    X, Y, Z = np.meshgrid(gx, gy, gz, indexing="ij")
    vol = fn(X, Y, Z)
    del X, Y, Z
    border = np.concatenate([vol[0].ravel(), vol[-1].ravel(), vol[:, 0].ravel(),
                             vol[:, -1].ravel(), vol[:, :, 0].ravel(), vol[:, :, -1].ravel()])
    assert border.min() > 0, "implicit surface touches the grid border"
    eps = 1e-3 * h
    vol = np.where(np.abs(vol) < eps, np.where(vol < 0, -eps, eps), vol)
    verts, faces, _, _ = marching_cubes(vol, level=0.0, spacing=(h, h, h),
                                        gradient_direction="ascent", allow_degenerate=False)
    V = verts.astype(np.float64) + lo
    F = faces.astype(np.int64)
    V, F = _clean(V, F)
    if signed_volume(V, F) < 0:
        F = F[:, ::-1].copy()
    V = _project(fn, V, 2)
    # quadric decimation, in millimetres (the library's error thresholds are absolute)
    Vd, Fd = fast_simplification.simplify(np.ascontiguousarray(V * 1000.0),
                                          np.ascontiguousarray(F.astype(np.int32)),
                                          target_count=int(target_triangles), agg=7.0)
    V = np.asarray(Vd, dtype=np.float64) / 1000.0
    F = np.asarray(Fd, dtype=np.int64)
    V, F = _clean(V, F)
    if signed_volume(V, F) < 0:
        F = F[:, ::-1].copy()
    # tangential Laplacian relaxation with projection back onto the surface
    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    e = np.unique(np.sort(e, axis=1), axis=0)
    a, b = np.concatenate([e[:, 0], e[:, 1]]), np.concatenate([e[:, 1], e[:, 0]])
    deg = np.bincount(a, minlength=len(V)).astype(np.float64)
    P = _project(fn, V, 3)
    for _ in range(relax_iters):
        avg = np.stack([np.bincount(a, weights=P[b, k], minlength=len(V)) for k in range(3)],
                       axis=1) / deg[:, None]
        g = _grad(fn, P)
        gn = np.sqrt(g[:, 0] * g[:, 0] + g[:, 1] * g[:, 1] + g[:, 2] * g[:, 2])
        nrm = g / np.maximum(gn, 1e-12)[:, None]
        d = avg - P
        dn = d[:, 0] * nrm[:, 0] + d[:, 1] * nrm[:, 1] + d[:, 2] * nrm[:, 2]
        d = d - dn[:, None] * nrm
        P = _project(fn, P + 0.3 * d, 2)
    # no face may be flipped against the implicit surface normal
    cen = (P[F[:, 0]] + P[F[:, 1]] + P[F[:, 2]]) / 3.0
    fn_ = np.cross(P[F[:, 1]] - P[F[:, 0]], P[F[:, 2]] - P[F[:, 0]])
    dots = np.einsum("ij,ij->i", fn_, _grad(fn, cen))
    if np.any(dots <= 0):
        raise RuntimeError("%d faces flipped after relaxation" % int((dots <= 0).sum()))
    return P, F


# --------------------------------------------------------------------------------------
# Objects
# --------------------------------------------------------------------------------------
OBJECTS = [
    {
        "name": "bowl",
        "kind": "revolution",
        "make": make_bowl,
        "mass_kg": 0.28,
        "mass_note": "estimate: 123 cm3 of porcelain (about 2.3 g/cm3)",
        "description": "Ceramic rice/soup bowl: 132 mm across, 60 mm tall, 3 mm thick wall with "
                       "a rounded rim, a solid outer wall and inner wall, and a 64 mm foot ring "
                       "(recessed underside) standing on z = 0. No constriction.",
        "constrictions": [],
    },
    {
        "name": "pet_bottle_1",
        "kind": "revolution",
        "make": make_pet_bottle_1,
        "mass_kg": 0.35,
        "mass_note": "as in the paper's experiment (350 g; a full 500 ml bottle is about 0.52 kg)",
        "description": "500 ml PET bottle with straight cylindrical sides (65 mm diameter), "
                       "rounded base edge, curved shoulder, PCO-1881-like neck finish with a "
                       "support ring, a tamper band and a 30.4 mm screw cap (small step between "
                       "band and cap), 206 mm tall. Closed solid. In the paper its side is "
                       "grasped as an elliptic cylinder and its cap is grasped in the experiment.",
        "constrictions": [
            {"kind": "neck", "search_z": (0.1740, 0.1812), "primary": False,
             "between": "shoulder and cap (below the support ring)",
             "note": "only ~2.5 mm tall between shoulder and support ring: too short for a "
                     "finger; not the graspable feature of this bottle"},
        ],
    },
    {
        "name": "duck",
        "kind": "implicit",
        "fn": sdf_duck,
        "bottom": DUCK_BOTTOM,
        "bounds": ((-0.070, -0.045, DUCK_BOTTOM - 0.0051), (0.070, 0.045, 0.110)),
        "h": 0.0010,
        "target_triangles": 10000,
        "mass_kg": 0.045,
        "mass_note": "estimate: hollow rubber/vinyl toy",
        "description": "Toy (rubber) duck: ellipsoidal body about 90 mm long with a flat "
                       "underside, wings, a raised tail, a neck, a round head (~37 mm) and a "
                       "flat beak. The neck is a pronounced constriction between head and body.",
        "constrictions": [
            {"kind": "two-surface", "search_z": (0.048, 0.064), "primary": True,
             "between": "body and head"},
        ],
    },
    {
        "name": "teapot",
        "kind": "implicit",
        "fn": sdf_teapot,
        "bottom": TEAPOT_BOTTOM,
        "bounds": ((-0.082, -0.055, TEAPOT_BOTTOM - 0.0051), (0.086, 0.055, 0.100)),
        "h": 0.0010,
        "target_triangles": 11000,
        "mass_kg": 0.32,
        "mass_note": "estimate: empty ceramic pot (the model is solid)",
        "description": "Japanese-style ceramic tea pot: round oblate body 96 mm across with a "
                       "flat base, a slightly domed lid with a seam groove and a small knob on "
                       "a stem, a tapered closed spout, and a loop handle opposite the spout "
                       "(a torus blended into the body: the mesh has genus 1). No gripper-scale "
                       "constriction is listed: the knob's thin stem is a tiny neck with less "
                       "than 1 cm of knob above it.",
        "constrictions": [],
    },
    {
        "name": "cat",
        "kind": "implicit",
        "fn": sdf_cat,
        "bottom": CAT_BOTTOM,
        "bounds": ((-0.045, -0.045, CAT_BOTTOM - 0.0051), (0.045, 0.050, 0.120)),
        "h": 0.0010,
        "target_triangles": 10000,
        "mass_kg": 0.08,
        "mass_note": "estimate: hollow vinyl toy figure",
        "description": "Sitting toy cat: pear-shaped body with haunches, front legs and paws, a "
                       "tail curled round the base on the ground, a neck, a round head with a "
                       "muzzle and two pointed ears. The neck is a constriction between head "
                       "and body.",
        "constrictions": [
            {"kind": "two-surface", "search_z": (0.050, 0.070), "primary": True,
             "between": "body and head"},
        ],
    },
    {
        "name": "pet_bottle_2",
        "kind": "revolution",
        "make": make_pet_bottle_2,
        "mass_kg": 0.35,
        "mass_note": "assumed equal to pet_bottle_1 (350 g)",
        "description": "500 ml PET bottle (66 mm diameter, 211 mm tall) whose side has a clear "
                       "waist (47 mm diameter at z = 90 mm, a hyperboloid-like grip), then "
                       "straight sides, shoulder and the same neck finish and cap as "
                       "pet_bottle_1. The waist is the graspable constriction.",
        "constrictions": [
            {"kind": "waist", "search_z": (0.070, 0.110), "primary": True,
             "between": "lower and upper body"},
            {"kind": "neck", "search_z": (0.1790, 0.1862), "primary": False,
             "between": "shoulder and cap (below the support ring)",
             "note": "only ~2.5 mm tall between shoulder and support ring: too short for a finger"},
        ],
    },
    {
        "name": "tokkuri",
        "kind": "revolution",
        "make": make_tokkuri,
        "mass_kg": 0.268,
        "mass_note": "as in the paper's experiment (268 g)",
        "description": "Japanese sake decanter (tokkuri): 80 mm bulb on a low foot ring whose "
                       "shoulder tapers to a creased neck (25 mm diameter) 100 mm up, then a "
                       "37 mm mouth bulb and a rounded lip; the mouth is closed by a flat disc "
                       "8 mm below the lip. 0.268 kg as in the paper's experiment.",
        "constrictions": [
            {"kind": "two-surface", "search_z": (0.090, 0.115), "primary": True,
             "between": "the body's shoulder and the mouth bulb"},
        ],
    },
    {
        "name": "salt_shaker",
        "kind": "revolution",
        "make": make_salt_shaker,
        "mass_kg": 0.11,
        "mass_note": "estimate: glass shaker with metal cap, part full of salt",
        "description": "Salt shaker: rounded glass body 45 mm across with a waisted neck "
                       "(29 mm diameter) below a 39 mm screw cap with a domed top, 95 mm tall. "
                       "The waist is the graspable constriction.",
        "constrictions": [
            {"kind": "waist", "search_z": (0.040, 0.062), "primary": True,
             "between": "body and cap"},
        ],
    },
    {
        "name": "squeeze_bottle",
        "kind": "revolution",
        "make": make_squeeze_bottle,
        "mass_kg": 0.30,
        "mass_note": "estimate: soft plastic bottle, part full",
        "description": "Squeeze bottle (ketchup/mayonnaise type): 60 mm soft body with a "
                       "waisted middle (41 mm diameter at z = 85 mm), shoulder, screw cap and "
                       "a conical nozzle cap with a small tip, 196 mm tall. The waist is the "
                       "graspable constriction.",
        "constrictions": [
            {"kind": "waist", "search_z": (0.065, 0.105), "primary": True,
             "between": "lower and upper body"},
        ],
    },
]


def build_object(spec):
    if spec["kind"] == "revolution":
        dense, n_theta, ds_max, dtheta = spec["make"]()
        prof = resample(dense, ds_max, dtheta)
        assert_simple_polyline(prof)
        V, F = revolve(prof, n_theta)
    else:
        V, F = implicit_mesh(spec["fn"], spec["bounds"][0], spec["bounds"][1], spec["h"],
                             spec["target_triangles"])
        # snap the flat base exactly onto its plane, then put it on z = 0
        zb = spec["bottom"]
        V[np.abs(V[:, 2] - zb) < 2e-6, 2] = zb
        V[:, 2] -= zb
        lo, hi = V.min(axis=0), V.max(axis=0)
        V[:, 0] -= 0.5 * (lo[0] + hi[0])
        V[:, 1] -= 0.5 * (lo[1] + hi[1])
    V = np.round(V, COORD_DECIMALS) + 0.0  # +0.0 turns -0.0 into 0.0
    V[:, 2] -= V[:, 2].min()
    return V, F


def find_constriction(V, F, z_lo, z_hi, step=2.5e-4):
    """Height and radius of the narrowest horizontal section in [z_lo, z_hi] (the middle
    of the plateau if the narrowest part is a straight neck)."""
    zs = np.round(np.arange(z_lo, z_hi + 0.5 * step, step), 7)
    rs = np.array([section_radius(V, F, z)[0] for z in zs])
    i = int(np.argmin(rs))
    j0 = j1 = i
    while j0 > 0 and rs[j0 - 1] <= rs[i] + 1e-5:
        j0 -= 1
    while j1 < len(rs) - 1 and rs[j1 + 1] <= rs[i] + 1e-5:
        j1 += 1
    if j0 == 0 or j1 == len(zs) - 1:
        raise RuntimeError("no interior minimum of the section radius in [%g, %g]" % (z_lo, z_hi))
    z = float(zs[(j0 + j1) // 2])
    return z, section_radius(V, F, z)[0]


def _r6(x):
    return float(round(float(x), 6)) + 0.0


def _r9(x):
    return float(round(float(x), 9)) + 0.0


def generate(out_dir=DEFAULT_OUT, preview=True, only=None, verbose=True):
    os.makedirs(out_dir, exist_ok=True)
    manifest = []
    meshes = {}
    all_problems = {}
    for spec in OBJECTS:
        if only and spec["name"] not in only:
            continue
        V, F = build_object(spec)
        fname = spec["name"] + ".ply"
        path = os.path.join(out_dir, fname)
        write_ply(path, V, F, comment="quadgrasp models/generate.py: %s, metres, z up" % spec["name"])
        V2, F2 = read_ply(path)  # check what was written
        assert np.array_equal(V2, V) and np.array_equal(F2, F)
        problems = check_mesh(V2, F2)
        if problems:
            all_problems[spec["name"]] = problems
        st = mesh_stats(V2, F2)
        cons = []
        for c in spec["constrictions"]:
            z0, r0 = find_constriction(V2, F2, *c["search_z"])
            _, centre = section_radius(V2, F2, z0)
            r_above = section_radius(V2, F2, z0 + PROBE_M)[0]
            r_below = section_radius(V2, F2, z0 - PROBE_M)[0]
            entry = {
                "kind": c["kind"],
                "z_m": _r6(z0),
                "radius_m": _r6(r0),
                "axis_xy_m": [_r6(centre[0]), _r6(centre[1])],
                "radius_2cm_above_m": _r6(r_above),
                "radius_2cm_below_m": _r6(r_below),
                "between": c["between"],
                "primary": bool(c["primary"]),
            }
            if "note" in c:
                entry["note"] = c["note"]
            cons.append(entry)
        with open(path, "rb") as fh:
            sha = hashlib.sha256(fh.read()).hexdigest()
        dims = st["bbox_max"] - st["bbox_min"]
        manifest.append({
            "name": spec["name"],
            "file": fname,
            "triangles": int(len(F2)),
            "vertices": int(len(V2)),
            "dimensions_m": [_r9(d) for d in dims],
            "mass_kg": spec["mass_kg"],
            "mass_note": spec["mass_note"],
            "closed": True,
            "genus": int(st["genus"]),
            "volume_m3": float("%.6e" % st["volume_m3"]),
            "centroid_m": [_r6(c) for c in st["centroid_m"]],
            "construction": spec["kind"],
            "constrictions": cons,
            "description": spec["description"],
            "sha256": sha,
        })
        meshes[spec["name"]] = (V2, F2)
        if verbose:
            cs = "; ".join("%s z=%.4f r=%.4f (above %.4f, below %.4f)%s"
                           % (c["kind"], c["z_m"], c["radius_m"], c["radius_2cm_above_m"],
                              c["radius_2cm_below_m"], " primary" if c["primary"] else "")
                           for c in cons) or "-"
            print("%-15s %6d tris %6d verts  %.4f x %.4f x %.4f m  genus %d  %s%s"
                  % (spec["name"], len(F2), len(V2), dims[0], dims[1], dims[2], st["genus"], cs,
                     ("  PROBLEMS: %s" % problems) if problems else ""))
    if all_problems:
        raise RuntimeError("mesh self-check failed: %r" % all_problems)
    with open(os.path.join(out_dir, "manifest.json"), "w", encoding="utf-8", newline="\n") as fh:
        json.dump(manifest, fh, indent=2)
        fh.write("\n")
    if preview:
        render_preview(meshes, manifest, os.path.join(out_dir, "preview.png"))
    return manifest


# --------------------------------------------------------------------------------------
# Preview
# --------------------------------------------------------------------------------------
def render_preview(meshes, manifest, path):
    """3x3 grid of shaded renders (each object scaled to its own panel)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    fig = plt.figure(figsize=(9, 10), dpi=80)
    elev, azim = 20.0, -55.0
    el, az = math.radians(elev), math.radians(azim)
    view = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    light = view + np.array([0.35, -0.25, 0.7])
    light /= np.linalg.norm(light)
    for k, entry in enumerate(manifest[:9]):
        V, F = meshes[entry["name"]]
        ax = fig.add_subplot(3, 3, k + 1, projection="3d")
        tri = V[F]
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        n /= np.linalg.norm(n, axis=1)[:, None]
        front = n @ view > -0.1  # back-face culling (helps the painter's algorithm)
        shade = 0.22 + 0.78 * np.clip(n[front] @ light, 0, 1)
        col = np.clip(np.outer(shade, [0.60, 0.72, 0.95]), 0, 1)
        ax.add_collection3d(Poly3DCollection(tri[front], facecolors=col, edgecolors=col,
                                             linewidths=0.1))
        lo, hi = V.min(axis=0), V.max(axis=0)
        c = 0.5 * (lo + hi)
        half = 0.5 * max(hi - lo)
        ax.set_xlim(c[0] - half, c[0] + half)
        ax.set_ylim(c[1] - half, c[1] + half)
        ax.set_zlim(c[2] - half, c[2] + half)
        ax.set_box_aspect((1, 1, 1), zoom=1.25)
        ax.view_init(elev=elev, azim=azim)
        ax.set_axis_off()
        d = entry["dimensions_m"]
        ax.set_title("%s\n%.0f x %.0f x %.0f mm, %d triangles"
                     % (entry["name"], d[0] * 1e3, d[1] * 1e3, d[2] * 1e3, entry["triangles"]),
                     fontsize=9, pad=0)
        ax.computed_zorder = False
        for cst in entry["constrictions"]:
            # front half of a ring at the constriction (drawn on top of the surface)
            t = np.linspace(az - 0.5 * np.pi, az + 0.5 * np.pi, 37)
            r = 1.03 * cst["radius_m"]
            cx, cy = cst["axis_xy_m"]
            ax.plot(cx + r * np.cos(t), cy + r * np.sin(t), np.full_like(t, cst["z_m"]),
                    color="red" if cst["primary"] else "orange", lw=1.6, zorder=10)
    fig.subplots_adjust(left=0, right=1, bottom=0, top=0.92, wspace=0, hspace=0.10)
    fig.suptitle("quadgrasp models (Tsuji et al., IROS 2014, Fig. 10 objects); "
                 "red = primary constriction, orange = other constriction", fontsize=9, y=0.995)
    import io
    from PIL import Image

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=80)
    plt.close(fig)
    buf.seek(0)
    img = Image.open(buf).convert("RGB")
    # palette compression: a median-cut palette of the renders plus exact ring colours
    base = img.quantize(colors=126, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    pal = base.getpalette()[:126 * 3] + [255, 0, 0, 255, 165, 0]
    pal_img = Image.new("P", (1, 1))
    pal_img.putpalette(pal + [0] * (768 - len(pal)))
    img = img.quantize(palette=pal_img, dither=Image.Dither.NONE)
    img.save(path, format="PNG", optimize=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=DEFAULT_OUT, help="output folder (default: models/objects)")
    ap.add_argument("--no-preview", action="store_true", help="do not render preview.png")
    ap.add_argument("--only", nargs="*", help="generate only these objects (for development)")
    args = ap.parse_args(argv)
    generate(args.out, preview=not args.no_preview, only=args.only)
    return 0


if __name__ == "__main__":
    sys.exit(main())
