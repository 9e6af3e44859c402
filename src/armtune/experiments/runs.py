"""An experiment's public run function, declared once from its config model, its computation and the
writer of its tables and figures: the results folder, the default config, the progress notes."""

from __future__ import annotations

import itertools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from armtune.analysis.comparison_tables import GridResult
from armtune.campaign import Executor, ExecutorSpec, Task, TaskProgress
from armtune.campaign.grid import GridProgress, check_workers, decode_record, grid_tasks, run_grid
from armtune.optim import Result
from armtune.tuning.recipes import Table4Progress

__all__ = ["GRID_RUN_DOC", "GridExperiment", "Note", "declare_grid_run", "declare_run"]

C = TypeVar("C")
R = TypeVar("R")
#: What a computation reports its stages through.
Note = Callable[[Table4Progress], Any]


def declare_run(
    name: str,
    default: Callable[[], C],
    compute: Callable[[C, Path, bool, Note], R],
    write: Callable[[R, bool, tuple[str, ...]], None],
    doc: str,
) -> Callable[..., R]:
    """The function ``name(out_dir, config=None, *, resume=False, figures=True, progress=None,
    extra_formats=())`` of an experiment.

    Parameters
    ----------
    name : str
        The function's name.
    default : callable
        The default config (the config model, called with no arguments).
    compute : callable
        ``compute(cfg, out, resume, note)``: everything the experiment computes, its result.
    write : callable
        ``write(result, figures, extra_formats)``: its tables and, with ``figures``, its figures.
    doc : str
        The function's docstring.
    """

    def run(
        out_dir: str | Path,
        config: C | None = None,
        *,
        resume: bool = False,
        figures: bool = True,
        progress: Note | None = None,
        extra_formats: Sequence[str] = (),
    ) -> R:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        note = progress or (lambda p: None)
        res = compute(default() if config is None else config, out, resume, note)
        note(Table4Progress("writing tables and figures"))
        write(res, figures, tuple(extra_formats))
        return res

    run.__name__ = run.__qualname__ = name
    run.__doc__ = doc
    return run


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
