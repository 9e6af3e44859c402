"""MATLAB .fis and fuzzylite .fll files: exact round trips, the paper's scheduler bit for bit,
simpful and scikit-fuzzy as oracles of the general inference, one-line errors for bad files."""

from __future__ import annotations

import contextlib
import io
import itertools
from importlib import resources

import numpy as np
import pytest

from armtune.control.fis import from_fis_text, to_fis_text
from armtune.control.fll import from_fll_text, to_fll_text
from armtune.control.fuzzy import FuzzySystem, GaussianSets
from armtune.control.fuzzy_files import (
    from_inference_system,
    read_fuzzy_system,
    read_inference_system,
    to_inference_system,
    write_fuzzy_system,
    write_inference_system,
)
from armtune.control.inference import InferenceSystem, MembershipFunction, Rule, defuzzify
from armtune.control.rules import SchedulerRules, available_rules
from armtune.errors import FuzzyError, FuzzyFileError
from tests.control._systems import OUT_RANGE, SETS, general_system

sf = pytest.importorskip("simpful")


def _scheduler() -> SchedulerRules:
    return SchedulerRules.load("critical")


def _general(kind: str, system_type: str, **methods: str) -> InferenceSystem:
    """A two-input system with sets of type ``kind``, nine rules (AND) and one output."""
    return general_system(kind, system_type, **methods)


# --- simpful's model of the same system -----------------------------------------------------
class _Bell(sf.fuzzy_sets.MF_object):
    """scikit-fuzzy's generalised bell as a simpful membership function (simpful has none)."""

    def __init__(self, a: float, b: float, c: float) -> None:
        self.p = (a, b, c)

    def _execute(self, x: float) -> float:
        skfuzzy = pytest.importorskip("skfuzzy")
        return float(skfuzzy.gbellmf(np.array([x]), *self.p)[0])


def _simpful_set(kind: str, p: tuple[float, ...], term: str):
    f = {
        "trimf": lambda: sf.Triangular_MF(*p),
        "trapmf": lambda: sf.Trapezoidal_MF(*p),
        "gaussmf": lambda: sf.Gaussian_MF(mu=p[1], sigma=p[0]),
        "gauss2mf": lambda: sf.DoubleGaussian_MF(mu1=p[1], sigma1=p[0], mu2=p[3], sigma2=p[2]),
        "gbellmf": lambda: _Bell(*p),
        "sigmf": lambda: sf.Sigmoid_MF(c=p[1], a=p[0]),
    }[kind]()
    return sf.FuzzySet(function=f, term=term)


def _simpful(isys: InferenceSystem):
    with contextlib.redirect_stdout(io.StringIO()):
        fs = sf.FuzzySystem(
            operators=["AND_PRODUCT"] if isys.and_method == "prod" else None, show_banner=False, verbose=False
        )
        for var in isys.inputs:
            fs.add_linguistic_variable(
                var.name,
                sf.LinguisticVariable(
                    [_simpful_set(mf.kind, mf.params, mf.name) for mf in var.mfs],
                    universe_of_discourse=list(var.range),
                ),
            )
        out = isys.outputs[0]
        if isys.type == "sugeno":
            for mf in out.mfs:
                if mf.kind == "constant":
                    fs.set_crisp_output_value(mf.name, mf.params[0])
                else:
                    a, b, k = mf.params
                    fs.set_output_function(mf.name, f"{a!r}*x1 + {b!r}*x2 + {k!r}")
        else:
            fs.add_linguistic_variable(
                out.name,
                sf.LinguisticVariable(
                    [_simpful_set(mf.kind, mf.params, mf.name) for mf in out.mfs],
                    universe_of_discourse=list(out.range),
                ),
            )
        join = " AND " if isys.rules[0].connection == 1 else " OR "
        fs.add_rules(
            [
                "IF "
                + join.join(
                    f"({v.name} IS {v.mfs[i - 1].name})"
                    for v, i in zip(isys.inputs, r.antecedent, strict=True)
                )
                + f" THEN ({out.name} IS {out.mfs[r.consequent[0] - 1].name})"
                for r in isys.rules
            ],
            verbose=False,
        )
    return fs


