"""The report of a run folder (docs/orchestrator.md): report.html, plots/ and a terminal summary.

    load_run(run_dir)          run.json, plans.jsonl, results.jsonl as plain data (tolerant: a
                               missing run.json, a truncated last line, a bad record are skipped
                               with a warning, never a crash)
    make_plots(run, out_dir)   plots/index_vs_torque.png, plots/hold_rate_by_type.png
    write_report(run_dir)      report.html (self-contained, relative links, written atomically)
    summary_table(run)         a plain-text table for the terminal

usage: python -m qgorch.report RUN_DIR    (writes the report, prints the summary)
"""
import argparse
import datetime
import html
import json
import math
import os
import shlex
import sys
import urllib.parse
import warnings

PLOT_FILES = {"index_vs_torque": "index_vs_torque.png",
              "hold_rate_by_type": "hold_rate_by_type.png"}

CONVEX_SURFACES = ("ellipsoid", "cylinder")
CONSTRICTION_SURFACES = ("hyperboloid", "two_surface", "two-surface", "constriction", "profile")
SURFACE_ORDER = ("ellipsoid", "cylinder", "hyperboloid", "two_surface", "two-surface",
                 "constriction")
SURFACE_MARKERS = {"ellipsoid": "o", "cylinder": "s", "hyperboloid": "^", "two_surface": "D",
                   "two-surface": "D", "constriction": "D"}
KIND_COLOURS = {"convex": "#1f77b4", "constriction": "#e07b00", "unknown": "#888888"}
NO_CORRELATION = "n < 3: no correlation"


class ReportWarning(UserWarning):
    """A problem in the run folder that the report works around (shown on the page too)."""


# ---------------------------------------------------------------------------------------------
# Reading the run folder


def _warn(run_warnings, message):
    run_warnings.append(message)
    warnings.warn(message, ReportWarning, stacklevel=3)


def _read_jsonl(path, run_warnings):
    """The records (dicts) of a JSON-lines file; [] when it does not exist."""
    name = os.path.basename(path)
    try:
        with open(path, "rb") as f:
            data = f.read()
    except FileNotFoundError:
        return []
    except OSError as e:
        _warn(run_warnings, f"{name}: cannot be read ({e.strerror or e})")
        return []
    text = data.decode("utf-8", errors="replace")
    lines = text.split("\n")
    records = []
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        last = number == len(lines)  # no newline after it: the write did not finish
        try:
            record = json.loads(line)
        except ValueError as e:
            if last:
                _warn(run_warnings, f"{name}:{number}: truncated last line (the run was stopped "
                                    f"while writing it?), skipped")
            else:
                _warn(run_warnings, f"{name}:{number}: not JSON ({e}), skipped")
            continue
        if not isinstance(record, dict):
            _warn(run_warnings, f"{name}:{number}: not a JSON object, skipped")
            continue
        records.append(record)
    return records


def load_run(run_dir):
    """Read a run folder. Returns a dict of plain data:

    dir (absolute path), name, meta (run.json, {} when missing or unreadable), plans (list of
    plans.jsonl records), results (list of results.jsonl records, in file order; a key written
    twice keeps the later record) and warnings (list of str, also issued as ReportWarning).
    """
    run_dir = os.path.abspath(os.fspath(run_dir))
    run_warnings = []
    meta = {}
    meta_path = os.path.join(run_dir, "run.json")
    try:
        with open(meta_path, "rb") as f:
            meta = json.loads(f.read().decode("utf-8", errors="replace"))
        if not isinstance(meta, dict):
            _warn(run_warnings, "run.json: not a JSON object, ignored")
            meta = {}
    except FileNotFoundError:
        pass
    except (OSError, ValueError) as e:
        _warn(run_warnings, f"run.json: unreadable ({e}), ignored")
        meta = {}

    plans = _read_jsonl(os.path.join(run_dir, "plans.jsonl"), run_warnings)
    raw = _read_jsonl(os.path.join(run_dir, "results.jsonl"), run_warnings)
    results, where = [], {}
    for record in raw:
        key = record.get("key")
        if isinstance(key, str) and key in where:
            _warn(run_warnings, f"results.jsonl: key {key!r} written twice, the later record kept")
            results[where[key]] = record
            continue
        if isinstance(key, str):
            where[key] = len(results)
        results.append(record)

    # A selection the plan had no candidate for is not a trial: listed apart.
    not_run = [r for r in results if r.get("status") == "NO_CANDIDATE"]
    results = [r for r in results if r.get("status") != "NO_CANDIDATE"]
    name = meta.get("name") if isinstance(meta.get("name"), str) else None
    return {"dir": run_dir, "name": name or os.path.basename(run_dir.rstrip(os.sep)) or run_dir,
            "meta": meta, "plans": plans, "results": results, "not_run": not_run, "warnings": run_warnings}


# ---------------------------------------------------------------------------------------------
# Field access (every field may be missing or of the wrong type)


