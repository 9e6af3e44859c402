"""Run registered experiments into results folders, resume them, and reproduce the whole paper.

One experiment run writes one folder::

    config.toml     the resolved configuration (``armtune run config.toml`` reruns it)
    manifest.json   experiment id and version, title, budget, status, seeds, start/end time, wall time,
                    armtune and dependency versions, git commit, machine, files, and ``timing``
                    (the experiment's own wall times and per-process counts: the only place they live,
                    so that the tables of a resumed run are byte-identical to an uninterrupted one)
    summary.md      the headline paper-vs-ours tables (summary.json: the same as data)
    ...             the experiment's own tables (*.md, *.csv), metrics.json, series (*.npz), figures
                    (*.png and *.svg) and its checkpoint/ folder

:func:`reproduce` writes one such folder per experiment under a top folder that holds its own
``manifest.json`` (``experiment = "reproduce"``, ``experiments`` = the subfolder names) and
``summary.md`` (every headline table).

Nothing is lost to an interruption: Table 1 checkpoints every finished run and Table 4 every
evaluated population (atomic writes); ``resume=True`` continues them with results bit-identical to an
uninterrupted run, and skips an experiment whose folder already holds a complete run of the same
configuration. A ``KeyboardInterrupt`` (Ctrl-C, or SIGTERM as :class:`~armtune.errors.Terminated`)
marks the manifest ``interrupted`` and propagates. A run holds its folder
(:class:`~armtune.results.lock.FolderLock`): a second run into a folder a live run holds is refused;
the lock of a run that died does not block, and the run that takes it over says so.
"""

from __future__ import annotations

import json
import os
import platform
import shlex
import shutil
import subprocess
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from armtune._io import DEPENDENCIES
from armtune._io import atomic_write_json as _write_json
from armtune._io import atomic_write_text as _atomic_text
from armtune._io import package_versions as dependency_versions
from armtune._version import __version__
from armtune.campaign import Executor, ExecutorSpec
from armtune.config_files import BUDGETS
from armtune.errors import ConfigError, ResultsError
from armtune.experiments.registry import (
    experiment_names,
    get_experiment,
    load_config,
    resolve,
    shipped_config,
    to_toml,
)
from armtune.experiments.schema import ExperimentConfigFile, Table1ConfigFile
from armtune.results.lock import LOCK_NAME, FolderLock
from armtune.results.summary import Summary, summary_markdown

if TYPE_CHECKING:
    from armtune.experiments.ilc import ILCConfig, ILCExperimentResult
    from armtune.experiments.montecarlo import MonteCarloConfig, MonteCarloResult
    from armtune.experiments.montecarlo_v2 import MonteCarloV2Config, MonteCarloV2Result
    from armtune.experiments.table1 import Table1Result
    from armtune.experiments.table4 import Table4Config, Table4Result
    from armtune.experiments.table4_v2 import Table4V2Config, Table4V2Result
    from armtune.experiments.table4_v3 import Table4V3Config, Table4V3Result
    from armtune.experiments.tuners import TunersConfig, TunersResult

PAPER = (
    "Improved DBO algorithm tunes fuzzy-PD controller for robot manipulator trajectory tracking "
    "(doi 10.1177/17483026251331506)"
)


@dataclass(frozen=True)
class StepProgress:
    """What a ``progress`` callback sees.

    Attributes
    ----------
    experiment : str
        Experiment name.
    step : str
        Stable name of the current step (a new step restarts the bar and its ETA).
    detail : str
        Changing description.
    done, total : int, optional
        Units finished and in all (runs, iterations), None for a step without a count.
    best : float, optional
        Best cost so far, with ``best_label`` naming it.
    """

    experiment: str
    step: str
    detail: str = ""
    done: int | None = None
    total: int | None = None
    best: float | None = None
    best_label: str = ""


ProgressFn = Callable[[StepProgress], None]
#: Where campaigns run: an executor, a spec or name built with the config's workers, None for local.
ExecutorChoice = Executor | ExecutorSpec | str | None


