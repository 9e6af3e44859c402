"""The one bridge from a gain vector to a cost: decode, simulate the whole population, score.

A :class:`TuningProblem` is an :class:`armtune.optim.Problem` whose objective runs closed-loop
simulations: each row of the population matrix becomes a controller (:class:`GainSpace`), the whole
population is simulated as one batch by the compiled kernel on a fixed, seeded
:class:`~armtune.sim.scenario.Scenario` (same motion, same disturbance realisation, same plant),
and :class:`Cost` turns each candidate's metrics into a number. A candidate that diverges, leaves
its joint limits or breaks the error bound costs +inf, which the optimiser treats as infeasible and
counts; the rest of the population is unaffected. Any registered optimiser can tune
(``algorithm="de"`` or ``"cmaes"`` for the baselines; the default is :data:`DEFAULT_ALGORITHM`). By
default every joint loop must also meet margin requirements (:mod:`armtune.analysis.requirements`:
PM >= 45 deg, GM >= 6 dB), the problem's constraints, and the step resolution where the box reaches
past what the simulation step resolves; ``requirements=None`` drops them. The result names the
requirement that limits the gains (:attr:`TuningResult.active`), and a gain within
:data:`BOUND_TOL` of its range from a bound warns (:class:`BoundWarning`). With ``robust=``
(:class:`~armtune.tuning.robust.Robustness`) a candidate's cost is the mean or the CVaR over K disturbance
and mass-mismatch draws, the population simulated as one batch of ``population x K``;
:func:`armtune.tuning.pareto.tune_pareto` finds the front of two costs instead.

Long runs lose nothing: :func:`tune` can keep an evaluation log on disk (written atomically after
every population). The objective is deterministic, so resuming replays the optimiser from its seed
and answers the logged evaluations from the log: the resumed run ends bit-identical to an
uninterrupted one. The log records what it was computed on: the scenario's fingerprint
(:meth:`~armtune.sim.scenario.Scenario.identity`), the gain space (with a digest of the template
controller), the cost, the robust draws and the optimiser (algorithm, budget, seed, parameters); a
resume against anything else is refused with one line naming what differs.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from armtune._io import atomic_write_text
from armtune.analysis.requirements import STEP, LoopRequirements, Requirements
from armtune.control.base import Controller
from armtune.control.rules import SchedulerRules
from armtune.errors import OptimizationError, ResultsError
from armtune.optim import IterationInfo, Problem, Result, minimize
from armtune.sim import SimulationResult
from armtune.sim.scenario import Scenario, digest, identity_difference
from armtune.sim.sensing import Sensing
from armtune.tuning.evaluator import UNSIMULATED, CandidateEvaluator
from armtune.tuning.robust import Robustness, RobustScenario
from armtune.tuning.velocity_filter import FilterDesign

#: The optimiser :func:`tune` uses unless told: I-DBO with the classical good-point-set prime, a shifted
#: set and translation-invariant areas, so that no coordinate starts or stays pinned at a bound.
DEFAULT_ALGORITHM = "idbo-tuning"
#: The margins :func:`tune` requires unless told.
DEFAULT_REQUIREMENTS = Requirements()
#: A tuned variable within this fraction of its range from a bound is reported at the bound [-].
BOUND_TOL = 0.02


class BoundWarning(UserWarning):
    """A tuned gain ended within :data:`BOUND_TOL` of the range from a bound of its box."""


COST_METRICS = (
    "IAE",
    "IAE_sum",
    "ISE",
    "ISE_sum",
    "ITAE",
    "ITAE_sum",
    "ITSE",
    "ITSE_sum",
    "torque_rate_sq",
    "feedback_effort_sq",
)


@dataclass(frozen=True)
class Cost:
    """Scalar cost of a candidate from its simulation metrics.

    ``cost = sum_j metric_j + effort_weight * sum_j effort_sq_j + saturation_weight * sum_j t_sat_j
    + torque_rate_weight * sum_j torque_rate_sq_j + feedback_weight * sum_j feedback_effort_sq_j``.

    Attributes
    ----------
    metric : str
        ``"IAE"`` (trapezoid integral, rad s) or ``"IAE_sum"`` (the paper's per-sample sum, rad), or
        any of the ISE/ITAE/ITSE variants, or ``"torque_rate_sq"``, ``"feedback_effort_sq"``.
    effort_weight : float
        Weight on the control effort integral of tau^2 [per N^2 m^2 s].
    saturation_weight : float
        Weight on the time spent at the torque limits [per s].
    torque_rate_weight : float
        Weight on the integral of the applied torque's squared rate (chatter) [per N^2 m^2 / s].
    feedback_weight : float
        Weight on the integral of ``(tau - tau_ideal)^2``, the effort beyond the model's
        feed-forward on the reference [per N^2 m^2 s].
    """

    metric: str = "IAE"
    effort_weight: float = 0.0
    saturation_weight: float = 0.0
    torque_rate_weight: float = 0.0
    feedback_weight: float = 0.0

    def __post_init__(self) -> None:
        if self.metric not in COST_METRICS:
            allowed = ", ".join(COST_METRICS)
            raise OptimizationError(f"unknown cost metric {self.metric!r}; use one of {allowed}")
        for name in ("effort_weight", "saturation_weight", "torque_rate_weight", "feedback_weight"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise OptimizationError(f"cost {name} must be a non-negative finite number, got {value!r}")

    def __call__(self, result: SimulationResult) -> np.ndarray:
        """Cost per candidate, shape (B,); +inf for failed candidates."""
        cost = result.metric(self.metric).astype(float)
        if self.effort_weight:
            cost = cost + self.effort_weight * result.metric("effort_sq")
        if self.saturation_weight:
            cost = cost + self.saturation_weight * result.saturation_time.sum(axis=1)
        if self.torque_rate_weight:
            cost = cost + self.torque_rate_weight * result.metric("torque_rate_sq")
        if self.feedback_weight:
            cost = cost + self.feedback_weight * result.metric("feedback_effort_sq")
        return np.where(result.ok, cost, np.inf)


@dataclass(frozen=True)
class GainSpace:
    """How a search vector becomes a controller.

    Attributes
    ----------
    template : Controller
        The controller whose base gains are tuned (for :class:`~armtune.control.fuzzy_pd.FuzzyPD`,
        its base PD's gains; the scheduler stays as given unless ``tune_rules``).
    per_joint : bool
        False: one shared ``(Kp, Kd)`` pair, the paper's search (2 dimensions). True: a pair per
        joint (``2 n`` dimensions, all Kp then all Kd).
    kp_bounds, kd_bounds : tuple of float, optional
        Search box. Default: the template's own, from its ``param_space()`` (the paper's ``[0, 200]``
        for both gains of the computed-torque and cascade laws and a FuzzyPD on them; an
        independent-joint PD's ``[0, 500]`` N m/rad and ``[0, 50]`` N m s/rad); a tuning with
        requirements replaces a bound not given by :func:`~armtune.tuning.default_box.requirement_box`'s
        (:data:`~armtune.tuning.default_box.BOX_MARGIN` times the largest gain meeting them and resolved
        by the step, per joint for a per-joint search), see :meth:`for_requirements`.
    tune_rules : bool
        Also tune the output levels of a FuzzyPD template's rule tables: the free levels of tables
        kept symmetric under ``(e, de) -> (-e, -de)`` with factor 1 at ``(ZO, ZO)`` (12 per table for
        five sets, 24 in all), in ``rule_bounds``. Monotonicity between neighbours is not imposed.
    rule_bounds : tuple of float
        Bounds of the tuned factor levels.
    joint_upper : tuple of two tuples of float, optional
        ``per_joint`` only: each joint's own upper bounds of Kp and of Kd (n each), within
        ``kp_bounds`` and ``kd_bounds``' upper bounds; the box's lower bounds stay shared.
    velocity_filter : FilterDesign, optional
        Also tune the velocity filter's cutoff ``f_c`` [Hz], the last variable (named ``f_c``), in
        its ``cutoff_bounds`` (:mod:`armtune.tuning.velocity_filter`): each candidate is simulated
        and its margins checked with its own filter, and its cost carries the encoder noise the
        filter passes. Needs a scenario whose velocity is the backward difference.
    """

    template: Controller
    per_joint: bool = False
    kp_bounds: tuple[float, float] | None = None
    kd_bounds: tuple[float, float] | None = None
    tune_rules: bool = False
    rule_bounds: tuple[float, float] = (0.5, 2.0)
    joint_upper: tuple[tuple[float, ...], tuple[float, ...]] | None = None
    velocity_filter: FilterDesign | None = None

    def __post_init__(self) -> None:
        if self.velocity_filter is not None and not isinstance(self.velocity_filter, FilterDesign):
            raise OptimizationError(
                f"velocity_filter must be a FilterDesign, got {type(self.velocity_filter).__name__}"
            )
        object.__setattr__(
            self, "_defaulted", tuple(g for g in ("kp", "kd") if getattr(self, f"{g}_bounds") is None)
        )
        if self.kp_bounds is None or self.kd_bounds is None:
            specs = {p.name: p for p in self.template.param_space()}
            for name in ("kp", "kd"):
                if getattr(self, f"{name}_bounds") is not None:
                    continue
                if name not in specs:
                    raise OptimizationError(
                        f"{type(self.template).__name__}.param_space() has no {name!r}; give {name}_bounds"
                    )
                object.__setattr__(self, f"{name}_bounds", (float(specs[name].low), float(specs[name].high)))
        for name in ("kp_bounds", "kd_bounds", "rule_bounds"):
            lo, hi = getattr(self, name)
            if not (np.isfinite(lo) and np.isfinite(hi) and lo <= hi):
                raise OptimizationError(
                    f"{name} = {getattr(self, name)} is not a box: need finite lower <= upper"
                )
        if self.tune_rules and self._rules() is None:
            raise OptimizationError("tune_rules needs a FuzzyPD template (a controller with rule tables)")
        if self.joint_upper is not None:
            if not self.per_joint or len(self.joint_upper) != 2:
                raise OptimizationError("joint_upper needs per_joint and two sequences (Kp's, Kd's)")
            for g, up in zip(("kp", "kd"), self.joint_upper, strict=True):
                lo, hi = getattr(self, f"{g}_bounds")
                if not all(np.isfinite(u) and lo < u <= hi for u in up):
                    raise OptimizationError(f"joint_upper {g} = {list(up)}: each must lie in ({lo}, {hi}]")

    @property
    def defaulted(self) -> tuple[str, ...]:
        """The gains (``"kp"``, ``"kd"``) whose bounds were not given but taken from the template."""
        return self._defaulted  # type: ignore[attr-defined,no-any-return]

    def for_requirements(
        self,
        scenario: Any,
        requirements: Requirements | None,
        plants: Any = None,
        step_constraint: bool = False,
    ) -> GainSpace:
        """This space with the bounds not given derived from the scenario's loops and the requirements
        (:func:`~armtune.tuning.default_box.requirement_box`); itself without requirements, when every
        bound was given, or when the simulation step does not resolve the derived box's upper corner
        (the friction, lag and filter modes; and the loop modes unless ``step_constraint``).

        ``step_constraint``: the tuner holds the step resolution as a constraint (a scenario whose
        ``[simulation] step_check`` is ``"error"``), so the box is not shrunk to the step but reaches
        :data:`~armtune.tuning.default_box.BOX_MARGIN` times beyond the largest gains meeting the
        requirements and resolved by the step.
        """
        if requirements is None or not self.defaulted:
            return self
        step_constraint = step_constraint and scenario.options.step_check == "error"
        from armtune.tuning.default_box import requirement_box

        loop = scenario
        if self.velocity_filter is not None:  # the box of the fastest filter the search may pick
            fast = self.sensing(self.bounds(scenario.nominal.n)[1], scenario.options.sensing)
            loop = scenario.with_options(sensing=fast[0])  # type: ignore[index]
        kp, kd, joints = requirement_box(
            loop, self.template, requirements, plants=plants, joints=True, resolve=not step_constraint
        )
        upper = None
        if self.per_joint and self.defaulted == ("kp", "kd"):
            upper = (tuple(map(float, joints[0])), tuple(map(float, joints[1])))
            kp, kd = (0.0, max(upper[0])), (0.0, max(upper[1]))
        out = dataclasses.replace(
            self,
            kp_bounds=kp if "kp" in self.defaulted else self.kp_bounds,
            kd_bounds=kd if "kd" in self.defaulted else self.kd_bounds,
            joint_upper=upper,
        )
        from armtune.analysis.stepcheck import estimate

        n = scenario.nominal.n
        corner = out.bounds(n)[1]
        if step_constraint:  # the loop modes are the tuner's constraint: check the others alone
            corner = corner.copy()
            corner[: out.gain_count(n)] = 0.0
        report = estimate(
            scenario.plants,
            scenario.nominal,
            scenario.reference,
            [out.decode(corner, n)],
            friction_velocity=scenario.friction_velocity,
            substeps=scenario.substeps,
            inertia=scenario.path_inertia,
            sensing=(out.sensing(corner, scenario.options.sensing) or [scenario.options.sensing])[0],
        )
        if not report.ok:
            return self
        return out

    def _rules(self) -> Any:
        return getattr(self.template, "rules", None) if hasattr(self.template, "with_rules") else None

    def _cells(self) -> list[tuple[int, int]]:
        rules = self._rules()
        return SchedulerRules.symmetric_cells(rules.sets.m) if self.tune_rules and rules is not None else []

    def fastest(self, n: int) -> list[Controller]:
        """The controllers of the two corners of the box that bound its fastest closed loops: every
        variable at its upper bound, and the same with the Kp's at their lower bounds (an overdamped
        loop is fastest at its smallest stiffness)."""
        lo, hi = self.bounds(n)
        k = n if self.per_joint else 1
        soft = hi.copy()
        soft[:k] = lo[:k]
        return [self.decode(hi, n), self.decode(soft, n)]

    def gain_count(self, n: int) -> int:
        """How many of the leading variables are gains (Kp's then Kd's): 2 or ``2 n``."""
        return 2 * n if self.per_joint else 2

    def dim(self, n: int) -> int:
        """Search dimension for an ``n``-joint arm."""
        return (2 * n if self.per_joint else 2) + 2 * len(self._cells()) + (self.velocity_filter is not None)

    def sensing(self, X: np.ndarray, base: Sensing) -> list[Sensing] | None:
        """Each row's sensing: ``base`` with the row's filter cutoff and the design's order (None
        without a tuned filter), for rows ``X`` (B, dim)."""
        design = self.velocity_filter
        if design is None:
            return None
        if not base.difference:
            raise OptimizationError(
                "tuning the velocity filter needs [simulation.sensing] velocity = 'difference' "
                f"(the filter acts on the differenced encoder), got {base.velocity!r}"
            )
        return [
            dataclasses.replace(base, velocity_cutoff=float(x[-1]), velocity_order=design.order)
            for x in np.atleast_2d(X)
        ]

    def bounds(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds, shape (dim,) each."""
        k = n if self.per_joint else 1
        r = 2 * len(self._cells())
        lo = np.r_[
            np.full(k, self.kp_bounds[0]), np.full(k, self.kd_bounds[0]), np.full(r, self.rule_bounds[0])
        ]
        hi = np.r_[
            np.full(k, self.kp_bounds[1]), np.full(k, self.kd_bounds[1]), np.full(r, self.rule_bounds[1])
        ]
        if self.velocity_filter is not None:
            lo = np.r_[lo, self.velocity_filter.cutoff_bounds[0]]
            hi = np.r_[hi, self.velocity_filter.cutoff_bounds[1]]
        if self.joint_upper is not None:
            if any(len(u) != n for u in self.joint_upper):
                raise OptimizationError(
                    f"joint_upper has {len(self.joint_upper[0])} joints' bounds, the arm {n}"
                )
            hi[: 2 * n] = np.r_[self.joint_upper[0], self.joint_upper[1]]
        return lo, hi

    def names(self, n: int) -> tuple[str, ...]:
        """Variable names (``kp``, ``kd`` or ``kp1..kpn``, ``kd1..kdn``; rule cells ``kp[NS,PL]``...)."""
        gains = (
            ("kp", "kd")
            if not self.per_joint
            else (tuple(f"kp{j + 1}" for j in range(n)) + tuple(f"kd{j + 1}" for j in range(n)))
        )
        cells = self._cells()
        tail = ("f_c",) if self.velocity_filter is not None else ()
        if not cells:
            return tuple(gains) + tail
        labels = self._rules().sets.labels
        return (
            tuple(gains)
            + tuple(f"{out}[{labels[i]},{labels[j]}]" for out in ("kp", "kd") for i, j in cells)
            + tail
        )

    def decode(self, x: np.ndarray, n: int) -> Controller:
        """The controller of search vector ``x`` (dim,)."""
        x = np.asarray(x, dtype=float)
        if x.shape != (self.dim(n),):
            raise OptimizationError(f"a gain vector must have {self.dim(n)} entries, got shape {x.shape}")
        k = n if self.per_joint else 1
        kp, kd = x[:k], x[k : 2 * k]
        ctrl = (
            self.template.with_gains(kp.copy(), kd.copy())
            if self.per_joint
            else self.template.with_gains(float(kp[0]), float(kd[0]))
        )
        cells = self._cells()
        if not cells:
            return ctrl
        rules = self._rules()
        levels = x[2 * k : 2 * k + 2 * len(cells)]
        tuned = SchedulerRules.symmetric(
            levels[: len(cells)],
            levels[len(cells) :],
            rules.sets,
            name=f"{rules.name or 'rules'}-tuned",
            description="rule levels tuned by armtune.tuning.problem",
        )
        return ctrl.with_rules(tuned)  # type: ignore[attr-defined]


