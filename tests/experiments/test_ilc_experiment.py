"""The ILC experiment: per-joint learning converges on the circle, the paper's shared pair does not."""

from __future__ import annotations

import json

import pytest

from armtune.config_files import validate
from armtune.errors import ConfigError
from armtune.experiments.ilc import ILCConfig, run_ilc


def test_ilc_experiment_verdicts_and_files(tmp_path):
    res = run_ilc(tmp_path, ILCConfig().override({"learning": {"trials": 6}}))
    v = res.verdicts()
    assert v["per-joint gains"]["iae_monotone"] and v["per-joint gains"]["V_monotone"]
    assert v["per-joint gains"]["below_10_percent"]
    assert res.learned.relative("iae")[-1] < 0.01
    assert not v["shared scalar pair"]["below_10_percent"]
    data = json.loads((tmp_path / "metrics.json").read_text())
    assert data["iae"] == pytest.approx(res.learned.iae.tolist(), rel=1e-15)
    assert (tmp_path / "ilc_trials.png").stat().st_size > 5000
    assert "| 6 |" in (tmp_path / "ilc.md").read_text()


def test_ilc_config_errors_name_the_field():
    for key, value in (("trials", 1), ("initial", "random"), ("q_cutoff", 0.0)):
        with pytest.raises(ConfigError, match=rf"^config api: learning\.{key} = "):
            validate(ILCConfig, {"learning": {key: value}}, "api", None)
