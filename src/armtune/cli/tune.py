"""``armtune tune``: tune a controller's gains on a scenario (one objective, robust or Pareto)."""

from __future__ import annotations

from typing import Any

import typer
from rich.table import Table

from armtune._io import atomic_write_json
from armtune.cli.app import app, console, err_console, handle_errors, saved_on_stop, stop_status
from armtune.cli.options import OptionGroup, expand_groups, unset_option
from armtune.cli.progress import _progress_bar
from armtune.cli.simulate import (
    _SCENARIO,
    _T4,
    CONTROLLERS,
    ScenarioFlags,
    _controller,
    _given,
)
from armtune.uncertainty import RANGE_FLAGS, RANGES


def _range_option(name: str) -> Any:
    unit, what = RANGES[name]
    return unset_option(
        f"--robust: the {what}, uniform in LOW,HIGH [{unit}] per draw (default: off).",
        f"--{RANGE_FLAGS[name]}",
    )


_RANGE = {name: _range_option(name) for name in RANGES}


@app.command()
@handle_errors
@expand_groups
def tune(
    file: str = typer.Argument(
        None,
        help="A TOML file with the scenario's sections (robot, plant, motion, disturbance, simulation) and "
        "a tuning section: tunes that arm, writes gains.json and a report (the options below are then the "
        "file's; only --out and --resume apply).",
        show_default=False,
    ),
    controller: str = typer.Option("fuzzy-pd", help=f"One of {', '.join(CONTROLLERS)}."),
    optimizer: str = unset_option(
        "Registered optimiser (default idbo-tuning, the I-DBO that pins no gain; the paper's idbo, "
        "dbo, gwo, bka, pso, de, cmaes...)."
    ),
    budget: int = unset_option(
        "Closed-loop simulations (default: population x (iterations + 1) of the table4 schema)."
    ),
    population: int = unset_option(f"Population size ({_T4})."),
    per_joint: bool = typer.Option(False, "--per-joint", help="Tune a (Kp, Kd) pair per joint (12-D)."),
    tune_rules: bool = typer.Option(
        False, "--tune-rules", help="Also tune the fuzzy rule levels (symmetric tables, 24 more dimensions)."
    ),
    cost: str = unset_option(f"Cost metric: IAE_sum (the authors' code), IAE, ISE, ... ({_T4})."),
    effort_weight: float = unset_option(f"Weight of the control effort in the cost ({_T4})."),
    rules: str = unset_option("Fuzzy rule table of the fuzzy controllers (default: the table4 schema's)."),
    scene: ScenarioFlags = OptionGroup(ScenarioFlags),
    seed: int = unset_option(f"Seed of the optimiser ({_T4})."),
    disturbance_seed: int = unset_option(f"Seed of the disturbance draw ({_SCENARIO})."),
    out: str = typer.Option("results/tune", "--out", help="Results folder (checkpoint inside)."),
    resume: bool = typer.Option(False, "--resume", help="Continue a stopped run from its checkpoint."),
    pareto: bool = typer.Option(
        False,
        "--pareto",
        help="The Pareto front of --objectives by NSGA-II (pymoo) instead (--optimizer, --cost unused).",
    ),
    objectives: str = typer.Option(
        "IAE,torque_rate_sq",
        help="The two objectives of --pareto, comma-separated (e.g. IAE,feedback_effort_sq).",
    ),
    robust: int = typer.Option(
        0,
        "--robust",
        help="K > 0: the cost over K disturbance and mass-mismatch draws, simulated in one batch.",
    ),
    risk: str = typer.Option("mean", help="How --robust reduces the K costs: mean or cvar."),
    alpha: float = typer.Option(0.9, help="CVaR level of --risk cvar, in [0, 1)."),
    mass_spread: float = typer.Option(0.1, help="--robust link mass factors uniform in [1 - s, 1 + s]."),
    payload_mass: str = _RANGE["payload_mass"],
    payload_offset: str = _RANGE["payload_offset"],
    delay_range: str = _RANGE["delay"],
    lag_range: str = _RANGE["actuator_tau"],
    friction_scale: str = _RANGE["friction_scale"],
    no_requirements: bool = typer.Option(
        False, "--no-requirements", help="Tune the cost alone, without the margin requirements."
    ),
    phase_margin_min: float = typer.Option(45.0, help="Required phase margin of every joint loop [deg]."),
    gain_margin_min: float = typer.Option(6.0, help="Required gain margin of every joint loop [dB]."),
    disk_margin_min: float = unset_option(
        "Required balanced disk margin (python-control's disk_margins) [-]."
    ),
    ms_max: float = unset_option("Largest sensitivity peak max |S| [-]."),
    requirements_mode: str = typer.Option(
        "constraint", help="The requirements as hard constraints ('constraint') or a cost 'penalty'."
    ),
    sensing: str = unset_option(
        "'realistic': the realistic loop of table4-v2 (the differenced encoder through a 40 Hz "
        "second-order velocity filter, 2 samples of delay, a 2 ms actuator lag); default: the scenario "
        "schema's sensing.",
    ),
    filter_cutoff: str = unset_option(
        "Tune the velocity filter's cutoff with the gains, within LOW,HIGH [Hz] (needs a differenced "
        "velocity estimate: --sensing realistic).",
    ),
    noise_weight: float = unset_option(
        "--filter-cutoff: weight of the velocity noise the filter passes, sum_j Kd_j^2 var_v_j, in "
        "the cost (default 0.01).",
    ),
) -> None:
    """Tune a controller's gains: on FILE's scenario (your arm), or with the options on the paper's circle.

    By default every joint loop must meet PM >= 45 deg and GM >= 6 dB at the smallest, median and
    largest inertia along the path (and on every --robust draw), as hard constraints, and where the
    derived box reaches past what the simulation step resolves, so must the step; the result names the
    requirement that limits the gains and warns of a gain within 2% of its range from a bound.
    --no-requirements tunes the cost alone. --pareto writes the front (pareto.csv, pareto.json,
    pareto.png); --robust K tunes the mean or CVaR over K draws (the disturbance preset and seed are
    the scenario's) and writes robust.png/csv; --filter-cutoff LOW,HIGH also tunes the velocity
    filter's cutoff, the noise it passes priced by --noise-weight.
    """
    import warnings
    from pathlib import Path

    import numpy as np

    from armtune.analysis.requirements import LoopRequirements, Requirements
    from armtune.config_files import validate
    from armtune.plotting.optim import plot_best_cost
    from armtune.results.tunefile import filter_record
    from armtune.sim.scenario import ScenarioConfig
    from armtune.tuning.problem import DEFAULT_ALGORITHM, BoundWarning, Cost, GainSpace
    from armtune.tuning.problem import tune as run_tune
    from armtune.tuning.robust import Robustness, RobustScenario
    from armtune.tuning.sections import ControllerSection, OptimizerSection
    from armtune.uncertainty import parse_range

    ranges = {
        "payload_mass": payload_mass,
        "payload_offset": payload_offset,
        "delay": delay_range,
        "actuator_tau": lag_range,
        "friction_scale": friction_scale,
    }
    if file is not None:
        flags = {
            "--optimizer": optimizer, "--budget": budget, "--population": population, "--cost": cost,
            "--effort-weight": effort_weight, "--rules": rules, "--robot": scene.robot,
            "--armature": scene.armature, "--viscous": scene.viscous, "--coulomb": scene.coulomb,
            "--disturbance": scene.disturbance, "--seed": seed,
            "--disturbance-seed": disturbance_seed, "--sensing": sensing, "--filter-cutoff": filter_cutoff,
            "--noise-weight": noise_weight,
        }  # fmt: skip
        given = [k for k, v in flags.items() if v is not None]
        given += [k for k, v in (("--per-joint", per_joint), ("--tune-rules", tune_rules)) if v]
        robust_flags = {"--robust", *(f"--{f}" for f in RANGE_FLAGS.values())}
        given += [k for k, v in (("--pareto", pareto), ("--robust", robust)) if v]
        given += [f"--{RANGE_FLAGS[k]}" for k, v in ranges.items() if v is not None]
        given += ["--controller"] if controller != "fuzzy-pd" else []
        given += [k for k, v in (("--no-requirements", no_requirements),) if v]
        given += [
            k for k, v in (("--disk-margin-min", disk_margin_min), ("--ms-max", ms_max)) if v is not None
        ]
        given += ["--phase-margin-min"] if phase_margin_min != 45.0 else []
        given += ["--gain-margin-min"] if gain_margin_min != 6.0 else []
        given += ["--requirements-mode"] if requirements_mode != "constraint" else []
        if given:
            from armtune.errors import ConfigError

            section = {
                "--filter-cutoff": "[filter]",
                "--noise-weight": "[filter]",
                "--sensing": "[simulation.sensing]",
            }
            margins = ("--no-requirements", "--phase-margin-min", "--gain-margin-min", "--disk-margin-min")
            section |= dict.fromkeys((*margins, "--ms-max", "--requirements-mode"), "[requirements]")
            where = section.get(given[0], "[robust]" if given[0] in robust_flags else "[tuning]")
            raise ConfigError(
                f"{file}: {given[0]} is set by the file's {where} section, not on the command line"
            )
        _tune_file(file, out, resume)
        return
    requirements = (
        None
        if no_requirements
        else Requirements(phase_margin_min, gain_margin_min, disk_margin_min, ms_max, requirements_mode)
    )
    scenario = scene.scenario(disturbance_seed)
    if sensing is not None:
        scenario = scenario.with_options(sensing=_sensing(sensing))
    design = _filter_design(filter_cutoff, noise_weight, scenario)
    o = validate(
        OptimizerSection,
        _given(name=optimizer, population=population, seed=seed, cost=cost, effort_weight=effort_weight),
        "(command-line options)",
        None,
    )
    named = optimizer is not None
    optimizer, population, seed, cost, effort_weight = o.name, o.population, o.seed, o.cost, o.effort_weight
    if not named:
        optimizer = DEFAULT_ALGORITHM
    budget = o.population * (o.iterations + 1) if budget is None else budget
    drawn = ScenarioConfig().disturbance
    rob = (
        Robustness(
            draws=robust,
            mass_spread=mass_spread,
            preset=drawn.preset if scene.disturbance is None else scene.disturbance,
            seed=drawn.seed if disturbance_seed is None else disturbance_seed,
            risk=risk,
            alpha=alpha,
            **{k: parse_range(k, v) for k, v in ranges.items()},
        )
        if robust
        else None
    )
    base = ControllerSection()
    template = _controller(controller, base.kp, base.kd, rules, scenario)
    space = GainSpace(template, per_joint=per_joint, tune_rules=tune_rules, velocity_filter=design)
    folder = Path(out)
    console.print(
        f"requirements: {requirements.describe()}"
        if requirements is not None
        else "requirements: off (--no-requirements): the gains are not checked for margins"
    )
    common = {
        "rng": np.random.default_rng(seed),
        "seed": seed,
        "resume": resume,
        "robust": rob,
        "requirements": requirements,
    }
    if pareto:
        _tune_pareto(scenario, space, objectives, population, budget, folder, out, **common)
        return
    from armtune.tuning.problem import UNSIMULATED

    with _progress_bar() as bar:
        task = bar.add_task(f"tuning {controller} with {optimizer}", total=budget)

        def progress(info: Any) -> None:
            best = f"{info.f:.6g}" if info.f < UNSIMULATED else "none simulated yet"
            bar.update(
                task,
                completed=min(info.n_evals, budget),
                description=f"tuning {controller} with {optimizer}: best {cost} {best}",
            )

        with saved_on_stop(f"armtune tune --out {out}"), warnings.catch_warnings():
            warnings.simplefilter("ignore", BoundWarning)  # printed below from the result
            res = run_tune(
                scenario,
                space,
                algorithm=optimizer,
                population=population,
                max_evals=budget,
                cost=Cost(cost, effort_weight=effort_weight),
                checkpoint=folder / "checkpoint.json",
                callback=progress,
                **common,
            )
    limits = {"active": list(res.active), "at_bounds": list(res.at_bounds)}
    velocity = filter_record(scenario.options.sensing if res.sensing is None else res.sensing, design)
    record = res.as_dict() | limits | {"velocity_filter": velocity, "timing": res.timing()}
    atomic_write_json(folder / "tuning.json", record)
    evals, best = res.convergence()
    plot_best_cost(evals, best, folder / "convergence.png", label=optimizer, ylabel=f"best {cost}")
    tuned = scenario if res.sensing is None else scenario.with_options(sensing=res.sensing)
    draws = None if rob is None else RobustScenario(tuned, rob)
    tuned.preflight([res.controller])
    final = tuned.simulate([res.controller], record=True)
    final.plot(folder / "tracking.png")
    table = Table(title=f"tuned {controller} ({optimizer}, {res.optimizer.n_evals} evaluations)")
    table.add_column("parameter")
    table.add_column("value", justify="right")
    for name, value in zip(res.names, res.x, strict=True):
        table.add_row(name, f"{value:.4f}")
    if res.sensing is not None:
        table.add_row("velocity filter cutoff \\[Hz]", f"{res.sensing.velocity_cutoff:.4g}")
    table.add_row(f"cost ({cost})", f"{res.cost:.6g}")
    table.add_row("IAE \\[rad s]", f"{final.metric('IAE')[0]:.6g}")
    checks = LoopRequirements(
        requirements or Requirements(),
        tuned,
        template,
        None if draws is None else draws.plants,
        loops=None if draws is None else draws.loops,
    )
    m = checks.margins([res.controller])
    every = "" if draws is None else f" (over {draws.draws} draws)"
    table.add_row(f"smallest phase margin{every} \\[deg]", f"{float(m.phase_margin.min()):.2f}")
    table.add_row("smallest |gain margin| \\[dB]", f"{float(abs(m.gain_margin_db).min()):.2f}")
    if requirements is not None:
        table.add_row("meets the requirements", "yes" if res.feasible else "NO")
    table.add_row("wall time \\[s]", f"{res.wall_time:.1f}")
    files = "tuning.json, convergence.png, tracking.png, checkpoint.json"
    if draws is not None:
        from armtune._io import atomic_write_text
        from armtune.plotting.robust import plot_draw_costs

        draws = draws.draw_values([res.controller], Cost(cost, effort_weight=effort_weight))[0]
        lines = ["draw,cost", *(f"{k},{float(v)!r}" for k, v in enumerate(draws))]
        atomic_write_text(folder / "robust.csv", "\n".join(lines) + "\n")
        plot_draw_costs({"tuned": draws}, folder / "robust.png", alpha=alpha, ylabel=cost)
        table.add_row(f"{cost} over draws: min / max", f"{draws.min():.6g} / {draws.max():.6g}")
        files += ", robust.csv, robust.png"
    console.print(table)
    _print_limits(res.active, res.at_bounds, requirements is not None)
    console.print(f"results: {folder} ({files})")


