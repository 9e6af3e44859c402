"""Every field of every scenario part, changed alone, changes the scenario's fingerprint.

The fields are enumerated, not listed: the pydantic fields of every section of
:class:`ScenarioConfig` (every motion kind, the sensing options), every field of a disturbance preset
and of the realisation the simulator reads, every numeric array of the models and every array of the
reference. A field added to any of them without a way into the digest fails here, and so does a
field this test cannot vary (give it an alternative value in ``ALTERNATIVES`` or a reason in
``NOT_NUMBERS``).
"""

from __future__ import annotations

import dataclasses
import typing
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from armtune.disturbances import Disturbance, make_disturbance
from armtune.disturbances.presets import PRESETS
from armtune.motion import kinds
from armtune.robot.model import ARRAY_FIELDS
from armtune.sim.scenario import Scenario, ScenarioConfig
from armtune.sim.sensing import Sensing

URDF = str(Path(__file__).resolve().parents[2] / "src" / "armtune" / "data" / "xarm6.urdf")

#: A short, cheap base for every section but [motion].
SHORT = {"kind": "sinusoid", "duration": 0.2, "amplitude": 0.1, "frequency": 1.0}
#: The base of each motion kind (short, so that building it is cheap).
MOTION_BASES: dict[str, dict[str, Any]] = {
    "paper_circle": {"kind": "paper_circle", "duration": 6.0, "n_via": 5},
    "joint_via": {
        "kind": "joint_via",
        "times": [0.0, 0.2],
        "points": [[0.0] * 6, [0.05] * 6],
        "relative": True,
    },
    "sinusoid": SHORT,
    "cartesian": {"kind": "cartesian", "size": 0.02, "duration": 0.5, "starts": 2, "ik_step": 0.05},
    "csv": {"kind": "csv", "file": "CSV", "content": "via"},
}
#: Values a generic rule cannot derive (strings with a validator, optional fields, tables).
ALTERNATIVES: dict[str, Any] = {
    "robot.name": URDF,
    "robot.tip_link": "link5",
    "robot.base_link": "link1",
    "robot.locked": {"joint6": 0.1},
    "robot.ready": [0.0, -0.2, -0.3, 0.0, 0.5, 0.1],
    "simulation.integrator": "rk4_sdirk2",
    "simulation.sensing.velocity": "noisy",
    "disturbance.preset": "none",
    "motion.offset": [0.0, -0.2, -0.3, 0.0, 0.5, 0.1],
    "motion.start_velocity": [0.01] * 6,
    "motion.end_velocity": [0.01] * 6,
    "motion.seed": [0.0, -0.2, -0.3, 0.0, 0.5, 0.1],
    "motion.file": "CSV2",
}
#: Fields that decide whether or how a scenario is built, not its numbers, and why.
NOT_NUMBERS = {
    "simulation.step_check": "decides whether a too coarse step runs, not what it computes",
    "robot.lenient_inertia": "repairs only an inertia a strict load refuses; a valid file's numbers stay",
    "motion.kind": "selects the kind; every kind's fields are varied from its own base",
    "motion.starts": "more IK starts for the first pose; on this arm they find the same solution",
}
#: Fields that apply only to a URDF robot: varied on the vendor's file.
URDF_ONLY = ("robot.tip_link", "robot.base_link", "robot.locked", "robot.lenient_inertia")


def _csv(path: Path, scale: float) -> str:
    t = np.linspace(0.0, 0.2, 9)
    q = scale * 0.05 * np.sin(2 * np.pi * t)[:, None] * np.ones(6)
    rows = ["t," + ",".join(f"q{j + 1}" for j in range(6))]
    rows += [",".join(repr(float(x)) for x in (ti, *qi)) for ti, qi in zip(t, q, strict=True)]
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return str(path)


