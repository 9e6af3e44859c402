"""The batched (Kp, Kd) landscape equals cell-by-cell simulations; failed cells are labelled."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from armtune.analysis.stability import LoopParameters, linearise, stability_region
from armtune.control import ComputedTorquePD
from armtune.errors import OptimizationError
from armtune.robot import xarm6
from armtune.sim.scenario import Scenario, SimulationSection
from armtune.tuning.cost_landscape import Landscape, landscape
from armtune.tuning.problem import Cost

from ..helpers import XARM_STEP, out_and_back_motion

KP = np.array([40.0, 150.0, 600.0])
KD = np.array([8.0, 60.0, 2400.0])  # Kd dt = 2.4 > 2: the sampled loop is unstable


@pytest.fixture(scope="module")
def scenario():
    # no torque limits: saturation would hold the unstable cells in a bounded limit cycle
    arm = xarm6(armature=0.05).replace(effort_limit=np.full(6, np.inf))
    motion = out_and_back_motion(arm.configurations["ready"], XARM_STEP, 2.0)
    plant = arm.replace(viscous=np.full(6, 0.1), coulomb=np.full(6, 0.05))
    # the grid holds cells beyond the sampled loop's limit on purpose: no step-size refusal
    off = SimulationSection(step_check="off")
    return Scenario(plant=plant, nominal=arm, reference=motion, simulation=off)


class CountingScenario:
    """Any object with ``simulate`` and ``nominal``: records the batch sizes it was called with."""

    def __init__(self, inner: Scenario) -> None:
        self.inner = inner
        self.nominal = inner.nominal
        self.calls: list[int] = []

    def simulate(self, controllers):
        self.calls.append(len(controllers))
        return self.inner.simulate(controllers)


@pytest.fixture(scope="module")
def grid(scenario):
    counting = CountingScenario(scenario)
    cost = Cost("IAE", effort_weight=1e-6)
    return landscape(counting, ComputedTorquePD(), KP, KD, cost), counting, cost


def test_cells_equal_individual_simulations(scenario, grid):
    land, counting, cost = grid
    assert counting.calls == [9]
    assert land.shape == (3, 3) and land.metric == "IAE" and land.units == ("1/s^2", "1/s")
    for i, kp in enumerate(KP):
        for k, kd in enumerate(KD):
            res = scenario.simulate([ComputedTorquePD(kp=kp, kd=kd)])
            assert land.status[i, k] == res.status[0]
            expected = cost(res)[0]
            if np.isfinite(expected):
                assert land.cost[i, k] == expected  # bit for bit
            else:
                assert land.cost[i, k] == np.inf


def test_failed_cells_are_labelled_and_the_minimum_is_found(grid):
    land, _, _ = grid
    assert land.ok[:, :2].all() and not land.ok[:, 2].any()
    assert {s for _, _, s in land.failed} <= {"diverged", "error_bound", "limit_violated"}
    assert len(land.failed) == 3 and all(kd == 2400.0 for _, kd, _ in land.failed)
    i, k = land.argmin
    finite = land.cost[land.ok]
    assert land.cost[i, k] == finite.min()
    assert land.best == (KP[i], KD[k], finite.min())
    assert land.cell_distance(KP[i], KD[k]) == 0 and land.cell_distance(0.0, 1e4) == max(i, 2 - k)
    frame = land.to_frame()
    assert len(frame) == 9 and list(frame.columns) == ["kp", "kd", "cost", "status"]
    assert (frame["status"] != "ok").sum() == 3
    row = frame[(frame.kp == KP[1]) & (frame.kd == KD[0])].iloc[0]
    assert row.cost == land.cost[1, 0]


def test_simulated_failures_are_where_the_linear_loop_is_unstable(scenario, grid):
    land, _, _ = grid
    lin = linearise(scenario.plant, scenario.reference, ComputedTorquePD(), nominal=scenario.nominal)
    region = stability_region(lin, LoopParameters(dt=scenario.reference.dt), KP, KD)
    np.testing.assert_array_equal(region.stable, land.ok)


def test_nonfinite_cost_of_a_finished_run_is_labelled():
    result = SimpleNamespace(status=("ok", "ok", "diverged", "ok"))
    fake = SimpleNamespace(simulate=lambda controllers: result)
    land = landscape(
        fake, ComputedTorquePD(), [1.0, 2.0], [3.0, 4.0], cost=lambda r: np.array([1.0, np.nan, np.inf, 0.5])
    )
    np.testing.assert_array_equal(land.status, [["ok", "nonfinite_cost"], ["diverged", "ok"]])
    np.testing.assert_array_equal(land.cost, [[1.0, np.inf], [np.inf, 0.5]])
    assert land.argmin == (1, 1) and land.minimum_on_edge()
    everything_failed = Landscape(
        np.array([1.0]), np.array([1.0]), np.array([[np.inf]]), np.array([["diverged"]]), "IAE", "pd"
    )
    assert everything_failed.argmin is None
    with pytest.raises(OptimizationError, match="every cell"):
        _ = everything_failed.best


def test_bad_inputs():
    fake = SimpleNamespace(simulate=lambda controllers: None)
    with pytest.raises(OptimizationError, match="kd axis"):
        landscape(fake, ComputedTorquePD(), [1.0, 2.0], [3.0, 3.0])
    with pytest.raises(OptimizationError, match="kp axis"):
        landscape(fake, ComputedTorquePD(), [-1.0, 2.0], [3.0])
    with pytest.raises(OptimizationError, match="simulate"):
        landscape(object(), ComputedTorquePD(), [1.0], [1.0])
    with pytest.raises(OptimizationError, match="with_gains"):
        landscape(fake, object(), [1.0], [1.0])


def test_the_simulator_crosses_the_predicted_kd_limit(scenario):
    # the ideal-velocity computed-torque loop loses stability near Kd = 2 / dt; the simulated arm
    # (RK4, Coriolis, friction) tracks on the stable side 2 % below the predicted edge and fails 2 % above
    lin = linearise(scenario.plant, scenario.reference, ComputedTorquePD(), nominal=scenario.nominal)
    region = stability_region(lin, LoopParameters(dt=scenario.reference.dt), [150.0, 151.0], [1800.0, 2200.0])
    edge = region.boundary(tol=1e-9)
    kd_c = edge[np.argmin(edge[:, 0]), 1]
    assert 1900.0 < kd_c < 2100.0
    land = landscape(scenario, ComputedTorquePD(), [150.0], [0.98 * kd_c, 1.02 * kd_c])
    assert land.ok.tolist() == [[True, False]]


def test_landscape_figure_has_the_heat_map_boundary_box_and_tuned_point(scenario, grid, tmp_path):
    from matplotlib.collections import QuadMesh
    from matplotlib.contour import ContourSet
    from matplotlib.patches import Rectangle

    from armtune.plotting.stability import landscape_figure

    land, _, _ = grid
    lin = linearise(scenario.plant, scenario.reference, ComputedTorquePD(), nominal=scenario.nominal)
    region = stability_region(lin, LoopParameters(dt=1e-3), np.linspace(0, 700, 8), np.linspace(0, 2600, 27))
    fig = landscape_figure(land, tuned=(150.0, 60.0), box=((0.0, 200.0), (0.0, 200.0)), region=region)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "Kp [1/s^2]" and ax.get_ylabel() == "Kd [1/s]"
    assert fig.axes[1].get_ylabel() == "log10 IAE"
    assert any(isinstance(c, QuadMesh) for c in ax.collections)
    contours = [c for c in ax.collections if isinstance(c, ContourSet)]
    lines = [c for c in contours if not c.filled]
    assert len(lines) == 1 and list(lines[0].levels) == [1.0]
    # the drawn boundary is where the region flips: Kd ~ 2 / dt = 2000, Kd ~ Kp dt / 2 and Kp = 0
    v = np.concatenate([p.vertices for p in lines[0].get_paths()])
    near_top = np.abs(v[:, 1] - 2000.0) < 100.0
    assert near_top.sum() >= 5 and np.all(near_top | (v[:, 0] <= 100.0) | (v[:, 1] <= 100.0))
    assert any(isinstance(p, Rectangle) and p.get_width() == 200.0 for p in ax.patches)
    tuned = [ln for ln in ax.get_lines() if ln.get_label() == "tuned"]
    assert len(tuned) == 1 and tuple(tuned[0].get_xydata()[0]) == (150.0, 60.0)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["failed (no finite cost)", "grid minimum", "stability boundary", "search box", "tuned"]
    path = land.plot(tmp_path / "landscape.png", tuned=(150.0, 60.0), region=region, extra_formats=("svg",))
    assert path.stat().st_size > 10_000 and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "stability boundary" in (tmp_path / "landscape.svg").read_text()