def _num(value):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def _str(value, default=""):
    if value is None:
        return default
    return value if isinstance(value, str) else str(value)


def status_of(trial):
    return _str(trial.get("status"), "UNKNOWN") or "UNKNOWN"


def is_ok(trial):
    return status_of(trial) == "OK"


def is_held(trial):
    """Held counts only for a trial that ran (status OK)."""
    return is_ok(trial) and trial.get("held") is True


def surface_of(trial):
    return _str(trial.get("surface"), "unknown") or "unknown"


def kind_of(trial):
    kind = trial.get("kind")
    if kind in ("convex", "constriction"):
        return kind
    surface = surface_of(trial)
    if surface in CONVEX_SURFACES:
        return "convex"
    if surface in CONSTRICTION_SURFACES:
        return "constriction"
    return "unknown"


def torque_of(trial):
    """Torque sustained, N*m; 0 for a trial that ran and did not hold; None when unknown."""
    if not is_ok(trial):
        return None
    if not is_held(trial):
        return 0.0
    return _num(trial.get("torque_sustained_nm"))


def _counts(results):
    n = len(results)
    held = sum(1 for t in results if is_held(t))
    failed = sum(1 for t in results if not is_ok(t))
    return {"trials": n, "held": held, "not_held": n - held - failed, "failed": failed}


def _objects(run):
    """Object names in order of first appearance (plans, then results)."""
    seen = []
    for record in list(run.get("plans", [])) + list(run.get("results", [])):
        name = _str(record.get("object"), "?")
        if name not in seen:
            seen.append(name)
    return seen


def _surface_sort_key(surface):
    return (SURFACE_ORDER.index(surface) if surface in SURFACE_ORDER else len(SURFACE_ORDER),
            surface)


def _fmt(value, digits=2, unit=""):
    value = _num(value)
    if value is None:
        return "-"
    return f"{value:.{digits}f}{unit}"


def _candidate_text(trial):
    cid = trial.get("candidate_id")
    text = f"c{cid}" if cid is not None else "-"
    if trial.get("rank") is not None:
        text += f" (#{trial.get('rank')})"
    return text


def _reason_text(trial):
    if not is_ok(trial):
        return status_of(trial)
    return _str(trial.get("reason"), "-") or "-"


# ---------------------------------------------------------------------------------------------
# Analysis


def correlation(run):
    """The index-vs-torque points (trials with status OK that held, both numbers known) and their
    Spearman rank correlation: dict points, n, rho, p, text."""
    points = []
    for t in run.get("results", []):
        if not is_held(t):
            continue
        x, y = _num(t.get("stability_index_mm")), _num(t.get("torque_sustained_nm"))
        if x is None or y is None:
            continue
        points.append({"x": x, "y": y, "object": _str(t.get("object"), "?"),
                       "kind": kind_of(t), "surface": surface_of(t)})
    n = len(points)
    rho = p = None
    if n < 3:
        text = NO_CORRELATION
    else:
        from scipy import stats

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # constant input: nan, said below
            res = stats.spearmanr([q["x"] for q in points], [q["y"] for q in points])
        rho, p = float(res[0]), float(res[1])
        if math.isfinite(rho):
            text = f"Spearman rho = {rho:.3f}, n = {n}, p = {p:.2g}"
        else:
            rho = p = None
            text = f"Spearman rho undefined (constant values), n = {n}"
    return {"points": points, "n": n, "rho": rho, "p": p, "text": text}


def hold_rates(run):
    """{surface: (held, trials)} over all trials (a trial that failed to run counts as not held),
    in the surfaces' usual order."""
    rates = {}
    for t in run.get("results", []):
        k, n = rates.get(surface_of(t), (0, 0))
        rates[surface_of(t)] = (k + (1 if is_held(t) else 0), n + 1)
    return {s: rates[s] for s in sorted(rates, key=_surface_sort_key)}


def paper_check(run):
    """Per object that has trials of both kinds: the best convex and the best constriction trial
    (largest torque sustained among the trials that ran; a grasp that did not hold sustained 0).

    Returns a list of dicts: object, convex, constriction (each None when no trial of that kind
    ran, else {"torque", "trial" (None when none held), "ran"}), verdict "yes" / "no" / "n/a".
    """
    rows = []
    for obj in _objects(run):
        trials = [t for t in run.get("results", []) if _str(t.get("object"), "?") == obj]
        kinds = {kind_of(t) for t in trials}
        if not {"convex", "constriction"} <= kinds:
            continue
        best = {}
        for kind in ("convex", "constriction"):
            ran = [t for t in trials if kind_of(t) == kind and is_ok(t)]
            if not ran:
                best[kind] = None
                continue
            held = [t for t in ran if is_held(t)]
            measured = [t for t in held if torque_of(t) is not None]
            if measured:
                top = max(measured, key=torque_of)
                best[kind] = {"torque": torque_of(top), "trial": top, "ran": len(ran)}
            elif held:  # held, but no torque recorded: nothing to compare
                best[kind] = None
            else:
                best[kind] = {"torque": 0.0, "trial": None, "ran": len(ran)}
        if best["convex"] is None or best["constriction"] is None:
            verdict = "n/a"
        else:
            verdict = "yes" if best["constriction"]["torque"] > best["convex"]["torque"] else "no"
        rows.append({"object": obj, "convex": best["convex"],
                     "constriction": best["constriction"], "verdict": verdict})
    return rows


