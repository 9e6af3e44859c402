"""The ``armtune`` command line: thin commands over the library and the experiments.

Every :class:`~armtune.errors.ArmtuneError` becomes one line on stderr and exit status 2; ``--debug``
shows the traceback instead.
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from importlib import metadata
from typing import Any, TypeVar

import typer
from rich.console import Console
from rich.table import Table

from armtune._version import __version__
from armtune.errors import ArmtuneError

app = typer.Typer(
    name="armtune",
    help="Robot-arm trajectory tracking: model, simulate, control and tune (the I-DBO fuzzy-PD paper).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
console = Console()
err_console = Console(stderr=True)
_STATE: dict[str, bool] = {"debug": False}

F = TypeVar("F", bound=Callable[..., Any])


def handle_errors(func: F) -> F:
    """Turn library errors into one line and exit status 2 (a traceback only with ``--debug``)."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except ArmtuneError as exc:
            if _STATE["debug"]:
                raise
            err_console.print(f"[bold red]error:[/] {exc}", highlight=False, soft_wrap=True)
            raise typer.Exit(2) from None
        except KeyboardInterrupt:
            err_console.print("interrupted", highlight=False)
            raise typer.Exit(130) from None

    return wrapper  # type: ignore[return-value]


def _version_callback(value: bool) -> None:
    if value:
        console.print(f"armtune {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: bool = typer.Option(
        False, "--version", callback=_version_callback, is_eager=True, help="Print the version and exit."
    ),
    debug: bool = typer.Option(False, "--debug", help="Show tracebacks instead of one-line errors."),
) -> None:
    """armtune command line."""
    _STATE["debug"] = debug


BACKENDS = (
    "numpy",
    "scipy",
    "pin",
    "numba",
    "matplotlib",
    "pandas",
    "typer",
    "rich",
    "pydantic",
    "cma",
    "mujoco",
    "simpful",
)


@app.command()
@handle_errors
def info() -> None:
    """Print the robot, the installed back-ends and their versions."""
    import numpy as np

    from armtune.robot import fk, xarm6

    robot = xarm6()
    table = Table(title=f"{robot.name}: {robot.n} revolute joints, {robot.total_mass:.3f} kg moving")
    for col in ("joint", "mass [kg]", "limits [deg]", "effort [N m]", "speed [rad/s]"):
        table.add_column(col)
    for i in range(robot.n):
        table.add_row(
            robot.joint_names[i],
            f"{robot.masses[i]:.3f}",
            f"[{np.degrees(robot.lower[i]):.0f}, {np.degrees(robot.upper[i]):.0f}]",
            f"{robot.effort_limit[i]:g}",
            f"{robot.velocity_limit[i]:g}",
        )
    console.print(table)
    p = fk(robot, robot.q_zero)[:3, 3]
    console.print(f"flange at q = 0: ({p[0]:.4f}, {p[1]:.4f}, {p[2]:.4f}) m")
    console.print(f"source: {robot.source}", soft_wrap=True)
    versions = Table(title="back-ends")
    versions.add_column("package")
    versions.add_column("version")
    versions.add_row("python", sys.version.split()[0])
    versions.add_row("armtune", __version__)
    for name in BACKENDS:
        try:
            versions.add_row(name, metadata.version(name))
        except metadata.PackageNotFoundError:
            versions.add_row(name, "not installed")
    console.print(versions)


@app.command()
@handle_errors
def demo(
    out: str = typer.Option("results/demo", "--out", help="Folder for the tracking plot and metrics."),
    kp: float = typer.Option(100.0, help="Proportional gain of computed-torque PD [1/s^2]."),
    kd: float = typer.Option(20.0, help="Derivative gain [1/s]."),
    disturbance: str = typer.Option("paper", help="Disturbance preset: paper or none."),
    seed: int = typer.Option(0, help="Seed of the disturbance draw."),
) -> None:
    """Simulate the xArm6 following the paper's circle under computed-torque PD; write a tracking plot."""
    import json
    from pathlib import Path

    import numpy as np

    from armtune.controllers import ComputedTorquePD
    from armtune.disturbances import make_disturbance
    from armtune.robot import xarm6
    from armtune.sim import simulate
    from armtune.trajectories import paper_circle

    robot = xarm6()
    with console.status("building the reference (IK through the circle) and compiling the kernel..."):
        motion = paper_circle(robot)
        dist = make_disturbance(
            disturbance, T=len(motion.t), n=robot.n, dt=motion.dt, rng=np.random.default_rng(seed)
        )
        result = simulate(robot, motion, ComputedTorquePD(kp=kp, kd=kd), disturbance=dist, seed=seed)
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    plot = result.plot(folder / "tracking.png")
    table = Table(
        title=f"xArm6, paper circle, computed-torque PD (Kp={kp:g}, Kd={kd:g}), {disturbance} disturbance"
    )
    table.add_column("joint")
    for name in ("IAE [rad s]", "ISE [rad^2 s]", "IAE_sum [rad]", "max |e| [rad]"):
        table.add_column(name, justify="right")
    rows = {}
    for j in range(robot.n):
        values = [result.metrics[m][0, j] for m in ("IAE", "ISE", "IAE_sum", "max_abs_error")]
        rows[robot.joint_names[j]] = dict(
            zip(("IAE", "ISE", "IAE_sum", "max_abs_error"), values, strict=True)
        )
        table.add_row(robot.joint_names[j], *(f"{v:.4g}" for v in values))
    totals = [result.metric(m)[0] for m in ("IAE", "ISE", "IAE_sum", "max_abs_error")]
    table.add_row("total", *(f"{v:.4g}" for v in totals))
    console.print(table)
    (folder / "metrics.json").write_text(json.dumps({"status": result.status[0], "joints": rows}, indent=2))
    console.print(f"status: {result.status[0]}; plot: {plot}")


