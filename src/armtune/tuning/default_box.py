"""The default search box of a tuning with requirements: 1.5 times the largest gains that meet them.

A fixed box (the paper's ``[0, 200]^2``) either cuts the region of gains meeting the margin
requirements, so the search for low tracking error ends on the box's Kp bound, or holds it as a
sliver. :func:`requirement_box` derives the box from the scenario instead: it scans a log grid of
shared ``(Kp, Kd)`` on every joint loop the requirements are checked on (each joint at its three
inertia cases along the path, every plant, a fuzzy-PD's factor corners), finds per joint the largest
Kp and the largest Kd at which some grid cell meets the requirements and the simulation step resolves
the closed loop (:func:`armtune.analysis.stepcheck.loop_modes`, ``|lambda| dt <= 1``), and returns
``[0, margin x max]`` for each gain, the maximum over joints (a per-joint search bounds each joint
by its own maxima, :attr:`armtune.tuning.problem.GainSpace.joint_upper`). The region meeting the
requirements then spans at most ``1 / margin`` of each gain's range, so an optimum the requirements bound lies
inside the box, away from its upper bound, and the search spends its evaluations near the region.

On a loop whose margins allow gains faster than the step resolves (no sensor delay or filter), the
step is what bounds the gains. :func:`armtune.tuning.problem.tune` then lets the box reach
:data:`STEP_MARGIN` times beyond the box the step resolves and holds the step resolution as a
constraint of the tuner
(``resolve=False``), so that the optimum lies inside the box and the result names the step as the
active limit; other callers get the box shrunk until the step resolves its corner.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from armtune.analysis.margins import margins
from armtune.analysis.requirements import LoopRequirements, Requirements, _factor_corners
from armtune.analysis.stability import CASES
from armtune.analysis.stepcheck import LOOP_LIMIT, loop_modes, path_inertia
from armtune.control.base import Controller
from armtune.errors import OptimizationError
from armtune.robot.model import RobotModel

__all__ = ["BOX_MARGIN", "STEP_MARGIN", "feasible_gains", "requirement_box"]

BOX_MARGIN = 1.5
"""The default box's upper bounds over the largest gains meeting the requirements [-]."""

STEP_MARGIN = 1.1
"""With ``resolve=False``: how far the box reaches beyond the box the step resolves (at most to
``margin x`` the largest gains meeting the requirements) [-]."""

BISECTIONS = 12
"""Bisections of each joint's largest gain between two grid cells (a grid step of ratio r leaves
``r^(1 / 4096)``)."""


def _feasible(checks: LoopRequirements, kp: np.ndarray, kd: np.ndarray, step: Any) -> np.ndarray:
    """Per joint, whether gains ``kp``, ``kd`` (B,) shared by the joints or (B, n) per joint meet the
    requirements on all the joint's loops (and the step resolves them), shape (B, n)."""
    rq = checks.requirements
    n = checks.n
    kp = np.broadcast_to(np.asarray(kp, dtype=float).reshape(len(kp), -1), (len(kp), n))
    kd = np.broadcast_to(np.asarray(kd, dtype=float).reshape(len(kd), -1), (len(kd), n))
    f = _factor_corners(checks.template)[None, :, :, None, None, None]
    m = margins(
        checks.bank,
        kp[:, None, None, :, None] * f[:, :, 0],
        kd[:, None, None, :, None] * f[:, :, 1],
        checks.law,
        sensitivity=rq.ms_max is not None,
        disk=rq.disk_margin_min is not None,
    )
    ok = m.stable & (m.phase_margin >= rq.phase_margin_min) & (np.abs(m.gain_margin_db) >= rq.gain_margin_min)
    if rq.disk_margin_min is not None:
        ok &= m.disk_margin >= rq.disk_margin_min
    if rq.ms_max is not None:
        ok &= m.sensitivity_peak <= rq.ms_max
    ok = ok.all(axis=(1, 2, 4))
    if step is None:
        return ok
    fast = np.array(
        [
            loop_modes(checks.template.with_gains(p.copy(), d.copy()), *step)
            for p, d in zip(kp, kd, strict=True)
        ]
    )
    return ok & (fast * checks.loop.dt <= LOOP_LIMIT)