@dataclass(frozen=True)
class ExperimentOutcome:
    """One experiment's run: its folder, status (``complete`` or ``skipped``), wall time, summary."""

    name: str
    id: str
    folder: Path
    status: str
    wall_time_s: float
    summary: Summary

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "id": self.id,
            "folder": str(self.folder),
            "status": self.status,
            "wall_time_s": self.wall_time_s,
            "summary": self.summary.to_dict(),
        }


@dataclass(frozen=True)
class ReproduceOutcome:
    """Every experiment of a :func:`reproduce` call."""

    folder: Path
    budget: str
    outcomes: tuple[ExperimentOutcome, ...]
    wall_time_s: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "folder": str(self.folder),
            "budget": self.budget,
            "wall_time_s": self.wall_time_s,
            "experiments": [o.to_dict() for o in self.outcomes],
        }


# --- provenance -----------------------------------------------------------------------------
def _git(args: Sequence[str], cwd: Path) -> str | None:
    try:
        res = subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return res.stdout.strip() if res.returncode == 0 else None


def git_state() -> dict[str, Any]:
    """``git_commit`` (HEAD of the checkout armtune runs from, else None) and ``git_dirty``."""
    pkg = Path(__file__).resolve().parents[1]
    top = _git(["rev-parse", "--show-toplevel"], pkg)
    if top is None or (Path(top) / "src" / "armtune").resolve() != pkg:
        return {"git_commit": None, "git_dirty": None}
    status = _git(["status", "--porcelain", "--untracked-files=no"], Path(top))
    return {"git_commit": _git(["rev-parse", "HEAD"], Path(top)), "git_dirty": bool(status)}


def machine() -> dict[str, Any]:
    """Platform, Python and CPU count."""
    return {
        "platform": platform.platform(),
        "machine": platform.machine(),
        "processor": platform.processor(),
        "python": sys.version.split()[0],
        "python_implementation": platform.python_implementation(),
        "cpu_count": os.cpu_count(),
    }


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def read_manifest(folder: str | Path) -> dict[str, Any] | None:
    """A results folder's manifest, or None if it has none (or an unreadable one)."""
    path = Path(folder) / "manifest.json"
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None


def kernel_cache() -> dict[str, Any]:
    """The compiled-kernel cache folder and whether it held no kernel yet (a run that compiles it)."""
    from armtune.sim.kernel.loader import cache_dir

    folder = cache_dir()
    return {"dir": str(folder), "empty_at_start": not any(folder.glob("armtune_kernel_*.py"))}


def _provenance() -> dict[str, Any]:
    return {
        "armtune_version": __version__,
        "dependencies": dependency_versions(),
        **git_state(),
        "machine": machine(),
        "kernel_cache": kernel_cache(),
        "command": " ".join(shlex.quote(a) for a in sys.argv),
    }


def _load_average() -> list[float] | None:
    """The 1, 5 and 15 minute load averages (None where the platform has none): how busy the machine
    was, beside a wall time."""
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except (AttributeError, OSError):
        return None


def _files(folder: Path) -> list[str]:
    return sorted(
        str(p.relative_to(folder))
        for p in folder.rglob("*")
        if p.is_file()
        and "checkpoint" not in p.relative_to(folder).parts
        and not p.name.endswith(".tmp")
        and p.name != LOCK_NAME
    )


# --- the experiments (their registry entries name these runners) -----------------------------
def run_table1_config(
    cfg: Table1ConfigFile, out: Path, resume: bool, note: ProgressFn, executor: ExecutorChoice = None
) -> Table1Result:
    """Table 1 from its config file, with progress events; its runs go to ``executor``."""
    from armtune.experiments.table1 import run_table1

    c = cfg.to_config()

    def progress(p: Any) -> None:
        detail = f"{p.handling} {p.problem} {p.algorithm}"
        note(StepProgress("table1", "runs", detail, p.done, p.total, float(p.best), "in cell"))

    total = len(c.handling) * len(c.problems) * len(c.algorithms) * c.runs
    note(StepProgress("table1", "runs", "starting the runs", 0, total))
    res = run_table1(
        out,
        c,
        resume=resume,
        workers=cfg.execution.workers,
        figures=cfg.output.figures,
        progress=progress,
        extra_formats=cfg.extra_formats,
        executor=executor,
    )
    note(StepProgress("table1", "write", "tables and figures written"))
    return res