def _progress_bar() -> Any:
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    return Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeRemainingColumn(),
        console=err_console,
        transient=False,
    )


@app.command()
@handle_errors
def optimize(
    problem: str = typer.Option(
        "pressure-vessel", help="Problem name (engineering, '-paper' form, or benchmark)."
    ),
    algorithm: str = typer.Option("idbo", help="Registered algorithm name."),
    runs: int = typer.Option(30, help="Independent runs (SeedSequence(seed).spawn(runs))."),
    evals: int = typer.Option(15000, help="Objective evaluations per run."),
    seed: int = typer.Option(20250331, help="Root seed."),
    handling: str = typer.Option("deb", help="Constraint handling: deb, penalty, paper-penalty or death."),
    pop_size: int = typer.Option(30, "--pop-size", help="Population (DE and CMA-ES: 0 for their defaults)."),
    out: str = typer.Option(
        "", "--out", help="Results folder (default results/optimize/<problem>-<algorithm>)."
    ),
) -> None:
    """Run an optimiser N times on one problem; write parameters, runs, a summary and a convergence plot."""
    import csv
    import json
    from pathlib import Path

    from armtune.errors import ConfigError
    from armtune.optim import Termination, get_algorithm, get_handling, minimize
    from armtune.optim.stats import spawn_generators, summarize
    from armtune.plotting.optim import plot_convergence
    from armtune.problems import get_problem

    prob = get_problem(problem)
    strategy = get_handling(handling)
    Termination(max_evals=evals)
    spawn_generators(seed, runs)
    if pop_size < 0:
        raise ConfigError(f"--pop-size must be >= 0, got {pop_size}")
    params = {} if pop_size == 0 else {"pop_size": pop_size}
    alg = get_algorithm(algorithm, **params)
    folder = Path(out or f"results/optimize/{prob.name}-{alg.name}")
    folder.mkdir(parents=True, exist_ok=True)
    results = []
    with _progress_bar() as bar:
        task = bar.add_task(f"{alg.name} on {prob.name}", total=runs * evals)
        for i, rng in enumerate(spawn_generators(seed, runs)):
            base, best = i * evals, [float("inf")]

            def cb(info: Any, base: int = base, best: list[float] = best, i: int = i) -> None:
                best[0] = info.fitness
                bar.update(
                    task,
                    completed=base + info.n_evals,
                    description=f"{alg.name} on {prob.name} run {i + 1}/{runs}, best {info.fitness:.8g}",
                )

            results.append(minimize(prob, alg, rng=rng, max_evals=evals, handling=strategy, callback=cb))
            bar.update(task, completed=(i + 1) * evals)
    s = summarize(
        results, maximize=prob.maximize, value="f" if strategy.name in ("deb", "death") else "fitness"
    )
    resolved = {
        "problem": prob.name,
        "algorithm": alg.params(),
        "handling": strategy.params(),
        "runs": runs,
        "evals": evals,
        "seed": seed,
        "known_optimum": prob.f_opt,
        "summary": s.to_dict(),
    }
    (folder / "params.json").write_text(json.dumps(resolved, indent=1))
    with open(folder / "runs.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["run", "f", "fitness", "violation", "feasible", "n_evals", "wall_time_s", "x"])
        for i, r in enumerate(results):
            w.writerow(
                [
                    i,
                    repr(r.f),
                    repr(r.fitness),
                    repr(r.violation),
                    r.feasible,
                    r.n_evals,
                    r.wall_time,
                    " ".join(repr(float(v)) for v in r.x),
                ]
            )
    md = [
        f"# {alg.name} on {prob.name} ({strategy.name}), {runs} runs x {evals} evaluations, seed {seed}",
        "",
        "| best | worst | mean | median | std | feasible runs | known optimum |",
        "|---|---|---|---|---|---|---|",
        f"| {s.best:.10g} | {s.worst:.10g} | {s.mean:.10g} | {s.median:.10g} | {s.std:.4g} | "
        f"{s.n_feasible}/{s.n_runs} | {prob.f_opt if prob.f_opt is not None else '-'} |",
        "",
    ]
    if s.best_run >= 0:
        top = results[s.best_run]
        md.append(f"Best design (run {s.best_run}): x = {top.x.tolist()}, max violation {top.violation:.3g}.")
    (folder / "summary.md").write_text("\n".join(md) + "\n")
    optima = {prob.name: prob.f_opt} if prob.f_opt is not None and not prob.maximize else None
    plot_convergence(
        {prob.name: {alg.name: results}},
        folder / "convergence.png",
        optima=optima,
        maximize={prob.name: prob.maximize},
    )
    table = Table(title=f"{alg.name} on {prob.name} [{strategy.name}]: {runs} runs x {evals} evaluations")
    for col in ("best", "worst", "mean", "median", "std", "feasible", "known optimum"):
        table.add_column(col, justify="right")
    table.add_row(
        f"{s.best:.10g}",
        f"{s.worst:.10g}",
        f"{s.mean:.10g}",
        f"{s.median:.10g}",
        f"{s.std:.3g}",
        f"{s.n_feasible}/{s.n_runs}",
        "-" if prob.f_opt is None else f"{prob.f_opt:.10g}",
    )
    console.print(table)
    console.print(f"results: {folder}")


@app.command("bench-optimizers")
@handle_errors
def bench_optimizers(
    runs: int = typer.Option(30, help="Runs per algorithm, problem and handling."),
    evals: int = typer.Option(15000, help="Objective evaluations per run."),
    seed: int = typer.Option(20250331, help="Root seed."),
    out: str = typer.Option("results/table1", "--out", help="Results folder."),
    quick: bool = typer.Option(False, "--quick", help="3 runs x 3000 evaluations (a smoke test)."),
    workers: int = typer.Option(1, help="Worker processes (results do not depend on it)."),
    resume: bool = typer.Option(False, "--resume", help="Continue from the checkpoint in --out."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Discard an existing checkpoint in --out."),
    algorithms: str = typer.Option("", help="Comma-separated algorithms (default: all of Table 1)."),
    problems: str = typer.Option("", help="Comma-separated problems (default: the four of Table 1)."),
) -> None:
    """The whole Table 1: every optimiser, four engineering problems, Deb's rules and the paper's penalty."""
    from armtune.experiments.table1 import DEFAULT_ALGORITHMS, run_table1
    from armtune.problems import TABLE1_PROBLEMS

    if quick:
        runs, evals = 3, 3000
    algs = tuple(a.strip() for a in algorithms.split(",") if a.strip()) or DEFAULT_ALGORITHMS
    probs = tuple(p.strip() for p in problems.split(",") if p.strip()) or TABLE1_PROBLEMS
    with _progress_bar() as bar:
        task = bar.add_task("table 1", total=None)

        def progress(p: Any) -> None:
            bar.update(
                task,
                total=p.total,
                completed=p.done,
                description=f"{p.handling} {p.problem} {p.algorithm}: best {p.best:.10g}",
            )

        res = run_table1(
            out,
            algorithms=algs,
            problems=probs,
            runs=runs,
            evals=evals,
            seed=seed,
            resume=resume,
            overwrite=overwrite,
            workers=workers,
            progress=progress,
        )
    for h in res.config.handling:
        table = Table(
            title=f"Table 1, {h}: best " + ("f over feasible runs" if h == "deb" else "penalised value")
        )
        table.add_column("problem")
        for a in res.config.algorithms:
            table.add_column(a, justify="right")
        table.add_column("paper", justify="right")
        for p in res.config.problems:
            rows = [res.row(h, p, a) for a in res.config.algorithms]
            cells = [f"{r['best' if h == 'deb' else 'best_fitness']:.8g}" for r in rows]
            table.add_row(p, *cells, f"{rows[0]['paper_value']:.10g}")
        console.print(table)
    console.print(f"results: {res.out_dir} ({', '.join(sorted(p.name for p in res.files.values()))})")


if __name__ == "__main__":  # pragma: no cover
    app()
