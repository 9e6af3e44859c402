"""scripts/update_readme.py: the README's results region is regenerated from reproduce folders."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from armtune.results.summary import Headline, Summary

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "update_readme.py"


@pytest.fixture(scope="module")
def update_readme():
    spec = importlib.util.spec_from_file_location("update_readme", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _folder(path: Path, budget: str, value: str) -> Path:
    path.mkdir()
    table = Headline(
        "Table 4: totals", ("controller", "IAE paper", "IAE ours"), (("PD", "1.988", value),), ("n",)
    )
    summary = Summary("table4", "table4-v1", "Table 4", budget, (table,))
    (path / "summary.json").write_text(json.dumps({"budget": budget, "experiments": [summary.to_dict()]}))
    manifest = {
        "experiment": "reproduce",
        "status": "complete",
        "finished": "2026-01-02T03:04:05+00:00",
        "armtune_version": "0.1.0",
        "git_commit": "0123456789abcdef",
        "machine": {"python": "3.11.7", "cpu_count": 2},
        "kernel_cache": {"empty_at_start": budget == "quick"},
        "wall_time_s": 123.4,
        "experiment_wall_times_s": {"table4": 100.0},
    }
    (path / "manifest.json").write_text(json.dumps(manifest))
    return path


def test_region_is_rewritten_and_checked(update_readme, tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text("# x\n\n<!-- results:begin -->\nold\n<!-- results:end -->\n\n## After\n")
    quick = _folder(tmp_path / "q", "quick", "5.37")
    full = _folder(tmp_path / "f", "full", "5.36")
    assert update_readme.main([str(quick), str(full), "--readme", str(readme), "--check"]) == 1
    assert update_readme.main([str(quick), str(full), "--readme", str(readme)]) == 0
    text = readme.read_text()
    assert "old" not in text and text.endswith("<!-- results:end -->\n\n## After\n")
    assert "### Quick budget: `armtune reproduce`" in text
    assert "### Full budget (the paper's): `armtune reproduce --full`" in text
    assert "| PD | 1.988 | 5.37 |" in text and "| PD | 1.988 | 5.36 |" in text
    assert "wall time 123 s (empty kernel cache: includes the one-time kernel compile) (table4 100 s)" in text
    assert update_readme.main([str(quick), str(full), "--readme", str(readme), "--check"]) == 0


def test_refuses_folders_that_are_not_finished_reproduce_runs(update_readme, tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text("<!-- results:begin -->\n<!-- results:end -->\n")
    with pytest.raises(SystemExit, match="not a finished"):
        update_readme.main([str(tmp_path / "nothing"), "--readme", str(readme)])
    readme.write_text("no markers\n")
    with pytest.raises(SystemExit, match="markers"):
        update_readme.main([str(_folder(tmp_path / "q", "quick", "1")), "--readme", str(readme)])