def _finite(x: float) -> float | None:
    """``x`` as a float, None where it is not finite (no candidate has a cost yet)."""
    return float(x) if np.isfinite(x) else None


def _call(run: Callable[..., Any], out: Path, cfg: Any, progress: Callable[[Any], None], **kw: Any) -> Any:
    """``run(out, cfg, ...)`` with the config's figure switch and extra figure formats."""
    return run(out, cfg, figures=cfg.output.figures, progress=progress, extra_formats=cfg.extra_formats, **kw)


def _stage_progress(experiment: str, optimizer: str, note: ProgressFn) -> Callable[[Any], None]:
    """Progress of an experiment whose steps are named stages, the tuning ones with an iteration count
    and the best cost so far."""

    def progress(p: Any) -> None:
        if p.stage.startswith("tuning"):
            detail = f"{p.stage} ({optimizer})"
            note(
                StepProgress(experiment, p.stage, detail, p.iteration, p.iterations, _finite(p.best), "cost")
            )
            return
        note(StepProgress(experiment, p.stage.split(" (")[0], p.stage))

    return progress


def run_table4_config(cfg: Table4Config, out: Path, resume: bool, note: ProgressFn) -> Table4Result:
    """Table 4 from its config file, with progress events."""
    from armtune.experiments.table4 import run_table4

    checkpoint = out / "checkpoint" / "tuning.json"
    o = cfg.optimizer

    def progress(p: Any) -> None:
        if p.stage == "tuning":
            detail = f"tuning DBO-fuzzy-PD ({o.name}, population {o.population})"
            note(StepProgress("table4", "tuning", detail, p.iteration, p.iterations, _finite(p.best), o.cost))
            return
        detail = p.stage
        if p.stage.startswith("PD run"):
            detail += "; a fresh install compiles the simulation kernel here (about a minute, once)"
        note(StepProgress("table4", p.stage.split(" (")[0], detail))

    return _call(run_table4, out, cfg, progress, resume=resume and checkpoint.is_file())


def run_table4_v2_config(cfg: Table4V2Config, out: Path, resume: bool, note: ProgressFn) -> Table4V2Result:
    """Table 4 v2 from its config file, with the runner's progress events."""
    from armtune.experiments.table4_v2 import run_table4_v2

    return _call(
        run_table4_v2, out, cfg, _stage_progress("table4-v2", cfg.optimizer.name, note), resume=resume
    )


def run_table4_v3_config(cfg: Table4V3Config, out: Path, resume: bool, note: ProgressFn) -> Table4V3Result:
    """Table 4 v3 from its config file, with the runner's progress events."""
    from armtune.experiments.table4_v3 import EXPERIMENT_ID, run_table4_v3

    return _call(
        run_table4_v3, out, cfg, _stage_progress(EXPERIMENT_ID, cfg.optimizer.name, note), resume=resume
    )


def run_ilc_config(cfg: ILCConfig, out: Path, resume: bool, note: ProgressFn) -> ILCExperimentResult:
    """The ILC experiment from its config file, with progress events (it has no checkpoint)."""
    from armtune.experiments.ilc import run_ilc

    return _call(run_ilc, out, cfg, lambda s: note(StepProgress("ilc", s.split(",")[0], s)))


def _draws_progress(experiment: str, cfg: Any, note: ProgressFn, tuning: str = "") -> Callable[[Any], None]:
    """Progress of a Monte-Carlo experiment: its tuning stages (named ``tuning`` where it is given, else
    by the stage), its draws in tasks, and its other stages."""

    def progress(p: Any) -> None:
        if p.stage == "draws":
            detail = f"{cfg.montecarlo.draws} draws in tasks of {cfg.montecarlo.chunk}"
            note(StepProgress(experiment, "draws", detail, p.done, p.total))
        elif p.stage.startswith("tuning"):
            best = _finite(p.best)
            note(
                StepProgress(
                    experiment, "tuning", tuning or p.stage, p.done, p.total, best, cfg.optimizer.cost
                )
            )
        else:
            note(StepProgress(experiment, p.stage, p.stage))

    return progress