def _simpful_eval(isys: InferenceSystem, grid: np.ndarray) -> np.ndarray:
    fs = _simpful(isys)
    agg = {"max": max, "sum": sum, "probor": sf.simpful.probor}[isys.agg_method]
    out = []
    with contextlib.redirect_stdout(io.StringIO()):
        for x1, x2 in grid:
            fs.set_variable("x1", float(x1))
            fs.set_variable("x2", float(x2))
            if isys.type == "sugeno":
                out.append(fs.Sugeno_inference(["y"])["y"])
            else:
                out.append(
                    fs.Mamdani_inference(["y"], subdivisions=isys.points, aggregation_function=agg)["y"]
                )
    return np.array(out)


GRID = np.array(list(itertools.product(np.linspace(0.0, 10.0, 9), np.linspace(0.3, 9.7, 8))))


@pytest.mark.parametrize("kind", list(SETS))
@pytest.mark.parametrize("and_method", ["prod", "min"])
def test_sugeno_matches_simpful_for_every_set_type(kind, and_method):
    isys = _general(kind, "sugeno", and_method=and_method)
    read = from_fis_text(to_fis_text(isys), "oracle.fis")
    got = read.evaluate(GRID)[:, 0]
    want = _simpful_eval(read, GRID)
    assert np.max(np.abs(got - want)) <= 1e-12
    assert np.ptp(got) > 1.0  # the grid exercises the rules, not one constant


@pytest.mark.parametrize("kind", list(SETS))
@pytest.mark.parametrize(("and_method", "agg_method"), [("min", "max"), ("prod", "sum"), ("min", "probor")])
def test_mamdani_centroid_matches_simpful_for_every_set_type(kind, and_method, agg_method):
    isys = _general(kind, "mamdani", and_method=and_method, agg_method=agg_method, imp_method="min")
    read = from_fis_text(to_fis_text(isys), "oracle.fis")
    got = read.evaluate(GRID)[:, 0]
    want = _simpful_eval(read, GRID)
    assert np.max(np.abs(got - want)) <= 1e-12
    assert np.ptp(got) > 1.0


def test_or_rules_match_simpful():
    base = _general("gaussmf", "mamdani")
    isys = InferenceSystem(
        **{**base.__dict__, "rules": tuple(Rule(r.antecedent, r.consequent, 1.0, 2) for r in base.rules)}
    )
    got = isys.evaluate(GRID)[:, 0]
    assert np.max(np.abs(got - _simpful_eval(isys, GRID))) <= 1e-12


@pytest.mark.parametrize("method", ["mom", "som", "lom"])
def test_maximum_defuzzifiers_match_scikit_fuzzy(method):
    skfuzzy = pytest.importorskip("skfuzzy")
    isys = _general("trapmf", "mamdani", defuzz_method=method)
    got = isys.evaluate(GRID)[:, 0]
    y, mu = isys.aggregate(GRID)
    want = np.array([skfuzzy.defuzz(y, m, method) for m in mu])
    assert np.max(np.abs(got - want)) <= 1e-12
    assert np.ptp(got) > 1.0


def test_bisector_splits_the_sampled_area():
    isys = _general("gaussmf", "mamdani", defuzz_method="bisector", imp_method="prod", agg_method="sum")
    got = isys.evaluate(GRID)[:, 0]
    y, mu = isys.aggregate(GRID)
    for g, m in zip(got, mu, strict=True):
        k = int(np.flatnonzero(y == g)[0])
        assert m[: k + 1].sum() >= 0.5 * m.sum() > m[:k].sum()
    # one symmetric set about a sample: the bisector is its centre
    y = np.linspace(0.0, 10.0, 101)
    assert defuzzify(y, np.exp(-0.5 * ((y - 4.0) / 1.3) ** 2), "bisector", 5.0) == 4.0


