"""The ``armtune`` command line: thin commands over the library and the experiments.

Every :class:`~armtune.errors.ArmtuneError`, and a file the system refuses to read or write, becomes one
line on stderr and exit status 2; ``--debug`` shows the traceback instead. SIGTERM stops a command as
Ctrl-C does (exit status 143; Ctrl-C: 130).
"""

from __future__ import annotations

import errno
import functools
import signal
import sys
import threading
from collections.abc import Callable
from typing import Any, TypeVar

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from armtune._io import DEPENDENCIES, REFERENCE_PACKAGES, atomic_write_json, runtime_versions
from armtune._version import __version__
from armtune.errors import ArmtuneError, Terminated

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
    """Turn library errors into one line and exit status 2 (a traceback only with ``--debug``), and
    SIGTERM during the command into :class:`~armtune.errors.Terminated` (handled as Ctrl-C)."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        main = threading.current_thread() is threading.main_thread()
        previous = signal.signal(signal.SIGTERM, _terminate) if main else None
        try:
            return func(*args, **kwargs)
        except ArmtuneError as exc:
            if _STATE["debug"]:
                raise
            err_console.print(f"[bold red]error:[/] {escape(str(exc))}", highlight=False, soft_wrap=True)
            raise typer.Exit(2) from None
        except OSError as exc:
            if _STATE["debug"]:
                raise
            err_console.print(
                f"[bold red]error:[/] {escape(os_error_line(exc))}", highlight=False, soft_wrap=True
            )
            raise typer.Exit(2) from None
        except KeyboardInterrupt as exc:
            err_console.print(stop_word(exc), highlight=False)
            raise typer.Exit(stop_status(exc)) from None
        finally:
            if main:
                signal.signal(signal.SIGTERM, previous)

    return wrapper  # type: ignore[return-value]


def os_error_line(exc: OSError) -> str:
    """One line for a file the system refused: the file, the reason and the errno's name."""
    code = errno.errorcode.get(exc.errno or 0, "")
    what = f"{exc.strerror or exc}" + (f" ({code})" if code else "")
    return f"{exc.filename}: {what}" if exc.filename else what


def stop_word(exc: BaseException) -> str:
    """``terminated`` for SIGTERM, ``interrupted`` for Ctrl-C."""
    return "terminated" if isinstance(exc, Terminated) else "interrupted"


def stop_status(exc: BaseException) -> int:
    """The exit status of a stopped command: 143 for SIGTERM (128 + 15), 130 for Ctrl-C (128 + 2)."""
    return 128 + (signal.SIGTERM if isinstance(exc, Terminated) else signal.SIGINT)


def _terminate(signum: int, frame: Any) -> None:
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # a second SIGTERM ends the process at once
    raise Terminated()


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
    for name, version in runtime_versions(DEPENDENCIES + REFERENCE_PACKAGES).items():
        versions.add_row(name, version)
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
    atomic_write_json(folder / "metrics.json", {"status": result.status[0], "joints": rows})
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


# --- reproduce, run, config (issue 6) --------------------------------------------------------
class _StepBars:
    """Rich progress bars for :class:`~armtune.experiments.runner.StepProgress` events: one bar per
    experiment, restarted (with its ETA) at every new step; the best cost so far beside it."""

    def __init__(self, progress: Any) -> None:
        self.progress = progress
        self.tasks: dict[str, Any] = {}
        self.steps: dict[str, str] = {}

    def __call__(self, p: Any) -> None:
        best = f"best {p.best_label} {p.best:.6g}".replace("  ", " ") if p.best is not None else ""
        fields = {"exp": p.experiment, "best": best}
        task = self.tasks.get(p.experiment)
        if task is None:
            self.tasks[p.experiment] = self.progress.add_task(p.detail, total=p.total, **fields)
        elif p.step == "done":
            self.progress.update(task, total=1, completed=1, description=p.detail, **fields)
            self.progress.console.print(f"{p.experiment}: {p.detail}", highlight=False, markup=False)
        elif self.steps.get(p.experiment) != p.step:
            self.progress.reset(task, total=p.total, completed=p.done or 0, description=p.detail, **fields)
        else:
            self.progress.update(task, total=p.total, completed=p.done or 0, description=p.detail, **fields)
        self.steps[p.experiment] = p.step


class _StepLines:
    """Without a terminal (logs, pipes): one line per new step and per finished experiment."""

    def __init__(self) -> None:
        self.steps: dict[str, str] = {}

    def __call__(self, p: Any) -> None:
        if self.steps.get(p.experiment) != p.step:
            err_console.print(f"{p.experiment}: {p.detail}", highlight=False, markup=False, soft_wrap=True)
        self.steps[p.experiment] = p.step