def _sensing(name: str) -> Any:
    """The sensing named by ``--sensing``."""
    from armtune.errors import ConfigError

    if name != "realistic":
        raise ConfigError(f"--sensing = {name!r}: must be 'realistic' (or left out: the scenario schema's)")
    from armtune.sim.sensing import REALISTIC

    return REALISTIC


def _filter_design(cutoff: str | None, noise_weight: float | None, scenario: Any) -> Any:
    """The :class:`~armtune.tuning.velocity_filter.FilterDesign` of ``--filter-cutoff LOW,HIGH`` and
    ``--noise-weight`` at the scenario's filter order, or None without ``--filter-cutoff``."""
    from armtune.errors import ConfigError, OptimizationError
    from armtune.tuning.velocity_filter import DEFAULT_NOISE_WEIGHT, FilterDesign

    if cutoff is None:
        if noise_weight is not None:
            raise ConfigError(
                "--noise-weight is the cost of a tuned filter: give --filter-cutoff LOW,HIGH too"
            )
        return None
    try:
        low, high = (float(v) for v in cutoff.split(","))
    except ValueError:
        raise ConfigError(f"--filter-cutoff = {cutoff!r}: give two numbers LOW,HIGH [Hz]") from None
    s = scenario.options.sensing
    if not s.difference:
        raise ConfigError(
            f"--filter-cutoff {cutoff}: tuning the velocity filter needs a filtered velocity estimate, and "
            f"the scenario's velocity is {s.velocity!r}: add --sensing realistic (the differenced encoder)"
        )
    weight = DEFAULT_NOISE_WEIGHT if noise_weight is None else noise_weight
    try:
        return FilterDesign((low, high), s.velocity_order, weight)
    except OptimizationError as exc:
        flag = "--noise-weight" if "noise_weight" in str(exc) else "--filter-cutoff"
        value = weight if flag == "--noise-weight" else cutoff
        raise ConfigError(f"{flag} = {value!r}: {str(exc).split(': ', 1)[-1]}") from None


