"""The worst stability margins of controllers on each of many plants, and whether they meet requirements.

A Monte-Carlo draw changes the plant (its masses, hence every joint's inertia along the path); the
controller's margins change with it. :func:`draw_margins` linearises every joint of every plant along
the path at its smallest, median and largest inertia (:func:`armtune.analysis.stability.linearise`),
closes each loop with every controller (a fuzzy-PD at the corners of the factor box its scheduler
reaches), all in one batch (:class:`armtune.analysis.requirements.LoopRequirements`), and keeps per
controller and plant the worst of them: the smallest phase margin, the smallest gain margin in dB on
its magnitude, and whether every closed loop is stable.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from armtune.analysis.requirements import LoopRequirements, Requirements
from armtune.analysis.stability import LoopParameters
from armtune.control.base import Controller
from armtune.robot.model import RobotModel

__all__ = ["DrawMargins", "draw_margins"]


@dataclass(frozen=True)
class DrawMargins:
    """Worst margins per controller and plant, each of shape (B, K).

    Attributes
    ----------
    phase_margin : ndarray
        Smallest phase margin over joints, inertia cases and factor corners [deg] (inf: no crossover).
    gain_margin_db : ndarray
        Smallest ``|20 log10 GM|`` over the same [dB].
    stable : ndarray of bool
        Every closed loop stable.
    within : ndarray of bool
        Stable, and both margins at least the requirements' minima.
    """

    phase_margin: np.ndarray
    gain_margin_db: np.ndarray
    stable: np.ndarray
    within: np.ndarray


def draw_margins(
    requirements: Requirements,
    scenario: Any,
    controllers: Sequence[Controller],
    plants: Sequence[RobotModel],
    loops: Sequence[LoopParameters] | None = None,
) -> DrawMargins:
    """The worst margins of each of ``controllers`` (B, one law and torque mode) on each of ``plants``
    (K) along ``scenario``'s path, each plant with its loop of ``loops`` (K; default the scenario's
    control period and sensing for all)."""
    check = LoopRequirements(requirements, scenario, controllers[0], plants=plants, loops=loops)
    m = check.margins(controllers)
    axes = (1, 3, 4)
    pm = m.phase_margin.min(axis=axes)
    with np.errstate(divide="ignore"):
        gm = np.abs(m.gain_margin_db).min(axis=axes)
    stable = m.stable.all(axis=axes)
    within = stable & (pm >= requirements.phase_margin_min) & (gm >= requirements.gain_margin_min)
    return DrawMargins(pm, gm, stable, within)
