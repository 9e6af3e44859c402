"""Robust costs: a candidate scored over K draws of disturbance, plant and loop, in one batch.

A :class:`Robustness` says how many draws ``K``, how far the plant's link masses may stray from
the scenario's (``mass_spread``), optionally the ranges of a flange payload, the control delay, the
actuator lag and the friction (:data:`armtune.uncertainty.RANGES`), which disturbance preset is
drawn, from which seed, and how the K costs become one (``risk``: their mean or their CVaR at
level ``alpha``). A :class:`RobustScenario` holds the K draws for one
:class:`~armtune.sim.scenario.Scenario` and simulates a population of P controllers as one kernel
call of ``P x K`` candidates (candidate ``p K + k`` is controller ``p`` on draw ``k``): one plant
and one sensing per candidate, a disturbance with one realisation per candidate.

The draws replace the scenario's own plant and disturbance realisation (and, where a delay or lag
range is given, those of its sensing); they come from ``seed`` alone
(:func:`~armtune.disturbances.draws.mismatch_draws` for the plants and the disturbance):

* disturbance draw ``k`` is realisation ``k`` of ``make_disturbance(preset, ..., batch=K,
  rng=numpy.random.default_rng(seed))``, so draw 0 is the scenario's own realisation when ``preset``
  and ``seed`` are the scenario's ``[disturbance]`` preset and seed;
* plant ``k`` is the scenario's plant with each link's mass and inertia scaled by a factor uniform in
  ``[1 - mass_spread, 1 + mass_spread]``, drawn by
  :func:`~armtune.robot.mismatch.mass_mismatch_models` from child ``k`` of
  ``numpy.random.SeedSequence(seed).spawn(K)`` (the scenario's plant itself when the spread is 0);
* the ranges of draw ``k`` come from five uniforms ``u = numpy.random.default_rng(
  numpy.random.SeedSequence(seed, spawn_key=(k, 0))).random(5)`` (child 0 of that child: independent
  of the mass factors, and the same whatever K or whichever ranges are set), in the order
  payload mass, payload offset, delay, actuator lag, friction: a continuous range ``[lo, hi]`` gives
  ``lo + u (hi - lo)``, the delay range ``[lo, hi]`` (whole samples, both included)
  ``lo + floor(u (hi - lo + 1))``;
* a payload is a point mass merged into the last link
  (:func:`~armtune.robot.mismatch.merge_payload`: mass, centre of mass and inertia by the
  parallel-axis theorem), its centre ``offset`` metres from the flange along the flange's z axis;
  the friction factor scales the plant's viscous and Coulomb coefficients; the delay [samples] and
  the actuator lag ``tau_a`` [s] replace the scenario's sensing's.

Margin requirements hold on every draw: :attr:`RobustScenario.loops` gives each draw's loop
(delay, lag and velocity filter) beside its plant. With ``K = 1``, no spread and no range the robust
cost is the plain cost bit for bit; with no range set the draws are those without ranges bit for bit.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from armtune.analysis.risk import RISKS, risk_measure, tail_weights
from armtune.analysis.stability import LoopParameters
from armtune.control.base import Controller
from armtune.disturbances import PRESETS, Disturbance
from armtune.disturbances.draws import mismatch_draws
from armtune.errors import OptimizationError
from armtune.robot.mismatch import merge_payload
from armtune.robot.model import RobotModel
from armtune.sim.result import SimulationResult
from armtune.sim.scenario import Scenario, digest, model_digest
from armtune.sim.sensing import MAX_DELAY, Sensing
from armtune.uncertainty import RANGES, parse_range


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
    payload_mass : tuple of float, optional
        Range of a point-mass payload at the flange [kg] (>= 0).
    payload_offset : tuple of float, optional
        Range of its centre's distance from the flange along the flange's z axis [m] (>= 0; needs
        ``payload_mass``; without it the payload sits at the flange).
    delay : tuple of int, optional
        Range of the control delay [samples], whole numbers from 0 to
        :data:`~armtune.sim.sensing.MAX_DELAY`, replacing the scenario's.
    actuator_tau : tuple of float, optional
        Range of the actuator lag's time constant [s] (>= 0), replacing the scenario's.
    friction_scale : tuple of float, optional
        Range of the factor on the plant's viscous and Coulomb friction coefficients [-] (>= 0).
    """

    draws: int = 8
    mass_spread: float = 0.1
    preset: str = "paper"
    seed: int = 0
    risk: str = "mean"
    alpha: float = 0.9
    payload_mass: tuple[float, float] | None = None
    payload_offset: tuple[float, float] | None = None
    delay: tuple[int, int] | None = None
    actuator_tau: tuple[float, float] | None = None
    friction_scale: tuple[float, float] | None = None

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
        for name, (unit, _) in RANGES.items():
            value = getattr(self, name)
            if value is None:
                continue
            try:
                lo, hi = (float(v) for v in value)
            except (TypeError, ValueError):
                raise OptimizationError(
                    f"robust {name} = {value!r}: give a range (low, high) [{unit}] or none"
                ) from None
            if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 <= lo <= hi):
                raise OptimizationError(f"robust {name} = {value!r}: need finite 0 <= low <= high [{unit}]")
            if name == "delay":
                if lo != int(lo) or hi != int(hi) or hi > MAX_DELAY:
                    raise OptimizationError(
                        f"robust delay = {value!r}: give whole samples from 0 to {MAX_DELAY}"
                    )
                object.__setattr__(self, name, (int(lo), int(hi)))
            else:
                object.__setattr__(self, name, (lo, hi))
        if self.payload_offset is not None and self.payload_mass is None:
            raise OptimizationError("robust payload_offset needs a payload_mass range")

    @property
    def ranges(self) -> dict[str, tuple[float, float]]:
        """The ranges that are set (in :data:`~armtune.uncertainty.RANGES` order)."""
        return {k: getattr(self, k) for k in RANGES if getattr(self, k) is not None}

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields: the ranges only where set (so that a spec without them reads as before)."""
        out = dataclasses.asdict(self)
        for name in RANGES:
            if out[name] is None:
                del out[name]
            else:
                out[name] = list(out[name])
        return out

    def reduce(self, values: np.ndarray) -> np.ndarray:
        """:func:`risk_measure` with this spec's risk and alpha, over the last axis."""
        return risk_measure(values, self.risk, self.alpha)

    def describe(self) -> str:
        risk = "mean" if self.risk == "mean" else f"CVaR_{self.alpha:g}"
        extra = "".join(f", {k} {lo:g}-{hi:g} {RANGES[k][0]}" for k, (lo, hi) in self.ranges.items())
        return (
            f"{risk} over {self.draws} draws ({self.preset} disturbance, "
            f"masses +-{100 * self.mass_spread:g} %{extra}, seed {self.seed})"
        )

    def sample(self, k: int) -> dict[str, float]:
        """The values of draw ``k`` of every range that is set (see the module docstring)."""
        u = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(int(k), 0))).random(
            len(RANGES)
        )
        out: dict[str, float] = {}
        for ui, name in zip(u, RANGES, strict=True):
            rng = getattr(self, name)
            if rng is None:
                continue
            lo, hi = rng
            if name == "delay":
                out[name] = int(min(lo + int(np.floor(ui * (hi - lo + 1))), hi))
            else:
                out[name] = float(lo + ui * (hi - lo))
        return out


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
        plants, self.disturbance = mismatch_draws(
            scenario.plant,
            np.random.SeedSequence(robustness.seed),
            np.random.SeedSequence(robustness.seed),
            spread=robustness.mass_spread,
            preset=robustness.preset,
            T=len(ref.t),
            dt=ref.dt,
            count=K,
        )
        if robustness.mass_spread == 0.0:
            plants = (scenario.plant,) * K
        #: The values each draw took from the ranges (empty dicts without ranges).
        self.samples: tuple[dict[str, float], ...] = tuple(robustness.sample(k) for k in range(K))
        self.plants: tuple[RobotModel, ...] = tuple(
            _drawn_plant(p, v) for p, v in zip(plants, self.samples, strict=True)
        )
        base = scenario.options.sensing
        varied = {"delay", "actuator_tau"} & set(robustness.ranges)
        #: Each draw's sensing, or None where no range touches it (the scenario's for every draw).
        self.sensing: tuple[Sensing, ...] | None = (
            tuple(dataclasses.replace(base, **{k: v[k] for k in varied}) for v in self.samples)
            if varied
            else None
        )

    @property
    def draws(self) -> int:
        return self.robustness.draws

    @cached_property
    def loops(self) -> tuple[LoopParameters, ...]:
        """Each draw's linear loop (delay, actuator lag, velocity filter), for the margins, shape (K,)."""
        sc = self.scenario
        rows = self.sensing or (sc.options.sensing,) * self.draws
        return tuple(LoopParameters.from_sensing(s, sc.dt) for s in rows)

    def draw(self, k: int) -> Scenario:
        """The scenario of draw ``k`` alone (plant ``k``, disturbance realisation ``k``, sensing ``k``)."""
        sc = self.scenario.replace(plant=self.plants[k], disturbance=self.disturbance.select(k))
        if self.sensing is not None:
            sc = sc.with_options(sensing=self.sensing[k])
        return sc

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

    def candidate_sensing(self, sensing: Sequence[Sensing] | None, P: int) -> list[Sensing] | None:
        """The sensing of the ``P K`` candidates: controller ``p``'s (``sensing[p]``, or the
        scenario's) with draw ``k``'s delay and lag where those are drawn; None when all are the
        scenario's."""
        if sensing is None and self.sensing is None:
            return None
        own = list(sensing) if sensing is not None else [self.scenario.options.sensing] * P
        if self.sensing is None:
            return [s for s in own for _ in range(self.draws)]
        return [
            dataclasses.replace(s, delay=d.delay, actuator_tau=d.actuator_tau)
            for s in own
            for d in self.sensing
        ]

    def simulate(
        self,
        controllers: Sequence[Controller],
        *,
        record: bool = False,
        sensing: Sequence[Sensing] | None = None,
    ) -> SimulationResult:
        """One kernel call of ``P K`` candidates; candidate ``p K + k`` is controller ``p`` on draw ``k``
        (checked as in :meth:`armtune.sim.scenario.Scenario.simulate`; ``sensing``: one per
        controller, e.g. its own velocity filter, else the scenario's).

        Per-candidate disturbances hold ``P K T (6 + 2 n)`` doubles (70 MB for P = 30, K = 8, T = 2001,
        n = 6).
        """
        ctrls = list(controllers)
        P, K = len(ctrls), self.draws
        plant = self.plants[0] if K == 1 else list(self.plants) * P
        sc = self.scenario.replace(plant=plant, disturbance=self._batch_disturbance(P))
        batch = [c for c in ctrls for _ in range(K)]
        return sc.simulate(batch, record=record, sensing=self.candidate_sensing(sensing, P))

    def draw_values(
        self,
        controllers: Sequence[Controller],
        scores: Callable[[SimulationResult], np.ndarray],
        sensing: Sequence[Sensing] | None = None,
    ) -> np.ndarray:
        """``scores`` of every controller on every draw, shape (P, K) (or (P, K, m) for m scores);
        ``sensing`` as in :meth:`simulate`."""
        res = self.simulate(controllers, sensing=sensing)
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
        out = {**self.robustness.to_dict(), **self._digests}
        if self.sensing is not None:
            out["sensing_digest"] = digest([s.to_dict() for s in self.sensing])
        return out


def _drawn_plant(plant: RobotModel, values: dict[str, float]) -> RobotModel:
    """``plant`` with a draw's payload (merged into the last link) and friction factor."""
    if "payload_mass" in values:
        offset = values.get("payload_offset", 0.0)
        plant = merge_payload(plant, values["payload_mass"], np.array([0.0, 0.0, offset]))
    if "friction_scale" in values:
        f = values["friction_scale"]
        plant = plant.replace(viscous=plant.viscous * f, coulomb=plant.coulomb * f)
    return plant


__all__ = [
    "RANGES",
    "RISKS",
    "RobustScenario",
    "Robustness",
    "apply_draw",
    "parse_range",
    "risk_measure",
    "tail_weights",
]


def apply_draw(values: dict[str, float], plant: RobotModel, sensing: Sensing) -> tuple[RobotModel, Sensing]:
    """``plant`` and ``sensing`` with a draw's values (:meth:`Robustness.sample`): the payload merged into
    the last link (centre on the flange z axis), the friction scaled, the delay and lag replaced."""
    loop = {name: values[name] for name in ("delay", "actuator_tau") if name in values}
    return _drawn_plant(plant, values), dataclasses.replace(sensing, **loop) if loop else sensing
