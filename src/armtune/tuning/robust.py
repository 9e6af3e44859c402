"""Robust costs: a candidate scored over K disturbance and mass-mismatch draws, in one batch.

A :class:`Robustness` says how many draws ``K``, how far the plant's link masses may stray from the
scenario's (``mass_spread``), which disturbance preset is drawn, from which seed, and how the K
costs become one (``risk``: their mean or their CVaR at level ``alpha``). A :class:`RobustScenario`
holds the K draws for one :class:`~armtune.sim.scenario.Scenario` and simulates a population of P
controllers as one kernel call of ``P x K`` candidates (candidate ``p K + k`` is controller ``p``
on draw ``k``): one plant per candidate, a disturbance with one realisation per candidate.

The draws replace the scenario's own plant and disturbance realisation; they come from ``seed``
alone:

* disturbance draw ``k`` is realisation ``k`` of ``make_disturbance(preset, ..., batch=K,
  rng=numpy.random.default_rng(seed))``, so draw 0 is the scenario's own realisation when ``preset``
  and ``seed`` are the scenario's ``[disturbance]`` preset and seed;
* plant ``k`` is the scenario's plant with each link's mass and inertia scaled by a factor uniform in
  ``[1 - mass_spread, 1 + mass_spread]``, drawn by
  :func:`~armtune.robot.mismatch.mass_mismatch_models` from child ``k`` of
  ``numpy.random.SeedSequence(seed).spawn(K)`` (the scenario's plant itself when the spread is 0).

With ``K = 1`` and no spread the robust cost is the plain cost bit for bit.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from armtune.analysis.risk import RISKS, risk_measure, tail_weights
from armtune.control.base import Controller
from armtune.disturbances import PRESETS, Disturbance, make_disturbance
from armtune.errors import OptimizationError
from armtune.robot.mismatch import mass_mismatch_models
from armtune.robot.model import RobotModel
from armtune.sim.result import SimulationResult
from armtune.sim.scenario import Scenario, digest, model_digest


@dataclass(frozen=True)
class Robustness:
    """How a robust cost is drawn and reduced.

    Attributes
    ----------
    draws : int
        K, the disturbance and mass-mismatch draws every candidate is simulated on.
    mass_spread : float
        Half-width of each link's mass factor range, in [0, 1) (0.1: +-10 %; 0: the scenario's plant).
    preset : str
        Disturbance preset drawn K times (``"paper"``, ``"none"``).
    seed : int
        Seed of the draws (see the module docstring).
    risk : {"mean", "cvar"}
        How the K costs become one.
    alpha : float
        CVaR level in [0, 1).
    """

    draws: int = 8
    mass_spread: float = 0.1
    preset: str = "paper"
    seed: int = 0
    risk: str = "mean"
    alpha: float = 0.9

    def __post_init__(self) -> None:
        if isinstance(self.draws, bool) or not isinstance(self.draws, int | np.integer) or self.draws < 1:
            raise OptimizationError(f"robust draws must be a positive integer, got {self.draws!r}")
        if not (np.isfinite(self.mass_spread) and 0.0 <= self.mass_spread < 1.0):
            raise OptimizationError(f"robust mass_spread must be in [0, 1), got {self.mass_spread!r}")
        if self.preset not in PRESETS:
            raise OptimizationError(
                f"robust preset {self.preset!r} is not a disturbance preset; use one of {', '.join(PRESETS)}"
            )
        if isinstance(self.seed, bool) or not isinstance(self.seed, int | np.integer) or self.seed < 0:
            raise OptimizationError(f"robust seed must be a non-negative integer, got {self.seed!r}")
        if self.risk not in RISKS:
            raise OptimizationError(f"unknown risk {self.risk!r}; use one of {', '.join(RISKS)}")
        if not (np.isfinite(self.alpha) and 0.0 <= self.alpha < 1.0):
            raise OptimizationError(f"CVaR alpha must be in [0, 1), got {self.alpha!r}")
        object.__setattr__(self, "draws", int(self.draws))
        object.__setattr__(self, "seed", int(self.seed))

    def reduce(self, values: np.ndarray) -> np.ndarray:
        """:func:`risk_measure` with this spec's risk and alpha, over the last axis."""
        return risk_measure(values, self.risk, self.alpha)

    def describe(self) -> str:
        risk = "mean" if self.risk == "mean" else f"CVaR_{self.alpha:g}"
        return (
            f"{risk} over {self.draws} draws ({self.preset} disturbance, "
            f"masses +-{100 * self.mass_spread:g} %, seed {self.seed})"
        )


