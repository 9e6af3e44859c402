"""A grid of paired runs as one campaign: every cell (a tuple such as ``(problem, algorithm)``) runs once
per seed, run ``s`` of every cell seeded by ``(root, s)`` so that the cells pair by seed.

The tasks go cell by cell, seeds within a cell, and each checkpoints on its own under
``<checkpoint>/tasks/<id>.json``; the records come back in that order, so a resumed grid, or one run
on another executor, hands back the same records.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Hashable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from armtune.analysis.comparison_tables import GridResult
from armtune.campaign.checkpoint import claim_folder
from armtune.campaign.executor import Executor
from armtune.campaign.spec import ExecutorSpec, resolve_executor
from armtune.campaign.task import Seed, Task, TaskProgress
from armtune.errors import ConfigError, ResultsError
from armtune.optim import Result

__all__ = ["GRID_RUN_DOC", "GridExperiment", "GridProgress", "check_workers", "declare_grid_run"]
__all__ += ["decode_record", "grid_tasks", "run_grid"]

Cell = tuple[Hashable, ...]


@dataclass(frozen=True)
class GridProgress:
    """What a grid's progress callback sees after each run (resumed runs first).

    Attributes
    ----------
    done, total : int
        Finished runs (resumed ones included) and all runs.
    cell : dict
        The run's cell by coordinate name (``{"problem": ..., "algorithm": ...}``); each coordinate is an
        attribute as well (``progress.algorithm``).
    run : int
        The run's index in its cell (its seed's).
    value : float
        The run's final value (the optimiser's sense).
    best : float
        The best final value of the cell so far.
    feasible : bool
        Whether the run's best design is feasible.
    resumed : bool
        Loaded from the checkpoint rather than computed.
    """

    done: int
    total: int
    cell: Mapping[str, Any]
    run: int
    value: float
    best: float
    feasible: bool
    resumed: bool

    def __getattr__(self, name: str) -> Any:
        cell = self.__dict__.get("cell", {})
        if name in cell:
            return cell[name]
        raise AttributeError(name)


def check_workers(workers: Any, name: str) -> int:
    """``workers`` as an int, or a :class:`ConfigError` ``"<name>: workers must be a positive integer"``."""
    if isinstance(workers, bool) or int(workers) != workers or workers < 1:
        raise ConfigError(f"{name}: workers must be a positive integer, got {workers!r}")
    return int(workers)


def grid_tasks(
    cells: Sequence[Cell],
    seeds: int,
    root_seed: int,
    fn: Callable[[Mapping[str, Any], Seed], Any],
    config: Callable[[Cell], Mapping[str, Any]],
    task_id: Callable[[Cell, int], str],
) -> list[Task]:
    """One task per cell and seed, cell by cell: ``Task(task_id(cell, s), fn, config(cell), (root_seed, s))``.

    Parameters
    ----------
    cells : sequence of tuple
        In table order.
    seeds : int
        Runs per cell.
    root_seed : int
        Run ``s`` draws from ``SeedSequence(root_seed).spawn(seeds)[s]`` (:func:`~armtune.campaign.task_rng`).
    fn : callable
        The task function, ``fn(config, seed) -> JSON-ready record``.
    config : callable
        The config of every task of a cell.
    task_id : callable
        The stable id of run ``s`` of a cell.
    """
    out = []
    for cell in cells:
        conf = config(cell)
        out.extend(Task(task_id(cell, s), fn, conf, (root_seed, s)) for s in range(seeds))
    return out


def run_grid(
    tasks: Sequence[Task],
    cells: Sequence[Cell],
    *,
    checkpoint: str | Path,
    identity: Mapping[str, Any],
    what: str,
    resume: bool = False,
    overwrite: bool = False,
    executor: Executor | ExecutorSpec | str | None = None,
    workers: int = 1,
    progress: Callable[[TaskProgress], None] | None = None,
) -> dict[Cell, list[Any]]:
    """Claim the checkpoint folder, run (or resume) the tasks of :func:`grid_tasks`, split them by cell.

    Parameters
    ----------
    tasks : sequence of Task
        ``len(cells) * seeds`` tasks, cell by cell.
    cells : sequence of tuple
        The cells of ``tasks``, in their order.
    checkpoint : str or Path
        The checkpoint folder (``identity`` in it, the tasks under ``tasks/``).
    identity : mapping
        What the checkpoint must match to be resumed (:func:`~armtune.campaign.checkpoint.claim_folder`).
    what : str
        How refusals name the experiment (``"a Table 1"``).
    resume, overwrite : bool
        Continue from the checkpoint, or discard it (otherwise an existing one is refused).
    executor : Executor, ExecutorSpec or str, optional
        Where the tasks run (an executor given is left open); default a local one of ``workers``.
    workers : int
        Processes of an executor built here.
    progress : callable, optional
        Called with a :class:`~armtune.campaign.TaskProgress` after each task (resumed ones first).

    Returns
    -------
    dict
        Cell -> its records, seed order.

    Raises
    ------
    ConfigError
        A checkpoint of another identity, or one without ``resume`` or ``overwrite``.
    """
    ckpt = Path(checkpoint)
    claim_folder(ckpt, dict(identity), resume=resume, overwrite=overwrite, what=what)
    runner, owned = resolve_executor(executor, int(workers))
    try:
        flat = runner.map(list(tasks), checkpoint_dir=ckpt / "tasks", resume=resume, progress=progress)
    finally:
        if owned:
            runner.close()
    n = len(flat) // max(len(cells), 1)
    return {cell: list(flat[k * n : (k + 1) * n]) for k, cell in enumerate(cells)}


def decode_record(record: Any, task: Task, folder: str | Path, decode: Callable[[Any], Any]) -> Any:
    """``decode(record)``, a malformed record named by the checkpoint file of ``task`` in ``folder``.

    Raises
    ------
    ResultsError
        ``"task checkpoint <folder>/<id>.json: ...; delete it to run the task again"``.
    """
    try:
        return decode(record)
    except ResultsError as exc:
        raise ResultsError(
            f"task checkpoint {Path(folder) / (task.id + '.json')}: {exc}; delete it to run the task again"
        ) from None


@dataclass(frozen=True)
class GridExperiment:
    """The parts of an algorithm comparison over a grid of cells (every combination of its axes' values)
    that its run function puts together; each cell runs once per seed.

    Attributes
    ----------
    name : str
        How one-line errors name it (``"table1"``).
    what : str
        How a refused checkpoint names it (``"a Table 1"``).
    default : callable
        The default config.
    grid : callable
        ``grid(cfg)``: the values of each axis (:attr:`GridResult.axes`), in table order.
    runs : callable
        ``runs(cfg)``: ``(seeds, root seed)``; run ``s`` of every cell is seeded by ``(root, s)``.
    fn : callable
        The campaign task, ``fn(config, seed) -> JSON-ready record``.
    cell_config : callable
        ``cell_config(cfg, cell)``: the config of every task of a cell.
    task_id : str
        The format of a task's id, of the cell's coordinates ``{0}``, ``{1}``, ... and the run ``{s}``.
    identity : callable
        ``identity(cfg)``: the JSON-ready fields a resumed checkpoint must match.
    result : type
        The :class:`~armtune.analysis.comparison_tables.GridResult` it returns.
    decode : callable
        ``decode(record)``: a task record's :class:`~armtune.optim.Result`.
    preflight : callable
        ``preflight(cfg)``: what is checked before any run (raises :class:`~armtune.errors.ConfigError`).
    workers : callable
        ``workers(cfg)``: the processes used when the caller gives none.
    maximize : callable
        ``maximize(cell)``: whether the cell's values are maximised (the progress's ``best``).
    value : str
        The :class:`~armtune.optim.Result` field the progress reports (``"f"`` or ``"fitness"``).
    title : str
        What the run function runs (the first line of its docstring, :data:`GRID_RUN_DOC`).
    """

    name: str
    what: str
    default: Callable[[], Any]
    grid: Callable[[Any], tuple[Sequence[Any], ...]]
    runs: Callable[[Any], tuple[int, int]]
    fn: Callable[[Mapping[str, Any], Any], Any]
    cell_config: Callable[[Any, tuple[Any, ...]], Mapping[str, Any]]
    task_id: str
    identity: Callable[[Any], Mapping[str, Any]]
    result: type[GridResult]
    decode: Callable[[Any], Result]
    preflight: Callable[[Any], Any] = lambda cfg: None
    workers: Callable[[Any], int] = lambda cfg: 1
    maximize: Callable[[tuple[Any, ...]], bool] = lambda cell: False
    value: str = "fitness"
    title: str = "the experiment"

    def cells(self, cfg: Any) -> list[tuple[Any, ...]]:
        """Every cell of ``cfg``'s grid, in table order (the last axis fastest)."""
        return list(itertools.product(*self.grid(cfg)))

    def tasks(self, cfg: Any) -> list[Task]:
        """The campaign: one task per cell and seed (:func:`~armtune.campaign.grid.grid_tasks`)."""
        seeds, root = self.runs(cfg)
        return grid_tasks(
            self.cells(cfg),
            seeds,
            root,
            self.fn,
            lambda cell: self.cell_config(cfg, cell),
            lambda cell, s: self.task_id.format(*cell, s=s),
        )


