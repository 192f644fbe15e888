"""The run report (orchestrator/qgorch/report.py) on synthetic run folders: no bus, no daemons.

The run folder and its records follow docs/orchestrator.md: run.json, plans.jsonl, results.jsonl
and images/ (small real PNGs). Checked: load_run (and a results.jsonl whose last line a killed run
left truncated), report.html's links and images all resolve, the Spearman rho in the plot title is
scipy's, the paper-check verdicts, escaping, missing pictures, the empty and one-trial runs, the
terminal summary and `python -m qgorch.report`, and a headless Chromium screenshot of the page.
"""
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import urllib.parse
import warnings
from html.parser import HTMLParser

import numpy as np
import pytest
from PIL import Image, ImageDraw
from scipy import stats

from qgorch import report

CHROMIUM = "/usr/bin/chromium"
PHASES = ("APPROACH", "LIFT", "HOLD", "DONE")


# ---------------------------------------------------------------------------------------------
# A synthetic run folder


def _png(path, size, colour, label=""):
    """A small real picture: a gradient, an ellipse and a label."""
    w, h = size
    y, x = np.mgrid[0:h, 0:w]
    rgb = np.stack([colour[0] * (0.55 + 0.45 * x / w), colour[1] * (0.55 + 0.45 * y / h),
                    colour[2] * (0.7 + 0.3 * (x + y) / (w + h))], axis=-1)
    img = Image.fromarray(rgb.astype(np.uint8))
    d = ImageDraw.Draw(img)
    d.ellipse((w * 0.3, h * 0.2, w * 0.7, h * 0.85), fill=(230, 230, 235), outline=(40, 40, 40))
    if label:
        d.text((4, 4), label, fill=(0, 0, 0))
    os.makedirs(os.path.dirname(path), exist_ok=True)
    img.save(path)


KIND = {"ellipsoid": "convex", "cylinder": "convex", "hyperboloid": "constriction",
        "two_surface": "constriction"}


def _trial(obj, selection, cid, rank, surface, index, *, held=True, torque=0.0, status="OK",
           reason="NONE", failure_message="", repeat=0, skipped=(), phases=PHASES,
           finished="2026-12-15T02:31:07Z"):
    """One results.jsonl record with every field of docs/orchestrator.md."""
    sel_key = selection.replace(" ", "-")
    ok = status == "OK"
    return {
        "key": f"{obj}/{sel_key}/c{cid}/r{repeat}",
        "object": obj, "selection": selection, "repeat": repeat, "seed": 1 + repeat,
        "candidate_id": cid, "rank": rank, "surface": surface, "kind": KIND[surface],
        "stability_index_mm": index, "mu_sum_e_n_mm": round(index * 0.3, 3),
        "contact_area_cm2": [0.5, 0.5], "e_n_mm": [2.0, 2.1], "grip_force_limit_n": 0,
        "mass_kg": 0.268,
        "status": status,
        "held": bool(held and ok), "dropped": not (held and ok) and ok,
        "torque_sustained_nm": torque if (held and ok) else 0.0,
        "slip_mm": 0.17 if ok else 0.0, "slip_deg": 5.03 if ok else 0.0,
        "grip_force_n": 41.0 if ok else 0.0, "contact_count": 8 if ok else 0,
        "reason": reason, "failure_message": failure_message,
        "phase_reached": "DONE" if (held and ok) else "FAILED",
        "sim_time_s": 6.26, "wall_time_s": 0.25,
        "images": {p: f"images/{obj}_c{cid}_r{repeat}_{p}.png" for p in phases},
        "executor": "sim-host-123", "attempt": 1 if status != "ORCHESTRATOR_EXECUTOR_LOST" else 2,
        "skipped": [{"candidate_id": c, "reason": r} for c, r in skipped],
        "finished": finished,
    }


