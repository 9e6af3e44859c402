"""The guard on the real console script: a few fuzzed inputs that once broke the one-line promise, run
as a user runs them (a subprocess, its own stderr), and a few mutated configs run at a tiny budget.

In process, ``CliRunner`` sees only what Python writes; a subprocess also sees what C++ libraries write
to the process's stderr (urdfdom's ``Error:`` lines) and stdout (MuJoCo's ``WARNING:`` lines, which it
also appends to ``MUJOCO_LOG.TXT`` in the working folder), and the console script's own exit status.
"""

from __future__ import annotations

import sys

import pytest
import tomli_w
from hypothesis import example, given

from tests.fuzz._mutate import mutated
from tests.fuzz._shared import check_config
from tests.fuzz.test_checkpoints import CONFIG as SMALL_TABLE1
from tests.fuzz.test_checkpoints import TABLES
from tests.fuzz.test_urdfs import TWO_PARENTS, _set
from tests.fuzzing import fuzz_settings, guarded, guarded_subprocess
from tests.robot.test_mjcf_read import FEATURES

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROBOT = check_config(robot="arm.urdf")

CASES = {
    "urdf-nan-origin": ("arm.urdf", _set("xarm6", "origin", "xyz", "0 nan 0")[1], ROBOT),
    "urdf-two-parents": ("arm.urdf", TWO_PARENTS, ROBOT),
    "config-line-break": (None, None, 'experiment = "\\u0085"\n'),
    "mjcf-nan-frictionloss": (
        "arm.xml",
        FEATURES.replace('frictionloss="0.1"', 'frictionloss="nan"'),
        ROBOT.replace(
            'name = "arm.urdf"', 'name = "arm.xml"\ntip_link = "flange"\nlocked = {j3 = 0.3, slide = 0.02}'
        ),
    ),
    "config-huge-duration": (
        None,
        None,
        ROBOT.replace("duration = 1.0", "duration = 1e15").replace('name = "arm.urdf"', 'name = "xarm6"'),
    ),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_console_script_one_line(tmp_path, case):
    extra, text, config = CASES[case]
    if extra:
        (tmp_path / extra).write_text(text, encoding="utf-8")
    path = tmp_path / "case.toml"
    path.write_text(config, encoding="utf-8")
    out = guarded_subprocess(
        ["config", "check", path], names=["case.toml", "arm.urdf", "arm.xml", "motion."], cwd=tmp_path
    )
    assert out.code == 2
    assert "WARNING" not in out.stdout and not (tmp_path / "MUJOCO_LOG.TXT").exists()  # MuJoCo's own log


#: A task that fails (BKA needs 12 evaluations): the progress callback read its missing result, a
#: TypeError traceback instead of the campaign's one-line error.
BKA_TOO_FEW = (
    SMALL_TABLE1.replace('algorithms = ["pso", "de"]', 'algorithms = ["bka"]')
    .replace("evals = 60", "evals = 10")
    .replace("pop_size = 6", "pop_size = 4")
)


def _size(path) -> int:
    """Optimiser evaluations of a valid Table 1 file (0: not a valid one)."""
    from armtune.errors import ArmtuneError
    from armtune.experiments.registry import load_config

    try:
        b = load_config(path).benchmark
    except (ArmtuneError, AttributeError):
        return 0
    return b.runs * b.evals * len(b.algorithms) * len(b.problems) * len(b.handling)


@fuzz_settings("config", 0.004)
@given(case=mutated(tomllib.loads(SMALL_TABLE1)))
@example(case=(tomllib.loads(BKA_TOO_FEW), ""))
def test_small_table1_mutated_runs(tmp_path_factory, case):
    """Only files of at most twice the small run's evaluations run (a key removed is the paper's
    budget: hours); the others are checked."""
    doc, _ = case
    folder = tmp_path_factory.mktemp("run")
    path = folder / "small.toml"
    path.write_text(tomli_w.dumps(doc), encoding="utf-8")
    if _size(path) > 2 * 2 * 60 * 2:
        guarded(["config", "check", path], names=["small.toml"], fmt="config")
        return
    out = folder / "out"
    written = [out / n for n in TABLES]
    fields = ["small.toml", *(k for t in doc.values() if isinstance(t, dict) for k in t)]
    guarded(["run", path, "--out", out, "--quiet"], names=fields, written=written, fmt="config")
