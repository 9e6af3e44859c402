"""Fuzzy inference: simpful's Sugeno inference, hand-computed cases, the compiled core, rule files."""

from __future__ import annotations

import contextlib
import io
import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from armtune.control.fuzzy import (
    DEFAULT_SIGMA,
    FuzzySystem,
    GaussianSets,
    crossing_sigma,
    default_sets,
    schedule_factors,
)
from armtune.control.rules import SchedulerRules, available_rules
from armtune.errors import FuzzyError

sf = pytest.importorskip("simpful")


def simpful_system(system: FuzzySystem):
    """The same rule base in simpful: Gaussian sets, product AND, crisp (zero-order Sugeno) outputs."""
    with contextlib.redirect_stdout(io.StringIO()):
        fs = sf.FuzzySystem(operators=["AND_PRODUCT"], show_banner=False, verbose=False)
        for name, sets in zip(system.input_names, system.inputs, strict=True):
            terms = [
                sf.GaussianFuzzySet(mu=float(c), sigma=float(s), term=lab)
                for c, s, lab in zip(sets.centers, sets.sigma, sets.labels, strict=True)
            ]
            fs.add_linguistic_variable(
                name, sf.LinguisticVariable(terms, concept=name, universe_of_discourse=list(sets.universe))
            )
        rules = []
        for idx in itertools.product(*(range(s.m) for s in system.inputs)):
            ant = " AND ".join(
                f"({nm} IS {s.labels[i]})"
                for nm, s, i in zip(system.input_names, system.inputs, idx, strict=True)
            )
            for o, out in enumerate(system.output_names):
                term = f"{out}_" + "_".join(map(str, idx))
                fs.set_crisp_output_value(term, float(system.rules[(o, *idx)]))
                rules.append(f"IF {ant} THEN ({out} IS {term})")
        fs.add_rules(rules, verbose=False)
    return fs


def simpful_eval(fs, system: FuzzySystem, u: np.ndarray) -> np.ndarray:
    with contextlib.redirect_stdout(io.StringIO()):
        for name, value in zip(system.input_names, u, strict=True):
            fs.set_variable(name, float(value))
        out = fs.Sugeno_inference(list(system.output_names))
    return np.array([out[o] for o in system.output_names])


# --- membership functions -------------------------------------------------------------------
def test_default_sets_are_the_papers_five_crossing_at_half():
    s = default_sets()
    assert s.labels == ("NL", "NS", "ZO", "PS", "PL")
    np.testing.assert_array_equal(s.centers, [-1.0, -0.5, 0.0, 0.5, 1.0])
    assert s.sigma[0] == pytest.approx(0.2123, abs=5e-5)
    np.testing.assert_allclose(s.sigma, DEFAULT_SIGMA, rtol=0, atol=0)
    # neighbours cross at 0.5 at the midpoints; at a centre the neighbour is 0.5^4
    mid = s.memberships(np.array([-0.75, -0.25, 0.25, 0.75]))
    for k in range(4):
        np.testing.assert_allclose(mid[k, k : k + 2], 0.5, rtol=1e-15)
    np.testing.assert_allclose(s.memberships(0.5), [0.5**36, 0.5**16, 0.5**4, 1.0, 0.5**4], rtol=1e-13)


def test_crossing_sigma_and_uniform_sets():
    assert crossing_sigma(0.5) == pytest.approx(0.25 / math.sqrt(2 * math.log(2)), rel=1e-15)
    s = GaussianSets.uniform(7, universe=(0.0, 3.0), crossing=0.25)
    assert s.labels == tuple(f"S{i}" for i in range(1, 8))
    np.testing.assert_allclose(s.memberships(0.25)[:2], 0.25, rtol=1e-14)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"centers": [0.0, -1.0], "sigma": 0.3}, "strictly increasing"),
        ({"centers": [0.0, 1.0], "sigma": -0.3}, "positive"),
        ({"centers": [0.0, 1.0], "sigma": [0.3, 0.3, 0.3]}, "one per set"),
        ({"centers": [0.0, np.nan], "sigma": 0.3}, r"centers\[1\] is nan"),
        ({"centers": [0.0, 1.0], "sigma": 0.3, "labels": ("A", "A")}, "unique"),
        ({"centers": [0.0, 1.0], "sigma": 0.3, "labels": ("A",)}, "one label per set"),
        ({"centers": [0.0, 1.0], "sigma": 0.3, "universe": (1.0, 0.0)}, "low < high"),
        ({"centers": [-1.0, 1.0], "sigma": 0.01}, "without membership"),
    ],
)
def test_bad_sets_are_named(kwargs, match):
    with pytest.raises(FuzzyError, match=match):
        GaussianSets(**kwargs)


