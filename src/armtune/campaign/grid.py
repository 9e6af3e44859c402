"""A grid of paired runs as one campaign: every cell (a tuple such as ``(problem, algorithm)``) runs once
per seed, run ``s`` of every cell seeded by ``(root, s)`` so that the cells pair by seed.

The tasks go cell by cell, seeds within a cell, and each checkpoints on its own under
``<checkpoint>/tasks/<id>.json``; the records come back in that order, so a resumed grid, or one run
on another executor, hands back the same records.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from armtune.campaign.checkpoint import claim_folder
from armtune.campaign.executor import Executor
from armtune.campaign.spec import ExecutorSpec, resolve_executor
from armtune.campaign.task import Seed, Task, TaskProgress
from armtune.errors import ConfigError, ResultsError

__all__ = ["GridProgress", "check_workers", "decode_record", "grid_tasks", "run_grid"]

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
