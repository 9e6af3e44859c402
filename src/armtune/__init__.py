"""armtune: precise robot-arm trajectory tracking.

Model a manipulator (:mod:`armtune.robot`), plan smooth reference motions
(:mod:`armtune.trajectories`), simulate the closed loop under disturbances (:mod:`armtune.sim`), and tune
its controllers with metaheuristics (:mod:`armtune.optim`, :mod:`armtune.tuning`).
"""

from armtune._version import __version__

__all__ = ["__version__"]