def run_montecarlo_config(
    cfg: MonteCarloConfig, out: Path, resume: bool, note: ProgressFn, executor: ExecutorChoice = None
) -> MonteCarloResult:
    """The Monte-Carlo experiment from its config file, with progress events; its draws go to ``executor``."""
    from armtune.experiments.montecarlo import run_montecarlo

    progress = _draws_progress("montecarlo", cfg, note, "tuning DBO-fuzzy-PD")
    return _call(run_montecarlo, out, cfg, progress, resume=resume, executor=executor)


def run_montecarlo_v2_config(
    cfg: MonteCarloV2Config, out: Path, resume: bool, note: ProgressFn, executor: ExecutorChoice = None
) -> MonteCarloV2Result:
    """Monte-Carlo v2 from its config file, with progress events; its draws go to ``executor``."""
    from armtune.experiments.montecarlo_v2 import run_montecarlo_v2

    progress = _draws_progress("montecarlo-v2", cfg, note)
    return _call(run_montecarlo_v2, out, cfg, progress, resume=resume, executor=executor)


def run_tuners_config(
    cfg: TunersConfig, out: Path, resume: bool, note: ProgressFn, executor: ExecutorChoice = None
) -> TunersResult:
    """The tuner comparison from its config file, with progress events; its runs go to ``executor``."""
    from armtune.experiments.tuners import cells, run_tuners

    total = len(cells(cfg)) * cfg.comparison.seeds
    best: dict[tuple[str, int], float] = {}

    def progress(p: Any) -> None:
        k = (p.space, p.budget)
        best[k] = min(best.get(k, np.inf), p.value)
        detail = f"{p.space} {p.budget} simulations {p.algorithm} seed {p.run}"
        note(StepProgress("tuners", "runs", detail, p.done, total, best[k], "in space"))

    note(StepProgress("tuners", "runs", "starting the runs", 0, total))
    res = _call(run_tuners, out, cfg, progress, resume=resume, executor=executor)
    note(StepProgress("tuners", "write", "tables and figures written"))
    return res


# --- folders --------------------------------------------------------------------------------
def _flat(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, Mapping):
            out |= _flat(v, f"{prefix}{k}.")
        else:
            out[f"{prefix}{k}"] = v
    return out


def _check_folder(folder: Path, cfg: ExperimentConfigFile, resume: bool, overwrite: bool) -> str:
    """What to do with ``folder``: ``fresh``, ``overwrite``, ``resume`` or ``skip`` (or raise)."""
    if not folder.exists() or (folder.is_dir() and not any(p.name != LOCK_NAME for p in folder.iterdir())):
        return "fresh"
    if not folder.is_dir():
        raise ConfigError(f"{folder} is a file; choose another --out")
    name = get_experiment(cfg.experiment).name
    manifest = read_manifest(folder)
    ours = manifest is not None or (folder / "checkpoint").is_dir()
    if overwrite:
        if not ours:
            raise ConfigError(f"{folder} holds files armtune did not write; choose another --out or empty it")
        return "overwrite"
    if not resume:
        state = f" ({manifest.get('status', 'unknown')})" if manifest else ""
        raise ConfigError(
            f"{folder} already holds a {name} run{state}; pass --resume to continue it (a complete one is "
            "kept) or --overwrite to start afresh"
        )
    if not ours:
        raise ConfigError(f"{folder} holds files armtune did not write; choose another --out or empty it")
    previous = folder / "config.toml"
    if previous.is_file():
        old = load_config(previous)
        if type(old) is not type(cfg):
            raise ConfigError(
                f"{folder} holds a run of {old.experiment}, not {cfg.experiment}; choose another --out"
            )
        a, b = _flat(old.identity()), _flat(cfg.identity())
        diff = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
        if diff:
            raise ConfigError(
                f"{folder} holds a run of another configuration ({', '.join(diff)} differ); resume with the "
                "same config, or pass --overwrite to start afresh"
            )
    if manifest and manifest.get("status") == "complete" and (folder / "summary.json").is_file():
        return "skip"
    return "resume"


def _manifest(cfg: ExperimentConfigFile, **extra: Any) -> dict[str, Any]:
    exp = get_experiment(cfg.experiment)
    return {
        "experiment": exp.name,
        "id": exp.id,
        "version": exp.version,
        "title": exp.title,
        "reproduces": exp.outputs,
        "paper": PAPER,
        "budget": cfg.budget,
        "seeds": cfg.seeds(),
    } | extra


