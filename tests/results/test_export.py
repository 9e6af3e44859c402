"""``export_results``: ros2_control parameters and trajectory, an MJCF with actuators, JSON with units.

The ros2_control YAML is checked against the parameter names of the cited upstream schema
(``data/jtc_parameters.yaml``); the MJCF is loaded by MuJoCo and run with its own actuators on the
exported reference, against armtune's simulation of the same law (independent-joint PD plus the
feed-forward torque) on the same disturbance-free plant.
"""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml

from armtune.control import IndependentJointPD
from armtune.errors import ResultsError
from armtune.results.export import JTC_SCHEMA, export_results, joint_law
from armtune.results.validate import tuned_controllers, validation_config
from armtune.robot import inverse_dynamics, mass_matrix
from armtune.sim import simulate
from armtune.sim.scenario import ScenarioConfig

SCHEMA = yaml.safe_load((Path(__file__).parent / "data" / "jtc_parameters.yaml").read_text())


def test_the_module_cites_the_schema_the_fixture_was_read_from():
    assert set(JTC_SCHEMA["parameters"]) == set(SCHEMA["parameters"])
    assert set(JTC_SCHEMA["gains"]) == set(SCHEMA["gains.__map_joints"])


def test_ros2_control_files_parse_and_hold_the_schemas_names(table4_v2_folder):
    files = export_results(table4_v2_folder, "ros2-control", stride=25)
    tuned = tuned_controllers(table4_v2_folder)
    nom, ref = tuned.scenario.nominal, tuned.scenario.reference
    diag = np.array([np.diag(mass_matrix(nom, q)) for q in ref.q])
    assert len(files) == 2 * len(tuned.controllers)
    for row, ctrl in tuned.controllers.items():
        slug = row.lower().replace(" ", "-")
        doc = yaml.safe_load((table4_v2_folder / "export" / f"{slug}_controller.yaml").read_text())
        assert list(doc) == ["joint_trajectory_controller"]
        params = doc["joint_trajectory_controller"]["ros__parameters"]
        assert set(params) <= set(SCHEMA["parameters"])
        assert params["joints"] == list(nom.joint_names)
        assert params["command_interfaces"] == ["effort"]
        assert params["state_interfaces"] == ["position", "velocity"]
        assert set(params["command_interfaces"]) <= set(SCHEMA["command_interfaces.subset_of"])
        assert params["interpolation_method"] in SCHEMA["interpolation_method.one_of"]
        assert list(params["gains"]) == list(nom.joint_names)
        for gains in params["gains"].values():
            assert set(gains) == set(SCHEMA["gains.__map_joints"])
        # computed torque: p = M0_jj Kp at the median diagonal inertia along the path (a fixed PD row)
        if row == "best fixed PD":
            kp, kd = ctrl.gains(nom.n)
            p = np.array([params["gains"][j]["p"] for j in nom.joint_names])
            d = np.array([params["gains"][j]["d"] for j in nom.joint_names])
            np.testing.assert_allclose(p, np.median(diag, axis=0) * kp, rtol=1e-12)
            np.testing.assert_allclose(d, np.median(diag, axis=0) * kd, rtol=1e-12)
        traj = yaml.safe_load((table4_v2_folder / "export" / f"{slug}_trajectory.yaml").read_text())
        assert traj["joint_names"] == list(nom.joint_names)
        pts = traj["points"]
        assert len(pts) == len(range(0, len(ref.t), 25)) + (1 if (len(ref.t) - 1) % 25 else 0)
        times = [p["time_from_start"]["sec"] + 1e-9 * p["time_from_start"]["nanosec"] for p in pts]
        np.testing.assert_allclose(times[:3], [0.0, 0.025, 0.05], atol=1e-9)
        assert times[-1] == pytest.approx(ref.t[-1] - ref.t[0], abs=1e-9)
        k = 250  # the model torque as effort: Pinocchio's RNEA on the reference at that sample
        np.testing.assert_allclose(
            pts[10]["effort"], inverse_dynamics(nom, ref.q[k], ref.qd[k], ref.qdd[k]), rtol=1e-9, atol=1e-9
        )
        np.testing.assert_allclose(pts[10]["positions"], ref.q[k], rtol=0, atol=0)


def _run_mjcf(path: Path, joints: tuple[str, ...], q_ref: np.ndarray) -> np.ndarray:
    """Per-joint IAE [rad s] of the MJCF run with its own actuators on its exported ctrl arrays."""
    model = mujoco.MjModel.from_xml_path(str(path))
    model.dof_frictionloss[:] = 0.0  # the same friction model as armtune's run (viscous only)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    t = np.array(model.numeric("armtune_time").data)
    n = len(joints)
    ctrl = np.array(model.numeric("armtune_ctrl").data).reshape(len(t), 3 * n)
    qadr = [model.joint(j).qposadr[0] for j in joints]
    q = np.zeros((len(t), n))
    for k in range(len(t) - 1):
        q[k] = data.qpos[qadr]
        data.ctrl[:] = ctrl[k]
        mujoco.mj_step(model, data)
    q[-1] = data.qpos[qadr]
    return np.trapezoid(np.abs(q_ref - q), t, axis=0)


def test_the_mjcf_tracks_with_its_own_actuators_like_armtunes_law(table4_v2_folder):
    files = export_results(table4_v2_folder, "mujoco")
    tuned = tuned_controllers(table4_v2_folder)
    data = validation_config(tuned.config).model_dump()
    data["simulation"]["sensing"] = {}  # MuJoCo's actuators see the true state
    ideal = ScenarioConfig.model_validate(data, strict=False).build()
    for row, ctrl in tuned.controllers.items():
        law = joint_law(ctrl, tuned.scenario)
        path = next(f for f in files if f.stem == row.lower().replace(" ", "-"))
        ours = simulate(
            ideal.plant,
            ideal.reference,
            [IndependentJointPD(kp=law.p, kd=law.d, gravity_compensation=False)],
            feedforward=law.tau_ff[None],
            **ideal.simulate_options(),
        ).metric("IAE", total=False)[0]
        theirs = _run_mjcf(path, law.joints, ideal.reference.q)
        assert theirs.sum() == pytest.approx(ours.sum(), rel=0.05)
        big = ours > 0.01 * ours.sum()
        np.testing.assert_allclose(theirs[big], ours[big], rtol=0.05)


def test_json_holds_everything_with_units(table4_v2_folder):
    (path, *_) = export_results(table4_v2_folder, "json")
    data = json.loads(path.read_text())
    assert data["p"]["unit"] == "N m/rad" and data["d"]["unit"] == "N m s/rad"
    assert {k: v["unit"] for k, v in data["reference"].items()} == {
        "t": "s",
        "q": "rad",
        "qd": "rad/s",
        "qdd": "rad/s^2",
        "tau_ff": "N m",
    }
    assert data["controller"]["type"] in ("ComputedTorquePD", "FuzzyPD")
    assert "median diagonal inertia" in data["mapping"]
    assert len(data["reference"]["t"]["value"]) == len(data["reference"]["q"]["value"])


def test_bad_formats_fail_in_one_line(table4_v2_folder):
    with pytest.raises(ResultsError, match="--format 'urdf': must be one of ros2-control, mujoco, json"):
        export_results(table4_v2_folder, "urdf")
