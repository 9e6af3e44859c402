"""``armtune export RESULTS --format ros2-control|mujoco|json``: tuned controllers as real arms take them.

Every format carries the same per-joint law, the one a joint drive or ros2_control's
``joint_trajectory_controller`` runs on an effort interface:

``tau_j = p_j (q_d,j - q_j) + d_j (qd_d,j - qd_j) + tau_ff,j(t)``,

with stiffness ``p`` [N m/rad], damping ``d`` [N m s/rad] and the feed-forward torque ``tau_ff``
[N m] sampled along the reference. :func:`joint_law` maps each tuned controller onto it:

* **independent-joint PD**: ``p = Kp``, ``d = Kd`` exactly; ``tau_ff`` is the nominal gravity
  ``G0(q_d)`` with gravity compensation (the controller evaluates it at the measured ``q``: the one
  approximation), else 0;
* **computed torque** (eq. 4, ``tau = M0(x)(qdd_d + Kd ed + Kp e) + h0(x)``): ``tau_ff = M0(q_d)
  qdd_d + h0(q_d, qd_d)``, the model torque on the reference (exact for ``model_state = "desired"``;
  on the measured state it is the value at zero error). The feedback ``M0(q_d)(Kp e + Kd ed)`` is
  approximated by its diagonal at one inertia: ``p_j = M0_jj Kp_j``, ``d_j = M0_jj Kd_j`` with
  ``M0_jj`` the nominal model's median diagonal inertia along the path (the stability picture's
  median case, :func:`armtune.analysis.stability.linearise`). Dropped: the off-diagonal coupling ``M0_ij``
  (i != j) and the variation of ``M0_jj`` along the path (its minimum and maximum are written beside
  the gains);
* **cascade** (eq. 6-8, ``g = Kd (ed + Kp e)``): the same with ``p_j = M0_jj Kd_j Kp_j``,
  ``d_j = M0_jj Kd_j``;
* **fuzzy-PD**: its base law at the time-averaged effective gains of its run on the scenario
  (filtered factor x base gain, per joint: the equivalent PD); the scheduling itself is dropped.

Files (in ``RESULTS/export/`` by default, one set per tuned row): ``ros2-control``: the
``joint_trajectory_controller`` parameters (``<row>_controller.yaml``) with exactly the parameter names
of its schema (:data:`JTC_SCHEMA`), and the reference as a ``trajectory_msgs/JointTrajectory`` YAML
(``<row>_trajectory.yaml``: positions, velocities, accelerations, the feed-forward torque as
``effort``, ``time_from_start``); ``mujoco``: an MJCF (``<row>.xml``) of the arm compiled from its URDF
with, per joint, a position actuator (``kp = p``), a velocity actuator (``kv = d``) and a motor
(feed-forward), the joint's total actuator force clamped to its effort limit, and the reference as
custom numeric arrays (``armtune_time``, ``armtune_ctrl``: per sample the ctrl vector ``q_d, qd_d,
tau_ff``); ``json``: everything, with units (``<row>.json``).
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from armtune._io import atomic_write_json, atomic_write_text
from armtune.control import CascadePD, ComputedTorquePD, Controller, IndependentJointPD
from armtune.control.fuzzy_pd import FuzzyPD
from armtune.errors import ResultsError
from armtune.results.validate import TunedFolder, tuned_controllers, urdf_of
from armtune.sim.scenario import Scenario

FORMATS = ("ros2-control", "mujoco", "json")
#: The ``joint_trajectory_controller`` parameter schema the YAML follows: ros2_controllers'
#: ``joint_trajectory_controller/src/joint_trajectory_controller_parameters.yaml`` at commit
#: 9c53e68c2bc4c35477f634c9e056e610da592d34 (the per-joint ``gains`` of that version; newer ones add
#: ``u_clamp_max``, ``u_clamp_min``, ``i_clamp_max``, ``i_clamp_min`` and rename ``normalize_error``).
JTC_SCHEMA = {
    "source": "https://github.com/ros-controls/ros2_controllers/blob/"
    "9c53e68c2bc4c35477f634c9e056e610da592d34/joint_trajectory_controller/src/"
    "joint_trajectory_controller_parameters.yaml",
    "parameters": (
        "joints",
        "command_joints",
        "command_interfaces",
        "state_interfaces",
        "allow_partial_joints_goal",
        "open_loop_control",
        "allow_integration_in_goal_trajectories",
        "action_monitor_rate",
        "interpolation_method",
        "gains",
        "constraints",
    ),
    "gains": ("p", "i", "d", "i_clamp", "ff_velocity_scale", "normalize_error"),
    "constraints": ("stopped_velocity_tolerance", "goal_time"),
    "joint_constraints": ("trajectory", "goal"),
}


@dataclass(frozen=True)
class JointLaw:
    """A tuned controller as per-joint PD plus feed-forward.

    Attributes
    ----------
    joints : tuple of str
    p : ndarray, shape (n,)
        Stiffness [N m/rad].
    d : ndarray, shape (n,)
        Damping [N m s/rad].
    t : ndarray, shape (T,)
        Sample times from 0 [s].
    q, qd, qdd : ndarray, shape (T, n)
        The reference [rad, rad/s, rad/s^2].
    tau_ff : ndarray, shape (T, n)
        Feed-forward torque [N m].
    effort_limit : ndarray, shape (n,)
        [N m].
    inertia : ndarray, shape (n, 3) or None
        The nominal ``M0_jj`` at the path's minimum, median, maximum [kg m^2] (computed-torque laws).
    mapping : str
        What the mapping is and what it approximates, in one paragraph.
    source : dict
        The tuned controller's record and the scenario's identity.
    """

    joints: tuple[str, ...]
    p: np.ndarray
    d: np.ndarray
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau_ff: np.ndarray
    effort_limit: np.ndarray
    inertia: np.ndarray | None
    mapping: str
    source: dict[str, Any]


def _equivalent(ctrl: FuzzyPD, scenario: Scenario) -> Controller:
    from armtune.tuning.recipes import equivalent_pd

    run = scenario.simulate([ctrl], record=True)
    eq = equivalent_pd(ctrl, run)
    if isinstance(ctrl.base, CascadePD):
        return CascadePD(kp=eq.kp, kd=eq.kd, model_state=ctrl.base.model_state)
    if isinstance(ctrl.base, IndependentJointPD):
        return IndependentJointPD(kp=eq.kp, kd=eq.kd, gravity_compensation=ctrl.base.gravity_compensation)
    return eq


def joint_law(controller: Controller, scenario: Scenario) -> JointLaw:
    """``controller`` on ``scenario``'s reference as per-joint PD plus feed-forward (module docstring)."""
    from armtune.analysis.stability import linearise
    from armtune.results.controllers import controller_record
    from armtune.robot import bias, gravity, mass_matrix

    ref, nom = scenario.reference, scenario.nominal
    n, T = nom.n, len(ref.t)
    fuzzy = isinstance(controller, FuzzyPD)
    law = _equivalent(controller, scenario) if fuzzy else controller
    kp, kd = law.gains(n)
    inertia = None
    if isinstance(law, IndependentJointPD):
        p, d = kp, kd
        if law.gravity_compensation:
            tau_ff = np.stack([gravity(nom, ref.q[k]) for k in range(T)])
            how = "p = Kp, d = Kd; feed-forward G0(q_d), the gravity the law evaluates at the measured q."
        else:
            tau_ff = np.zeros((T, n))
            how = "p = Kp, d = Kd exactly; no feed-forward."
    elif isinstance(law, ComputedTorquePD | CascadePD):
        inertia = linearise(nom, ref, law, nominal=nom).nominal_inertia
        m = inertia[:, 1]
        cascade = isinstance(law, CascadePD)
        p, d = (m * kd * kp, m * kd) if cascade else (m * kp, m * kd)
        tau_ff = np.stack(
            [mass_matrix(nom, ref.q[k]) @ ref.qdd[k] + bias(nom, ref.q[k], ref.qd[k]) for k in range(T)]
        )
        gains_text = (
            "Cascade (eq. 6-8): p_j = M0_jj Kd_j Kp_j, d_j = M0_jj Kd_j"
            if cascade
            else "Computed torque (eq. 4): p_j = M0_jj Kp_j, d_j = M0_jj Kd_j"
        )
        how = (
            f"{gains_text} with M0_jj the nominal model's median diagonal inertia along the path "
            "[kg m^2]; feed-forward M0(q_d) qdd_d + h0(q_d, qd_d), the model torque on the reference"
            f"{' (exact)' if law.model_state == 'desired' else ' (the measured-state law at zero error)'}. "
            "Approximate: the off-diagonal inertia coupling is dropped and M0_jj is held at its median "
            "(minimum and maximum beside it)."
        )
    else:
        raise ResultsError(f"cannot export a {type(law).__name__}; export PD-family controllers")
    if fuzzy:
        how = (
            "Fuzzy-PD: its base law at the time-averaged effective gains of its run on the scenario "
            "(the scheduling is dropped). " + how
        )
    return JointLaw(
        joints=tuple(nom.joint_names),
        p=np.asarray(p, dtype=float),
        d=np.asarray(d, dtype=float),
        t=ref.t - ref.t[0],
        q=ref.q,
        qd=ref.qd,
        qdd=ref.qdd,
        tau_ff=tau_ff,
        effort_limit=np.asarray(nom.effort_limit, dtype=float),
        inertia=inertia,
        mapping=how,
        source={"controller": controller_record(controller, n), "scenario": scenario.identity()},
    )


