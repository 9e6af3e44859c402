"""scripts/update_readme.py: the results page and the README's headline table are regenerated from reproduce
folders."""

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


def _files(tmp_path: Path) -> tuple[Path, Path, list[str]]:
    readme = tmp_path / "README.md"
    readme.write_text("# x\n\n<!-- headline:begin -->\nold\n<!-- headline:end -->\n\n## After\n")
    page = tmp_path / "results.md"
    page.write_text("# Results\n\n<!-- results:begin -->\nold\n<!-- results:end -->\n\n## After\n")
    return readme, page, ["--readme", str(readme), "--page", str(page)]


def test_region_is_rewritten_and_checked(update_readme, tmp_path):
    readme, page, opts = _files(tmp_path)
    quick = _folder(tmp_path / "q", "quick", "5.37")
    full = _folder(tmp_path / "f", "full", "5.36")
    assert update_readme.main([str(quick), str(full), *opts, "--check"]) == 1
    assert update_readme.main([str(quick), str(full), *opts]) == 0
    text = page.read_text()
    assert "old" not in text and text.endswith("<!-- results:end -->\n\n## After\n")
    assert "### Quick budget: `armtune reproduce`" in text
    assert "### Full budget (the paper's): `armtune reproduce --full`" in text
    assert "| PD | 1.988 | 5.37 |" in text and "| PD | 1.988 | 5.36 |" in text
    assert "wall time 123 s (empty kernel cache: includes the one-time kernel compile) (table4 100 s)" in text
    head = readme.read_text()
    assert "old" not in head and head.endswith("<!-- headline:end -->\n\n## After\n")
    assert "| PD | 1.988 | 5.36 |" in head and "5.37" not in head
    assert "From `armtune reproduce --full` (full budget at commit `0123456789`):" in head
    assert update_readme.main([str(quick), str(full), *opts, "--check"]) == 0
    page.write_text(text.replace("5.36", "5.35"))
    assert update_readme.main([str(quick), str(full), *opts, "--check"]) == 1


def test_headline_comes_from_the_quick_folder_without_a_full_one(update_readme, tmp_path):
    readme, page, opts = _files(tmp_path)
    assert update_readme.main([str(_folder(tmp_path / "q", "quick", "5.37")), *opts]) == 0
    assert "| PD | 1.988 | 5.37 |" in readme.read_text()
    assert "Full budget" not in page.read_text()


def test_refuses_folders_that_are_not_finished_reproduce_runs(update_readme, tmp_path):
    readme, page, opts = _files(tmp_path)
    with pytest.raises(SystemExit, match="not a finished"):
        update_readme.main([str(tmp_path / "nothing"), *opts])
    quick = _folder(tmp_path / "q", "quick", "1")
    page.write_text("no markers\n")
    with pytest.raises(SystemExit, match="markers"):
        update_readme.main([str(quick), *opts])
    readme, page, opts = _files(tmp_path)
    readme.write_text("no markers\n")
    with pytest.raises(SystemExit, match="markers"):
        update_readme.main([str(quick), *opts])


def test_a_standard_folder_adds_its_tables_and_the_verdict_to_the_readme(update_readme, tmp_path):
    readme, page, opts = _files(tmp_path)
    quick = _folder(tmp_path / "q", "quick", "5.37")
    standard = _folder(tmp_path / "s", "standard", "5.30")
    verdict = Headline(
        "Tuner comparison verdict (standard budget)",
        ("space", "verdict"),
        (("2-D", "I-DBO's advantage does not hold (Friedman p = 1e-09; mean rank 7 of 11)."),),
    )
    summary = json.loads((standard / "summary.json").read_text())
    summary["experiments"].append(Summary("tuners", "tuners-v2", "Tuners", "standard", (verdict,)).to_dict())
    (standard / "summary.json").write_text(json.dumps(summary))
    assert update_readme.main([str(quick), "--standard", str(standard), *opts]) == 0
    text = page.read_text()
    assert "### Standard budget: `armtune reproduce --budget standard`" in text
    assert "| PD | 1.988 | 5.30 |" in text and "| PD | 1.988 | 5.37 |" in text
    head = readme.read_text()
    assert "| PD | 1.988 | 5.37 |" in head and "5.30" not in head
    assert "| 2-D | I-DBO's advantage does not hold (Friedman p = 1e-09; mean rank 7 of 11). |" in head
    assert (
        "From `armtune reproduce tuners --budget standard` (standard budget at commit `0123456789`):" in head
    )
    assert update_readme.main([str(quick), "--standard", str(standard), *opts, "--check"]) == 0


