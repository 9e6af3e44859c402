"""``armtune tune`` with a tuned velocity filter and robust draws: the flag form and the file form."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from typer.testing import CliRunner

from armtune.cli import app

runner = CliRunner()

BASE = ["tune", "--controller", "pd", "--population", "6", "--budget", "18", "--seed", "2"]


def test_the_flag_form_tunes_the_cutoff_and_meets_the_margins_on_every_draw(tmp_path):
    """``--sensing realistic --filter-cutoff 20,150 --robust 2``: the cutoff lies in its bounds and
    every draw's loop (its plant and delay, the tuned filter) meets PM >= 30 deg and GM >= 6 dB by
    python-control's margins (:func:`armtune.analysis.stability.analyse_loop`), not the tuner's.
    (The realistic loop's 2 ms lag leaves 45 deg beyond this budget.)"""
    from armtune.analysis.stability import CASES, LoopParameters, analyse_loop, linearise
    from armtune.control import ComputedTorquePD
    from armtune.sim.scenario import ScenarioConfig
    from armtune.sim.sensing import REALISTIC
    from armtune.tuning.robust import Robustness, RobustScenario

    args = [*BASE, "--sensing", "realistic", "--filter-cutoff", "20,150", "--robust", "2"]
    ran = runner.invoke(
        app, [*args, "--delay-range", "1,2", "--phase-margin-min", "30", "--out", str(tmp_path)]
    )
    assert ran.exit_code == 0, ran.output
    assert "velocity filter cutoff [Hz]" in ran.output and "over 2 draws" in ran.output
    data = json.loads((tmp_path / "tuning.json").read_text())
    f = data["velocity_filter"]
    assert f["tuned"] is True and f["cutoff"]["unit"] == "Hz" and f["cutoff_bounds"]["value"] == [20.0, 150.0]
    assert 20.0 <= f["cutoff"]["value"] <= 150.0 and f["cutoff"]["value"] == data["x"]["f_c"]
    assert data["feasible"] is True
    cfg = ScenarioConfig()
    scenario = cfg.build().with_options(sensing=REALISTIC)
    tuned = scenario.with_options(
        sensing=dataclasses.replace(REALISTIC, velocity_cutoff=f["cutoff"]["value"])
    )
    rob = Robustness(2, 0.1, cfg.disturbance.preset, cfg.disturbance.seed, delay=(1, 2))
    draws = RobustScenario(tuned, rob)
    ctrl = ComputedTorquePD(kp=data["x"]["kp"], kd=data["x"]["kd"])
    delays = set()
    for k in range(2):
        s = draws.sensing[k]
        delays.add(s.delay)
        assert s.velocity_cutoff == f["cutoff"]["value"] and s.velocity_order == 2
        lin = linearise(draws.plants[k], tuned.reference, ctrl, nominal=tuned.nominal)
        loop = LoopParameters.from_sensing(s, tuned.dt)
        for j in range(lin.n):
            for c in range(len(CASES)):
                a = analyse_loop(data["x"]["kp"], data["x"]["kd"], lin.joint(j, c), loop, lin.law)
                assert a.stable
                assert a.phase_margin >= 30.0 - 0.05, (k, j, c, a.phase_margin)
                assert 20 * np.log10(a.gain_margin) >= 6.0 - 0.05, (k, j, c, a.gain_margin)
    assert delays <= {1, 2}


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--filter-cutoff", "20,120"], "the scenario's velocity is 'noisy': add --sensing realistic"),
        (
            ["--sensing", "realistic", "--filter-cutoff", "20"],
            "--filter-cutoff = '20': give two numbers LOW,HIGH",
        ),
        (
            ["--sensing", "realistic", "--filter-cutoff", "50,20"],
            "--filter-cutoff = '50,20': need finite 0 < low",
        ),
        (
            ["--sensing", "realistic", "--filter-cutoff", "20,50", "--noise-weight", "-1"],
            "--noise-weight = -1.0: give a finite value >= 0",
        ),
        (["--noise-weight", "0.1"], "--noise-weight is the cost of a tuned filter: give --filter-cutoff"),
        (["--sensing", "ideal"], "--sensing = 'ideal': must be 'realistic'"),
    ],
)
def test_bad_filter_flags_fail_in_one_line(tmp_path, extra, message):
    ran = runner.invoke(app, [*BASE, *extra, "--out", str(tmp_path)])
    assert ran.exit_code == 2, ran.output
    line = " ".join(ran.output.split())
    assert message in line and "Traceback" not in ran.output


@pytest.mark.slow
def test_the_file_form_prints_the_cutoff_and_refuses_the_filter_flags(tmp_path):
    from tests.results.conftest import vendor_file

    extra = (
        '[simulation.sensing]\nvelocity = "difference"\nvelocity_cutoff = 40.0\nvelocity_order = 2\n\n'
        "[robust]\ndraws = 2\n\n[filter]\ncutoff_bounds = [20.0, 120.0]\n\n"
    )
    path = vendor_file(
        tmp_path, "ur5", 'controller = "pd"\nper_joint = false\npopulation = 4\nbudget = 8\n', extra=extra
    )
    ran = runner.invoke(app, ["tune", str(path), "--out", str(tmp_path / "out")])
    assert ran.exit_code == 0, ran.output
    line = " ".join(ran.output.split())
    gains = json.loads((tmp_path / "out" / "gains.json").read_text())
    assert f"velocity filter: cutoff {gains['velocity_filter']['cutoff']['value']:.4g} Hz (order 2)" in line
    assert "robust: mean over 2 draws" in line and "not used from" in line
    bad = runner.invoke(app, ["tune", str(path), "--filter-cutoff", "1,2", "--out", str(tmp_path / "x")])
    assert bad.exit_code == 2
    assert "--filter-cutoff is set by the file's [filter] section" in " ".join(bad.output.split())
    bad = runner.invoke(app, ["tune", str(path), "--robust", "3", "--out", str(tmp_path / "x")])
    assert "--robust is set by the file's [robust] section" in " ".join(bad.output.split())
    bad = runner.invoke(app, ["tune", str(path), "--phase-margin-min", "50", "--out", str(tmp_path / "x")])
    assert "--phase-margin-min is set by the file's [requirements] section" in " ".join(bad.output.split())
