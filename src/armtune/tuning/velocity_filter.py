"""The velocity filter as a design variable: its cutoff tuned with the gains, the noise it passes priced.

With the realistic loop's velocity estimate (:mod:`armtune.sim.sensing`: the backward difference of
the encoder reading through ``k`` first-order sections ``a / (1 - p z^-1)``, ``p = 1 - a = exp(-2 pi
f_c dt)``), a :class:`FilterDesign` adds the cutoff ``f_c`` [Hz] as one more decision variable of a
:class:`~armtune.tuning.problem.GainSpace` (the order ``k``, 1 or 2, fixed for the run). A higher
cutoff leaves more phase at crossover (better margins, a faster loop) and passes more encoder
noise; the tuner sees both: each candidate is simulated and its margins checked with its own
filter, and its cost carries the noise its filter lets through to the torque:

    noise = noise_weight * sum_j Kd_j^2 var_v_j,   var_v_j = var_q_j * G(f_c),

where ``var_q_j`` is the encoder noise variance of joint ``j`` (:func:`encoder_noise_variance`: the
scenario's position noise, taken as white, plus ``q^2 / 12`` of its quantum ``q``) and ``G`` the
white-noise power gain of the estimator (:func:`velocity_noise_gain`: the sum of the squared
impulse response of ``(1 - z^-1) / dt F(z)^k``, by the discrete Lyapunov equation). ``Kd_j^2
var_v_j`` is the variance of the PD's derivative term, in the law's units: [N^2 m^2] for the
independent-joint PD, [rad^2/s^4] (an acceleration command) for the computed-torque laws, where
the torque noise is that times ``M0_jj^2``. A fuzzy-PD is priced at its base Kd.

:data:`DEFAULT_NOISE_WEIGHT` weighs the term against the IAE [rad s] of the table4-v2 scenario (the
paper's 1e-4 rad encoder noise at 1 ms; IAE about 0.8-1.1 rad s with the margin requirements): at
``Kd = 40 1/s`` on all six joints and order 2 the term is 0.004 at 40 Hz, 0.019 at 70 Hz, 0.054 at
100 Hz and 0.16 at 150 Hz, so the top of the default box costs about a sixth of the IAE.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import scipy.linalg

from armtune.disturbances import Disturbance
from armtune.errors import OptimizationError

__all__ = [
    "DEFAULT_CUTOFF_BOUNDS",
    "DEFAULT_NOISE_WEIGHT",
    "FilterDesign",
    "encoder_noise_variance",
    "velocity_noise_gain",
]

#: Default cutoff box [Hz]: ``2 pi f_c dt <= 1`` at 1 ms (the step check's filter mode) allows up to 159 Hz.
DEFAULT_CUTOFF_BOUNDS = (5.0, 150.0)
#: Default weight of the noise term [cost units per law-unit^2].
DEFAULT_NOISE_WEIGHT = 1e-2


def velocity_noise_gain(cutoff: float, order: int, dt: float) -> float:
    """White-noise power gain of the differenced, low-passed velocity estimate [1/s^2].

    ``sum_i h_i^2`` of ``H(z) = (1 - z^-1) / dt * (a / (1 - p z^-1))^order``, ``p = exp(-2 pi f_c dt)``,
    ``a = 1 - p``: the variance of the estimate per unit variance of white position noise. From the
    discrete Lyapunov equation ``P = A P A^T + B B^T`` of a state-space form of ``H``
    (``scipy.linalg.solve_discrete_lyapunov``), ``C P C^T + D^2``. Order 0 (or a cutoff of 0 or inf):
    no filter, ``2 / dt^2``.

    Parameters
    ----------
    cutoff : float
        ``f_c`` [Hz].
    order : int
        Number of first-order sections (0, 1 or 2).
    dt : float
        Sampling period [s].
    """
    if order == 0 or cutoff == 0.0 or math.isinf(cutoff):
        return 2.0 / dt**2
    p = math.exp(-2.0 * math.pi * cutoff * dt)
    a = 1.0 - p
    # states: x0 = previous input u[k-1]; x1..x_order = outputs of the sections
    m = order + 1
    A = np.zeros((m, m))
    B = np.zeros(m)
    B[0] = 1.0
    # section 1 input: (u - x0) / dt; y1[k] = p y1[k-1] + a r[k]
    A[1, 0] = -a / dt
    A[1, 1] = p
    B[1] = a / dt
    for s in range(2, m):
        A[s] = a * A[s - 1]
        A[s, s] = p
        B[s] = a * B[s - 1]
    C = A[m - 1].copy()
    D = B[m - 1]
    P = scipy.linalg.solve_discrete_lyapunov(A, np.outer(B, B))
    return float(C @ P @ C + D * D)


def encoder_noise_variance(disturbance: Disturbance | None, n: int) -> np.ndarray:
    """Per-joint variance of the measured position's noise [rad^2], shape (n,).

    The realised position noise's variance (over time and every realisation), taken as white, plus
    ``q^2 / 12`` of the quantisation to ``q`` (uniform rounding error); zeros without a disturbance.
    """
    if disturbance is None:
        return np.zeros(n)
    nq = np.asarray(disturbance.q_noise, dtype=float).reshape(-1, n)
    quantum = np.asarray(disturbance.q_quantum, dtype=float)
    return nq.var(axis=0) + quantum**2 / 12.0


@dataclass(frozen=True)
class FilterDesign:
    """The velocity filter's cutoff as a decision variable (see the module docstring).

    Attributes
    ----------
    cutoff_bounds : tuple of float
        The cutoff's box [Hz], ``0 < low < high``.
    order : int
        Sections of the filter, 1 or 2, fixed for the run.
    noise_weight : float
        Weight of ``sum_j Kd_j^2 var_v_j`` in the cost (>= 0; 0: the noise is not priced).
    """

    cutoff_bounds: tuple[float, float] = DEFAULT_CUTOFF_BOUNDS
    order: int = 2
    noise_weight: float = DEFAULT_NOISE_WEIGHT

    def __post_init__(self) -> None:
        try:
            lo, hi = (float(v) for v in self.cutoff_bounds)
        except (TypeError, ValueError):
            raise OptimizationError(
                f"velocity filter cutoff_bounds = {self.cutoff_bounds!r}: give (low, high) [Hz]"
            ) from None
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
            raise OptimizationError(
                f"velocity filter cutoff_bounds = {self.cutoff_bounds!r}: need finite 0 < low < high [Hz]"
            )
        if isinstance(self.order, bool) or self.order not in (1, 2):
            raise OptimizationError(f"velocity filter order = {self.order!r}: use 1 or 2")
        if not (math.isfinite(self.noise_weight) and self.noise_weight >= 0.0):
            raise OptimizationError(
                f"velocity filter noise_weight = {self.noise_weight!r}: give a finite value >= 0"
            )
        object.__setattr__(self, "cutoff_bounds", (lo, hi))
        object.__setattr__(self, "order", int(self.order))
        object.__setattr__(self, "noise_weight", float(self.noise_weight))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        out = asdict(self)
        out["cutoff_bounds"] = list(self.cutoff_bounds)
        return out

    def noise(self, kd: np.ndarray, cutoff: np.ndarray, var_q: np.ndarray, dt: float) -> np.ndarray:
        """The noise term of candidates with derivative gains ``kd`` (B, n) and cutoffs (B,), shape (B,).

        ``noise_weight * sum_j kd_j^2 var_q_j G(f_c)`` with ``var_q`` (n,) [rad^2].
        """
        gain = np.array([velocity_noise_gain(float(f), self.order, dt) for f in np.atleast_1d(cutoff)])
        kd = np.atleast_2d(np.asarray(kd, dtype=float))
        return self.noise_weight * gain * np.sum(kd * kd * var_q, axis=1)