def _plan(obj, best_convex, best_constriction, status="OK"):
    def best(b):
        if b is None:
            return None
        cid, rank, surface, index = b
        return {"candidate_id": cid, "rank": rank, "surface": surface, "stability_index_mm": index}

    return {"object": obj, "status": status, "message": f"{obj}: planned", "plan_s": 0.61,
            "triangles": 11136, "generated": 96, "valid": 46,
            "sheet": f"images/{obj}_sheet.png",
            "best_convex": best(best_convex), "best_constriction": best(best_constriction)}


LOST_MESSAGE = "executor sim-host-123 died during the trial: <no heartbeat> & restarted"

# Expected paper-check verdicts of the synthetic run (cup has only convex trials: not compared).
EXPECTED_VERDICTS = {"tokkuri": "yes", "vase": "no", "bottle": "n/a", "mug": "no", "jar": "yes"}


def synthetic_records():
    plans = [
        _plan("tokkuri", (45, 1, "ellipsoid", 6.96), (65, 21, "hyperboloid", 5.95)),
        _plan("vase", (3, 1, "cylinder", 4.1), (7, 2, "two_surface", 3.2)),
        _plan("bottle", (1, 1, "ellipsoid", 5.5), (5, 3, "hyperboloid", 2.5)),
        _plan("cup", (2, 1, "ellipsoid", 3.3), None),
        _plan("mug", (11, 1, "cylinder", 5.0), (14, 2, "hyperboloid", 4.4)),
        _plan("jar", (21, 1, "ellipsoid", 6.0), (24, 2, "two_surface", 7.5)),
    ]
    results = [
        # tokkuri: the constriction holds more than the best convex -> yes
        _trial("tokkuri", "best convex", 45, 1, "ellipsoid", 6.96, torque=0.20),
        _trial("tokkuri", "best constriction", 65, 21, "hyperboloid", 5.95, torque=0.273),
        _trial("tokkuri", "top 3", 12, 2, "cylinder", 6.10, held=False, reason="DROPPED_LIFT",
               failure_message="object lost while lifting"),
        _trial("tokkuri", "best convex", 45, 1, "ellipsoid", 6.96, torque=0.18, repeat=1),
        # vase: the convex holds more -> no; one constriction candidate skipped on the way
        _trial("vase", "best convex", 3, 1, "cylinder", 4.1, torque=0.5),
        _trial("vase", "best constriction", 7, 2, "two_surface", 3.2, torque=0.3,
               skipped=[(9, "UNREACHABLE")]),
        # bottle: the convex trial was lost with its executor -> n/a
        _trial("bottle", "best convex", 1, 1, "ellipsoid", 5.5, held=False,
               status="ORCHESTRATOR_EXECUTOR_LOST", reason="ERROR",
               failure_message=LOST_MESSAGE, phases=("APPROACH",)),
        _trial("bottle", "best constriction", 5, 3, "hyperboloid", 2.5, torque=0.1),
        # cup: only convex; its best convex was unreachable (after two skipped candidates)
        _trial("cup", "best convex", 2, 3, "ellipsoid", 3.3, held=False, reason="UNREACHABLE",
               failure_message="no IK solution to the pre-grasp pose", phases=("FAILED",),
               skipped=[(4, "UNREACHABLE"), (6, "COLLISION")]),
        # mug: a tie -> no (the constriction does not hold *more*)
        _trial("mug", "best convex", 11, 1, "cylinder", 5.0, torque=0.15),
        _trial("mug", "best constriction", 14, 2, "hyperboloid", 4.4, torque=0.15),
        # jar: the convex grasp ran and did not hold (sustained 0) -> yes
        _trial("jar", "best convex", 21, 1, "ellipsoid", 6.0, held=False, reason="NO_CONTACT",
               failure_message="fingers closed without gripping"),
        _trial("jar", "best constriction", 24, 2, "two_surface", 7.5, torque=0.4,
               finished="2026-12-15T02:40:00Z"),
    ]
    return plans, results