class RobustScenario:
    """The K draws of a :class:`Robustness` on a scenario, simulated P x K at a time.

    Parameters
    ----------
    scenario : Scenario
        Its plant must be one model (the draws replace it).
    robustness : Robustness
    """

    def __init__(self, scenario: Scenario, robustness: Robustness) -> None:
        if not isinstance(scenario.plant, RobotModel):
            raise OptimizationError(
                "robust tuning needs a scenario with one plant (the draws scale its masses)"
            )
        self.scenario = scenario
        self.robustness = robustness
        K = robustness.draws
        ref = scenario.reference
        self.disturbance: Disturbance = make_disturbance(
            robustness.preset,
            T=len(ref.t),
            n=scenario.nominal.n,
            dt=ref.dt,
            rng=np.random.default_rng(robustness.seed),
            batch=K,
        )
        if robustness.mass_spread == 0.0:
            self.plants: tuple[RobotModel, ...] = (scenario.plant,) * K
        else:
            seeds = np.random.SeedSequence(robustness.seed).spawn(K)
            self.plants = tuple(mass_mismatch_models(scenario.plant, seeds, spread=robustness.mass_spread))

    @property
    def draws(self) -> int:
        return self.robustness.draws

    def draw(self, k: int) -> Scenario:
        """The scenario of draw ``k`` alone (plant ``k``, disturbance realisation ``k``)."""
        return self.scenario.replace(plant=self.plants[k], disturbance=self.disturbance.select(k))

    def _batch_disturbance(self, P: int) -> Disturbance:
        d = self.disturbance
        if self.draws == 1:
            return d
        return Disturbance(
            wrench=np.tile(d.wrench, (P, 1, 1)),
            q_noise=np.tile(d.q_noise, (P, 1, 1)),
            qd_noise=np.tile(d.qd_noise, (P, 1, 1)),
            q_quantum=d.q_quantum,
            qd_quantum=d.qd_quantum,
            dt=d.dt,
            label=d.label,
        )

    def simulate(self, controllers: Sequence[Controller], *, record: bool = False) -> SimulationResult:
        """One kernel call of ``P K`` candidates; candidate ``p K + k`` is controller ``p`` on draw ``k``
        (checked as in :meth:`armtune.sim.scenario.Scenario.simulate`).

        Per-candidate disturbances hold ``P K T (6 + 2 n)`` doubles (70 MB for P = 30, K = 8, T = 2001,
        n = 6).
        """
        ctrls = list(controllers)
        P, K = len(ctrls), self.draws
        sc = self.scenario
        plant = self.plants[0] if K == 1 else list(self.plants) * P
        return sc.replace(plant=plant, disturbance=self._batch_disturbance(P)).simulate(
            [c for c in ctrls for _ in range(K)], record=record
        )

    def draw_values(
        self, controllers: Sequence[Controller], scores: Callable[[SimulationResult], np.ndarray]
    ) -> np.ndarray:
        """``scores`` of every controller on every draw, shape (P, K) (or (P, K, m) for m scores)."""
        res = self.simulate(controllers)
        values = np.asarray(scores(res), dtype=float)
        return values.reshape(len(controllers), self.draws, *values.shape[1:])

    @cached_property
    def _digests(self) -> dict[str, str]:
        d = self.disturbance
        return {
            "plants_digest": model_digest(self.plants),
            "disturbance_digest": digest(d.wrench, d.q_noise, d.qd_noise, d.q_quantum, d.qd_quantum),
        }

    def identity(self) -> dict[str, Any]:
        """JSON-ready identity for checkpoints: the spec (K, spread, preset, seed, risk, alpha) and the
        digests of the drawn plants and disturbances."""
        return {**dataclasses.asdict(self.robustness), **self._digests}


__all__ = ["RISKS", "RobustScenario", "Robustness", "risk_measure", "tail_weights"]