def _standard(
    path: Path, key: str, exp_id: str, table: Headline, figures: dict[str, bytes], budget: str = "standard"
) -> Path:
    path.mkdir()
    summary = Summary(key, exp_id, f"The {key}", budget, (table,))
    (path / "summary.json").write_text(json.dumps({"budget": budget, "experiments": [summary.to_dict()]}))
    manifest = {
        "experiment": "reproduce",
        "status": "complete",
        "budget": budget,
        "experiments": [key],
        "finished": "2026-01-02T03:04:05+00:00",
        "armtune_version": "0.1.0",
        "git_commit": "fedcba9876543210",
        "machine": {"python": "3.11.7", "cpu_count": 2},
        "kernel_cache": {"empty_at_start": True},
        "wall_time_s": 1100.4,
        "experiment_wall_times_s": {key: 1090.0},
        "load_average_at_start": [6.08, 4.4, 3.1],
        "load_average": [12.57, 13.1, 11.4],
    }
    (path / "manifest.json").write_text(json.dumps(manifest))
    (path / key).mkdir()
    (path / key / "manifest.json").write_text(json.dumps({"resumed": key == "ablation"}))
    (path / key / "config.json").write_text(
        json.dumps({"config": {"comparison": {"spaces": ["shared", "rules"]}}})
    )
    for name, data in figures.items():
        (path / key / name).write_bytes(data)
    return path


def test_several_standard_folders_each_get_a_section_and_their_convergence_figures(update_readme, tmp_path):
    readme, page, opts = _files(tmp_path)
    quick = _folder(tmp_path / "q", "quick", "5.37")
    verdict = Headline("Tuner comparison verdict", ("space", "verdict"), (("2-D", "does not hold"),))
    ablation = Headline("Ablation verdict", ("space", "verdict"), (("2-D", "ablated"),))
    mc = Headline("Monte-Carlo v2", ("controller", "P(within)"), (("PD", "0.93"),))
    curves = {"convergence_shared.png": b"png-shared", "convergence_rules.png": b"png-rules"}
    std = [
        _standard(tmp_path / "a", "ablation", "ablation-v1", ablation, {"convergence_shared.png": b"abl"}),
        _standard(tmp_path / "t", "tuners-v2", "tuners-v2", verdict, curves),
        _standard(tmp_path / "m", "montecarlo-v2", "montecarlo-v2", mc, {}),
    ]
    more = _standard(
        tmp_path / "mq", "montecarlo-v2", "montecarlo-v2", mc, {"convergence_shared.png": b"x"}, "quick"
    )
    args = [str(quick), "--quick", str(more), *(x for f in std for x in ("--standard", str(f))), *opts]
    assert update_readme.main([*args, "--check"]) == 1
    assert update_readme.main(args) == 0
    text = page.read_text()
    assert "### Quick budget: `armtune reproduce montecarlo-v2`\n" in text
    assert "quick-montecarlo-v2" not in text  # a quick folder's figures stay in it
    for command in ("ablation", "tuners-v2", "montecarlo-v2"):
        assert f"### Standard budget: `armtune reproduce {command} --budget standard`" in text
    assert (
        text.index("| 2-D | ablated |") < text.index("| 2-D | does not hold |") < text.rindex("| PD | 0.93 |")
    )
    assert (
        "wall time 1100 s (empty kernel cache: includes the one-time kernel compile) (tuners-v2 1090 s)"
        in text
    )
    assert "(ablation 1090 s; ablation resumed from checkpointed work, which these times leave out)" in text
    assert text.count("resumed from") == 1
    assert "(tuners-v2 1090 s); load average 6.1 at the start, 12.6 at the end." in text
    shown = "results-figures/standard-tuners-v2-convergence_rules.png"
    assert (
        f"![tuners-v2, rules: median best cost and its interquartile band over the simulations]({shown})"
        in text
    )
    assert "results-figures/standard-ablation-v1-convergence_shared.png" in text
    assert text.index("tuners-v2-convergence_shared.png") < text.index("tuners-v2-convergence_rules.png")
    figures = tmp_path / "results-figures"
    assert (figures / "standard-tuners-v2-convergence_shared.png").read_bytes() == b"png-shared"
    assert (figures / "standard-ablation-v1-convergence_shared.png").read_bytes() == b"abl"
    assert sorted(p.name for p in figures.iterdir()) == [
        "standard-ablation-v1-convergence_shared.png",
        "standard-tuners-v2-convergence_rules.png",
        "standard-tuners-v2-convergence_shared.png",
    ]
    head = readme.read_text()
    assert "| 2-D | does not hold |" in head and "ablated" not in head and "0.93" not in head
    assert (
        "From `armtune reproduce tuners --budget standard` (standard budget at commit `fedcba9876`):" in head
    )
    assert update_readme.main([*args, "--check"]) == 0
    (figures / "standard-tuners-v2-convergence_rules.png").write_bytes(b"stale")
    assert update_readme.main([*args, "--check"]) == 1
    with pytest.raises(SystemExit, match="has no table 0 of experiment 'tuners-v2'"):
        update_readme.main([str(quick), "--standard", str(std[0]), *opts])
