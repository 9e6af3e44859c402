"""The cost landscape over a grid of shared gains (Kp, Kd), simulated as one batch.

Every cell of the grid is one controller, ``template.with_gains(kp, kd)``; the whole grid goes to the
scenario's simulator in one call (one compiled-kernel launch, the cells in parallel), and the cost
turns each candidate's metrics into a number. A cell whose simulation fails (diverged, left its joint
limits, broke the error bound) keeps its cost +inf and the simulator's status as its label, so no cell
is ever silently missing.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from armtune.analysis.stability import gain_axis
from armtune.errors import OptimizationError
from armtune.tuning.problem import Cost

__all__ = ["Landscape", "landscape"]

#: The label of a cell that simulated to the end but whose cost is not finite.
NONFINITE = "nonfinite_cost"


@dataclass(frozen=True, eq=False)
class Landscape:
    """Cost over a (Kp, Kd) grid.

    Attributes
    ----------
    kp : ndarray, shape (a,)
    kd : ndarray, shape (b,)
        The grid axes (the template's units).
    cost : ndarray, shape (a, b)
        Cost of the cell ``(kp[i], kd[k])``; +inf where the simulation failed.
    status : ndarray of str, shape (a, b)
        The simulator's status per cell (``"ok"``, ``"diverged"``, ``"limit_violated"``,
        ``"error_bound"``, ``"solver_failed"``), or ``"nonfinite_cost"`` for a cell that ran to the end
        with a non-finite cost.
    metric : str
        What the cost is (e.g. ``"IAE"``).
    controller : str
        The template's class, law and torque mode.
    units : tuple of str
        Units of Kp and Kd.
    wall_time : float
        Time of the batched simulation and scoring [s].
    """

    kp: np.ndarray
    kd: np.ndarray
    cost: np.ndarray
    status: np.ndarray
    metric: str
    controller: str
    units: tuple[str, str] = ("", "")
    wall_time: float = 0.0

    def __post_init__(self) -> None:
        for name in ("kp", "kd", "cost", "status"):
            arr = np.array(getattr(self, name))
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if self.cost.shape != (self.kp.size, self.kd.size) or self.status.shape != self.cost.shape:
            raise OptimizationError(
                f"landscape cost {self.cost.shape} and status {self.status.shape} must both be "
                f"(len(kp), len(kd)) = ({self.kp.size}, {self.kd.size})"
            )

    @property
    def shape(self) -> tuple[int, int]:
        """Grid shape (a, b)."""
        return self.cost.shape

    @property
    def ok(self) -> np.ndarray:
        """Cells with a finite cost, shape (a, b) of bool."""
        return np.isfinite(self.cost)

    @property
    def failed(self) -> list[tuple[float, float, str]]:
        """``(kp, kd, status)`` of every cell without a finite cost."""
        return [
            (float(self.kp[i]), float(self.kd[k]), str(self.status[i, k]))
            for i, k in zip(*np.nonzero(~self.ok), strict=True)
        ]

    @property
    def argmin(self) -> tuple[int, int] | None:
        """Grid index ``(i, k)`` of the cheapest cell (None when every cell failed)."""
        if not self.ok.any():
            return None
        i, k = np.unravel_index(int(np.argmin(np.where(self.ok, self.cost, np.inf))), self.shape)
        return int(i), int(k)

    @property
    def best(self) -> tuple[float, float, float]:
        """``(kp, kd, cost)`` of the cheapest cell."""
        idx = self.argmin
        if idx is None:
            raise OptimizationError("every cell of the landscape failed; there is no minimum")
        return float(self.kp[idx[0]]), float(self.kd[idx[1]]), float(self.cost[idx])

    def cell_distance(self, kp: float, kd: float) -> int:
        """Grid cells between the minimum and the cell nearest to ``(kp, kd)`` (Chebyshev distance)."""
        idx = self.argmin
        if idx is None:
            raise OptimizationError("every cell of the landscape failed; there is no minimum")
        i = int(np.argmin(np.abs(self.kp - kp)))
        k = int(np.argmin(np.abs(self.kd - kd)))
        return max(abs(i - idx[0]), abs(k - idx[1]))

    def minimum_on_edge(self) -> bool:
        """Whether the cheapest cell lies on the border of the grid."""
        idx = self.argmin
        a, b = self.shape
        return idx is not None and (idx[0] in (0, a - 1) or idx[1] in (0, b - 1))

    def to_frame(self) -> pd.DataFrame:
        """One row per cell: kp, kd, cost, status (kp-major order)."""
        KP, KD = np.meshgrid(self.kp, self.kd, indexing="ij")
        return pd.DataFrame(
            {"kp": KP.ravel(), "kd": KD.ravel(), "cost": self.cost.ravel(), "status": self.status.ravel()}
        )

    def plot(self, path: str | Path, **kwargs: Any) -> Path:
        """Write the heat map (:func:`armtune.plotting.stability.plot_landscape`); keywords go there."""
        from armtune.plotting.stability import plot_landscape

        return plot_landscape(self, path, **kwargs)


def _units(template: Any) -> tuple[str, str]:
    try:
        spec = {p.name: p.unit for p in template.param_space()}
    except (AttributeError, TypeError):
        return ("", "")
    return spec.get("kp", ""), spec.get("kd", "")


def _name(template: Any) -> str:
    parts = [f"{k}={getattr(template, k)}" for k in ("law", "mode") if hasattr(template, k)]
    return f"{type(template).__name__}({', '.join(parts)})"


def landscape(
    scenario: Any,
    template: Any,
    kp: Sequence[float] | np.ndarray,
    kd: Sequence[float] | np.ndarray,
    cost: Callable[[Any], np.ndarray] | None = None,
) -> Landscape:
    """Simulate ``template.with_gains(kp_i, kd_k)`` on every grid cell in one batched call.

    Parameters
    ----------
    scenario : object with ``simulate(controllers)``
        What the cells are simulated on (e.g. :class:`armtune.sim.scenario.Scenario`); its ``simulate``
        takes the list of all ``a * b`` controllers and returns a result with ``status`` (length
        ``a * b``) that ``cost`` can score.
    template : Controller
        Any controller with ``with_gains(kp, kd)``; shared scalar gains go to every joint.
    kp, kd : array_like, shape (a,) and (b,)
        Strictly increasing, non-negative grid axes.
    cost : callable, optional
        Result -> cost per candidate, shape (a * b,), +inf for failures (default: :class:`Cost`, the
        integral IAE summed over joints).

    Returns
    -------
    Landscape
    """
    if not callable(getattr(scenario, "simulate", None)):
        raise OptimizationError(f"scenario {type(scenario).__name__} has no simulate(controllers) method")
    if not callable(getattr(template, "with_gains", None)):
        raise OptimizationError(f"template {type(template).__name__} has no with_gains(kp, kd) method")
    kp = gain_axis(kp, "landscape kp", at_least=1, error=OptimizationError)
    kd = gain_axis(kd, "landscape kd", at_least=1, error=OptimizationError)
    cost = Cost() if cost is None else cost
    controllers = [template.with_gains(float(p), float(d)) for p in kp for d in kd]
    t0 = time.perf_counter()
    result = scenario.simulate(controllers)
    values = np.asarray(cost(result), dtype=float).reshape(-1)
    wall = time.perf_counter() - t0
    if values.size != len(controllers) or len(result.status) != len(controllers):
        raise OptimizationError(
            f"the scenario returned {len(result.status)} statuses and the cost {values.size} values "
            f"for {len(controllers)} cells"
        )
    status = np.array(result.status, dtype=object)
    status[(status == "ok") & ~np.isfinite(values)] = NONFINITE
    values = np.where(np.isfinite(values), values, np.inf)
    return Landscape(
        kp=kp,
        kd=kd,
        cost=values.reshape(kp.size, kd.size),
        status=status.astype(str).reshape(kp.size, kd.size),
        metric=str(getattr(cost, "metric", type(cost).__name__)),
        controller=_name(template),
        units=_units(template),
        wall_time=wall,
    )
