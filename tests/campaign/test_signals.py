"""SIGTERM stops a run as Ctrl-C does; a second run into a folder a live run holds is refused; a dead
run's lock does not block. Subprocesses of ``armtune run`` on a Table 1 campaign of 64 short tasks."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from armtune.experiments.registry import load_config
from armtune.results.runner import run_config

from .helpers import QUICK_TOML, tables

LONGER = QUICK_TOML.replace("runs = 3", "runs = 8")
N = 64


def _armtune(*args: str) -> list[str]:
    return [sys.executable, "-m", "armtune.cli", *args]


def _start(config: Path, out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        _armtune("run", str(config), "--out", str(out), "--no-report", *extra),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=dict(os.environ, PYTHONUNBUFFERED="1"),
    )


def _wait_for_tasks(proc: subprocess.Popen, out: Path, at_least: int = 2, timeout: float = 300.0) -> int:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        n = len(list((out / "checkpoint" / "tasks").glob("*.json")))
        if n >= at_least:
            return n
        if proc.poll() is not None:
            pytest.fail(f"the run ended before {at_least} checkpoints: {proc.communicate()}")
        time.sleep(0.02)
    proc.kill()
    pytest.fail("no checkpoints within the timeout")


def _checkpoints_valid(out: Path) -> int:
    files = list((out / "checkpoint" / "tasks").glob("*.json"))
    for f in files:
        assert len(json.loads(f.read_text())["sha256"]) == 64
    assert not list((out / "checkpoint" / "tasks").glob(".*.tmp"))
    return len(files)


@pytest.fixture(scope="module")
def longer(tmp_path_factory):
    folder = tmp_path_factory.mktemp("signals")
    config = folder / "longer.toml"
    config.write_text(LONGER)
    run_config(load_config(config), folder / "reference")
    return config, tables(folder / "reference")


def _resume(config: Path, out: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        _armtune("run", str(config), "--out", str(out), "--no-report", "--resume"),
        capture_output=True,
        text=True,
        timeout=600,
    )


@pytest.mark.slow
def test_sigterm_stops_like_ctrl_c_and_resumes_to_the_same_tables(longer, tmp_path):
    config, reference = longer
    out = tmp_path / "out"
    proc = _start(config, out)
    _wait_for_tasks(proc, out)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert last.startswith(f"terminated; the finished work is saved in {out}. Resume with: armtune run ")
    assert json.loads((out / "manifest.json").read_text())["status"] == "interrupted"
    assert 0 < _checkpoints_valid(out) < N
    assert not (out / ".armtune.lock").exists()  # released on the way out
    again = _resume(config, out)
    assert again.returncode == 0, again.stderr
    assert "took over the lock" not in again.stderr
    assert tables(out) == reference


@pytest.mark.slow
def test_second_run_into_a_live_runs_folder_is_refused_and_a_dead_runs_lock_is_not(longer, tmp_path):
    config, reference = longer
    out = tmp_path / "out"
    first = _start(config, out)
    try:
        _wait_for_tasks(first, out)
        second = _resume(config, out)
        assert second.returncode == 2, second.stderr
        lines = second.stderr.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in second.stderr, second.stderr
        assert lines[0] == (
            f"error: {out} is in use by another armtune run (pid {first.pid} on {socket.gethostname()}, "
            f"started {json.loads((out / '.armtune.lock').read_text())['started']}); wait for it to end "
            "or choose another --out"
        )
        first.send_signal(signal.SIGKILL)
        first.communicate(timeout=60)
    finally:
        first.kill()
    assert (out / ".armtune.lock").is_file()  # kill -9 leaves it behind
    _checkpoints_valid(out)
    third = _resume(config, out)
    assert third.returncode == 0, third.stderr
    assert f"took over the lock of an earlier run that is gone (pid {first.pid} on " in third.stderr
    assert tables(out) == reference
    assert not (out / ".armtune.lock").exists()
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "complete" and ".armtune.lock" not in manifest["files"]
    assert manifest["stale_lock"]["pid"] == first.pid
