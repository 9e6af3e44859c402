"""The shared sections of the comparison reports against independent computations: the metric record
and the IAE bars against the trapezoid of the recorded error, the robustness table against numpy's
statistics, the words against the config's own numbers and the template landscapes against one simulation
per cell."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pytest

from armtune.control import ComputedTorquePD
from armtune.sim.scenario import ScenarioConfig, SimulationSection
from armtune.sim.sensing import REALISTIC
from armtune.tuning.problem import Cost
from armtune.tuning.recipes import template_landscapes
from armtune.tuning.row_tables import (
    box_words,
    iae_bars,
    loop_words,
    metric_record,
    robustness_table,
    tuner_words,
    tuning_words,
)
from armtune.tuning.rows import RowTotals
from armtune.tuning.sections import OptimizerV2Section

MOTION = {"kind": "sinusoid", "duration": 1.0, "amplitude": 0.2, "frequency": 0.5}


@pytest.fixture(scope="module")
def scenario():
    return ScenarioConfig.model_validate({"motion": MOTION, "disturbance": {"preset": "none"}}).build()


@pytest.fixture(scope="module")
def runs(scenario):
    pds = [ComputedTorquePD(kp=100.0, kd=20.0), ComputedTorquePD(kp=400.0, kd=40.0)]
    batch = scenario.simulate(pds, record=True)
    return {"soft": batch.select(0), "stiff": batch.select(1)}


def _trapezoid_iae(run) -> np.ndarray:
    e = np.abs(run.q[0] - run.q_ref)
    return ((e[1:] + e[:-1]) / 2 * np.diff(run.t)[:, None]).sum(axis=0)


def test_metric_record_and_bars_are_the_trapezoid_of_the_error(runs):
    record = metric_record(runs, ("IAE",))
    for row, run in runs.items():
        iae = _trapezoid_iae(run)
        np.testing.assert_allclose(record[row]["IAE"]["joints"], iae, rtol=1e-9)
        assert record[row]["IAE"]["total"] == pytest.approx(iae.sum(), rel=1e-9)
    bars = iae_bars(runs, {"soft": "soft (label)"})
    assert list(bars) == ["soft (label)", "stiff"]
    np.testing.assert_allclose(bars["stiff"], _trapezoid_iae(runs["stiff"]), rtol=1e-9)
    assert record["stiff"]["IAE"]["total"] < record["soft"]["IAE"]["total"]


def test_row_totals_read_candidate_zero(runs):
    class Rows(RowTotals):
        pass

    rows = Rows()
    rows.runs = runs
    assert rows.total("soft", "IAE") == pytest.approx(_trapezoid_iae(runs["soft"]).sum(), rel=1e-9)
    np.testing.assert_allclose(rows.per_joint("stiff", "IAE"), _trapezoid_iae(runs["stiff"]), rtol=1e-9)
    assert rows.stopped("soft") == ""


def test_robustness_table_is_numpys_statistics():
    iae = np.array([1.0, 2.0, 4.0, 5.0])
    lines = robustness_table(
        {"PD": {"IAE": iae, "ok": np.array([1.0, 1.0, 0.0, 1.0])}},
        [("IAE", "mean"), ("IAE", "std"), ("IAE", "max")],
    )
    assert lines[0] == "| controller | IAE mean | IAE std | IAE max | runs ok |"
    assert lines[1] == "|---|---|---|---|---|"
    mean, std = float(np.mean(iae)), float(np.sqrt(np.mean((iae - 3.0) ** 2)))
    assert mean == 3.0 and std == pytest.approx(1.5811, abs=1e-4)
    assert lines[2] == "| PD | 3 | 1.581 | 5 | 3/4 |"


def test_words_carry_the_configs_numbers():
    cfg = ScenarioConfig(simulation=SimulationSection(sensing=REALISTIC))
    s, o = cfg.simulation.sensing, OptimizerV2Section()
    words = loop_words(cfg)
    assert words.startswith(f"Plant: {cfg.robot.name}, armature {cfg.robot.armature:g} kg m^2")
    assert f"low-pass {s.velocity_cutoff:g} Hz" in words and words.endswith(
        f"lag {s.actuator_tau * 1e3:g} ms"
    )
    assert tuner_words(o) == (
        f"Cost: IAE + 1e-07 x torque-rate integral; tuner {o.name}, population {o.population}, "
        f"{o.iterations} iterations"
    )
    heavier = o.model_copy(update={"feedback_weight": 0.5, "effort_weight": 2.0})
    assert " + 0.5 x feedback effort + 2 x effort;" in tuner_words(heavier)
    assert box_words([0.0, 8000.0], [0.0, 250.0]) == "Kp in [0, 8000], Kd in [0, 250]"


def test_tuning_words_are_the_budget():
    @dataclass
    class Optimizer:
        n_evals: int = 330
        n_iters: int = 10

    @dataclass
    class Tuning:
        optimizer: Optimizer = field(default_factory=Optimizer)
        simulations: int = 331
        failures: int = 2

    t: Any = Tuning()
    assert tuning_words(t) == "330 evaluations in 10 iterations (2 candidates stopped as failed)"
    assert tuning_words(t, simulations=True) == (
        "330 evaluations in 10 iterations, 331 simulations (2 candidates stopped as failed)"
    )


def test_template_landscapes_are_one_simulation_per_cell(scenario):
    kp, kd, cost, notes = np.array([50.0, 300.0]), np.array([10.0, 30.0]), Cost("IAE"), []
    templates = {"PD": ComputedTorquePD(kp=1.0, kd=1.0)}
    (land,) = template_landscapes(scenario, templates, kp, kd, cost, notes.append).values()
    assert [n.stage for n in notes] == ["landscape of the PD template (4 cells)"]
    for i, p in enumerate(kp):
        for k, d in enumerate(kd):
            own = float(cost(scenario.simulate([ComputedTorquePD(kp=p, kd=d)]))[0])
            assert land.cost[i, k] == pytest.approx(own, rel=1e-12)


def test_robustness_section_is_its_heading_and_table_or_nothing():
    from armtune.tuning.row_tables import robustness_section
    from armtune.tuning.sections import RobustnessSection

    draws = {"PD": {"IAE": np.array([1.0, 3.0]), "ok": np.array([1.0, 1.0])}}
    rb = RobustnessSection(seeds=2, mass_spread=0.125)
    heading, table = robustness_section(draws, rb, [("IAE", "mean")], "mass (same gains)")
    assert heading == "## Robustness: 2 disturbance seeds x +-12.5 % mass (same gains)"
    assert table == robustness_table(draws, [("IAE", "mean")]) and table[2] == "| PD | 2 | 2/2 |"
    assert robustness_section({}, rb, [("IAE", "mean")], "mass") == []


def test_tuning_lines_name_the_cost_and_the_feasibility_of_the_constrained_ones():
    from armtune.tuning.row_tables import tuning_lines

    @dataclass
    class Optimizer:
        n_evals: int = 40
        n_iters: int = 4

    @dataclass
    class Tuning:
        cost: float
        feasible: bool
        optimizer: Optimizer = field(default_factory=Optimizer)
        failures: int = 0

    tunings: Any = {"free": Tuning(0.123456, False), "held": Tuning(2.0, False), "met": Tuning(1.5, True)}
    words = "40 evaluations in 4 iterations (0 candidates stopped as failed)"
    assert tuning_lines(tunings, ["held", "met"]) == [
        f"- free: {words}, cost 0.1235.",
        f"- held: {words}, cost 2, feasible: no.",
        f"- met: {words}, cost 1.5, feasible: yes.",
    ]