def skipped_by_object(run):
    """{object: [{"candidate_id", "reason", "selection", "key"}]} for every object of the run."""
    out = {obj: [] for obj in _objects(run)}
    for t in run.get("results", []):
        skipped = t.get("skipped")
        if not isinstance(skipped, list):
            continue
        obj = _str(t.get("object"), "?")
        for s in skipped:
            if not isinstance(s, dict):
                continue
            entry = {"candidate_id": s.get("candidate_id"), "reason": _str(s.get("reason"), "-"),
                     "selection": _str(t.get("selection"), "-"), "key": _str(t.get("key"), "")}
            if entry not in out.setdefault(obj, []):
                out[obj].append(entry)
    return out


# ---------------------------------------------------------------------------------------------
# Plots


def _save(fig, path, title):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    tmp = f"{path}.tmp{os.getpid()}"
    try:
        fig.savefig(tmp, format="png", metadata={"Title": title})
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _empty(ax, text):
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", fontsize=14,
            color="#666666")
    ax.set_xticks([])
    ax.set_yticks([])


def _plot_index_vs_torque(run, path):
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    corr = correlation(run)
    title = f"Stability index vs torque sustained: {corr['text']}"
    fig = Figure(figsize=(7.2, 4.8), dpi=110, layout="constrained")
    ax = fig.add_subplot()
    ax.set_title(title, fontsize=10)
    points = corr["points"]
    if not points:
        _empty(ax, "no trials" if not run.get("results") else "no trials held")
    else:
        for q in points:
            ax.scatter([q["x"]], [q["y"]], s=46, c=KIND_COLOURS.get(q["kind"], "#888888"),
                       marker=SURFACE_MARKERS.get(q["surface"], "P"), edgecolors="black",
                       linewidths=0.5, zorder=3)
            ax.annotate(q["object"], (q["x"], q["y"]), xytext=(5, 4), textcoords="offset points",
                        fontsize=7, color="#333333")
        ax.set_xlabel("stability index (mm)")
        ax.set_ylabel("torque sustained (N·m)")
        ax.grid(True, color="#dddddd", linewidth=0.6)
        ax.set_axisbelow(True)
        if len(points) == 1:  # a single point: give the axes some extent around it
            x, y = points[0]["x"], points[0]["y"]
            ax.set_xlim(x - max(abs(x) * 0.5, 0.5), x + max(abs(x) * 0.5, 0.5))
            ax.set_ylim(min(0.0, y * 0.5) - 0.01, max(y * 1.5, y + 0.05, 0.05))
        else:
            ax.margins(0.12)
        handles = []
        for kind in ("convex", "constriction", "unknown"):
            if any(q["kind"] == kind for q in points):
                handles.append(Line2D([], [], linestyle="", marker="o", markersize=7,
                                      markerfacecolor=KIND_COLOURS[kind], markeredgecolor="black",
                                      markeredgewidth=0.5, label=kind))
        for surface in sorted({q["surface"] for q in points}, key=_surface_sort_key):
            handles.append(Line2D([], [], linestyle="", marker=SURFACE_MARKERS.get(surface, "P"),
                                  markersize=7, markerfacecolor="white", markeredgecolor="black",
                                  label=surface))
        ax.legend(handles=handles, fontsize=8, loc="best", framealpha=0.9)
    _save(fig, path, title)
    return {"path": path, "title": title, "rho": corr["rho"], "p": corr["p"], "n": corr["n"]}


def _plot_hold_rate(run, path):
    from matplotlib.figure import Figure

    rates = hold_rates(run)
    title = "Trials held by surface type (a trial that failed to run counts as not held)"
    fig = Figure(figsize=(7.2, 4.8), dpi=110, layout="constrained")
    ax = fig.add_subplot()
    ax.set_title(title, fontsize=10)
    if not rates:
        _empty(ax, "no trials")
    else:
        names = list(rates)
        fractions = [k / n for k, n in rates.values()]
        colours = [KIND_COLOURS[kind_of({"surface": s})] for s in names]
        bars = ax.bar(range(len(names)), fractions, color=colours, edgecolor="black",
                      linewidth=0.5, width=0.6)
        for bar, (k, n) in zip(bars, rates.values()):
            ax.text(bar.get_x() + bar.get_width() / 2, bar.get_height() + 0.02, f"{k}/{n}",
                    ha="center", va="bottom", fontsize=10)
        from matplotlib.patches import Patch

        kinds = [k for k in ("convex", "constriction", "unknown")
                 if any(kind_of({"surface": s}) == k for s in names)]
        ax.legend(handles=[Patch(facecolor=KIND_COLOURS[k], edgecolor="black", linewidth=0.5,
                                 label=k) for k in kinds], fontsize=8, loc="upper center",
                  ncol=len(kinds), framealpha=0.9)
        ax.set_xticks(range(len(names)), names)
        ax.set_xlim(-0.6, max(len(names), 3) - 0.4)
        ax.set_ylim(0, 1.3)
        ax.set_yticks([0, 0.2, 0.4, 0.6, 0.8, 1.0])
        ax.set_ylabel("fraction of trials held")
        ax.grid(True, axis="y", color="#dddddd", linewidth=0.6)
        ax.set_axisbelow(True)
    _save(fig, path, title)
    return {"path": path, "title": title, "rates": rates}