# --- inference against simpful and by hand --------------------------------------------------
def test_two_input_scheduler_matches_simpful(rng):
    rules = SchedulerRules(rng.uniform(0.5, 2.0, (5, 5)), rng.uniform(0.5, 2.0, (5, 5)))
    system = rules.system
    fs = simpful_system(system)
    x = rng.uniform(-1.4, 1.4, (60, 2))
    ours = system.evaluate(x)
    theirs = np.stack([simpful_eval(fs, system, np.clip(u, -1, 1)) for u in x])
    assert np.max(np.abs(ours - theirs)) < 1e-12


def test_three_input_system_with_unequal_sets_matches_simpful(rng):
    inputs = (
        GaussianSets.uniform(3, labels=("lo", "mid", "hi")),
        GaussianSets(np.array([-1.0, -0.2, 0.3, 1.0]), np.array([0.3, 0.25, 0.4, 0.35])),
        GaussianSets.uniform(2, universe=(0.0, 2.0)),
    )
    system = FuzzySystem(inputs, rng.normal(size=(3, 3, 4, 2)), ("a", "b", "c"), ("u", "v", "w"))
    fs = simpful_system(system)
    x = np.column_stack([rng.uniform(-1.2, 1.2, 40), rng.uniform(-1.2, 1.2, 40), rng.uniform(-0.3, 2.3, 40)])
    ours = system.evaluate(x)
    clipped = system.normalize(x)
    theirs = np.stack([simpful_eval(fs, system, u) for u in clipped])
    assert np.max(np.abs(ours - theirs)) < 1e-12


def test_hand_computed_at_a_centre_and_at_a_crossing():
    levels = np.array([1.0, 2.0, 3.0, 5.0, 8.0])
    system = FuzzySystem((default_sets(),), levels)
    h = 0.5
    # at x = 0.5 (centre of PS): memberships 0.5^36, 0.5^16, 0.5^4, 1, 0.5^4
    w = np.array([h**36, h**16, h**4, 1.0, h**4])
    assert system.evaluate([0.5])[0] == pytest.approx(w @ levels / w.sum(), rel=1e-14)
    # the far sets (0.5^16 and below) move it by under 1e-5
    assert system.evaluate([0.5])[0] == pytest.approx((3 * h**4 + 5 + 8 * h**4) / (1 + 2 * h**4), rel=1e-5)
    # at x = 0.25 (ZO/PS crossing): 0.5 and 0.5, 0.5^9 at NS and PL, 0.5^25 at NL
    w = np.array([h**25, h**9, h, h, h**9])
    assert system.evaluate([0.25])[0] == pytest.approx(w @ levels / w.sum(), rel=1e-14)
    # beyond the universe the input is clipped to PL's centre
    assert system.evaluate([7.0])[0] == system.evaluate([1.0])[0]
    w = np.array([h**64, h**36, h**16, h**4, 1.0])
    assert system.evaluate([1.0])[0] == pytest.approx(w @ levels / w.sum(), rel=1e-14)


def test_two_inputs_factorise_at_a_centre():
    # with de at ZO's centre, the de memberships weight the columns: (0.5^16, 0.5^4, 1, 0.5^4, 0.5^16)
    t = np.arange(25.0).reshape(5, 5)
    system = FuzzySystem((default_sets(), default_sets()), t)
    wx = default_sets().memberships(0.25)
    wy = np.array([0.5**16, 0.5**4, 1.0, 0.5**4, 0.5**16])
    expect = wx @ t @ wy / (wx.sum() * wy.sum())
    assert system.evaluate([0.25, 0.0])[0] == pytest.approx(expect, rel=1e-14)
    # a table linear in the row index reproduces the membership-weighted centre: 5 * i + j
    assert expect == pytest.approx(5 * (wx @ np.arange(5)) / wx.sum() + 2.0, rel=1e-14)


def test_vectorised_over_leading_dimensions_and_per_joint_scales(rng):
    rules = SchedulerRules.quadratic((0.6, 0.3, 0.0), (0.3, 0.15, 0.5))
    e = rng.normal(0.0, 0.02, (4, 7, 6))
    ed = rng.normal(0.0, 0.2, (4, 7, 6))
    e_max = rng.uniform(0.01, 0.05, 6)
    de_max = rng.uniform(0.1, 0.5, 6)
    kp, kd = rules.factors(e, ed, e_max, de_max)
    assert kp.shape == kd.shape == (4, 7, 6)
    one = rules.system.evaluate(np.array([e[2, 3, 4], ed[2, 3, 4]]), np.array([e_max[4], de_max[4]]))
    np.testing.assert_allclose([kp[2, 3, 4], kd[2, 3, 4]], one, rtol=1e-15)