def run_config(
    cfg: ExperimentConfigFile | str | Path,
    out_dir: str | Path,
    *,
    resume: bool = False,
    overwrite: bool = False,
    progress: ProgressFn | None = None,
    executor: ExecutorChoice = None,
) -> ExperimentOutcome:
    """Run one experiment config into ``out_dir``.

    Parameters
    ----------
    cfg : ExperimentConfigFile, str or Path
        A validated config (from :func:`~armtune.experiments.registry.load_config` or
        :func:`~armtune.experiments.registry.shipped_config`), or the path of a user's experiment
        TOML, loaded and validated by :func:`~armtune.experiments.registry.load_config`.
    out_dir : str or Path
        The experiment's results folder.
    resume : bool
        Continue a stopped run in ``out_dir`` (same configuration required); a complete one is kept
        and only summarised.
    overwrite : bool
        Delete a previous armtune run in ``out_dir`` first.
    progress : callable, optional
        Called with :class:`StepProgress` events.
    executor : Executor, ExecutorSpec or str, optional
        Where a campaign's tasks run (:mod:`armtune.campaign`; Table 1's runs): an executor (left
        open), or a spec or name (``local``, ``ray``) built with the config's ``execution.workers``.
        Default local. The numbers do not depend on it; other experiments run in this process.

    Raises
    ------
    ConfigError
        If a TOML given by path does not load or validate, ``out_dir`` holds another run and neither
        flag says what to do with it, or a run of another configuration is to be resumed.
    ResultsError
        If another live run holds ``out_dir`` (:class:`~armtune.results.lock.FolderLock`), or a write
        fails (a full disk: the files written before are intact; resume once it has room).
    KeyboardInterrupt
        Propagated after the manifest is marked ``interrupted`` (the checkpoints are on disk).
    """
    if not isinstance(cfg, ExperimentConfigFile):
        cfg = load_config(cfg)
    folder = Path(out_dir)
    if folder.exists() and not folder.is_dir():
        raise ConfigError(f"{folder} is a file; choose another --out")
    with FolderLock(folder) as lock:
        return _run_in(cfg, folder, _check_folder(folder, cfg, resume, overwrite), progress, executor, lock)


def _summary_title(exp: Any, cfg: ExperimentConfigFile) -> str:
    """``'<id>: paper vs ours'``, or on another arm, motion or disturbance than the paper's scenario
    (that the shipped config of the experiment runs) ``'<id> on <robot>, <n> joints, <motion>'``."""
    from armtune.experiments.paper import SCENARIO_SECTIONS, is_paper_scenario
    from armtune.experiments.registry import shipped_config

    if not all(hasattr(cfg, s) for s in SCENARIO_SECTIONS) or is_paper_scenario(cfg):
        return f"{exp.id}: paper vs ours"
    if not is_paper_scenario(shipped_config(exp.id, cfg.budget if cfg.budget in BUDGETS else "full")):
        return f"{exp.id}: paper vs ours"
    motion = cfg.motion.title or cfg.motion.kind
    return f"{exp.id} on {Path(cfg.robot.name).stem}: {motion}"


def _executor_label(executor: ExecutorChoice) -> str:
    if isinstance(executor, Executor):
        return executor.describe()
    spec = ExecutorSpec(executor) if isinstance(executor, str) else executor or ExecutorSpec()
    if spec.name == "ray":
        return f"ray ({spec.address or 'started on this machine'})"
    return spec.name