def _step_bars() -> Any:
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    return Progress(
        TextColumn("[bold]{task.fields[exp]:<6}"),
        TextColumn("{task.description}"),
        BarColumn(bar_width=24),
        MofNCompleteColumn(),
        TextColumn("{task.fields[best]}"),
        TimeElapsedColumn(),
        TextColumn("eta"),
        TimeRemainingColumn(),
        console=err_console,
        transient=True,
    )


def _print_summaries(summaries: Any) -> None:
    out = console if console.is_terminal else Console(width=150)
    for s in summaries:
        for h in s.tables:
            table = Table(title=escape(f"{h.title} [{s.id}, {s.budget} budget]"), title_justify="left")
            for i, col in enumerate(h.columns):
                table.add_column(escape(col), justify="left" if i == 0 else "right")
            for row in h.rows:
                table.add_row(*map(escape, row))
            out.print(table)
            for n in h.notes:
                out.print(n, markup=False, highlight=False)
            out.print()


def _run_and_report(
    job: Callable[[Any], Any], folder: str, report: bool, quiet: bool, as_json: bool, resume_hint: str
) -> None:
    """Run ``job(progress)`` with bars (unless quiet/JSON), then the tables, the report and the paths."""
    import json
    import time

    from armtune.experiments.runner import build_report_if_available

    t0 = time.perf_counter()
    try:
        if quiet or as_json:
            outcome = job(None)
        elif not err_console.is_terminal:
            outcome = job(_StepLines())
        else:
            with _step_bars() as bars:
                outcome = job(_StepBars(bars))
    except KeyboardInterrupt as exc:
        err_console.print(
            f"{stop_word(exc)}; the finished work is saved in {folder}. Resume with: {resume_hint}",
            highlight=False,
            soft_wrap=True,
        )
        raise typer.Exit(stop_status(exc)) from None
    outcomes = getattr(outcome, "outcomes", (outcome,))
    page, note = build_report_if_available(folder) if report else (None, "report skipped (--no-report)")
    wall = time.perf_counter() - t0
    if as_json:
        data = {
            "results": str(folder),
            "status": "complete",
            "wall_time_s": wall,
            "report": None if page is None else str(page),
            "report_note": note,
            "experiments": [o.to_dict() for o in outcomes],
        }
        sys.stdout.write(json.dumps(data, indent=2, default=str) + "\n")
        return
    if not quiet:
        _print_summaries(o.summary for o in outcomes)
        for o in outcomes:
            state = "kept from an earlier run" if o.status == "skipped" else f"{o.wall_time_s:.0f} s"
            console.print(f"{o.id}: {o.folder} ({state})", highlight=False, soft_wrap=True)
        console.print(f"wall time {wall:.0f} s", highlight=False)
    console.print(f"results: {folder}", highlight=False, soft_wrap=True)
    if page is not None:
        console.print(f"report: {page}", highlight=False, soft_wrap=True)
    elif note and not quiet:
        err_console.print(note, highlight=False, soft_wrap=True)


_RESUME = typer.Option(False, "--resume", help="Continue a stopped run in --out (a complete one is kept).")
_OVERWRITE = typer.Option(False, "--overwrite", help="Delete an earlier run in --out and start afresh.")
_QUIET = typer.Option(False, "-q", "--quiet", help="No progress bars or tables; print only the paths.")
_JSON = typer.Option(False, "--json", help="Print a machine-readable summary on stdout, nothing else.")
_REPORT = typer.Option(True, "--report/--no-report", help="Build report.html in the results folder.")
_EXECUTOR = typer.Option(
    "local", "--executor", help="Where campaign tasks run: local (process pool) or ray (numbers identical)."
)
_ADDRESS = typer.Option(
    "", "--address", help="Ray cluster to join (host:port or auto; default: start Ray on this machine)."
)


def _executor_spec(executor: str, address: str) -> Any:
    from armtune.campaign import ExecutorSpec

    return ExecutorSpec(executor, address or None)


def _executor_hint(spec: Any) -> str:
    import shlex

    return (f" --executor {spec.name}" if spec.name != "local" else "") + (
        f" --address {shlex.quote(spec.address)}" if spec.address else ""
    )


def _table1_config(data: dict[str, Any], benchmark: dict[str, Any], workers: int | None, source: str) -> Any:
    """A Table 1 config file: ``data`` with the command line's ``benchmark`` keys (None: left to the
    schema) and worker count, validated by the table1 schema (one-line errors)."""
    from armtune.experiments.registry import parse_config

    data = dict(data)
    data["benchmark"] = dict(data.get("benchmark", {})) | {
        k: v for k, v in benchmark.items() if v is not None
    }
    if workers is not None:
        data["execution"] = dict(data.get("execution", {})) | {"workers": workers}
    return parse_config(data, source)