def test_negation_and_left_out_inputs_follow_matlab():
    base = _general("trimf", "sugeno")
    isys = InferenceSystem(**{**base.__dict__, "rules": (Rule((-1, 0), (1,)), Rule((0, 2), (3,), 0.5))})
    x = np.array([[2.0, 7.0], [8.0, 4.0]])
    mu1 = isys.inputs[0].memberships(x[:, 0])[:, 0]
    mu2 = isys.inputs[1].memberships(x[:, 1])[:, 1]
    w = np.stack([1.0 - mu1, 0.5 * mu2], axis=1)
    want = (w[:, 0] * 1.0 + w[:, 1] * 8.5) / w.sum(axis=1)
    np.testing.assert_allclose(isys.evaluate(x)[:, 0], want, rtol=1e-15)
    np.testing.assert_allclose(isys.firing(x), w, rtol=1e-15)


def test_scheduler_matches_simpful_through_its_fis_file(tmp_path):
    rules = _scheduler()
    path = write_fuzzy_system(rules, tmp_path / "scheduler.fis")
    isys = read_inference_system(path)
    grid = np.array(list(itertools.product(np.linspace(-1, 1, 9), np.linspace(-1, 1, 9))))
    got = isys.evaluate(grid)
    from tests.control.test_fuzzy import simpful_eval, simpful_system

    fs = simpful_system(rules.system)
    want = np.array([simpful_eval(fs, rules.system, u) for u in grid])
    assert np.max(np.abs(got - want)) <= 1e-12


# --- round trips ----------------------------------------------------------------------------
ALL = [(k, t) for k in SETS for t in ("sugeno", "mamdani")]


@pytest.mark.parametrize(("kind", "system_type"), ALL)
def test_fis_round_trip_is_exact(kind, system_type):
    isys = _general(kind, system_type)
    text = to_fis_text(isys)
    again = from_fis_text(text, "a.fis")
    assert to_fis_text(again) == text
    assert again == isys
    assert from_fis_text(to_fis_text(again)) == again


@pytest.mark.parametrize("kind", list(SETS))
def test_fll_round_trip_is_exact(kind):
    for system_type in ("sugeno", "mamdani"):
        isys = _general(kind, system_type)
        if system_type == "mamdani":
            isys = InferenceSystem(**{**isys.__dict__, "sampling": "midpoints", "points": 200})
        text = to_fll_text(isys)
        again = from_fll_text(text, "a.fll")
        assert to_fll_text(again) == text
        assert again == isys
        np.testing.assert_array_equal(again.evaluate(GRID), isys.evaluate(GRID))


def test_fll_centroid_samples_midpoints_like_fuzzylite():
    isys = from_fll_text(
        "Engine: m\nInputVariable: x\n  range: 0 1\n  term: A Triangle 0 0 1\n"
        "OutputVariable: y\n  range: 0 4\n  aggregation: Maximum\n  defuzzifier: Centroid 4\n"
        "  term: B Trapezoid 0 0 4 4\nRuleBlock:\n  conjunction: Minimum\n  implication: Minimum\n"
        "  rule: if x is A then y is B\n",
        "m.fll",
    )
    np.testing.assert_array_equal(isys.output_samples(isys.outputs[0]), [0.5, 1.5, 2.5, 3.5])
    assert isys.evaluate([[0.25]])[0, 0] == 2.0


def test_paper_scheduler_round_trips_bit_for_bit(tmp_path):
    rules = _scheduler()
    for suffix in (".fis", ".fll"):
        path = write_fuzzy_system(rules, tmp_path / f"scheduler{suffix}")
        back = SchedulerRules.load(path)
        assert np.array_equal(back.kp, rules.kp) and np.array_equal(back.kd, rules.kd)
        assert back.sets.same_as(rules.sets)
        # the file written again from what was read is the same text
        write_fuzzy_system(back, tmp_path / f"again{suffix}")
        assert (tmp_path / f"again{suffix}").read_text() == path.read_text()
    assert SchedulerRules.load(tmp_path / "scheduler.fll").description == rules.description
    # read -> write -> read gives equal objects
    isys = read_inference_system(tmp_path / "scheduler.fis")
    assert read_inference_system(write_inference_system(isys, tmp_path / "b.fis")) == isys