GRID_RUN_DOC = """Run (or resume) {title} and write its tables and figures.

    Parameters
    ----------
    out_dir : str or Path
        Results folder (created).
    config : {config}, optional
        Default: ``{config}()``, the experiment's full budget.
    resume : bool
        Continue from the task checkpoints in ``out_dir`` (the configuration must match).
    overwrite : bool
        Discard an existing checkpoint instead of refusing to start.
    workers : int, optional
        Processes for the runs, or CPUs of a Ray instance started here (default: the experiment's for its
        config). Results do not depend on it.
    figures : bool
        Write the figures.
    progress : callable, optional
        Called with a :class:`~armtune.campaign.grid.GridProgress` after each run (resumed runs first).
    extra_formats : sequence of str
        Further figure formats written beside each PNG, e.g. ``("svg",)``.
    executor : Executor, ExecutorSpec or str, optional
        Where the runs go (:mod:`armtune.campaign`): an executor (left open), or a name or spec built
        with ``workers`` (default ``local``). Results do not depend on it.

    Notes
    -----
    Every run is a campaign task that checkpoints to ``checkpoint/tasks/<id>.json``. An interruption
    (Ctrl-C, ``KeyboardInterrupt``) cancels the runs not yet started, lets the running ones finish and
    checkpoints them, then propagates; ``resume=True`` continues from there. Worker processes ignore
    SIGINT, so a Ctrl-C at the terminal reaches only this process. The tables are computed from the
    checkpointed records in task order, so a resumed run, or one on another executor, writes
    byte-identical tables.

    Returns
    -------
    {result}

    Raises
    ------
    ConfigError
        A bad configuration, a checkpoint of another configuration, or an existing checkpoint without
        ``resume`` or ``overwrite``.
    ResultsError
        An unreadable checkpoint.
    """


