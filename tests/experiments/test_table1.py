"""The Table 1 experiment: outputs, the paper's values under its penalty, checkpoint and resume."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from armtune.errors import ConfigError
from armtune.experiments.table1 import Table1Config, run_table1

CFG = {
    "runs": 2,
    "evals": 600,
    "seed": 3,
    "algorithms": ("idbo", "dbo", "gwo", "bka"),
    "problems": ("three-bar-truss", "pressure-vessel"),
    "handling": ("deb", "paper-penalty"),
}


def small(**kw):
    return Table1Config(**{**CFG, **kw})


def test_outputs_and_tables(tmp_path):
    seen = []
    res = run_table1(tmp_path / "t1", small(), figures=False, progress=seen.append)
    assert [p.done for p in seen] == list(range(1, 33)) and seen[-1].total == 32
    assert not any(p.resumed for p in seen)
    for name in ("config.json", "table1.csv", "runs.csv", "tests.json", "table1.md"):
        assert (tmp_path / "t1" / name).is_file()
    rows = list(csv.DictReader(open(tmp_path / "t1" / "table1.csv")))
    assert len(rows) == 2 * 2 * 4
    runs = list(csv.DictReader(open(tmp_path / "t1" / "runs.csv")))
    assert len(runs) == 32 and {r["n_evals"] for r in runs} <= {"600", "570"}
    r = res.row("deb", "three-bar-truss", "gwo")
    fs = [x.f for x in res.results[("deb", "three-bar-truss", "gwo")]]
    assert r["best"] == min(fs) and r["known_optimum"] == 263.8958434 and r["runs"] == 2
    r = res.row("paper-penalty", "pressure-vessel", "idbo")
    assert r["paper_value"] == 753.5014127 and not r["feasible_at_best_fitness"]
    md = (tmp_path / "t1" / "table1.md").read_text()
    assert "**INFEASIBLE**" in md and "Closing note" in md and "753.5014127" in md
    cfg = json.loads((tmp_path / "t1" / "config.json").read_text())
    assert cfg["config"]["runs"] == 2 and cfg["algorithms"]["idbo"]["good_point_set"] is True
    assert cfg["handling"]["paper-penalty"] == {
        "name": "paper-penalty",
        "weight": 1000.0,
        "exponent": 2.0,
        "scaled": False,
    }


def test_resume_gives_bit_identical_results(tmp_path):
    full = run_table1(tmp_path / "full", small(), figures=False)
    part = tmp_path / "part"

    class Interrupt(Exception):
        pass

    def stop_after(n):
        def cb(p):
            if not p.resumed and p.done >= n:
                raise Interrupt

        return cb

    with pytest.raises(Interrupt):
        run_table1(part, small(), figures=False, progress=stop_after(11))
    assert len(list((part / "checkpoint" / "tasks").glob("*__run*.json"))) == 11
    with pytest.raises(ConfigError, match="resume"):
        run_table1(part, small(), figures=False)
    seen = []
    resumed = run_table1(part, small(), figures=False, resume=True, progress=seen.append)
    assert sum(p.resumed for p in seen) == 11 and len(seen) == 32
    for name in ("table1.csv", "runs.csv", "tests.json", "table1.md"):
        assert (part / name).read_bytes() == (tmp_path / "full" / name).read_bytes(), name
    for cell, runs in full.results.items():
        for a, b in zip(runs, resumed.results[cell], strict=True):
            np.testing.assert_array_equal(a.x, b.x)
            assert a.fitness == b.fitness


def test_resume_with_other_settings_is_refused(tmp_path):
    run_table1(tmp_path / "a", small(), figures=False)
    with pytest.raises(ConfigError, match="evals"):
        run_table1(tmp_path / "a", small(evals=900), figures=False, resume=True)
    res = run_table1(tmp_path / "a", small(evals=900), figures=False, overwrite=True)
    assert res.config.evals == 900


def test_workers_do_not_change_results(tmp_path):
    cfg = small(algorithms=("idbo", "gwo", "pso"), problems=("three-bar-truss",), handling=("deb",))
    a = run_table1(tmp_path / "one", cfg, figures=False)
    b = run_table1(tmp_path / "two", cfg, figures=False, workers=2)
    assert (tmp_path / "one" / "runs.csv").read_bytes() == (tmp_path / "two" / "runs.csv").read_bytes()
    for cell, runs in a.results.items():
        assert [r.f for r in runs] == [r.f for r in b.results[cell]]


def test_bad_configuration():
    with pytest.raises(ConfigError, match=r"algorithms = .*unknown 'woa'"):
        Table1Config(algorithms=("idbo", "woa"))
    with pytest.raises(ConfigError, match="runs"):
        Table1Config(runs=0)
    with pytest.raises(ConfigError, match="handling"):
        Table1Config(handling=("lagrange",))
    with pytest.raises(ConfigError, match="table1-v3 or one of table1-v2"):
        Table1Config(experiment="table1-v1")


def test_v2_runs_cmaes_with_the_package_step_size_and_v3_with_pycmas(tmp_path):
    from armtune.campaign import task_rng
    from armtune.optim import minimize
    from armtune.problems import get_problem

    assert Table1Config().experiment == "table1-v3"
    assert Table1Config().params_for("cmaes") == {}
    assert Table1Config(experiment="table1-v2").params_for("cmaes") == {"step_size": "cmaes"}
    for a in ("idbo", "de", "cmaes-pycma"):  # nothing else moves between v2 and v3
        assert Table1Config(experiment="table1-v2").params_for(a) == Table1Config().params_for(a)
    kw = {"algorithms": ("cmaes",), "problems": ("three-bar-truss",), "handling": ("deb",)}
    v2 = run_table1(tmp_path / "v2", small(experiment="table1-v2", **kw), figures=False)
    v3 = run_table1(tmp_path / "v3", small(**kw), figures=False)
    for res, step_size in ((v2, "cmaes"), (v3, "pycma")):
        cfg = json.loads((res.out_dir / "config.json").read_text())
        assert cfg["experiment"] == res.config.experiment
        assert cfg["algorithms"]["cmaes"]["step_size"] == step_size
        for i, run in enumerate(res.results[("deb", "three-bar-truss", "cmaes")]):
            ref = minimize(
                get_problem("three-bar-truss"),
                "cmaes",
                rng=task_rng((CFG["seed"], i)),
                max_evals=CFG["evals"],
                step_size=step_size,
            )
            assert run.params["step_size"] == step_size
            assert (run.f, run.n_evals) == (ref.f, ref.n_evals)
            np.testing.assert_array_equal(run.x, ref.x)
    assert (tmp_path / "v2" / "table1.md").read_text().startswith("# Table 1 redone (table1-v2)")
    assert [r.f for r in v2.results[("deb", "three-bar-truss", "cmaes")]] != [
        r.f for r in v3.results[("deb", "three-bar-truss", "cmaes")]
    ]