def _schema_default(section: str, key: str) -> Any:
    """The table1 schema's default of ``[section] key`` (the one place the defaults live)."""
    from armtune.experiments.schema import Table1ConfigFile

    model = Table1ConfigFile.model_fields[section].annotation
    return model.model_fields[key].get_default(call_default_factory=True)  # type: ignore[union-attr]


_FROM_SCHEMA = "default: the table1 schema's"


@app.command()
@handle_errors
def optimize(
    problem: str = typer.Option(
        None, help=f"Engineering problem ({_FROM_SCHEMA}: its first).", show_default=False
    ),
    algorithm: str = typer.Option(
        None, help=f"Registered algorithm ({_FROM_SCHEMA}: its first).", show_default=False
    ),
    runs: int = typer.Option(
        None, help=f"Independent runs, SeedSequence(seed).spawn(runs) ({_FROM_SCHEMA}).", show_default=False
    ),
    evals: int = typer.Option(
        None, help=f"Objective evaluations per run ({_FROM_SCHEMA}).", show_default=False
    ),
    seed: int = typer.Option(None, help=f"Root seed ({_FROM_SCHEMA}).", show_default=False),
    handling: str = typer.Option(
        None,
        help=f"Constraint handling: deb, penalty, paper-penalty or death ({_FROM_SCHEMA}: its first).",
        show_default=False,
    ),
    pop_size: int = typer.Option(
        None, "--pop-size", help=f"Population ({_FROM_SCHEMA}).", show_default=False
    ),
    workers: int = typer.Option(
        None, help=f"Worker processes, no effect on the numbers ({_FROM_SCHEMA}).", show_default=False
    ),
    out: str = typer.Option(
        "", "--out", help="Results folder (default results/optimize/<problem>-<algorithm>)."
    ),
    resume: bool = _RESUME,
    overwrite: bool = _OVERWRITE,
    quiet: bool = _QUIET,
    as_json: bool = _JSON,
    report: bool = _REPORT,
) -> None:
    """One optimiser on one problem, N runs: a one-cell Table 1 run (the same folder, tables and manifest
    as 'armtune run' of a table1 config with one algorithm, problem and handling).

    Unset options take the table1 schema's defaults ('armtune config show table1'); for the algorithm,
    problem and handling, the first of its lists.
    """
    import shlex

    from armtune.experiments.runner import run_config

    cell = {
        "algorithms": [algorithm or _schema_default("benchmark", "algorithms")[0]],
        "problems": [problem or _schema_default("benchmark", "problems")[0]],
        "handling": [handling or _schema_default("benchmark", "handling")[0]],
    }
    cfg = _table1_config(
        {"experiment": "table1"},
        cell | {"runs": runs, "evals": evals, "seed": seed, "pop_size": pop_size},
        workers,
        "(command-line options)",
    )
    folder = out or f"results/optimize/{cell['problems'][0]}-{cell['algorithms'][0]}"
    hint = f"armtune run {shlex.quote(folder)}/config.toml --out {shlex.quote(folder)} --resume"
    _run_and_report(
        lambda progress: run_config(cfg, folder, resume=resume, overwrite=overwrite, progress=progress),
        folder,
        report,
        quiet,
        as_json,
        hint,
    )


@app.command("bench-optimizers")
@handle_errors
def bench_optimizers(
    quick: bool = typer.Option(
        False, "--quick", help="The shipped quick budget (default: the paper's, full)."
    ),
    runs: int = typer.Option(
        None, help="Runs per algorithm, problem and handling (default: the budget's).", show_default=False
    ),
    evals: int = typer.Option(
        None, help="Objective evaluations per run (default: the budget's).", show_default=False
    ),
    seed: int = typer.Option(None, help="Root seed (default: the shipped config's).", show_default=False),
    workers: int = typer.Option(
        None, help="Worker processes (no effect on the numbers).", show_default=False
    ),
    algorithms: str = typer.Option("", help="Comma-separated algorithms (default: the budget's)."),
    problems: str = typer.Option("", help="Comma-separated problems (default: the four of Table 1)."),
    out: str = typer.Option("results/table1", "--out", help="Results folder."),
    resume: bool = _RESUME,
    overwrite: bool = _OVERWRITE,
    quiet: bool = _QUIET,
    as_json: bool = _JSON,
    report: bool = _REPORT,
) -> None:
    """The whole Table 1: 'armtune run' of the shipped table1 config (full budget, or --quick), with
    the options given overriding its keys."""
    import shlex

    from armtune.experiments.registry import shipped_config
    from armtune.experiments.runner import run_config

    base = shipped_config("table1", "quick" if quick else "full").model_dump(mode="json")
    names = {
        "algorithms": [a.strip() for a in algorithms.split(",") if a.strip()] or None,
        "problems": [p.strip() for p in problems.split(",") if p.strip()] or None,
    }
    changes = names | {"runs": runs, "evals": evals, "seed": seed}
    if any(v is not None for v in changes.values()):
        base["budget"] = "custom"
    cfg = _table1_config(base, changes, workers, "(command-line options)")
    hint = f"armtune run {shlex.quote(out)}/config.toml --out {shlex.quote(out)} --resume"
    _run_and_report(
        lambda progress: run_config(cfg, out, resume=resume, overwrite=overwrite, progress=progress),
        out,
        report,
        quiet,
        as_json,
        hint,
    )