def write_run(run_dir, plans, results, meta=True, images=True):
    os.makedirs(run_dir, exist_ok=True)
    if meta:
        with open(os.path.join(run_dir, "run.json"), "w") as f:
            json.dump({"name": "demo", "started": "2026-12-15T02:30:00Z",
                       "command": ["quadgrasp", "run", "demo.yaml", "--out", "out"],
                       "versions": {"qgorch": "0.1.0", "planner": "0.3.0"},
                       "bus_url": "udpm://239.255.76.67:7667?ttl=0",
                       "processes": [{"name": "planner", "pid": 101}, {"name": "sim", "pid": 102}]},
                      f)
    with open(os.path.join(run_dir, "plans.jsonl"), "w") as f:
        for p in plans:
            f.write(json.dumps(p) + "\n")
    with open(os.path.join(run_dir, "results.jsonl"), "w") as f:
        for r in results:
            f.write(json.dumps(r) + "\n")
    if images:
        palette = [(90, 140, 220), (230, 150, 60), (90, 190, 120), (200, 90, 160), (140, 140, 200)]
        for i, p in enumerate(plans):
            _png(os.path.join(run_dir, p["sheet"]), (360, 220), palette[i % len(palette)],
                 f"{p['object']} contact sheet")
        for i, r in enumerate(results):
            for phase, rel in r["images"].items():
                _png(os.path.join(run_dir, rel), (96, 72), palette[i % len(palette)], phase[:4])
    return str(run_dir)


@pytest.fixture
def run_dir(tmp_path):
    plans, results = synthetic_records()
    return write_run(tmp_path / "demo-20261215T023000Z", plans, results)


# ---------------------------------------------------------------------------------------------
# Reading the page


class Page(HTMLParser):
    """Every tag with its attributes, and the text of elements with the classes we look for."""

    CAPTURE = ("verdict", "plot-title")

    def __init__(self, text):
        super().__init__(convert_charrefs=True)
        self.tags = []
        self.texts = {c: [] for c in self.CAPTURE}
        self.verdicts = {}
        self._row_object = None
        self._cap = None  # [class, tag, depth, parts]
        self.feed(text)
        self.close()

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.append((tag, a))
        if tag == "tr":
            self._row_object = a.get("data-object")
        if self._cap is not None:
            if tag == self._cap[1]:
                self._cap[2] += 1
            return
        classes = (a.get("class") or "").split()
        for c in self.CAPTURE:
            if c in classes:
                self._cap = [c, tag, 1, []]

    def handle_endtag(self, tag):
        if self._cap is not None and tag == self._cap[1]:
            self._cap[2] -= 1
            if self._cap[2] == 0:
                cls, text = self._cap[0], "".join(self._cap[3]).strip()
                self.texts[cls].append(text)
                if cls == "verdict":
                    self.verdicts[self._row_object] = text
                self._cap = None

    def handle_data(self, data):
        if self._cap is not None:
            self._cap[3].append(data)

    def refs(self):
        """(tag, attribute, url) of every img src and a href."""
        out = []
        for tag, a in self.tags:
            if tag == "img" and "src" in a:
                out.append((tag, "src", a["src"]))
            if tag == "a" and "href" in a:
                out.append((tag, "href", a["href"]))
        return out


def local_path(run_dir, url):
    """The file a page link points to, or None for an in-page anchor."""
    if url.startswith("#"):
        return None
    parsed = urllib.parse.urlparse(url)
    assert parsed.scheme in ("", "file"), f"link leaves the machine (no network): {url}"
    path = urllib.parse.unquote(parsed.path)
    return path if os.path.isabs(path) else os.path.join(run_dir, path)


def read_page(run_dir):
    with open(os.path.join(run_dir, "report.html"), encoding="utf-8") as f:
        text = f.read()
    return text, Page(text)


# ---------------------------------------------------------------------------------------------
# Tests


def test_load_run(run_dir):
    plans, results = synthetic_records()
    with warnings.catch_warnings():
        warnings.simplefilter("error", report.ReportWarning)  # a clean run warns of nothing
        run = report.load_run(run_dir)
    assert run["warnings"] == []
    assert run["name"] == "demo"
    assert run["meta"]["started"] == "2026-12-15T02:30:00Z"
    assert run["plans"] == plans
    assert run["results"] == results
    assert [r["key"] for r in run["results"]] == [r["key"] for r in results]
    json.dumps(run)  # plain data
    # run.json may be missing: the folder's name stands in
    os.unlink(os.path.join(run_dir, "run.json"))
    run = report.load_run(run_dir)
    assert run["meta"] == {} and run["name"] == os.path.basename(run_dir)
    assert len(run["results"]) == len(results)