def _print_limits(active: Any, at_bounds: Any, required: bool = True) -> None:
    """One line per active requirement (or that none is) and per gain at a bound of the box."""
    for line in active:
        console.print(f"active: {line}", highlight=False, soft_wrap=True)
    if required and not active:
        console.print(
            "active: no requirement within 2% of its bound (the search ended inside the region "
            "meeting them; more evaluations may lower the cost)",
            highlight=False,
            soft_wrap=True,
        )
    for line in at_bounds:
        err_console.print(f"warning: {line}", highlight=False, soft_wrap=True)


def _tune_file(file: str, out: str, resume: bool) -> None:
    """``armtune tune FILE``: :func:`armtune.results.tunefile.tune_file`, then its gains and files."""
    from armtune.results.tunefile import tune_file
    from armtune.tuning.problem import UNSIMULATED

    with _progress_bar() as bar:
        task = bar.add_task(f"tuning {file}", total=None)

        def progress(info: Any) -> None:
            best = f"{info.f:.6g}" if info.f < UNSIMULATED else "none simulated yet"
            bar.update(task, completed=info.n_evals, description=f"tuning {file}: best {best}")

        try:
            res = tune_file(file, out, resume=resume, callback=progress)
        except KeyboardInterrupt as exc:
            err_console.print(f"stopped; resume with: armtune tune {file} --out {out} --resume")
            raise typer.Exit(stop_status(exc)) from None
    g = res.gains
    ku, du = g["controller"]["units"]["kp"], g["controller"]["units"]["kd"]
    robot = res.scenario.nominal
    table = Table(
        title=f"{robot.name}: tuned {res.config.tuning.controller} "
        f"({res.tuning.optimizer.n_evals} evaluations)"
    )
    for col in (
        "joint",
        f"Kp [{ku}]",
        f"Kd [{du}]",
        "IAE [rad s]",
        "min phase margin [deg]",
        "min gain margin [dB]",
    ):
        wide = max(len(n) for n in robot.joint_names) if col == "joint" else None
        table.add_column(col, justify="left" if col == "joint" else "right", min_width=wide)
    for j, name in enumerate(robot.joint_names):
        rows = [r for r in g["margins"] if r["joint"] == name]
        table.add_row(
            name,
            f"{g['gains'][name]['kp']['value']:.6g}",
            f"{g['gains'][name]['kd']['value']:.6g}",
            f"{g['tracking']['joints'][j]['IAE']:.4g}",
            f"{min(r['phase_margin_deg'] for r in rows):.3g}",
            f"{min(r['gain_margin_db'] for r in rows):.3g}",
        )
    console.print(table)
    req = g["requirements"]
    if not req["enforced_by_tuner"]:
        console.print(
            f"requirements: off ([requirements] enabled = false in {file}): the gains are tuned on the "
            "cost alone and only checked below",
            highlight=False,
            soft_wrap=True,
        )
    met = "met" if req["met"] else "NOT met on every joint and case"
    console.print(
        f"margins >= {req['phase_margin_min_deg']:g} deg, {req['gain_margin_min_db']:g} dB: {met}",
        highlight=False,
    )
    f = g["velocity_filter"]
    if f["tuned"]:
        lo, hi = f["cutoff_bounds"]["value"]
        console.print(
            f"velocity filter: cutoff {f['cutoff']['value']:.4g} Hz (order {f['order']}), tuned within "
            f"[{lo:g}, {hi:g}] Hz",
            highlight=False,
        )
    if g["robust"] is not None:
        console.print(
            f"robust: {g['robust']['describe']}; the margins above are the worst over the draws "
            "(each draw's in margins_draws.csv)",
            highlight=False,
            soft_wrap=True,
        )
    _print_limits(req["active"], req["at_bounds"], req["enforced_by_tuner"])
    if res.ignored:
        console.print(f"not used from {file}: {', '.join(res.ignored)}", highlight=False, soft_wrap=True)
    console.print(
        f"results: {res.out_dir} (gains.json, tune.md, report.html)", highlight=False, soft_wrap=True
    )


