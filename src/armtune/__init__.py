"""armtune: precise robot-arm trajectory tracking.

Model a manipulator (:mod:`armtune.robot`), plan smooth reference motions (:mod:`armtune.motion.trajectory`),
simulate the closed loop under disturbances (:func:`armtune.simulate`), and tune its controllers with
metaheuristics (:mod:`armtune.optim`, :mod:`armtune.tuning.problem`).

``armtune.simulate`` is imported on first use, so that ``import armtune`` (and the command line)
stays fast: the simulator pulls in Numba.
"""

from typing import Any

from armtune._version import __version__

__all__ = ["__version__", "simulate"]


def __getattr__(name: str) -> Any:
    if name == "simulate":
        from armtune.sim import simulate

        return simulate
    raise AttributeError(f"module 'armtune' has no attribute {name!r}")
