#!/usr/bin/env python3
"""Plan the 27 real third-party meshes of models/real (issue 14, the real-object suite) with
quadgrasp_plan and write docs/real_objects.md: a summary table (valid candidates by kind, search
against the paper's fixed patterns, the best grasp, where the best constriction grasp ranks),
the manifest's expectations checked (fits_stroke, box, constriction height bands), and per
object its contact sheet (quadgrasp_render), its counts, exclusions and, for a kind with
candidates but none valid, the main reasons. The summary table is printed to stdout too.

usage: scripts/real_table.py [--plan PATH] [--render PATH] [--out docs/real_objects.md]
                             [--images docs/images/real] [--objects a,b] [--no-images]
Exit status 0, or 2 with one line on stderr when a tool is missing or fails."""
import argparse
import collections
import io
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
KINDS = ("ellipsoid", "cylinder", "hyperboloid", "constriction", "planar", "profile")
SHORT = {"ellipsoid": "ell", "cylinder": "cyl", "hyperboloid": "hyp", "constriction": "con",
         "planar": "pla", "profile": "pro"}
CONSTRICTION = ("hyperboloid", "constriction", "profile")
CONVEX = ("ellipsoid", "cylinder", "planar")
BAND_SLACK_M = 0.01  # a constriction grasp counts for a manifest band within +-1 cm of it
PANEL = "320x240"
MU = 0.5  # quadgrasp_plan's default, stated in the intro


def fail(msg):
    print(f"real_table: {msg}", file=sys.stderr)
    sys.exit(2)


def rel(p):
    try:
        return str(Path(p).resolve().relative_to(ROOT))
    except ValueError:
        return str(p)


def md(s):
    return str(s).replace("|", "\\|").replace("\n", " ")


NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:e[-+]?\d+)?")


def reason_key(r):
    """Exclusion reasons carry numbers (mm, cluster ids); group them without."""
    return NUMBER.sub("#", r)


def merge_numbers(texts):
    """One text for a group of reasons that differ only in their numbers: each number that
    varies shown as its range, min-max."""
    slots = [[m.group(0) for m in NUMBER.finditer(t)] for t in texts]
    parts = NUMBER.split(texts[0])
    out = [parts[0]]
    for i in range(len(parts) - 1):
        vals = sorted({sl[i] for sl in slots}, key=float)
        out.append(vals[0] if len(vals) == 1 else f"{vals[0]}-{vals[-1]}")
        out.append(parts[i + 1])
    return "".join(out)


def top_reasons(cands, k=3, width=100):
    """[(count, text cut to width)] of the k most common reasons of the excluded cands (numbers
    that vary within a group as ranges)."""
    groups = collections.defaultdict(list)
    for c in cands:
        if c["status"] == "valid":
            continue
        t = c["reason"] or c["status"]
        groups[reason_key(t)].append(t)
    out = []
    for texts in sorted(groups.values(), key=len, reverse=True)[:k]:
        t = merge_numbers(texts)
        out.append((len(texts), t if len(t) <= width else t[:width] + "..."))
    return out


def reasons_text(rs, cands=None):
    """The top reasons; given the candidates, also those the lift check alone excludes when the top
    reasons do not name them (they were otherwise valid grasps)."""
    text = "; ".join(f"{n}x \"{t}\"" for n, t in rs) if rs else "none generated"
    lifted = [c for c in cands or [] if c["status"] != "valid" and "cannot carry its weight" in c["reason"]]
    if lifted and not any("cannot carry its weight" in t for _, t in rs):
        (n, t), = top_reasons(lifted, 1)
        text += f"; and {len(lifted)}x the lift check: \"{t}\""
    return text


def z_mm(c):
    return c["position_m"][2] * 1e3


def grasp_text(c, rank=True):
    s = f"{c['surface']}, z {z_mm(c):.0f} mm, index {c['stability_index_m'] * 1e3:.2f} mm"
    return (f"#{c['rank']} " + s) if rank else s


def run(cmd, what):
    try:
        p = subprocess.run(cmd, capture_output=True, text=True)
    except OSError as e:
        fail(f"{what}: cannot run {cmd[0]}: {e.strerror}")
    return p


