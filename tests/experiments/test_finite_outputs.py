"""No written number misleads: every registered experiment's quick run writes no NaN or infinity
outside a column or field labelled as a failure (see :mod:`tests.experiments.finite`)."""

from __future__ import annotations

import json
import shutil

import pytest

from armtune.experiments.registry import experiment_names, get_experiment
from armtune.results.runner import reproduce

from .finite import nonfinite

#: One quick reproduce of every experiment: the slow tier (``pytest -m slow``).
pytestmark = pytest.mark.slow


@pytest.fixture(scope="session")
def quick(tmp_path_factory):
    """One quick reproduce of every registered experiment for the whole test session."""
    top = tmp_path_factory.mktemp("quick-reproduce") / "out"
    reproduce(top, budget="quick")
    return top


@pytest.mark.parametrize("name", [get_experiment(n).slug for n in experiment_names()])
def test_quick_run_writes_no_unlabelled_nan_or_inf(quick, name):
    folder = quick / name
    assert json.loads((folder / "manifest.json").read_text())["status"] == "complete"
    written = [p for p in folder.rglob("*") if p.suffix in (".csv", ".json", ".md")]
    assert len(written) >= 4
    assert nonfinite(folder) == []


def test_the_scan_finds_a_planted_nan_in_each_kind_of_file(quick, tmp_path):
    """The invariant can fail: a NaN or inf planted in a table, a JSON, a Markdown table, a tuning log."""
    copy = tmp_path / "t1"
    shutil.copytree(quick / "table1", copy)
    csv_path = copy / "runs.csv"
    head, first, *rest = csv_path.read_text().splitlines()
    cells = first.split(",")
    cells[head.split(",").index("f")] = "nan"
    csv_path.write_text("\n".join([head, ",".join(cells), *rest]) + "\n")
    summary = json.loads((copy / "summary.json").read_text())
    summary["planted"] = {"value": float("inf")}
    (copy / "summary.json").write_text(json.dumps(summary))
    md = copy / "table1.md"
    md.write_text(md.read_text() + "\n| algorithm | best |\n|---|---|\n| idbo | -inf |\n")
    log = copy / "checkpoint" / "tuning.json"
    log.write_text(json.dumps({"meta": {}, "counts": {"failures": 0}, "costs": {"a": "inf", "b": "1.0"}}))
    found = nonfinite(copy)
    assert [f.split(":")[0] for f in found] == [
        "checkpoint/tuning.json",
        "runs.csv",
        "summary.json",
        "table1.md",
    ], found
    assert "runs.csv:2: f = nan" in found and "summary.json: planted.value = inf" in found
    assert found[0] == "checkpoint/tuning.json: 1 non-finite costs but counts.failures = 0"
    log.write_text(json.dumps({"meta": {}, "counts": {"failures": 1}, "costs": {"a": "inf", "b": "1.0"}}))
    assert len(nonfinite(copy)) == 3  # a counted failure's +inf is labelled
    (copy / "failures.csv").write_text("run,failed_cost\n1,inf\n")
    assert len(nonfinite(copy)) == 3  # and so is a failure column
