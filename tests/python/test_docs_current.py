"""The tables the scripts write into docs/ state what the current code does (CTest docs_current;
issue 16, items 4 and 7): docs/planning.md (scripts/plan_table.py: the nine bundled objects, the
search and the paper's patterns, and the paper's claim object by object: where the constriction
grasp outranks the convex one and where it does not) and docs/real_objects.md
(scripts/real_table.py --no-images: the 27 real meshes, their expectations, the known gaps) and
docs/sim.md (scripts/sim_table.py: the simulated trials of the bundled objects' best convex and
constriction grasps, and what they say about the paper's claim) are
regenerated from the build and compared with the committed pages, plan times aside. A change
that moves a claim (an object that stops, or starts, ranking its constriction grasp first) fails
here until the page is regenerated, so the docs never state an outcome the code no longer has.
"""
import difflib
import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(os.environ.get("QG_SOURCE_DIR", Path(__file__).resolve().parents[2]))
BUILD = Path(os.environ.get("QG_BUILD_DIR", ROOT / "build"))


def normalised(text):
    """Plan times are measurements, not outcomes: '191 ms' and a table's trailing time column go;
    so do the picture links (--no-images leaves the pictures alone) and blank lines."""
    out = []
    for line in text.splitlines():
        if not line.strip() or re.match(r"!\[.*contact sheet\]\(images/", line):
            continue
        line = re.sub(r"\b\d+(\.\d+)? ms\b", "<t> ms", line)
        line = re.sub(r"^Generated in \d+ s\.$", "Generated in <t> s.", line)
        if line.startswith("Plan time (ms)"):
            line = "Plan time (ms): <t>"
        if line.startswith("|") and re.search(r"\| \d+ \|$", line):
            line = re.sub(r"\| \d+ \|$", "| <t> |", line)
        out.append(line)
    return out


def check(script, page, tmp_path, *extra, tool=("--plan", "plugin/tools/quadgrasp_plan")):
    out = tmp_path / page.name
    p = subprocess.run([sys.executable, str(ROOT / "scripts" / script), tool[0], str(BUILD / tool[1]),
                        "--out", str(out), *extra],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stdout + p.stderr
    want, got = normalised(page.read_text()), normalised(out.read_text())
    diff = list(difflib.unified_diff(want, got, f"{page} (committed)", f"{page.name} (this build)", lineterm=""))
    assert not diff, (f"{page.relative_to(ROOT)} is out of date: run scripts/{script}; the differences:\n" +
                      "\n".join(diff[:60]))


def test_planning_page_states_what_the_planner_does(tmp_path):
    check("plan_table.py", ROOT / "docs" / "planning.md", tmp_path)


def test_real_objects_page_states_what_the_planner_does(tmp_path):
    check("real_table.py", ROOT / "docs" / "real_objects.md", tmp_path, "--no-images")


def test_sim_page_states_what_the_simulator_does(tmp_path):
    # The simulator is deterministic (sim/README.md): the same build gives the same trials.
    check("sim_table.py", ROOT / "docs" / "sim.md", tmp_path, tool=("--trial", "sim/quadgrasp_sim_trial"))
