"""``armtune simulate``: one closed-loop simulation from options or a scenario file."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import typer
from rich.table import Table

from armtune._io import atomic_write_json
from armtune.cli.app import app, console, handle_errors
from armtune.cli.options import OptionGroup, expand_groups, unset_option

CONTROLLERS = ("pd", "cascade", "fuzzy-pd", "cascade-fuzzy", "ij-pd")


def _gains(text: str, name: str) -> Any:
    """A scalar or a comma-separated per-joint list of gains."""
    from armtune.errors import ControllerError

    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ControllerError(f"--{name} must be a number or a comma-separated list, got {text!r}") from None
    if not values:
        raise ControllerError(f"--{name} is empty")
    return values[0] if len(values) == 1 else values


def _given(**values: Any) -> dict[str, Any]:
    """The options given on the command line (None: left to the schema's default)."""
    return {k: v for k, v in values.items() if v is not None}


def _scenario(
    robot: str | None,
    armature: float | None,
    viscous: float | None,
    coulomb: float | None,
    disturbance: str | None,
    seed: int | None,
) -> Any:
    """The scenario of the command line's settings (the rest: the ScenarioConfig's defaults)."""
    from armtune.config_files import validate
    from armtune.sim.scenario import ScenarioConfig

    data = {
        "robot": _given(name=robot, armature=armature),
        "plant": _given(viscous=viscous, coulomb=coulomb),
        "disturbance": _given(preset=disturbance, seed=seed),
    }
    return validate(ScenarioConfig, data, "(command-line options)", None).build()


def _controller(kind: str, kp: Any, kd: Any, rules: str | None, scenario: Any) -> Any:
    """The command line's controller; a fuzzy one is scaled from a run of its base as Table 4 does,
    with the table4 schema's ``[fuzzy]`` settings (``rules`` None: its default table)."""
    from armtune.config_files import validate
    from armtune.control import CascadePD, ComputedTorquePD, IndependentJointPD
    from armtune.errors import ControllerError
    from armtune.tuning.recipes import fuzzy_from_pd_run
    from armtune.tuning.sections import FuzzySection

    if kind not in CONTROLLERS:
        raise ControllerError(f"unknown controller {kind!r}; use one of {', '.join(CONTROLLERS)}")
    if kind == "ij-pd":
        return IndependentJointPD(kp=kp, kd=kd)
    base = CascadePD(kp=kp, kd=kd) if kind.startswith("cascade") else ComputedTorquePD(kp=kp, kd=kd)
    if "fuzzy" not in kind:
        return base
    fz = validate(FuzzySection, {} if rules is None else {"rules": rules}, "(command-line options)", None)
    return fuzzy_from_pd_run(scenario, base, **fz.scheduler())[0]


_SCENARIO = "default: the scenario schema's, 'armtune config show table4'"
_T4 = "default: the table4 schema's"


@dataclass(frozen=True)
class ScenarioFlags:
    """The scenario's command-line options, None: the scenario schema's default (see
    :mod:`armtune.cli.options`)."""

    robot: str = unset_option(f"Robot: 'xarm6' or the path of a URDF file ({_SCENARIO}).")
    armature: float = unset_option(f"Reflected rotor inertia on every joint [kg m^2] ({_SCENARIO}).")
    viscous: float = unset_option(
        f"Unmodelled viscous joint friction of the plant [N m s/rad] ({_SCENARIO})."
    )
    coulomb: float = unset_option(f"Unmodelled Coulomb joint friction of the plant [N m] ({_SCENARIO}).")
    disturbance: str = unset_option(f"Disturbance preset: paper or none ({_SCENARIO}).")

    def scenario(self, seed: int | None) -> Any:
        """The scenario of these options and the disturbance ``seed``."""
        return _scenario(self.robot, self.armature, self.viscous, self.coulomb, self.disturbance, seed)


@app.command("simulate")
@handle_errors
@expand_groups
def simulate_cmd(
    controller: str = typer.Option("pd", help=f"One of {', '.join(CONTROLLERS)}."),
    kp: str = unset_option(f"Kp: a number or one per joint, comma-separated ({_T4} [controller])."),
    kd: str = unset_option(f"Kd: a number or one per joint, comma-separated ({_T4} [controller])."),
    rules: str = unset_option(
        "Fuzzy rule table: critical, overdamped or a .toml/.csv/.fis/.fll path "
        "(default: the table4 schema's)."
    ),
    scene: ScenarioFlags = OptionGroup(ScenarioFlags),
    seed: int = unset_option(f"Seed of the disturbance draw ({_SCENARIO})."),
    out: str = typer.Option("results/simulate", "--out", help="Results folder."),
    as_json: bool = typer.Option(False, "--json", help="Print the metrics as JSON only."),
) -> None:
    """Simulate one controller on the paper's circle (Table 4 scenario); write plot and metrics."""
    import json
    from pathlib import Path

    from armtune.tuning.sections import ControllerSection

    scenario = scene.scenario(seed)
    gains = ControllerSection()
    kp_ = gains.kp if kp is None else _gains(kp, "kp")
    kd_ = gains.kd if kd is None else _gains(kd, "kd")
    ctrl = _controller(controller, kp_, kd_, rules, scenario)
    scenario.preflight([ctrl])
    res = scenario.simulate([ctrl], record=True)
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    names = ("IAE", "ISE", "IAE_sum", "ISE_sum", "ITAE", "max_abs_error")
    data = {
        "controller": ctrl.describe(),
        "status": res.status[0],
        "totals": {m: float(res.metric(m)[0]) for m in names},
        "joints": {m: res.metric(m, total=False)[0].tolist() for m in names},
        "saturation_time_s": res.saturation_time[0].tolist(),
    }
    atomic_write_json(folder / "metrics.json", data)
    res.plot(folder / "tracking.png")
    if as_json:
        console.print_json(json.dumps(data))
        return
    table = Table(title=ctrl.describe())
    table.add_column("metric")
    for j in range(res.q_ref.shape[1]):
        table.add_column(f"joint {j + 1}", justify="right")
    table.add_column("total", justify="right")
    for m in names:
        table.add_row(m, *(f"{v:.4g}" for v in data["joints"][m]), f"{data['totals'][m]:.4g}")
    console.print(table)
    from armtune.experiments.table4 import outcome

    console.print(f"status: {outcome(res)}; results: {folder} (tracking.png, metrics.json)")
