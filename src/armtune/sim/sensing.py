"""``Sensing``: the realistic loop's velocity estimate, control delay, actuator lag and torque-rate limit.

One control period ``dt``; at step k (the model of the realistic loop in both engines; docs/sensing.md):

1. the measured position ``q_m[k]`` is the quantised noisy encoder reading (the disturbance's);
2. the velocity is either the disturbance's noisy, quantised velocity (``velocity="noisy"``, the off
   value) or the backward difference ``(q_m[k] - q_m[k-1]) / dt`` with ``q_m[-1] = q_m[0] - qd0 dt``,
   low-passed by ``velocity_order`` critically damped first-order sections
   ``v[k] = v[k-1] + a (v_raw[k] - v[k-1])``, ``a = 1 - exp(-2 pi f_c dt)``, each started at ``qd0``;
3. the controller's saturated command ``tau_c[k]`` passes a rate limit
   ``tau_r[k] = tau_r[k-1] + clip(tau_c[k] - tau_r[k-1], -R dt, R dt)``, ``tau_r[-1] = tau_c[0]``;
4. is applied ``delay`` samples later (``tau_r[0]`` before that);
5. through a first-order actuator lag, exact for a held command:
   ``tau[k] = tau[k-1] + b (u[k] - tau[k-1])``, ``b = 1 - exp(-dt / tau_a)``, ``tau[-1] = u[0]``.

Every option off (the defaults) reproduces the loop without them bit for bit.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

from armtune.errors import SimulationError

VELOCITY_MODES = ("noisy", "difference")

#: Longest control delay [samples]: the step check's closed-loop matrix grows with it.
MAX_DELAY = 100


@dataclass(frozen=True)
class Sensing:
    """Options of the realistic loop (all off by default).

    Attributes
    ----------
    velocity : {"noisy", "difference"}
        ``"noisy"``: the disturbance's independent velocity noise (today's model). ``"difference"``:
        the filtered backward difference of the measured position (no velocity noise added).
    velocity_cutoff : float
        Low-pass cutoff of the difference estimate [Hz]; 0 or inf for no filter.
    velocity_order : {1, 2}
        Number of first-order sections in series (2: critically damped second order).
    delay : int
        Control delay from measurement to applied torque [samples] (0: none; at most :data:`MAX_DELAY`).
    actuator_tau : float
        Time constant of the first-order actuator (current-loop) lag [s] (0: none).
    torque_rate_limit : float
        Bound on the commanded torque's rate of change [N m/s] (inf: none).
    """

    velocity: str = "noisy"
    velocity_cutoff: float = 0.0
    velocity_order: int = 1
    delay: int = 0
    actuator_tau: float = 0.0
    torque_rate_limit: float = math.inf

    def __post_init__(self) -> None:
        if self.velocity not in VELOCITY_MODES:
            raise SimulationError(f"sensing.velocity must be one of {VELOCITY_MODES}, got {self.velocity!r}")
        fc = _number(self.velocity_cutoff, "velocity_cutoff")
        if math.isnan(fc) or fc < 0:
            raise SimulationError(
                f"sensing.velocity_cutoff must be >= 0 Hz (0 or inf: no filter), got {fc!r}"
            )
        if isinstance(self.velocity_order, bool) or self.velocity_order not in (1, 2):
            raise SimulationError(f"sensing.velocity_order must be 1 or 2, got {self.velocity_order!r}")
        if (
            isinstance(self.delay, bool)
            or not isinstance(self.delay, numbers.Integral)
            or not 0 <= self.delay <= MAX_DELAY
        ):
            raise SimulationError(
                f"sensing.delay must be an integer from 0 to {MAX_DELAY} [samples], got {self.delay!r}"
            )
        tau_a = _number(self.actuator_tau, "actuator_tau")
        if not (math.isfinite(tau_a) and tau_a >= 0):
            raise SimulationError(f"sensing.actuator_tau must be a finite number >= 0 s, got {tau_a!r}")
        rate = _number(self.torque_rate_limit, "torque_rate_limit")
        if math.isnan(rate) or rate <= 0:
            raise SimulationError(f"sensing.torque_rate_limit must be > 0 N m/s (inf: none), got {rate!r}")
        object.__setattr__(self, "velocity_cutoff", fc)
        object.__setattr__(self, "velocity_order", int(self.velocity_order))
        object.__setattr__(self, "delay", int(self.delay))
        object.__setattr__(self, "actuator_tau", tau_a)
        object.__setattr__(self, "torque_rate_limit", rate)

    @property
    def is_off(self) -> bool:
        """Whether every option is at its off value."""
        return (
            not self.difference
            and self.delay == 0
            and self.actuator_tau == 0.0
            and math.isinf(self.torque_rate_limit)
        )

    @property
    def difference(self) -> bool:
        """Whether the velocity is the backward difference of the measured position."""
        return self.velocity == "difference"

    @property
    def filter_order(self) -> int:
        """Sections of the velocity low-pass actually run: 0 without the difference or without a cutoff."""
        if not self.difference or self.velocity_cutoff == 0.0 or math.isinf(self.velocity_cutoff):
            return 0
        return self.velocity_order

    def filter_coefficient(self, dt: float) -> float:
        """``a = 1 - exp(-2 pi f_c dt)`` of each low-pass section (1 when there is no filter)."""
        if self.filter_order == 0:
            return 1.0
        return -math.expm1(-2.0 * math.pi * self.velocity_cutoff * dt)

    def lag_coefficient(self, dt: float) -> float:
        """``b = 1 - exp(-dt / tau_a)`` of the actuator lag (1 when there is no lag)."""
        if self.actuator_tau == 0.0:
            return 1.0
        return -math.expm1(-dt / self.actuator_tau)

    def to_dict(self) -> dict[str, Any]:
        """The options as plain values (inf as the string ``"inf"``), for JSON."""
        return {k: ("inf" if isinstance(v, float) and math.isinf(v) else v) for k, v in asdict(self).items()}


#: Options a batch's candidates must share; the cutoff, delay and actuator lag may differ per candidate.
SHARED_OPTIONS = ("velocity", "filter_order", "torque_rate_limit")


def batch_sensing(value: Sensing | Sequence[Sensing] | None, batch: int) -> tuple[Sensing, ...]:
    """The sensing of a batch of ``batch`` candidates: one for all, or one per candidate.

    Parameters
    ----------
    value : Sensing, sequence of Sensing (length 1 or ``batch``), or None (all off)
    batch : int
        Number of candidates B.

    Returns
    -------
    tuple of Sensing, length 1 or B
        Per-candidate options share :data:`SHARED_OPTIONS` (the kernel compiles one loop
        structure per batch); the velocity cutoff, delay and actuator lag may differ.

    Raises
    ------
    SimulationError
        A value that is not a Sensing, a wrong length, or candidates that differ in a shared option.
    """
    if value is None:
        return (Sensing(),)
    if isinstance(value, Sensing):
        items: tuple = (value,)
    else:
        items = tuple(value) if isinstance(value, list | tuple) and value else (value,)
    for item in items:
        if not isinstance(item, Sensing):
            raise SimulationError(
                f"sensing must be a Sensing or one per candidate, got {type(item).__name__}"
            )
    if len(items) not in (1, batch):
        raise SimulationError(f"give one sensing or one per controller ({batch}), got {len(items)}")
    for name in SHARED_OPTIONS:
        values = {getattr(s, name) for s in items}
        if len(values) > 1:
            raise SimulationError(
                f"a batch's sensing must share {name} (the cutoff, delay and actuator_tau may differ per "
                f"candidate); got {sorted(values, key=str)}: simulate them in separate calls"
            )
    return items


def _number(value: Any, name: str) -> float:
    if isinstance(value, bool):
        raise SimulationError(f"sensing.{name} must be a number, got {value!r}")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise SimulationError(f"sensing.{name} must be a number, got {value!r}") from None


#: The realistic loop every experiment on it and ``--sensing realistic`` use (sources in
#: ``configs/table4-v2.toml`` and docs/sensing.md): velocity from the encoder's backward difference through
#: a 40 Hz second-order low-pass, 2 samples from measurement to torque, a 2 ms actuator lag.
REALISTIC = Sensing(velocity="difference", velocity_cutoff=40.0, velocity_order=2, delay=2, actuator_tau=2e-3)
