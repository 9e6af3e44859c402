"""Table 4 v2: registered beside v1, the tool offset's lever (closed form), the equivalent PD, the edge
flag, and a tiny end-to-end run whose rows are re-simulated independently."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from armtune.control import ComputedTorquePD
from armtune.disturbances import tool_offset_wrench
from armtune.errors import DisturbanceError
from armtune.experiments.registry import experiment_names, get_experiment, shipped_config
from armtune.experiments.table4_v2 import Table4V2Config, bound_distance, run_table4_v2
from armtune.sim.scenario import ScenarioConfig
from armtune.sim.sensing import Sensing
from armtune.tuning.recipes import equivalent_pd

MOTION = {"kind": "sinusoid", "duration": 1.0, "amplitude": 0.2, "frequency": 0.5}


def test_v2_is_registered_beside_v1():
    assert get_experiment("table4").id == "table4-v1"
    assert get_experiment("table4-v1").id == "table4-v1"
    v2 = get_experiment("table4-v2")
    assert v2.id == "table4-v2" and v2.slug == "table4-v2" and "table4-v2" in experiment_names()
    assert shipped_config("table4", "full").experiment == "table4-v1"
    quick, full = shipped_config("table4-v2", "quick"), shipped_config("table4-v2", "full")
    assert isinstance(full, Table4V2Config) and full == Table4V2Config(budget="full")
    assert quick.optimizer.population < full.optimizer.population
    assert quick.landscape.kp_points * quick.landscape.kd_points < 60
    assert full.build().options.sensing == Sensing("difference", 40.0, 2, 2, 2e-3)
    assert full.optimizer.name == "idbo-classical-gps"


def test_tool_offset_is_the_lever_of_the_force():
    """M = (R r) x F about the flange: a 2 N force along y at 2 cm along x turns about z by 0.04 N m."""
    w = np.zeros((3, 6))
    w[:, 1] = 2.0
    R = np.repeat(np.eye(3)[None], 3, axis=0)
    out = tool_offset_wrench(w, R, [0.02, 0.0, 0.0])
    np.testing.assert_allclose(out[:, 5], 0.04, rtol=1e-15)
    np.testing.assert_array_equal(out[:, :5], w[:, :5])
    turned = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # flange x along world y
    out = tool_offset_wrench(w, np.repeat(turned[None], 3, axis=0), [0.02, 0.0, 0.0])
    np.testing.assert_allclose(out[:, 3:], 0.0, atol=1e-17)  # lever parallel to the force: no moment
    assert tool_offset_wrench(w, R, [0.0, 0.0, 0.0]) is w
    with pytest.raises(DisturbanceError, match="rotations must be finite, shape"):
        tool_offset_wrench(w, R[:2], [0.02, 0.0, 0.0])


def test_tool_offset_off_changes_nothing_and_on_turns_joint_6():
    base = {"motion": MOTION, "robot": {"armature": 0.0}, "plant": {"viscous": 0.0, "coulomb": 0.0}}
    off = ScenarioConfig.model_validate(base).build()
    same = ScenarioConfig.model_validate(base | {"disturbance": {"tool_offset": [0.0, 0.0, 0.0]}}).build()
    assert off.fingerprint == same.fingerprint
    on = ScenarioConfig.model_validate(base | {"disturbance": {"tool_offset": [0.02, 0.0, 0.0]}}).build()
    np.testing.assert_array_equal(on.disturbance.wrench[..., :3], off.disturbance.wrench[..., :3])
    assert on.identity()["parts"]["disturbance"] != off.identity()["parts"]["disturbance"]
    pd = [ComputedTorquePD(kp=100.0, kd=20.0)]
    e_off = off.simulate(pd).metric("IAE", total=False)[0]
    e_on = on.simulate(pd).metric("IAE", total=False)[0]
    assert e_on[5] > 5 * e_off[5] and e_on[5] / e_on.sum() > 0.5


def test_bound_distance_and_equivalent_pd():
    box = ((0.0, 8000.0), (0.0, 250.0))
    np.testing.assert_allclose(bound_distance([4000.0, 25.0], box), [0.5, 0.1])
    np.testing.assert_allclose(bound_distance([7960.0, 0.0], box), [0.005, 0.0])


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    cfg = Table4V2Config.model_validate(
        {
            "motion": MOTION,
            "optimizer": {"population": 4, "iterations": 1, "kp_bounds": [0.0, 2000.0]},
            "landscape": {"kp_points": 3, "kd_points": 3, "region_points": 9},
            "robustness": {"seeds": 0},
            "paper_plant": {"enabled": True},
        },
        strict=False,
    )
    out = tmp_path_factory.mktemp("t4v2")
    return run_table4_v2(out, cfg, figures=True, extra_formats=())


def test_tiny_run_rows_are_what_they_say(tiny):
    res = tiny
    sc = res.scenario
    assert sc.options.sensing == Sensing("difference", 40.0, 2, 2, 2e-3)
    fuzzy_run = res.runs["fuzzy-PD"]
    n = sc.reference.n
    g = fuzzy_run.gains[0]
    eq = res.controllers["equivalent PD"]
    kp, kd = eq.gains(n)
    np.testing.assert_allclose(kp, 100.0 * g[:, 2 * n : 3 * n].mean(axis=0), rtol=1e-14)
    np.testing.assert_allclose(kd, 20.0 * g[:, 3 * n : 4 * n].mean(axis=0), rtol=1e-14)
    again = sc.simulate([eq, res.controllers["best fixed PD"]])
    np.testing.assert_array_equal(again.metric("IAE")[0], res.runs["equivalent PD"].metric("IAE")[0])
    np.testing.assert_array_equal(again.metric("IAE")[1], res.runs["best fixed PD"].metric("IAE")[0])
    x = res.tuned_gains("best fixed PD")
    assert res.controllers["best fixed PD"].gains(n)[0][0] == pytest.approx(x[0], rel=1e-15)
    fixed = equivalent_pd(ComputedTorquePD(kp=7.0, kd=3.0), res.runs["best fixed PD"])
    np.testing.assert_allclose(fixed.gains(n)[0], 7.0)  # an unscheduled run: factors of 1
    assert set(res.paper_plant) == {"PD", "fuzzy-PD", "PD (paper's gains)", "fuzzy-PD (paper's gains)"}
    for name in ("table4_v2.md", "table4_v2.csv", "landscape_pd.png", "landscape_fuzzy.png", "margins.png"):
        assert (res.out_dir / name).is_file(), name


def test_summary_flags_and_tables(tiny):
    from armtune.experiments.table4_v2 import edge_flags
    from armtune.results.summary import Summary, table4_v2_summary

    s = table4_v2_summary(tiny, "custom")
    assert Summary.from_dict(s.to_dict()) == s
    assert [t.title.split(":")[0] for t in s.tables] == ["Table 4 v2", "The paper's plant explained"]
    edges = edge_flags(tiny)
    for row, e in edges.items():
        d = bound_distance([e["kp"], e["kd"]], tiny.config.optimizer.box)
        assert e["on_edge"] == bool(np.any(d < 0.01)) and e["inside"] == bool(np.all(d >= 0.02))
        flagged = any("EDGE FLAG" in note for note in s.tables[0].notes)
        assert flagged == any(v["on_edge"] for v in edges.values()), row
    # not the paper's motion: our paper-plant rows, without the paper's own rows and columns
    paper_rows = [r[0] for r in s.tables[1].rows]
    assert "PD (paper's gains)" in paper_rows and "paper: PD" not in paper_rows
    assert "IAE paper" not in s.tables[0].columns and "IAE" in s.tables[0].columns
    # the same numbers on the paper's scenario sections: the paper's rows and column beside ours
    shipped = shipped_config("table4", "full")
    sections = {k: getattr(shipped, k) for k in ("robot", "motion", "disturbance")}
    on_paper = dataclasses.replace(tiny, config=tiny.config.model_copy(update=sections))
    sp = table4_v2_summary(on_paper, "custom")
    assert "paper: PD" in [r[0] for r in sp.tables[1].rows] and "IAE paper" in sp.tables[0].columns
    assert sp.tables[0].title == "Table 4 v2: the realistic loop, totals over the six joints"


def test_cli_stability_writes_region_and_margins(tiny, tmp_path):
    from typer.testing import CliRunner

    from armtune.analysis.stability import LoopParameters, analyse, linearise
    from armtune.cli import app
    from armtune.experiments.registry import to_toml

    path = tmp_path / "t4v2.toml"
    path.write_text(to_toml(tiny.config))
    out = tmp_path / "stab"
    res = CliRunner().invoke(app, ["stability", str(path), "--out", str(out), "--points", "9", "--kd", "60"])
    assert res.exit_code == 0, res.output
    for name in (
        "stability_region.png",
        "stability_margins.png",
        "stability_region.csv",
        "stability_margins.csv",
    ):
        assert (out / name).is_file(), name
    sc = tiny.scenario
    lin = linearise(sc.plants[0], sc.reference, ComputedTorquePD(kp=100.0, kd=60.0), nominal=sc.nominal)
    report = analyse(lin, LoopParameters.from_sensing(sc.options.sensing, sc.dt))
    assert f"stable at Kp = 100, Kd = 60: {report.stable}" in res.output
    bad = CliRunner().invoke(app, ["stability", str(path), "--points", "2"])
    assert bad.exit_code == 2 and "--points = 2: must be 5 to 401" in bad.output
