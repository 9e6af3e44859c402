"""Tables of runs as the experiments write them: the one cell format of their Markdown reports, the
lines of a pipe table, the long (row, joint, metric, value) table of runs' metrics, and CSV text."""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from armtune._io import fmt

__all__ = ["cell", "csv_text", "friedman_line", "md_blocks", "md_table", "metric_rows"]


def cell(x: Any, digits: int = 4) -> str:
    """``x`` in ``digits`` significant digits as the reports print it (``armtune._io.fmt``, with
    ``"nan"`` for a missing number)."""
    return fmt(x, digits, nan="nan")


def md_table(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> list[str]:
    """The lines of a Markdown pipe table: ``header``, its rule, then one line per row (``str`` of each
    cell)."""
    return [
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
        *("| " + " | ".join(str(c) for c in row) + " |" for row in rows),
    ]


def metric_rows(runs: Mapping[str, Any], metrics: Sequence[str]) -> list[dict[str, Any]]:
    """The long table of runs' tracking metrics: per run (its name), metric and joint ``"1"`` ..
    ``"n"`` then ``"total"``, a row ``{"controller", "joint", "metric", "value"}``.

    Parameters
    ----------
    runs : mapping of str to SimulationResult
        Candidate 0 of each is read (:meth:`~armtune.sim.SimulationResult.metric`).
    metrics : sequence of str
        Metric names, in the order written.
    """
    rows = []
    for name, run in runs.items():
        for m in metrics:
            for j, v in enumerate(run.metric(m, total=False)[0]):
                rows.append({"controller": name, "joint": str(j + 1), "metric": m, "value": float(v)})
            rows.append({"controller": name, "joint": "total", "metric": m, "value": float(run.metric(m)[0])})
    return rows


def csv_text(header: Sequence[str], rows: Iterable[Sequence[Any]], lineterminator: str = "\r\n") -> str:
    """CSV text of ``header`` and ``rows`` (:mod:`csv`'s quoting; cells by ``str``)."""
    fh = io.StringIO()
    w = csv.writer(fh, lineterminator=lineterminator)
    w.writerow(header)
    w.writerows(rows)
    return fh.getvalue()


def md_blocks(*blocks: str | Sequence[str] | None) -> list[str]:
    """The lines of Markdown blocks, one blank line between blocks: a ``str`` is a one-line block
    (a heading, a paragraph), a sequence its lines (a table, lines without a break between them);
    ``None`` and empty sequences are left out (a section a run does not have)."""
    lines: list[str] = []
    for block in blocks:
        if block is None or (not isinstance(block, str) and not block):
            continue
        lines += [*([""] if lines else []), *([block] if isinstance(block, str) else block)]
    return lines


def friedman_line(test: Mapping[str, Any], blocks: str, statistic: bool = False, end: str = ".") -> str:
    """``"Friedman test over <blocks>: chi2 = X, p = P<end>"``: a Friedman test's sentence, ``{n}`` in
    ``blocks`` its block count (``"{n} seeds"``), chi2 in 4 significant digits when ``statistic``, p
    in 3.

    Parameters
    ----------
    test : mapping
        ``n_blocks``, ``statistic`` and ``pvalue`` (:func:`~armtune.analysis.comparison.block_tests`).
    """
    chi2 = f"chi2 = {test['statistic']:.4g}, " if statistic else ""
    return f"Friedman test over {blocks.format(n=test['n_blocks'])}: {chi2}p = {test['pvalue']:.3g}{end}"
