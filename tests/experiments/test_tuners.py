"""The tuner comparison: a tiny campaign runs, its tables equal a task rerun by hand and a fresh simulation
of the tuned gains, a resumed campaign writes byte-identical tables, and the statistics have their shape."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from scipy.stats import friedmanchisquare, rankdata

from armtune.errors import ConfigError
from armtune.experiments.registry import get_experiment, parse_config, shipped_config
from armtune.experiments.tuners import (
    EXPERIMENT_ID,
    REALISTIC_LOOP,
    TunersConfig,
    _problem,
    run_task,
    run_tuners,
    statistics_table,
    task_config,
)
from armtune.results.summary import tuners_summary
from armtune.tuning.compare import build_space
from armtune.tuning.problem import Cost

#: 2 algorithms x 2 seeds x 20 simulations on a 1 s motion, 2-D and 12-D.
TINY = {
    "motion": {"duration": 1.0, "size": 0.04},
    "comparison": {
        "algorithms": ["idbo-tuning", "pso"],
        "reference": "idbo-tuning",
        "spaces": ["shared", "per-joint"],
        "budgets": [20],
        "seeds": 2,
        "population": 10,
    },
    "execution": {"workers": 1},
}
TABLES = ("results.csv", "runs.csv", "curves.csv", "tests.json", "tuners.md")


def tiny(**comparison):
    cfg = shipped_config("tuners", "quick").override(TINY)
    return cfg.override({"comparison": comparison}) if comparison else cfg


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("tuners") / "tiny"
    seen = []
    res = run_tuners(out, tiny(), figures=True, extra_formats=(), progress=seen.append)
    return res, out, seen


def _rows(path):
    return list(csv.DictReader(open(path, encoding="utf-8")))


def test_tiny_campaign_writes_its_tables(tiny_run):
    res, out, seen = tiny_run
    assert [p.done for p in seen] == list(range(1, 9)) and seen[-1].total == 8
    for name in (*TABLES, "config.json", "convergence_shared.png", "convergence_per-joint.png"):
        assert (out / name).is_file(), name
    rows = _rows(out / "results.csv")
    assert [(r["space"], r["algorithm"], r["dim"]) for r in rows] == [
        ("shared", "idbo-tuning", "2"),
        ("shared", "pso", "2"),
        ("per-joint", "idbo-tuning", "12"),
        ("per-joint", "pso", "12"),
    ]
    runs = _rows(out / "runs.csv")
    # equal simulation budgets: every run simulates exactly its budget
    assert len(runs) == 8 and {r["simulations"] for r in runs} == {"20"}
    for r in rows:
        costs = [
            float(x["cost"]) for x in runs if (x["space"], x["algorithm"]) == (r["space"], r["algorithm"])
        ]
        assert float(r["median"]) == np.median(costs) and float(r["best"]) == min(costs)
    # the curves are non-increasing and end at the final cost
    for (_, b, _), results in res.results.items():
        for r in results:
            grid = np.arange(1, b + 1)
            curve = r.best_at(grid, "f")
            assert np.all(np.diff(curve) <= 0) and curve[-1] == r.f
    md = (out / "tuners.md").read_text()
    assert "Closing note" in md and "12-D" in md and "Friedman" not in md  # two algorithms: no Friedman


def test_table_values_equal_a_task_rerun_by_hand_and_a_fresh_simulation(tiny_run):
    res, out, _ = tiny_run
    cfg = res.config
    cell = ("per-joint", 20, "pso")
    config = task_config(cfg, cell)
    _problem.cache_clear()
    record = run_task(config, (cfg.comparison.seed, 1))
    runs = [
        r
        for r in _rows(out / "runs.csv")
        if (r["space"], r["algorithm"], r["seed"]) == ("per-joint", "pso", "1")
    ]
    assert float(runs[0]["cost"]) == record["result"]["f"]
    assert runs[0]["x"] == " ".join(repr(v) for v in record["x"].values())
    # independent of the optimiser: simulate the reported gains afresh and score them
    scenario, template = _problem.__wrapped__(
        __import__("json").dumps(config["problem"], sort_keys=True, allow_nan=True)
    )
    ctrl = build_space(template, "per-joint", config).decode(np.array(list(record["x"].values())), 6)
    again = Cost(**config["cost"])(scenario.simulate([ctrl]))[0]
    assert again == pytest.approx(record["result"]["f"], rel=1e-12)
    assert np.isfinite(again) and again > 0


def test_resume_after_an_interrupt_gives_byte_identical_tables(tiny_run, tmp_path):
    _, full, _ = tiny_run
    part = tmp_path / "part"

    class Interrupt(Exception):
        pass

    def stop_after(n):
        def cb(p):
            if not p.resumed and p.done >= n:
                raise Interrupt

        return cb

    with pytest.raises(Interrupt):
        run_tuners(part, tiny(), figures=False, progress=stop_after(3))
    assert len(list((part / "checkpoint" / "tasks").glob("*__seed*.json"))) == 3
    with pytest.raises(ConfigError, match="resume"):
        run_tuners(part, tiny(), figures=False)
    with pytest.raises(ConfigError, match="other settings"):
        run_tuners(part, tiny(seeds=3), figures=False, resume=True)
    seen = []
    run_tuners(part, tiny(), figures=False, resume=True, progress=seen.append)
    assert sum(p.resumed for p in seen) == 3 and len(seen) == 8
    for name in TABLES:
        assert (part / name).read_bytes() == (full / name).read_bytes(), name


def test_statistics_table_has_its_shape_and_valid_p_values(tmp_path):
    cfg = tiny(algorithms=["idbo-tuning", "pso", "random"], spaces=["shared"], seeds=3)
    res = run_tuners(tmp_path / "stats", cfg, figures=False)
    table = statistics_table(res, "shared", 20)
    assert [r["algorithm"] for r in table] == sorted(
        ("idbo-tuning", "pso", "random"),
        key=lambda a: next(r["mean_rank"] for r in table if r["algorithm"] == a),
    )
    assert sum(r["mean_rank"] for r in table) == pytest.approx(6.0)  # ranks 1..3 per seed
    ref = [r for r in table if r["algorithm"] == "idbo-tuning"]
    assert ref[0]["verdict"] == "reference" and ref[0]["pvalue_holm"] is None  # no p-value against itself
    for r in table:
        if r["verdict"] != "reference":
            assert 0.0 <= r["pvalue_holm"] <= 1.0
            assert r["verdict"] in ("better", "worse", "no significant difference")
    # Friedman recomputed from the final costs in runs.csv
    runs = _rows(tmp_path / "stats" / "runs.csv")
    M = np.array(
        [[float(r["cost"]) for r in runs if r["algorithm"] == a] for a in ("idbo-tuning", "pso", "random")]
    ).T
    fr = res.tests["friedman"]["shared/20"]
    assert fr["pvalue"] == pytest.approx(friedmanchisquare(*M.T).pvalue, rel=1e-12)
    assert 0.0 <= fr["pvalue"] <= 1.0 and fr["n_blocks"] == 3
    ranks = rankdata(M, axis=1).mean(axis=0)
    for a, rank in zip(("idbo-tuning", "pso", "random"), ranks, strict=True):
        assert fr["mean_ranks"][a] == pytest.approx(rank)
    summary = tuners_summary(res, "tiny")
    assert len(summary.tables) == 1 and len(summary.tables[0].rows) == 3
    assert summary.tables[0].columns[-1] == "idbo-tuning vs it"


def test_shipped_budgets():
    full, quick = shipped_config("tuners", "full"), shipped_config("tuners", "quick")
    assert full.experiment == EXPERIMENT_ID == get_experiment("tuners").id
    c = full.comparison
    assert c.budgets == [330, 3000] and c.seeds >= 10 and c.spaces == ["shared", "per-joint", "rules"]
    assert {"idbo", "idbo-tuning", "dbo", "gwo", "bka", "pso", "de", "cmaes", "random", "tpe", "gp"} <= set(
        c.algorithms
    )
    assert full.motion.kind == "paper_circle" and full.simulation.sensing.delay > 0
    q = quick.comparison
    assert quick.motion.kind == "cartesian" and quick.motion.duration <= 4.0
    assert max(q.budgets) * q.seeds * len(q.algorithms) * len(q.spaces) <= 1500
    assert quick.simulation.sensing == full.simulation.sensing
    # the model's defaults are the full budget: a file that names only the experiment runs it
    assert TunersConfig().identity() == full.identity()
    assert parse_config({"experiment": "tuners"}, "x").simulation.sensing == REALISTIC_LOOP
    assert REALISTIC_LOOP == shipped_config("table4-v2", "full").simulation.sensing  # Table 4 v2's loop
    v2 = shipped_config("table4-v2", "full").optimizer
    assert (full.comparison.kp_bounds, full.comparison.kd_bounds) == (v2.kp_bounds, v2.kd_bounds)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            {"reference": "cmaes-pycma"},
            r"comparison.reference = 'cmaes-pycma': must be one of comparison.algorithms",
        ),
        ({"algorithms": ["idbo", "nope"]}, r"comparison.algorithms = \[.*\]: unknown 'nope'"),
        ({"budgets": [330, 330]}, r"comparison.budgets = \[330, 330\]: has duplicates"),
        ({"budgets": [5]}, r"comparison.budgets\[0\] = 5: must be an? \w+ >= 10"),
        ({"spaces": ["diagonal"]}, r"comparison.spaces\[0\] = \"diagonal\""),
        ({"seeds": 1}, r"comparison.seeds = 1: must be an integer >= 2"),
        ({"kp_bounds": [10.0, 1.0]}, r"comparison.kp_bounds = \[10.0, 1.0\]: must be \[lower, upper\]"),
    ],
)
def test_bad_comparison_is_one_line(change, message):
    with pytest.raises(ConfigError, match=message) as info:
        parse_config({"experiment": "tuners", "comparison": change}, "my.toml")
    assert "\n" not in str(info.value) and str(info.value).startswith("config my.toml: ")


def test_a_budget_some_algorithm_cannot_spend_is_refused_before_the_runs(tmp_path):
    from armtune.experiments.tuners import preflight

    cfg = tiny(algorithms=["idbo-tuning", "gp"], spaces=["shared", "rules"])
    with pytest.raises(
        ConfigError, match=r"comparison.budgets = \[20\]: gp needs at least 58 simulations in "
    ):
        run_tuners(tmp_path / "x", cfg)
    assert not (tmp_path / "x").exists()
    preflight(tiny(algorithms=["idbo-tuning", "gp"], spaces=["shared"], budgets=[60]))


@pytest.mark.slow
def test_ray_gives_the_local_tables(tiny_run, tmp_path):
    pytest.importorskip("ray")
    _, local, _ = tiny_run
    run_tuners(tmp_path / "ray", tiny(), figures=False, executor="ray", workers=2)
    for name in TABLES:
        assert (tmp_path / "ray" / name).read_bytes() == (local / name).read_bytes(), name


def test_the_shipped_problem_has_an_interior_optimum():
    """On the realistic loop the delay and the lag bound the gains: on a grid of the shared gains the
    quick problem's minimum lies inside the box, and the box's upper corner (where the paper's loop puts
    every optimum) is far worse."""
    import json

    cfg = shipped_config("tuners", "quick")
    config = task_config(cfg, ("shared", 60, "pso"))
    scenario, template = _problem(json.dumps(config["problem"], sort_keys=True, allow_nan=True))
    kp, kd = np.linspace(0, 8000, 11), np.linspace(0, 250, 11)
    ctrls = [template.with_gains(float(a), float(b)) for a in kp for b in kd]
    cost = Cost(**config["cost"])(scenario.simulate(ctrls, step_check="off")).reshape(11, 11)
    i, j = np.unravel_index(np.argmin(cost), cost.shape)
    assert 0 < i < 10 and 0 < j < 10, (kp[i], kd[j])
    assert cost[-1, -1] > 100 * cost[i, j]


def test_a_process_pool_after_simulating_here_gives_the_same_tables(tiny_run, tmp_path):
    """The tiny run simulated in this process (its kernel's OpenMP threads are up, as after Table 4 in
    one reproduce); a 2-worker pool must still run (spawned workers: a forked one dies at its first
    parallel region) and write the same tables."""
    _, serial, _ = tiny_run
    run_tuners(tmp_path / "pool", tiny(), figures=False, workers=2)
    for name in TABLES:
        assert (tmp_path / "pool" / name).read_bytes() == (serial / name).read_bytes(), name


def test_tuners_v1_keeps_the_cmaes_package_step_size_in_its_cmaes():
    # the CMA-ES default moved to pycma's step-size rate with table1-v3; tuners-v1 keeps its definition
    cfg = tiny(algorithms=["idbo-tuning", "cmaes"], budgets=[12], spaces=["shared"])
    assert cfg.experiment == "tuners-v1"
    assert task_config(cfg, ("shared", 12, "cmaes"))["params"] == {"step_size": "cmaes"}
    assert "params" not in task_config(cfg, ("shared", 12, "idbo-tuning"))  # the other tasks as before
    config = task_config(cfg, ("shared", 12, "cmaes"))
    record = run_task(config, (cfg.comparison.seed, 0))
    assert record["result"]["params"]["step_size"] == "cmaes"
    assert record["simulations"] == 12 == record["result"]["n_evals"]