def make_plots(run, out_dir):
    """Draw plots/index_vs_torque.png and plots/hold_rate_by_type.png into out_dir.

    Returns {"index_vs_torque": {path, title, rho, p, n}, "hold_rate_by_type": {path, title,
    rates}}; each title is also the PNG's "Title" text chunk."""
    out_dir = os.fspath(out_dir)
    return {
        "index_vs_torque": _plot_index_vs_torque(
            run, os.path.join(out_dir, PLOT_FILES["index_vs_torque"])),
        "hold_rate_by_type": _plot_hold_rate(
            run, os.path.join(out_dir, PLOT_FILES["hold_rate_by_type"])),
    }


# ---------------------------------------------------------------------------------------------
# HTML

_CSS = """
:root { --fg: #1d2330; --muted: #5b6473; --line: #d9dee7; --bg: #f5f7fa; --card: #ffffff;
  --ok: #1e7d3a; --okbg: #e5f4e9; --bad: #b3261e; --badbg: #fbe9e7; --warn: #8a5a00;
  --warnbg: #fff4d6; --convex: #1f77b4; --constr: #e07b00; }
* { box-sizing: border-box; }
body { margin: 0; background: var(--bg); color: var(--fg);
  font: 14px/1.45 system-ui, -apple-system, "Segoe UI", "Liberation Sans", "DejaVu Sans",
  Arial, sans-serif; }
header { background: #22324a; color: #fff; padding: 18px 28px 16px; }
header h1 { margin: 0 0 6px; font-size: 22px; font-weight: 600; }
header h1 small { font-weight: 400; opacity: .7; font-size: 14px; margin-left: 8px; }
header dl { display: grid; grid-template-columns: max-content 1fr; gap: 2px 14px; margin: 8px 0 12px;
  font-size: 13px; }
header dt { opacity: .7; }
header dd { margin: 0; word-break: break-all; }
header code { color: #dfe8ff; }
.chips { display: flex; gap: 10px; flex-wrap: wrap; }
.chip { background: rgba(255,255,255,.12); border-radius: 6px; padding: 6px 12px; font-size: 13px; }
.chip b { font-size: 18px; margin-right: 4px; }
.chip.held b { color: #8ee6a6; } .chip.failed b { color: #ffb4a8; }
nav { padding: 8px 28px; background: #fff; border-bottom: 1px solid var(--line); font-size: 13px; }
nav a { margin-right: 16px; color: #2456a6; text-decoration: none; }
main { padding: 8px 20px 32px; max-width: 1500px; }
section { background: var(--card); border: 1px solid var(--line); border-radius: 8px;
  padding: 14px 16px; margin: 16px 0; }
h2 { font-size: 17px; margin: 0 0 10px; }
h3 { font-size: 15px; margin: 14px 0 6px; }
p.note { color: var(--muted); margin: 4px 0 10px; font-size: 13px; }
table { border-collapse: collapse; font-size: 13px; }
th, td { border-bottom: 1px solid var(--line); padding: 5px 7px; text-align: left;
  vertical-align: middle; }
th { background: #eef1f6; font-weight: 600; white-space: nowrap; position: sticky; top: 0; }
td.num, th.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
tr.held td:first-child { box-shadow: inset 3px 0 0 var(--ok); }
tr.nothold td:first-child { box-shadow: inset 3px 0 0 #c9a227; }
tr.failed td:first-child { box-shadow: inset 3px 0 0 var(--bad); }
tr.failed td { background: #fdf6f5; }
.tablewrap { overflow-x: auto; }
.yes, .no, .na, .badge { display: inline-block; border-radius: 4px; padding: 1px 8px;
  font-weight: 600; font-size: 12px; }
.yes { background: var(--okbg); color: var(--ok); }
.no { background: var(--badbg); color: var(--bad); }
.na { background: #eceff3; color: var(--muted); }
.kind-convex { color: var(--convex); font-weight: 600; }
.kind-constriction { color: var(--constr); font-weight: 600; }
.status { font-family: ui-monospace, "DejaVu Sans Mono", monospace; font-size: 12px; }
.msg { color: var(--muted); font-size: 12px; display: block; max-width: 190px; }
.thumbs { display: flex; gap: 3px; flex-wrap: wrap; width: 213px; }
.thumb { display: inline-flex; flex-direction: column; align-items: center; font-size: 9px;
  width: 51px; color: var(--muted); text-decoration: none; letter-spacing: .02em;
  overflow: hidden; }
.thumb img { height: 36px; width: auto; max-width: 51px; border: 1px solid var(--line);
  border-radius: 3px; background: #fafafa; }
td.nw { white-space: nowrap; }
table.full { width: 100%; }
.dim { color: #9aa1ad; }
.missing { display: inline-block; color: var(--bad); background: var(--badbg); border-radius: 3px;
  padding: 2px 6px; font-size: 11px; }
.sheets { display: grid; grid-template-columns: repeat(auto-fill, minmax(380px, 1fr)); gap: 14px; }
.sheet { border: 1px solid var(--line); border-radius: 6px; padding: 10px; }
.sheet h3 { margin-top: 0; }
.sheet img, figure img { max-width: 100%; height: auto; border: 1px solid var(--line);
  border-radius: 4px; }
.sheet .meta { font-size: 12px; color: var(--muted); margin-bottom: 6px; }
.plots { display: grid; grid-template-columns: repeat(auto-fit, minmax(460px, 1fr)); gap: 14px; }
figure { margin: 0; }
figcaption { font-size: 12px; color: var(--muted); margin-top: 4px; }
.warnings { background: var(--warnbg); border-color: #e8cf8a; color: var(--warn); }
.warnings ul { margin: 4px 0; padding-left: 20px; }
details pre { background: #f3f5f8; padding: 8px; border-radius: 4px; overflow-x: auto;
  font-size: 12px; }
footer { color: var(--muted); font-size: 12px; padding: 0 28px 24px; }
"""