def _slug(row: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", row.lower()).strip("-") or "tuned"


def _comment(text: str, width: int = 100) -> list[str]:
    import textwrap

    return [f"# {line}" for line in textwrap.wrap(text, width - 2)]


def ros2_control_yaml(law: JointLaw, name: str = "joint_trajectory_controller") -> str:
    """The ``joint_trajectory_controller`` parameter file of ``law`` for the effort interface."""
    import yaml

    gains = {
        j: {
            "p": float(law.p[i]),
            "i": 0.0,
            "d": float(law.d[i]),
            "i_clamp": 0.0,
            "ff_velocity_scale": 0.0,
            "normalize_error": False,
        }
        for i, j in enumerate(law.joints)
    }
    params = {
        "joints": list(law.joints),
        "command_interfaces": ["effort"],
        "state_interfaces": ["position", "velocity"],
        "interpolation_method": "splines",
        "gains": gains,
    }
    limits = ", ".join(f"{j} {e:g}" for j, e in zip(law.joints, law.effort_limit, strict=True))
    head = [
        "# ros2_control joint_trajectory_controller parameters written by armtune; schema:",
        f"# {JTC_SCHEMA['source']}",
        "# Effort command: tau = p e + d de (+ i and ff_velocity_scale, 0 here);",
        "# p in N m/rad, d in N m s/rad.",
        *_comment("Mapping: " + law.mapping),
        *_comment(
            "The feed-forward torque of the law is the 'effort' of each point of the trajectory file; "
            "the PID path of this controller version does not add it to the command, so a hardware "
            "interface or chained controller must. Effort limits [N m] (the schema of this version has "
            f"no output clamp; set them on the hardware): {limits}."
        ),
    ]
    if law.inertia is not None:
        head += _comment(
            "Nominal diagonal inertia M0_jj along the path (min / median / max) [kg m^2]: "
            + "; ".join(
                f"{j} {a:.4g} / {b:.4g} / {c:.4g}"
                for j, (a, b, c) in zip(law.joints, law.inertia, strict=True)
            )
        )
    body = yaml.safe_dump({name: {"ros__parameters": params}}, sort_keys=False, default_flow_style=None)
    return "\n".join(head) + "\n" + body


def trajectory_yaml(law: JointLaw, stride: int = 10) -> str:
    """The reference as ``trajectory_msgs/JointTrajectory`` YAML: every ``stride``-th sample and the last."""
    import yaml

    idx = np.unique(np.r_[np.arange(0, len(law.t), stride), len(law.t) - 1])
    points = []
    for k in idx:
        sec = int(np.floor(law.t[k] + 1e-12))
        points.append(
            {
                "positions": law.q[k].tolist(),
                "velocities": law.qd[k].tolist(),
                "accelerations": law.qdd[k].tolist(),
                "effort": law.tau_ff[k].tolist(),
                "time_from_start": {"sec": sec, "nanosec": round((law.t[k] - sec) * 1e9)},
            }
        )
    head = _comment(
        "trajectory_msgs/JointTrajectory written by armtune: positions [rad], velocities [rad/s], "
        "accelerations [rad/s^2] of the reference and, as effort [N m], the feed-forward torque of the "
        f"tuned law; every {stride}th sample of the {law.t[1] - law.t[0]:g} s control period."
    )
    return (
        "\n".join(head)
        + "\n"
        + yaml.safe_dump({"joint_names": list(law.joints), "points": points}, sort_keys=False)
    )


def midpoints(x: np.ndarray) -> np.ndarray:
    """Row k: the mean of samples k and k + 1 (the last row as it is), shape of ``x``.

    A MuJoCo actuator evaluates its force continuously through the step while its ctrl is held, so
    the target held over ``[t_k, t_k + dt]`` is the reference at the period's midpoint; a sample at
    ``t_k`` would make it lag the reference by half a period.
    """
    out = np.array(x, dtype=float, copy=True)
    out[:-1] = 0.5 * (x[:-1] + x[1:])
    return out


def _floats(values: Any) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(values))