def _sha256(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


class EvaluationLog:
    """Evaluated candidates and their costs, kept in a JSON file written atomically.

    Keys are the exact bytes of each candidate (hex of its float64 representation), so a replayed run
    finds exactly the rows it evaluated before. The file ends with the SHA-256 of what precedes it: a
    log truncated, edited or damaged on disk is refused by name, never trusted.
    """

    def __init__(self, path: Path | None, meta: dict[str, Any]) -> None:
        self.path = path
        self.meta = meta
        self.costs: dict[str, float] = {}
        self.constraints: dict[str, list[float]] = {}
        self.simulations = 0
        self.failures = 0

    @staticmethod
    def key(x: np.ndarray) -> str:
        return np.ascontiguousarray(x, dtype=np.float64).tobytes().hex()

    def load(self) -> None:
        if self.path is None or not self.path.is_file():
            raise ResultsError(f"no checkpoint to resume at {self.path}; run without --resume first")
        afresh = "remove it or run without --resume to start afresh"
        try:
            data = json.loads(self.path.read_text(encoding="utf-8"))
            if not isinstance(data, dict):
                raise TypeError(f"a JSON {type(data).__name__}, not an object")
        except (OSError, ValueError, TypeError) as exc:
            raise ResultsError(f"checkpoint {self.path} is unreadable: {exc}; {afresh}") from None
        what = meta_difference(data.get("meta") or {}, self.meta)
        if what:
            raise ResultsError(f"checkpoint {self.path}: {what}; {afresh}")
        stored = data.pop("sha256", None)
        if stored != _sha256(json.dumps(data)):
            why = "has no checksum" if stored is None else "does not match its checksum"
            raise ResultsError(
                f"checkpoint {self.path} {why} (edited or damaged since it was written); {afresh}"
            )
        try:
            self.costs = {k: self.decode(v) for k, v in data["costs"].items()}
            self.constraints = {k: [float(g) for g in v] for k, v in (data.get("constraints") or {}).items()}
            counts = data["counts"]
            self.simulations = int(counts["simulations"])
            self.failures = int(counts["failures"])
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise ResultsError(f"checkpoint {self.path} is unreadable: {exc!r}; {afresh}") from None

    @staticmethod
    def decode(value: Any) -> Any:
        """A logged value as stored (``repr`` of a float) back to the value."""
        return float(value)

    @staticmethod
    def encode(value: Any) -> Any:
        """A value as written to the log (``repr``, so that floats round-trip exactly)."""
        return repr(value)

    def save(self) -> None:
        if self.path is None:
            return
        payload = {
            "meta": self.meta,
            "counts": {"simulations": self.simulations, "failures": self.failures},
            "costs": {k: self.encode(v) for k, v in self.costs.items()},
        }
        if self.constraints:
            payload["constraints"] = {k: [repr(float(g)) for g in v] for k, v in self.constraints.items()}
        body = json.dumps(payload)
        atomic_write_text(self.path, body[:-1] + f', "sha256": "{_sha256(body)}"}}')


#: In the order a difference is named: the space comes after the parts its default box is derived from
#: (cost, robust draws, requirements), so that a changed cause is named rather than its derived box.
META_PARTS = ("scenario", "cost", "robust", "requirements", "space", "optimizer")


def _value_diff(old: Any, new: Any) -> str:
    if not (isinstance(old, dict) and isinstance(new, dict)):
        return f"{old!r} -> {new!r}"
    out = []
    for k in dict.fromkeys([*old, *new]):
        if old.get(k) != new.get(k):
            out.append(k if k.endswith("digest") else f"{k} {old.get(k)!r} -> {new.get(k)!r}")
    return ", ".join(out)


def meta_difference(old: dict[str, Any], new: dict[str, Any]) -> str:
    """``"<part> differs (<what>)"`` for the first of :data:`META_PARTS` that differs, else ``""``."""
    if "scenario" not in old:
        return "written by an older armtune, without the scenario's fingerprint"
    for part in META_PARTS:
        a, b = old.get(part), new.get(part)
        if a == b:
            continue
        what = identity_difference(a or {}, b or {}) if part == "scenario" else _value_diff(a, b)
        return f"{part} differs ({what})"
    return ""


def checkpoint_meta(
    scenario: Scenario,
    space: GainSpace,
    cost: Cost | Sequence[Cost],
    optimizer: dict[str, Any],
    robust: RobustScenario | None = None,
    requirements: Requirements | None = None,
) -> dict[str, Any]:
    """The identity a checkpoint records (JSON-normalised): scenario, space, cost (or the objectives
    of a Pareto run), the robust draws (K, spread, preset, seed, risk, alpha and the draws' digests;
    None for a plain cost), the margin requirements (absent: none) and the optimiser."""
    meta = {
        "scenario": scenario.identity(),
        "space": {
            "template": type(space.template).__name__,
            "template_digest": digest(space.template),
            "per_joint": space.per_joint,
            "kp_bounds": list(space.kp_bounds),
            "kd_bounds": list(space.kd_bounds),
            "tune_rules": space.tune_rules,
            "rule_bounds": list(space.rule_bounds),
        },
        "cost": dataclasses.asdict(cost) if isinstance(cost, Cost) else [dataclasses.asdict(c) for c in cost],
        "robust": None if robust is None else robust.identity(),
        "optimizer": optimizer,
    }
    if space.joint_upper is not None:
        meta["space"]["joint_upper"] = [list(u) for u in space.joint_upper]
    if space.velocity_filter is not None:
        meta["space"]["velocity_filter"] = space.velocity_filter.to_dict()
    if requirements is not None:
        meta["requirements"] = requirements.identity()
    return json.loads(json.dumps(meta))


class TuningProblem(Problem):
    """Minimise a :class:`Cost` of closed-loop simulations over a :class:`GainSpace`.

    Each call of ``evaluate(X)`` simulates the rows of ``X`` that the log does not know as one batch.

    Parameters
    ----------
    scenario : Scenario
    space : GainSpace
    cost : Cost
    log : EvaluationLog, optional
    reuse : bool
        Answer rows already simulated in this run from the log (the objective is deterministic, so a
        candidate clipped to the same corner twice costs one simulation). False simulates every
        evaluation except those replayed from a loaded checkpoint (for timing the full budget).
    robust : Robustness or RobustScenario, optional
        Score each candidate by the mean or CVaR of its cost over K draws (:mod:`armtune.tuning.robust`):
        the rows to simulate run as one batch of ``rows x K`` candidates.
    requirements : Requirements, optional
        Margins every joint loop must meet (:mod:`armtune.analysis.requirements`), on the scenario's
        plant or on every robust draw's: the problem's constraints (``mode="constraint"``), or a
        penalty on the cost. None: no requirements.

    Notes
    -----
    Candidates are scored by one :class:`~armtune.tuning.evaluator.CandidateEvaluator` with the step
    resolution as a constraint where the box reaches past it: a candidate beyond it is not simulated
    and costs :data:`~armtune.tuning.evaluator.UNSIMULATED` in ``"constraint"`` mode, +inf in
    ``"penalty"`` mode.
    """

    def __init__(
        self,
        scenario: Scenario,
        space: GainSpace,
        cost: Cost | None = None,
        log: EvaluationLog | None = None,
        reuse: bool = True,
        robust: Robustness | RobustScenario | None = None,
        requirements: Requirements | None = None,
    ) -> None:
        n = scenario.nominal.n
        lo, hi = space.bounds(n)
        robust_draws = RobustScenario(scenario, robust) if isinstance(robust, Robustness) else robust
        self.cost = cost or Cost()
        #: The one evaluator of candidates (:mod:`armtune.tuning.evaluator`).
        self.evaluator = CandidateEvaluator(
            scenario, space, self.cost, robust_draws, requirements, step_constraint=True
        )
        super().__init__(
            lo,
            hi,
            n_constraints=len(self.evaluator.constraint_names) if self.evaluator.hard else 0,
            name="closed-loop tuning",
            variable_names=space.names(n),
        )
        self.scenario = scenario
        self.space = space
        self.log = log or EvaluationLog(None, {})
        self.simulations = 0
        self.failures = 0
        self.reuse = bool(reuse)
        self._replayable = frozenset(self.log.costs)
        self.robust = robust_draws
        self.requirements = requirements
        #: Candidates not simulated because the step does not resolve them.
        self.unsimulated = 0

    @property
    def checks(self) -> LoopRequirements | None:
        """The requirements' margins of candidates (None without requirements)."""
        return self.evaluator.checks

    @property
    def step_limited(self) -> bool:
        """Whether the step resolution is a constraint (the box reaches past what the step resolves)."""
        return self.evaluator.step_limited

    @property
    def constraint_names(self) -> tuple[str, ...]:
        """The constraints' names, in the order of their columns."""
        return self.evaluator.constraint_names

    @property
    def encoder_variance(self) -> np.ndarray | None:
        """Encoder noise variance per joint [rad^2] the tuned filter is priced on (None without one)."""
        return self.evaluator.encoder_variance

    @property
    def simulation_time(self) -> float:
        """Seconds spent in this run's simulations."""
        return self.evaluator.simulation_time

    @property
    def requirement_time(self) -> float:
        """Seconds spent in the requirements' margins."""
        return self.evaluator.requirement_time

    def controllers(self, X: np.ndarray) -> list[Controller]:
        """The controllers of the rows of ``X`` (n, dim)."""
        return self.evaluator.controllers(X)

    def noise(self, X: np.ndarray) -> np.ndarray:
        """The velocity filter's noise term of the rows of ``X`` (B, dim), shape (B,)
        (:meth:`armtune.tuning.evaluator.CandidateEvaluator.noise`)."""
        return self.evaluator.noise(X)

    def _evaluate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        keys = [EvaluationLog.key(x) for x in X]
        known = self.log.costs if self.reuse else self._replayable
        todo = [i for i, k in enumerate(keys) if k not in known]
        if todo:
            ev = self.evaluator(X[todo])
            self.simulations += ev.simulations
            self.unsimulated += int(np.sum(~ev.simulated))
            if ev.constraints is not None:
                for i, g in zip(todo, ev.constraints, strict=True):
                    self.log.constraints[keys[i]] = [float(v) for v in g]
            failed = int(np.sum(~np.isfinite(ev.cost[ev.simulated])))
            self.failures += failed
            self.log.simulations += ev.simulations
            self.log.failures += failed
            for i, c in zip(todo, ev.cost, strict=True):
                self.log.costs[keys[i]] = float(c)
            self.log.save()
        f = np.array([self.log.costs[k] for k in keys])
        if self.n_constraints:
            return f, np.array([self.log.constraints[k] for k in keys], dtype=float)
        return f, np.zeros((len(X), 0))


@dataclass(frozen=True)
class TuningResult:
    """Outcome of :func:`tune`.

    Attributes
    ----------
    x : ndarray, shape (dim,)
        Best search vector (the optimiser's, unless that one lies beyond what the step resolves and
        was not simulated: then the best one simulated, by the same feasibility rules).
    controller : Controller
        The best controller.
    cost : float
        Its cost.
    optimizer : Result
        The optimiser's result (histories, evaluations, seed).
    simulations : int
        Closed-loop simulations of the whole run, over every process that worked on it (a resumed
        run adds those its checkpoint records).
    simulation_time : float
        Wall time spent simulating in this process [s].
    wall_time : float
        Total wall time of this process [s].
    failures : int
        Candidates that diverged or were stopped (cost +inf), over the whole run as ``simulations``.
    names : tuple of str
        Variable names.
    simulations_here : int
        Simulations run in this process (those replayed from a checkpoint excluded).
    robustness : Robustness or None
        The robust cost's draws and risk (None: the plain cost).
    requirements : Requirements or None
        The margins the tuning required (None: none).
    violations : ndarray, shape (m,)
        The best candidate's relative shortfall per requirement (``requirements.names``; all ``<= 0``
        when it meets them); empty without requirements.
    requirement_time : float
        Wall time spent checking requirements in this process [s].
    sensing : Sensing or None
        With a tuned velocity filter: the scenario's sensing with the best candidate's cutoff and
        the design's order (None otherwise).
    constraint_names : tuple of str
        The columns of ``violations``: ``requirements.names``, and
        :data:`~armtune.analysis.requirements.STEP` where the step resolution was a constraint.
    active : tuple of str
        One line per requirement the best candidate meets within
        :data:`~armtune.analysis.requirements.ACTIVE_TOL` of its bound (the one that stops the gains
        from going higher) or does not meet, naming the joints.
    at_bounds : tuple of str
        One line per tuned gain (or filter cutoff) within :data:`BOUND_TOL` of the range from a bound
        of the box, naming the variable and the bound (also issued as a :class:`BoundWarning`).
    unsimulated : int
        Candidates of this process not simulated because the step does not resolve them.
    """

    x: np.ndarray
    controller: Controller
    cost: float
    optimizer: Result
    simulations: int
    simulation_time: float
    wall_time: float
    failures: int
    names: tuple[str, ...] = field(default_factory=tuple)
    simulations_here: int = 0
    robustness: Robustness | None = None
    requirements: Requirements | None = None
    violations: np.ndarray = field(default_factory=lambda: np.zeros(0))
    requirement_time: float = 0.0
    sensing: Sensing | None = None
    constraint_names: tuple[str, ...] = ()
    active: tuple[str, ...] = ()
    at_bounds: tuple[str, ...] = ()
    unsimulated: int = 0

    @property
    def feasible(self) -> bool:
        """Whether the best candidate meets the requirements (True without requirements)."""
        return bool(np.all(self.violations <= 0.0))

    def convergence(self) -> tuple[np.ndarray, np.ndarray]:
        """Best cost so far per iteration: (evaluations spent, best cost), each shape (k,)."""
        h = self.optimizer.history
        return np.asarray(h.iter_evals), np.asarray(h.iter_f)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready summary: what the run found, the same for a resumed run (no wall times)."""
        out = {
            "x": dict(zip(self.names, map(float, self.x), strict=True)),
            "cost": self.cost,
            "controller": self.controller.describe(),
            "evaluations": int(self.optimizer.n_evals),
            "iterations": int(self.optimizer.n_iters),
            "simulations": self.simulations,
            "failures": self.failures,
            "seed": self.optimizer.seed,
            "robust": None if self.robustness is None else self.robustness.to_dict(),
        }
        if self.requirements is not None:
            out["requirements"] = self.requirements.identity()
            out["feasible"] = self.feasible
            names = self.constraint_names or self.requirements.names
            out["violations"] = dict(zip(names, map(float, self.violations), strict=True))
            if STEP in names:
                out["unsimulated"] = self.unsimulated
        if self.sensing is not None:
            out["sensing"] = self.sensing.to_dict()
        return out

    def timing(self) -> dict[str, Any]:
        """This process's share: simulations run here and wall times [s] (for a run's manifest)."""
        return {
            "simulations_this_process": self.simulations_here,
            "simulation_time_s": self.simulation_time,
            "wall_time_s": self.wall_time,
        }


def tune(
    scenario: Scenario,
    space: GainSpace,
    *,
    rng: np.random.Generator,
    algorithm: str = DEFAULT_ALGORITHM,
    population: int = 30,
    iterations: int | None = 10,
    max_evals: int | None = None,
    cost: Cost | None = None,
    checkpoint: str | Path | None = None,
    resume: bool = False,
    callback: Callable[[IterationInfo], bool | None] | None = None,
    seed: int | None = None,
    reuse: bool = True,
    robust: Robustness | None = None,
    requirements: Requirements | None = DEFAULT_REQUIREMENTS,
    **params: Any,
) -> TuningResult:
    """Tune a controller's gains on a scenario with a population optimiser.

    Parameters
    ----------
    scenario : Scenario
        The plant, trajectory and disturbance every candidate is simulated on.
    space : GainSpace
        The gains searched and their box.
        With requirements, a bound it was not given is derived from the scenario
        (:meth:`GainSpace.for_requirements`: 1.5 times the largest gain meeting them and resolved by
        the step). Where the box reaches past what the step resolves, the step resolution is a
        constraint of the tuning (:class:`TuningProblem`'s Notes), so that the optimum lies inside
        the box and :attr:`TuningResult.active` names the step when it is what limits the gains.
        A tuned gain within :data:`BOUND_TOL` of its range from a bound issues a
        :class:`BoundWarning` (and is listed in :attr:`TuningResult.at_bounds`).
    rng : numpy.random.Generator
        Drives the optimiser (required).
    algorithm : str
        A registered optimiser name (default :data:`DEFAULT_ALGORITHM`, the I-DBO that starts no
        coordinate pinned; the paper's exact ``"idbo"``, ``"dbo"``, ``"gwo"``, ``"bka"``, ``"pso"``,
        ``"de"``, ``"cmaes"``...).
    population : int
        Population size (the paper's 30).
    iterations : int, optional
        Iterations (the paper's 10: 30 + 30 x 10 = 330 simulations for DBO). Ignored when
        ``max_evals`` is given.
    max_evals : int, optional
        Budget in simulations (use it to compare algorithms at equal cost; BKA spends 2N per
        iteration).
    cost : Cost, optional
        Default: total integral IAE.
    checkpoint : path, optional
        JSON evaluation log, written after every population.
    resume : bool
        Continue from ``checkpoint`` (bit-identical to an uninterrupted run with the same seed).
    callback : callable, optional
        Called after every iteration with an :class:`~armtune.optim.IterationInfo`; True stops.
    seed : int, optional
        Recorded in the checkpoint's identity (use the seed ``rng`` came from).
    reuse : bool
        See :class:`TuningProblem`.
    robust : Robustness, optional
        Tune the mean or CVaR of the cost over K disturbance and mass-mismatch draws
        (:mod:`armtune.tuning.robust`); each population runs as one batch of ``population x K``
        simulations, and the budget counts candidates (``simulations`` counts ``K`` per candidate).
        The checkpoint records K, the spread, the preset, the seed, the risk and alpha.
    requirements : Requirements, optional
        Margins every joint loop must meet, at the inertia cases along the path, at a fuzzy-PD's
        extreme factors and on every robust draw (default: :data:`DEFAULT_REQUIREMENTS`, PM >= 45 deg
        and GM >= 6 dB as hard constraints). None tunes the cost alone.
    **params
        Algorithm parameters.
    """
    if max_evals is None and iterations is None:
        raise OptimizationError("give a budget: iterations or max_evals")
    path = Path(checkpoint) if checkpoint is not None else None
    optimizer = {
        "algorithm": algorithm,
        "population": population,
        "iterations": iterations,
        "max_evals": max_evals,
        "seed": seed,
        "params": repr(sorted(params.items())),
    }
    draws = None if robust is None else RobustScenario(scenario, robust)
    space = space.for_requirements(
        scenario, requirements, None if draws is None else draws.plants, step_constraint=True
    )
    meta = (
        checkpoint_meta(scenario, space, cost or Cost(), optimizer, draws, requirements)
        if path is not None
        else {}
    )
    n = scenario.nominal.n
    log = EvaluationLog(path, meta)
    if resume:
        log.load()
    problem = TuningProblem(scenario, space, cost, log, reuse=reuse, robust=draws, requirements=requirements)
    # the box's upper corner is the fastest candidate: a step too coarse for it stops here, not mid-run
    # (where the step is a constraint, its lower corner: the friction, lag and filter modes); an
    # unstable candidate is not a step problem, its simulation prices it
    lo, corner = space.bounds(n)
    if problem.step_limited:
        corner = np.r_[lo[: space.gain_count(n)], corner[space.gain_count(n) :]]
    fastest = space.sensing(corner, scenario.options.sensing)
    (scenario if fastest is None else scenario.with_options(sensing=fastest[0])).check_step(
        [space.decode(corner, n)]
    )
    t0 = time.perf_counter()
    budget = {"max_evals": max_evals} if max_evals is not None else {"max_iters": iterations}
    result = minimize(problem, algorithm, rng=rng, callback=callback, pop_size=population, **budget, **params)
    wall = time.perf_counter() - t0
    x_best, f_best = np.asarray(result.x, dtype=float), float(result.f)
    if f_best >= UNSIMULATED:  # the least violation lies beyond the step: the best one simulated
        x_best, f_best = _best_simulated(log, result.n_evals)
    at_bounds = bound_report(space, x_best, n)
    for line in at_bounds:
        warnings.warn(line, BoundWarning, stacklevel=2)
    sensing = (space.sensing(x_best, scenario.options.sensing) or [None])[0]
    active: tuple[str, ...] = ()
    if problem.checks is not None:
        own = None if sensing is None else [(sensing.velocity_cutoff, sensing.velocity_order)]
        active = problem.checks.active(space.decode(x_best, n), step=problem.step_limited, filters=own)
    return TuningResult(
        x=x_best,
        controller=space.decode(x_best, n),
        cost=f_best,
        optimizer=result,
        simulations=log.simulations,
        simulation_time=problem.simulation_time,
        wall_time=wall,
        failures=log.failures,
        names=space.names(n),
        simulations_here=problem.simulations,
        robustness=robust,
        requirements=requirements,
        violations=np.asarray(log.constraints[EvaluationLog.key(x_best)], dtype=float)
        if requirements is not None
        else np.zeros(0),
        requirement_time=problem.requirement_time,
        sensing=sensing,
        constraint_names=problem.constraint_names,
        active=active,
        at_bounds=at_bounds,
        unsimulated=problem.unsimulated,
    )


def _best_simulated(log: EvaluationLog, evaluations: int) -> tuple[np.ndarray, float]:
    """The best candidate of ``log`` that was simulated, by the feasibility rules (smallest total
    violation, then cost), and its cost."""
    simulated = [(k, c) for k, c in log.costs.items() if c < UNSIMULATED]
    if not simulated:
        raise OptimizationError(
            f"none of the {evaluations} candidates evaluated is resolved by the simulation step: "
            "give more evaluations, a smaller dt, or kp_bounds and kd_bounds within the step's reach"
        )
    key, cost = min(simulated, key=lambda kc: (float(np.maximum(log.constraints[kc[0]], 0.0).sum()), kc[1]))
    return np.frombuffer(bytes.fromhex(key), dtype=np.float64).copy(), float(cost)


def bound_report(space: GainSpace, x: np.ndarray, n: int, tol: float = BOUND_TOL) -> tuple[str, ...]:
    """One line per gain (and filter cutoff) of ``x`` (dim,) within ``tol`` of its range from a bound.

    Parameters
    ----------
    space : GainSpace
        Gives the box (each joint's own upper bounds of a per-joint search) and the variable names.
    x : ndarray, shape (dim,)
    n : int
        Joints.
    tol : float
        Fraction of each variable's range [-].
    """
    lo, hi = space.bounds(n)
    names = space.names(n)
    k = space.gain_count(n)
    index = list(range(k)) + ([len(x) - 1] if space.velocity_filter is not None else [])
    out = []
    for i in index:
        span = hi[i] - lo[i]
        if span <= 0.0:
            continue
        for side, bound in (("lower", lo[i]), ("upper", hi[i])):
            if abs(x[i] - bound) <= tol * span:
                out.append(
                    f"{names[i]} = {x[i]:.6g} is within {tol:.0%} of its range from its {side} bound "
                    f"{bound:.6g}: widen the box or read the gain as limited by it"
                )
    return tuple(out)