def _e(value):
    return html.escape(_str(value), quote=True)


def _href(rel):
    """A link to a run-folder path: relative stays relative (URL-quoted); absolute becomes file://."""
    rel = _str(rel)
    if os.path.isabs(rel):
        return "file://" + urllib.parse.quote(rel)
    return urllib.parse.quote(rel.replace(os.sep, "/"), safe="/._-~")


def _exists(run_dir, rel):
    if not isinstance(rel, str) or not rel:
        return False
    return os.path.isfile(rel if os.path.isabs(rel) else os.path.join(run_dir, rel))


def _image(run_dir, rel, alt, label=None, thumb=False):
    """An image linking to itself, or a "missing" note."""
    if not _exists(run_dir, rel):
        what = _e(label or alt)
        shown = f" ({_e(rel)})" if isinstance(rel, str) and rel else ""
        return f'<span class="missing" title="image not found">missing: {what}{shown}</span>'
    href = _e(_href(rel))
    if thumb:
        return (f'<a class="thumb" href="{href}" title="{_e(alt)}"><img src="{href}" '
                f'alt="{_e(alt)}" loading="lazy"><span>{_e(label or "")}</span></a>')
    return f'<a href="{href}"><img src="{href}" alt="{_e(alt)}" loading="lazy"></a>'


def _parse_time(value):
    if not isinstance(value, str):
        return None
    try:
        return datetime.datetime.fromisoformat(value.replace("Z", "+00:00"))
    except ValueError:
        return None


def _meta_get(meta, *names):
    for name in names:
        if meta.get(name) not in (None, "", [], {}):
            return meta[name]
    return None


def _header(run, counts):
    meta = run["meta"]
    started = _meta_get(meta, "started", "start", "start_time", "started_utc", "time")
    finished = _meta_get(meta, "finished", "end", "end_time", "finished_utc", "stopped")
    last_trial = max((t["finished"] for t in run["results"] if isinstance(t.get("finished"), str)),
                     default=None)
    command = _meta_get(meta, "command", "command_line", "argv", "cmdline")
    if isinstance(command, list):
        command = " ".join(shlex.quote(_str(c)) for c in command)
    rows = [("run folder", f"<code>{_e(run['dir'])}</code>")]
    rows.append(("started", _e(started) if started else
                 ("unknown" if meta else "unknown (no run.json)")))
    if finished:
        end_text = _e(finished)
    elif last_trial:
        end_text = f"{_e(last_trial)} (last trial)"
    else:
        end_text = "-"
    t0, t1 = _parse_time(started), _parse_time(finished or last_trial)
    if t0 and t1 and (t0.tzinfo is None) == (t1.tzinfo is None) and t1 >= t0:
        end_text += f" &nbsp;·&nbsp; {_e(str(t1 - t0).split('.')[0])} elapsed"
    rows.append(("finished", end_text))
    rows.append(("command", f"<code>{_e(command)}</code>" if command else "-"))
    bus = _meta_get(meta, "bus_url", "bus", "lcm_url")
    if bus:
        rows.append(("bus", f"<code>{_e(bus)}</code>"))
    versions = meta.get("versions")
    if isinstance(versions, dict) and versions:
        rows.append(("versions", _e(", ".join(f"{k} {v}" for k, v in versions.items()))))
    elif versions:
        rows.append(("versions", _e(versions)))
    dl = "".join(f"<dt>{k}</dt><dd>{v}</dd>" for k, v in rows)
    chips = (f'<span class="chip"><b>{counts["trials"]}</b>trials</span>'
             f'<span class="chip held"><b>{counts["held"]}</b>held</span>'
             f'<span class="chip"><b>{counts["not_held"]}</b>not held</span>'
             f'<span class="chip failed"><b>{counts["failed"]}</b>failed (status not OK)</span>'
             f'<span class="chip"><b>{len(run["plans"])}</b>objects planned</span>')
    return (f'<header><h1>{_e(run["name"])}<small>quadgrasp run report</small></h1>'
            f'<dl>{dl}</dl><div class="chips" id="counts">{chips}</div></header>')