def test_general_fuzzy_system_round_trips(tmp_path):
    sets = (
        GaussianSets([-1.0, 0.3, 2.0], [0.4, 0.9, 0.7], ("lo", "mid", "hi"), (-1.0, 2.0)),
        GaussianSets.uniform(4),
    )
    rng = np.random.default_rng(7)
    fs = FuzzySystem(sets, rng.uniform(-3, 3, (3, 3, 4)), ("a", "b"), ("u", "v", "w"), "three")
    for suffix in (".fis", ".fll"):
        back = read_fuzzy_system(write_fuzzy_system(fs, tmp_path / f"s{suffix}"))
        np.testing.assert_array_equal(back.rules, fs.rules)
        assert all(b.same_as(s) for b, s in zip(back.inputs, fs.inputs, strict=True))
        assert back.input_names == fs.input_names and back.output_names == fs.output_names
        x = rng.uniform(-1.5, 2.5, (50, 2))
        np.testing.assert_allclose(to_inference_system(fs).evaluate(x), fs.evaluate(x), rtol=0, atol=1e-13)


def test_shipped_fis_files_are_the_shipped_tables():
    folder = resources.files("armtune") / "data" / "rules"
    for name in available_rules():
        with resources.as_file(folder / f"{name}.fis") as p:
            assert p.read_text() == to_fis_text(to_inference_system(SchedulerRules.load(name)))
            back = SchedulerRules.load(p)
        ref = SchedulerRules.load(name)
        assert np.array_equal(back.levels, ref.levels) and back.sets.same_as(ref.sets)


# --- what armtune's system cannot express, and malformed files -----------------------------
def test_mamdani_file_is_refused_as_a_scheduler_with_its_line(tmp_path):
    path = write_inference_system(_general("gaussmf", "mamdani"), tmp_path / "m.fis")
    with pytest.raises(FuzzyFileError) as err:
        read_fuzzy_system(path)
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(f"{path}, line 3, Type: a mamdani system")


def _refused_edit(path, text, reader, old, new, key, line=None):
    """``text`` with its line ``line`` (or the first starting with ``old``) edited from ``old`` to ``new``
    is refused by ``reader`` in one line naming the file, the line and ``key``."""
    lines = text.splitlines()
    if line is None:
        line = next(i for i, t in enumerate(lines, start=1) if t.startswith(old))
    assert lines[line - 1].startswith(old)
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(FuzzyFileError) as err:
        reader(path)
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(f"{path}, line {line}, {key}: "), msg


@pytest.mark.parametrize(
    ("old", "new", "line", "key"),
    [
        ("AndMethod='prod'", "AndMethod='min'", 8, "AndMethod"),
        ("DefuzzMethod='wtaver'", "DefuzzMethod='wtsum'", 12, "DefuzzMethod"),
        ("MF2='NS':'gaussmf',[0.21233045007200477 -0.5]", "MF2='NS':'gbellmf',[0.2 2 -0.5]", 19, "MF2"),
        ("1 1, 3 7 (1) : 1", "1 1, 3 7 (0.5) : 1", 57, "[Rules]"),
        ("1 2, 3 2 (1) : 1", "1 1, 3 2 (1) : 1", 58, "[Rules]"),
        ("1 1, 3 7 (1) : 1", "1 1, 3 7 (1) : 2", 57, "[Rules]"),
    ],
)
def test_scheduler_file_armtune_cannot_express(tmp_path, old, new, line, key):
    text = to_fis_text(to_inference_system(_scheduler()))
    assert text.splitlines()[line - 1] == old
    _refused_edit(tmp_path / "s.fis", text, SchedulerRules.load, old, new, key, line)


