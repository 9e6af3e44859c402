"""Table 4's recipe, written once: a PD run scales the fuzzy scheduler's inputs, then the scheduled
controller's base gains are tuned.

Every experiment and command that builds the paper's three rows (PD, fuzzy-PD, DBO-fuzzy-PD) calls
these: :func:`unit_fuzzy` is the scheduler the preflights check the step against (its factors do not
depend on the input scaling), :func:`scaled_fuzzy` the scheduler scaled from a recorded run of its
base, :func:`fuzzy_from_pd_run` the PD run and that scaling, :func:`tune_base_gains` the tuner over a
template's (Kp, Kd), :func:`tune_noted` the same with progress notes and a checkpoint, and
:func:`pd_fuzzy_tuned` the whole trio. :func:`trio_gains` and :func:`trio_controllers` carry the trio to
another process as plain numbers; :func:`equivalent_pd` is the fixed PD at a scheduled run's average
gains, :func:`fair_rows` the comparison of a scheduler with the fixed PDs at its average and best gains,
and :func:`pd_fuzzy_runs` the PD rows and their schedulers on another scenario.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from armtune.analysis.requirements import Requirements
from armtune.control.base import Controller
from armtune.control.fuzzy_pd import FuzzyPD
from armtune.control.pd import ComputedTorquePD
from armtune.sim.result import SimulationResult
from armtune.sim.scenario import Scenario
from armtune.tuning.problem import DEFAULT_REQUIREMENTS, Cost, GainSpace, TuningResult, tune
from armtune.tuning.robust import Robustness, RobustScenario
from armtune.tuning.rows import mismatch_runs
from armtune.tuning.velocity_filter import FilterDesign

__all__ = [
    "DEPLOYABLE",
    "FAIR_ROWS",
    "FILTERED",
    "PAPER_GAINS",
    "PAPER_TABLE4",
    "PROBLEMS",
    "TABLE4_ROWS",
    "UNCONSTRAINED",
    "Table4Progress",
    "Table4Trio",
    "check_rows",
    "equivalent_pd",
    "fair_gains",
    "fair_rows",
    "fuzzy_from_pd_run",
    "paper_rows",
    "pd_fuzzy_runs",
    "pd_fuzzy_tuned",
    "pd_templates",
    "robustness_runs",
    "row_gains",
    "rows_from_gains",
    "scaled_fuzzy",
    "step_controllers",
    "template_landscapes",
    "trio_controllers",
    "trio_gains",
    "tune_base_gains",
    "tune_noted",
    "tune_problems",
    "unit_fuzzy",
]

#: The rows of the paper's Table 4, in order.
TABLE4_ROWS = ("PD", "fuzzy-PD", "DBO-fuzzy-PD")
#: The problems a deployable comparison tunes a row on: the cost alone, the margin requirements on the
#: robust draws with the scenario's velocity filter, and the same with the filter's cutoff tuned too.
UNCONSTRAINED, DEPLOYABLE, FILTERED = "unconstrained", "deployable", "deployable, filter tuned"
PROBLEMS = (UNCONSTRAINED, DEPLOYABLE, FILTERED)
#: The paper's Table 4 (totals over six joints) and what it prints per joint [rad^2 s, rad s].
PAPER_TABLE4: dict[str, dict[str, Any]] = {
    "DBO-fuzzy-PD": {
        "ISE": 0.0384,
        "IAE": 0.1843,
        "IAE_joints": [0.0007, 0.0003, 0.0014, 0.0064, 0.0085, 0.1670],
    },
    "fuzzy-PD": {"ISE": 0.0595, "IAE": 0.2332},
    "PD": {"ISE": 3.4140, "IAE": 1.9876, "ISE_joint6": 3.2525, "IAE_joint6": 1.4545},
}
#: The paper's I-DBO-tuned base gains (Kp, Kd).
PAPER_GAINS = (120.2798, 157.9241)
#: The rows of the fair comparison (:func:`fair_rows`), in order.
FAIR_ROWS = ("PD", "best fixed PD", "fuzzy-PD", "equivalent PD", "DBO-fuzzy-PD", "equivalent PD (DBO)")


@dataclass(frozen=True)
class Table4Progress:
    """What a recipe's ``progress`` callback sees: a stage name and, while tuning, the iteration, the
    iterations in all and the best cost so far."""

    stage: str
    iteration: int = 0
    iterations: int = 0
    best: float = float("nan")


def unit_fuzzy(base: Controller, *, rules: str, alpha: float) -> FuzzyPD:
    """The fuzzy scheduler over ``base`` at unit input scales (``e_max = de_max = 1``).

    The scheduler's factors do not depend on its input scaling, so this controller bounds what any
    scaled one does: the preflights check the step against it before anything is simulated.
    """
    return FuzzyPD(base, rules=rules, e_max=1.0, de_max=1.0, alpha=alpha)


def scaled_fuzzy(
    base: Controller,
    run: SimulationResult,
    *,
    rules: str,
    quantile: float,
    alpha: float,
    candidate: int = 0,
) -> FuzzyPD:
    """The scheduler over ``base``, its inputs scaled by the ``quantile`` of ``|e|`` and ``|de|`` of
    candidate ``candidate`` of a recorded ``run`` (:meth:`armtune.control.FuzzyPD.from_errors`)."""
    e, de = run.tracking_errors(candidate)
    return FuzzyPD.from_errors(base, e, de, rules=rules, quantile=quantile, alpha=alpha)


def fuzzy_from_pd_run(
    scenario: Scenario, pd: Controller, *, rules: str, quantile: float, alpha: float
) -> tuple[FuzzyPD, SimulationResult]:
    """The recorded run of ``pd`` on ``scenario`` and the scheduler scaled from it."""
    run = scenario.simulate([pd], record=True)
    return scaled_fuzzy(pd, run, rules=rules, quantile=quantile, alpha=alpha), run


def tune_base_gains(
    scenario: Scenario,
    template: Controller,
    *,
    kp_bounds: Sequence[float],
    kd_bounds: Sequence[float],
    algorithm: str,
    population: int,
    iterations: int,
    seed: int,
    cost: Cost,
    checkpoint: str | Path | None = None,
    resume: bool = False,
    callback: Callable[[Any], Any] | None = None,
    requirements: Requirements | None = DEFAULT_REQUIREMENTS,
    robust: Robustness | None = None,
    velocity_filter: FilterDesign | None = None,
    initial: Sequence[Sequence[float]] | None = None,
) -> TuningResult:
    """Tune ``template``'s base gains (Kp, Kd) in the box, the optimiser seeded by ``seed``
    (:func:`armtune.tuning.tune` over a :class:`~armtune.tuning.GainSpace`; ``requirements`` and
    ``robust`` as there, ``requirements=None`` for the paper's unconstrained tuning; with
    ``velocity_filter`` the filter's cutoff is tuned too, the last variable). ``initial``: designs
    ``(Kp, Kd[, f_c])`` the first population evaluates first (:func:`armtune.optim.minimize`'s)."""
    seeds = {} if initial is None else {"initial": tuple(tuple(float(v) for v in x) for x in initial)}
    return tune(
        scenario,
        GainSpace(
            template,
            kp_bounds=tuple(kp_bounds),
            kd_bounds=tuple(kd_bounds),
            velocity_filter=velocity_filter,
        ),
        rng=np.random.default_rng(seed),
        algorithm=algorithm,
        population=population,
        iterations=iterations,
        cost=cost,
        checkpoint=checkpoint,
        resume=resume,
        callback=callback,
        seed=seed,
        requirements=requirements,
        robust=robust,
        **seeds,
    )


def tune_noted(
    scenario: Scenario,
    template: Controller,
    *,
    stage: str,
    note: Callable[[Table4Progress], Any],
    checkpoint: Path,
    resume: bool,
    **tuning: Any,
) -> TuningResult:
    """:func:`tune_base_gains` with progress: ``note`` gets ``Table4Progress(stage, 0, iterations)``
    first, then one per iteration with the best cost. ``resume`` continues from ``checkpoint`` where
    that file exists (a fresh start otherwise); ``tuning`` are the other keywords of
    :func:`tune_base_gains` (``iterations`` among them)."""
    its = tuning["iterations"]
    note(Table4Progress(stage, 0, its))
    return tune_base_gains(
        scenario,
        template,
        **tuning,
        checkpoint=checkpoint,
        resume=resume and checkpoint.is_file(),
        callback=lambda info: note(Table4Progress(stage, info.iteration, its, float(info.f))),
    )


@dataclass(frozen=True)
class Table4Trio:
    """The three controllers of Table 4 (:data:`TABLE4_ROWS`), the PD run and the tuning."""

    pd: Controller
    pd_run: SimulationResult
    fuzzy: FuzzyPD
    tuning: TuningResult

    def controllers(self) -> dict[str, Controller]:
        """``{"PD": ..., "fuzzy-PD": ..., "DBO-fuzzy-PD": ...}``."""
        return dict(zip(TABLE4_ROWS, (self.pd, self.fuzzy, self.tuning.controller), strict=True))


def pd_fuzzy_tuned(
    scenario: Scenario,
    pd: Controller,
    *,
    rules: str,
    quantile: float,
    alpha: float,
    on_tuning: Callable[[], Any] | None = None,
    **tuning: Any,
) -> Table4Trio:
    """The recipe: the PD run, the fuzzy scheduler scaled from it, and its base gains tuned.

    ``tuning`` are the keywords of :func:`tune_base_gains` (box, optimiser, seed, cost, checkpoint);
    ``on_tuning`` is called between the PD run and the tuning (a progress note).
    """
    fuzzy, run = fuzzy_from_pd_run(scenario, pd, rules=rules, quantile=quantile, alpha=alpha)
    if on_tuning is not None:
        on_tuning()
    return Table4Trio(pd, run, fuzzy, tune_base_gains(scenario, fuzzy, **tuning))


def row_gains(controllers: Mapping[str, Controller], n: int, tuned: Sequence[str]) -> dict[str, Any]:
    """What rebuilds a comparison's rows besides its configuration (:func:`rows_from_gains`): the
    ``"fuzzy-PD"`` row's input scales ``e_max``, ``de_max`` (per joint, ``n``, [rad], [rad/s]) and, per
    row of ``tuned``, its base gains ``[Kp, Kd]`` [1/s^2, 1/s] under ``rows``."""
    fuzzy = controllers["fuzzy-PD"]
    assert isinstance(fuzzy, FuzzyPD)
    sch = fuzzy.scheduling(n)
    return {
        "e_max": [float(v) for v in sch.e_max],
        "de_max": [float(v) for v in sch.de_max],
        "rows": {row: [float(g[0]) for g in controllers[row].gains(n)] for row in tuned},
    }


def rows_from_gains(
    pd: Controller, gains: Mapping[str, Any], templates: Mapping[str, str], *, rules: str, alpha: float
) -> dict[str, Controller]:
    """``"PD"`` (``pd``), ``"fuzzy-PD"`` (the ``rules`` scheduler over it at :func:`row_gains`' input
    scales, eq. 29's ``alpha``) and per tuned row of ``templates`` its template (``"pd"`` or
    ``"fuzzy"``) at the row's gains."""
    e_max, de_max = (np.asarray(gains[k], dtype=float) for k in ("e_max", "de_max"))
    fuzzy = FuzzyPD(pd, rules=rules, e_max=e_max, de_max=de_max, alpha=alpha)
    out: dict[str, Controller] = {"PD": pd, "fuzzy-PD": fuzzy}
    for row, key in templates.items():
        kp, kd = (float(v) for v in gains["rows"][row])
        out[row] = (fuzzy if key == "fuzzy" else pd).with_gains(kp, kd)
    return out


def trio_gains(controllers: Mapping[str, Controller], n: int) -> dict[str, list[float]]:
    """What rebuilds the trio besides its configuration: the fuzzy input scales ``e_max``,
    ``de_max`` (per joint, ``n``) and the tuned base gains ``tuned`` (Kp, Kd) (:func:`row_gains`)."""
    gains = row_gains(controllers, n, ["DBO-fuzzy-PD"])
    return {"e_max": gains["e_max"], "de_max": gains["de_max"], "tuned": gains["rows"]["DBO-fuzzy-PD"]}


def trio_controllers(
    pd: Controller, gains: Mapping[str, Any], *, rules: str, alpha: float
) -> dict[str, Controller]:
    """The trio (:data:`TABLE4_ROWS`) from the PD row and :func:`trio_gains` (:func:`rows_from_gains`)."""
    rows = {**gains, "rows": {"DBO-fuzzy-PD": gains["tuned"]}}
    return rows_from_gains(pd, rows, {"DBO-fuzzy-PD": "fuzzy"}, rules=rules, alpha=alpha)


def equivalent_pd(template: Controller, run: SimulationResult, b: int = 0) -> ComputedTorquePD:
    """A fixed PD at the scheduled run's time-averaged effective per-joint gains (filtered factor x base).

    Parameters
    ----------
    template : Controller
        The scheduler's base controller (its gains and model state).
    run : SimulationResult
        A recorded run of the scheduler (``record=True``).
    b : int
        The candidate of ``run``.

    Raises
    ------
    ValueError
        If the run recorded no gain factors.
    """
    if run.gains is None:
        raise ValueError("the scheduled run recorded no gains; simulate it with record=True")
    n = run.q_ref.shape[1]
    kp, kd = template.gains(n)
    g = run.gains[b]
    return ComputedTorquePD(
        kp=kp * g[:, 2 * n : 3 * n].mean(axis=0),
        kd=kd * g[:, 3 * n : 4 * n].mean(axis=0),
        model_state=getattr(template, "model_state", "desired"),
    )


def fair_rows(
    scenario: Scenario,
    pd: Controller,
    pd_run: SimulationResult,
    fuzzy: FuzzyPD,
    best_pd: Controller,
    tuned_fuzzy: FuzzyPD,
) -> tuple[dict[str, Controller], dict[str, SimulationResult]]:
    """The fair comparison of :data:`FAIR_ROWS`: the hand-tuned ``pd`` (its recorded ``pd_run``), the
    ``best_pd`` tuned with the same budget, the scheduler ``fuzzy`` over ``pd``'s gains, the
    :func:`equivalent_pd` of its run, the scheduler ``tuned_fuzzy`` over tuned base gains and its own
    equivalent PD, each recorded on ``scenario`` (two batched simulations).

    Tuned rows may sit on the stability edge: they are simulated and labelled, never refused.

    Returns
    -------
    controllers, runs : dict
        Both keyed by :data:`FAIR_ROWS`, in its order.
    """
    scheduled = scenario.simulate([fuzzy, tuned_fuzzy], record=True)
    eq, eq_dbo = equivalent_pd(fuzzy, scheduled, 0), equivalent_pd(tuned_fuzzy, scheduled, 1)
    fixed = scenario.simulate([best_pd, eq, eq_dbo], record=True)
    controllers = (pd, best_pd, fuzzy, eq, tuned_fuzzy, eq_dbo)
    runs = (
        pd_run,
        fixed.select(0),
        scheduled.select(0),
        fixed.select(1),
        scheduled.select(1),
        fixed.select(2),
    )
    return dict(zip(FAIR_ROWS, controllers, strict=True)), dict(zip(FAIR_ROWS, runs, strict=True))


def pd_fuzzy_runs(
    scenario: Scenario, bases: Sequence[Controller], *, rules: str, quantile: float, alpha: float
) -> tuple[SimulationResult, SimulationResult]:
    """Each of ``bases`` on ``scenario`` (one batch, recorded), then the scheduler over each scaled from
    its own run (:func:`scaled_fuzzy`; a second batch).

    Returns
    -------
    pd, fuzzy : SimulationResult
        Candidate ``b`` of each is ``bases[b]`` and its scheduler.
    """
    first = scenario.simulate(list(bases), record=True)
    fuzzies = [
        scaled_fuzzy(base, first, rules=rules, quantile=quantile, alpha=alpha, candidate=b)
        for b, base in enumerate(bases)
    ]
    return first, scenario.simulate(fuzzies, record=True)


def tune_problems(
    scenario: Scenario,
    template: Controller,
    *,
    row: str,
    problems: Sequence[str],
    box: tuple[tuple[float, float], ...],
    requirements: Requirements,
    draws: RobustScenario,
    design: FilterDesign | None,
    note: Callable[[Table4Progress], Any],
    checkpoint: Callable[[str], Path],
    resume: bool,
    **tuning: Any,
) -> dict[str, tuple[TuningResult, tuple[tuple[float, float], ...], Any]]:
    """``template``'s base gains tuned on each of ``problems`` (of :data:`PROBLEMS`, in its order).

    :data:`UNCONSTRAINED` tunes in ``box`` for the cost alone. :data:`DEPLOYABLE` tunes for the mean
    cost over ``draws`` with ``requirements`` as hard constraints on every draw, in
    :func:`~armtune.tuning.default_box.requirement_box`'s box. :data:`FILTERED` adds the velocity
    filter's cutoff of ``design`` as a third variable: its box is derived at the highest cutoff and
    joined with the deployable one's, and its first population holds the deployable optimum at the
    scenario's cutoff (so it needs :data:`DEPLOYABLE` before it).

    Parameters
    ----------
    row : str
        The row's name in the progress notes (``"tuning <row>, <problem>"``).
    checkpoint : callable
        The checkpoint file of a problem; ``resume`` continues where it exists.
    tuning
        The optimiser's keywords of :func:`tune_base_gains` (algorithm, population, iterations, seed,
        cost).

    Returns
    -------
    dict
        Per problem: the tuning, its box (a third interval, the cutoff's [Hz], when filtered) and the
        sensing the tuned controller runs with.
    """
    from armtune.tuning.default_box import requirement_box

    base = scenario.options.sensing
    found: dict[str, tuple[TuningResult, tuple[tuple[float, float], ...], Any]] = {}
    for problem in problems:
        label, constrained, filtered = f"{row}, {problem}", problem != UNCONSTRAINED, problem == FILTERED
        space = box
        if constrained:
            note(Table4Progress(f"box of {label} (requirements on {draws.draws} draws)"))
            fastest = scenario  # the derived box of a tuned filter: at its highest cutoff, the most phase
            if filtered and design is not None:
                top = dataclasses.replace(base, velocity_cutoff=design.cutoff_bounds[1])
                fastest = scenario.with_options(sensing=top)
            space = requirement_box(fastest, template, requirements, plants=draws.plants)
        initial = None
        if filtered:  # start from the fixed filter's optimum: its box joined, its point seeded
            fixed, fixed_box, _ = found[DEPLOYABLE]
            space = tuple((min(a[0], b[0]), max(a[1], b[1])) for a, b in zip(space, fixed_box, strict=True))
            initial = [(*fixed.x.tolist(), float(base.velocity_cutoff))]
        t = tune_noted(
            scenario,
            template,
            stage=f"tuning {label}",
            note=note,
            checkpoint=checkpoint(problem),
            resume=resume,
            **{**tuning, "kp_bounds": space[0], "kd_bounds": space[1]},
            requirements=requirements if constrained else None,
            robust=draws.robustness if constrained else None,
            velocity_filter=design if filtered else None,
            initial=initial,
        )
        if filtered and design is not None:
            space = (*space, design.cutoff_bounds)
        found[problem] = (t, space, t.sensing if t.sensing is not None else base)
    return found


def fair_gains(iae: Callable[[str], float], cost: Callable[[str], float]) -> dict[str, float]:
    """What fuzzy scheduling adds on top of gain in the rows of :func:`fair_rows`: relative
    differences ``(a - b) / b`` of each row's ``iae`` (and of the tuned rows' ``cost``)."""

    def rel(a: str, b: str, what: Callable[[str], float]) -> float:
        return (what(a) - what(b)) / what(b)

    return {
        "fuzzy_vs_PD_IAE": rel("fuzzy-PD", "PD", iae),
        "fuzzy_vs_equivalent_IAE": rel("fuzzy-PD", "equivalent PD", iae),
        "equivalent_vs_PD_IAE": rel("equivalent PD", "PD", iae),
        "dbo_fuzzy_vs_best_fixed_IAE": rel("DBO-fuzzy-PD", "best fixed PD", iae),
        "dbo_fuzzy_vs_best_fixed_cost": rel("DBO-fuzzy-PD", "best fixed PD", cost),
        "dbo_fuzzy_vs_equivalent_IAE": rel("DBO-fuzzy-PD", "equivalent PD (DBO)", iae),
    }


def paper_rows() -> list[dict[str, Any]]:
    """The paper's Table 4 rows (:data:`TABLE4_ROWS` order): ``ISE``, ``IAE`` and ``IAE_last``, the
    last joint's IAE where the paper prints it (``None`` for fuzzy-PD)."""
    out = []
    for row in TABLE4_ROWS:
        p = PAPER_TABLE4[row]
        last = p["IAE_joints"][-1] if "IAE_joints" in p else p.get("IAE_joint6")
        out.append({"row": row, "ISE": p["ISE"], "IAE": p["IAE"], "IAE_last": last})
    return out


def template_landscapes(
    scenario: Scenario,
    templates: Mapping[str, Controller],
    kp: np.ndarray,
    kd: np.ndarray,
    cost: Cost,
    note: Callable[[Table4Progress], Any],
) -> dict[str, Any]:
    """Per row, the :func:`~armtune.tuning.cost_landscape.landscape` of its template's ``cost`` over the
    grid ``kp`` x ``kd`` [1/s^2, 1/s] on ``scenario`` (one batched simulation each), a progress note
    before each.

    Returns
    -------
    dict
        Per row of ``templates`` (in its order), its :class:`~armtune.tuning.cost_landscape.Landscape`.
    """
    from armtune.tuning.cost_landscape import landscape

    out = {}
    for row, template in templates.items():
        note(Table4Progress(f"landscape of the {row} template ({kp.size * kd.size} cells)"))
        out[row] = landscape(scenario, template, kp, kd, cost)
    return out


def step_controllers(cfg: Any) -> tuple[Controller, FuzzyPD, FuzzyPD]:
    """What a preflight checks the step against: the ``[controller]`` PD row, the unit-scale scheduler
    over it (:func:`unit_fuzzy`) and that scheduler at the upper corner of the ``[optimizer]`` box (the
    largest gains a tuner may try)."""
    pd = cfg.controller.build()
    fuzzy = unit_fuzzy(pd, rules=cfg.fuzzy.rules, alpha=cfg.fuzzy.alpha)
    o = cfg.optimizer
    return pd, fuzzy, fuzzy.with_gains(float(o.kp_bounds[1]), float(o.kd_bounds[1]))


def check_rows(cfg: Any, scenario: Scenario, *, scheduler: bool = False) -> None:
    """The step checks of a comparison's rows on ``scenario``: the ``[controller]`` PD row (and, with
    ``scheduler``, the unit-scale scheduler over it) under the stability rule (``cfg.preflight``), and
    the scheduler at the corner of the ``[optimizer]`` box under the accuracy rule (``cfg.check_step``);
    the controllers of :func:`step_controllers`.

    Raises
    ------
    ConfigError
        One line naming the field (``simulation.dt = ...: ...``).
    """
    pd, fuzzy, corner = step_controllers(cfg)
    for row in (pd, fuzzy) if scheduler else (pd,):
        cfg.preflight(scenario, [row])
    cfg.check_step(scenario, [corner])


def pd_templates(
    cfg: Any, scenario: Scenario, note: Callable[[Table4Progress], Any]
) -> tuple[SimulationResult, dict[str, Controller]]:
    """The ``[controller]`` PD row's run on ``scenario`` and the templates of the tuned rows:
    ``{"pd": the PD, "fuzzy": the ``[fuzzy]`` scheduler over it, its inputs scaled from that run}``
    (:func:`fuzzy_from_pd_run`)."""
    pd = cfg.controller.build()
    note(Table4Progress("PD run (scales the fuzzy inputs)"))
    fuzzy, pd_run = fuzzy_from_pd_run(scenario, pd, **cfg.fuzzy.scheduler())
    return pd_run, {"pd": pd, "fuzzy": fuzzy}


def robustness_runs(
    cfg: Any,
    scenario: Scenario,
    controllers: Mapping[str, Controller],
    metrics: Sequence[str],
    note: Callable[[Table4Progress], Any],
) -> dict[str, dict[str, np.ndarray]]:
    """:func:`~armtune.tuning.rows.mismatch_runs` of the rows under ``cfg``'s ``[robustness]`` (seeds,
    mass spread, root seed), its ``[disturbance] preset`` and ``[plant]`` friction, a note first."""
    rb = cfg.robustness
    note(Table4Progress(f"robustness ({rb.seeds} seeds, +-{100 * rb.mass_spread:g} % mass)"))
    kw = {"count": int(rb.seeds), "spread": rb.mass_spread, "seed": rb.seed, "finish": cfg.plant.apply}
    return mismatch_runs(scenario, controllers, metrics, preset=cfg.disturbance.preset, **kw)