@app.command()
@handle_errors
def reproduce(
    experiments: list[str] = typer.Argument(
        None, help="Experiments to run (see armtune config list; default all).", show_default=False
    ),
    full: bool = typer.Option(
        False, "--full", help="The paper's budgets (about 11 min on two cores, Table 1 most of it)."
    ),
    out: str = typer.Option(
        "", "--out", help="Results folder (default results/reproduce, with --full results/reproduce-full)."
    ),
    resume: bool = _RESUME,
    overwrite: bool = _OVERWRITE,
    quiet: bool = _QUIET,
    as_json: bool = _JSON,
    report: bool = _REPORT,
    executor: str = _EXECUTOR,
    address: str = _ADDRESS,
) -> None:
    """Reproduce the paper: Table 1 (Figs. 3-5), Table 4 (Figs. 8-13) and the ILC trial curve.

    The quick budget takes a few minutes on two cores (a fresh install adds about a minute to compile
    the simulation kernel); --full runs the paper's budgets. Prints the paper-vs-ours tables.
    """
    import shlex

    from armtune.experiments.runner import reproduce as run_reproduce

    spec = _executor_spec(executor, address)
    budget = "full" if full else "quick"
    folder = out or ("results/reproduce-full" if full else "results/reproduce")
    names = list(experiments or [])
    hint = " ".join(
        ["armtune reproduce", *map(shlex.quote, names), *(["--full"] if full else [])]
        + ["--out", shlex.quote(folder), "--resume"]
    ) + _executor_hint(spec)
    _run_and_report(
        lambda progress: run_reproduce(
            folder,
            names or None,
            budget=budget,
            resume=resume,
            overwrite=overwrite,
            progress=progress,
            executor=spec,
        ),
        folder,
        report,
        quiet,
        as_json,
        hint,
    )


@app.command("run")
@handle_errors
def run_cmd(
    config: str = typer.Argument(..., help="An experiment TOML file (start from 'armtune config show')."),
    out: str = typer.Option(
        "", "--out", help="Results folder (default results/ and the file's name without .toml)."
    ),
    resume: bool = _RESUME,
    overwrite: bool = _OVERWRITE,
    quiet: bool = _QUIET,
    as_json: bool = _JSON,
    report: bool = _REPORT,
    executor: str = _EXECUTOR,
    address: str = _ADDRESS,
) -> None:
    """Run your own experiment file (robot or URDF, motion, disturbance, controller, optimiser, budget)."""
    import shlex
    from pathlib import Path

    from armtune.experiments.registry import load_config
    from armtune.experiments.runner import run_config

    spec = _executor_spec(executor, address)
    cfg = load_config(config)
    folder = out or str(Path("results") / Path(config).stem)
    hint = f"armtune run {shlex.quote(config)} --out {shlex.quote(folder)} --resume" + _executor_hint(spec)
    _run_and_report(
        lambda progress: run_config(
            cfg, folder, resume=resume, overwrite=overwrite, progress=progress, executor=spec
        ),
        folder,
        report,
        quiet,
        as_json,
        hint,
    )


config_app = typer.Typer(
    help="Experiment configurations: list, show (a file to start from) and check.", no_args_is_help=True
)
app.add_typer(config_app, name="config")


@config_app.command("list")
@handle_errors
def config_list() -> None:
    """The registered experiments and what they reproduce."""
    from armtune.experiments.registry import EXPERIMENTS

    table = Table(title="registered experiments")
    for col in ("name", "id", "reproduces", "title"):
        table.add_column(col)
    for e in EXPERIMENTS.values():
        table.add_row(e.name, e.id, e.outputs, e.title)
    console.print(table)


