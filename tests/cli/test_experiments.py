"""armtune reproduce / run / config: malformed configs, JSON output, kill-and-resume and Ctrl-C."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from armtune.cli import app
from armtune.experiments.registry import load_config, shipped_config

from ..helpers import THREE_JOINT_URDF

runner = CliRunner()
URDF_3R = THREE_JOINT_URDF

#: (file text or None for a missing file, text the one-line error must contain)
T4 = 'experiment = "table4"\n'
MALFORMED = {
    "unknown field": (T4 + "[optimizer]\npopulaton = 30\n", "optimizer.populaton = 30: unknown field"),
    "wrong type": (T4 + '[optimizer]\npopulation = "30"\n', 'optimizer.population = "30": must be an'),
    "negative budget": (T4 + "[optimizer]\niterations = -5\n", "optimizer.iterations = -5: must be an"),
    "bad enum": (T4 + '[controller]\nlaw = "serial"\n', "controller.law = \"serial\": must be 'parallel'"),
    "missing file": (None, "missing.toml: no such file"),
    "unparsable": (T4 + "[optimizer\n", "not valid TOML"),
    "impossible bounds": (
        T4 + "[optimizer]\nkp_bounds = [200.0, 10.0]\n",
        "optimizer.kp_bounds = [200.0, 10.0]: must be [lower, upper] with 0 <= lower < upper",
    ),
    "missing URDF": (
        T4 + '[robot]\nname = "arms/nope.urdf"\n',
        'robot.name = "arms/nope.urdf": no such URDF',
    ),
    "unknown experiment": ('experiment = "table9-v1"\n', 'experiment = "table9-v1": unknown experiment'),
    "unreachable pose": (
        T4 + '[robot]\nname = "three.urdf"\n',
        "motion.n_via = 11: no reference motion: waypoint 0 (t = 0 s): inverse kinematics failed",
    ),
    "bad motion": (
        'experiment = "ilc"\n[motion]\nduration = 2.0\n',
        "motion.duration = 2.0, motion.n_via = 11: no reference motion: the reference leaves the velocity",
    ),
    "table1 budget": (
        'experiment = "table1"\n[benchmark]\nevals = 0\n',
        "benchmark.evals = 0: must be an integer >= 10",
    ),
}


@pytest.mark.parametrize("case", list(MALFORMED))
def test_malformed_config_is_one_line_and_status_2(case, tmp_path):
    text, expected = MALFORMED[case]
    path = tmp_path / ("missing.toml" if text is None else "exp.toml")
    if text is not None:
        path.write_text(text)
    (tmp_path / "three.urdf").write_text(URDF_3R)
    result = runner.invoke(app, ["run", str(path), "--out", str(tmp_path / "out"), "-q"])
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: ")
    assert expected in lines[0], lines[0]
    assert "Traceback" not in result.output
    assert result.stdout == ""


#: Files that validate but that a run rejects at its start: ``config check`` rejects them too.
REJECTED_AT_START = {
    "robot cannot do the motion": (
        T4 + '[robot]\nname = "three.urdf"\n',
        "motion.n_via = 11: no reference motion: waypoint 0 (t = 0 s): inverse kinematics failed",
    ),
    "motion too fast": (
        'experiment = "ilc"\n[motion]\nduration = 2.0\n',
        "motion.duration = 2.0, motion.n_via = 11: no reference motion: the reference leaves the velocity",
    ),
    "dt = 0.1": (
        T4 + "[simulation]\ndt = 0.1\n",
        "simulation.dt = 0.1 s does not resolve the fastest mode of the closed loop: joint 6",
    ),
    "dt = 0.01": (T4 + "[simulation]\ndt = 0.01\n", "use dt <= 0.00164 s, or step_check = 'warn'"),
    "ilc dt = 0.01": ('experiment = "ilc"\n[simulation]\ndt = 0.01\n', "simulation.dt = 0.01 s does not"),
    "old motion.dt": (
        'experiment = "ilc"\n[motion]\ndt = 0.001\n',
        "motion.dt = 0.001: moved to [simulation] dt",
    ),
}


@pytest.mark.parametrize("case", list(REJECTED_AT_START))
def test_config_check_rejects_what_run_rejects_with_the_same_line(case, tmp_path):
    text, expected = REJECTED_AT_START[case]
    path = tmp_path / "exp.toml"
    path.write_text(text)
    (tmp_path / "three.urdf").write_text(URDF_3R)
    out = []
    for args in (["config", "check", str(path)], ["run", str(path), "--out", str(tmp_path / "out"), "-q"]):
        result = runner.invoke(app, args)
        assert result.exit_code == 2, result.output
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: ") and expected in lines[0], lines
        out.append(lines[0])
    assert out[0] == out[1]
    assert not (tmp_path / "out").exists()


def test_debug_shows_the_traceback(tmp_path):
    path = tmp_path / "exp.toml"
    path.write_text('experiment = "table4"\n[optimizer]\npopulation = 0\n')
    result = runner.invoke(app, ["--debug", "run", str(path)])
    assert result.exit_code != 0
    assert "ConfigError" in repr(result.exception)


def test_config_show_prints_a_file_that_runs(tmp_path):
    result = runner.invoke(app, ["config", "show", "table4", "--full"])
    assert result.exit_code == 0, result.output
    path = tmp_path / "mine.toml"
    path.write_text(result.stdout)
    assert load_config(path) == shipped_config("table4", "full")
    check = runner.invoke(app, ["config", "check", str(path)])
    assert check.exit_code == 0 and "a valid table4-v1 config" in check.stdout
    assert runner.invoke(app, ["config", "show", "fig99"]).exit_code == 2
    listing = runner.invoke(app, ["config", "list"])
    assert listing.exit_code == 0 and "ilc-v1" in listing.stdout


def test_run_json_is_machine_readable(tmp_path):
    path = tmp_path / "t1.toml"
    path.write_text(
        'experiment = "table1"\n[benchmark]\nruns = 2\nevals = 200\nalgorithms = ["idbo", "gwo"]\n'
        'problems = ["pressure-vessel"]\nhandling = ["deb"]\n[execution]\nworkers = 1\n'
        "[output]\nfigures = false\n"
    )
    result = runner.invoke(app, ["run", str(path), "--out", str(tmp_path / "o"), "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["status"] == "complete" and data["results"] == str(tmp_path / "o")
    (exp,) = data["experiments"]
    assert exp["id"] == "table1-v3" and exp["summary"]["tables"][0]["columns"][0] == "problem"
    quiet = runner.invoke(app, ["run", str(path), "--out", str(tmp_path / "o"), "--resume", "-q"])
    assert quiet.exit_code == 0
    assert quiet.stdout.splitlines()[0] == f"results: {tmp_path / 'o'}"


# --- killed and interrupted runs (subprocesses) -----------------------------------------------
SMALL_TABLE4 = """experiment = "table4"
budget = "test"
[optimizer]
population = 6
iterations = 15
[robustness]
seeds = 2
[output]
figures = false
"""


def _armtune(*args: str) -> list[str]:
    return [sys.executable, "-m", "armtune.cli", *args]


def _terminal_sigint() -> None:
    """A terminal's Ctrl-C disposition in the child, whatever the test runner's process inherited (an
    ignored SIGINT is inherited across exec, and Python then installs no KeyboardInterrupt handler)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(config: Path, out: Path, *extra: str) -> subprocess.Popen:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen(
        _armtune("run", str(config), "--out", str(out), "--no-report", *extra),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        preexec_fn=_terminal_sigint,
    )


