"""quadgrasp_contact's command line: bad arguments exit 2 with one line saying what was wrong;
`en` gives the closed forms and the reference integral; `fig9` has the properties of the paper's
Fig. 9 (and of our reading of it, docs/method.md); `index` gives the analytic antipodal value."""
import json
import math
import os
import subprocess
from pathlib import Path

import pytest


def run(*args):
    exe = os.environ.get("QG_CONTACT")
    assert exe and Path(exe).exists(), "set QG_CONTACT to the quadgrasp_contact binary (CTest does)"
    return subprocess.run([exe, *map(str, args)], capture_output=True, text=True, timeout=60)


def ok_json(*args):
    r = run(*args)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


ANTI = ["--contact", 0.05, 0, 0, -1, 0, 0, 0.004, "--contact", -0.05, 0, 0, 1, 0, 0, 0.004]
INDEX = ["index", "--mu", 0.5, "--rho", 0.1, "--com", 0, 0, 0]


@pytest.mark.parametrize("args, needle", [
    ([], "a command is required: en, fig9 or index"),
    (["bogus"], "unknown command 'bogus'"),
    (["en"], "en: --model is required"),
    (["en", "--model"], "--model needs a value"),
    (["en", "--model", "cone", "--a", 1, "--b", 1],
     "--model must be paraboloid, cylinder or hyperbolic, got 'cone'"),
    (["en", "--model", "paraboloid", "--a", "x", "--b", 1], "--a wants a number, got 'x'"),
    (["en", "--model", "paraboloid", "--a", -1, "--b", 1], "--a must be positive, got -1"),
    (["en", "--model", "paraboloid", "--a", 1], "en: --b is required"),
    (["en", "--model", "paraboloid", "--a", 1, "--b", 1, "--bogus"], "en: unknown option '--bogus'"),
    (["en", "--model", "cylinder", "--a", 1, "--b", 1, "--pmin-ratio", 0.5],
     "--pmin-ratio applies only to --model hyperbolic"),
    (["en", "--model", "hyperbolic", "--a", 1, "--b", 1, "--pmin-ratio", 1.5],
     "--pmin-ratio must be < 1 (p_min / p_max), got 1.5"),
    (["fig9"], "fig9: --json PATH|- is required"),
    (["fig9", "--json", "/nonexistent-dir/x.json"], "fig9: cannot write '/nonexistent-dir/x.json'"),
    (["index", "--rho", 0.1, "--com", 0, 0, 0, *ANTI], "index: --mu is required"),
    (["index", "--mu", 0.5, "--com", 0, 0, 0, *ANTI], "index: --rho is required"),
    (["index", "--mu", 0.5, "--rho", 0.1, *ANTI], "index: --com X Y Z is required"),
    ([*INDEX], "index: at least one --contact is required"),
    ([*INDEX, "--contact", 0, 0, 0, 1, 0, 0], "--contact needs 7 numbers, got 6"),
    (["index", "--mu", -0.5, "--rho", 0.1, "--com", 0, 0, 0, *ANTI],
     "mu (friction) must be >= 0 and finite, got -0.5"),
    (["index", "--mu", 0.5, "--rho", 0, "--com", 0, 0, 0, *ANTI],
     "rho must be > 0 and finite, got 0"),
    ([*INDEX, "--contact", 0.05, 0, 0, -2, 0, 0, 0.004],
     "contacts[0].normal must be a unit vector, got (-2, 0, 0) (norm 2)"),
    ([*INDEX, *ANTI[:8], "--contact", -0.05, 0, 0, 1, 0, 0, -0.01],
     "contacts[1].e_n must be >= 0 and finite, got -0.01"),
])
def test_bad_arguments_exit_2_with_one_line(args, needle):
    r = run(*args)
    assert r.returncode == 2, r
    assert needle in r.stderr
    assert r.stderr.count("\n") == 1 and r.stdout == ""