@pytest.mark.parametrize(
    ("old", "new", "line", "key"),
    [
        ("Type='sugeno'", "Type='tsk'", 3, "Type"),
        ("NumInputs=2", "NumInputs=two", 5, "NumInputs"),
        ("NumRules=25", "NumRules=24", 7, "NumRules"),
        ("AggMethod='sum'", "AggMethod='max'", 11, "AggMethod"),
        ("Range=[-1 1]", "Range=[1 -1]", 16, "Range"),
        ("MF1='NL':'gaussmf',[0.21233045007200477 -1]", "MF1='NL':'gaussmf',[-0.2 -1]", 18, "MF1"),
        ("MF1='NL':'gaussmf',[0.21233045007200477 -1]", "MF1='NL':'gaussmf',[0.2]", 18, "MF1"),
        ("MF1='NL':'gaussmf',[0.21233045007200477 -1]", "MF1='NL':'gaussmf',[0.2 x]", 18, "MF1"),
        ("MF1='NL':'gaussmf',[0.21233045007200477 -1]", "MF1='NL':'blob',[0.2 1]", 18, "MF1"),
        ("MF1='c1':'constant',[1]", "MF1='c1':'trimf',[0 1 2]", 38, "MF1"),
        ("NumMFs=3", "NumMFs=4", 37, "NumMFs"),
        ("Name='kp'", "Nom='kp'", 35, "Nom"),
        ("1 1, 3 7 (1) : 1", "1 1 3 7 (1) : 1", 57, "[Rules]"),
        ("1 1, 3 7 (1) : 1", "1 6, 3 7 (1) : 1", 57, "[Rules]"),
        ("1 1, 3 7 (1) : 1", "1 1, 3 7 (1.5) : 1", 57, "[Rules]"),
        ("1 1, 3 7 (1) : 1", "1 1, -3 7 (1) : 1", 57, "[Rules]"),
    ],
)
def test_malformed_fis_names_line_and_key(tmp_path, old, new, line, key):
    text = to_fis_text(to_inference_system(_scheduler()))
    assert text.splitlines()[line - 1] == old
    _refused_edit(tmp_path / "bad.fis", text, read_inference_system, old, new, key, line)


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ("  conjunction: AlgebraicProduct", "  conjunction: Einstein", "conjunction"),
        ("  defuzzifier: WeightedAverage", "  defuzzifier: Bisector 100", "defuzzifier"),
        ("  term: NL Gaussian -1 0.21233045007200477", "  term: NL Gaussian -1", "term"),
        ("  term: NL Gaussian -1 0.21233045007200477", "  term: NL Cosine -1 0.2", "term"),
        ("  lock-range: false", "  lock-range: true", "lock-range"),
        ("  activation: General", "  activation: Highest 2", "activation"),
        ("  rule: if e is NL and de is NL then", "  rule: if e is XX and de is NL then", "rule"),
        ("  rule: if e is NL and de is NL then", "  rule: if e is NL or de is NL and e is NL then", "rule"),
        ("  enabled: true", "  colour: red", "colour"),
    ],
)
def test_malformed_fll_names_line_and_key(tmp_path, old, new, key):
    text = to_fll_text(to_inference_system(_scheduler()))
    _refused_edit(tmp_path / "bad.fll", text, read_inference_system, old, new, key)


def test_writers_refuse_what_the_format_cannot_say():
    mamdani = _general("gaussmf", "mamdani", defuzz_method="bisector")
    with pytest.raises(FuzzyError, match="fuzzylite computes"):
        to_fll_text(mamdani)
    with pytest.raises(FuzzyError, match=r"write it as \.fll"):
        to_fis_text(InferenceSystem(**{**mamdani.__dict__, "points": 200, "defuzz_method": "centroid"}))
    with pytest.raises(FuzzyError, match="needs a <= b <= c"):
        MembershipFunction("A", "trimf", (1.0, 0.0, 2.0))
    with pytest.raises(FuzzyError, match="must be finite"):
        _general("gaussmf", "sugeno").evaluate([[np.nan, 1.0]])


