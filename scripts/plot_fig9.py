#!/usr/bin/env python3
"""Draw the paper's Fig. 9 from `quadgrasp_contact fig9 --json PATH`.

fig9a.png: e_n against the contact half-length b for a = 10 mm, for the three stress models of
Table II (paraboloid of revolution: exact and eq. (10); parabolic cylinder: eq. (12); hyperbolic
paraboloid with p_min/p_max = 0.5: reference integral).
fig9b.png: e_n of the paraboloid for (a, b) = (1, 1), (sqrt2, 1/sqrt2), (2, 1/2), (sqrt8, 1/sqrt8)
(a b = 1): exact, eq. (10), and Ciocarlie et al.'s 8/15 sqrt(a b).

usage: plot_fig9.py FIG9_JSON [--out DIR]   (default DIR: docs/images of the source tree)
"""
import argparse
import json
import sys
from pathlib import Path


class PlotError(Exception):
    pass


def load(path):
    try:
        data = json.loads(Path(path).read_text())
        return data["fig9a"], data["fig9b"]
    except FileNotFoundError:
        raise PlotError(f"{path}: file not found") from None
    except (json.JSONDecodeError, KeyError, TypeError) as e:
        raise PlotError(f"{path}: not the JSON of 'quadgrasp_contact fig9' ({e})") from None


def plot_a(fa, out):
    import matplotlib.pyplot as plt

    mm = 1000.0
    b = [x * mm for x in fa["b"]]
    fig, ax = plt.subplots(figsize=(5.2, 3.6), dpi=120)
    ax.plot(b, [x * mm for x in fa["hyperbolic_reference"]], color="tab:green",
            label=f"hyperbolic paraboloid (13), $p_{{min}}/p_{{max}}$ = {fa['pmin_ratio']:g}")
    ax.plot(b, [x * mm for x in fa["cylinder_eq12"]], color="tab:blue",
            label="parabolic cylinder, eq. (12)")
    ax.plot(b, [x * mm for x in fa["paraboloid_exact"]], color="tab:red",
            label="paraboloid of revolution, exact")
    ax.plot(b, [x * mm for x in fa["paraboloid_eq10"]], color="tab:red", ls="--", lw=1,
            label="paraboloid of revolution, eq. (10)")
    # Where the hyperbolic paraboloid overtakes the cylinder (its waist is narrower).
    hyp, cyl = fa["hyperbolic_reference"], fa["cylinder_eq12"]
    i = next((i for i in range(1, len(b)) if hyp[i] > cyl[i] and hyp[i - 1] <= cyl[i - 1]), None)
    if i is not None:
        d0, d1 = hyp[i - 1] - cyl[i - 1], hyp[i] - cyl[i]
        cross = b[i - 1] + (b[i] - b[i - 1]) * d0 / (d0 - d1)  # linear between the samples
        ax.axvline(cross, color="0.5", ls=":", lw=1)
        ax.annotate(f"b = {cross:.1f} mm: hyperbolic\nhighest beyond", (cross, 0.6),
                    xytext=(4, 0), textcoords="offset points", fontsize=7.5, color="0.35")
    ax.set_xlabel("contact half-length b (mm)")
    ax.set_ylabel("$e_n$ (mm)")
    ax.set_title(f"Fig. 9(a): $e_n$ against b, a = {fa['a'] * mm:g} mm", fontsize=10)
    ax.set_xlim(0, max(b))
    ax.set_ylim(0, None)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7.5, loc="upper left")
    fig.tight_layout()
    fig.savefig(out / "fig9a.png")
    plt.close(fig)


def plot_b(fb, out):
    import matplotlib.pyplot as plt

    labels = ["(1, 1)", "($\\sqrt{2}$, $1/\\sqrt{2}$)", "(2, 1/2)", "($\\sqrt{8}$, $1/\\sqrt{8}$)"]
    x = list(range(len(fb)))
    fig, ax = plt.subplots(figsize=(5.2, 3.6), dpi=120)
    ax.plot(x, [e["exact"] for e in fb], "o-", color="tab:red", label="ours, exact")
    ax.plot(x, [e["eq10"] for e in fb], "s--", color="tab:orange", ms=4, lw=1,
            label="ours, eq. (10)")
    ax.plot(x, [e["ciocarlie"] for e in fb], "^-", color="tab:gray",
            label="Ciocarlie et al., $8/15\\,\\sqrt{ab}$")
    ax.set_xticks(x)
    ax.set_xticklabels(labels[: len(fb)])
    ax.set_xlabel("ellipse semi-axes (a, b), a b = 1 (unit length)")
    ax.set_ylabel("$e_n$ (unit length)")
    ax.set_title("Fig. 9(b): paraboloid of revolution, elongating ellipse", fontsize=10)
    ax.set_ylim(0, None)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(out / "fig9b.png")
    plt.close(fig)


def main(argv=None):
    root = Path(__file__).resolve().parents[1]
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("json", help="output of 'quadgrasp_contact fig9 --json PATH'")
    p.add_argument("--out", default=str(root / "docs" / "images"), help="output directory")
    args = p.parse_args(argv)
    try:
        fa, fb = load(args.json)
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        plot_a(fa, out)
        plot_b(fb, out)
    except PlotError as e:
        print(f"plot_fig9: {e}", file=sys.stderr)
        return 1
    print(f"wrote {out / 'fig9a.png'} and {out / 'fig9b.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
