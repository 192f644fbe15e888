"""The stability index Q of quadgrasp_contact against an independent brute force.

Each contact's wrench set at unit normal force is sampled on its boundary ellipsoid (w0 + M z,
|z| = mu, lambda = 1) plus the origin (lambda = 0); the L-infinity grasp wrench space is the
Minkowski sum, i.e. the convex hull of all subset sums of the samples. scipy's ConvexHull
(qhull, 6-D) gives its inradius about the origin, min over facets of -offset. The sampled hull is
inside the true set, so  hull inradius <= Q.  And Q is at most the exact support function h at
the hull's weakest facet normal (computed here, in Python, from the contact data with its own
tangent bases), so  Q <= h(u_hull).  A second round adds samples around each contact's support
point for u_hull, which squeezes the two bounds together; the test also asserts that they are
close (so it is sharp), and that Q lies between them.
"""
import itertools
import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import ConvexHull

GOLDEN = np.pi * (3.0 - np.sqrt(5.0))


def run_index(contacts, com, rho, mu):
    exe = os.environ.get("QG_CONTACT")
    assert exe and Path(exe).exists(), "set QG_CONTACT to the quadgrasp_contact binary (CTest does)"
    num = lambda x: repr(float(x))  # noqa: E731
    args = [exe, "index", "--mu", num(mu), "--rho", num(rho), "--com", *map(num, com)]
    for p, n, e in contacts:
        args += ["--contact", *map(num, p), *map(num, n), num(e)]
    r = subprocess.run(args, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def contact_matrices(p, n, e_n, com, rho):
    """w0 (6,) and M (6, 3) of one contact, with a tangent basis of our own."""
    n = np.asarray(n, float)
    n = n / np.linalg.norm(n)
    r = np.asarray(p, float) - np.asarray(com, float)
    k = int(np.argmin(np.abs(n)))
    t1 = np.cross(n, np.eye(3)[k])
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n, t1)
    w0 = np.r_[rho * n, np.cross(r, n)]
    M = np.column_stack([np.r_[rho * t1, np.cross(r, t1)], np.r_[rho * t2, np.cross(r, t2)],
                         np.r_[np.zeros(3), e_n * n]])
    return w0, M


def support(mats, mu, u):
    """Exact support function of the grasp wrench space: sum max(0, u.w0 + mu |M^T u|)."""
    return sum(max(0.0, u @ w0 + mu * np.linalg.norm(M.T @ u)) for w0, M in mats)


def sphere_points(m):
    i = np.arange(m) + 0.5
    z = 1 - 2 * i / m
    rxy = np.sqrt(1 - z * z)
    return np.column_stack([rxy * np.cos(GOLDEN * i), rxy * np.sin(GOLDEN * i), z])


def cap_points(centre, angle, m):
    """m points on the unit sphere within `angle` of `centre`, the centre included."""
    i = np.arange(m)
    z = 1 - (1 - np.cos(angle)) * i / max(m - 1, 1)
    rxy = np.sqrt(np.clip(1 - z * z, 0, None))
    pts = np.column_stack([rxy * np.cos(GOLDEN * i), rxy * np.sin(GOLDEN * i), z])
    c = centre / np.linalg.norm(centre)
    a = np.array([1.0, 0, 0]) if abs(c[0]) < 0.9 else np.array([0, 1.0, 0])
    e1 = np.cross(c, a)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(c, e1)
    return pts @ np.vstack([e1, e2, c])


def subset_sums(sets):
    """All sums choosing, per contact, nothing (lambda = 0) or one of its samples."""
    pts = [np.zeros((1, 6))]
    for k in range(1, len(sets) + 1):
        for combo in itertools.combinations(range(len(sets)), k):
            acc = np.zeros((1, 6))
            for c in combo:
                acc = (acc[:, None, :] + sets[c][None, :, :]).reshape(-1, 6)
            pts.append(acc)
    return np.vstack(pts)


def hull_inradius(points):
    h = ConvexHull(points, qhull_options="QJ Pp")
    off = -h.equations[:, -1]
    i = int(np.argmin(off))
    return off[i], h.equations[i, :6]


def brute_force(mats, mu, coarse, local, rounds=4):
    """(inradius, weakest facet normal) of the sampled set: a coarse sampling of every contact,
    then `rounds` of caps (shrinking) around each contact's support point for the current
    weakest facet normal, each combined with the other contacts' caps of the same round.
    Every point is in the true set, so every round's inradius is a lower bound of Q."""
    z = mu * sphere_points(coarse)
    pts = subset_sums([w0 + z @ M.T for w0, M in mats])
    q, u = hull_inradius(pts)
    angle = 1.5 * np.sqrt(4.0 / coarse)  # about two coarse spacings
    for _ in range(rounds):
        local_sets = []
        for w0, M in mats:
            g = M.T @ u
            centre = g if np.linalg.norm(g) > 1e-12 else np.array([0, 0, 1.0])
            local_sets.append(w0 + mu * cap_points(centre, angle, local) @ M.T)
        pts = np.vstack([pts, subset_sums(local_sets)])
        q, u = hull_inradius(pts)
        angle *= 0.4
    return q, u


def unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def rot(axis, angle, v):
    axis = unit(axis)
    v = np.asarray(v, float)
    return (v * np.cos(angle) + np.cross(axis, v) * np.sin(angle)
            + axis * (axis @ v) * (1 - np.cos(angle)))