def test_en_paraboloid_cylinder_hyperbolic():
    circle = ok_json("en", "--model", "paraboloid", "--a", 0.01, "--b", 0.01)
    assert circle["exact"] == pytest.approx(8 * 0.01 / 15, rel=1e-8)
    assert circle["closed_form"] == pytest.approx(circle["exact"], rel=1e-8)
    assert circle["reference"]["e_n"] == pytest.approx(circle["exact"], rel=1e-8)
    ell = ok_json("en", "--model", "paraboloid", "--a", 2, "--b", 1)
    assert ell["reference"]["e_n"] == pytest.approx(ell["exact"], rel=1e-8)
    assert 0.003 < ell["closed_form"] / ell["exact"] - 1 < 0.009  # eq. (10) approximates
    cyl = ok_json("en", "--model", "cylinder", "--a", 1, "--b", 3)
    assert cyl["closed_form"] == pytest.approx(cyl["reference"]["e_n"], rel=1e-8)
    assert cyl["reference"]["area"] == pytest.approx(12, rel=1e-8)
    cc1 = ok_json("en", "--model", "hyperbolic", "--a", 1, "--b", 2)
    assert cc1["pmin_ratio"] == 0.5 and cc1["contact_condition"] == "CC1"
    assert cc1["closed_form"] is None and cc1["reference"]["regions"] == 1
    cc2 = ok_json("en", "--model", "hyperbolic", "--a", 1, "--b", 2, "--pmin-ratio", -0.5)
    assert cc2["contact_condition"] == "CC2" and cc2["reference"]["regions"] == 2
    a1, a2 = cc2["reference"]["region_areas"]
    assert a1 == pytest.approx(a2, rel=1e-8)


def test_fig9_properties():
    data = ok_json("fig9", "--json", "-")
    fa, fb = data["fig9a"], data["fig9b"]
    assert fa["a"] == 0.01 and fa["pmin_ratio"] == 0.5
    for i, b in enumerate(fa["b"]):
        par, cyl, hyp = fa["paraboloid_exact"][i], fa["cylinder_eq12"][i], fa["hyperbolic_reference"][i]
        assert fa["cylinder_reference"][i] == pytest.approx(cyl, rel=1e-8)
        assert fa["paraboloid_reference"][i] == pytest.approx(par, rel=1e-8)
        assert par < cyl
        # The crossover is at b = 0.716 a, derived by an independent quadrature in contact_test
        # (Fig9.TheCrossoverIsDerivedByAnIndependentQuadrature); 0.70 a and 0.75 a bracket it.
        if b >= 0.0075:
            assert cyl < hyp, b  # the hyperbolic paraboloid is the highest for long contacts
        if b <= 0.007:
            assert hyp < cyl, b  # ... but not for short ones (narrower waist)
    assert [e["a"] * e["b"] for e in fb] == pytest.approx([1.0] * 4, rel=1e-8)
    assert fb[0]["exact"] == pytest.approx(8 / 15, rel=1e-8)
    assert fb[0]["ciocarlie"] == pytest.approx(fb[0]["exact"], rel=1e-8)
    assert fb[0]["eq10"] == pytest.approx(fb[0]["exact"], rel=1e-8)
    gaps = [e["exact"] - e["ciocarlie"] for e in fb]
    assert all(g2 > g1 for g1, g2 in zip(gaps, gaps[1:]))  # Ciocarlie falls further below


def test_index_antipodal_value():
    out = ok_json(*INDEX, *ANTI)
    t = 0.5 * 0.004 / 0.1
    assert out["force_closure"] is True
    assert out["Q"] == pytest.approx(2 * 0.5 * 0.004 / math.sqrt(1 + t * t), rel=1e-8)
    assert out["mu_sum_e_n"] == pytest.approx(0.004, rel=1e-8)
    assert len(out["direction"]) == 6
    hard = ok_json(*INDEX, *[x if i not in (7, 15) else 0 for i, x in enumerate(ANTI)])
    assert hard["force_closure"] is False and hard["Q"] == 0
