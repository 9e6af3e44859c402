"""Results folders: manifest, resolved config, summaries, SVG figures, resume and interruption, reproduce."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from armtune.errors import ConfigError
from armtune.experiments.registry import load_config, parse_config
from armtune.results import runner
from armtune.results.runner import read_manifest, reproduce, run_config

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

TINY = {
    "table1": {
        "experiment": "table1",
        "budget": "tiny",
        "benchmark": {
            "runs": 3,
            "evals": 300,
            "algorithms": ["idbo", "dbo", "gwo"],
            "problems": ["three-bar-truss"],
            "handling": ["deb", "paper-penalty"],
        },
        "execution": {"workers": 1},
    },
    "table4": {
        "experiment": "table4",
        "budget": "tiny",
        "optimizer": {"population": 6, "iterations": 3},
        "robustness": {"seeds": 2},
        "output": {"figures": False},
    },
    "ilc": {
        "experiment": "ilc",
        "budget": "tiny",
        "learning": {"trials": 2},
        "output": {"figures": False},
    },
}
CONTRACT = (
    "experiment",
    "version",
    "title",
    "wall_time_s",
    "armtune_version",
    "dependencies",
    "git_commit",
    "budget",
)


def tiny(name: str, **sections):
    data = json.loads(json.dumps(TINY[name]))
    for k, v in sections.items():
        data.setdefault(k, {}).update(v)
    return parse_config(data, f"tiny {name}")


def test_experiment_folder_holds_the_contract(tmp_path):
    out = tmp_path / "t1"
    seen = []
    outcome = run_config(tiny("table1"), out, progress=seen.append)
    assert outcome.status == "complete"
    m = read_manifest(out)
    for key in CONTRACT:
        assert key in m
    assert (m["experiment"], m["id"], m["version"], m["status"], m["budget"]) == (
        "table1",
        "table1-v3",
        3,
        "complete",
        "tiny",
    )
    assert set(m["dependencies"]) >= {
        "numpy",
        "scipy",
        "pin",
        "numba",
        "matplotlib",
        "pandas",
        "typer",
        "rich",
    }
    assert m["seeds"] == {"seed": 20250331}
    assert "seed" not in m
    assert m["machine"]["cpu_count"] >= 1 and m["started"] and m["finished"]
    assert (m["git_commit"], m["git_dirty"]) == tuple(runner.git_state().values())
    assert load_config(out / "config.toml") == tiny("table1")
    tomllib.loads((out / "config.toml").read_text())
    md = (out / "summary.md").read_text()
    assert "| problem | paper (I-DBO) | idbo | dbo | gwo |" in md
    assert "| three-bar-truss | 259.8050467 |" in md
    for name in ("table1.csv", "table1.md", "fig3_initial_population.png", "fig3_initial_population.svg"):
        assert (out / name).is_file(), name
        assert name in m["files"]
    svg = (out / "fig5_convergence_deb.svg").read_text()
    assert svg.lstrip().startswith("<?xml") and "<dc:date>" not in svg
    assert seen[-1].step == "done" and seen[-1].experiment == "table1"
    assert any(p.step == "runs" and p.total == 18 and p.best is not None for p in seen)


def test_a_config_given_by_its_toml_runs_as_the_loaded_config(tmp_path):
    """``run_config`` loads and validates a path itself: the written config.toml of a run, given
    back by path, reruns to the same table; a path that does not load is a ConfigError naming it."""
    first = tmp_path / "loaded"
    run_config(tiny("table1"), first)
    again = tmp_path / "by-path"
    assert run_config(first / "config.toml", again).status == "complete"
    assert (again / "table1.csv").read_bytes() == (first / "table1.csv").read_bytes()
    missing = tmp_path / "missing.toml"
    with pytest.raises(ConfigError, match=r"missing\.toml"):
        run_config(missing, tmp_path / "never")
    assert not (tmp_path / "never").exists()


def _fake_checkout(monkeypatch, top: Path) -> Path:
    """Make ``runner`` believe it runs from ``top/src/armtune`` (a copy of its own file there)."""
    here = top / "src" / "armtune" / "results" / "runner.py"
    here.parent.mkdir(parents=True)
    here.write_text(Path(runner.__file__).read_text())
    monkeypatch.setattr(runner, "__file__", str(here))
    return here


def test_git_state_names_the_commit_and_dirt_of_the_checkout(tmp_path, monkeypatch):
    if shutil.which("git") is None:
        pytest.skip("git is not installed")
    here = _fake_checkout(monkeypatch, tmp_path)

    def git(*args: str) -> str:
        ident = ["-c", "user.name=t", "-c", "user.email=t@t", "-c", "commit.gpgsign=false"]
        return subprocess.run(
            ["git", *ident, *args], cwd=tmp_path, check=True, capture_output=True, text=True
        ).stdout

    git("init", "-q")
    git("add", ".")
    git("commit", "-q", "-m", "one")
    head = git("rev-parse", "HEAD").strip()
    assert len(head) == 40
    assert runner.git_state() == {"git_commit": head, "git_dirty": False}
    here.write_text(here.read_text() + "\n# edited\n")
    assert runner.git_state() == {"git_commit": head, "git_dirty": True}


def test_git_state_is_none_without_git_or_outside_a_checkout(tmp_path, monkeypatch):
    _fake_checkout(monkeypatch, tmp_path / "plain")  # a folder that is no git checkout
    if shutil.which("git") is not None:
        monkeypatch.setenv("GIT_CEILING_DIRECTORIES", str(tmp_path))
        assert runner.git_state() == {"git_commit": None, "git_dirty": None}
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))  # no git executable at all
    assert shutil.which("git") is None
    assert runner.git_state() == {"git_commit": None, "git_dirty": None}


def test_existing_folder_needs_resume_or_overwrite(tmp_path):
    out = tmp_path / "ilc"
    first = run_config(tiny("ilc"), out)
    with pytest.raises(ConfigError, match=r"already holds a ilc run \(complete\); pass --resume"):
        run_config(tiny("ilc"), out)
    kept = run_config(tiny("ilc"), out, resume=True)
    assert kept.status == "skipped" and kept.summary == first.summary
    with pytest.raises(ConfigError, match=r"another configuration \(learning\.trials differ\)"):
        run_config(tiny("ilc", learning={"trials": 3}), out, resume=True)
    again = run_config(tiny("ilc", output={"svg": False}), out, overwrite=True)
    assert again.status == "complete" and read_manifest(out)["sessions"] == 1
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("mine")
    with pytest.raises(ConfigError, match=r"files armtune did not write"):
        run_config(tiny("ilc"), tmp_path / "mine", overwrite=True)


def test_failed_start_leaves_no_folder(tmp_path):
    cfg = parse_config({"experiment": "ilc", "motion": {"duration": 2.0}}, "fast")
    with pytest.raises(
        ConfigError, match=r"motion\.duration = 2\.0, motion\.n_via = 11: no reference motion"
    ):
        run_config(cfg, tmp_path / "x")
    assert not (tmp_path / "x").exists()


def _interrupt_at(k: int):
    """A progress hook that raises KeyboardInterrupt when the ``k``-th run is stored (resumed ones count)."""

    def hook(p):
        if p.step == "runs" and p.done == k and p.detail != "starting the runs":
            raise KeyboardInterrupt

    return hook


def _stored(folder) -> int:
    return len(list((folder / "checkpoint" / "tasks").glob("*__run*.json")))


def test_interrupted_table1_keeps_its_runs_and_resumes_bit_identically(tmp_path):
    """Interrupted by the progress hook, never by a timer: in process after exactly 5 runs, then in a
    pool of two after one more (the pool keeps whatever its workers finished: 6 to 18 runs), then
    resumed; the tables equal those of an uninterrupted run, whatever the worker count."""
    ref = tiny("table1", execution={"workers": 1}, output={"figures": False})
    pool = tiny("table1", execution={"workers": 2}, output={"figures": False})
    run_config(ref, tmp_path / "ref")
    cut = tmp_path / "cut"
    with pytest.raises(KeyboardInterrupt):
        run_config(ref, cut, progress=_interrupt_at(5))
    assert read_manifest(cut)["status"] == "interrupted"
    assert _stored(cut) == 5
    with pytest.raises(KeyboardInterrupt):
        run_config(pool, cut, resume=True, progress=_interrupt_at(6))
    assert read_manifest(cut)["status"] == "interrupted"
    assert 6 <= _stored(cut) <= 18
    run_config(pool, cut, resume=True)
    m = read_manifest(cut)
    assert (m["status"], m["sessions"], m["resumed"]) == ("complete", 3, True)
    assert _stored(cut) == 18
    assert _tables(cut) == _tables(tmp_path / "ref")
    assert {"table1.csv", "runs.csv", "table1.md", "tests.json", "summary.md"} <= set(_tables(cut))
    assert [c["algorithm"] for c in m["timing"]["cells"]] == ["idbo", "dbo", "gwo"] * 2
    assert all(c["total_s"] > 0 for c in m["timing"]["cells"])


def _tables(folder) -> dict[str, bytes]:
    """Every file a run writes except its manifest, its config.toml (which names the folder), the
    checkpoint and binary series: name -> bytes."""
    skip = {"manifest.json", "config.toml"}
    return {
        str(p.relative_to(folder)): p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
        and p.name not in skip
        and "checkpoint" not in p.relative_to(folder).parts
        and p.suffix not in {".npz", ".png", ".svg", ".gif"}
    }


def test_interrupted_table4_resumes_with_byte_identical_tables(tmp_path):
    """Interrupted (by the progress hook) after the second tuning iteration, then resumed: every table
    and JSON file equals an uninterrupted run's byte for byte, and tuning.json counts the simulations
    and failures of both processes; this process's wall times and counts are only in the manifest."""
    cfg = tiny("table4")
    run_config(cfg, tmp_path / "ref")
    cut = tmp_path / "cut"

    def hook(p):
        if p.step == "tuning" and p.done == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_config(cfg, cut, progress=hook)
    assert read_manifest(cut)["status"] == "interrupted"
    run_config(cfg, cut, resume=True)
    assert _tables(cut) == _tables(tmp_path / "ref")
    assert {"table4.md", "table4.csv", "robustness.csv", "tuning.json", "summary.md"} <= set(_tables(cut))
    ref_m, cut_m = read_manifest(tmp_path / "ref"), read_manifest(cut)
    total = json.loads((cut / "tuning.json").read_text())["simulations"]
    assert total == ref_m["timing"]["tuning"]["simulations_this_process"]
    assert 0 < cut_m["timing"]["tuning"]["simulations_this_process"] < total
    assert "wall time" not in (cut / "table4.md").read_text().lower().replace("wall times are in", "")