def random_three(seed):
    rng = np.random.default_rng(seed)
    out = []
    for k in range(3):
        ang = 2 * np.pi * k / 3 + rng.uniform(-0.4, 0.4)
        p = 0.04 * np.array([np.cos(ang), np.sin(ang), rng.uniform(-0.3, 0.3)])
        n = unit(-p + 0.01 * rng.normal(size=3))
        out.append((tuple(p), tuple(n), float(rng.uniform(0.001, 0.008))))
    return out


X = np.array([1.0, 0, 0])
CASES = {
    # name: (contacts [(p, n, e_n)], com, rho, mu)
    "antipodal": ([((0.05, 0, 0), (-1, 0, 0), 0.004), ((-0.05, 0, 0), (1, 0, 0), 0.004)],
                  (0, 0, 0), 0.1, 0.5),
    "antipodal_low_mu": ([((0.05, 0, 0), (-1, 0, 0), 0.01), ((-0.05, 0, 0), (1, 0, 0), 0.01)],
                         (0, 0, 0), 0.1, 0.3),
    "antipodal_off_com": ([((0.04, 0.02, 0), (-1, 0, 0), 0.005),
                           ((-0.04, 0.02, 0), (1, 0, 0), 0.005)], (0, 0, 0), 0.1, 0.6),
    "com_off_axis": ([((0.05, 0, 0), (-1, 0, 0), 0.006), ((-0.05, 0, 0), (1, 0, 0), 0.006)],
                     (0.02, 0.01, 0.03), 0.12, 0.5),
    "tilted": ([((0.05, 0, 0), tuple(rot((0, 0, 1), 0.35, -X)), 0.005),
                ((-0.05, 0, 0), tuple(rot((0, 1, 0), -0.3, X)), 0.005)], (0, 0, 0), 0.1, 0.7),
    "unequal_e_n": ([((0.03, 0, 0.01), (-1, 0, 0), 0.002), ((-0.03, 0, 0.01), (1, 0, 0), 0.012)],
                    (0, 0, 0), 0.08, 0.8),
    "large_rho": ([((0.05, 0, 0), (-1, 0, 0), 0.008), ((-0.05, 0, 0), (1, 0, 0), 0.008)],
                  (0, 0.01, 0), 0.2, 0.5),
    "wide_angle": ([((0.05, 0, 0), (-1, 0, 0), 0.006),
                    (tuple(0.05 * rot((0, 0, 1), 2.6, X)), tuple(-rot((0, 0, 1), 2.6, X)), 0.006)],
                   (0, 0, 0), 0.1, 1.0),
    "tripod": ([(tuple(0.04 * rot((0, 0, 1), 2 * np.pi * k / 3, X)),
                 tuple(-rot((0, 0, 1), 2 * np.pi * k / 3, X)), 0.003) for k in range(3)],
               (0, 0, 0.005), 0.1, 0.5),
    "three_random_a": (random_three(1), (0, 0, 0), 0.1, 0.6),
    "same_side_no_closure": ([((0.05, 0, 0), (-1, 0, 0), 0.01), ((0.05, 0.03, 0), (-1, 0, 0), 0.01)],
                             (0, 0, 0), 0.1, 0.5),
}


def shard(names):
    """QG_HULL_SHARD=i/n keeps every n-th case from the i-th (CTest runs the shards in
    parallel); unset: all cases."""
    spec = os.environ.get("QG_HULL_SHARD", "")
    if not spec:
        return names
    i, n = (int(x) for x in spec.split("/"))
    assert 0 <= i < n, f"QG_HULL_SHARD={spec!r}: need i/n with 0 <= i < n"
    assert names[i::n], f"QG_HULL_SHARD={spec!r} selects no case of {len(names)}"
    return names[i::n]


@pytest.mark.parametrize("name", shard(list(CASES)))
def test_index_matches_convex_hull(name):
    contacts, com, rho, mu = CASES[name]
    out = run_index(contacts, com, rho, mu)
    mats = [contact_matrices(p, n, e, com, rho) for p, n, e in contacts]
    scale = max(np.linalg.norm(w0) + mu * np.linalg.norm(M) for w0, M in mats)
    three = len(contacts) == 3
    # Three contacts: all triple sums make the 6-D hulls slow, so the sampling is coarser.
    q_hull, u_hull = brute_force(mats, mu, coarse=10 if three else 24, local=7 if three else 16,
                                 rounds=3 if three else 4)
    upper = support(mats, mu, u_hull / np.linalg.norm(u_hull))
    q = out["Q"]
    print(f"{name}: Q {q:.6g}  hull {q_hull:.6g}  h(u_hull) {upper:.6g}  "
          f"closure {out['force_closure']}")
    assert out["mu_sum_e_n"] == pytest.approx(mu * sum(e for _, _, e in contacts), rel=1e-8)
    if name.endswith("no_closure"):
        assert not out["force_closure"] and q == 0.0
        assert q_hull <= 1e-8 * scale  # the origin is on the boundary of the sampled set too
        return
    assert out["force_closure"]
    # JSON carries 9 significant digits; qhull's joggle moves facets by ~1e-11 of the scale.
    tol = 1e-8 * q + 1e-10 * scale
    assert q_hull <= q + tol, "Q is below the inradius of a set inside the true one"
    assert q <= upper + tol, "Q is above the support function at the hull's weakest direction"
    # Measured sampling gaps: 0.6-2.4 % with two contacts, 5-14 % with three.
    assert upper - q_hull <= (0.15 if three else 0.03) * q, "the brute force is too coarse"
    # The reported direction is where h equals Q.
    d = np.asarray(out["direction"])
    assert np.linalg.norm(d) == pytest.approx(1.0, abs=1e-8)
    assert support(mats, mu, d) == pytest.approx(q, rel=1e-7, abs=1e-10 * scale)
