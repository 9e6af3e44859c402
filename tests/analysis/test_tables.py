"""The report tables: cells, pipe tables, the long metric table and CSV text, against hand-written values."""

from __future__ import annotations

import csv
import io

import numpy as np

from armtune.analysis.tables import cell, csv_text, md_table, metric_rows


def test_cells_and_pipe_tables():
    assert [cell(v) for v in (1234.5678, 0.000123456, float("nan"), None, float("inf"))] == [
        "1235",
        "0.0001235",
        "nan",
        "nan",
        "inf",
    ]
    assert cell(2.0 / 3.0, 3) == "0.667"
    assert md_table(["a", "b c"], [[1, "x"], [0.5, None]]) == [
        "| a | b c |",
        "|---|---|",
        "| 1 | x |",
        "| 0.5 | None |",
    ]
    assert md_table(["only"], []) == ["| only |", "|---|"]


class _Run:
    """A run whose metric per joint is ``scale * (1, 2, .., n)``: the total is ``scale * n (n + 1) / 2``."""

    def __init__(self, n: int) -> None:
        self.n = n

    def metric(self, name: str, total: bool = True) -> np.ndarray:
        per = {"IAE": 1.0, "ISE": 0.25}[name] * np.arange(1.0, self.n + 1.0)
        return np.array([per.sum()]) if total else per[None, :]


def test_metric_rows_are_per_joint_then_total_per_metric_and_run():
    rows = metric_rows({"A": _Run(2), "B": _Run(3)}, ("IAE", "ISE"))
    got = [(r["controller"], r["joint"], r["metric"], r["value"]) for r in rows]
    assert got[:6] == [
        ("A", "1", "IAE", 1.0),
        ("A", "2", "IAE", 2.0),
        ("A", "total", "IAE", 3.0),
        ("A", "1", "ISE", 0.25),
        ("A", "2", "ISE", 0.5),
        ("A", "total", "ISE", 0.75),
    ]
    assert got[-1] == ("B", "total", "ISE", 1.5) and len(got) == 6 + 8


def test_csv_text_reads_back_with_either_line_end():
    rows = [["PD", 1, repr(0.1 + 0.2)], ["a, b", 2, "x"]]
    for end in ("\r\n", "\n"):
        text = csv_text(["row", "n", "v"], rows, lineterminator=end)
        assert text.startswith("row,n,v" + end) and text.endswith(end) and text.count(end) == 3
        back = list(csv.reader(io.StringIO(text, newline="")))
        assert back == [["row", "n", "v"], ["PD", "1", "0.30000000000000004"], ["a, b", "2", "x"]]


def test_friedman_line_prints_the_block_count_chi2_and_p():
    from scipy.stats import friedmanchisquare

    from armtune.analysis.tables import friedman_line

    a, b, c = [1.0, 2.0, 3.0, 4.0], [2.0, 3.0, 5.0, 4.5], [3.0, 1.0, 6.0, 7.0]
    stat, p = friedmanchisquare(a, b, c)
    test = {"n_blocks": 4, "statistic": stat, "pvalue": p}
    assert friedman_line(test, "{n} seeds", statistic=True) == (
        f"Friedman test over 4 seeds: chi2 = {stat:.4g}, p = {p:.3g}."
    )
    assert friedman_line(test, "the {n} problems", end="; mean ranks a 1.00.") == (
        f"Friedman test over the 4 problems: p = {p:.3g}; mean ranks a 1.00."
    )
    assert f"{p:.3g}" == "0.174" and f"{stat:.4g}" == "3.5"
