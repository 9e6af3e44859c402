"""Named disturbance recipes: :data:`PRESETS` (``"none"`` and ``"paper"``, our reading of the paper's
"random external forces applied to the end effector and simulated sensor noise") and
:func:`make_disturbance`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from types import MappingProxyType

import numpy as np

from armtune.disturbances._checks import (
    _SHAPES,
    Shape,
    _check_dt,
    _check_float,
    _check_int,
    _check_range,
    _check_rng,
)
from armtune.disturbances.realisation import Disturbance
from armtune.disturbances.sensors import measurement_noise
from armtune.disturbances.wrenches import (
    band_limited_wrench,
    poisson_bump_wrench,
)
from armtune.errors import DisturbanceError


@dataclass(frozen=True, kw_only=True)
class DisturbancePreset:
    """A recipe for a disturbance realisation: force bumps, force noise and encoder noise.

    All wrench parts are *forces* at the flange origin (no moments): see :data:`PRESETS` for why.

    Attributes
    ----------
    name, description : str
        The preset's name (the realisation's label; the key of a shipped one in :data:`PRESETS`) and a
        one-line summary.
    bump_rate : float
        Poisson rate of force bumps [1/s] (0: none).
    bump_amplitude : (float, float)
        Range of the bumps' peak force, drawn uniformly [N].
    bump_width : float
        Duration of one bump [s].
    bump_shape : {"rect", "half_sine", "raised_cosine"}
        Profile of one bump (:func:`~armtune.disturbances.pulse_profile`).
    noise_rms : float
        RMS of each force component of the band-limited noise [N] (0: none).
    noise_cutoff : float
        Butterworth cutoff of the force noise [Hz].
    noise_order : int
        Butterworth order of the force noise.
    q_std : float
        Standard deviation of the Gaussian position noise [rad].
    qd_std : float
        Standard deviation of the Gaussian velocity noise [rad/s].
    q_quantum, qd_quantum : float
        Quantisation steps [rad, rad/s] (0: none); not changed by ``scale``.
    """

    name: str
    description: str = ""
    bump_rate: float = 0.0
    bump_amplitude: tuple[float, float] = (0.0, 0.0)
    bump_width: float = 0.1
    bump_shape: Shape = "half_sine"
    noise_rms: float = 0.0
    noise_cutoff: float = 2.0
    noise_order: int = 4
    q_std: float = 0.0
    qd_std: float = 0.0
    q_quantum: float = 0.0
    qd_quantum: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise DisturbanceError(f"a preset needs a non-empty name, got {self.name!r}")
        object.__setattr__(self, "bump_amplitude", _check_range(self.bump_amplitude, "bump_amplitude", "N"))
        for key, unit in (
            ("bump_rate", "1/s"),
            ("noise_rms", "N"),
            ("q_std", "rad"),
            ("qd_std", "rad/s"),
            ("q_quantum", "rad"),
            ("qd_quantum", "rad/s"),
        ):
            object.__setattr__(self, key, _check_float(getattr(self, key), key, unit=unit))
        for key, unit in (("bump_width", "s"), ("noise_cutoff", "Hz")):
            object.__setattr__(self, key, _check_float(getattr(self, key), key, positive=True, unit=unit))
        if self.bump_shape not in _SHAPES:
            raise DisturbanceError(f"bump_shape must be one of {_SHAPES}, got {self.bump_shape!r}")
        if not 1 <= _check_int(self.noise_order, "noise_order", 1) <= 10:
            raise DisturbanceError(f"noise_order must be 1 to 10, got {self.noise_order}")

    def sample(
        self, *, T: int, n: int, dt: float, rng: np.random.Generator, scale: float = 1.0
    ) -> Disturbance:
        """One realisation (batch axis 1); ``scale`` multiplies every amplitude and noise level.

        The draws happen in a fixed order (bumps, force noise, encoder noise) and parts with zero
        amplitude draw nothing.
        """
        rng = _check_rng(rng)
        s = _check_float(scale, "scale")
        T = _check_int(T, "T (number of samples)", 1)
        n = _check_int(n, "n (number of joints)", 1)
        dt = _check_dt(dt)
        wrench = np.zeros((T, 6))
        lo, hi = self.bump_amplitude
        if self.bump_rate > 0.0 and hi > 0.0 and s > 0.0:
            wrench += poisson_bump_wrench(
                rng,
                T=T,
                dt=dt,
                rate=self.bump_rate,
                amplitude=(s * lo, s * hi),
                width=self.bump_width,
                shape=self.bump_shape,
            )
        if self.noise_rms > 0.0 and s > 0.0 and T >= 2:
            wrench += band_limited_wrench(
                rng, T=T, dt=dt, rms=s * self.noise_rms, cutoff=self.noise_cutoff, order=self.noise_order
            )
        q_noise = qd_noise = None
        if (self.q_std > 0.0 or self.qd_std > 0.0) and s > 0.0:
            q_noise, qd_noise = measurement_noise(rng, T=T, n=n, q_std=s * self.q_std, qd_std=s * self.qd_std)
        return Disturbance.from_parts(
            T=T,
            n=n,
            dt=dt,
            wrench=wrench,
            q_noise=q_noise,
            qd_noise=qd_noise,
            q_quantum=self.q_quantum,
            qd_quantum=self.qd_quantum,
            label=self.name if s == 1.0 else f"{self.name} x {s:g}",
        )


_PAPER = DisturbancePreset(
    name="paper",
    description=(
        "our reading of the paper's 'random external forces applied to the end effector and simulated "
        "sensor noise': Poisson force bumps (0.5 /s, 1-3 N peak, 0.2 s half-sine, random direction), "
        "band-limited force noise (0.5 N RMS per axis, 2 Hz Butterworth order 4), Gaussian encoder noise "
        "(1e-4 rad on q, 1e-3 rad/s on qd); forces only, no moments"
    ),
    bump_rate=0.5,
    bump_amplitude=(1.0, 3.0),
    bump_width=0.2,
    bump_shape="half_sine",
    noise_rms=0.5,
    noise_cutoff=2.0,
    noise_order=4,
    q_std=1e-4,
    qd_std=1e-3,
)

#: Named disturbance presets.
#:
#: ``"none"``: no wrench, no noise.
#:
#: ``"paper"``: OUR READING of the paper's "random external forces applied to the end effector and
#: simulated sensor noise", which gives no magnitudes, times or spectra. We take
#:
#: * force bumps at Poisson times, 0.5 per second (about five in the 10 s circle), each a 0.2 s
#:   half-sine with a peak uniform in [1, 3] N along a direction uniform on the sphere: occasional
#:   pushes of a few newtons (light contact, a cable tug), far inside the arm's 5 kg payload;
#: * band-limited force noise, 0.5 N RMS on each force axis, 2 Hz fourth-order Butterworth: a slowly
#:   wandering load. Its band lies inside the error dynamics' bandwidth (about 10 rad/s for Kp = 100),
#:   so it shows up as tracking error instead of being filtered out by the loop and the arm's inertia;
#: * Gaussian encoder noise of 1e-4 rad on q (about two counts of a 17-bit encoder, 4.8e-5 rad per
#:   count) and 1e-3 rad/s on qd (a filtered finite difference at 1 kHz).
#:
#: Forces only, at the flange origin, which on the xArm6 lies on joint 6's axis: a pure force puts no
#: torque on the wrist roll, whose inertia is tiny (M66 about 1.4e-4 kg m^2 without armature). A
#: 0.1 N m moment about the tool axis would accelerate joint 6 by about 700 rad/s^2 at ``ready`` and
#: dominate every metric; a 3 N force reaches the wrist only through the coupling in M^-1 (up to 50
#: rad/s^2 without armature, under 5 with 0.05 kg m^2). Measured with the nominal xArm6 held at
#: ``ready`` under eq. 4 computed-torque PD (Kp = 100, Kd = 20, exact model, 1 ms, seeds 0-2): max |e|
#: about 0.01 rad on joints 1-3 and 0.10-0.19 rad on joints 4-6 without armature, 0.017 rad or less on
#: every joint with 0.05 kg m^2 armature; stable throughout. Scale it with
#: ``make_disturbance(..., scale=...)``.
PRESETS: Mapping[str, DisturbancePreset] = MappingProxyType(
    {"none": DisturbancePreset(name="none", description="no wrench, no noise"), "paper": _PAPER}
)


def make_disturbance(
    preset: str | DisturbancePreset,
    *,
    T: int,
    n: int,
    dt: float,
    rng: np.random.Generator,
    batch: int = 1,
    scale: float = 1.0,
) -> Disturbance:
    """Sample a preset disturbance.

    Parameters
    ----------
    preset : str or DisturbancePreset
        A name in :data:`PRESETS` (``"none"``, ``"paper"``) or a recipe of one's own.
    T : int
        Number of samples (the simulation's, e.g. 10001 for 10 s at 1 ms).
    n : int
        Number of joints.
    dt : float
        Control period [s].
    rng : numpy.random.Generator
        Source of every draw (required).
    batch : int
        1: one realisation shared by the whole batch; B > 1: B independent realisations, drawn one
        after another, so that realisation 0 equals the shared one from the same generator state.
        Per-candidate realisations hold ``B T (6 + 2 n)`` doubles (430 MB for B = 300, T = 10001,
        n = 6).
    scale : float
        Multiplies every force amplitude and noise level (0 gives no disturbance).

    Returns
    -------
    Disturbance
        With batch axes of length ``batch``.
    """
    if isinstance(preset, str):
        if preset not in PRESETS:
            raise DisturbanceError(f"unknown disturbance preset {preset!r}; choose one of {sorted(PRESETS)}")
        recipe = PRESETS[preset]
    elif isinstance(preset, DisturbancePreset):
        recipe = preset
    else:
        raise DisturbanceError(f"preset must be a name or a DisturbancePreset, got {type(preset).__name__}")
    rng = _check_rng(rng)
    batch = _check_int(batch, "batch", 1)
    rows = [recipe.sample(T=T, n=n, dt=dt, rng=rng, scale=scale) for _ in range(batch)]
    if batch == 1:
        return rows[0]
    return replace(
        rows[0],
        wrench=np.concatenate([r.wrench for r in rows]),
        q_noise=np.concatenate([r.q_noise for r in rows]),
        qd_noise=np.concatenate([r.qd_noise for r in rows]),
    )