def test_compiled_scheduler_equals_numpy_system(rng):
    sets = default_sets()
    for _ in range(5):
        rules = SchedulerRules(rng.uniform(0.0, 3.0, (5, 5)), rng.uniform(0.0, 3.0, (5, 5)), sets)
        e = rng.normal(0.0, 0.05, 6)
        ed = rng.normal(0.0, 0.5, 6)
        e_max = rng.uniform(0.01, 0.06, 6)
        de_max = rng.uniform(0.1, 0.6, 6)
        raw = np.empty((2, 6))
        schedule_factors(
            e, ed, e_max, de_max, sets.centers, sets.sigma, rules.levels, raw, np.empty(5), np.empty(5)
        )
        kp, kd = rules.factors(e, ed, e_max, de_max)
        assert np.max(np.abs(raw - np.stack([kp, kd]))) < 1e-14
        assert np.any(np.abs(e / e_max) > 1.0)


# --- range and non-finite inputs (hypothesis) -----------------------------------------------
_TABLE = np.random.default_rng(7).uniform(0.4, 2.5, (2, 5, 5))
_RULES = SchedulerRules(_TABLE[0], _TABLE[1])
_SYSTEM = _RULES.system
_any_float = st.floats(allow_nan=False, allow_infinity=False)
_scale = st.floats(min_value=1e-300, max_value=1e300)


@settings(max_examples=300, deadline=None)
@given(e=_any_float, ed=_any_float, e_max=_scale, de_max=_scale)
def test_outputs_stay_within_the_table_range(e, ed, e_max, de_max):
    out = _SYSTEM.evaluate(np.array([e, ed]), np.array([e_max, de_max]))
    rng_ = _SYSTEM.output_range()
    assert np.all(np.isfinite(out))
    slack = 4 * np.finfo(float).eps * np.abs(rng_)
    assert np.all(out >= rng_[:, 0] - slack[:, 0])
    assert np.all(out <= rng_[:, 1] + slack[:, 1])


@settings(max_examples=100, deadline=None)
@given(
    values=st.lists(_any_float, min_size=6, max_size=6),
    bad=st.sampled_from([np.nan, np.inf, -np.inf]),
    where=st.integers(min_value=0, max_value=5),
)
def test_non_finite_input_is_an_error_not_a_nan(values, bad, where):
    e = np.array(values[:3])
    ed = np.array(values[3:])
    (e if where < 3 else ed)[where % 3] = bad
    with pytest.raises(FuzzyError, match="must be finite"):
        _RULES.factors(e, ed, 0.02, 0.2)


def test_bad_scales_and_shapes_are_errors():
    with pytest.raises(FuzzyError, match="positive and finite"):
        _SYSTEM.evaluate([0.1, 0.1], [0.0, 1.0])
    with pytest.raises(FuzzyError, match=r"shape \(\.\.\., 2\)"):
        _SYSTEM.evaluate([0.1, 0.1, 0.2])
    with pytest.raises(FuzzyError, match="shape"):
        FuzzySystem((default_sets(), default_sets()), np.ones((2, 5, 4)))
    with pytest.raises(FuzzyError, match="finite"):
        FuzzySystem((default_sets(),), [1.0, 2.0, np.inf, 1.0, 1.0])
    with pytest.raises(FuzzyError, match="unknown output"):
        _SYSTEM.table("ki")


# --- rule tables as data ---------------------------------------------------------------------
def test_toml_and_csv_round_trip(tmp_path, rng):
    rules = SchedulerRules(
        rng.uniform(0.5, 2.0, (5, 5)),
        rng.uniform(0.5, 2.0, (5, 5)),
        name="r",
        description='a "quoted"\nline ü',
    )
    back = SchedulerRules.from_toml(rules.to_toml(tmp_path / "r.toml"))
    np.testing.assert_array_equal(back.levels, rules.levels)
    assert back.description == rules.description and back.sets.same_as(rules.sets)
    back = SchedulerRules.from_csv(rules.to_csv(tmp_path / "r.csv"))
    np.testing.assert_array_equal(back.levels, rules.levels)
    system = FuzzySystem(
        (GaussianSets.uniform(3), GaussianSets.uniform(4), default_sets()), rng.normal(size=(2, 3, 4, 5))
    )
    back_sys = FuzzySystem.from_toml(system.to_toml(tmp_path / "s.toml"))
    np.testing.assert_array_equal(back_sys.rules, system.rules)
    back_sys = FuzzySystem.from_csv(system.to_csv(tmp_path / "s.csv"), n_inputs=3, sets=system.inputs)
    np.testing.assert_array_equal(back_sys.rules, system.rules)