def test_interrupted_ilc_reruns_to_byte_identical_tables(tmp_path):
    cfg = tiny("ilc")
    run_config(cfg, tmp_path / "ref")
    cut = tmp_path / "cut"

    def hook(p):
        if "shared" in p.detail:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_config(cfg, cut, progress=hook)
    assert read_manifest(cut)["status"] == "interrupted"
    run_config(cfg, cut, resume=True)
    assert _tables(cut) == _tables(tmp_path / "ref")
    assert {"ilc.md", "ilc.csv", "metrics.json", "summary.md"} <= set(_tables(cut))


def test_reproduce_writes_the_top_folder(tmp_path, monkeypatch):
    monkeypatch.setattr(runner, "shipped_config", lambda name, budget: tiny(name, output={"figures": False}))
    top = tmp_path / "all"
    res = reproduce(top, ["table1", "ilc"])
    m = read_manifest(top)
    assert (m["experiment"], m["experiments"], m["status"], m["budget"]) == (
        "reproduce",
        ["table1", "ilc"],
        "complete",
        "quick",
    )
    for key in CONTRACT:
        assert key in m
    for key in ("load_average_at_start", "load_average"):
        assert len(m[key]) == 3 and min(m[key]) >= 0.0
    for name in m["experiments"]:
        assert read_manifest(top / name)["status"] == "complete"
    summary = (top / "summary.md").read_text()
    assert summary.startswith("# armtune reproduce: paper vs ours")
    assert "Table 1 under the paper's penalty" in summary and "Iterative learning (eq. 17)" in summary
    assert [o.name for o in res.outcomes] == ["table1", "ilc"]
    with pytest.raises(ConfigError, match=r"all/table1 already holds"):
        reproduce(top, ["table1"])
    again = reproduce(top, ["ilc", "table1"], resume=True)
    assert {o.status for o in again.outcomes} == {"skipped"}
    with pytest.raises(ConfigError, match=r"unknown experiment 'fig99'"):
        reproduce(top, ["fig99"])


def test_reproduce_resolves_names_at_the_budget_without_simulating(tmp_path, monkeypatch):
    seen = {}

    def fake(top, keys, cfgs, budget, *args):
        seen.update(
            keys=keys, ids=[c.experiment for c in cfgs], budgets=[c.budget for c in cfgs], budget=budget
        )

    monkeypatch.setattr(runner, "_reproduce", fake)
    reproduce(tmp_path / "std", ["tuners", "ablation", "tuners-v2"], budget="standard")
    assert seen == {
        "keys": ["tuners-v2", "ablation"],
        "ids": ["tuners-v2", "ablation-v1"],
        "budgets": ["standard", "standard"],
        "budget": "standard",
    }
    reproduce(tmp_path / "std", ["tuners-v1"], budget="standard")
    assert (seen["keys"], seen["ids"]) == (["tuners"], ["tuners-v1"])
    reproduce(tmp_path / "quick", ["tuners"])
    assert (seen["keys"], seen["ids"], seen["budget"]) == (["tuners"], ["tuners-v1"], "quick")
    reproduce(tmp_path / "every", budget="standard")
    assert seen["keys"] == list(runner.experiment_names())
