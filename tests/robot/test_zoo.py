"""Every fixed-base serial arm of example-robot-data, loaded as shipped, checked, simulated; the rest refused.

For each arm of :data:`armtune.robot.zoo.ZOO`: M, C qd + G and G of the chain equal raw Pinocchio's
on the whole file (locked joints at their lock values) to 1e-10; ``armtune config check`` passes on
a config naming the file, its base and tip links and the default small sinusoid; the arm follows
that motion for one second in closed loop (the reference engine; the SO-100 on the compiled
kernel too, which equals it). Files that cannot be modelled give one line naming the file and
what to do, exit 2.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from typer.testing import CliRunner

from armtune.cli import app
from armtune.control import ComputedTorquePD
from armtune.errors import ArmtuneError
from armtune.motion import sinusoid
from armtune.motion.kinds import SinusoidMotion
from armtune.robot import bias, gravity, mass_matrix
from armtune.robot.zoo import UNMODELLED, ZOO, robots_dir
from armtune.sim import simulate

from ._vendor import full_state

runner = CliRunner()
_MODELS: dict = {}


def _robot(key: str):
    if key not in _MODELS:
        _MODELS[key] = ZOO[key].load()
    return _MODELS[key]


def _config(tmp_path, arm, duration: float = 1.0, file=None, extra: str = "") -> str:
    lines = ['experiment = "table4"', "", "[robot]", f'name = "{file or arm.file}"', *extra.splitlines()]
    lines += [f'{k} = "{v}"' for k, v in (("base_link", arm.base_link), ("tip_link", arm.tip_link)) if v]
    if arm.ready is not None:
        lines.append(f"ready = {list(arm.ready)}")
    lines += ["", "[motion]", 'kind = "sinusoid"', f"duration = {duration}", ""]
    lines += ["[optimizer]", "population = 4", "iterations = 1", "", "[robustness]", "seeds = 0", ""]
    lines += ["[output]", "figures = false", ""]
    path = tmp_path / f"{arm.key}.toml"
    path.write_text("\n".join(lines))
    return str(path)


@pytest.mark.parametrize("key", list(ZOO))
def test_dynamics_equal_raw_pinocchio_on_the_full_file(key, rng):
    arm, robot = ZOO[key], _robot(key)
    model = pin.buildModelFromUrdf(str(arm.file))
    data = model.createData()
    worst = {"M": 0.0, "bias": 0.0, "G": 0.0}
    lo, hi = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    for _ in range(10):
        q, qd = rng.uniform(lo, hi), rng.normal(0.0, 1.5, robot.n)
        qf, vf, sel = full_state(model, robot, q, qd)
        M = pin.crba(model, data, qf)
        M = np.triu(M) + np.triu(M, 1).T
        b = pin.rnea(model, data, qf, vf, np.zeros(model.nv))
        G = pin.computeGeneralizedGravity(model, data, qf)
        for name, ours, theirs in (
            ("M", mass_matrix(robot, q), M[np.ix_(sel, sel)]),
            ("bias", bias(robot, q, qd), b[sel]),
            ("G", gravity(robot, q), G[sel]),
        ):
            scale = max(1.0, float(np.max(np.abs(theirs))))
            worst[name] = max(worst[name], float(np.max(np.abs(ours - theirs))) / scale)
    assert max(worst.values()) < 1e-10, worst
    assert robot.n == len(sel) >= 2


@pytest.mark.parametrize("key", list(ZOO))
def test_config_check_and_one_second_in_closed_loop(key, tmp_path):
    arm, robot = ZOO[key], _robot(key)
    checked = runner.invoke(app, ["config", "check", _config(tmp_path, arm)])
    assert checked.exit_code == 0, checked.output
    assert "a valid table4-v1 config" in checked.output and "Traceback" not in checked.output
    motion = SinusoidMotion(kind="sinusoid", duration=1.0).build(robot, dt=1e-3)
    np.testing.assert_allclose(
        motion.q, sinusoid(0.1, 0.5, offset=robot.q_start, duration=1.0, dt=1e-3).q, rtol=0, atol=0
    )
    rigid = robot.replace(viscous=np.zeros(robot.n), coulomb=np.zeros(robot.n))
    ctrl = ComputedTorquePD(kp=100.0, kd=20.0, model_state="measured")
    r = simulate(rigid, motion, ctrl, engine="reference")
    assert r.status == ("ok",)
    assert r.metric("max_abs_error").max() < 1e-3
    if key == "so100":
        k = simulate(rigid, motion, ctrl)
        np.testing.assert_allclose(k.q, r.q, rtol=0, atol=1e-9)


@pytest.mark.parametrize("arm", UNMODELLED, ids=[a.key for a in UNMODELLED])
def test_files_that_cannot_be_modelled_say_so_in_one_line(arm, tmp_path):
    with pytest.raises(ArmtuneError) as info:
        arm.load()
    message = str(info.value)
    assert message.startswith(arm.file.name + ":") and "\n" not in message
    checked = runner.invoke(app, ["config", "check", _config(tmp_path, arm)])
    assert checked.exit_code == 2
    assert "Traceback" not in checked.output and arm.file.name in checked.output
    assert len(checked.output.strip().splitlines()) == 1, checked.output


def test_the_zoo_covers_every_vendor_family():
    files = {arm.path.split("/")[0] for arm in ZOO.values()}
    assert {
        "ur_description",
        "panda_description",
        "kinova_description",
        "xarm_description",
        "z1_description",
        "so_arm_description",
        "baxter_description",
        "tiago_description",
        "talos_data",
    } <= files
    for arm in ZOO.values():
        assert arm.file.is_file(), arm.file
    assert robots_dir().is_dir()


def run_tiny(tmp_path, config: str, n: int) -> dict:
    """``armtune config check`` and ``armtune run`` of a tiny budget; the run's metrics."""
    import json

    checked = runner.invoke(app, ["config", "check", config])
    assert checked.exit_code == 0, checked.output
    out = tmp_path / "results"
    ran = runner.invoke(app, ["run", config, "--out", str(out), "-q"])
    assert ran.exit_code == 0, ran.output
    scenario = json.loads((out / "metrics.json").read_text())["paper_scenario"]
    for row in ("PD", "fuzzy-PD", "DBO-fuzzy-PD"):
        iae = scenario[row]["IAE"]
        assert len(iae["joints"]) == n and np.isfinite(iae["total"]) and iae["total"] > 0
    assert (out / "report.html").is_file()
    return scenario


