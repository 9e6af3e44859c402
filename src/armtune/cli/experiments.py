"""The experiment commands: ``optimize``, ``bench-optimizers``, ``reproduce``, ``run`` and ``config``."""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import typer
from rich.table import Table

from armtune.cli.app import app, console, err_console, handle_errors, stop_status, stop_word
from armtune.cli.options import OptionGroup, expand_groups
from armtune.cli.progress import _print_summaries, _step_bars, _StepBars, _StepLines


@dataclass(frozen=True)
class RunFlags:
    """How an experiment command runs (its options, see :mod:`armtune.cli.options`)."""

    resume: bool = typer.Option(
        False, "--resume", help="Continue a stopped run in --out (a complete one is kept)."
    )
    overwrite: bool = typer.Option(
        False, "--overwrite", help="Delete an earlier run in --out and start afresh."
    )
    quiet: bool = typer.Option(
        False, "-q", "--quiet", help="No progress bars or tables; print only the paths."
    )
    as_json: bool = typer.Option(
        False, "--json", help="Print a machine-readable summary on stdout, nothing else."
    )
    report: bool = typer.Option(True, "--report/--no-report", help="Build report.html in the results folder.")


@dataclass(frozen=True)
class ExecutorFlags:
    """Where an experiment's campaign tasks run (its options, see :mod:`armtune.cli.options`)."""

    executor: str = typer.Option(
        "local",
        "--executor",
        help="Where campaign tasks run: local (process pool) or ray (numbers identical).",
    )
    address: str = typer.Option(
        "", "--address", help="Ray cluster to join (host:port or auto; default: start Ray on this machine)."
    )

    def spec(self) -> Any:
        """The :class:`~armtune.campaign.ExecutorSpec` of these options."""
        from armtune.campaign import ExecutorSpec

        return ExecutorSpec(self.executor, self.address or None)


def _run_and_report(job: Callable[[Any], Any], folder: str, run: RunFlags, resume_hint: str) -> None:
    """Run ``job(progress)`` with bars (unless quiet/JSON), then the tables, the report and the paths."""
    import json
    import time

    from armtune.results.runner import build_report_if_available

    quiet, as_json = run.quiet, run.as_json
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
    page, note = build_report_if_available(folder) if run.report else (None, "report skipped (--no-report)")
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


def _run_config_and_report(
    cfg: Any, folder: str, run: RunFlags, resume_hint: str, executor: Any = None
) -> None:
    """Run ``cfg`` into ``folder`` by :func:`~armtune.results.runner.run_config`, through
    :func:`_run_and_report`."""
    from armtune.results.runner import run_config

    _run_and_report(
        lambda progress: run_config(
            cfg, folder, resume=run.resume, overwrite=run.overwrite, progress=progress, executor=executor
        ),
        folder,
        run,
        resume_hint,
    )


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
@expand_groups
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
    run: RunFlags = OptionGroup(RunFlags),
) -> None:
    """One optimiser on one problem, N runs: a one-cell Table 1 run (the same folder, tables and manifest
    as 'armtune run' of a table1 config with one algorithm, problem and handling).

    Unset options take the table1 schema's defaults ('armtune config show table1'); for the algorithm,
    problem and handling, the first of its lists.
    """
    import shlex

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
    _run_config_and_report(cfg, folder, run, hint)


@app.command("bench-optimizers")
@handle_errors
@expand_groups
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
    run: RunFlags = OptionGroup(RunFlags),
) -> None:
    """The whole Table 1: 'armtune run' of the shipped table1 config (full budget, or --quick), with
    the options given overriding its keys."""
    import shlex

    from armtune.experiments.registry import shipped_config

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
    _run_config_and_report(cfg, out, run, hint)


@app.command()
@handle_errors
@expand_groups
def reproduce(
    experiments: list[str] = typer.Argument(
        None, help="Experiments to run (see armtune config list; default all).", show_default=False
    ),
    budget: str = typer.Option(
        "quick",
        "--budget",
        help="quick (minutes), standard (a verdict: the tuner comparison with every tuner and 10 seeds, "
        "the ablation, the Monte-Carlo v2; a bare name runs its newest version with a standard budget) "
        "or full (the paper's; the Monte-Carlo and tuner comparison: cluster-sized).",
    ),
    full: bool = typer.Option(False, "--full", help="The same as --budget full."),
    out: str = typer.Option(
        "", "--out", help="Results folder (default results/reproduce, or results/reproduce-BUDGET)."
    ),
    run: RunFlags = OptionGroup(RunFlags),
    where: ExecutorFlags = OptionGroup(ExecutorFlags),
) -> None:
    """Reproduce the paper: every registered experiment (see 'armtune config list'), or those named.

    The quick budget takes a few minutes (the first run also compiles the simulation kernels); the
    standard one runs the tuner comparison to a verdict; --budget full (or --full) runs the paper's
    budgets. Prints the paper-vs-ours tables.
    """
    import shlex

    from armtune.config_files import BUDGETS
    from armtune.errors import ConfigError
    from armtune.results.runner import reproduce as run_reproduce

    if budget not in BUDGETS:
        raise ConfigError(f"--budget {budget}: must be one of {', '.join(BUDGETS)}")
    if full and budget not in ("quick", "full"):
        raise ConfigError(f"--full with --budget {budget}: --full means --budget full; give one of them")
    budget = "full" if full else budget
    spec = where.spec()
    folder = out or ("results/reproduce" if budget == "quick" else f"results/reproduce-{budget}")
    names = list(experiments or [])
    if not run.as_json:
        from armtune.experiments.registry import describe, experiment_ids

        for name in names or experiment_ids():  # every experiment: each by its id
            err_console.print(f"{name}: runs {describe(name, budget)}", highlight=False, soft_wrap=True)
    hint = " ".join(
        [
            "armtune reproduce",
            *map(shlex.quote, names),
            *([f"--budget {budget}"] if budget != "quick" else []),
        ]
        + ["--out", shlex.quote(folder), "--resume"]
    ) + _executor_hint(spec)
    _run_and_report(
        lambda progress: run_reproduce(
            folder,
            names or None,
            budget=budget,
            resume=run.resume,
            overwrite=run.overwrite,
            progress=progress,
            executor=spec,
        ),
        folder,
        run,
        hint,
    )


@app.command("run")
@handle_errors
@expand_groups
def run_cmd(
    config: str = typer.Argument(..., help="An experiment TOML file (start from 'armtune config show')."),
    out: str = typer.Option(
        "", "--out", help="Results folder (default results/ and the file's name without .toml)."
    ),
    run: RunFlags = OptionGroup(RunFlags),
    where: ExecutorFlags = OptionGroup(ExecutorFlags),
) -> None:
    """Run your own experiment file (robot or URDF, motion, disturbance, controller, optimiser, budget)."""
    import shlex
    from pathlib import Path

    from armtune.experiments.registry import load_config

    spec = where.spec()
    cfg = load_config(config)
    folder = out or str(Path("results") / Path(config).stem)
    hint = f"armtune run {shlex.quote(config)} --out {shlex.quote(folder)} --resume" + _executor_hint(spec)
    _run_config_and_report(cfg, folder, run, hint, spec)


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
    budget: str = typer.Option("quick", "--budget", help="quick, standard or full (--full: full)."),
) -> None:
    """Print a registered experiment's resolved config as TOML (save it, edit it, 'armtune run' it); a
    bare name picks its version as 'armtune reproduce' does at that budget."""
    from armtune.experiments.registry import resolve, shipped_config, to_toml

    budget = "full" if full else budget
    cfg = shipped_config(resolve(experiment, budget).slug, budget)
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