def test_a_minimal_hand_written_file_uses_the_default_sets(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(
        'outputs = ["kp", "kd"]\n[[inputs]]\nname = "e"\n[[inputs]]\nname = "de"\n'
        "[tables.kp]\n"
        + "".join(f"{lab} = [1, 1, 1, 1, {i}]\n" for i, lab in enumerate(("NL", "NS", "ZO", "PS", "PL")))
        + "[tables.kd]\n"
        + "".join(f"{lab} = [1, 1, 1, 1, 1]\n" for lab in ("NL", "NS", "ZO", "PS", "PL"))
    )
    rules = SchedulerRules.load(path)
    assert rules.sets.same_as(default_sets())
    np.testing.assert_array_equal(rules.kp[:, 4], [0, 1, 2, 3, 4])


_GOOD = (
    'outputs = ["kp", "kd"]\n[[inputs]]\nname = "e"\n[[inputs]]\nname = "de"\n'
    "[tables.kp]\nNL = [1, 1, 1, 1, 1]\nNS = [1, 1, 1, 1, 1]\nZO = [1, 1, 1, 1, 1]\n"
    "PS = [1, 1, 1, 1, 1]\nPL = [1, 1, 1, 1, 1]\n"
    "[tables.kd]\nNL = [1, 1, 1, 1, 1]\nNS = [1, 1, 1, 1, 1]\nZO = [1, 1, 1, 1, 1]\n"
    "PS = [1, 1, 1, 1, 1]\nPL = [1, 1, 1, 1, 1]\n"
)


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        ("NS = [1, 1, 1, 1, 1]\nZO", "NS = [1, 1, 1, 1]\nZO", r"tables\.kp\.NS has 4 levels, expected 5"),
        (
            "ZO = [1, 1, 1, 1, 1]\nPS",
            'ZO = [1, 1, "x", 1, 1]\nPS',
            r"tables\.kp\.ZO\[2\] \(de = ZO\): expected a number",
        ),
        (
            "PL = [1, 1, 1, 1, 1]\n[tables.kd]",
            "PX = [1, 1, 1, 1, 1]\n[tables.kd]",
            r"unknown 'e' set\(s\) \['PX'\]",
        ),
        (
            "[tables.kd]\nNL = [1, 1, 1, 1, 1]",
            "[tables.kd]\nNL = [1, 1, 1, 1, -1]",
            "kd factor at e = NL, de = PL is -1",
        ),
        ('outputs = ["kp", "kd"]', 'outputs = ["kp", "kd", "ki"]', r"missing tables: \['ki'\]"),
        ('name = "de"', 'name = "de"\nsigma = -1', r"inputs\[1\]: every sigma must be positive"),
        ('name = "de"', 'name = "de"\ncentres = [0]', r"unknown key\(s\) \['centres'\]"),
        ('name = "de"', 'name = "dq"', r"inputs are named \('e', 'de'\)"),
        ("[tables.kp]", "[tables.kp", "not valid TOML"),
    ],
)
def test_bad_rule_files_name_the_entry(tmp_path, old, new, match):
    assert old in _GOOD
    path = tmp_path / "bad.toml"
    path.write_text(_GOOD.replace(old, new, 1))
    with pytest.raises(FuzzyError, match=match):
        SchedulerRules.from_toml(path)


def test_bad_csv_files_name_the_line(tmp_path):
    good = SchedulerRules.ones().to_csv(tmp_path / "ones.csv").read_text().splitlines()
    cases = [
        (good[:1] + good[2:], "no rule for {'e': 'NL', 'de': 'NL'}"),
        (good + [good[3]], "line 27 repeats the rule"),
        (good[:4] + ["NL,XX,1.0,1.0"] + good[5:], "line 5, column 'de': unknown set 'XX'"),
        (good[:4] + ["NL,PS,1.0,abc"] + good[5:], "line 5, column 'kd': expected a number"),
    ]
    for lines, match in cases:
        path = tmp_path / "bad.csv"
        path.write_text("\n".join(lines) + "\n")
        with pytest.raises(FuzzyError, match=match.replace("(", r"\(").replace("{", r"\{")):
            SchedulerRules.from_csv(path)