def declare_grid_run(spec: GridExperiment, name: str) -> Callable[..., Any]:
    """The function ``name(out_dir, config=None, *, resume=False, overwrite=False, workers=None,
    figures=True, progress=None, extra_formats=(), executor=None)`` of a grid experiment.

    Parameters
    ----------
    spec : GridExperiment
    name : str
        The function's name (its docstring: :data:`GRID_RUN_DOC` of ``spec``).
    """

    def run(
        out_dir: str | Path,
        config: Any = None,
        *,
        resume: bool = False,
        overwrite: bool = False,
        workers: int | None = None,
        figures: bool = True,
        progress: Callable[[GridProgress], None] | None = None,
        extra_formats: Sequence[str] = (),
        executor: Executor | ExecutorSpec | str | None = None,
    ) -> Any:
        cfg = spec.default() if config is None else config
        n_workers = check_workers(spec.workers(cfg) if workers is None else workers, spec.name)
        spec.preflight(cfg)
        out = Path(out_dir)
        campaign, cells = spec.tasks(cfg), spec.cells(cfg)
        per_cell = len(campaign) // max(len(cells), 1)
        cell_of = {t.id: cells[k // per_cell] for k, t in enumerate(campaign)}
        best: dict[tuple[Any, ...], float] = {}

        def note(p: TaskProgress) -> None:
            if p.failure is not None or progress is None:  # the campaign stops on a failure, naming it
                return
            cell = cell_of[p.task.id]
            r = spec.decode(p.result)
            v = float(getattr(r, spec.value))
            prev = best.get(cell)
            pick = max if spec.maximize(cell) else min
            best[cell] = v if prev is None else pick(prev, v)
            axes = dict(zip(spec.result.axes, cell, strict=True))
            run_index = int(p.task.seed[1])  # type: ignore[index]
            progress(
                GridProgress(p.done, p.total, axes, run_index, v, best[cell], bool(r.feasible), p.resumed)
            )

        records = run_grid(
            campaign,
            cells,
            checkpoint=out / "checkpoint",
            identity=spec.identity(cfg),
            what=spec.what,
            resume=resume,
            overwrite=overwrite,
            executor=executor,
            workers=n_workers,
            progress=note,
        )
        folder, ids = out / "checkpoint" / "tasks", iter(campaign)
        results = {
            c: [decode_record(r, next(ids), folder, spec.decode) for r in recs] for c, recs in records.items()
        }
        res = spec.result(cfg, out, results, records=records)
        res.analyse()
        res.write(figures, tuple(extra_formats))
        return res

    run.__name__ = run.__qualname__ = name
    run.__doc__ = GRID_RUN_DOC.format(
        title=spec.title, config=spec.default.__name__, result=spec.result.__name__
    )
    return run