def _best_cells(best, kind):
    if best is None:
        return f'<td colspan="3"><span class="na">no {kind} trial ran</span></td><td class="num">-</td>'
    t = best["trial"]
    if t is None:
        return (f'<td colspan="3"><span class="msg">none of {best["ran"]} held</span></td>'
                f'<td class="num">0.000</td>')
    return (f'<td>{_e(_candidate_text(t))}</td><td>{_e(surface_of(t))}</td>'
            f'<td class="num">{_e(_fmt(t.get("stability_index_mm")))}</td>'
            f'<td class="num">{_e(_fmt(best["torque"], 3))}</td>')


def _paper_section(run):
    rows = paper_check(run)
    out = ['<section id="paper"><h2>Paper check: does the constriction grasp hold more?</h2>',
           '<p class="note">Per object with trials of both kinds: the best convex grasp '
           '(ellipsoid, cylinder) against the best constriction grasp (hyperboloid, two-surface), '
           'by the largest torque sustained among the trials that ran (a grasp that did not hold '
           'sustained 0).</p>']
    if not rows:
        out.append('<p class="note"><span class="na">no object has trials of both kinds</span></p>')
    else:
        yes = sum(1 for r in rows if r["verdict"] == "yes")
        decided = sum(1 for r in rows if r["verdict"] != "n/a")
        out.append(f'<p>Constriction holds more for <b>{yes} of {decided}</b> object'
                   f'{"" if decided == 1 else "s"} compared.</p>')
        out.append('<div class="tablewrap"><table id="paper-check"><thead><tr><th rowspan="2">object</th>'
                   '<th colspan="4" class="kind-convex">best convex</th>'
                   '<th colspan="4" class="kind-constriction">best constriction</th>'
                   '<th rowspan="2">constriction holds more</th></tr><tr>'
                   + '<th>candidate</th><th>surface</th><th class="num">index mm</th>'
                   '<th class="num">torque N·m</th>' * 2 + '</tr></thead><tbody>')
        for r in rows:
            cls = {"yes": "yes", "no": "no"}.get(r["verdict"], "na")
            out.append(f'<tr data-object="{_e(r["object"])}"><td>{_e(r["object"])}</td>'
                       f'{_best_cells(r["convex"], "convex")}'
                       f'{_best_cells(r["constriction"], "constriction")}'
                       f'<td class="verdict"><span class="{cls}">{_e(r["verdict"])}</span></td></tr>')
        out.append('</tbody></table></div>')
    out.append('</section>')
    return "".join(out)


def _plan_best(plan, name):
    b = plan.get(name)
    if not isinstance(b, dict):
        return "none"
    return (f'c{_e(b.get("candidate_id"))} #{_e(b.get("rank"))} {_e(b.get("surface"))} '
            f'{_e(_fmt(b.get("stability_index_mm")))} mm')


def _sheets_section(run):
    out = ['<section id="sheets"><h2>Contact sheets</h2>']
    if not run["plans"]:
        out.append('<p class="note">no plans recorded</p>')
    else:
        out.append('<div class="sheets">')
        for plan in run["plans"]:
            obj = _str(plan.get("object"), "?")
            status = _str(plan.get("status"), "UNKNOWN")
            st = ("" if status == "OK" else
                  f' <span class="no">{_e(status)}</span>')
            meta = (f'{_e(plan.get("generated", "-"))} generated, {_e(plan.get("valid", "-"))} '
                    f'valid, {_e(plan.get("triangles", "-"))} triangles, planned in '
                    f'{_e(_fmt(plan.get("plan_s"), 2, " s"))}<br>best convex: '
                    f'{_plan_best(plan, "best_convex")} &nbsp;·&nbsp; best constriction: '
                    f'{_plan_best(plan, "best_constriction")}')
            msg = plan.get("message")
            msg_html = f'<span class="msg">{_e(msg)}</span>' if msg else ""
            out.append(f'<div class="sheet"><h3>{_e(obj)}{st}</h3><div class="meta">{meta}'
                       f'{msg_html}</div>'
                       f'{_image(run["dir"], plan.get("sheet"), f"{obj} contact sheet", "contact sheet")}'
                       '</div>')
        out.append('</div>')
    out.append('</section>')
    return "".join(out)


