"""Helpers of the campaign tests: task functions (module level, so worker processes can import or
unpickle them) and a quick Table 1 campaign (2 algorithms x 2 problems x 2 handlings x 3 runs = 24
tasks of ~0.1 s) whose table files must not depend on the executor."""

from __future__ import annotations

import sys
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from armtune.campaign import Seed, task_rng

QUICK_TOML = """\
experiment = "table1-v3"
budget = "campaign-test"

[benchmark]
runs = 3
evals = 20000
seed = 7
algorithms = ["idbo", "dbo"]
problems = ["three-bar-truss", "pressure-vessel"]
handling = ["deb", "paper-penalty"]

[output]
figures = false
svg = false

[execution]
workers = 1
"""
N_TASKS = 24
#: The files whose bytes must not depend on the executor (timings.csv and the manifest hold wall times).
TABLES = ("table1.csv", "runs.csv", "tests.json", "table1.md", "config.json", "summary.md")


def run_command(config: Path, out: Path) -> list[str]:
    """``armtune run config --out out -q --no-report`` as a subprocess command line."""
    return [sys.executable, "-m", "armtune.cli", "run", str(config), "--out", str(out), "-q", "--no-report"]


def tables(folder: Path) -> dict[str, bytes]:
    """The bytes of every table file of a Table 1 results folder."""
    return {name: (Path(folder) / name).read_bytes() for name in TABLES}


def draws(config: Mapping[str, Any], seed: Seed) -> dict[str, Any]:
    """Mean and first draws of ``n`` standard normals from the task's generator; raises where told."""
    if config.get("fail"):
        raise ValueError(f"refusing n = {config['n']}\nas told")
    time.sleep(config.get("sleep", 0.0))
    x = task_rng(seed).standard_normal(config["n"])
    return {"mean": np.mean(x), "head": x[:3], "n": np.int64(config["n"])}


def not_json(config: Mapping[str, Any], seed: Seed) -> Any:
    """A result JSON cannot hold."""
    return {"value": object()}


def after_partner(config: Mapping[str, Any], seed: Seed) -> dict[str, Any]:
    """Task ``k`` of a pair ``(2m, 2m + 1)``: the even one waits until the odd one has finished, so
    two workers that start tasks in order finish every pair in reverse order (``1, 0, 3, 2, ...``).
    With ``patience`` (seconds) an even task that waits that long goes on (a scheduler that starts two
    even tasks first cannot deadlock); without, it raises after a minute."""
    k, folder = int(config["k"]), Path(config["dir"])
    patience = config.get("patience")
    if k % 2 == 0:
        partner = folder / f"done-{k + 1}"
        deadline = time.monotonic() + (60.0 if patience is None else patience)
        while not partner.exists():
            if time.monotonic() > deadline:
                if patience is not None:
                    break
                raise TimeoutError(f"task {k + 1} never finished")
            time.sleep(0.01)
        time.sleep(0.3)  # so that the driver collects the partner alone first
    out = {"k": k, "x": float(task_rng(seed).standard_normal())}
    (folder / f"done-{k}").write_text("")
    return out
