"""The trial-script loader on hostile text (CTest script_fuzz; issue 17 item 7): every YAML or
type problem becomes `file:line: field: what` (ScriptError), never a traceback: the cases found by
an outside prober, and 1000 byte- and token-mutated copies of the bundled demo script."""
import os
import random
import sys

import pytest

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(REPO, "orchestrator"))

from qgorch.script import ScriptError, load_script  # noqa: E402

DEMO = os.path.join(REPO, "orchestrator", "qgorch", "data", "demo.yaml")

CASES = {
    "empty item": "name: a\nobjects:\n  -",
    "list as a kind": "name: a\nselect: [{best: [convex]}]\nobjects:\n  - mesh: duck\n",
    "list in types": "name: a\nselect: [{top: 2, types: [[any]]}]\nobjects:\n  - mesh: duck\n",
    "bad float": "name: a\nobjects:\n  - mesh: duck\n    scale: !!float x\n",
    "recursive alias": "name: a\nobjects: &a [*a]\n",
    "alias bomb": "a: &a [x, x, x, x, x, x, x, x, x, x]\nb: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a, *a]\n"
                  "c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b, *b]\nd: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c, *c]\n"
                  "e: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d, *d]\nf: [*e, *e, *e, *e, *e, *e, *e, *e, *e, *e]\n",
    "deep brackets": "[" * 3000 + "]" * 3000,
    "python tag": "name: !!python/object:os.system x\nobjects:\n  - mesh: duck\n",
    "list as candidates": "name: a\nplanner: {candidates: [search]}\nobjects:\n  - mesh: duck\n",
    "list as units": "name: a\nobjects:\n  - mesh: duck\n    units: [m]\n",
    "mapping as up": "name: a\nobjects:\n  - mesh: duck\n    up: {y: 1}\n",
    "binary junk": "\x00\xff\xfe name: \x07",
}


@pytest.mark.parametrize("text", list(CASES.values()), ids=list(CASES))
def test_hostile_scripts_are_script_errors(tmp_path, text):
    p = tmp_path / "s.yaml"
    p.write_bytes(text.encode("utf-8"))
    with pytest.raises(ScriptError) as e:
        load_script(str(p))
    for problem in e.value.problems:
        assert problem.startswith("s.yaml"), problem  # file[:line]: field: what


def test_mutated_demo_scripts_load_or_say_why(tmp_path):
    base = open(DEMO, encoding="utf-8").read()
    tokens = ["[", "]", "{", "}", ":", "- ", "&a ", "*a", "!!float ", "!!python/name:os.system ", "\n  ", "'",
              '"', "1e999", "-1", "[[any]]", "{best: [x]}", "~", "null", "true"]
    rng = random.Random(17)
    outcomes = {"loaded": 0, "ScriptError": 0}
    for k in range(1000):
        t = list(base)
        for _ in range(rng.randrange(1, 6)):
            i = rng.randrange(len(t))
            if rng.random() < 0.5:
                t[i:i + rng.randrange(0, 4)] = [rng.choice(tokens)]
            else:
                t[i] = chr(rng.randrange(1, 128))
        p = tmp_path / f"m{k}.yaml"
        p.write_text("".join(t), encoding="utf-8")
        try:
            load_script(str(p))
            outcomes["loaded"] += 1
        except ScriptError as e:
            assert all(x.startswith(f"m{k}.yaml") for x in e.problems), e.problems
            outcomes["ScriptError"] += 1
    print(f"1000 mutated demo scripts: {outcomes}")
    assert outcomes["ScriptError"] > 100
