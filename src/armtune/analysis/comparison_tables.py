"""The tables of an algorithm comparison over a grid of cells (a cell such as ``(problem, algorithm)``
holds one run per seed): rows per cell and per run, the spread of final values, best-so-far curves with
their quartiles, and Markdown tables of formatted cells.
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Callable, Hashable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from armtune._io import atomic_write_csv, atomic_write_text, json_default, runtime_versions
from armtune.optim.problem import FEASIBILITY_TOL
from armtune.optim.result import Result

__all__ = [
    "GridResult",
    "best_so_far",
    "curve_grid",
    "curve_quartiles",
    "curve_rows",
    "grid_rows",
    "no_nan",
    "spread",
    "wall_time_note",
    "write_tables",
]

T = TypeVar("T")


def grid_rows(
    cells: Mapping[tuple[Hashable, ...], Sequence[T]],
    axes: Sequence[str],
    row: Callable[..., Mapping[str, Any]],
    *,
    index: str | None = None,
) -> list[dict[str, Any]]:
    """Rows of a grid: the cell's coordinates named by ``axes``, then ``row``'s columns.

    Parameters
    ----------
    cells : mapping cell -> runs
        Cells in table order, runs in seed order.
    axes : sequence of str
        The column name of each coordinate of a cell.
    row : callable
        ``row(cell, runs)`` (one row per cell) or, with ``index``, ``row(run)`` (one row per run).
    index : str, optional
        The column of the run's index in its cell (one row per run).
    """
    out = []
    for cell, runs in cells.items():
        head = dict(zip(axes, cell, strict=True))
        if index is None:
            out.append(head | dict(row(cell, runs)))
        else:
            out.extend(head | {index: i} | dict(row(r)) for i, r in enumerate(runs))
    return out


def spread(values: ArrayLike) -> dict[str, float]:
    """``best`` (minimum), ``median``, ``mean``, ``worst`` (maximum) and ``std`` (``ddof=1``; NaN for one
    value) of ``values``, all NaN for none."""
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        v = np.array([np.nan])
    return {
        "best": float(v.min()),
        "median": float(np.median(v)),
        "mean": float(v.mean()),
        "worst": float(v.max()),
        "std": float(v.std(ddof=1)) if v.size > 1 else float("nan"),
    }


def curve_grid(budget: int, points: int = 25) -> np.ndarray:
    """Evaluation counts a convergence curve is tabulated at, 1 to ``budget`` geometrically spaced."""
    return np.unique(np.round(np.geomspace(1, budget, points)).astype(int))


def best_so_far(run: Result, grid: np.ndarray, feasible: bool, what: str = "f") -> np.ndarray:
    """A run's best-so-far ``what`` (``"f"``, the objective, or ``"fitness"``, the handled value) at
    ``grid`` (with ``feasible``: NaN where that best is infeasible)."""
    f = run.best_at(grid, what)
    if not feasible:
        return f
    return np.where(run.best_at(grid, "violation") <= FEASIBILITY_TOL, f, np.nan)


def curve_quartiles(runs: Sequence[Result], grid: np.ndarray, feasible: bool, what: str = "f") -> np.ndarray:
    """Lower quartile, median and upper quartile over ``runs`` of the best-so-far objective at ``grid``.

    Parameters
    ----------
    runs : sequence of Result
    grid : ndarray of int, shape (n,)
        Evaluation counts.
    feasible : bool
        Of the best feasible design so far (a run counts from its first feasible one).
    what : {"f", "fitness"}
        The objective or the handled value.

    Returns
    -------
    ndarray, shape (3, n)
        NaN where no run has a finite value yet.
    """
    vals = np.array([best_so_far(r, grid, feasible, what) for r in runs])
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a grid point where no run is feasible yet
        return np.nanquantile(np.where(np.isfinite(vals), vals, np.nan), [0.25, 0.5, 0.75], axis=0)


def curve_rows(
    cells: Mapping[tuple[Hashable, ...], Sequence[Result]],
    axes: Sequence[str],
    budget: Callable[[tuple[Hashable, ...]], int],
    feasible: bool,
) -> list[dict[str, Any]]:
    """The best-so-far curves of every cell: its lower quartile, median and upper quartile over the
    cell's runs at :func:`curve_grid` (:func:`curve_quartiles`), one row per cell and evaluation count.

    Parameters
    ----------
    cells : mapping cell -> runs
    axes : sequence of str
        The column name of each coordinate of a cell.
    budget : callable
        ``budget(cell)``: the evaluations of the cell's runs (the grid's end).
    feasible : bool
        Of the best feasible design so far (NaN in a run until it finds one).
    """
    rows = []
    for cell, runs in cells.items():
        grid = curve_grid(budget(cell))
        q = curve_quartiles(runs, grid, feasible)
        head = dict(zip(axes, cell, strict=True))
        rows.extend(
            head
            | {"simulations": int(e), "q25": float(q[0, k]), "median": float(q[1, k]), "q75": float(q[2, k])}
            for k, e in enumerate(grid)
        )
    return rows


def no_nan(rows: Iterable[Mapping[str, Any]], keys: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """``rows`` with every NaN (in ``keys``, default every column) an empty cell: a statistic over no
    value says so without writing a NaN."""
    out = []
    for r in rows:
        out.append(
            {
                k: "" if (keys is None or k in keys) and isinstance(v, float) and math.isnan(v) else v
                for k, v in r.items()
            }
        )
    return out


def wall_time_note(exactly: str) -> str:
    """The sentence a report ends with: where the wall times are, and why not in the tables (a resumed
    run writes them ``exactly``, e.g. ``"byte for byte"``)."""
    return (
        "Wall times are in the run's manifest.json (`timing`), kept out of the tables so that a resumed run "
        f"writes them {exactly}."
    )


def write_tables(out: str | Path, files: Mapping[str, tuple[str, Any]]) -> dict[str, Path]:
    """Write each ``name -> (file name, content)`` into ``out``, in order and atomically: a string as
    text, a list of rows as CSV (floats exact), anything else as JSON (indent 1).

    Returns
    -------
    dict
        Name -> path written.
    """
    paths = {}
    for name, (file, content) in files.items():
        path = paths[name] = Path(out) / file
        if isinstance(content, str):
            atomic_write_text(path, content)
        elif isinstance(content, list):
            atomic_write_csv(path, content)
        else:
            atomic_write_text(path, json.dumps(content, indent=1, default=json_default))
    return paths


@dataclass
class GridResult:
    """What a comparison over a grid computed; an experiment's result derives from it.

    Attributes
    ----------
    config : object
        The experiment's resolved configuration.
    out_dir : Path
    results : dict
        Cell -> its runs (:class:`~armtune.optim.Result`, seed order).
    rows : list of dict
        One summary row per cell, the cell's coordinates under :attr:`axes`.
    tests : dict
        The rank tests (:func:`~armtune.analysis.comparison.block_tests`), JSON-ready.
    files : dict
        Name -> path of every file written.
    records : dict
        Cell -> the task records behind :attr:`results` (where the experiment keeps more than the run).
    """

    config: Any
    out_dir: Path
    results: dict[tuple[Any, ...], list[Result]]
    rows: list[dict[str, Any]] = field(default_factory=list)
    tests: dict[str, Any] = field(default_factory=dict)
    files: dict[str, Path] = field(default_factory=dict)
    records: dict[tuple[Any, ...], list[dict[str, Any]]] = field(default_factory=dict)
    #: The names of a cell's coordinates (the first columns of every row).
    axes: ClassVar[tuple[str, ...]] = ()

    def summary_rows(self) -> list[dict[str, Any]]:
        """The rows of :attr:`rows`, computed from :attr:`results` (an experiment defines them)."""
        raise NotImplementedError

    def statistics(self) -> dict[str, Any]:
        """The content of :attr:`tests`, computed from :attr:`results` (an experiment defines them)."""
        raise NotImplementedError

    def outputs(self) -> dict[str, tuple[str, Any]]:
        """Name -> (file name, content) of every table :meth:`write` writes (see :func:`write_tables`)."""
        raise NotImplementedError

    def config_record(self, identity: Any, algorithms: Mapping[str, Any], **more: Any) -> dict[str, Any]:
        """The content of ``config.json``: the experiment's id, its resolved ``identity``, each
        algorithm's parameters, ``more`` and the package versions."""
        versions = {"versions": runtime_versions()}
        return (
            {"experiment": self.config.experiment, "config": identity, "algorithms": dict(algorithms)}
            | more
            | versions
        )

    def figures(self, extra_formats: tuple[str, ...] = ()) -> dict[str, Path]:
        """Draw the figures into :attr:`out_dir` (PNG, and each of ``extra_formats`` beside it); name ->
        path. None by default."""
        return {}

    def analyse(self) -> None:
        """Fill :attr:`rows` and :attr:`tests` from :attr:`results`."""
        self.rows = self.summary_rows()
        self.tests = self.statistics()

    def write(self, figures: bool = True, extra_formats: tuple[str, ...] = ()) -> None:
        """Write the tables of :meth:`outputs` and, with ``figures``, the figures (:attr:`files`)."""
        files = write_tables(self.out_dir, self.outputs())
        if figures:
            files.update(self.figures(tuple(extra_formats)))
        self.files = files

    def row(self, *cell: Any) -> dict[str, Any]:
        """The summary row of one cell."""
        for r in self.rows:
            if tuple(r[k] for k in self.axes) == cell:
                return r
        raise KeyError(cell)

    def frame(self) -> Any:
        """The summary rows as a :class:`pandas.DataFrame`."""
        import pandas as pd

        return pd.DataFrame(self.rows)

    def timing_row(self, cell: tuple[Any, ...], runs: list[Result]) -> dict[str, float]:
        """Wall time of one cell's runs [s]: total and mean per run."""
        w = np.array([r.wall_time for r in runs])
        return {"total_s": float(w.sum()), "mean_s": float(w.mean())}

    def timing(self) -> dict[str, Any]:
        """Wall time of each cell's runs (the manifest's ``timing``; the tables hold no wall time)."""
        return {"cells": grid_rows(self.results, self.axes, self.timing_row)}
