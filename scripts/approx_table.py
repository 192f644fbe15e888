#!/usr/bin/env python3
"""Print the approximation table of docs/approximation.md from quadgrasp_approx's JSON.

    scripts/approx_table.py out/approx/approximation.json
"""
import json
import sys


def main(argv):
    if len(argv) != 2:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    doc = json.load(open(argv[1]))
    levels = sorted(doc["levels_m"], reverse=True)
    work = min(levels)
    tag = lambda l: f"{l * 1000:g}"
    print(f"| object | triangles | clusters at {' / '.join(tag(l) for l in levels)} mm | ellipsoid | "
          f"cylinder | 1-sheet hyperboloid | other | worst mean at {tag(work)} mm (mm) | "
          f"worst mean at {tag(levels[0])} mm (mm) | time (s) |")
    print("|" + "---|" * 10)
    for o in doc["objects"]:
        if not o.get("ok"):
            print(f"| {o['object']} | error: {o.get('error', '?')} |" + " |" * 8)
            continue
        by = {l["level_m"]: l for l in o["levels"]}
        w = by[work]
        c = w["counts"]
        name = o["object"] + (" (real)" if "/real/" in o["file"] else "")
        print(f"| {name} | {o['triangles']} | {' / '.join(str(by[l]['clusters']) for l in levels)} | "
              f"{c['ellipsoid']} | {c['elliptic_cylinder']} | {c['one_sheet_hyperboloid']} | "
              f"{c['other']} | {w['worst_mean_distance_m'] * 1000:.2f} | "
              f"{by[levels[0]]['worst_mean_distance_m'] * 1000:.2f} | {o['cluster_s']:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
