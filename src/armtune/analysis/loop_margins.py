"""The margins of a tuned controller's joint loops at the corners its scheduler reaches, their worst
per joint and inertia case, the smallest phase margin over a (Kp, Kd) grid, and the largest stable
gains of a stability region.

:class:`~armtune.analysis.requirements.LoopRequirements` holds the loops (the path's inertia cases on
each plant, with each plant's loop); these read margins off them for tables and landscape figures.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from armtune.analysis.margins import Margins, margins
from armtune.analysis.requirements import LoopRequirements, _factor_corners
from armtune.analysis.stability import StabilityRegion
from armtune.control.base import Controller

__all__ = ["MarginMap", "loop_margins", "margin_map", "region_limits", "worst_margins"]


def loop_margins(checks: LoopRequirements, ctrl: Controller) -> Margins:
    """The margins of ``ctrl``'s loops with the sensitivity peak.

    Returns
    -------
    Margins
        Fields of shape (F, K, n, 3): the scheduler's factor corners (1 for a fixed PD), the plants of
        ``checks``, the joints, the inertia cases.
    """
    kp, kd = ctrl.gains(checks.n)
    f = _factor_corners(ctrl)
    return margins(
        checks.bank,
        kp[None, None, :, None] * f[:, 0, None, None, None],
        kd[None, None, :, None] * f[:, 1, None, None, None],
        checks.law,
        sensitivity=True,
    )


def worst_margins(m: Margins) -> dict[str, np.ndarray]:
    """The worst of :func:`loop_margins` over the factor corners and plants, per joint and case.

    Returns
    -------
    dict of ndarray, each shape (n, 3)
        ``phase_margin`` the smallest PM [deg] (-180 for an unstable loop), ``gain_margin_db`` the
        smallest ``|GM|`` [dB] (0 for an unstable loop), ``ms`` the largest sensitivity peak, and
        ``stable`` whether every loop is.
    """
    return {
        "phase_margin": np.where(m.stable, m.phase_margin, -180.0).min(axis=(0, 1)),
        "gain_margin_db": np.where(m.stable, np.abs(m.gain_margin_db), 0.0).min(axis=(0, 1)),
        "ms": np.asarray(m.sensitivity_peak).max(axis=(0, 1)),
        "stable": m.stable.all(axis=(0, 1)),
    }


@dataclass(frozen=True, eq=False)
class MarginMap:
    """The smallest phase margin and stability over a (Kp, Kd) grid of one template on the nominal plant.

    Attributes
    ----------
    kp, kd : ndarray, shapes (a,), (b,)
        The grid's base gains [law's units].
    phase_margin : ndarray, shape (a, b)
        Smallest PM over joints, inertia cases and scheduler corners [deg] (-180 where unstable).
    stable : ndarray of bool, shape (a, b)
        Every loop's closed loop stable.
    """

    kp: np.ndarray
    kd: np.ndarray
    phase_margin: np.ndarray
    stable: np.ndarray


def margin_map(checks: LoopRequirements, template: Controller, kp: np.ndarray, kd: np.ndarray) -> MarginMap:
    """:class:`MarginMap` of ``template``'s law and scheduler over the grid ``kp`` x ``kd``."""
    f = _factor_corners(template)
    kp, kd = np.asarray(kp, dtype=float), np.asarray(kd, dtype=float)
    pm = np.empty((kp.size, kd.size))
    stable = np.empty((kp.size, kd.size), dtype=bool)
    for i, p in enumerate(kp):  # one Kp column at a time: the frequency grids of every loop stay small
        m = margins(
            checks.bank,
            p * f[None, :, 0, None, None, None],
            kd[:, None, None, None, None] * f[None, :, 1, None, None, None],
            checks.law,
        )
        axes = (1, 2, 3, 4)
        pm[i] = np.where(m.stable, m.phase_margin, -180.0).min(axis=axes)
        stable[i] = m.stable.all(axis=axes)
    return MarginMap(kp, kd, pm, stable)


def region_limits(region: StabilityRegion) -> dict[str, float]:
    """The largest stable Kp (at any Kd) and Kd (at any Kp) on ``region``'s grid, and its Kp step.

    Returns
    -------
    dict
        ``kp_max``, ``kd_max`` (NaN where no grid point is stable) and ``grid_kp_step`` [law's units].
    """
    st = region.stable
    kp_max = float(region.kp[np.nonzero(st.any(axis=1))[0][-1]]) if st.any() else float("nan")
    kd_max = float(region.kd[np.nonzero(st.any(axis=0))[0][-1]]) if st.any() else float("nan")
    return {"kp_max": kp_max, "kd_max": kd_max, "grid_kp_step": float(region.kp[1] - region.kp[0])}