def mjcf(law: JointLaw, urdf: str | Path, scenario: Scenario) -> str:
    """The MJCF of the arm (MuJoCo's compile of ``urdf``) with the law's actuators and the reference."""
    import os
    import tempfile

    import mujoco

    from armtune.results.mujoco_loop import urdf_for_mujoco

    plant = scenario.plants[0]
    model = mujoco.MjModel.from_xml_string(urdf_for_mujoco(urdf, plant))
    fd, tmp = tempfile.mkstemp(suffix=".xml")
    os.close(fd)
    try:
        mujoco.mj_saveLastXML(tmp, model)
        root = ET.parse(tmp).getroot()
    finally:
        Path(tmp).unlink(missing_ok=True)
    option = root.find("option")
    if option is None:
        option = ET.Element("option")
        root.insert(1, option)
    option.attrib.update(
        {
            "timestep": repr(scenario.dt / scenario.substeps),
            "integrator": "RK4",
            "gravity": _floats(plant.gravity),
        }
    )
    ET.SubElement(option, "flag", {"contact": "disable", "limit": "disable"})
    joints = {j.get("name"): j for j in root.iter("joint")}
    for i, name in enumerate(law.joints):
        joints[name].attrib.update(
            {
                "armature": repr(float(plant.armature[i])),
                "damping": repr(float(plant.viscous[i])),
                "frictionloss": repr(float(plant.coulomb[i])),
                "actuatorfrclimited": "true",
                "actuatorfrcrange": f"{-float(law.effort_limit[i])!r} {float(law.effort_limit[i])!r}",
            }
        )
    for old in root.findall("actuator") + root.findall("custom") + root.findall("keyframe"):
        root.remove(old)
    act = ET.SubElement(root, "actuator")
    for kind, attr, values in (("position", "kp", law.p), ("velocity", "kv", law.d)):
        for i, name in enumerate(law.joints):
            ET.SubElement(act, kind, {"name": f"{kind}_{name}", "joint": name, attr: repr(float(values[i]))})
    for name in law.joints:
        ET.SubElement(act, "motor", {"name": f"feedforward_{name}", "joint": name})
    ctrl = midpoints(np.hstack([law.q, law.qd, law.tau_ff]))
    custom = ET.SubElement(root, "custom")
    ET.SubElement(
        custom, "numeric", {"name": "armtune_time", "size": str(len(law.t)), "data": _floats(law.t)}
    )
    ET.SubElement(custom, "numeric", {"name": "armtune_ctrl", "size": str(ctrl.size), "data": _floats(ctrl)})
    ET.SubElement(
        custom,
        "text",
        {
            "name": "armtune_layout",
            "data": f"armtune_ctrl holds {len(law.t)} rows of the ctrl vector (position targets q_d [rad], "
            f"velocity targets qd_d [rad/s], feed-forward [N m]; {len(law.joints)} each, actuator order), "
            "one per control period (the option timestep times its substeps): row k is the reference at "
            "the midpoint of period k (mean of samples k and k + 1), to hold over that period; "
            "armtune_time holds the sample times t_k. " + law.mapping,
        },
    )
    keys = ET.SubElement(root, "keyframe")
    ET.SubElement(
        keys,
        "key",
        {"name": "start", "qpos": _floats(law.q[0]), "qvel": _floats(law.qd[0]), "ctrl": _floats(ctrl[0])},
    )
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"