def _run_in(
    cfg: ExperimentConfigFile,
    folder: Path,
    action: str,
    progress: ProgressFn | None,
    executor: ExecutorChoice = None,
    lock: FolderLock | None = None,
) -> ExperimentOutcome:
    """:func:`run_config` once :func:`_check_folder` has said what to do with ``folder`` (whose
    :class:`FolderLock` the caller holds; None: take it here)."""
    if lock is None:
        with FolderLock(folder) as held:
            return _run_in(cfg, folder, action, progress, executor, held)
    exp = get_experiment(cfg.experiment)
    note = progress or (lambda p: None)
    if lock.stale is not None:
        note(StepProgress(exp.name, "lock", lock.stale_note()))
    if action == "skip":
        summary = Summary.from_dict(json.loads((folder / "summary.json").read_text(encoding="utf-8")))
        note(StepProgress(exp.name, "done", "complete already (kept)", 1, 1))
        old = read_manifest(folder) or {}
        return ExperimentOutcome(
            exp.slug, exp.id, folder, "skipped", float(old.get("wall_time_s", 0.0)), summary
        )
    if action == "overwrite":
        for p in folder.iterdir():
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p)
            elif p.name != LOCK_NAME:
                p.unlink()
    previous = read_manifest(folder) if action == "resume" else None
    folder.mkdir(parents=True, exist_ok=True)
    rerun = f"armtune run {shlex.quote(str(folder / 'config.toml'))} --out {shlex.quote(str(folder))}"
    _atomic_text(
        folder / "config.toml",
        to_toml(cfg, f"The resolved configuration of this run. Rerun it with:\n  {rerun}"),
    )
    started, t0 = _now(), time.perf_counter()
    base = _manifest(
        cfg,
        started=started,
        created=started,
        resumed=action == "resume",
        sessions=int((previous or {}).get("sessions", 0)) + 1,
        executor=_executor_label(executor) if exp.campaign else "this process",
        **_provenance(),
        **({"stale_lock": lock.stale.to_dict()} if lock.stale is not None else {}),
    )
    before = float((previous or {}).get("wall_time_total_s", 0.0))

    def manifest(status: str, **extra: Any) -> None:
        wall = time.perf_counter() - t0
        _write_json(
            folder / "manifest.json",
            base | {"status": status, "wall_time_s": wall, "wall_time_total_s": before + wall} | extra,
        )

    manifest("running", finished=None)
    try:
        result = exp.run(cfg, folder, action == "resume", note, executor)
        summary = exp.summarize(result, cfg.budget)
    except KeyboardInterrupt:
        try:
            manifest("interrupted", finished=_now())
        except ResultsError:
            pass
        raise
    except BaseException as exc:
        if (
            action == "fresh"
            and not (set(_files(folder)) - {"config.toml", "manifest.json"})
            and not (folder / "checkpoint").exists()
        ):
            shutil.rmtree(folder, ignore_errors=True)
        else:
            try:
                manifest("failed", finished=_now(), error=f"{type(exc).__name__}: {exc}")
            except ResultsError:
                pass  # the disk refuses this write too: the error to report is the first one
        raise
    _write_json(folder / "summary.json", summary.to_dict())
    _atomic_text(folder / "summary.md", summary_markdown([summary], title=_summary_title(exp, cfg)))
    wall = time.perf_counter() - t0
    timing = result.timing() if hasattr(result, "timing") else {}
    manifest("complete", finished=_now(), files=_files(folder), timing=timing)
    note(StepProgress(exp.name, "done", f"done in {wall:.0f} s", 1, 1))
    return ExperimentOutcome(exp.slug, exp.id, folder, "complete", wall, summary)


def reproduce(
    out_dir: str | Path,
    names: Sequence[str] | None = None,
    *,
    budget: str = "quick",
    resume: bool = False,
    overwrite: bool = False,
    progress: ProgressFn | None = None,
    executor: ExecutorChoice = None,
) -> ReproduceOutcome:
    """Run the paper's experiments (default all, in the paper's order) on a shipped budget.

    Parameters
    ----------
    out_dir : str or Path
        Top results folder; experiment ``name`` goes to ``out_dir/name``.
    names : sequence of str, optional
        Experiment names or ids, each resolved at ``budget`` by
        :func:`~armtune.experiments.registry.resolve` (``"tuners"`` at the standard budget:
        ``tuners-v2``); default every registered experiment
        (:func:`~armtune.experiments.registry.experiment_names`), each by its key.
    budget : {"quick", "standard", "full"}
        The quick budget (minutes), the standard one (a verdict where an experiment has one, tens of
        minutes) or the paper's.
    resume, overwrite, progress, executor
        As for :func:`run_config`, per experiment. Every folder is checked before anything runs.
    """
    keys = list(dict.fromkeys(resolve(n, budget).slug for n in names)) if names else list(experiment_names())
    cfgs = [shipped_config(k, budget) for k in keys]
    top = Path(out_dir)
    if top.exists() and not top.is_dir():
        raise ConfigError(f"{top} is a file; choose another --out")
    with FolderLock(top):
        return _reproduce(top, keys, cfgs, budget, resume, overwrite, progress, executor)


