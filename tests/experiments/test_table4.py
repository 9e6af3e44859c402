"""The Table 4 experiment end to end on a small budget, and its bit-identical resume after a kill."""

from __future__ import annotations

import json

import numpy as np
import pytest

from armtune.config_files import validate
from armtune.control import ComputedTorquePD
from armtune.errors import ConfigError
from armtune.experiments.table4 import PAPER_TABLE4, ROWS, Table4Config, markdown, ordering, run_table4

SMALL = Table4Config().override({"optimizer": {"population": 6, "iterations": 3}, "robustness": {"seeds": 3}})


class Killed(Exception):
    pass


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    return run_table4(tmp_path_factory.mktemp("t4"), SMALL)


def test_table4_writes_tables_and_figures(small_run):
    res = small_run
    out = res.out_dir
    names = ["table4.csv", "table4.md", "robustness.csv", "metrics.json", "series.npz", "config.json"]
    names += ["fig8_reference.png", "fig9_pd_tracking.png", "fig10_rules.png", "fig12_gains.png"]
    names += ["fig11_dbo_fuzzy_pd_tracking.png", "fig13_torque.png", "convergence.png"]
    for name in names:
        assert (out / name).stat().st_size > 100, name
    metrics = json.loads((out / "metrics.json").read_text())
    for row in ROWS:
        total = metrics["paper_scenario"][row]["IAE"]["total"]
        assert total == pytest.approx(sum(metrics["paper_scenario"][row]["IAE"]["joints"]), rel=1e-12)
        assert total == pytest.approx(res.total(row, "IAE"), rel=1e-15)
    md = markdown(res)
    for row in ROWS:
        assert str(PAPER_TABLE4[row]["IAE"]) in md
    series = np.load(out / "series.npz")
    np.testing.assert_array_equal(series["PD_q"], res.paper_run["PD"].q[0])
    assert res.tuning.optimizer.n_evals == 6 * 4


def test_table4_controllers_share_the_scenario_and_the_scheduler(small_run):
    res = small_run
    fz, tuned = res.controllers["fuzzy-PD"], res.controllers["DBO-fuzzy-PD"]
    assert fz.rules is tuned.rules or fz.rules == tuned.rules
    np.testing.assert_array_equal(fz.scheduling(6).e_max, tuned.scheduling(6).e_max)
    assert fz.kp == SMALL.controller.kp and fz.kd == SMALL.controller.kd
    assert 0.0 <= tuned.kp <= 200.0 and 0.0 <= tuned.kd <= 200.0
    np.testing.assert_array_equal(
        res.paper_run["PD"].disturbance.wrench, res.paper_run["DBO-fuzzy-PD"].disturbance.wrench
    )
    # the tuned controller is at least as good as the starting scheduler on the tuning cost
    assert res.total("DBO-fuzzy-PD", "IAE_sum") <= res.total("fuzzy-PD", "IAE_sum")
    assert set(ordering(res)) >= {"IAE, paper scenario: DBO-fuzzy-PD < fuzzy-PD < PD"}
    assert res.robustness["PD"]["IAE"].shape == (3,)


@pytest.mark.slow
def test_killed_table4_resumes_bit_identical(small_run, tmp_path):
    def kill(p):
        if p.stage == "tuning" and p.iteration == 2:
            raise Killed

    with pytest.raises(Killed):
        run_table4(tmp_path, SMALL, progress=kill)
    assert (tmp_path / "checkpoint" / "tuning.json").is_file()
    resumed = run_table4(tmp_path, SMALL, resume=True)
    np.testing.assert_array_equal(resumed.tuning.x, small_run.tuning.x)
    assert (tmp_path / "table4.csv").read_text() == (small_run.out_dir / "table4.csv").read_text()
    assert (tmp_path / "robustness.csv").read_text() == (small_run.out_dir / "robustness.csv").read_text()
    for name in ("table4.md", "tuning.json"):
        assert (tmp_path / name).read_bytes() == (small_run.out_dir / name).read_bytes(), name
    assert resumed.tuning.simulations_here < small_run.tuning.simulations == resumed.tuning.simulations


def test_bad_config_names_the_field():
    for data, field in (
        ({"controller": {"law": "serial"}}, "controller.law"),
        ({"optimizer": {"population": 0}}, "optimizer.population"),
        ({"plant": {"coulomb": -1.0}}, "plant.coulomb"),
    ):
        with pytest.raises(ConfigError, match=rf"^config api: {field} = "):
            validate(Table4Config, data, "api", None)


def test_table4_flange_errors_and_animation(small_run):
    import csv

    from PIL import Image

    from armtune.analysis.metrics import cartesian_metrics

    res, out = small_run, small_run.out_dir
    nominal = res.scenario.nominal
    with open(out / "table4.csv", encoding="utf-8") as fh:
        rows = [r for r in csv.DictReader(fh) if r["joint"] == "flange"]
    assert len(rows) == 3 * 4
    for r in rows:
        run = res.paper_run[r["controller"]]
        want = cartesian_metrics(nominal, run.q[0], run.q_ref)
        assert float(r["value"]) == pytest.approx(want[r["metric"].rsplit("_", 1)[0]], rel=1e-12)
    assert "| DBO-fuzzy-PD | " in (out / "table4.md").read_text().split("Flange (Cartesian) tracking")[1]
    with Image.open(out / "animation.gif") as im:
        assert im.n_frames == 150 and im.size == (480, 480)
    assert (out / "view3d.json").is_file()


def test_coarse_step_under_warn_runs_and_every_table_says_so(tmp_path):
    from armtune.results.summary import table4_summary

    cfg = Table4Config().override(
        {
            "simulation": {"dt": 0.01, "step_check": "warn"},
            "optimizer": {"population": 4, "iterations": 1},
            "robustness": {"seeds": 0},
        }
    )
    with pytest.warns(UserWarning, match="dt = 0.01 s does not resolve"):
        res = run_table4(tmp_path, cfg, figures=False)
    assert all(run.extra["step_check"]["ok"] is False for run in res.paper_run.values())
    md = (tmp_path / "table4.md").read_text()
    assert "**Step check (run anyway, step_check = 'warn'): dt = 0.01 s does not resolve" in md
    notes = table4_summary(res, "custom").tables[0].notes
    assert notes[0].startswith("Step check (run anyway, step_check = 'warn'): dt = 0.01 s")


def test_a_stopped_candidate_is_labelled_with_where_it_stopped():
    from armtune.experiments.table4 import outcome

    scn = Table4Config().build().with_options(error_bound=1e-3)
    res = scn.simulate([ComputedTorquePD(kp=100.0, kd=20.0), ComputedTorquePD(kp=200.0, kd=200.0)])
    assert res.status[0] == "error_bound"
    t_stop = res.t[res.fail_step[0]]
    assert 0.0 < t_stop < 10.0
    assert outcome(res, 0) == f"error bound at t = {t_stop:.3g} s"
