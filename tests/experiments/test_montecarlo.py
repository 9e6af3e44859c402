"""The Monte-Carlo experiment: statistics against hand computations, draws against direct simulations,
chunking and executor independence, and a byte-identical resume after an interrupt."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from armtune import simulate
from armtune.analysis.risk import ordering_probabilities, tail_statistics
from armtune.campaign import LocalExecutor
from armtune.disturbances import make_disturbance
from armtune.errors import ConfigError
from armtune.experiments.montecarlo import (
    ORDER_EVENT,
    ORDERINGS,
    ROWS,
    STUDY,
    MonteCarloConfig,
    controller_gains,
    lightest_plant,
    run_montecarlo,
)
from armtune.experiments.registry import parse_config, shipped_config
from armtune.experiments.table4 import run_table4
from armtune.robot.mismatch import random_mass_mismatch
from armtune.robot.pinocchio import mass_matrix

TINY = MonteCarloConfig(
    motion={"kind": "sinusoid", "duration": 1.0, "amplitude": 0.2, "frequency": 1.0}
).override(
    {
        "optimizer": {"population": 6, "iterations": 2},
        "montecarlo": {"draws": 12, "chunk": 5, "bootstrap": 200},
        "output": {"svg": False},
    }
)
TABLES = ("draws.csv", "statistics.csv", "orderings.csv", "montecarlo.md", "metrics.json", "tuning.json")


class Killed(Exception):
    pass


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    return run_montecarlo(tmp_path_factory.mktemp("mc"), TINY)


# --- statistics -----------------------------------------------------------------------------
def test_ordering_probabilities_against_a_hand_count():
    iae = {
        "PD": np.array([3.0, 3.0, 1.0, 5.0]),
        "fuzzy-PD": np.array([2.0, 4.0, 2.0, 5.0]),
        "DBO-fuzzy-PD": np.array([1.0, 1.0, 3.0, 5.0]),
    }
    p = ordering_probabilities(iae, ORDERINGS)
    assert list(p) == [ORDER_EVENT, "DBO-fuzzy-PD < fuzzy-PD", "fuzzy-PD < PD", "DBO-fuzzy-PD < PD"]
    assert p[ORDER_EVENT]["count"] == 1 and p[ORDER_EVENT]["probability"] == 0.25
    assert p["DBO-fuzzy-PD < fuzzy-PD"]["count"] == 2
    assert p["fuzzy-PD < PD"]["count"] == 1
    assert p["DBO-fuzzy-PD < PD"]["count"] == 2
    assert all(v["n"] == 4 for v in p.values())


# --- the run ------------------------------------------------------------------------------
def test_tiny_run_writes_consistent_tables(tiny_run):
    res, out = tiny_run, tiny_run.out_dir
    for name in (*TABLES, "iae_cdf.png", "config.json"):
        assert (out / name).stat().st_size > 100, name
    with open(out / "draws.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [int(r["draw"]) for r in rows] == list(range(12))
    for row in ROWS:
        iae = np.array([float(r[f"IAE_{row}"]) for r in rows])
        np.testing.assert_array_equal(iae, res.iae[row])
        assert res.ok[row].all() and np.all(np.isfinite(iae)) and np.all(iae > 0)
        assert np.unique(iae).size == 12  # every draw differs
        s = tail_statistics(iae)
        st = res.statistics[row]
        assert {k: st[k]["value"] for k in s} == s
        assert st["cvar95"]["value"] >= st["p95"]["value"] >= np.median(iae)
        for v in st.values():
            assert v["ci_low"] <= v["ci_high"]
    count = sum(float(r["IAE_DBO-fuzzy-PD"]) < float(r["IAE_fuzzy-PD"]) < float(r["IAE_PD"]) for r in rows)
    assert res.orderings[ORDER_EVENT]["count"] == count
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["orderings"] == json.loads(json.dumps(res.orderings))
    assert res.tuning.optimizer.n_evals == 6 * 3


def test_one_draw_equals_a_direct_simulation(tiny_run):
    res, cfg, k = tiny_run, TINY, 7
    sc = res.scenario
    ref, nominal = sc.reference, sc.nominal
    mass, dist = np.random.SeedSequence(cfg.montecarlo.seed).spawn(cfg.montecarlo.draws)[k].spawn(2)
    mismatch = random_mass_mismatch(np.random.default_rng(mass), nominal.n, spread=0.1)
    plant = mismatch.apply(nominal).replace(viscous=np.full(6, 1.0), coulomb=np.full(6, 1.0))
    d = make_disturbance("paper", T=len(ref.t), n=6, dt=ref.dt, rng=np.random.default_rng(dist))
    opts = sc.options.simulate_options()
    for row in ROWS:
        direct = simulate(plant, ref, [res.controllers[row]], nominal=nominal, disturbance=d, **opts)
        assert direct.metric("IAE")[0] == pytest.approx(res.iae[row][k], rel=1e-13), row
        assert direct.metric("ISE")[0] == pytest.approx(res.ise[row][k], rel=1e-13), row


def test_another_chunking_on_a_process_pool_gives_the_same_draws(tiny_run):
    cfg = TINY.override({"montecarlo": {"chunk": 4}})
    gains = controller_gains(tiny_run.controllers, 6)
    todo = STUDY.tasks(cfg, gains)
    assert [t.id for t in todo] == ["draws-00-04", "draws-04-08", "draws-08-12"]
    with LocalExecutor(workers=2) as ex:
        results = ex.map(todo)
    for row in ROWS:
        iae = np.concatenate([r[row]["IAE"] for r in results])
        np.testing.assert_array_equal(iae, tiny_run.iae[row])


@pytest.mark.slow
def test_the_ray_executor_gives_the_same_tables(tiny_run, tmp_path):
    pytest.importorskip("ray")
    from armtune.campaign import RayExecutor

    cfg = TINY.override({"montecarlo": {"chunk": 3}})
    with RayExecutor(num_cpus=2) as ex:
        res = run_montecarlo(tmp_path, cfg, figures=False, executor=ex)
    for row in ROWS:
        np.testing.assert_array_equal(res.iae[row], tiny_run.iae[row])
    assert len(list((tmp_path / "checkpoint" / "tasks").glob("draws-*.json"))) == 4
    for name in ("draws.csv", "statistics.csv", "orderings.csv"):
        assert (tmp_path / name).read_bytes() == (tiny_run.out_dir / name).read_bytes(), name


def test_interrupt_and_resume_give_byte_identical_tables(tiny_run, tmp_path):
    seen = []

    def stop_after_two(p):
        if p.stage == "draws" and p.done == 2:
            seen.append(p.done)
            raise Killed

    with pytest.raises(Killed):
        run_montecarlo(tmp_path, TINY, figures=False, progress=stop_after_two)
    assert seen == [2]
    assert sorted(f.name for f in (tmp_path / "checkpoint" / "tasks").glob("*.json")) == [
        "draws-00-05.json",
        "draws-05-10.json",
    ]
    assert not (tmp_path / "draws.csv").exists()
    resumed = []
    run_montecarlo(tmp_path, TINY, figures=False, resume=True, progress=resumed.append)
    assert [p.done for p in resumed if p.stage == "draws"] == [0, 1, 2, 3]
    for name in TABLES:
        assert (tmp_path / name).read_bytes() == (tiny_run.out_dir / name).read_bytes(), name


def test_the_controllers_are_table4s(tiny_run, tmp_path):
    t4 = run_table4(tmp_path, TINY.table4_config(), figures=False)
    np.testing.assert_array_equal(t4.tuning.x, tiny_run.tuning.x)
    for row in ROWS:
        assert t4.controllers[row].describe() == tiny_run.controllers[row].describe()


def test_the_lightest_plant_bounds_every_draws_inertia(tiny_run):
    sc = tiny_run.scenario
    light = lightest_plant(TINY, sc.nominal)
    q = sc.reference.q[::100]
    low = np.array([np.diag(mass_matrix(light, qk)) for qk in q])
    for s in range(5):
        m = random_mass_mismatch(np.random.default_rng(s), 6, spread=0.1).apply(sc.nominal)
        assert np.all(np.array([np.diag(mass_matrix(m, qk)) for qk in q]) >= low * (1 - 1e-12))


# --- config ---------------------------------------------------------------------------------
def test_shipped_configs_hold_table4s_sections():
    full, t4 = shipped_config("montecarlo", "full"), shipped_config("table4", "full")
    for key in ("robot", "plant", "motion", "disturbance", "simulation", "controller", "fuzzy", "optimizer"):
        assert getattr(full, key) == getattr(t4, key), key
    assert full.montecarlo.draws == 10000
    quick = shipped_config("montecarlo", "quick")
    assert 100 <= quick.montecarlo.draws <= 1000 and quick.motion.duration <= 2.0


@pytest.mark.parametrize(
    ("section", "match"),
    [
        ({"draws": 0}, r"montecarlo\.draws"),
        ({"mass_spread": 1.0}, r"montecarlo\.mass_spread"),
        ({"confidence": 1.5}, r"montecarlo\.confidence"),
    ],
)
def test_bad_values_are_one_line_errors(section, match):
    with pytest.raises(ConfigError, match=match) as exc:
        parse_config({"experiment": "montecarlo", "montecarlo": section}, "mc.toml")
    assert "\n" not in str(exc.value)


def test_cdf_figure_steps_and_stopped_draws(tmp_path):
    from armtune.plotting.montecarlo import empirical_cdf, plot_iae_cdf

    s, F = empirical_cdf(np.array([3.0, 1.0, np.inf, 2.0]))
    np.testing.assert_array_equal(s, [1.0, 2.0, 3.0, np.inf])
    np.testing.assert_array_equal(F, [0.25, 0.5, 0.75, 1.0])
    x = {"PD": np.array([1.0, 1.1, np.inf]), "DBO-fuzzy-PD": np.array([0.2, 0.21, 0.22])}
    stats = {k: {"p95": {"value": v.max()}, "cvar95": {"value": v.max()}} for k, v in x.items()}
    path = plot_iae_cdf(x, tmp_path / "cdf.png", markers=stats, extra_formats=("svg",))
    assert path.stat().st_size > 1000 and (tmp_path / "cdf.svg").stat().st_size > 1000
    assert "PD (1 stopped)" in (tmp_path / "cdf.svg").read_text()
