"""Fuzzing checkpoints: the files a finished Table 1 run leaves, with one thing broken, resumed.

A small Table 1 run (two algorithms, one problem, two runs each) is made once; each input is its
checkpoint folder with one file changed: a task checkpoint or the run's ``config.json`` cut short,
emptied, replaced by another JSON type, or with one field removed, added, or given another value (a
number changed, NaN, infinite, a string, a table). The task checkpoint layer
(:meth:`armtune.campaign.TaskCheckpoints.load` and the result it holds) must return a result or raise
one line naming the file; a share of the inputs goes through ``armtune run --resume``, which must
finish with tables free of NaN or stop with one line naming the file.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tests.fuzz._mutate import ODD_VALUES, mutated
from tests.fuzzing import fuzz_settings, guarded, guarded_call

CONFIG = """experiment = "table1"

[benchmark]
runs = 2
evals = 60
seed = 5
pop_size = 6
algorithms = ["pso", "de"]
problems = ["three-bar-truss"]
handling = ["deb"]

[output]
figures = false
svg = false

[execution]
workers = 1
"""


#: The tables a Table 1 run writes that hold no NaN (table1.csv leaves the cells without a value to
#: tests/experiments/test_finite_outputs.py).
TABLES = ("runs.csv", "tests.json", "table1.md")


@pytest.fixture(scope="module")
def made(tmp_path_factory) -> dict:
    """The finished run: its config file, folder and every checkpoint file's parsed content."""
    root = tmp_path_factory.mktemp("checkpoints")
    cfg = root / "table1-small.toml"
    cfg.write_text(CONFIG, encoding="utf-8")
    out = root / "base"
    guarded(["run", cfg, "--out", out, "--quiet"], written=[out / n for n in TABLES])
    files = sorted((out / "checkpoint").rglob("*.json"))
    assert len(files) == 5, files
    return {
        "root": root,
        "config": cfg,
        "out": out,
        "files": {f.relative_to(out): f.read_text() for f in files},
    }


def _numbers(value, path=()):
    """Paths of every number inside nested dicts and lists."""
    if isinstance(value, bool):
        return []
    if isinstance(value, (int, float)):
        return [path]
    if isinstance(value, dict):
        return [p for k, v in value.items() for p in _numbers(v, (*path, k))]
    if isinstance(value, list):
        return [p for i, v in enumerate(value) for p in _numbers(v, (*path, i))]
    return []


@st.composite
def broken_json(draw, text: str) -> str:
    """``text`` (a JSON document) with one thing broken."""
    kind = draw(st.sampled_from(["cut", "empty", "type", "number", "number", "number", "key", "key"]))
    if kind == "cut":
        return text[: draw(st.integers(0, len(text) - 1))]
    if kind == "empty":
        return draw(st.sampled_from(["", "\n", "{}", "null", "\x00\x00"]))
    if kind == "type":
        return json.dumps(draw(st.sampled_from([[], "text", 3.5, True, [1, 2]])))
    doc = json.loads(text)
    if kind == "number":
        where = draw(st.sampled_from(_numbers(doc)))
        parent = doc
        for p in where[:-1]:
            parent = parent[p]
        old = parent[where[-1]]
        parent[where[-1]] = draw(
            st.one_of(
                st.sampled_from([float("nan"), float("inf"), -float("inf"), -1, 0, 1e308, -old, old + 1]),
                ODD_VALUES,
            )
        )
        return json.dumps(doc)
    doc, _ = draw(mutated(doc))
    return json.dumps(doc)


@st.composite
def broken_folder(draw, files: dict) -> tuple[Path, str]:
    """(one checkpoint file, its broken text)."""
    rel = draw(st.sampled_from(sorted(files)))
    return rel, draw(broken_json(files[rel]))


def _task_load(folder: Path, rel: Path):
    """What a resume does with one task checkpoint: the header checked, the result decoded."""
    from armtune.campaign.checkpoint import TaskCheckpoints
    from armtune.campaign.grid import decode_record
    from armtune.experiments.registry import load_config
    from armtune.experiments.table1 import tasks
    from armtune.optim import Result

    cfg = load_config(folder.parent / "table1-small.toml")
    task = {t.id: t for t in tasks(cfg.to_config())}[rel.name[: -len(".json")]]
    checkpoints = TaskCheckpoints(folder / "checkpoint" / "tasks")
    found, record = checkpoints.load(task)
    assert found
    return decode_record(record, task, checkpoints.folder, Result.from_dict)


def test_checkpoints_base_run_resumes(made):
    out = made["root"] / "again"
    shutil.copytree(made["out"], out)
    guarded(["run", made["config"], "--out", out, "--resume", "--quiet"], written=[out / n for n in TABLES])
    assert (out / "table1.csv").read_text() == (made["out"] / "table1.csv").read_text()


def _checksummed() -> bool:
    from armtune.campaign.checkpoint import FORMAT

    return not FORMAT.endswith("-1")


#: Without a checksum in the task checkpoint, a number changed to another plausible one (or NaN) cannot
#: be told from the run's own, so the fuzzed folders are only tried where checkpoints carry one.
needs_checksum = pytest.mark.skipif(
    not _checksummed(), reason="task checkpoints carry no checksum: a changed number reads as the run's own"
)


@needs_checksum
@fuzz_settings("checkpoint", 0.95)
@given(data=st.data())
def test_task_checkpoint_broken(made, data):
    tasks = {k: v for k, v in made["files"].items() if k.parts[1] == "tasks"}
    rel, text = data.draw(broken_folder(tasks))
    out = made["root"] / "library"
    if not out.exists():
        shutil.copytree(made["out"], out)
    for k, v in tasks.items():
        (out / k).write_text(v)
    (out / rel).write_text(text)
    result = guarded_call(_task_load, out, rel, names=[rel.name], fmt="checkpoint")
    if result is not None:
        assert np.all(np.isfinite(result.x)) and np.isfinite(result.fitness), f"{rel.name}: trusted a NaN"


@needs_checksum
@fuzz_settings("checkpoint", 0.05)
@given(data=st.data())
def test_checkpoint_broken_run_resume(made, data):
    rel, text = data.draw(broken_folder(made["files"]))
    out = made["root"] / "resume"
    if out.exists():
        shutil.rmtree(out)
    shutil.copytree(made["out"], out)
    (out / rel).write_text(text)
    tables = [out / n for n in TABLES]
    guarded(
        ["run", made["config"], "--out", out, "--resume", "--quiet"],
        names=[rel.name, "checkpoint"],
        written=tables,
        fmt="checkpoint",
    )