def test_truncated_last_line(run_dir):
    _, results = synthetic_records()
    path = os.path.join(run_dir, "results.jsonl")
    extra = _trial("jar", "top 3", 30, 3, "cylinder", 2.0, torque=0.05)
    with open(path, "a") as f:  # the run was killed while writing this record
        f.write(json.dumps(extra)[:57])
    with pytest.warns(report.ReportWarning, match="truncated last line"):
        run = report.load_run(run_dir)
    assert len(run["results"]) == len(results)
    assert run["results"][-1]["key"] == results[-1]["key"]
    assert any("results.jsonl:14" in w for w in run["warnings"]), run["warnings"]
    # the report still renders, and says what it skipped
    with pytest.warns(report.ReportWarning):
        report.write_report(run_dir)
    text, _ = read_page(run_dir)
    assert "truncated last line" in text
    # a plans.jsonl cut inside its last record, and a garbage line in the middle of results
    with open(os.path.join(run_dir, "plans.jsonl"), "a") as f:
        f.write('{"object": "late", "status": "O')
    lines = open(path).read().split("\n")
    lines.insert(3, "\x00\x00garbage")
    open(path, "w").write("\n".join(lines))
    with pytest.warns(report.ReportWarning):
        run = report.load_run(run_dir)
    assert len(run["plans"]) == 6 and len(run["results"]) == len(results)


def test_write_report_links_exist(run_dir):
    path = report.write_report(run_dir)
    assert path == os.path.join(run_dir, "report.html")
    assert not [n for n in os.listdir(run_dir) if ".tmp" in n]  # atomic write left no temp file
    text, page = read_page(run_dir)
    assert text.startswith("<!DOCTYPE html>")
    refs = page.refs()
    assert refs
    for tag, attr, url in refs:
        target = local_path(run_dir, url)
        if target is not None:
            assert os.path.isfile(target), f"<{tag} {attr}={url!r}>: {target} does not exist"
    # self-contained: no scripts, style sheets or fonts from elsewhere
    for tag, a in page.tags:
        assert tag not in ("script", "link", "iframe"), (tag, a)
    assert "http://" not in text and "https://" not in text and "@import" not in text
    assert "missing" not in re.sub(r"<style>.*?</style>", "", text, flags=re.S)
    srcs = {urllib.parse.unquote(url) for tag, attr, url in refs if tag == "img"}
    plans, results = synthetic_records()
    wanted = {p["sheet"] for p in plans} | {rel for r in results for rel in r["images"].values()}
    wanted |= {"plots/index_vs_torque.png", "plots/hold_rate_by_type.png"}
    assert wanted <= srcs, wanted - srcs
    for name in ("index_vs_torque.png", "hold_rate_by_type.png"):
        with Image.open(os.path.join(run_dir, "plots", name)) as im:
            assert im.format == "PNG" and im.width > 300 and im.height > 200
    # header counts: 13 trials, 9 held, 3 not held, 1 failed
    counts = re.search(r'id="counts">(.*?)</div>', text).group(1)
    assert re.findall(r"<b>(\d+)</b>", counts)[:4] == ["13", "9", "3", "1"]
    # every trial has a row; the lost trial says its status and escaped message
    assert len([1 for tag, a in page.tags if tag == "tr" and "data-key" in a]) == len(results)
    assert "ORCHESTRATOR_EXECUTOR_LOST" in text
    assert "&lt;no heartbeat&gt; &amp; restarted" in text and "<no heartbeat>" not in text
    # the skipped candidates, per object
    skipped = text[text.index('id="skipped"'):]
    assert re.search(r'<td rowspan="1">vase</td><td>c9</td><td[^>]*>UNREACHABLE</td>', skipped)
    assert re.search(r'<td rowspan="2">cup</td><td>c4</td><td[^>]*>UNREACHABLE</td>'
                     r'<td>best convex</td></tr><tr><td>c6</td><td[^>]*>COLLISION</td>', skipped)
    assert "No skipped candidates: tokkuri, bottle, mug, jar." in skipped