def plan(tool, names, extra, tmp, tag):
    out = Path(tmp) / f"plan_{tag}.json"
    p = run([tool, *(f"real/{n}" for n in names), "--json", str(out), "-q", *extra], "quadgrasp_plan")
    # 1 = some mesh failed (the others are in the JSON, with an "error" entry for it)
    if p.returncode not in (0, 1) or not out.exists():
        err = (p.stderr.strip().splitlines() or [f"exit status {p.returncode}"])[-1]
        fail(f"quadgrasp_plan {' '.join(extra) or '(search)'} failed: {err}")
    try:
        doc = json.loads(out.read_text())
    except json.JSONDecodeError as e:
        fail(f"quadgrasp_plan {' '.join(extra) or '(search)'} wrote bad JSON: {e}")
    return {o["name"].split("/", 1)[-1]: o for o in doc}


def neck_note(message, lo, hi):
    """The part of a plan's message that names a neck shorter than the pad or a groove shallower
    than the press between heights lo and hi (m), or ""."""
    for part in message.split("; "):
        m = re.match(r"(the neck|a groove) ([0-9.e+]+) mm up \(", part)
        if m and lo <= float(m.group(2)) / 1e3 <= hi and ("less than the pad's" in part or "less than the pads'" in part):
            return part
    return ""


def build_stamp(tools):
    """Modification times of the tools and the shared library they load (a rebuild mid-run mixes builds)."""
    files = [Path(t) for t in tools] + sorted((ROOT / "build/plugin").glob("libquadgrasp*.so*"))
    return [(str(f), f.resolve().stat().st_mtime_ns) for f in files if f.exists()]


def sheet_level(o):
    """The cluster panel's level: quadgrasp_render's default (the best constriction grasp's level,
    else the best convex one's, else the coarsest), skipping level 0 (profile and planar candidates
    come from no cluster level: at 0 the panel would colour every triangle on its own)."""
    if not o or "error" in o:
        return None
    for c in (o["best_constriction"], o["best_convex"]):
        if c and c["level_m"] > 0:
            return c["level_m"]
    return max(o["error_levels_m"]) if o.get("error_levels_m") else None


def render(tool, entry, tmp, images, level_m=None):
    """The contact sheet of one object, palette-compressed when that is smaller; returns its path."""
    from PIL import Image
    d = Path(tmp) / "render"
    src = ROOT / "models/real" / entry["file"]
    p = run([tool, str(src), "--scale", repr(entry["scale"]), "--up", entry["up"], "--out", str(d),
             "--sheet-only", "--panel", PANEL, "-q", *(["--level", f"{level_m * 1e3:g}"] if level_m else [])],
            "quadgrasp_render")
    sheet = d / f"{src.stem}_sheet.png"
    if p.returncode != 0 or not sheet.exists():
        err = (p.stderr.strip().splitlines() or [f"exit status {p.returncode}"])[-1]
        fail(f"quadgrasp_render {entry['name']} failed: {err}")
    raw = sheet.read_bytes()
    im = Image.open(io.BytesIO(raw)).convert("RGB")
    buf = io.BytesIO()
    im.quantize(colors=128, dither=Image.Dither.NONE).save(buf, "PNG", optimize=True)
    data = buf.getvalue() if len(buf.getvalue()) < len(raw) else raw
    dst = Path(images) / f"{entry['name']}_sheet.png"
    dst.write_bytes(data)
    return dst