def test_the_so100_runs_with_a_motion_of_its_own(tmp_path):
    run_tiny(tmp_path, _config(tmp_path, ZOO["so100"]), 5)


def test_the_docs_table_is_the_catalogue():
    from pathlib import Path

    from armtune.robot.zoo import catalogue

    page = (Path(__file__).parents[2] / "docs" / "arms.md").read_text()
    rows = {}
    for line in page.splitlines():
        cells = [c.strip().strip("`") for c in line.strip("|").split("|")]
        if line.startswith("| `") and len(cells) == 6:
            rows[cells[0]] = cells
    listed = [r for r in catalogue() if r.source != "registered"]
    assert set(rows) == {r.name for r in listed}
    for r in listed:
        _, path, joints, base, tip, status = rows[r.name]
        assert r.source.endswith("/" + path) and base == (r.base_link or "root")
        assert tip == (r.tip_link or "–") and joints == (str(r.joints) if r.joints else "–")
        assert (status == "loads") == (r.status == "ok")


def test_armtune_robots_lists_every_arm():
    listed = runner.invoke(app, ["robots"])
    assert listed.exit_code == 0, listed.output
    lines = {line.split()[0]: line for line in listed.output.splitlines() if line and line[0] != " "}
    assert "6 joints  registered" in lines["xarm6"]
    for key, arm in ZOO.items():
        assert f"{_robot(key).n} joints" in lines[key] and f"tip {arm.tip_link}" in lines[key]
        assert lines[key].endswith(arm.path)
    for arm in UNMODELLED:
        assert "cannot be modelled: " + arm.file.name in lines[arm.key]


@pytest.mark.parametrize(("base", "tip"), [(None, "gripper"), ("shoulder", "jaw"), (None, None)])
def test_a_joint_named_like_a_link_loads_locked_or_in_the_chain(base, tip, rng):
    """The SO-100's joint ``gripper`` moves link ``jaw`` and shares its name with link ``gripper``."""
    arm = ZOO["so100"]
    robot = arm.load(base_link=base, tip_link=tip)
    assert ("gripper" in robot.joint_names) == (tip != "gripper")
    assert ("shoulder_pan" in robot.locked) == (base == "shoulder")
    model = pin.buildModelFromUrdf(str(arm.file))
    data = model.createData()
    lo, hi = robot.lower, robot.upper
    for _ in range(5):
        q, qd = rng.uniform(lo, hi), rng.normal(0.0, 1.0, robot.n)
        qf, vf, sel = full_state(model, robot, q, qd)
        M = pin.crba(model, data, qf)
        M = np.triu(M) + np.triu(M, 1).T
        np.testing.assert_allclose(mass_matrix(robot, q), M[np.ix_(sel, sel)], rtol=0, atol=1e-12)
        b = pin.rnea(model, data, qf, vf, np.zeros(model.nv))
        np.testing.assert_allclose(bias(robot, q, qd), b[sel], rtol=0, atol=1e-12)
        G = pin.computeGeneralizedGravity(model, data, qf)
        np.testing.assert_allclose(gravity(robot, q), G[sel], rtol=0, atol=1e-12)


def test_a_fixed_joint_named_like_a_link_loads(tmp_path):
    """A fixed joint that shares a link's name (two frames of one name in Pinocchio's model) does not
    stop the chain's reduction, and the arm's dynamics stay those of the file as shipped."""
    from armtune.robot import from_urdf

    arm = ZOO["panda"]
    text = arm.file.read_text()
    assert text.count('joint name="panda_joint8"') == 1
    path = tmp_path / "panda.urdf"
    path.write_text(text.replace('joint name="panda_joint8"', 'joint name="panda_link0"'))
    renamed = from_urdf(path, **arm.kwargs())
    shipped = _robot("panda")
    q = shipped.q_zero + 0.1
    np.testing.assert_allclose(mass_matrix(renamed, q), mass_matrix(shipped, q), rtol=0, atol=1e-14)