def _generic(value: Any, annotation: Any) -> Any:
    """A different valid value of the same type, or None if there is no generic rule."""
    args = typing.get_args(annotation)
    if typing.get_origin(annotation) is typing.Literal:
        others = [a for a in args if a != value]
        return others[0] if others else None
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return value + 1
    if isinstance(value, float):
        return value * 1.25 if value not in (0.0, np.inf) else 0.002
    if isinstance(value, list) and value and all(isinstance(v, float) for v in value):
        return [value[0] + 0.01, *value[1:]]
    if isinstance(value, list) and value and isinstance(value[0], list):
        return [list(value[0]), [value[1][0] + 0.01, *value[1][1:]], *value[2:]]
    return None


def _section_fields(name: str, model: type) -> list[tuple[str, Any, Any]]:
    """(dotted name, annotation, pydantic/dataclass owner) of every leaf field of a section."""
    out = []
    for key, info in model.model_fields.items():
        dotted = f"{name}.{key}"
        if info.annotation is Sensing:
            out += [(f"{dotted}.{f.name}", f.type, Sensing) for f in dataclasses.fields(Sensing)]
        else:
            out.append((dotted, info.annotation, model))
    return out


def _set(raw: dict[str, Any], dotted: str, value: Any) -> dict[str, Any]:
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in raw.items()}
    section, *path = dotted.split(".")
    node = out.setdefault(section, {})
    for key in path[:-1]:
        node[key] = dict(node.get(key, {}))
        node = node[key]
    node[path[-1]] = value
    return out


def _get(cfg: ScenarioConfig, dotted: str) -> Any:
    obj: Any = cfg
    for key in dotted.split("."):
        obj = getattr(obj, key)
    return obj


BASE_SENSING = {
    "velocity": "difference",
    "velocity_cutoff": 100.0,
    "delay": 1,
    "actuator_tau": 0.002,
    "torque_rate_limit": 1e4,
}


def _cases(tmp: Path) -> list[tuple[str, dict[str, Any], dict[str, Any]]]:
    """(field, base raw config, raw config with that field alone changed), for every field."""
    csv1, csv2 = _csv(tmp / "a.csv", 1.0), _csv(tmp / "b.csv", 1.5)
    files = {"CSV": csv1, "CSV2": csv2}
    plain = {"motion": SHORT, "simulation": {"sensing": BASE_SENSING}, "disturbance": {"seed": 3}}
    urdf = {**plain, "robot": {"name": URDF}}
    sections = {k: type(getattr(ScenarioConfig(), k)) for k in ScenarioConfig.model_fields if k != "motion"}
    fields = [f for k, m in sections.items() for f in _section_fields(k, m)]
    bases = [(f, urdf if f[0] in URDF_ONLY else plain) for f in fields]
    for kind, cls in kinds().items():
        raw = {k: files.get(v, v) if isinstance(v, str) else v for k, v in MOTION_BASES[kind].items()}
        bases += [(f, {**plain, "motion": raw}) for f in _section_fields("motion", cls)]
    out, missing = [], []
    for (dotted, annotation, _), base in bases:
        if dotted in NOT_NUMBERS:
            continue
        value = _get(ScenarioConfig.model_validate(base), dotted)
        new = ALTERNATIVES.get(dotted)
        new = files.get(new, new) if isinstance(new, str) else new
        if new is None:
            new = _generic(value, annotation)
        if new is None or new == value:
            missing.append(dotted)
            continue
        out.append(
            (
                f"{dotted} ({base['motion']['kind']})" if dotted.startswith("motion.") else dotted,
                base,
                _set(base, dotted, new),
            )
        )
    assert not missing, (
        f"no alternative value for {missing}: add one to ALTERNATIVES or a reason to NOT_NUMBERS"
    )
    return out


@pytest.fixture(scope="module")
def cases(tmp_path_factory):
    return _cases(tmp_path_factory.mktemp("fields"))


def test_every_config_field_changed_alone_changes_the_fingerprint(cases):
    prints: dict[str, str] = {}
    same = []
    for name, base, changed in cases:
        key = repr(sorted(base.items(), key=str))
        if key not in prints:
            prints[key] = ScenarioConfig.model_validate(base).build().fingerprint
        cfg = ScenarioConfig.model_validate(changed)
        if cfg.build().fingerprint == prints[key]:
            same.append(name)
    assert not same, f"changed alone, these fields leave the fingerprint as it was: {same}"
    assert len(cases) >= 40  # every section, every kind, the sensing options