def _largest(
    checks: LoopRequirements, step: Any, found: np.ndarray, ratio: float, others: np.ndarray, which: int
) -> np.ndarray:
    """Bisect each joint's largest feasible gain ``which`` (0: Kp, 1: Kd) between ``found`` (n,),
    feasible, and ``found x ratio``, the other gain free over ``others`` (G,)."""
    lo, hi = found.copy(), found * ratio
    G = len(others)
    for _ in range(BISECTIONS):
        mid = np.sqrt(lo * hi)
        gain = np.broadcast_to(np.nan_to_num(mid, nan=1.0), (G, len(mid)))
        other = np.broadcast_to(others[:, None], (G, len(mid)))
        pair = (gain, other) if which == 0 else (other, gain)
        ok = _feasible(checks, *pair, step).any(axis=0)
        lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
    return lo


def feasible_gains(
    checks: LoopRequirements, step: Any = None, *, points: int = 28, passes: int = 2
) -> tuple[np.ndarray, np.ndarray]:
    """Per joint, the largest Kp and the largest Kd at which the requirements are met.

    Parameters
    ----------
    checks : LoopRequirements
        The requirements on a scenario's loops.
    step : tuple of ndarray, optional
        ``(m, m0, viscous)`` of :func:`~armtune.analysis.stepcheck.loop_modes`, each (n,): also
        require ``|lambda| dt <= 1`` of the continuous loop.
    points : int
        Grid points per gain and pass.
    passes : int
        The first pass spans Kp from ``1e-2`` to ``(pi / dt)^2`` and Kd from ``1e-3`` to
        ``2 pi / dt`` (times the loops' smallest and largest ``inertia / scale``); each further
        pass one grid step beyond the cells found. Each joint's largest gains are then bisected
        between its largest feasible cell and the next grid step (the other gain free over the
        last pass's grid).

    Returns
    -------
    kp_max, kd_max : ndarray
        Shape (n,), in the law's units; nan for a joint no cell serves.
    """
    lins = checks.linearisations
    ratio = np.array(
        [
            lin.joint(j, c).inertia / lin.joint(j, c).scale
            for lin in lins
            for j in range(lin.n)
            for c in range(len(CASES))
        ]
    )
    dt = checks.loop.dt
    kp_lo, kp_hi = 1e-2 * ratio.min(), (np.pi / dt) ** 2 * ratio.max()
    kd_lo, kd_hi = 1e-3 * ratio.min(), 2.0 * np.pi / dt * ratio.max()
    kp_max = np.full(checks.n, np.nan)
    kd_max = np.full(checks.n, np.nan)
    for _ in range(passes):
        kp_grid = np.geomspace(kp_lo, kp_hi, points)
        kd_grid = np.geomspace(kd_lo, kd_hi, points)
        KP, KD = (g.ravel() for g in np.meshgrid(kp_grid, kd_grid, indexing="ij"))
        ok = _feasible(checks, KP, KD, step)
        if not ok.any():
            return kp_max, kd_max
        kp_max = np.where(ok.any(axis=0), np.where(ok, KP[:, None], 0.0).max(axis=0), np.nan)
        kd_max = np.where(ok.any(axis=0), np.where(ok, KD[:, None], 0.0).max(axis=0), np.nan)
        any_ok = ok.any(axis=1)
        step_p, step_d = kp_grid[1] / kp_grid[0], kd_grid[1] / kd_grid[0]
        kp_lo, kp_hi = KP[any_ok].min() / step_p, KP[any_ok].max() * step_p
        kd_lo, kd_hi = KD[any_ok].min() / step_d, KD[any_ok].max() * step_d
    fine_p, fine_d = np.geomspace(kp_lo, kp_hi, 2 * points), np.geomspace(kd_lo, kd_hi, 2 * points)
    kp_max = _largest(checks, step, kp_max, step_p, fine_d, 0)
    kd_max = _largest(checks, step, kd_max, step_d, fine_p, 1)
    return kp_max, kd_max


