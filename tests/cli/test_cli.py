"""The console script: --help, --version, info."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from armtune import __version__
from armtune.cli import app

runner = CliRunner()


def test_version():
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert result.stdout.strip() == f"armtune {__version__}"


def test_help_lists_commands():
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0
    assert "info" in result.stdout


def test_info_prints_robot_and_backends():
    result = runner.invoke(app, ["info"])
    assert result.exit_code == 0, result.stdout
    assert "xArm6" in result.stdout
    assert "(0.2070, 0.0000, 0.1120)" in result.stdout
    for name in ("pin", "numba", "mujoco", "numpy"):
        assert name in result.stdout


def test_demo_writes_a_tracking_plot_and_metrics(tmp_path):
    import json

    result = runner.invoke(app, ["demo", "--out", str(tmp_path), "--seed", "3"])
    assert result.exit_code == 0, result.stdout
    plot = tmp_path / "tracking.png"
    assert plot.stat().st_size > 10_000
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["status"] == "ok"
    iae = sum(j["IAE"] for j in metrics["joints"].values())
    assert 0.0 < iae < 5.0


def test_demo_bad_preset_is_one_line_and_status_2(tmp_path):
    result = runner.invoke(app, ["demo", "--out", str(tmp_path), "--disturbance", "hurricane"])
    assert result.exit_code == 2
    assert "unknown disturbance preset" in result.output
    assert "Traceback" not in result.output


def test_simulate_command_writes_metrics(tmp_path):
    import json

    result = runner.invoke(
        app,
        [
            "simulate",
            "--controller",
            "cascade",
            "--kp",
            "120.28",
            "--kd",
            "157.92",
            "--out",
            str(tmp_path),
            "--json",
        ],
    )
    assert result.exit_code == 0, result.output
    data = json.loads((tmp_path / "metrics.json").read_text())
    assert data["status"] == "ok"
    # independent of the kernel's running sums: the same scenario re-run here, errors summed in NumPy
    from armtune.control import CascadePD
    from armtune.sim.scenario import ScenarioConfig

    cfg = ScenarioConfig.model_validate(
        {"robot": {"name": "xarm6", "armature": 0.05}, "plant": {"viscous": 1.0, "coulomb": 1.0}}
    )
    run = cfg.build().simulate([CascadePD(kp=120.28, kd=157.92)], record=True)
    e = np.abs(run.q_ref - run.q[0])
    dt = run.t[1] - run.t[0]
    iae = dt * (e.sum(axis=0) - 0.5 * (e[0] + e[-1]))
    np.testing.assert_allclose(data["joints"]["IAE_sum"], e.sum(axis=0), rtol=1e-9)
    np.testing.assert_allclose(data["joints"]["ISE_sum"], (e**2).sum(axis=0), rtol=1e-9)
    np.testing.assert_allclose(data["joints"]["IAE"], iae, rtol=1e-9)
    np.testing.assert_allclose(data["joints"]["max_abs_error"], e.max(axis=0), rtol=1e-12)
    assert data["totals"]["IAE"] == pytest.approx(iae.sum(), rel=1e-9)
    assert data["totals"]["max_abs_error"] == pytest.approx(e.max(), rel=1e-12)
    assert 0.0 < data["totals"]["IAE"] < 1.0
    assert (tmp_path / "tracking.png").stat().st_size > 10_000


def test_tune_command_and_bad_controller(tmp_path):
    import json

    result = runner.invoke(
        app, ["tune", "--controller", "pd", "--budget", "20", "--population", "5", "--out", str(tmp_path)]
    )
    assert result.exit_code == 0, result.output
    data = json.loads((tmp_path / "tuning.json").read_text())
    assert data["evaluations"] <= 20 and set(data["x"]) == {"kp", "kd"}
    assert (tmp_path / "convergence.png").is_file()
    bad = runner.invoke(app, ["simulate", "--controller", "lqr", "--out", str(tmp_path)])
    assert bad.exit_code == 2 and "unknown controller" in bad.output
    bad = runner.invoke(app, ["simulate", "--kp", "fast", "--out", str(tmp_path)])
    assert bad.exit_code == 2 and "--kp" in bad.output


def test_tune_resume_against_another_scenario_or_cost_is_refused(tmp_path):
    base = ["tune", "--controller", "pd", "--budget", "8", "--population", "4", "--out", str(tmp_path)]
    first = runner.invoke(app, base)
    assert first.exit_code == 0, first.output
    assert "requirements: PM >= 45 deg, GM >= 6 dB" in first.output
    assert "smallest phase margin [deg]" in first.output and "meets the requirements" in first.output
    assert (tmp_path / "checkpoint.json").is_file()
    ckpt = f"checkpoint {tmp_path / 'checkpoint.json'}: "
    for extra, what in (
        (["--disturbance-seed", "3"], "scenario differs (disturbance seed 0 -> 3)"),
        (["--coulomb", "0"], "scenario differs (plant)"),
        (["--cost", "ISE"], "cost differs (metric 'IAE_sum' -> 'ISE')"),
        (["--optimizer", "gwo"], "optimizer differs (algorithm 'idbo-tuning' -> 'gwo')"),
        (["--no-requirements"], "requirements differs ({'phase_margin_min': 45.0"),
        (["--phase-margin-min", "50"], "requirements differs (phase_margin_min 45.0 -> 50.0)"),
    ):
        res = runner.invoke(app, [*base, "--resume", *extra])
        assert res.exit_code == 2, res.output
        line = " ".join(res.output.split())
        assert ckpt + what in line, line
        assert "Traceback" not in res.output
        if extra == ["--no-requirements"]:
            assert line.startswith("requirements: off (--no-requirements)"), line
    same = runner.invoke(app, [*base, "--resume"])
    assert same.exit_code == 0, same.output


def test_simulate_labels_a_stopped_run_with_where_it_stopped(tmp_path):
    res = runner.invoke(app, ["simulate", "--kp", "5", "--kd", "1", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    assert "status: limit violated at t = 1.15 s" in " ".join(res.output.split())


def test_command_line_defaults_are_the_schemas(monkeypatch):
    # options left out reach the schemas as missing keys: the scenario, the controller gains and the
    # fuzzy settings are the table4 schema's, so changing a schema default changes the CLI's
    from armtune.cli import app
    from armtune.cli import simulate as cli
    from armtune.sim.scenario import ScenarioConfig
    from armtune.tuning.sections import ControllerSection, FuzzySection

    scenario = cli._scenario(None, None, None, None, None, None)
    assert scenario.identity() == ScenarioConfig().build().identity()
    seen = {}
    monkeypatch.setattr(
        cli, "_controller", lambda kind, kp, kd, rules, sc: seen.update(kp=kp, kd=kd, rules=rules)
    )
    monkeypatch.setattr(cli, "_scenario", lambda *a: seen.update(scenario=a) or scenario)
    CliRunner().invoke(app, ["simulate", "--out", "/nonexistent/never"])
    c = ControllerSection()
    assert (seen["kp"], seen["kd"], seen["rules"]) == (c.kp, c.kd, None)
    assert seen["scenario"] == (None,) * 6
    # the values the CLI hard-coded before, so its numbers did not change
    fz = FuzzySection()
    assert (fz.rules, fz.scaling_quantile, fz.alpha, c.kp, c.kd) == ("critical", 0.9, 0.05, 100.0, 20.0)