def _plots_section(run, plots, plot_error):
    out = ['<section id="plots"><h2>Plots</h2>']
    if plot_error:
        out.append(f'<p class="missing">the plots could not be drawn: {_e(plot_error)}</p>')
    out.append('<div class="plots">')
    captions = {
        "index_vs_torque": "Trials with status OK that held: colour = kind, marker = surface, "
                           "label = object.",
        "hold_rate_by_type": "All trials, per surface type; k/n on each bar.",
    }
    for key, fname in PLOT_FILES.items():
        rel = f"plots/{fname}"
        title = (plots or {}).get(key, {}).get("title", "")
        out.append(f'<figure id="plot-{key}">{_image(run["dir"], rel, title or fname, fname)}'
                   f'<figcaption><span class="plot-title">{_e(title)}</span><br>'
                   f'{_e(captions[key])}</figcaption></figure>')
    out.append('</div></section>')
    return "".join(out)


def _not_run_text(run):
    items = [f"{_str(t.get('object'), '?')} ({_str(t.get('selection'), '?')})" for t in run.get("not_run", [])]
    return ("Not run, the plan has no such candidate: " + ", ".join(items) + ".") if items else ""


def _trials_section(run):
    out = ['<section id="trials"><h2>Trials</h2>']
    if _not_run_text(run):
        out.append(f'<p class="note">{_e(_not_run_text(run))}</p>')
    if not run["results"]:
        out.append('<p class="note">no trials</p></section>')
        return "".join(out)
    out += ['<p class="note">In run order. Surface colour = kind: <span class="kind-convex">'
           'convex</span>, <span class="kind-constriction">constriction</span>; a trial that '
           'failed to run (status not OK) has no measurements. Click a picture for the full '
           'size.</p>']
    out.append('<div class="tablewrap"><table id="trials-table" class="full"><thead><tr>'
               '<th>object</th><th>selection</th><th>candidate</th><th>surface</th>'
               '<th class="num">index mm</th><th class="num">grip N</th><th>held</th>'
               '<th class="num">torque N·m</th><th class="num">slip mm / deg</th>'
               '<th>reason</th><th>images</th></tr></thead><tbody>')
    for t in run["results"]:
        if not is_ok(t):
            cls, held = "failed", '<span class="no">failed</span>'
        elif is_held(t):
            cls, held = "held", '<span class="yes">yes</span>'
        else:
            cls, held = "nothold", '<span class="na">no</span>'
        kind = kind_of(t)
        reason = _reason_text(t)
        detail = _str(t.get("failure_message"))
        reason_html = (f'<span class="status dim">{_e(reason)}</span>' if reason == "NONE" else
                       f'<span class="status">{_e(reason)}</span>')
        if detail:
            reason_html += f'<span class="msg">{_e(detail)}</span>'
        images = t.get("images") if isinstance(t.get("images"), dict) else {}
        thumbs = "".join(_image(run["dir"], rel, f"{t.get('object')} {_candidate_text(t)} {phase}",
                                phase, thumb=True) for phase, rel in images.items())
        repeat = t.get("repeat")
        sel = _e(_str(t.get("selection"), "-"))
        if isinstance(repeat, int) and repeat > 0:
            sel += f' <span class="msg" style="display:inline">r{repeat}</span>'
        ran = is_ok(t)  # the measured numbers of a trial that did not run mean nothing
        slip = f'{_fmt(t.get("slip_mm"))} / {_fmt(t.get("slip_deg"), 1)}' if ran else "-"
        grip = _fmt(t.get("grip_force_n"), 1) if ran else "-"
        torque = _fmt(t.get("torque_sustained_nm"), 3) if ran else "-"
        out.append(
            f'<tr class="{cls}" data-key="{_e(t.get("key"))}"><td class="nw">'
            f'{_e(t.get("object", "?"))}</td>'
            f'<td class="nw">{sel}</td><td class="nw">{_e(_candidate_text(t))}</td>'
            f'<td><span class="kind-{_e(kind)}">{_e(surface_of(t))}</span></td>'
            f'<td class="num">{_e(_fmt(t.get("stability_index_mm")))}</td>'
            f'<td class="num">{_e(grip)}</td><td>{held}</td>'
            f'<td class="num">{_e(torque)}</td>'
            f'<td class="num">{_e(slip)}</td><td>{reason_html}</td>'
            f'<td><div class="thumbs">{thumbs or "-"}</div></td></tr>')
    out.append('</tbody></table></div></section>')
    return "".join(out)