def _reproduce(
    top: Path,
    keys: list[str],
    cfgs: list[ExperimentConfigFile],
    budget: str,
    resume: bool,
    overwrite: bool,
    progress: ProgressFn | None,
    executor: ExecutorChoice,
) -> ReproduceOutcome:
    """:func:`reproduce` once the top folder is held."""
    actions = [_check_folder(top / k, c, resume, overwrite) for k, c in zip(keys, cfgs, strict=True)]
    started, t0 = _now(), time.perf_counter()
    base = {
        "experiment": "reproduce",
        "id": "reproduce",
        "version": 1,
        "title": f"Reproduction of the paper ({budget} budget): {', '.join(keys)}",
        "paper": PAPER,
        "budget": budget,
        "experiments": keys,
        "seeds": {k: c.seeds() for k, c in zip(keys, cfgs, strict=True)},
        "started": started,
        **_provenance(),
        "load_average_at_start": _load_average(),
    }

    def manifest(status: str, **extra: Any) -> None:
        state = {"status": status, "wall_time_s": time.perf_counter() - t0}
        _write_json(top / "manifest.json", base | state | {"load_average": _load_average()} | extra)

    manifest("running", finished=None)
    outcomes = []
    try:
        for key, cfg, action in zip(keys, cfgs, actions, strict=True):
            outcomes.append(_run_in(cfg, top / key, action, progress, executor))
    except KeyboardInterrupt:
        manifest("interrupted", finished=_now(), done=[o.name for o in outcomes])
        raise
    except BaseException as exc:
        manifest(
            "failed", finished=_now(), done=[o.name for o in outcomes], error=f"{type(exc).__name__}: {exc}"
        )
        raise
    wall = time.perf_counter() - t0
    summaries = [o.summary for o in outcomes]
    times = ", ".join(
        f"{o.name} {o.wall_time_s:.0f} s" + (" (earlier)" if o.status == "skipped" else "") for o in outcomes
    )
    preamble = (
        f"Paper: *{PAPER}*. Budget: **{budget}**. armtune {__version__}"
        + (f", commit {base['git_commit'][:10]}" if base.get("git_commit") else "")
        + f". Wall time {wall:.0f} s ({times}) on {os.cpu_count()} CPUs. Every experiment's full tables, "
        "figures and configuration are in its subfolder."
    )
    _atomic_text(
        top / "summary.md",
        summary_markdown(summaries, title="armtune reproduce: paper vs ours", preamble=preamble),
    )
    _write_json(top / "summary.json", {"budget": budget, "experiments": [s.to_dict() for s in summaries]})
    manifest(
        "complete",
        finished=_now(),
        experiment_wall_times_s={o.name: o.wall_time_s for o in outcomes},
        files=[p for p in _files(top) if "/" not in p],
    )
    return ReproduceOutcome(top, budget, tuple(outcomes), wall)


def build_report_if_available(folder: str | Path) -> tuple[Path | None, str]:
    """Build ``folder/report.html`` with :func:`armtune.results.report.build_report` if that module exists.

    Returns
    -------
    (path or None, note)
        The page, or None with a one-line reason (module missing, or the report failed).
    """
    try:
        from armtune.results.report import build_report  # type: ignore[import-not-found, unused-ignore]
    except ModuleNotFoundError as exc:
        if exc.name not in ("armtune.results.report",):
            raise
        return None, "no HTML report: this armtune has no armtune.results.report module"
    try:
        return Path(build_report(folder)), ""
    except Exception as exc:  # the results are complete; a failing report must not hide them
        return None, f"the HTML report failed ({type(exc).__name__}: {exc})"


__all__ = [
    "DEPENDENCIES",
    "ExperimentOutcome",
    "ReproduceOutcome",
    "StepProgress",
    "build_report_if_available",
    "dependency_versions",
    "git_state",
    "kernel_cache",
    "machine",
    "read_manifest",
    "reproduce",
    "run_config",
]