def main():
    t0 = time.monotonic()
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--plan", default=str(ROOT / "build/plugin/tools/quadgrasp_plan"))
    ap.add_argument("--render", default=str(ROOT / "build/plugin/tools/quadgrasp_render"))
    ap.add_argument("--out", default=str(ROOT / "docs/real_objects.md"))
    ap.add_argument("--images", default=str(ROOT / "docs/images/real"))
    ap.add_argument("--objects", help="comma-separated manifest names (default: all)")
    ap.add_argument("--no-images", action="store_true", help="do not render the contact sheets")
    a = ap.parse_args()

    manifest_path = ROOT / "models/real/manifest.json"
    manifest = json.loads(manifest_path.read_text())
    if manifest.get("format") != "quadgrasp-real-manifest-1":
        fail(f"{rel(manifest_path)}: format {manifest.get('format')!r}, want quadgrasp-real-manifest-1")
    entries = {m["name"]: m for m in manifest["objects"]}
    names = list(entries)
    if a.objects:
        names = [n.strip() for n in a.objects.split(",") if n.strip()]
        unknown = [n for n in names if n not in entries]
        if unknown:
            fail(f"--objects: not in {rel(manifest_path)}: {', '.join(unknown)}")
    tools = [("--plan", a.plan)] + ([] if a.no_images else [("--render", a.render)])
    for flag, t in tools:
        if not (os.path.isfile(t) and os.access(t, os.X_OK)):
            fail(f"{t} ({flag}) is missing or not executable: build it first")
    if not a.no_images:
        try:
            import PIL  # noqa: F401
        except ImportError:
            fail("pillow is needed for the images (scripts/requirements.txt), or pass --no-images")

    stamp = build_stamp([t for _, t in tools])
    with tempfile.TemporaryDirectory(prefix="real_table.") as tmp:
        search = plan(a.plan, names, [], tmp, "search")
        paper = plan(a.plan, names, ["--candidates", "paper"], tmp, "paper")
        # quadgrasp_render plans without a mass (no lift check): this run says where its sheet's
        # grasps differ from the table's.
        nolift = plan(a.plan, names, ["--mass", "0"], tmp, "nolift")
        sheets = {}
        if not a.no_images:
            Path(a.images).mkdir(parents=True, exist_ok=True)
            for n in names:
                sheets[n] = render(a.render, entries[n], tmp, a.images, sheet_level(nolift.get(n)))

    out_dir = Path(a.out).resolve().parent
    errors = [n for n in names if n not in search or "error" in search[n]]

    summary, expect, sections = [], [], []
    n_pass = n_fail = 0
    for n in names:
        m = entries[n]
        o = search.get(n)
        ntri = (o or {}).get("triangles", "?")
        if o is None or "error" in o:
            err = (o or {}).get("error", "not in the plan output")
            summary.append([n, str(ntri), "yes" if m["fits_stroke"] else "no", "**error**", "-", "-",
                            md(err[:100]), "-"])
            sections.append(f"## {n}\n\n**Planning failed:** {md(err)}\n")
            continue
        cands = o["candidates"]
        valid = sorted((c for c in cands if c["status"] == "valid"), key=lambda c: c["rank"])
        nvalid = len(valid)
        pv = sum(paper[n]["valid"].values()) if n in paper and "valid" in paper[n] else None
        best = valid[0] if valid else None
        bc = o["best_constriction"]
        cons_cands = [c for c in cands if c["surface"] in CONSTRICTION]

        # ---- summary row
        if bc:
            bc_cell = f"#{bc['rank']} of {nvalid} ({bc['surface']}, z {z_mm(bc):.0f} mm)"
        elif cons_cands:
            (cnt, why), = top_reasons(cons_cands, 1, 80)
            bc_cell = f"none ({len(cons_cands)} generated; {cnt}x \"{why}\")"
        else:
            bc_cell = "none (none generated)"
        summary.append([
            n, str(ntri), "yes" if m["fits_stroke"] else "no",
            " · ".join(f"{SHORT[k]} {o['valid'].get(k, 0)}" for k in KINDS),
            f"{nvalid} / {pv if pv is not None else '?'}",
            grasp_text(best, rank=False) if best else f"none ({o['status']})",
            md(bc_cell), f"{o['total_ms']:.0f}"])

        # ---- expectations
        rows = []
        if m["fits_stroke"]:
            ok = nvalid > 0
            rows.append(("fits stroke: >= 1 valid", ok,
                         f"{nvalid} valid" if ok else "no valid grasp: " + reasons_text(top_reasons(cands), cands)))
        if m.get("box"):
            pl = [c for c in cands if c["surface"] == "planar"]
            pv_ = [c for c in pl if c["status"] == "valid"]
            ok = bool(pv_)
            rows.append(("box: a valid planar pair", ok,
                         f"{len(pv_)} valid, best {grasp_text(min(pv_, key=lambda c: c['rank']))}" if ok else
                         f"{len(pl)} planar generated, none valid: " + reasons_text(top_reasons(pl), pl)))
        for cst in m.get("constrictions", []):
            lo, hi = (h / 100 for h in cst["height_cm"])
            inband = [c for c in cons_cands if lo - BAND_SLACK_M <= c["position_m"][2] <= hi + BAND_SLACK_M]
            ok_ = sorted((c for c in inband if c["status"] == "valid"), key=lambda c: c["rank"])
            label = f"{cst['kind']} {cst['height_cm'][0]:g}-{cst['height_cm'][1]:g} cm: a valid constriction grasp"
            if ok_:
                detail = f"{len(ok_)} valid in the band, best {grasp_text(ok_[0])}"
            elif inband:
                detail = (f"{len(inband)} constriction-kind candidates in the band, none valid: "
                          + reasons_text(top_reasons(inband), inband))
            else:
                vz = sorted({round(z_mm(c)) for c in cons_cands if c["status"] == "valid"})
                detail = (f"no constriction-kind candidate in the band (of {len(cons_cands)} generated"
                          + (f"; valid ones at z {', '.join(map(str, vz))} mm" if vz else "")
                          + "); all constriction-kind: " + reasons_text(top_reasons(cons_cands), cons_cands))
            if not cst.get("planned", True):
                # Not pinchable by the bundled gripper, with the measured reason; the plan's
                # message must say why (tests/python/test_real_objects.py checks both).
                why = neck_note(o["message"], lo - BAND_SLACK_M, hi + BAND_SLACK_M)
                label = (f"{cst['kind']} {cst['height_cm'][0]:g}-{cst['height_cm'][1]:g} cm: not pinchable by "
                         "this gripper, and the plan says why")
                if ok_:
                    detail = "the manifest says not pinchable, but this run has " + detail + ": update the manifest"
                elif why:
                    detail = cst.get("gap", "") + ". The plan: \"" + why + "\""
                else:
                    detail = "the plan does not say why. " + cst.get("gap", "") + ". This run: " + detail
                rows.append((label, not ok_ and bool(why), detail))
                continue
            rows.append((label, bool(ok_), detail))
        if not rows:
            rows.append(("(fits_stroke false, no box, no constriction: nothing to check)", None,
                         f"{nvalid} valid"))
        for label, ok, detail in rows:
            if ok is True:
                n_pass += 1
            elif ok is False:
                n_fail += 1
            expect.append([n, md(label), "-" if ok is None else ("pass" if ok else "**FAIL**"), md(detail)])

        # ---- section
        s = [f"## {n}", ""]
        s.append(f"{m['object']}, {' x '.join(f'{v:g}' for v in m['size_cm'])} cm (w x d x h), "
                 f"{m['licence']}, {m['credit']}; `models/real/{m['file']}`, {ntri} triangles, scale "
                 f"{m['scale']:g}, up {m['up']}, mass {m['mass_kg'] * 1e3:.0f} g (estimate).")
        s.append("")
        if n in sheets:
            s += [f"![{n} contact sheet]({os.path.relpath(sheets[n].resolve(), out_dir)})", ""]
        s.append(f"What a person would grasp (manifest): *{md(m['grasp'])}*. Expectations: "
                 + ", ".join(filter(None, [
                     "fits the stroke" if m["fits_stroke"] else "does not fit the stroke",
                     "box" if m.get("box") else "",
                     *(f"{c['kind']} at {c['height_cm'][0]:g}-{c['height_cm'][1]:g} cm"
                       for c in m.get("constrictions", []))])) + ".")
        s.append("")
        s.append(f"Plan: {o['status']}, {md(o['message'])}, {o['total_ms']:.0f} ms; clusters per level "
                 + "/".join(map(str, o["clusters_per_level"])) + ".")
        s.append("")
        s += ["| kind | generated | valid | paper patterns generated / valid | when none valid: top reasons |",
              "|---|---|---|---|---|"]
        for k in KINDS:
            g, v = o["generated"].get(k, 0), o["valid"].get(k, 0)
            pg = paper[n]["generated"].get(k, 0) if n in paper and "generated" in paper[n] else "?"
            pvk = paper[n]["valid"].get(k, 0) if n in paper and "valid" in paper[n] else "?"
            why = ""
            if g and not v:
                why = "<br>".join(f"{cnt}x {md(t)}" for cnt, t in top_reasons([c for c in cands if c["surface"] == k]))
            s.append(f"| {k} | {g} | {v} | {pg} / {pvk} | {why} |")
        s.append("")
        exc = ", ".join(f"{k} {v}" for k, v in o["excluded"].items() if v)
        s.append(f"Excluded by reason: {exc or 'none'}.")
        s.append("")
        # where the best constriction grasp ranks, and why
        if bc and best:
            s.append(constriction_rank_text(o, bc, best, nvalid))
        elif best:
            s.append(f"No valid constriction grasp ({len(cons_cands)} hyperboloid/constriction/profile candidates "
                     f"generated); the best grasp is {grasp_text(best)}.")
        else:
            s.append("No valid grasp; the most common reasons: " + reasons_text(top_reasons(cands)) + ".")
        nl = nolift.get(n)
        if n in sheets and nl and "error" not in nl:
            diffs = []
            for key, label in (("best_convex", "convex"), ("best_constriction", "constriction")):
                x, y = o[key], nl[key]
                # the same grasp drawn? (compared by kind, height and index: ids shift between builds)
                if (grasp_text(x, rank=False) if x else None) != (grasp_text(y, rank=False) if y else None):
                    diffs.append(f"best {label}: {grasp_text(y) if y else 'none'} there, "
                                 f"{grasp_text(x) if x else 'none'} here")
            if diffs:
                s.append("")
                s.append("*The sheet is planned without the lift check (quadgrasp_render takes no mass) and differs:* "
                         + "; ".join(diffs) + ".")
        s.append("")
        sections.append("\n".join(s))

    head = ["| object | triangles | fits stroke | valid by kind | valid search / paper | best grasp "
            "| best constriction rank | plan ms |", "|---|---|---|---|---|---|---|---|"]
    summary_md = head + ["| " + " | ".join(r) + " |" for r in summary]
    levels = next((o["error_levels_m"] for o in search.values() if "error_levels_m" in o), [])
    lines = [
        "# The real-object suite",
        "",
        f"The {len(names)} real third-party meshes of everyday objects in `models/real/` (bottles, glasses, "
        "cups, boxes, a candle holder, a flashlight, ...), as shipped: open, multi-shell, in arbitrary units. "
        "Their sources, licences and credits are in `models/real/CREDITS.md` (Debian's "
        "`sweethome3d-furniture` 1.8-1, CC-BY 3.0 / CC0: keep the attribution); "
        "`models/real/manifest.json` gives each file's scale to metres, its up axis, an estimated mass, "
        "what a person would grasp, and the expectations checked below.",
        "",
        "Generated by `scripts/real_table.py`, which runs `build/plugin/tools/quadgrasp_plan real/NAME ... "
        "--json PATH -q` once over the suite with the default settings (the grasp search; clustering "
        f"levels {', '.join(f'{l * 1e3:g}' for l in levels)} mm; pad depth 2 mm past first touch; "
        f"mu = {MU}; e_n from the quadric; the bundled gripper `models/gripper.json`, 150 mm stroke; each "
        "object standing on the table at the PA10's default placement, with the reach check; the "
        "manifest's scale, up axis and mass, the mass for the lift check), once more with "
        "`--candidates paper` (the paper's fixed patterns only) for the \"paper\" counts, and once with "
        "`--mass 0` to compare with the pictures, which `build/plugin/tools/quadgrasp_render "
        f"models/real/FILE --scale S --up y --sheet-only --panel {PANEL}` draws (it plans again, "
        "without a mass; the pictures are palette-compressed).",
        "",
        "Kinds: convex = ellipsoid (ell), cylinder (cyl), planar pair (pla); constriction = "
        "hyperboloid (hyp), two-surface constriction (con), width-profile constriction (pro). "
        "\"z\" is the grasp point's height above the table (the object's lowest point), the index the "
        "stability index (docs/method.md, section 7) by which the valid candidates are ranked. "
        "Triangles are the mesh as planned (the loader's count after welding and dropping "
        "degenerate ones). The reasons quoted are the planner's, grouped ignoring their numbers "
        "(\"Nx\" = how many candidates; a number that varies within a group is given as its range, "
        "min-max).",
        "",
        "## Summary",
        "",
        *summary_md,
        "",
        f"## Expectations (from the manifest): {n_pass} pass, {n_fail} fail",
        "",
        "- fits_stroke: at least one valid grasp;",
        "- box: a valid planar-pair grasp;",
        "- each constriction (neck, waist, stem, groove): a valid hyperboloid, two-surface or profile "
        "grasp whose height lies in the manifest's band (cm above the lowest point), +-1 cm.",
        "",
        "| object | expectation | result | detail (for a FAIL: the most common reasons) |",
        "|---|---|---|---|",
        *("| " + " | ".join(r) + " |" for r in expect),
        "",
    ]
    if errors:
        lines += [f"**Planning failed for:** {', '.join(errors)}.", ""]
    plane = [c for o in search.values() for c in o.get("candidates", []) if "into the support plane" in c["reason"]]
    if plane:
        below = sum(c["approach"][2] > 0.05 for c in plane)
        lines += [f"Of the {len(plane)} candidates excluded because \"the gripper goes N mm into the support plane "
                  f"on the approach\", {below} ({100 * below / len(plane):.0f} %) approach from below (the approach "
                  "direction points up: the search turns the approach about each closing axis), so where that reason "
                  "leads, the ones after it say more.", ""]
    lines += ["## The objects", "", "Each sheet: clusters (at the level of the best constriction grasp, "
              "else of the best convex one, skipping profile and planar grasps, which come from no cluster level, "
              "else the coarsest) | the best convex grasp | the best constriction grasp; pad 0 red, "
              "pad 1 blue, pressure centres yellow, the pads' pressure maps beside.", ""]
    lines += sections
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text("\n".join(lines).rstrip("\n") + "\n")
    print("\n".join(summary_md))
    size = sum(p.stat().st_size for p in sheets.values())
    print(f"real_table: wrote {rel(a.out)}" + (f" and {len(sheets)} sheets ({size / 1024:.0f} KiB) in {rel(a.images)}"
          if sheets else "") + f"; {n_pass} pass, {n_fail} fail; {time.monotonic() - t0:.0f} s", file=sys.stderr)
    if build_stamp([t for _, t in tools]) != stamp:
        print("real_table: warning: the tools or libquadgrasp were rebuilt during the run; the plans and "
              "pictures may come from different builds: run again", file=sys.stderr)
    if errors:
        fail(f"quadgrasp_plan failed on {', '.join(errors)} (see {rel(a.out)})")


