"""Repeated trials of one motion: the trial loop of iterative learning control (the paper's eq. 17).

:func:`run_trials` runs an :class:`~armtune.control.ilc.IterativeLearningPD` over ``trials``
repetitions of a reference: each trial is one :func:`armtune.simulate` call from the same initial
state under the same (repeating) disturbance realisation, and between trials the learner's update
step (:meth:`~armtune.control.ilc.IterativeLearningPD.update`) turns the torque the arm received
into the next trial's feed-forward. What is learned comes back explicit in the :class:`ILCResult`,
with the trial-domain norms and the trial functional V^j (see :mod:`armtune.control.ilc`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from armtune.control.ilc import IterativeLearningPD, inertia_along
from armtune.disturbances import Disturbance
from armtune.errors import ControllerError
from armtune.motion import Trajectory
from armtune.robot.model import RobotModel
from armtune.sim.engine import simulate
from armtune.sim.result import SimulationResult

if TYPE_CHECKING:
    import pandas as pd


@dataclass(frozen=True, eq=False)
class ILCResult:
    """What :func:`run_trials` produced, trial by trial.

    Per-trial arrays have one row per trial run (trial numbers in ``trial``); totals sum (IAE, ISE,
    V) or take the maximum (max ``|e|``) over joints, ``rms`` is over all samples and joints.

    Attributes
    ----------
    trial : ndarray, shape (N,)
        1, 2, ..., N.
    beta : ndarray, shape (N,)
        Gain factor of each trial.
    kp, kd : ndarray, shape (N, n)
        Gains of each trial [N m/rad, N m s/rad].
    status : tuple of str, length N
        The simulator's status per trial; the run stops after a trial that is not ``"ok"``.
    iae, ise, max_abs, rms, V : ndarray, shape (N,)
        Total IAE [rad s], ISE [rad^2 s], max ``|e|`` [rad], RMS error [rad], and the trial functional
        V [J s] (see :mod:`armtune.control.ilc`); +inf for a failed trial.
    iae_joint, ise_joint, max_abs_joint, rms_joint, V_joint : ndarray, shape (N, n)
        The same per joint.
    initial : ndarray, shape (T, n)
        tau^0 [N m].
    feedforward : ndarray, shape (T, n)
        The learned torque tau^N: the applied torque of the last successful trial [N m]; the next
        trial would use its Q-filtered version, :attr:`next_feedforward`.
    next_feedforward : ndarray, shape (T, n)
    last : SimulationResult
        The last trial's run (recorded).
    runs : tuple of SimulationResult
        Every trial's run when asked for (``keep_runs=True``), else empty.
    dt : float
        Control period [s].
    """

    trial: np.ndarray
    beta: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    status: tuple[str, ...]
    iae: np.ndarray
    ise: np.ndarray
    max_abs: np.ndarray
    rms: np.ndarray
    V: np.ndarray
    iae_joint: np.ndarray
    ise_joint: np.ndarray
    max_abs_joint: np.ndarray
    rms_joint: np.ndarray
    V_joint: np.ndarray
    initial: np.ndarray
    feedforward: np.ndarray
    next_feedforward: np.ndarray
    last: SimulationResult
    dt: float
    runs: tuple[SimulationResult, ...] = field(default=())

    _NORMS = ("iae", "ise", "max_abs", "rms", "V")

    @property
    def trials(self) -> int:
        """Number of trials run."""
        return len(self.trial)

    @property
    def converged_ok(self) -> bool:
        """Whether every trial ran to the end."""
        return all(s == "ok" for s in self.status)

    def norm(self, name: str = "iae") -> np.ndarray:
        """A per-trial total by name: ``iae``, ``ise``, ``max_abs``, ``rms`` or ``V``."""
        if name not in self._NORMS:
            raise ControllerError(f"unknown trial norm {name!r}; use one of {', '.join(self._NORMS)}")
        return getattr(self, name)

    def relative(self, name: str = "iae") -> np.ndarray:
        """A per-trial total divided by its trial-1 value."""
        values = self.norm(name)
        with np.errstate(invalid="ignore", divide="ignore"):
            return values / values[0]

    def is_monotone(self, name: str = "iae") -> bool:
        """Whether the norm falls strictly from every trial to the next."""
        values = self.norm(name)
        return bool(np.all(np.isfinite(values)) and np.all(np.diff(values) < 0.0))

    def to_frame(self) -> pd.DataFrame:
        """One row per trial: trial, beta, status, the totals, and each joint's IAE."""
        import pandas as pd

        data: dict[str, Any] = {"trial": self.trial, "beta": self.beta, "status": list(self.status)}
        for name in self._NORMS:
            data[name] = self.norm(name)
            data[f"{name}_rel"] = self.relative(name)
        for j in range(self.iae_joint.shape[1]):
            data[f"iae{j + 1}"] = self.iae_joint[:, j]
        return pd.DataFrame(data)

    def plot(self, path: str | Path, **kwargs: Any) -> Path:
        """Write the error norms per trial (:func:`armtune.plotting.ilc.plot_ilc`) to ``path``."""
        from armtune.plotting.ilc import plot_ilc

        return plot_ilc(self, path, **kwargs)