@pytest.fixture(scope="module")
def short_scenario():
    return ScenarioConfig.model_validate({"motion": SHORT}).build()


#: Every quantity of a preset on, so that each of its fields reaches the realisation.
FULL = dataclasses.replace(
    PRESETS["paper"], q_quantum=1e-5, qd_quantum=1e-4, bump_rate=20.0, bump_shape="half_sine"
)


def _vary(value: Any) -> Any:
    if isinstance(value, tuple):
        return (value[0], value[1] * 1.5)
    if isinstance(value, str):
        return {"half_sine": "raised_cosine", "raised_cosine": "half_sine"}.get(value)
    if isinstance(value, float):
        return 3.0 * value if value else 1e-3
    return _generic(value, type(value))


def test_every_preset_field_changed_alone_changes_the_fingerprint(short_scenario):
    """The disturbance preset's fields (the quantisation steps among them) reach the digest."""
    s = short_scenario
    T, n, dt = len(s.reference.t), s.nominal.n, s.dt

    def fp(preset):
        dist = make_disturbance(preset, T=T, n=n, dt=dt, rng=np.random.default_rng(7))
        return Scenario(s.plant, s.nominal, s.reference, dist, s.simulation).fingerprint

    base = fp(FULL)
    same = []
    for f in dataclasses.fields(FULL):
        if f.name in ("name", "description"):
            continue
        new = _vary(getattr(FULL, f.name))
        assert new is not None and new != getattr(FULL, f.name), f"no alternative for preset field {f.name}"
        if fp(dataclasses.replace(FULL, **{f.name: new})) == base:
            same.append(f.name)
    assert not same, f"changed alone, these preset fields leave the fingerprint as it was: {same}"


def test_every_realisation_field_changed_alone_changes_the_fingerprint(short_scenario):
    """Every array of the realisation the simulator reads (``label`` is a name, ``dt`` is the motion's)."""
    s = short_scenario
    dist = make_disturbance(FULL, T=len(s.reference.t), n=s.nominal.n, dt=s.dt, rng=np.random.default_rng(7))
    base = Scenario(s.plant, s.nominal, s.reference, dist, s.simulation).fingerprint
    same = []
    for f in dataclasses.fields(Disturbance):
        if f.name in ("label", "dt"):
            continue
        arr = np.array(getattr(dist, f.name), dtype=float)
        arr.reshape(-1)[-1] = np.nextafter(arr.reshape(-1)[-1], np.inf)
        other = dataclasses.replace(dist, **{f.name: arr})
        if Scenario(s.plant, s.nominal, s.reference, other, s.simulation).fingerprint == base:
            same.append(f.name)
    assert not same, f"changed alone, these realisation fields leave the fingerprint as it was: {same}"


def test_every_model_and_motion_array_changed_alone_changes_the_fingerprint(short_scenario):
    s = short_scenario
    base = s.fingerprint
    same = []
    for role in ("plant", "nominal"):
        model = getattr(s, role)
        for name in ARRAY_FIELDS:
            arr = np.array(getattr(model, name), dtype=float)
            arr.reshape(-1)[0] = np.nextafter(arr.reshape(-1)[0], np.inf)
            changed = model.replace(**{name: arr})
            if s.replace(**{role: changed}).fingerprint == base:
                same.append(f"{role}.{name}")
    ref = s.reference
    for name in ("t", "q", "qd", "qdd"):
        arr = np.array(getattr(ref, name))
        arr.reshape(-1)[-1] = np.nextafter(arr.reshape(-1)[-1], np.inf)
        other = dataclasses.replace(ref, **{name: arr})
        if s.replace(reference=other).fingerprint == base:
            same.append(f"reference.{name}")
    assert not same, f"changed alone, these arrays leave the fingerprint as it was: {same}"