def constriction_rank_text(o, bc, best, nvalid):
    """Where the best constriction grasp ranks, and what puts it there (the index's two factors)."""
    head = (f"Best constriction grasp: **#{bc['rank']} of {nvalid}** valid, {bc['surface']} at z {z_mm(bc):.0f} mm, "
            f"index {bc['stability_index_m'] * 1e3:.2f} mm (pad areas "
            + "/".join(f"{p['area_m2'] * 1e4:.2f}" for p in bc["pads"]) + " cm2, e_n "
            + "/".join(f"{p['e_n_m'] * 1e3:.2f}" for p in bc["pads"]) + " mm).")
    if bc["rank"] == 1:
        bx = o["best_convex"]
        return head + (f" It ranks first: the best convex grasp, {grasp_text(bx)}, has the lower index."
                       if bx else " It ranks first; no convex grasp is valid.")
    def ratio(c):
        return c["stability_index_m"] / c["mu_sum_e_n_m"] if c["mu_sum_e_n_m"] > 0 else 0.0
    why = []
    if bc["mu_sum_e_n_m"] < 0.95 * best["mu_sum_e_n_m"]:
        why.append(f"its pads give less torque per newton, mu*sum(e_n) {bc['mu_sum_e_n_m'] * 1e3:.2f} against "
                   f"{best['mu_sum_e_n_m'] * 1e3:.2f} mm (pad area "
                   f"{sum(p['area_m2'] for p in bc['pads']) * 1e4:.2f} against "
                   f"{sum(p['area_m2'] for p in best['pads']) * 1e4:.2f} cm2 in all)")
    if ratio(bc) < 0.95 * ratio(best):
        com_z = o["com_m"][2] * 1e3
        why.append(f"it is further from the centre of mass (z {z_mm(bc):.0f} against {z_mm(best):.0f} mm, centre of "
                   f"mass at {com_z:.0f} mm), so the index keeps {ratio(bc):.2f} of mu*sum(e_n) against "
                   f"{ratio(best):.2f}")
    if not why:
        why.append("the two are close in both factors (mu*sum(e_n) and the centre-of-mass coupling)")
    return head + f" Below the best grasp, {grasp_text(best)}: " + "; ".join(why) + "."


if __name__ == "__main__":
    main()