def _skipped_section(run):
    out = ['<section id="skipped"><h2>Skipped candidates</h2>',
           '<p class="note">Per object, the candidates passed over while walking down the ranking '
           '(unreachable or colliding in the executor).</p>']
    by_object = skipped_by_object(run)
    with_skips = {obj: entries for obj, entries in by_object.items() if entries}
    if with_skips:
        out.append('<table id="skipped-table"><thead><tr><th>object</th><th>candidate</th>'
                   '<th>reason</th><th>selection</th></tr></thead><tbody>')
        for obj, entries in with_skips.items():
            for i, s in enumerate(entries):
                first = (f'<td rowspan="{len(entries)}">{_e(obj)}</td>' if i == 0 else "")
                out.append(f'<tr>{first}<td>c{_e(s["candidate_id"])}</td><td class="status">'
                           f'{_e(s["reason"])}</td><td>{_e(s["selection"])}</td></tr>')
        out.append('</tbody></table>')
    none = [obj for obj, entries in by_object.items() if not entries]
    if none:
        out.append(f'<p class="note">No skipped candidates: {_e(", ".join(none))}.</p>')
    elif not by_object:
        out.append('<p class="note">no objects</p>')
    out.append('</section>')
    return "".join(out)


def render_html(run, plots=None, plot_error=None):
    """The report page of a loaded run (plots: make_plots' return value)."""
    counts = _counts(run["results"])
    parts = ['<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">',
             '<meta name="viewport" content="width=device-width, initial-scale=1">',
             f'<title>{_e(run["name"])}: quadgrasp report</title><style>{_CSS}</style></head><body>',
             _header(run, counts),
             '<nav><a href="#paper">paper check</a><a href="#sheets">contact sheets</a>'
             '<a href="#plots">plots</a><a href="#trials">trials</a>'
             '<a href="#skipped">skipped candidates</a></nav><main>']
    if run["warnings"]:
        items = "".join(f"<li>{_e(w)}</li>" for w in run["warnings"])
        parts.append(f'<section class="warnings" id="warnings"><h2>Warnings</h2><ul>{items}</ul>'
                     '</section>')
    parts += [_paper_section(run), _sheets_section(run), _plots_section(run, plots, plot_error),
              _trials_section(run), _skipped_section(run)]
    if run["meta"]:
        parts.append('<section id="meta"><details><summary>run.json</summary><pre>'
                     f'{_e(json.dumps(run["meta"], indent=2, default=str))}</pre></details>'
                     '</section>')
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    parts.append(f'</main><footer>written by qgorch.report at {now}</footer></body></html>\n')
    return "".join(parts)


def _write_atomic(path, text):
    tmp = f"{path}.tmp{os.getpid()}"
    try:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_report(run_dir, run=None):
    """Write <run_dir>/plots/*.png and <run_dir>/report.html (atomically). Returns the html path.

    run: an already loaded run (load_run(run_dir)); loaded here when None."""
    run_dir = os.path.abspath(os.fspath(run_dir))
    if run is None:
        run = load_run(run_dir)
    plots, plot_error = None, None
    try:
        plots = make_plots(run, os.path.join(run_dir, "plots"))
    except Exception as e:  # the page still says what it can
        plot_error = f"{type(e).__name__}: {e}"
        _warn(run["warnings"], f"plots: {plot_error}")
    path = os.path.join(run_dir, "report.html")
    _write_atomic(path, render_html(run, plots, plot_error))
    return path


# ---------------------------------------------------------------------------------------------
# Terminal


def summary_table(run):
    """A plain-text table of the trials, with a last line of totals."""
    header = ("object", "selection", "candidate", "surface", "index", "held", "torque", "reason")
    rows = []
    for t in run.get("results", []):
        held = "yes" if is_held(t) else ("no" if is_ok(t) else "failed")
        rows.append((_str(t.get("object"), "?"), _str(t.get("selection"), "-"),
                     _candidate_text(t), surface_of(t), _fmt(t.get("stability_index_mm")),
                     held, _fmt(t.get("torque_sustained_nm"), 3), _reason_text(t)))
    numeric = {4, 6}
    widths = [max([len(header[i])] + [len(r[i]) for r in rows]) for i in range(len(header))]

    def line(cells):
        return "  ".join(c.rjust(widths[i]) if i in numeric else c.ljust(widths[i])
                         for i, c in enumerate(cells)).rstrip()

    out = [line(header), "  ".join("-" * w for w in widths)]
    out += [line(r) for r in rows] if rows else ["(no trials)"]
    c = _counts(run.get("results", []))
    out.append(f"{c['trials']} trial{'' if c['trials'] == 1 else 's'}: {c['held']} held, "
               f"{c['not_held']} not held, {c['failed']} failed (status not OK)")
    if _not_run_text(run):
        out.append(_not_run_text(run))
    return "\n".join(out)


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m qgorch.report",
                                     description="Write RUN_DIR/report.html and print a summary.")
    parser.add_argument("run_dir", metavar="RUN_DIR")
    args = parser.parse_args(argv)
    if not os.path.isdir(args.run_dir):
        print(f"{args.run_dir}: not a run folder (no such directory)", file=sys.stderr)
        return 2
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ReportWarning)
        run = load_run(args.run_dir)
        path = write_report(args.run_dir, run)
    for w in run["warnings"]:
        print(f"warning: {w}", file=sys.stderr)
    print(summary_table(run))
    print(f"report: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
