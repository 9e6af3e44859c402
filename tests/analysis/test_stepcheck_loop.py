"""The step check's closed-loop rule on its own: a friction-free plant, where the loop mode binds.

Every other step-check test has its limit set by the friction mode or the sensor filter; here the
plant has no joint friction, so ``dt_max`` is the loop rule's, ``|lambda_loop| dt <= 1``, with
``lambda_loop`` the eigenvalue of the continuous error dynamics computed by ``numpy.linalg.eigvals``.
"""

from __future__ import annotations

import numpy as np
import pytest

from armtune.control import CascadePD, ComputedTorquePD
from armtune.errors import SimulationError
from armtune.sim.scenario import ScenarioConfig

MOTION = {"kind": "sinusoid", "amplitude": 0.05, "frequency": 1.0}


def _scenario(dt: float):
    return ScenarioConfig.model_validate(
        {
            "plant": {"viscous": 0.0, "coulomb": 0.0},
            "disturbance": {"preset": "none"},
            "motion": {**MOTION, "duration": 200 * dt},
            "simulation": {"dt": dt},
        }
    ).build()


def _eigen_limit(kp: np.ndarray, kd: np.ndarray, cascade: bool) -> float:
    """``max |lambda|`` of the error dynamics ``e'' = -kd e' - k e`` (``k = kd kp`` for the cascade)
    on every joint, from the eigenvalues of its companion matrix."""
    stiff = kd * kp if cascade else kp
    lam = [np.abs(np.linalg.eigvals([[0.0, 1.0], [-k, -a]])).max() for k, a in zip(stiff, kd, strict=True)]
    return float(max(lam))


CASES = {
    # overdamped on joint 2 (roots 998.4 and 1.6), underdamped elsewhere (|lambda| = sqrt(kp))
    "computed-torque PD": (
        ComputedTorquePD(kp=[400, 400, 9e4, 400, 400, 400], kd=[20, 1000, 20, 20, 20, 20]),
        False,
    ),
    "cascade PD": (CascadePD(kp=30.0, kd=[40, 40, 40, 40, 40, 900.0]), True),
}


@pytest.mark.parametrize("name", list(CASES))
def test_loop_mode_sets_dt_max_and_the_step_either_side_of_it(name):
    ctrl, cascade = CASES[name]
    probe = _scenario(1e-4)
    report = probe.check_step([ctrl])
    assert report.ok and not np.any(report.friction)  # friction-free: only the loop rule limits dt
    kp, kd = ctrl.gains(6)
    lam = _eigen_limit(np.asarray(kp, float), np.asarray(kd, float), cascade)
    assert report.dt_max == pytest.approx(1.0 / lam, rel=1e-12, abs=0.0)
    assert report.worst()[0].startswith("closed loop")
    above = _scenario(report.dt_max * (1 + 1e-6))
    with pytest.raises(SimulationError, match=r"closed loop .*\|lambda\| dt = 1 > 1"):
        above.check_step([ctrl])
    below = _scenario(report.dt_max * (1 - 1e-6)).check_step([ctrl])
    assert below.ok and below.dt_max == pytest.approx(report.dt_max, rel=1e-12)
