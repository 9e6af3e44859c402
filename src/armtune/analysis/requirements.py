"""Margins a tuned controller must meet, checked on a scenario's linearised joints for whole populations.

:class:`Requirements` states the margins (phase margin, gain margin, optionally the balanced disk
margin and the sensitivity peak) and how a tuner treats them: as hard constraints (``"constraint"``,
the optimisers rank candidates by Deb's feasibility rules: any feasible one beats any infeasible one,
infeasible ones by their total violation) or as a soft penalty on the cost (``"penalty"``).
:class:`LoopRequirements` checks them on every loop that matters for one controller: each joint at
its smallest, median and largest inertia along the path (:func:`armtune.analysis.stability.linearise`), on
every plant given (the robust draws' mass-mismatched plants), and for a fuzzy-PD at the corners of
the box of factors its scheduler can reach (its rule tables' smallest and largest Kp and Kd levels;
the scheduler's centre-average output is a convex combination of its rule levels). A closed loop
that is unstable on any of them makes the candidate infeasible whatever its margins read.

The gain margin is checked in dB on its magnitude: python-control's gain margin is the critical
gain nearest to the loop's (a gain increase, or for a conditionally stable loop a decrease), so
``|20 log10 GM| >= gain_margin_min`` means no gain change within that many dB destabilises.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from armtune.analysis.margins import LoopBank, Margins, margins
from armtune.analysis.stability import CASES, LoopParameters, linearise
from armtune.control.base import Controller
from armtune.errors import OptimizationError
from armtune.robot.model import RobotModel

__all__ = ["ACTIVE_TOL", "REQUIREMENT_MODES", "STEP", "LoopRequirements", "Requirements"]

REQUIREMENT_MODES = ("constraint", "penalty")
#: The name of the step-resolution constraint (:meth:`LoopRequirements.step_violations`).
STEP = "step"
#: A requirement is active where the tuned loop is within this fraction of its bound [-].
ACTIVE_TOL = 0.02


@dataclass(frozen=True)
class Requirements:
    """The margins every joint loop of a tuned controller must have.

    Attributes
    ----------
    phase_margin_min : float
        Smallest phase margin [deg] (MATLAB's ``pidtune`` aims at 60; 45-60 is the usual range).
    gain_margin_min : float
        Smallest gain margin [dB], on its magnitude (see the module notes).
    disk_margin_min : float, optional
        Smallest balanced disk margin ``alpha`` (python-control's ``disk_margins``, skew 0) [-].
    ms_max : float, optional
        Largest sensitivity peak ``max |1 / (1 + L)|`` [-] (1.2-2 are usual bounds).
    mode : {"constraint", "penalty"}
        Hard constraints for the optimiser's feasibility rules, or a penalty added to the cost.
    penalty_weight : float
        ``"penalty"`` only: cost added per squared relative violation (the sum over requirements of
        ``max(0, g)^2``, ``g`` the shortfall over the bound, e.g. ``(45 - PM) / 45``) [cost units].
    """

    phase_margin_min: float = 45.0
    gain_margin_min: float = 6.0
    disk_margin_min: float | None = None
    ms_max: float | None = None
    mode: str = "constraint"
    penalty_weight: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.phase_margin_min) and 0.0 <= self.phase_margin_min < 180.0):
            raise OptimizationError(
                f"requirements phase_margin_min = {self.phase_margin_min!r} deg: give a value in [0, 180)"
            )
        if not (math.isfinite(self.gain_margin_min) and self.gain_margin_min >= 0.0):
            raise OptimizationError(
                f"requirements gain_margin_min = {self.gain_margin_min!r} dB: give a finite value >= 0"
            )
        if self.disk_margin_min is not None and not (0.0 < self.disk_margin_min < 2.0):
            raise OptimizationError(
                f"requirements disk_margin_min = {self.disk_margin_min!r}: give a value in (0, 2) or none"
            )
        if self.ms_max is not None and not (math.isfinite(self.ms_max) and self.ms_max > 1.0):
            raise OptimizationError(f"requirements ms_max = {self.ms_max!r}: give a finite value > 1 or none")
        if self.mode not in REQUIREMENT_MODES:
            raise OptimizationError(
                f"requirements mode = {self.mode!r}: use one of {', '.join(map(repr, REQUIREMENT_MODES))}"
            )
        if not (math.isfinite(self.penalty_weight) and self.penalty_weight > 0.0):
            raise OptimizationError(
                f"requirements penalty_weight = {self.penalty_weight!r}: give a positive finite value"
            )

    @property
    def names(self) -> tuple[str, ...]:
        """The constraints, in the order of :meth:`violations`' columns."""
        out = ["stable", "phase_margin", "gain_margin"]
        if self.disk_margin_min is not None:
            out.append("disk_margin")
        if self.ms_max is not None:
            out.append("ms")
        return tuple(out)

    def describe(self) -> str:
        """One line: the bounds and the mode."""
        parts = [f"PM >= {self.phase_margin_min:g} deg", f"GM >= {self.gain_margin_min:g} dB"]
        if self.disk_margin_min is not None:
            parts.append(f"disk margin >= {self.disk_margin_min:g}")
        if self.ms_max is not None:
            parts.append(f"Ms <= {self.ms_max:g}")
        return ", ".join(parts) + f" on every joint, inertia case and draw ({self.mode})"

    def identity(self) -> dict[str, Any]:
        """JSON-ready fields (for checkpoints and results)."""
        return asdict(self)

    def violations(self, m: Margins, joint_axis: int | None = None) -> np.ndarray:
        """Relative shortfalls, shape (B, len(names)): feasible where all ``<= 0``.

        Parameters
        ----------
        m : Margins
            Fields of shape ``(B,) + loops`` (computed with the disk margin and the sensitivity peak
            where these are required).
        joint_axis : int, optional
            The axis of ``m``'s fields that runs over joints. Given, a column is the sum over joints of
            each joint's worst shortfall where any falls short (so that an optimiser sees every joint
            that improves), else the largest (negative) one; without it, the worst loop's.

        Notes
        -----
        Shortfalls: the fraction of unstable closed loops; ``(PM_min - PM) / PM_min``;
        ``(GM_min - |GM|) / GM_min`` in dB (bounds below 1 count as 1); ``(alpha_min - alpha) /
        alpha_min``; ``(Ms - Ms_max) / Ms_max``. An unstable loop counts with the worst margins there
        are (PM -180 deg, GM 0 dB), so that no search trades a margin for instability.
        """
        B = m.phase_margin.shape[0]

        def per_joint(x: Any) -> np.ndarray:
            x = np.asarray(x, dtype=float)
            if joint_axis is None:
                return x.reshape(B, 1, -1)
            return np.moveaxis(x, joint_axis, 1).reshape(B, x.shape[joint_axis], -1)

        stable = per_joint(m.stable) > 0.5
        shortfalls = [1.0 - stable.mean(axis=2)]
        pm = np.where(stable, per_joint(m.phase_margin), -180.0).min(axis=2)
        shortfalls.append((self.phase_margin_min - pm) / max(self.phase_margin_min, 1.0))
        gm = np.where(stable, per_joint(np.abs(m.gain_margin_db)), 0.0).min(axis=2)
        shortfalls.append((self.gain_margin_min - gm) / max(self.gain_margin_min, 1.0))
        if self.disk_margin_min is not None:
            if m.disk_margin is None:
                raise OptimizationError("disk_margin_min needs margins computed with disk=True")
            dm = per_joint(m.disk_margin).min(axis=2)
            shortfalls.append((self.disk_margin_min - dm) / self.disk_margin_min)
        if self.ms_max is not None:
            if m.sensitivity_peak is None:
                raise OptimizationError("ms_max needs margins computed with sensitivity=True")
            ms = per_joint(m.sensitivity_peak).max(axis=2)
            shortfalls.append((ms - self.ms_max) / self.ms_max)
        cols = []
        for s in shortfalls:
            over = np.maximum(s, 0.0).sum(axis=1)
            cols.append(np.where(over > 0.0, over, s.max(axis=1)))
        return np.stack(cols, axis=1)

    def penalty(self, violations: np.ndarray) -> np.ndarray:
        """The ``"penalty"`` mode's addition to the cost, shape (B,)."""
        return self.penalty_weight * np.sum(np.maximum(violations, 0.0) ** 2, axis=1)


def _factor_corners(ctrl: Controller) -> np.ndarray:
    """The ``(F, 2)`` Kp and Kd factors a controller's scheduler reaches at its corners (1 x 2 of ones
    for a fixed-gain controller)."""
    rules = getattr(ctrl, "rules", None)
    if rules is None or not ctrl.structure()[2]:
        return np.ones((1, 2))
    levels = np.asarray(rules.levels, dtype=float)
    kp = (levels[0].min(), levels[0].max())
    kd = (levels[1].min(), levels[1].max())
    return np.array([(p, d) for p in kp for d in kd])


class LoopRequirements:
    """:class:`Requirements` on a scenario's joint loops, for batches of controllers of one structure.

    Parameters
    ----------
    requirements : Requirements
    scenario : Scenario
        Gives the path, the nominal model, the control period and the sensing.
    template : Controller
        The law and torque mode of the controllers checked (gains are not used).
    plants : sequence of RobotModel, optional
        The plants to check on (default: the scenario's first plant); the robust draws' plants.
    loops : sequence of LoopParameters, optional
        One loop per plant (the robust draws' delay, lag and filter); default: the scenario's
        sensing for every plant.
    """

    def __init__(
        self,
        requirements: Requirements,
        scenario: Any,
        template: Controller,
        plants: Sequence[RobotModel] | None = None,
        loops: Sequence[LoopParameters] | None = None,
    ) -> None:
        self.requirements = requirements
        self.template = template
        loop = LoopParameters.from_sensing(scenario.options.sensing, scenario.dt)
        models = list(plants) if plants is not None else [scenario.plants[0]]
        if loops is not None and len(loops) != len(models):
            raise OptimizationError(f"{len(models)} plants but {len(loops)} loops: give one loop per plant")
        unique: dict[int, Any] = {}
        lins = []
        for p in models:
            if id(p) not in unique:
                unique[id(p)] = linearise(p, scenario.reference, template, nominal=scenario.nominal)
            lins.append(unique[id(p)])
        self.linearisations = tuple(lins)
        self.law = lins[0].law
        self.n = lins[0].n
        joints = [lin.joint(j, c) for lin in lins for j in range(lin.n) for c in range(len(CASES))]
        per_loop = loop if loops is None else [lp for lp in loops for _ in range(self.n * len(CASES))]
        self.bank = LoopBank.build(joints, per_loop, (len(lins), self.n, len(CASES)))
        self.loop = loop
        self.loops = tuple(loops) if loops is not None else (loop,) * len(lins)
        from armtune.analysis.stepcheck import path_inertia

        every = [*scenario.plants, *models]
        m = np.min([path_inertia(p, scenario.reference) for p in every], axis=0)
        viscous = np.max([np.asarray(p.viscous, dtype=float) for p in every], axis=0)
        self._step = (m, path_inertia(scenario.nominal, scenario.reference), viscous)

    def step_modes(self, controllers: Sequence[Controller]) -> np.ndarray:
        """``|lambda| dt`` of each controller's fastest continuous closed-loop mode per joint, shape (B, n).

        :func:`armtune.analysis.stepcheck.loop_modes` at the smallest inertia along the path over the
        scenario's plants and those checked, and their largest viscous friction: the figure the
        simulator's step check compares with :data:`~armtune.analysis.stepcheck.LOOP_LIMIT`.
        """
        from armtune.analysis.stepcheck import loop_modes

        with np.errstate(over="ignore", invalid="ignore"):
            modes = np.array([loop_modes(c, *self._step) for c in controllers], dtype=float)
        return np.where(np.isnan(modes), np.inf, modes).reshape(len(controllers), self.n) * self.loop.dt

    def step_violations(self, controllers: Sequence[Controller]) -> np.ndarray:
        """The step-resolution constraint of each controller, shape (B, 1): ``|lambda| dt / LOOP_LIMIT - 1``
        summed over the joints the step does not resolve, else the largest (negative) one."""
        from armtune.analysis.stepcheck import LOOP_LIMIT

        s = self.step_modes(controllers) / LOOP_LIMIT - 1.0
        over = np.maximum(s, 0.0).sum(axis=1)
        return np.where(over > 0.0, over, s.max(axis=1))[:, None]

    def active(
        self,
        controller: Controller,
        step: bool = False,
        tol: float = ACTIVE_TOL,
        filters: Sequence[tuple[float, int]] | None = None,
    ) -> tuple[str, ...]:
        """One line per requirement a controller meets within ``tol`` of its bound (it limits the
        gains) or does not meet, naming the joints.

        Parameters
        ----------
        controller : Controller
        step : bool
            Also the step-resolution constraint (``|lambda| dt`` within ``tol`` of its limit).
        tol : float
            Relative closeness to the bound that counts as active [-].
        filters : sequence of (float, int), optional
            The controller's own velocity filter ``[(cutoff [Hz], order)]`` (a tuned filter), as in
            :meth:`margins`.
        """
        from armtune.analysis.stepcheck import LOOP_LIMIT

        rq = self.requirements
        m = self.margins([controller], filters)
        axes = (0, 1, 2, 4)

        def worst(x: Any, largest: bool = False) -> np.ndarray:
            x = np.asarray(x, dtype=float)
            return x.max(axis=axes) if largest else x.min(axis=axes)

        rows = [
            ("phase margin", worst(m.phase_margin), rq.phase_margin_min, "deg", False),
            ("gain margin", worst(np.abs(m.gain_margin_db)), rq.gain_margin_min, "dB", False),
        ]
        if rq.disk_margin_min is not None:
            rows.append(("disk margin", worst(m.disk_margin), rq.disk_margin_min, "", False))
        if rq.ms_max is not None:
            rows.append(("sensitivity peak Ms", worst(m.sensitivity_peak, True), rq.ms_max, "", True))
        out = []
        stable = np.all(np.asarray(m.stable), axis=axes)
        if not stable.all():
            out.append(
                f"unstable closed loop: joint(s) {', '.join(str(j + 1) for j in np.flatnonzero(~stable))}"
            )
        for name, value, bound, unit, upper in rows:
            if bound <= 0:
                continue
            short = value > bound if upper else value < bound
            near = value >= bound * (1.0 - tol) if upper else value <= bound * (1.0 + tol)
            sign = "<=" if upper else ">="
            for what, pick in (("is not met", short), ("limits the gains", near & ~short)):
                joints = np.flatnonzero(pick & stable)
                if len(joints):
                    at = ", ".join(f"joint {j + 1} {value[j]:.3g}" for j in joints)
                    out.append(f"{name} {what} ({at} {unit}; required {sign} {bound:g} {unit})")
        if step:
            modes = self.step_modes([controller])[0]
            joints = np.flatnonzero(modes >= LOOP_LIMIT * (1.0 - tol))
            if len(joints):
                at = ", ".join(f"joint {j + 1} {modes[j]:.3g}" for j in joints)
                out.append(
                    f"the step limits the gains (|lambda| dt: {at}; at most {LOOP_LIMIT:g} at dt = "
                    f"{self.loop.dt * 1e3:g} ms): reduce dt to go higher"
                )
        return tuple(" ".join(line.split()) for line in out)

    def _filtered_bank(self, filters: Sequence[tuple[float, int]]) -> LoopBank:
        """The loops of every plant with each candidate's own velocity filter, shape (B, K, n, 3)."""
        cases = len(CASES)
        joints = [lin.joint(j, c) for lin in self.linearisations for j in range(self.n) for c in range(cases)]
        loops = []
        for cutoff, order in filters:
            for lp in self.loops:
                own = dataclasses.replace(lp, velocity_cutoff=float(cutoff), velocity_order=int(order))
                loops.extend([own] * (self.n * cases))
        B = len(filters)
        return LoopBank.build(joints * B, loops, (B, len(self.linearisations), self.n, cases))

    def margins(
        self, controllers: Sequence[Controller], filters: Sequence[tuple[float, int]] | None = None
    ) -> Margins:
        """Margins of every controller's loops, fields of shape (B, F, K, n, 3): candidates, factor
        corners, plants, joints, inertia cases.

        ``filters``: each controller's own velocity filter ``(cutoff [Hz], order)`` in place of
        the loops' (a tuned filter, :mod:`armtune.tuning.velocity_filter`).
        """
        rq = self.requirements
        kp, kd, fac = [], [], []
        for c in controllers:
            p, d = c.gains(self.n)
            kp.append(p)
            kd.append(d)
            fac.append(_factor_corners(c))
        F = max(f.shape[0] for f in fac)
        factors = np.stack([np.broadcast_to(f, (F, 2)) if f.shape[0] == 1 else f for f in fac])
        kp_all = np.asarray(kp)[:, None, None, :, None] * factors[:, :, 0, None, None, None]
        kd_all = np.asarray(kd)[:, None, None, :, None] * factors[:, :, 1, None, None, None]
        options = {"sensitivity": rq.ms_max is not None, "disk": rq.disk_margin_min is not None}
        if filters is None:
            return margins(self.bank, kp_all, kd_all, self.law, **options)
        if len(filters) != len(controllers):
            raise OptimizationError(f"{len(controllers)} controllers but {len(filters)} filters")
        # the bank holds the candidates' axis: the factor corners lead, then back to (B, F, ...)
        m = margins(
            self._filtered_bank(filters),
            np.swapaxes(kp_all, 0, 1),
            np.swapaxes(kd_all, 0, 1),
            self.law,
            **options,
        )
        return Margins(
            **{
                f.name: None if getattr(m, f.name) is None else np.swapaxes(getattr(m, f.name), 0, 1)
                for f in dataclasses.fields(m)
            }
        )

    def violations(
        self, controllers: Sequence[Controller], filters: Sequence[tuple[float, int]] | None = None
    ) -> np.ndarray:
        """Relative shortfalls of each controller, summed over the joints that fall short, shape
        (B, len(names)) (:meth:`Requirements.violations`; ``filters`` as in :meth:`margins`)."""
        return self.requirements.violations(self.margins(controllers, filters), joint_axis=3)
