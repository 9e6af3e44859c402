"""SimulationResult: what a batch of closed-loop runs produced, candidate by candidate."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from armtune.errors import SimulationError
from armtune.sim.sensing import Sensing

if TYPE_CHECKING:
    import pandas as pd

    from armtune.analysis.metrics import TrackingMetrics
    from armtune.disturbances import Disturbance
    from armtune.robot.model import RobotModel
    from armtune.sim.kernel.bundles import Outputs
    from armtune.sim.request import Request

#: Metric rows the kernel accumulates per joint, in its order. ``*_sum`` are the paper's per-sample
#: sums over all T samples [rad^2, rad, s rad^2, s rad]; the others are trapezoid integrals over time
#: [rad^2 s, rad s, rad^2 s^2, rad s^2]; ``effort_sq`` is the integral of tau^2 [N^2 m^2 s] and
#: ``effort_abs`` of |tau| [N m s] under the zero-order hold; ``torque_rate_sq`` the integral of the
#: squared rate of the applied torque, ``sum_{k>=1} ((tau_k - tau_{k-1}) / dt)^2 dt`` [N^2 m^2 / s],
#: and ``feedback_effort_sq`` of ``(tau - tau_ideal)^2`` [N^2 m^2 s] (the torque beyond the model's
#: feed-forward on the reference, so that gravity does not dominate).
METRIC_NAMES = (
    "ISE_sum",
    "IAE_sum",
    "ITSE_sum",
    "ITAE_sum",
    "ISE",
    "IAE",
    "ITSE",
    "ITAE",
    "max_abs_error",
    "effort_sq",
    "effort_abs",
    "torque_rate_sq",
    "feedback_effort_sq",
)
STATUS_NAMES = ("ok", "diverged", "limit_violated", "error_bound", "solver_failed")
_TOTALS = {"max_abs_error": np.max}


def metrics_rows(metrics: np.ndarray) -> dict[str, np.ndarray]:
    """Split the kernel's (B, N_METRICS, n) array into named (B, n) arrays."""
    return {name: metrics[:, i, :].copy() for i, name in enumerate(METRIC_NAMES)}


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Outcome of :func:`armtune.simulate` for a batch of B candidates over T samples.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Sample times [s].
    q_ref, qd_ref : ndarray, shape (T, n)
        The reference [rad, rad/s].
    tau_ideal : ndarray, shape (T, n)
        The nominal computed torque along the reference, ``M0(q_d) qdd_d + C0 qd_d + G0`` [N m].
    q, qd, tau, tau_disturbance : ndarray, shape (B, T, n) or None
        Actual joint state, applied torque (saturated, then through the sensing's rate limit,
        delay and actuator lag when those are on), and the torque ``J(q)^T W`` of the flange
        wrench at the start of each step [rad, rad/s, N m]; None unless recorded. After a candidate
        fails its series stop (zeros from ``fail_step`` on).
    gains : ndarray, shape (B, T, 4n) or None
        Scheduler factors per joint: raw Kp, raw Kd, filtered Kp, filtered Kd (1 without scheduling).
    status : tuple of str, length B
        ``"ok"``, ``"diverged"`` (non-finite state), ``"limit_violated"`` (beyond the joint limits
        by the margin), ``"error_bound"`` (tracking error above the bound) or ``"solver_failed"``.
    fail_step : ndarray, shape (B,)
        Sample index where a failed candidate stopped (-1 when ok).
    metrics : dict of str to ndarray, shape (B, n)
        Per-joint metrics (:data:`METRIC_NAMES`); +inf for failed candidates.
    saturation_time : ndarray, shape (B, n)
        Time each joint's torque spent at its effort limit [s].
    disturbance : Disturbance
        The realisation applied (its wrench is what acted on the flange).
    integrator, engine : str
    dt : float
        Control period [s].
    substeps : int
    seed : int or None
    controllers : tuple of str
        One description per candidate.
    sensing : Sensing
        The realistic loop's options the run used (:class:`armtune.sim.sensing.Sensing`; candidate
        0's where they differ per candidate).
    candidate_sensing : tuple of Sensing
        One per candidate where the batch ran per-candidate sensing, else empty.
    """

    t: np.ndarray
    q_ref: np.ndarray
    qd_ref: np.ndarray
    tau_ideal: np.ndarray
    status: tuple[str, ...]
    fail_step: np.ndarray
    metrics: dict[str, np.ndarray]
    saturation_time: np.ndarray
    disturbance: Disturbance
    integrator: str
    engine: str
    dt: float
    substeps: int
    seed: int | None
    controllers: tuple[str, ...]
    q: np.ndarray | None = None
    qd: np.ndarray | None = None
    tau: np.ndarray | None = None
    tau_disturbance: np.ndarray | None = None
    gains: np.ndarray | None = None
    extra: dict[str, Any] = field(default_factory=dict)
    sensing: Sensing = field(default_factory=Sensing)
    candidate_sensing: tuple[Sensing, ...] = ()

    @classmethod
    def build(cls, req: Request, out: Outputs, *, engine: str, tau_ideal: np.ndarray) -> SimulationResult:
        """The result of a run of ``req`` by ``engine`` (its name), from the engine's outputs ``out``
        (the kernel's :class:`~armtune.sim.kernel.bundles.Outputs`; their series are kept where
        ``req.record``) and the model's torque on the reference ``tau_ideal`` (T, n) [N m]."""
        ref, rec = req.reference, req.record
        return cls(
            t=np.asarray(ref.t),
            q_ref=np.asarray(ref.q),
            qd_ref=np.asarray(ref.qd),
            tau_ideal=tau_ideal,
            status=tuple(STATUS_NAMES[int(s)] for s in out.status),
            fail_step=out.fail_step,
            metrics=metrics_rows(out.metrics),
            saturation_time=out.sat_steps * req.dt,
            disturbance=req.disturbance,
            integrator=req.options.integrator,
            engine=engine,
            dt=req.dt,
            substeps=req.options.substeps,
            seed=req.seed,
            controllers=tuple(c.describe() for c in req.controllers),
            q=out.Q if rec else None,
            qd=out.QD if rec else None,
            tau=out.TAU if rec else None,
            tau_disturbance=out.TAUD if rec else None,
            gains=out.AUX if rec else None,
            sensing=req.sensing,
            candidate_sensing=req.candidate_sensing if len(req.candidate_sensing) > 1 else (),
        )

    # -- access ------------------------------------------------------------------------------
    def select(self, b: int) -> SimulationResult:
        """Candidate ``b`` as a one-candidate result (its series too, if recorded)."""

        def cut(a: np.ndarray | None) -> np.ndarray | None:
            return None if a is None else a[b : b + 1]

        return dataclasses.replace(
            self,
            status=(self.status[b],),
            fail_step=self.fail_step[b : b + 1],
            metrics={k: v[b : b + 1] for k, v in self.metrics.items()},
            saturation_time=self.saturation_time[b : b + 1],
            controllers=(self.controllers[b],),
            q=cut(self.q),
            qd=cut(self.qd),
            tau=cut(self.tau),
            tau_disturbance=cut(self.tau_disturbance),
            gains=cut(self.gains),
            sensing=self.candidate_sensing[b] if self.candidate_sensing else self.sensing,
            candidate_sensing=(),
        )

    @property
    def batch(self) -> int:
        """Number of candidates B."""
        return len(self.status)

    @property
    def ok(self) -> np.ndarray:
        """Boolean mask (B,) of the candidates that ran to the end."""
        return np.array([s == "ok" for s in self.status])

    def metric(self, name: str, total: bool = True) -> np.ndarray:
        """A metric per candidate: summed over joints (B,) or per joint (B, n).

        ``max_abs_error`` totals by the maximum over joints instead of the sum.
        """
        if name not in self.metrics:
            raise SimulationError(f"unknown metric {name!r}; available: {', '.join(METRIC_NAMES)}")
        values = self.metrics[name]
        if not total:
            return values
        return _TOTALS.get(name, np.sum)(values, axis=1)

    def rms_error(self) -> np.ndarray:
        """Root-mean-square tracking error per joint over the samples, shape (B, n) [rad]."""
        return np.sqrt(self.metrics["ISE_sum"] / len(self.t))

    def _require_series(self) -> None:
        if self.q is None:
            raise SimulationError("this result has no time series; simulate with record=True")

    @property
    def error(self) -> np.ndarray:
        """Tracking error ``q_ref - q``, shape (B, T, n) [rad] (recorded results only)."""
        self._require_series()
        assert self.q is not None
        return self.q_ref[None] - self.q

    def tracking_errors(self, candidate: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """One candidate's error ``q_ref - q`` [rad] and rate ``qd_ref - qd`` [rad/s], shape (T, n) each.

        For :meth:`armtune.control.FuzzyPD.from_errors`: the candidate must have run to the end
        of a recorded simulation.
        """
        self._require_series()
        assert self.q is not None and self.qd is not None
        if not 0 <= candidate < self.batch:
            raise SimulationError(f"candidate {candidate} out of range for a batch of {self.batch}")
        if self.status[candidate] != "ok":
            raise SimulationError(
                f"candidate {candidate} did not run to the end ({self.status[candidate]}); "
                "derive the scaling from a stable run of the base controller"
            )
        return self.q_ref - self.q[candidate], self.qd_ref - self.qd[candidate]

    def tracking(self, kind: str = "integral", robot: RobotModel | None = None) -> TrackingMetrics:
        """Metrics of the recorded series (:func:`armtune.analysis.metrics.tracking_metrics`), all candidates.

        With ``robot`` (the plant), the flange position error (RMS and max [m]) is included too.
        Failed candidates are +inf.
        """
        from armtune.analysis.metrics import tracking_metrics

        self._require_series()
        assert self.q is not None and self.tau is not None
        extra: dict[str, Any] = {}
        if robot is not None:
            extra = {"robot": robot, "q": self.q, "q_ref": np.broadcast_to(self.q_ref, self.q.shape)}
        return tracking_metrics(
            self.t, self.error, kind=kind, tau=self.tau[:, :-1], diverged=~self.ok, **extra
        )

    def to_frame(self, candidate: int = 0) -> pd.DataFrame:
        """Time series of one candidate as a DataFrame (t, q_ref*, q*, qd*, tau*, tau_ideal*, ...)."""
        import pandas as pd

        self._require_series()
        assert self.q is not None and self.qd is not None and self.tau is not None
        n = self.q_ref.shape[1]
        cols: dict[str, np.ndarray] = {"t": self.t}
        series = {
            "q_ref": self.q_ref,
            "q": self.q[candidate],
            "qd_ref": self.qd_ref,
            "qd": self.qd[candidate],
            "tau": self.tau[candidate],
            "tau_ideal": self.tau_ideal,
        }
        if self.tau_disturbance is not None:
            series["tau_dist"] = self.tau_disturbance[candidate]
        for key, arr in series.items():
            for j in range(n):
                cols[f"{key}{j + 1}"] = arr[:, j]
        return pd.DataFrame(cols)

    def metrics_frame(self) -> pd.DataFrame:
        """Total metrics per candidate with status, as a DataFrame (one row per candidate)."""
        import pandas as pd

        data: dict[str, Any] = {
            "controller": list(self.controllers),
            "status": list(self.status),
            "fail_step": self.fail_step,
        }
        for name in METRIC_NAMES:
            data[name] = self.metric(name)
        return pd.DataFrame(data)

    def plot(self, path: str | Path, candidate: int = 0, **kwargs: Any) -> Path:
        """Write a tracking plot of one candidate (reference vs actual, error, torque) to ``path``."""
        from armtune.plotting.sim import plot_tracking

        self._require_series()
        return plot_tracking(self, path, candidate=candidate, **kwargs)
