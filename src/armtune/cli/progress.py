"""Progress display of long runs: bars on a terminal, one line per step otherwise."""

from __future__ import annotations

from typing import Any

from rich.console import Console
from rich.markup import escape
from rich.table import Table

from armtune.cli.app import console, err_console


def _progress_bar() -> Any:
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    return Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeRemainingColumn(),
        console=err_console,
        transient=False,
    )


class _StepBars:
    """Rich progress bars for :class:`~armtune.results.runner.StepProgress` events: one bar per
    experiment, restarted (with its ETA) at every new step; the best cost so far beside it."""

    def __init__(self, progress: Any) -> None:
        self.progress = progress
        self.tasks: dict[str, Any] = {}
        self.steps: dict[str, str] = {}

    def __call__(self, p: Any) -> None:
        best = f"best {p.best_label} {p.best:.6g}".replace("  ", " ") if p.best is not None else ""
        fields = {"exp": p.experiment, "best": best}
        task = self.tasks.get(p.experiment)
        if task is None:
            self.tasks[p.experiment] = self.progress.add_task(p.detail, total=p.total, **fields)
        elif p.step == "done":
            self.progress.update(task, total=1, completed=1, description=p.detail, **fields)
            self.progress.console.print(f"{p.experiment}: {p.detail}", highlight=False, markup=False)
        elif self.steps.get(p.experiment) != p.step:
            self.progress.reset(task, total=p.total, completed=p.done or 0, description=p.detail, **fields)
        else:
            self.progress.update(task, total=p.total, completed=p.done or 0, description=p.detail, **fields)
        self.steps[p.experiment] = p.step


class _StepLines:
    """Without a terminal (logs, pipes): one line per new step and per finished experiment."""

    def __init__(self) -> None:
        self.steps: dict[str, str] = {}

    def __call__(self, p: Any) -> None:
        if self.steps.get(p.experiment) != p.step:
            err_console.print(f"{p.experiment}: {p.detail}", highlight=False, markup=False, soft_wrap=True)
        self.steps[p.experiment] = p.step


def _step_bars() -> Any:
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    return Progress(
        TextColumn("[bold]{task.fields[exp]:<6}"),
        TextColumn("{task.description}"),
        BarColumn(bar_width=24),
        MofNCompleteColumn(),
        TextColumn("{task.fields[best]}"),
        TimeElapsedColumn(),
        TextColumn("eta"),
        TimeRemainingColumn(),
        console=err_console,
        transient=True,
    )


def _print_summaries(summaries: Any) -> None:
    out = console if console.is_terminal else Console(width=150)
    for s in summaries:
        for h in s.tables:
            table = Table(title=escape(f"{h.title} [{s.id}, {s.budget} budget]"), title_justify="left")
            for i, col in enumerate(h.columns):
                table.add_column(escape(col), justify="left" if i == 0 else "right")
            for row in h.rows:
                table.add_row(*map(escape, row))
            out.print(table)
            for n in h.notes:
                out.print(n, markup=False, highlight=False)
            out.print()