def run_trials(
    learner: IterativeLearningPD,
    plant: RobotModel,
    reference: Trajectory,
    *,
    trials: int = 10,
    nominal: RobotModel | None = None,
    disturbance: Disturbance | None = None,
    feedforward: np.ndarray | None = None,
    keep_runs: bool = False,
    **simulate_options: Any,
) -> ILCResult:
    """Run ``trials`` repetitions of ``reference``, learning the feed-forward between them.

    Parameters
    ----------
    learner : IterativeLearningPD
        The learning law (gains, schedule, Q-filter, tau^0).
    plant : RobotModel
        The arm (its friction and armature act).
    reference : Trajectory
        The repeated motion; every trial starts from its initial state (or ``q0``, ``qd0`` in
        ``simulate_options``).
    trials : int
        Number of trials (>= 1).
    nominal : RobotModel, optional
        The controller's model: for ``initial="nominal"`` and for V's inertia (default: plant).
    disturbance : Disturbance, optional
        The realisation, the same in every trial (a repeating disturbance).
    feedforward : ndarray, shape (T, n), optional
        A tau^0 of one's own [N m] (e.g. the feed-forward of an earlier run); overrides
        ``initial``.
    keep_runs : bool
        Keep every trial's SimulationResult in the result.
    **simulate_options
        Passed to :func:`armtune.simulate` (``integrator``, ``substeps``, ``q0``, ...).

    Returns
    -------
    ILCResult
    """
    if not isinstance(trials, int | np.integer) or trials < 1:
        raise ControllerError(f"trials must be a positive integer, got {trials!r}")
    for key in ("record", "feedforward", "engine"):
        if key in simulate_options:
            raise ControllerError(f"{key!r} is set by the learning loop; do not pass it")
    nom = nominal if nominal is not None else plant
    n, dt = reference.n, float(reference.dt)
    tau0 = learner.initial_feedforward(reference, nom, feedforward)
    M = inertia_along(nom, reference)
    kp1, _ = learner.gains(1, n)
    learned = tau0
    rows: dict[str, list[Any]] = {k: [] for k in ("beta", "kp", "kd", "status", "joint")}
    runs: list[SimulationResult] = []
    last = None
    for j in range(1, int(trials) + 1):
        ctrl, ff = learner.update(j, learned, dt)
        res = simulate(
            plant,
            reference,
            [ctrl],
            nominal=nominal,
            disturbance=disturbance,
            feedforward=ff,
            record=True,
            **simulate_options,
        )
        rows["beta"].append(learner.beta(j))
        rows["kp"].append(np.asarray(ctrl.kp, dtype=float))
        rows["kd"].append(np.asarray(ctrl.kd, dtype=float))
        rows["status"].append(res.status[0])
        rows["joint"].append(_trial_norms(res, M, kp1))
        if keep_runs:
            runs.append(res)
        last = res
        if res.status[0] != "ok":
            break
        assert res.tau is not None
        learned = res.tau[0].copy()
    assert last is not None
    joint = np.stack(rows["joint"])
    iae_j, ise_j, max_j, ms_j, v_j = (joint[:, i] for i in range(5))
    return ILCResult(
        trial=np.arange(1, len(rows["beta"]) + 1),
        beta=np.array(rows["beta"]),
        kp=np.stack(rows["kp"]),
        kd=np.stack(rows["kd"]),
        status=tuple(rows["status"]),
        iae=iae_j.sum(axis=1),
        ise=ise_j.sum(axis=1),
        max_abs=max_j.max(axis=1),
        rms=np.sqrt(ms_j.mean(axis=1)),
        V=v_j.sum(axis=1),
        iae_joint=iae_j,
        ise_joint=ise_j,
        max_abs_joint=max_j,
        rms_joint=np.sqrt(ms_j),
        V_joint=v_j,
        initial=tau0,
        feedforward=learned,
        next_feedforward=learner.filter(learned, dt),
        last=last,
        dt=dt,
        runs=tuple(runs),
    )


def _trial_norms(res: SimulationResult, M: np.ndarray, kp1: np.ndarray) -> np.ndarray:
    """Per-joint IAE, ISE, max abs error, mean e^2 and V of one trial, shape (5, n); inf if it failed."""
    n = M.shape[1]
    if res.status[0] != "ok":
        return np.full((5, n), np.inf)
    assert res.qd is not None
    e = res.error[0]
    ed = res.qd_ref - res.qd[0]
    # per-joint share of the kinetic term: de_i (M de)_i / 2 sums to de^T M de / 2
    kinetic = 0.5 * ed * np.einsum("kij,kj->ki", M, ed)
    density = kinetic + 0.5 * kp1 * e * e
    V = np.trapezoid(density, dx=res.dt, axis=0)
    return np.stack(
        [
            res.metrics["IAE"][0],
            res.metrics["ISE"][0],
            res.metrics["max_abs_error"][0],
            np.mean(e * e, axis=0),
            V,
        ]
    )


__all__ = ["ILCResult", "run_trials"]