def _tune_pareto(
    scenario: Any,
    space: Any,
    objectives: str,
    population: int,
    budget: int,
    folder: Any,
    out: str,
    **common: Any,
) -> None:
    """``armtune tune --pareto``: :func:`armtune.tuning.pareto.tune_pareto`, then its files and table;
    ``common``: the keywords it shares with :func:`armtune.tuning.problem.tune` (generator, seed,
    resume, robustness, requirements)."""
    from armtune.tuning.pareto import tune_pareto

    names = [o.strip() for o in objectives.split(",") if o.strip()]
    with _progress_bar() as bar:
        task = bar.add_task("NSGA-II Pareto front", total=budget)

        def progress(p: Any) -> None:
            bar.update(
                task, completed=min(p.n_evals, budget), description=f"NSGA-II: front of {p.front_size}"
            )

        with saved_on_stop(f"armtune tune --pareto --out {out}"):
            res = tune_pareto(
                scenario,
                space,
                names,
                pop_size=population,
                max_evals=budget,
                checkpoint=folder / "pareto-checkpoint.json",
                callback=progress,
                **common,
            )
    res.to_frame().to_csv(folder / "pareto.csv", index=False)
    atomic_write_json(folder / "pareto.json", res.as_dict())
    res.plot(folder / "pareto.png")
    table = Table(title=f"Pareto front ({res.evaluations} evaluations, {len(res.F)} points)")
    for name in res.names:
        table.add_column(name, justify="right")
    for name, unit in zip(res.objectives, res.units, strict=True):
        table.add_column(f"{name} [{unit}]" if unit else name, justify="right")
    table.add_column("knee")
    for i, (x, f) in enumerate(zip(res.x, res.F, strict=True)):
        table.add_row(*(f"{v:.4f}" for v in x), *(f"{v:.6g}" for v in f), "*" if i == res.knee else "")
    console.print(table)
    console.print(f"results: {folder} (pareto.csv, pareto.json, pareto.png, pareto-checkpoint.json)")
