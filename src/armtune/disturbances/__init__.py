"""Disturbances of the closed loop: flange wrenches, sensor noise and quantisation, presets.

What the simulator perturbs, drawn *before* a simulation from the caller's
:class:`numpy.random.Generator`, so that a run is a pure function of its inputs: the same generator
state gives bit-identical arrays, and every candidate of a batch (a population being tuned) sees the
same realisation unless per-candidate realisations are asked for (a leading batch axis ``B``).

* **Wrenches** act *on* the flange: force [N] then moment [N m], world-aligned axes, the moment about
  the flange origin (the convention of :mod:`armtune.robot.pinocchio`). The simulator maps sample ``k``
  through ``J(q)^T`` of the actual state and holds it over control step ``k`` (zero-order hold), so
  the impulse a signal delivers is ``sum_k w_k dt``. Generators: :func:`step_wrench`,
  :func:`impulse_wrench`, :func:`band_limited_wrench`, :func:`poisson_bump_wrench`; forces acting at
  a tool point off the flange: :func:`tool_offset_wrench`.
* **Sensor noise**: Gaussian noise on the measured ``q`` and ``qd`` (:func:`measurement_noise`) and
  uniform quantisation (:func:`quantize`); the controller sees
  ``quantize(x + noise, quantum)`` (:func:`measure`).
* **Model mismatch** lives next to the robot model, in :mod:`armtune.robot.mismatch` (the "true
  plant" from a nominal one); its names are also importable from here.
* **Robustness draws** (:mod:`armtune.disturbances.draws`): mass-mismatched plants and one
  realisation per plant, from seeds, the scheme of every robustness study.
* **Presets** (:data:`PRESETS`, :func:`make_disturbance`): ``"none"`` and ``"paper"``, our reading of
  the paper's "random external forces applied to the end effector and simulated sensor noise".

The package: :mod:`~armtune.disturbances.wrenches`, :mod:`~armtune.disturbances.sensors`, the seeded
realisation :mod:`~armtune.disturbances.realisation` and :mod:`~armtune.disturbances.presets`.

All sampled arrays are time-major at the control period ``dt``: sample ``k`` belongs to time
``k dt`` from the start of the motion, ``T`` samples in all (a 10 s motion at 1 ms has T = 10001).
"""

from __future__ import annotations

from typing import Any

from armtune.disturbances.presets import PRESETS, DisturbancePreset, make_disturbance
from armtune.disturbances.realisation import Disturbance, combine
from armtune.disturbances.sensors import encoder_quantum, measure, measurement_noise, quantize, quantize_value
from armtune.disturbances.wrenches import (
    WRENCH_LABELS,
    band_limited_wrench,
    impulse_wrench,
    poisson_bump_wrench,
    poisson_event_times,
    pulse_profile,
    step_wrench,
    tool_offset_wrench,
)

#: Names of :mod:`armtune.robot.mismatch` importable from here (loaded on first use: the robot
#: package imports this package's argument checks).
_MISMATCH = ("ModelMismatch", "mass_mismatch_models", "merge_payload", "random_mass_mismatch")

__all__ = [
    "PRESETS",
    "WRENCH_LABELS",
    "Disturbance",
    "DisturbancePreset",
    "ModelMismatch",
    "band_limited_wrench",
    "combine",
    "encoder_quantum",
    "impulse_wrench",
    "make_disturbance",
    "mass_mismatch_models",
    "measure",
    "measurement_noise",
    "merge_payload",
    "poisson_bump_wrench",
    "poisson_event_times",
    "pulse_profile",
    "quantize",
    "quantize_value",
    "random_mass_mismatch",
    "step_wrench",
    "tool_offset_wrench",
]


def __getattr__(name: str) -> Any:
    if name in _MISMATCH:
        from armtune.robot import mismatch

        return getattr(mismatch, name)
    raise AttributeError(f"module 'armtune.disturbances' has no attribute {name!r}")