def _wait_for_checkpoint(proc: subprocess.Popen, path: Path, timeout: float = 120.0) -> int:
    """Poll until the tuning checkpoint holds evaluations; return how many."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if proc.poll() is not None:
            pytest.fail(f"the run ended before its first checkpoint: {proc.communicate()}")
        try:
            n = len(json.loads(path.read_text())["costs"])
        except (OSError, ValueError, KeyError):
            n = 0
        if n:
            return n
        time.sleep(0.01)
    proc.kill()
    pytest.fail("no checkpoint within the timeout")


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    folder = tmp_path_factory.mktemp("table4-ref")
    config = folder / "small.toml"
    config.write_text(SMALL_TABLE4)
    proc = subprocess.run(
        _armtune("run", str(config), "--out", str(folder / "out"), "-q", "--no-report"),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    return config, folder / "out"


def _same_tables(a: Path, b: Path) -> None:
    for name in ("table4.csv", "robustness.csv"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def test_killed_run_resumes_to_the_same_tables(uninterrupted, tmp_path):
    config, reference = uninterrupted
    out = tmp_path / "out"
    proc = _start(config, out, "-q")
    n = _wait_for_checkpoint(proc, out / "checkpoint" / "tuning.json")
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    final = len(json.loads((reference / "checkpoint" / "tuning.json").read_text())["costs"])
    assert 0 < n < final
    assert not (out / "table4.csv").exists()
    assert json.loads((out / "manifest.json").read_text())["status"] == "running"
    again = subprocess.run(
        _armtune("run", str(config), "--out", str(out), "--resume", "-q", "--no-report"),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert again.returncode == 0, again.stderr
    _same_tables(out, reference)
    m = json.loads((out / "manifest.json").read_text())
    assert (m["status"], m["sessions"], m["resumed"]) == ("complete", 2, True)


def test_ctrl_c_saves_says_how_to_resume_and_exits_130(uninterrupted, tmp_path):
    config, reference = uninterrupted
    out = tmp_path / "out"
    proc = _start(config, out)
    _wait_for_checkpoint(proc, out / "checkpoint" / "tuning.json")
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert last.startswith(f"interrupted; the finished work is saved in {out}. Resume with: armtune run ")
    assert last.endswith(f"--out {out} --resume")
    assert json.loads((out / "manifest.json").read_text())["status"] == "interrupted"
    again = subprocess.run(
        _armtune("run", str(config), "--out", str(out), "--resume", "-q", "--no-report"),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert again.returncode == 0, again.stderr
    _same_tables(out, reference)


def test_reproduce_budget_is_one_of_the_shipped_ones(tmp_path):
    out = str(tmp_path / "r")
    bad = runner.invoke(app, ["reproduce", "ilc", "--budget", "huge", "--out", out])
    assert bad.exit_code == 2
    assert "--budget huge: must be one of quick, standard, full" in bad.output
    both = runner.invoke(app, ["reproduce", "ilc", "--budget", "standard", "--full", "--out", out])
    assert both.exit_code == 2
    assert "--full means --budget full" in both.output
    assert not (tmp_path / "r").exists()
    blocked = tmp_path / "a-file"
    blocked.write_text("x")
    named = runner.invoke(app, ["reproduce", "tuners", "--budget", "standard", "--out", str(blocked)])
    assert named.exit_code == 2
    assert "tuners: runs tuners-v2 at the standard budget" in named.output
    assert "is a file; choose another --out" in named.output
    assert blocked.read_text() == "x"
    every = runner.invoke(app, ["reproduce", "--budget", "standard", "--out", str(blocked)])
    assert every.exit_code == 2
    assert "tuners-v1: runs tuners-v1 at the quick budget (no standard budget of its own)" in every.output
    assert "tuners-v2: runs tuners-v2 at the standard budget" in every.output
    shown = runner.invoke(app, ["config", "show", "tuners", "--budget", "standard"])
    assert shown.exit_code == 0
    assert 'budget = "standard"' in shown.output
    assert 'experiment = "tuners-v2"' in shown.output