def _held_points(results):
    pts = [(r["stability_index_mm"], r["torque_sustained_nm"]) for r in results
           if r["status"] == "OK" and r["held"]]
    return [p[0] for p in pts], [p[1] for p in pts]


def test_spearman_in_title(run_dir):
    _, results = synthetic_records()
    x, y = _held_points(results)
    assert len(x) == 9
    expected = stats.spearmanr(x, y)[0]
    report.write_report(run_dir)
    # the title drawn into the PNG (its Title text chunk) ...
    with Image.open(os.path.join(run_dir, "plots", "index_vs_torque.png")) as im:
        title = im.text["Title"]
    m = re.search(r"rho = (-?\d+\.\d+), n = (\d+)", title)
    assert m, title
    assert abs(float(m.group(1)) - expected) < 5e-4, (title, expected)
    assert int(m.group(2)) == 9
    # ... is the one make_plots returns and the page shows
    plots = report.make_plots(report.load_run(run_dir), os.path.join(run_dir, "plots"))
    assert plots["index_vs_torque"]["title"] == title
    assert plots["index_vs_torque"]["rho"] == pytest.approx(expected, abs=1e-12)
    _, page = read_page(run_dir)
    assert title in page.texts["plot-title"]
    assert plots["hold_rate_by_type"]["rates"] == {
        "ellipsoid": (2, 5), "cylinder": (2, 3), "hyperboloid": (3, 3), "two_surface": (2, 2)}
    # fewer than 3 points: no correlation
    few = [r for r in results if r["object"] == "tokkuri"][:2]
    t = report.make_plots({"results": few}, os.path.join(run_dir, "few"))["index_vs_torque"]
    assert t["rho"] is None and "n < 3: no correlation" in t["title"]


def test_paper_check_verdicts(run_dir):
    report.write_report(run_dir)
    _, page = read_page(run_dir)
    assert page.verdicts == EXPECTED_VERDICTS
    rows = report.paper_check(report.load_run(run_dir))
    assert {r["object"]: r["verdict"] for r in rows} == EXPECTED_VERDICTS
    tokkuri = next(r for r in rows if r["object"] == "tokkuri")
    assert tokkuri["convex"]["trial"]["candidate_id"] == 45
    assert tokkuri["convex"]["torque"] == pytest.approx(0.20)  # the better of the two repeats
    assert tokkuri["constriction"]["torque"] == pytest.approx(0.273)
    jar = next(r for r in rows if r["object"] == "jar")
    assert jar["convex"]["trial"] is None and jar["convex"]["torque"] == 0.0


def test_missing_images_do_not_break(run_dir):
    os.unlink(os.path.join(run_dir, "images", "vase_sheet.png"))
    os.unlink(os.path.join(run_dir, "images", "tokkuri_c65_r0_HOLD.png"))
    report.write_report(run_dir)
    text, page = read_page(run_dir)
    for tag, attr, url in page.refs():
        target = local_path(run_dir, url)
        if target is not None:
            assert os.path.isfile(target), url
    assert "missing: contact sheet (images/vase_sheet.png)" in text
    assert "missing: HOLD (images/tokkuri_c65_r0_HOLD.png)" in text


