"""The cascaded double-loop PD of the paper's eq. (6)-(8), with computed torque as in eq. (9).

The outer (position) loop commands a velocity ``v = qd_d + Kp e``; the inner (velocity) loop
commands an acceleration ``a = qdd_d + Kd (v - qd)``; the computed torque ``M0 a + C0 qd + G0``
makes it the arm's. The closed-loop error obeys ``e'' + Kd e' + Kd Kp e = 0``: with the paper's tuned
gains (Kp = 120.28, Kd = 157.92) that is a damping ratio of about 0.57 at about 138 rad/s, whereas
the same numbers in the parallel form of eq. (4) give poles near -157 and -0.77 rad/s.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from armtune.control.base import ComputedTorqueModel, Controller


@dataclass(frozen=True)
class CascadePD(ComputedTorqueModel, Controller):
    """Cascaded position/velocity PD with computed torque.

    Parameters
    ----------
    kp : float or array_like, shape (n,)
        Outer-loop gain [1/s]: velocity command per unit position error.
    kd : float or array_like, shape (n,)
        Inner-loop gain [1/s]: acceleration command per unit velocity error.
    model_state : {"desired", "measured"}
        Where M0, C0 and G0 are evaluated (see :class:`~armtune.control.pd.ComputedTorquePD`).
    """

    kp: Any = 120.2798
    kd: Any = 157.9241
    model_state: str = "desired"
    law = "cascade"
