"""Computed-torque PD (paper eq. 4 and the textbook form) and independent-joint PD.

Gains are scalars shared by all joints (the paper's style) or per-joint vectors. For the
computed-torque forms ``kp`` [1/s^2] and ``kd`` [1/s] shape the error dynamics
``e'' + Kd e' + Kp e = 0`` of an exactly modelled arm; for the independent-joint forms they are
stiffness [N m/rad] and damping [N m s/rad].
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from armtune.control.base import ComputedTorqueModel, Controller, ParameterSpec


@dataclass(frozen=True)
class ComputedTorquePD(ComputedTorqueModel, Controller):
    """``tau = M0(x)(qdd_d + Kd e' + Kp e) + C0(x) qd + G0(x)`` with ``e = q_d - q``.

    Parameters
    ----------
    kp, kd : float or array_like, shape (n,)
        Proportional [1/s^2] and derivative [1/s] gains.
    model_state : {"desired", "measured"}
        Where the nominal model is evaluated: on the desired state, the paper's eq. (4)
        ``M0(q_d)(...) + C0(q_d, qd_d) qd_d + G0(q_d)`` (its terms are computed once per trajectory),
        or on the measured state, the textbook computed torque.
    """

    kp: Any = 100.0
    kd: Any = 20.0
    model_state: str = "desired"
    law = "parallel"


@dataclass(frozen=True)
class IndependentJointPD(Controller):
    """``tau = Kp e + Kd e' (+ G0(q))``: decentralised PD with optional gravity compensation.

    Parameters
    ----------
    kp, kd : float or array_like, shape (n,)
        Stiffness [N m/rad] and damping [N m s/rad].
    gravity_compensation : bool
        Add the nominal gravity torque at the measured configuration.
    """

    kp: Any = 100.0
    kd: Any = 10.0
    gravity_compensation: bool = True
    law = "parallel"

    @property
    def mode(self) -> str:  # type: ignore[override]
        return "pd_gravity" if self.gravity_compensation else "pd_plain"

    @classmethod
    def param_space(cls) -> tuple[ParameterSpec, ...]:
        return (ParameterSpec("kp", 0.0, 500.0, "N m/rad"), ParameterSpec("kd", 0.0, 50.0, "N m s/rad"))