def requirement_box(
    scenario: Any,
    template: Controller,
    requirements: Requirements,
    *,
    plants: Sequence[RobotModel] | None = None,
    margin: float = BOX_MARGIN,
    joints: bool = False,
    resolve: bool = True,
) -> Any:
    """The search box ``([0, margin x Kp_max], [0, margin x Kd_max])`` of a scenario and requirements.

    Parameters
    ----------
    scenario : Scenario
        Its plant, path, control period and sensing set the loops the requirements are checked on.
    template : Controller
        The law, torque mode and scheduler of the controllers tuned.
    requirements : Requirements
        The margins every joint loop of a gain pair in the box must meet.
    plants : sequence of RobotModel, optional
        The plants the requirements hold on (a robust tuning's draws); default the scenario's.
    margin : float
        Upper bounds over the largest gains meeting the requirements (> 1).
    joints : bool
        Also return each joint's own upper bounds of Kp and Kd, (n,) each.
    resolve : bool
        Shrink the box until the step resolves its upper corner (below). False lets it reach
        :data:`STEP_MARGIN` times beyond that box (at most to ``margin x`` the largest gains meeting
        the requirements), for a tuner that holds the step resolution as a constraint of its own:
        the gains the step stops then lie inside the box.

    Returns
    -------
    kp_bounds, kd_bounds : tuple of float
        In the law's units; ``Kp_max``, ``Kd_max`` are the largest over joints. Where the step does
        not resolve the box's upper corner on some joint (a loop whose margins allow gains faster than
        the step: no sensor delay or filter), both upper bounds shrink by the one factor that makes it
        resolve on every joint.
    joint_upper : tuple of ndarray
        With ``joints``: each joint's upper bounds ``margin x`` its largest Kp and Kd meeting the
        requirements, shrunk alike where the step does not resolve that joint's corner.

    Raises
    ------
    OptimizationError
        When no joint's loops meet the requirements anywhere on the grid.
    """
    if not (np.isfinite(margin) and margin > 1.0):
        raise OptimizationError(f"box margin = {margin!r}: give a finite value > 1")
    checks = LoopRequirements(requirements, scenario, template, plants)
    plant = scenario.plants[0]
    step = (
        path_inertia(plant, scenario.reference),
        path_inertia(scenario.nominal, scenario.reference),
        np.asarray(plant.viscous, dtype=float),
    )
    kp_max, kd_max = feasible_gains(checks, step)
    missing = [j + 1 for j in range(checks.n) if not np.isfinite(kp_max[j])]
    if missing:
        raise OptimizationError(
            f"no gains meet {requirements.describe()} on joint(s) {missing} with this sensing: "
            "relax the requirements, or give kp_bounds and kd_bounds"
        )
    kp_hi, kd_hi = margin * kp_max.max(), margin * kd_max.max()
    shared = _resolved(checks, step, np.full(checks.n, kp_hi), np.full(checks.n, kd_hi)).min()
    # without resolve, the tuner's step constraint bounds the gains: STEP_MARGIN beyond the resolved box
    reach = 1.0 if resolve else min(STEP_MARGIN, 1.0 / shared)
    box = (0.0, float(reach * shared * kp_hi)), (0.0, float(reach * shared * kd_hi))
    if not joints:
        return box
    own = _resolved(checks, step, margin * kp_max, margin * kd_max)
    reach_j = 1.0 if resolve else np.minimum(STEP_MARGIN, 1.0 / own)
    return (*box, (reach_j * own * margin * kp_max, reach_j * own * margin * kd_max))


def _resolved(checks: LoopRequirements, step: Any, kp: np.ndarray, kd: np.ndarray) -> np.ndarray:
    """Per joint, the largest factor ``s`` in (0, 1] at which the step resolves every closed loop of
    the box ``[0, s kp] x [0, s kd]`` (``|lambda| dt <= LOOP_LIMIT``; bisected to ``4 BISECTIONS``
    steps from below), shape (n,).

    The fastest root of ``s^2 + a s + k`` grows with ``a``, and over ``k`` is largest at ``k = 0``
    (overdamped) or at the largest ``k``: the box's two corners at its largest Kd bound all its loops.
    """
    template, dt = checks.template, checks.loop.dt
    zero = np.zeros(checks.n)

    def ok(s: np.ndarray) -> np.ndarray:
        fast = np.maximum(
            loop_modes(template.with_gains(s * kp, s * kd), *step),
            loop_modes(template.with_gains(zero.copy(), s * kd), *step),
        )
        return np.asarray(fast * dt <= LOOP_LIMIT)

    one = np.ones(checks.n)
    if ok(one).all():
        return one
    lo, hi = np.zeros(checks.n), one.copy()
    for _ in range(4 * BISECTIONS):
        mid = 0.5 * (lo + hi)
        good = ok(mid)
        lo, hi = np.where(good, mid, lo), np.where(good, hi, mid)
    return np.where(ok(one), one, lo)