@config_app.command("show")
@handle_errors
def config_show(
    experiment: str = typer.Argument(..., help="Experiment name or id (see armtune config list)."),
    full: bool = typer.Option(False, "--full", help="The paper's budget instead of the quick one."),
) -> None:
    """Print a registered experiment's resolved config as TOML (save it, edit it, 'armtune run' it)."""
    from armtune.experiments.registry import shipped_config, to_toml

    cfg = shipped_config(experiment, "full" if full else "quick")
    sys.stdout.write(to_toml(cfg, "Save this file, edit it and run it with: armtune run FILE --out DIR"))


@config_app.command("check")
@handle_errors
def config_check(config: str = typer.Argument(..., help="An experiment TOML file.")) -> None:
    """Check an experiment file as its run would at its start, without simulating: the schema, the
    robot, the motion (IK and its limits), the disturbance and the step size."""
    from armtune.experiments.registry import get_experiment, load_config

    cfg = load_config(config)
    exp = get_experiment(cfg.experiment)
    with console.status("building the robot, the motion and the disturbance..."):
        exp.preflight(cfg)
    checked = "robot, motion, disturbance and step checked" if exp.check else "schema checked"
    console.print(
        f"{config}: a valid {cfg.experiment} config (budget {cfg.budget!r}; {checked})",
        highlight=False,
        soft_wrap=True,
    )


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
    from armtune.experiments.schema import validate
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
    from armtune.controllers import CascadePD, ComputedTorquePD, IndependentJointPD
    from armtune.controllers.fuzzy_pd import FuzzyPD
    from armtune.errors import ControllerError
    from armtune.experiments.schema import validate
    from armtune.experiments.table4 import FuzzySection

    if kind not in CONTROLLERS:
        raise ControllerError(f"unknown controller {kind!r}; use one of {', '.join(CONTROLLERS)}")
    if kind == "ij-pd":
        return IndependentJointPD(kp=kp, kd=kd)
    base = CascadePD(kp=kp, kd=kd) if kind.startswith("cascade") else ComputedTorquePD(kp=kp, kd=kd)
    if "fuzzy" not in kind:
        return base
    fz = validate(FuzzySection, {} if rules is None else {"rules": rules}, "(command-line options)", None)
    e, de = scenario.simulate([base], record=True).tracking_errors()
    return FuzzyPD.from_errors(base, e, de, rules=fz.rules, quantile=fz.scaling_quantile, alpha=fz.alpha)


_SCENARIO = "default: the scenario schema's, 'armtune config show table4'"
_T4 = "default: the table4 schema's"
_ROBOT = typer.Option(
    None, help=f"Robot: 'xarm6' or the path of a URDF file ({_SCENARIO}).", show_default=False
)
_ARMATURE = typer.Option(
    None, help=f"Reflected rotor inertia on every joint [kg m^2] ({_SCENARIO}).", show_default=False
)
_VISCOUS = typer.Option(
    None,
    help=f"Unmodelled viscous joint friction of the plant [N m s/rad] ({_SCENARIO}).",
    show_default=False,
)
_COULOMB = typer.Option(
    None, help=f"Unmodelled Coulomb joint friction of the plant [N m] ({_SCENARIO}).", show_default=False
)
_DIST = typer.Option(None, help=f"Disturbance preset: paper or none ({_SCENARIO}).", show_default=False)


@app.command("simulate")
@handle_errors
def simulate_cmd(
    controller: str = typer.Option("pd", help=f"One of {', '.join(CONTROLLERS)}."),
    kp: str = typer.Option(
        None, help=f"Kp: a number or one per joint, comma-separated ({_T4} [controller]).", show_default=False
    ),
    kd: str = typer.Option(
        None, help=f"Kd: a number or one per joint, comma-separated ({_T4} [controller]).", show_default=False
    ),
    rules: str = typer.Option(
        None,
        help="Fuzzy rule table: critical, overdamped or a TOML/CSV path (default: the table4 schema's).",
        show_default=False,
    ),
    robot: str = _ROBOT,
    armature: float = _ARMATURE,
    viscous: float = _VISCOUS,
    coulomb: float = _COULOMB,
    disturbance: str = _DIST,
    seed: int = typer.Option(None, help=f"Seed of the disturbance draw ({_SCENARIO}).", show_default=False),
    out: str = typer.Option("results/simulate", "--out", help="Results folder."),
    as_json: bool = typer.Option(False, "--json", help="Print the metrics as JSON only."),
) -> None:
    """Simulate one controller on the paper's circle (Table 4 scenario); write plot and metrics."""
    import json
    from pathlib import Path

    from armtune.experiments.table4 import ControllerSection

    scenario = _scenario(robot, armature, viscous, coulomb, disturbance, seed)
    gains = ControllerSection()
    kp_ = gains.kp if kp is None else _gains(kp, "kp")
    kd_ = gains.kd if kd is None else _gains(kd, "kd")
    ctrl = _controller(controller, kp_, kd_, rules, scenario)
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