def test_from_inference_system_keeps_the_levels_and_sets():
    rules = _scheduler()
    fs = from_inference_system(to_inference_system(rules))
    np.testing.assert_array_equal(fs.rules, rules.system.rules)
    assert fs.inputs[0].same_as(rules.sets) and fs.name == rules.name


# --- the controller and the command line --------------------------------------------------------
def test_scheduler_from_its_fis_file_is_the_same_controller_bit_for_bit(tmp_path):
    from armtune.control import ComputedTorquePD, FuzzyPD
    from armtune.sim.scenario import ScenarioConfig

    motion = {"kind": "sinusoid", "duration": 0.4, "amplitude": 0.2, "frequency": 1.0, "phase": 0.3}
    scenario = ScenarioConfig.model_validate({"motion": motion}, strict=False).build()
    base = ComputedTorquePD(kp=100.0, kd=20.0)
    rules = _scheduler()
    from_file = SchedulerRules.load(write_fuzzy_system(rules, tmp_path / "scheduler.fis"))
    a = FuzzyPD(base, rules=rules, e_max=0.002, de_max=0.02)
    b = FuzzyPD(base, rules=from_file, e_max=0.002, de_max=0.02)
    c = FuzzyPD(base, rules=str(tmp_path / "scheduler.fis"), e_max=0.002, de_max=0.02)
    run = scenario.simulate([a, b, c], record=True)
    for k in (1, 2):
        assert np.array_equal(run.tau[0], run.tau[k]) and np.array_equal(run.gains[0], run.gains[k])
    assert np.ptp(run.gains[0][:, :6]) > 0.1  # the scheduler moved the gains


def test_config_check_names_the_line_of_a_bad_fis_file(tmp_path):
    from typer.testing import CliRunner

    from armtune.cli import app

    runner = CliRunner()
    shown = runner.invoke(app, ["config", "show", "table4"]).output
    text = to_fis_text(to_inference_system(_scheduler()))
    (tmp_path / "bad.fis").write_text(text.replace("AndMethod='prod'", "AndMethod='min'"))
    path = tmp_path / "t.toml"
    path.write_text(shown.replace('rules = "critical"', 'rules = "bad.fis"'))
    checked = runner.invoke(app, ["config", "check", str(path)])
    assert checked.exit_code == 2
    lines = checked.output.strip().splitlines()
    assert len(lines) == 1 and f"{tmp_path / 'bad.fis'}, line 8, AndMethod: 'min'" in lines[0], lines


def test_the_docs_page_shows_the_shipped_fis_file():
    import re
    from pathlib import Path

    page = Path(__file__).resolve().parents[2] / "docs" / "fuzzy-files.md"
    shown = re.search(r"```text\n(\[System\].*?)```", page.read_text(encoding="utf-8"), re.S)
    assert shown is not None
    with resources.as_file(resources.files("armtune") / "data" / "rules" / "critical.fis") as p:
        assert shown.group(1) == p.read_text(encoding="utf-8")


def test_cli_converts_between_formats_and_names_the_bad_line(tmp_path):
    from typer.testing import CliRunner

    from armtune.cli import app

    runner = CliRunner()
    fis, fll, toml = tmp_path / "s.fis", tmp_path / "s.fll", tmp_path / "s.toml"
    for src, dst in (("critical", fis), (str(fis), fll), (str(fll), toml)):
        done = runner.invoke(app, ["fuzzy-file", src, str(dst)])
        assert done.exit_code == 0, done.output
    with resources.as_file(resources.files("armtune") / "data" / "rules" / "critical.fis") as p:
        assert fis.read_text() == p.read_text()
    back = SchedulerRules.load(toml)
    assert np.array_equal(back.levels, _scheduler().levels) and back.sets.same_as(_scheduler().sets)
    mamdani = write_inference_system(_general("gbellmf", "mamdani"), tmp_path / "m.fis")
    assert runner.invoke(app, ["fuzzy-file", str(mamdani), str(tmp_path / "m.fll")]).exit_code == 2
    (tmp_path / "bad.fis").write_text(fis.read_text().replace("NumMFs=3", "NumMFs=4"))
    bad = runner.invoke(app, ["fuzzy-file", str(tmp_path / "bad.fis"), str(tmp_path / "x.toml")])
    assert bad.exit_code == 2
    assert bad.output.strip().splitlines() == [
        f"error: {tmp_path / 'bad.fis'}, line 37, NumMFs: says 4 but [Output1] has no MF4"
    ]


