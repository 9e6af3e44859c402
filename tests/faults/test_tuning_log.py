"""A damaged tuning log (truncated, edited, of another scenario) is refused by name, never trusted."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from armtune.control import ComputedTorquePD
from armtune.errors import ResultsError
from armtune.sim.scenario import ScenarioConfig
from armtune.tuning import GainSpace, tune

MOTION = {"kind": "sinusoid", "duration": 0.2, "amplitude": 0.05, "frequency": 1.0}


def _tune(scenario, path, resume=False):
    return tune(
        scenario,
        GainSpace(ComputedTorquePD()),
        rng=np.random.default_rng(4),
        population=4,
        iterations=2,
        seed=4,
        checkpoint=path,
        resume=resume,
    )


@pytest.fixture(scope="module")
def scenario():
    return ScenarioConfig.model_validate({"motion": MOTION, "disturbance": {"preset": "none"}}).build()


@pytest.fixture(scope="module")
def intact_log(scenario, tmp_path_factory):
    path = tmp_path_factory.mktemp("intact") / "tuning.json"
    first = _tune(scenario, path)
    assert _tune(scenario, path, resume=True).cost == first.cost  # an intact log resumes
    return path


@pytest.fixture
def log(intact_log, tmp_path):
    """A copy of the intact log for a test to damage."""
    path = tmp_path / "tuning.json"
    shutil.copyfile(intact_log, path)
    return path


def _refused(scenario, path, match):
    with pytest.raises(ResultsError, match=match) as info:
        _tune(scenario, path, resume=True)
    msg = str(info.value)
    assert "\n" not in msg and str(path) in msg and "start afresh" in msg


@pytest.mark.parametrize("keep", [0.0, 0.3, 0.97])
def test_truncated_log_is_named(scenario, log, keep):
    text = log.read_text()
    log.write_text(text[: int(keep * len(text))])
    _refused(scenario, log, "is unreadable")


def test_a_changed_cost_or_count_is_refused(scenario, log):
    data = json.loads(log.read_text())
    key = next(iter(data["costs"]))
    data["costs"][key] = repr(float(data["costs"][key]) * (1 + 1e-15))
    log.write_text(json.dumps(data))
    _refused(scenario, log, "does not match its checksum")
    data = json.loads(log.read_text())
    del data["sha256"]
    log.write_text(json.dumps(data))
    _refused(scenario, log, "has no checksum")


def test_a_log_of_another_scenario_is_refused_naming_the_part(log, tmp_path):
    other = ScenarioConfig.model_validate(
        {"motion": MOTION, "disturbance": {"preset": "none"}, "plant": {"viscous": 0.9}}
    ).build()
    _refused(other, log, r"scenario differs \(plant\)")