@app.command()
@handle_errors
def tune(
    controller: str = typer.Option("fuzzy-pd", help=f"One of {', '.join(CONTROLLERS)}."),
    optimizer: str = typer.Option(
        None, help=f"Registered optimiser (idbo, dbo, gwo, bka, pso, de, cmaes; {_T4}).", show_default=False
    ),
    budget: int = typer.Option(
        None,
        help="Closed-loop simulations (default: population x (iterations + 1) of the table4 schema).",
        show_default=False,
    ),
    population: int = typer.Option(None, help=f"Population size ({_T4}).", show_default=False),
    per_joint: bool = typer.Option(False, "--per-joint", help="Tune a (Kp, Kd) pair per joint (12-D)."),
    tune_rules: bool = typer.Option(
        False, "--tune-rules", help="Also tune the fuzzy rule levels (symmetric tables, 24 more dimensions)."
    ),
    cost: str = typer.Option(
        None, help=f"Cost metric: IAE_sum (the authors' code), IAE, ISE, ... ({_T4}).", show_default=False
    ),
    effort_weight: float = typer.Option(
        None, help=f"Weight of the control effort in the cost ({_T4}).", show_default=False
    ),
    rules: str = typer.Option(
        None,
        help="Fuzzy rule table of the fuzzy controllers (default: the table4 schema's).",
        show_default=False,
    ),
    robot: str = _ROBOT,
    armature: float = _ARMATURE,
    viscous: float = _VISCOUS,
    coulomb: float = _COULOMB,
    disturbance: str = _DIST,
    seed: int = typer.Option(None, help=f"Seed of the optimiser ({_T4}).", show_default=False),
    disturbance_seed: int = typer.Option(
        None, help=f"Seed of the disturbance draw ({_SCENARIO}).", show_default=False
    ),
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
) -> None:
    """Tune a controller's base gains with an optimiser on the paper's circle (Table 4 scenario).

    --pareto writes the front (pareto.csv, pareto.json, pareto.png); --robust K tunes the mean or CVaR
    over K draws (the disturbance preset and seed are the scenario's) and writes robust.png/csv.
    """
    from pathlib import Path

    import numpy as np

    from armtune.experiments.schema import validate
    from armtune.experiments.table4 import ControllerSection, OptimizerSection
    from armtune.plotting.table4 import plot_convergence
    from armtune.robust import Robustness
    from armtune.sim.scenario import ScenarioConfig
    from armtune.tuning import Cost, GainSpace
    from armtune.tuning import tune as run_tune

    scenario = _scenario(robot, armature, viscous, coulomb, disturbance, disturbance_seed)
    o = validate(
        OptimizerSection,
        _given(name=optimizer, population=population, seed=seed, cost=cost, effort_weight=effort_weight),
        "(command-line options)",
        None,
    )
    optimizer, population, seed, cost, effort_weight = o.name, o.population, o.seed, o.cost, o.effort_weight
    budget = o.population * (o.iterations + 1) if budget is None else budget
    drawn = ScenarioConfig().disturbance
    rob = (
        Robustness(
            draws=robust,
            mass_spread=mass_spread,
            preset=drawn.preset if disturbance is None else disturbance,
            seed=drawn.seed if disturbance_seed is None else disturbance_seed,
            risk=risk,
            alpha=alpha,
        )
        if robust
        else None
    )
    base = ControllerSection()
    template = _controller(controller, base.kp, base.kd, rules, scenario)
    space = GainSpace(template, per_joint=per_joint, tune_rules=tune_rules)
    folder = Path(out)
    if pareto:
        _tune_pareto(scenario, space, objectives, rob, population, budget, seed, folder, resume, out)
        return
    with _progress_bar() as bar:
        task = bar.add_task(f"tuning {controller} with {optimizer}", total=budget)

        def progress(info: Any) -> None:
            bar.update(
                task,
                completed=min(info.n_evals, budget),
                description=f"tuning {controller} with {optimizer}: best {cost} {info.f:.6g}",
            )

        try:
            res = run_tune(
                scenario,
                space,
                rng=np.random.default_rng(seed),
                algorithm=optimizer,
                population=population,
                max_evals=budget,
                cost=Cost(cost, effort_weight=effort_weight),
                checkpoint=folder / "checkpoint.json",
                resume=resume,
                callback=progress,
                seed=seed,
                robust=rob,
            )
        except KeyboardInterrupt as exc:
            err_console.print(
                f"stopped; the evaluations so far are saved. Resume with: armtune tune --out {out} "
                "--resume (and the same options)"
            )
            raise typer.Exit(stop_status(exc)) from None
    atomic_write_json(folder / "tuning.json", res.as_dict() | {"timing": res.timing()})
    evals, best = res.convergence()
    plot_convergence(evals, best, folder / "convergence.png", label=optimizer, ylabel=f"best {cost}")
    final = scenario.simulate([res.controller], record=True)
    final.plot(folder / "tracking.png")
    table = Table(title=f"tuned {controller} ({optimizer}, {res.optimizer.n_evals} evaluations)")
    table.add_column("parameter")
    table.add_column("value", justify="right")
    for name, value in zip(res.names, res.x, strict=True):
        table.add_row(name, f"{value:.4f}")
    table.add_row(f"cost ({cost})", f"{res.cost:.6g}")
    table.add_row("IAE [rad s]", f"{final.metric('IAE')[0]:.6g}")
    table.add_row("wall time [s]", f"{res.wall_time:.1f}")
    files = "tuning.json, convergence.png, tracking.png, checkpoint.json"
    if rob is not None:
        from armtune._io import atomic_write_text
        from armtune.plotting.robust import plot_draw_costs
        from armtune.robust import RobustScenario

        draws = RobustScenario(scenario, rob).draw_values(
            [res.controller], Cost(cost, effort_weight=effort_weight)
        )[0]
        lines = ["draw,cost", *(f"{k},{float(v)!r}" for k, v in enumerate(draws))]
        atomic_write_text(folder / "robust.csv", "\n".join(lines) + "\n")
        plot_draw_costs({"tuned": draws}, folder / "robust.png", alpha=alpha, ylabel=cost)
        table.add_row(f"{cost} over draws: min / max", f"{draws.min():.6g} / {draws.max():.6g}")
        files += ", robust.csv, robust.png"
    console.print(table)
    console.print(f"results: {folder} ({files})")