def test_load_by_name_and_unknown_names():
    assert {"critical", "overdamped"} <= set(available_rules())
    with pytest.raises(FuzzyError, match="unknown rule table 'nope'; shipped tables are"):
        SchedulerRules.load("nope")
    with pytest.raises(FuzzyError, match="no rule file"):
        SchedulerRules.load("/nonexistent/rules.toml")


# --- the shipped tables ---------------------------------------------------------------------
@pytest.mark.parametrize("name", ["critical", "overdamped"])
def test_shipped_tables_follow_the_tracking_design(name):
    rules = SchedulerRules.load(name)
    assert rules.name == name and len(rules.description) > 200
    assert rules.sets.same_as(default_sets())
    assert rules.design_issues() == []
    for t in (rules.kp, rules.kd):
        assert t[2, 2] == 1.0
        np.testing.assert_array_equal(t, t[::-1, ::-1])
        assert 0.5 <= t.min() and t.max() <= 2.0
    # the scheduler is sign-blind: the factors of (e, de) and (-e, -de) agree exactly
    e, ed = np.array([0.013, -0.004, 0.0]), np.array([0.05, 0.21, -0.3])
    np.testing.assert_allclose(rules.factors(e, ed, 0.02, 0.2), rules.factors(-e, -ed, 0.02, 0.2), rtol=1e-14)


def test_design_issues_name_the_cells():
    t = np.ones((5, 5))
    kp = t.copy()
    kp[0, 1] = 1.5
    kd = t.copy()
    kd[2, 2] = 1.2
    kd[4, :] = [1.0, 3.0, 1.0, 1.0, 1.0]
    issues = SchedulerRules(kp, kd).design_issues()
    text = "\n".join(issues)
    assert "kp: (NL, NS) = 1.5 but (PL, PS) = 1" in text
    assert "kd: factor at (ZO, ZO) is 1.2, not 1" in text
    assert "kd: (PL, NS) = 3 outside [0.5, 2]" in text
    assert "kd: row e = PL changes direction on the negative side" in text
    assert SchedulerRules.ones().design_issues() == []


def test_quadratic_tables_are_symmetric_and_one_at_the_origin():
    r = SchedulerRules.quadratic((0.6, 0.3, 0.1), (-0.5, 0.0, 0.4), decimals=None)
    np.testing.assert_allclose(r.kp, r.kp[::-1, ::-1], rtol=0, atol=0)
    assert r.kp[2, 2] == 1.0 and r.kd[2, 2] == 1.0
    assert r.kp[4, 4] == pytest.approx(2.0, rel=1e-15) and r.kd[4, 2] == pytest.approx(2**-0.5, rel=1e-15)


def test_plots_write_pngs(tmp_path):
    from armtune.plotting.fuzzy import plot_memberships, plot_rule_surfaces

    rules = SchedulerRules.load("critical")
    for path in (
        plot_memberships(rules, tmp_path / "mf.png"),
        plot_rule_surfaces(rules, tmp_path / "fig10.png", resolution=21),
        plot_memberships(
            FuzzySystem((default_sets(), GaussianSets.uniform(3)), np.ones((5, 3))), tmp_path / "m2.png"
        ),
    ):
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000
    with pytest.raises(FuzzyError, match="two-input"):
        plot_rule_surfaces(FuzzySystem((default_sets(),), np.ones(5)), tmp_path / "x.png")


def test_symmetric_tables_rebuild_a_symmetric_table_from_its_free_cells():
    # the shipped-style quadratic tables are symmetric with 1 at (ZO, ZO): their free cells rebuild them
    quad = SchedulerRules.quadratic((0.4, -0.2, 0.3), (-0.3, 0.1, 0.2), decimals=None)
    cells = SchedulerRules.symmetric_cells(5)
    assert len(cells) == 12 and (2, 2) not in cells and cells[0] == (0, 0) and cells[-1] == (2, 1)
    assert all((4 - i, 4 - j) not in cells for i, j in cells)
    rebuilt = SchedulerRules.symmetric([quad.kp[c] for c in cells], [quad.kd[c] for c in cells], quad.sets)
    np.testing.assert_array_equal(rebuilt.kp, quad.kp)
    np.testing.assert_array_equal(rebuilt.kd, quad.kd)
    assert len(SchedulerRules.symmetric_cells(3)) == 4 and len(SchedulerRules.symmetric_cells(7)) == 24
    with pytest.raises(FuzzyError, match="take 12 levels each, got shape"):
        SchedulerRules.symmetric(np.ones(11), np.ones(12))