def test_empty_run_renders(tmp_path):
    empty = str(tmp_path / "empty")
    os.makedirs(empty)
    run = report.load_run(empty)
    assert run["plans"] == [] and run["results"] == [] and run["meta"] == {}
    plots = report.make_plots(run, os.path.join(empty, "plots"))
    assert "n < 3: no correlation" in plots["index_vs_torque"]["title"]
    report.write_report(empty)
    text, page = read_page(empty)
    assert "no trials" in text
    for tag, attr, url in page.refs():
        target = local_path(empty, url)
        if target is not None:
            assert os.path.isfile(target), url
    for name in ("index_vs_torque.png", "hold_rate_by_type.png"):
        with Image.open(os.path.join(empty, "plots", name)) as im:
            assert im.format == "PNG"
            assert len(im.convert("RGB").getcolors(1 << 24)) > 2  # "no trials" is drawn
    table = report.summary_table(run)
    assert "(no trials)" in table and table.splitlines()[-1].startswith("0 trials")
    # empty files, as a run stopped before its first trial leaves them
    open(os.path.join(empty, "plans.jsonl"), "w").close()
    open(os.path.join(empty, "results.jsonl"), "w").close()
    os.remove(os.path.join(empty, "report.html"))
    report.write_report(empty)
    text, _ = read_page(empty)
    assert "no trials" in text
    assert "(no trials)" in report.summary_table(report.load_run(empty))


def test_one_trial_run(tmp_path):
    plans, results = synthetic_records()
    one = write_run(tmp_path / "one", plans[:1], results[1:2])
    report.write_report(one)
    with Image.open(os.path.join(one, "plots", "index_vs_torque.png")) as im:
        assert "n < 3: no correlation" in im.text["Title"]
    _, page = read_page(one)
    assert page.verdicts == {}  # one kind only: nothing to compare
    assert report.hold_rates(report.load_run(one)) == {"hyperboloid": (1, 1)}


def test_summary_table_and_cli(run_dir):
    run = report.load_run(run_dir)
    table = report.summary_table(run)
    lines = table.splitlines()
    assert lines[0].split() == ["object", "selection", "candidate", "surface", "index", "held",
                                "torque", "reason"]
    assert len(lines) == 2 + 13 + 1
    assert lines[-1] == "13 trials: 9 held, 3 not held, 1 failed (status not OK)"
    lost = next(line for line in lines if line.startswith("bottle") and "c1 " in line)
    assert "failed" in lost and "ORCHESTRATOR_EXECUTOR_LOST" in lost
    assert "UNREACHABLE" in next(line for line in lines if line.startswith("cup"))
    assert not os.path.exists(os.path.join(run_dir, "report.html"))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [os.path.dirname(os.path.dirname(report.__file__))] + sys.path), MPLBACKEND="Agg")
    proc = subprocess.run([sys.executable, "-m", "qgorch.report", run_dir], env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert table in proc.stdout
    assert os.path.isfile(os.path.join(run_dir, "report.html"))
    proc = subprocess.run([sys.executable, "-m", "qgorch.report", os.path.join(run_dir, "nope")],
                          env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "not a run folder" in proc.stderr


def test_chromium_screenshot(run_dir, tmp_path):
    assert os.access(CHROMIUM, os.X_OK), (
        f"{CHROMIUM} is not installed: run scripts/setup (it installs Debian's chromium package) "
        "to take the report's screenshot")
    html_path = report.write_report(run_dir)
    shot = str(tmp_path / "shot.png")
    profile = str(tmp_path / "chromium-profile")
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
           "--no-first-run", "--disable-background-networking", "--disable-component-update",
           "--disable-sync", "--hide-scrollbars", f"--user-data-dir={profile}",
           f"--screenshot={shot}", "--window-size=1280,2000", "file://" + html_path]
    env = dict(os.environ, HOME=str(tmp_path))
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env,
                            start_new_session=True)
    try:
        out, _ = proc.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, _ = proc.communicate()
        pytest.fail(f"chromium did not finish in 120 s:\n{out.decode(errors='replace')[-3000:]}")
    finally:
        try:  # chromium's helper processes, if any outlived it (only the group started here)
            os.killpg(proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
    log = out.decode(errors="replace")[-3000:]
    assert os.path.isfile(shot), f"no screenshot (exit {proc.returncode}):\n{log}"
    with Image.open(shot) as im:
        assert im.size == (1280, 2000), im.size
        colours = im.convert("RGB").getcolors(1 << 24)
    assert len(colours) > 500, f"the screenshot looks blank: {len(colours)} colours"
    shutil.copy(shot, os.path.join(run_dir, "screenshot.png"))