def _tune_pareto(
    scenario: Any,
    space: Any,
    objectives: str,
    robust: Any,
    population: int,
    budget: int,
    seed: int,
    folder: Any,
    resume: bool,
    out: str,
) -> None:
    """``armtune tune --pareto``: :func:`armtune.pareto.tune_pareto`, then its files and table."""
    import numpy as np

    from armtune.pareto import tune_pareto

    names = [o.strip() for o in objectives.split(",") if o.strip()]
    with _progress_bar() as bar:
        task = bar.add_task("NSGA-II Pareto front", total=budget)

        def progress(p: Any) -> None:
            bar.update(
                task, completed=min(p.n_evals, budget), description=f"NSGA-II: front of {p.front_size}"
            )

        try:
            res = tune_pareto(
                scenario,
                space,
                names,
                rng=np.random.default_rng(seed),
                pop_size=population,
                max_evals=budget,
                checkpoint=folder / "pareto-checkpoint.json",
                resume=resume,
                callback=progress,
                seed=seed,
                robust=robust,
            )
        except KeyboardInterrupt as exc:
            err_console.print(
                f"stopped; the evaluations so far are saved. Resume with: armtune tune --pareto --out {out} "
                "--resume (and the same options)"
            )
            raise typer.Exit(stop_status(exc)) from None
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


@app.command()
@handle_errors
def report(
    results_dir: str = typer.Argument(..., help="A results folder: one experiment's, or a reproduce run's."),
    out: str = typer.Option("", "--out", help="Where to write the page (default RESULTS_DIR/report.html)."),
) -> None:
    """Build one HTML page (tables, paper-vs-ours, config, 3D view; figures linked) that opens offline."""
    from armtune.report import build_report

    page = build_report(results_dir, out=out or None)
    console.print(str(page), highlight=False, soft_wrap=True)


@app.command()
@handle_errors
def animate(
    results_dir: str = typer.Argument(..., help="A table4 results folder (series.npz, config.toml)."),
    run: str = typer.Option("DBO-fuzzy-PD", "--run", help="Which run: PD, fuzzy-PD or DBO-fuzzy-PD."),
    out: str = typer.Option("", "--out", help="A .gif or .mp4 file (default RESULTS_DIR/animation.gif)."),
    fps: float = typer.Option(15.0, "--fps", help="Frames per second."),
    stride: int = typer.Option(0, "--stride", help="Samples per frame (0: real-time playback at --fps)."),
    size: int = typer.Option(480, "--size", help="Frame width and height [px]."),
) -> None:
    """Animate the arm of a recorded run (links, desired pose as a ghost, flange path); writes view3d.json."""
    from armtune.experiments.animate import animate_results

    path = animate_results(results_dir, run=run, out=out or None, fps=fps, stride=stride or None, size=size)
    console.print(str(path), highlight=False, soft_wrap=True)