@pytest.mark.parametrize(
    "suffix, old, new, key",
    [
        (".fis", "Range=[-1 1]", "Range=[-1e308 1]", "line 16, Range"),
        (".fis", "[0.21233045007200477 -1]", "[1e-300 -1e16]", "line 18, MF1"),
        (".fll", "range: -1 1", "range: -1 1e308", "line 4, range"),
    ],
)
def test_numbers_beyond_the_bound_are_refused_with_their_line(tmp_path, suffix, old, new, key):
    with resources.as_file(resources.files("armtune") / "data" / "rules" / "critical.fis") as p:
        text = p.read_text()
    if suffix == ".fll":
        text = to_fll_text(from_fis_text(text))
    path = tmp_path / f"huge{suffix}"
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(FuzzyFileError) as err:
        read_fuzzy_system(path)
    msg = str(err.value)
    assert msg.startswith(f"{path}, {key}: numbers must be finite and within 1e+15"), msg


def test_a_narrow_set_far_from_the_point_has_membership_zero_without_warnings():
    import warnings

    x = np.array([-1e15, -1.0, 0.0, 1e-300, 1e15])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for kind, params in (("gaussmf", (1e-300, 0.0)), ("gbellmf", (1e-300, 2.0, 0.0))):
            mu = MembershipFunction("n", kind, params)(x)
            assert mu[2] == 1.0 and np.all(mu[[0, 1, 4]] == 0.0), (kind, mu)
        tri = MembershipFunction("t", "trimf", (0.0, 5e-324, 1e-323))(x)
    assert np.array_equal(tri, [0.0, 0.0, 0.0, 0.0, 0.0])


def test_a_scheduler_with_a_narrow_set_reads_without_warnings(tmp_path):
    import warnings

    text = to_fll_text(to_inference_system(_scheduler()))
    old = "NS Gaussian -0.5 0.21233045007200477"
    assert old in text
    path = tmp_path / "narrow.fll"
    path.write_text(text.replace(old, "NS Gaussian -0.5 1e-308"))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rules = SchedulerRules.load(path)
        kp, kd = rules.factors(np.array([-0.5, -0.4]), np.zeros(2), np.ones(2), np.ones(2))
    assert np.all(np.isfinite(kp)) and np.all(np.isfinite(kd))
    assert rules.sets.sigma[1] == 1e-308


def test_converting_to_a_format_that_cannot_say_the_system_names_both_files(tmp_path):
    from typer.testing import CliRunner

    from armtune.cli import app

    src = tmp_path / "m.fll"
    src.write_text(
        to_fll_text(InferenceSystem(**{**_general("gaussmf", "mamdani").__dict__, "sampling": "midpoints"}))
    )
    out = tmp_path / "m.fis"
    done = CliRunner().invoke(app, ["fuzzy-file", str(src), str(out)])
    assert done.exit_code == 2 and not out.exists()
    lines = done.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {src} cannot be written as {out}: "), lines


@pytest.mark.parametrize("system_type", ["mamdani", "sugeno"])
def test_a_system_without_rules_gives_the_middle_of_its_output_range(system_type):
    sampling = "midpoints" if system_type == "mamdani" else "ends"
    empty = InferenceSystem(
        **{**_general("gaussmf", system_type).__dict__, "rules": (), "sampling": sampling}
    )
    y = from_fll_text(to_fll_text(empty)).evaluate(np.array([[1.0, 2.0], [5.0, 5.0]]))
    assert y.shape == (2, 1) and np.all(y == 0.5 * sum(OUT_RANGE)), y