def law_json(law: JointLaw, row: str) -> dict[str, Any]:
    """Everything of ``law`` as JSON-ready data with units."""
    return {
        "row": row,
        "law": "tau_j = p_j (q_d,j - q_j) + d_j (qd_d,j - qd_j) + tau_ff,j(t)",
        "mapping": law.mapping,
        "joints": list(law.joints),
        "p": {"value": law.p.tolist(), "unit": "N m/rad"},
        "d": {"value": law.d.tolist(), "unit": "N m s/rad"},
        "effort_limit": {"value": law.effort_limit.tolist(), "unit": "N m"},
        "nominal_inertia": None
        if law.inertia is None
        else {"cases": ["min", "median", "max"], "value": law.inertia.tolist(), "unit": "kg m^2"},
        "reference": {
            "t": {"value": law.t.tolist(), "unit": "s"},
            "q": {"value": law.q.tolist(), "unit": "rad"},
            "qd": {"value": law.qd.tolist(), "unit": "rad/s"},
            "qdd": {"value": law.qdd.tolist(), "unit": "rad/s^2"},
            "tau_ff": {"value": law.tau_ff.tolist(), "unit": "N m"},
        },
        **law.source,
    }


def export_results(
    folder: str | Path, fmt: str, *, out: str | Path | None = None, stride: int = 10
) -> list[Path]:
    """Write a results folder's tuned controllers in ``fmt`` (one of :data:`FORMATS`).

    Parameters
    ----------
    folder : str or Path
        An ``armtune tune`` folder, or a table4 / table4-v2 folder.
    fmt : {"ros2-control", "mujoco", "json"}
    out : str or Path, optional
        Target folder (default ``folder / "export"``).
    stride : int
        ros2-control: write every ``stride``-th reference sample as a trajectory point.

    Returns
    -------
    list of Path
        The files written.
    """
    if fmt not in FORMATS:
        raise ResultsError(f"--format {fmt!r}: must be one of {', '.join(FORMATS)}")
    if not (isinstance(stride, int) and stride >= 1):
        raise ResultsError(f"--stride {stride!r}: must be an integer >= 1")
    tuned: TunedFolder = tuned_controllers(folder)
    target = Path(out) if out is not None else tuned.folder / "export"
    scenario = tuned.scenario
    files = []
    for row, ctrl in tuned.controllers.items():
        law = joint_law(ctrl, scenario)
        slug = _slug(row)
        if fmt == "ros2-control":
            files.append(atomic_write_text(target / f"{slug}_controller.yaml", ros2_control_yaml(law)))
            files.append(atomic_write_text(target / f"{slug}_trajectory.yaml", trajectory_yaml(law, stride)))
        elif fmt == "mujoco":
            files.append(
                atomic_write_text(target / f"{slug}.xml", mjcf(law, urdf_of(tuned.config), scenario))
            )
        else:
            files.append(atomic_write_json(target / f"{slug}.json", law_json(law, row)))
    return files


__all__ = [
    "FORMATS",
    "JTC_SCHEMA",
    "JointLaw",
    "export_results",
    "joint_law",
    "law_json",
    "mjcf",
    "ros2_control_yaml",
    "trajectory_yaml",
]