@app.command()
@handle_errors
def stability(
    source: str = typer.Argument(..., help="An experiment TOML file or a results folder (its config.toml)."),
    out: str = typer.Option(
        "", "--out", help="Where to write (default: the results folder, else results/stability)."
    ),
    kp: float = typer.Option(-1.0, "--kp", help="Kp to analyse (default: the config's [controller] kp)."),
    kd: float = typer.Option(-1.0, "--kd", help="Kd to analyse (default: the config's [controller] kd)."),
    points: int = typer.Option(81, "--points", help="Grid points per axis of the (Kp, Kd) region."),
) -> None:
    """The stability picture of a scenario: each joint's loop linearised about the motion (its sensing,
    delay and lag), the (Kp, Kd) region over the tuner's box and the margins at the gains."""
    from pathlib import Path

    import numpy as np

    from armtune.controllers import ComputedTorquePD
    from armtune.errors import ConfigError
    from armtune.experiments.registry import load_config
    from armtune.landscape import Landscape
    from armtune.plotting.stability import plot_landscape, plot_margins
    from armtune.sim.scenario import ScenarioConfig
    from armtune.stability import LoopParameters, analyse, linearise, stability_region

    src = Path(source)
    folder = src if src.is_dir() else None
    cfg = load_config(src / "config.toml" if folder is not None else src)
    if not isinstance(cfg, ScenarioConfig):
        raise ConfigError(f"{source}: a {cfg.experiment} config has no scenario to analyse")
    if points < 5 or points > 401:
        raise ConfigError(f"--points = {points}: must be 5 to 401")
    section = getattr(cfg, "controller", None)
    base = section.build() if section is not None and hasattr(section, "build") else ComputedTorquePD()
    n0 = base.gains(1)
    gains = (float(n0[0][0]) if kp < 0 else kp, float(n0[1][0]) if kd < 0 else kd)
    ctrl = base.with_gains(*gains)
    o = getattr(cfg, "optimizer", None)
    box = (tuple(o.kp_bounds), tuple(o.kd_bounds)) if o is not None else ((0.0, 200.0), (0.0, 200.0))
    target = Path(out) if out else (folder if folder is not None else Path("results/stability"))
    target.mkdir(parents=True, exist_ok=True)
    with console.status("building the scenario and linearising the loops..."):
        scenario = cfg.build()
        loop = LoopParameters.from_sensing(scenario.options.sensing, scenario.dt)
        lin = linearise(scenario.plants[0], scenario.reference, ctrl, nominal=scenario.nominal)
        axes = (np.linspace(*box[0], points), np.linspace(*box[1], points))
        region = stability_region(lin, loop, *axes)
        report = analyse(lin, loop)
    radius = Landscape(
        kp=axes[0],
        kd=axes[1],
        cost=region.max_radius,
        status=np.full(region.max_radius.shape, "ok"),
        metric="worst spectral radius",
        controller=type(ctrl).__name__,
        units=("1/s^2", "1/s"),
    )
    fig_region = plot_landscape(
        radius,
        target / "stability_region.png",
        tuned=gains,
        box=box,
        region=region,
        log=False,
        title=f"Worst closed-loop spectral radius over (Kp, Kd)\n{loop.describe()}",
    )
    fig_margins = plot_margins(
        report, target / "stability_margins.png", title=f"Margins at Kp = {gains[0]:g}, Kd = {gains[1]:g}"
    )
    region.to_frame().to_csv(target / "stability_region.csv", index=False)
    report.to_frame().to_csv(target / "stability_margins.csv", index=False)
    limits = region.limits("kd")
    st = region.stable
    kp_max = float(axes[0][np.nonzero(st.any(axis=1))[0][-1]]) if st.any() else float("nan")
    console.print(
        f"{loop.describe()}: stable at Kp = {gains[0]:g}, Kd = {gains[1]:g}: {report.stable}; smallest phase "
        f"margin {np.nanmin(report.phase_margin):.3g} deg, gain margin {np.nanmin(report.gain_margin):.3g}; "
        f"highest stable Kd {np.nanmax(limits[:, 1]):.4g} 1/s, highest stable Kp on the grid "
        f"{kp_max:.4g} 1/s^2",
        highlight=False,
        soft_wrap=True,
    )
    console.print(f"figures: {fig_region}, {fig_margins}", highlight=False, soft_wrap=True)


if __name__ == "__main__":  # pragma: no cover
    app()
