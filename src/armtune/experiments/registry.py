"""The registry of versioned experiments and their configuration files.

Every paper experiment is registered under a versioned id (``table1-v3``, ``table4-v1``, ``ilc-v1``);
a change that alters the numbers it reports bumps the version, so a results folder always says which
definition produced it. An earlier version that the code can still run with its own definition stays
accepted in a file (``experiment = "table1-v2"``: Table 1 with the ``cmaes`` package's step-size rule
in its CMA-ES), and its results folder says that version. Each ships a TOML file in
``armtune/experiments/configs/`` holding the paper's budget (``full``), with a ``[quick]`` table of
overrides for the quick budget of ``armtune reproduce`` and, where the experiment has one, a
``[standard]`` table for the standard budget between them (without it, the standard budget is the quick
one); :func:`shipped_config` resolves each.
:func:`load_config` reads and validates a user's own file, :func:`to_toml` writes a resolved config
back as commented TOML that :func:`load_config` accepts (``armtune config show``, and ``config.toml``
in every results folder).

Experiment files name their experiment in a top-level ``experiment`` key; the bare name (``"table4"``)
means the first registered version. A later version registered beside an earlier one (``table4-v2``
beside ``table4-v1``, which stays for the paper's reading) has its own registry key, which is also its
subfolder in ``armtune reproduce`` and the name of its shipped TOML file.

What ``armtune reproduce NAME --budget B`` runs is :func:`resolve`: a versioned id or registry key
exactly that experiment; a bare name at the quick and full budgets its first version (as in a file), and
at the standard budget its newest version whose shipped file has a ``[standard]`` table (``tuners``:
``tuners-v2``, the deployable comparison the standard budget is the verdict of; ``tuners-v1`` runs by
its id), since the standard budget of an earlier version without one would be its quick budget.
"""

from __future__ import annotations

import dataclasses
import json
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Any

from pydantic import BaseModel

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from armtune.errors import ConfigError
from armtune.experiments.ilc import ILCConfig
from armtune.experiments.montecarlo import MonteCarloConfig
from armtune.experiments.montecarlo_v2 import MonteCarloV2Config
from armtune.experiments.schema import (
    ExperimentConfigFile,
    Table1ConfigFile,
    format_value,
    validate,
)
from armtune.experiments.table4 import Table4Config
from armtune.experiments.table4_v2 import Table4V2Config
from armtune.experiments.table4_v3 import Table4V3Config
from armtune.experiments.tuners import AblationConfig, TunersConfig, TunersV2Config

BUDGETS = ("quick", "standard", "full")


@dataclass(frozen=True)
class Experiment:
    """A registered experiment.

    Attributes
    ----------
    name : str
        Short name, also the subfolder of ``armtune reproduce`` (``"table4"``).
    version : int
        Bumped by every change that alters the reported numbers.
    title : str
        One line for tables and reports.
    schema : type
        The pydantic model of its TOML file.
    outputs : str
        What it reproduces (tables and figures of the paper).
    runner : str
        ``"module:function"`` of its runner, ``f(config, folder, resume, progress) -> result``
        (imported when first run, so that listing experiments imports no experiment code).
    summary : str
        ``"module:function"`` of its headline, ``f(result, budget) -> Summary``.
    check : str, optional
        ``"module:function"`` of what its run checks before the work starts, ``f(config)``, raising
        :class:`~armtune.errors.ConfigError` (``armtune config check`` runs it too).
    campaign : bool
        Its work is a campaign (:mod:`armtune.campaign`): the runner takes an ``executor`` keyword.
    key : str, optional
        Its registry key, subfolder and shipped TOML name (default: ``name``); set for a version
        registered beside an earlier one of the same name (``"table4-v2"``).
    earlier : tuple of int
        Earlier versions still accepted in a file (``experiment = "table1-v2"``), run by the same
        runner with that version's definition (which the experiment's config reads off its
        ``experiment`` id); not shipped, not part of ``armtune reproduce``.
    """

    name: str
    version: int
    title: str
    schema: type[ExperimentConfigFile]
    outputs: str
    runner: str
    summary: str
    check: str | None = None
    campaign: bool = False
    key: str = ""
    earlier: tuple[int, ...] = ()

    @property
    def id(self) -> str:
        """The versioned id, ``name-vN``."""
        return f"{self.name}-v{self.version}"

    @property
    def slug(self) -> str:
        """The registry key: the subfolder in ``armtune reproduce`` and the shipped TOML's name."""
        return self.key or self.name

    def run(
        self, config: ExperimentConfigFile, folder: Path, resume: bool, progress: Any, executor: Any = None
    ) -> Any:
        """Run ``config`` into ``folder`` with the registered runner; returns its result object.

        ``executor`` (an :class:`~armtune.campaign.Executor`, spec or name) goes to campaign runners;
        the others run in this process.
        """
        extra = {"executor": executor} if self.campaign else {}
        return _resolve(self.runner)(config, folder, resume, progress, **extra)

    def preflight(self, config: ExperimentConfigFile) -> None:
        """Everything the run checks at its start (robot, motion, disturbance, step), nothing simulated."""
        if self.check is not None:
            _resolve(self.check)(config)

    def summarize(self, result: Any, budget: str) -> Any:
        """The registered headline of a run's result (a :class:`~armtune.results.summary.Summary`)."""
        return _resolve(self.summary)(result, budget)


def _resolve(ref: str) -> Any:
    import importlib

    module, _, attr = ref.partition(":")
    return getattr(importlib.import_module(module), attr)


EXPERIMENTS: Mapping[str, Experiment] = MappingProxyType(
    {
        "table1": Experiment(
            "table1",
            3,
            "Table 1: I-DBO against DBO, GWO, BKA and baselines on four engineering problems",
            Table1ConfigFile,
            "Table 1, Figs. 3-5",
            "armtune.results.runner:run_table1_config",
            "armtune.results.summary:table1_summary",
            campaign=True,
            earlier=(2,),
        ),
        "table4": Experiment(
            "table4",
            1,
            "Table 4: PD, fuzzy-PD and DBO-fuzzy-PD on the reference circle under disturbance",
            Table4Config,
            "Table 4, Figs. 8-13",
            "armtune.results.runner:run_table4_config",
            "armtune.results.summary:table4_summary",
            "armtune.experiments.table4:preflight",
        ),
        "table4-v2": Experiment(
            "table4",
            2,
            "Table 4 on a realistic loop: best fixed PD, equivalent PD, landscape, stability, paper plant",
            Table4V2Config,
            "Table 4 with fair comparisons (best fixed PD, equivalent PD)",
            "armtune.results.runner:run_table4_v2_config",
            "armtune.results.summary:table4_v2_summary",
            "armtune.experiments.table4_v2:preflight",
            key="table4-v2",
        ),
        "table4-v3": Experiment(
            "table4",
            3,
            "Table 4 on the deployable problem: tuned rows meeting PM and GM on every joint, case and draw",
            Table4V3Config,
            "Table 4's tuned rows with and without margin requirements (the price of deployability)",
            "armtune.results.runner:run_table4_v3_config",
            "armtune.results.summary:table4_v3_summary",
            "armtune.experiments.table4_v3:preflight",
            key="table4-v3",
        ),
        "ilc": Experiment(
            "ilc",
            1,
            "Iterative learning (eq. 17): the error over repeated trials of the circle",
            ILCConfig,
            "the ILC trial curve (eq. 17, 20-28)",
            "armtune.results.runner:run_ilc_config",
            "armtune.results.summary:ilc_summary",
            "armtune.experiments.ilc:preflight",
        ),
        "montecarlo": Experiment(
            "montecarlo",
            1,
            "Monte-Carlo robustness: Table 4's tuned controllers over disturbance and mass-mismatch draws",
            MonteCarloConfig,
            "the IAE distribution (CDF), mean, p95, CVaR_95 and ordering probabilities of Table 4's rows",
            "armtune.results.runner:run_montecarlo_config",
            "armtune.results.summary:montecarlo_summary",
            "armtune.experiments.montecarlo:preflight",
            campaign=True,
        ),
        "montecarlo-v2": Experiment(
            "montecarlo",
            2,
            "Monte-Carlo on the realistic loop: PD, fuzzy-PD, the tuned and the deployable controllers",
            MonteCarloV2Config,
            "the IAE's mean, p95, CVaR_95, the probability of meeting the margins, and orderings",
            "armtune.results.runner:run_montecarlo_v2_config",
            "armtune.results.summary:montecarlo_v2_summary",
            "armtune.experiments.montecarlo_v2:preflight",
            campaign=True,
            key="montecarlo-v2",
        ),
        "tuners": Experiment(
            "tuners",
            1,
            "Tuner comparison: every optimiser on Table 4's tuning problem at equal simulation budgets",
            TunersConfig,
            "a tuner comparison (convergence curves, final costs, Friedman and Wilcoxon-Holm)",
            "armtune.results.runner:run_tuners_config",
            "armtune.results.summary:tuners_summary",
            "armtune.experiments.tuners:preflight",
            campaign=True,
        ),
        "tuners-v2": Experiment(
            "tuners",
            2,
            "Tuner comparison on the deployable problem: margins as constraints, the box derived from them",
            TunersV2Config,
            "a tuner comparison with a verdict: Friedman ranks, Wilcoxon-Holm of I-DBO and of the default "
            "tuner against each, median costs with IQR, convergence curves",
            "armtune.results.runner:run_tuners_config",
            "armtune.results.summary:tuners_summary",
            "armtune.experiments.tuners:preflight",
            campaign=True,
            key="tuners-v2",
        ),
        "ablation": Experiment(
            "ablation",
            1,
            "I-DBO ablation on the deployable problem: DBO, + good point set, + sine factor, I-DBO",
            AblationConfig,
            "the I-DBO ablation on tuning (tuners-v2's problem, budgets and statistics)",
            "armtune.results.runner:run_tuners_config",
            "armtune.results.summary:tuners_summary",
            "armtune.experiments.tuners:preflight",
            campaign=True,
        ),
    }
)


def experiment_names() -> tuple[str, ...]:
    """Registered names, in the paper's order."""
    return tuple(EXPERIMENTS)


def experiment_ids() -> tuple[str, ...]:
    """Registered versioned ids."""
    return tuple(e.id for e in EXPERIMENTS.values())


def get_experiment(key: str) -> Experiment:
    """An experiment by name (``"table4"``) or versioned id (``"table4-v1"``, or an earlier version
    still accepted: ``"table1-v2"``, returned with that ``version``).

    Raises
    ------
    ConfigError
        For an unknown name or version; the message lists the registered ids.
    """
    for exp in EXPERIMENTS.values():
        if key in (exp.slug, exp.name, exp.id):
            return exp
    for exp in EXPERIMENTS.values():
        for v in exp.earlier:
            if key == f"{exp.name}-v{v}":
                return dataclasses.replace(exp, version=v)
    name = str(key).rsplit("-v", 1)[0]
    hint = ""
    if name in EXPERIMENTS:
        exp = EXPERIMENTS[name]
        also = "".join(f"; {exp.name}-v{v} is still accepted" for v in exp.earlier)
        hint = f" ({name} is at {exp.id}{also})"
    raise ConfigError(f"unknown experiment {key!r}{hint}; registered: {', '.join(experiment_ids())}")


def _has_standard(exp: Experiment) -> bool:
    """Whether the shipped file of ``exp`` has a ``[standard]`` table."""
    res = _configs_dir() / f"{exp.slug}.toml"
    with resources.as_file(res) as path:
        return isinstance(_read_toml(Path(path), f"{exp.slug}.toml (shipped)").get("standard"), dict)


def resolve(name: str, budget: str = "quick") -> Experiment:
    """The experiment ``armtune reproduce name --budget budget`` runs.

    A versioned id or registry key (``"tuners-v1"``, ``"table4-v2"``) names exactly that experiment. A
    bare name (``"tuners"``) names its first registered version at the ``quick`` and ``full`` budgets,
    as in a file, and at the ``standard`` budget its newest version whose shipped file has a
    ``[standard]`` table (without one, the standard budget is the quick one; a name no version of which
    has one keeps its first version).

    Raises
    ------
    ConfigError
        For an unknown name or budget.
    """
    if budget not in BUDGETS:
        raise ConfigError(f"budget must be one of {', '.join(BUDGETS)}, got {budget!r}")
    exp = get_experiment(name)
    if budget != "standard" or name != exp.name:
        return exp
    versions = [e for e in EXPERIMENTS.values() if e.name == exp.name and _has_standard(e)]
    return max(versions, key=lambda e: e.version) if versions else exp


def describe(name: str, budget: str) -> str:
    """One line saying what :func:`resolve` picked and at which budget its shipped file runs:
    ``"tuners-v2 at the standard budget ('tuners' at the standard budget: its newest version with
    one)"``, ``"table4-v1 at the quick budget (no standard budget of its own)"``."""
    exp = resolve(name, budget)
    if budget == "standard" and not _has_standard(exp):
        return f"{exp.id} at the quick budget (no standard budget of its own)"
    picked = exp != get_experiment(name)
    return f"{exp.id} at the {budget} budget" + (
        f" ({name!r} at the standard budget: its newest version with one)" if picked else ""
    )


# --- reading --------------------------------------------------------------------------------
def _configs_dir() -> Any:
    return resources.files("armtune") / "experiments" / "configs"


def _merge(base: dict[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``over``'s keys, tables merged key by key; a table of another ``kind`` (a quick
    budget's other motion) replaces the base's whole."""
    out = dict(base)
    for k, v in over.items():
        old = out.get(k)
        merge = (
            isinstance(v, Mapping)
            and isinstance(old, dict)
            and old.get("kind") == v.get("kind", old.get("kind"))
        )
        out[k] = _merge(old, v) if merge else v  # type: ignore[arg-type]
    return out


def parse_config(data: Mapping[str, Any], source: str, base_dir: Path | None = None) -> ExperimentConfigFile:
    """Validate parsed TOML ``data`` (its ``experiment`` key picks the schema).

    Parameters
    ----------
    data : mapping
        The file's content.
    source : str
        How error messages name it.
    base_dir : Path, optional
        Folder that relative paths in it are resolved against (default: the working directory).

    Raises
    ------
    ConfigError
        One line naming the field, its value and what is allowed.
    """
    if "experiment" not in data:
        raise ConfigError(
            f'config {source}: experiment: missing; start the file with experiment = "<id>", one of '
            f"{', '.join(experiment_ids())}"
        )
    key = data["experiment"]
    if not isinstance(key, str):
        raise ConfigError(f"config {source}: experiment = {format_value(key)}: must be a string")
    try:
        exp = get_experiment(key)
    except ConfigError:
        raise ConfigError(
            f"config {source}: experiment = {format_value(key)}: unknown experiment; registered: "
            f"{', '.join(experiment_ids())}"
        ) from None
    return validate(exp.schema, {**data, "experiment": exp.id}, source, base_dir)


def _read_toml(path: Path, source: str) -> dict[str, Any]:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"config {source}: no such file") from None
    except IsADirectoryError:
        raise ConfigError(f"config {source}: is a folder, not a TOML file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"config {source}: cannot read it ({exc})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"config {source}: not valid TOML: {exc}") from None


def load_config(path: str | Path) -> ExperimentConfigFile:
    """Read and validate a user's experiment file (relative paths in it: against its folder)."""
    p = Path(path)
    data = _read_toml(p, str(path))
    for key in ("quick", "standard"):
        if isinstance(data.get(key), dict):
            raise ConfigError(
                f"config {path}: {key} = a table: the [{key}] overrides belong to the shipped files only; "
                "resolve them with 'armtune config show NAME'"
            )
    return parse_config(data, str(path), p.parent.resolve())


def shipped_config(name: str, budget: str = "quick") -> ExperimentConfigFile:
    """A registered experiment's shipped config at the ``quick``, ``standard`` or ``full`` (paper's)
    budget: the file's keys with its ``[quick]`` or ``[standard]`` overrides (the standard budget of a
    file without a ``[standard]`` table is its quick one)."""
    exp = get_experiment(name)
    if budget not in BUDGETS:
        raise ConfigError(f"budget must be one of {', '.join(BUDGETS)}, got {budget!r}")
    res = _configs_dir() / f"{exp.slug}.toml"
    with resources.as_file(res) as path:
        data = _read_toml(Path(path), f"{exp.slug}.toml (shipped)")
        base_dir = Path(path).parent
    quick = data.pop("quick", {})
    standard = data.pop("standard", None)
    if budget == "quick" or (budget == "standard" and standard is None):
        data = _merge(data, quick)
    elif budget == "standard":
        data = _merge(data, standard)
    data["budget"] = budget
    return parse_config(data, f"{exp.slug} ({budget}, shipped)", base_dir)


# --- writing --------------------------------------------------------------------------------
def _comment(model: type[BaseModel], key: str) -> str:
    field = model.model_fields.get(key)
    return f"  # {field.description}" if field is not None and field.description else ""


def to_toml(cfg: ExperimentConfigFile, header: str = "") -> str:
    """The resolved config as TOML with a comment per key (valid input to :func:`load_config`)."""
    exp = get_experiment(cfg.experiment)
    lines = [f"# {exp.id}: {exp.title}", f"# reproduces {exp.outputs}"]
    if header:
        lines += [f"# {h}" if h else "#" for h in header.splitlines()]
    lines.append("")
    model = type(cfg)
    sections: list[tuple[str, BaseModel]] = []
    for key in model.model_fields:
        value = getattr(cfg, key)
        if isinstance(value, BaseModel):
            sections.append((key, value))
        else:
            lines.append(f"{key} = {format_value(value)}{_comment(model, key)}")
    sections.sort(key=lambda item: item[0] in cfg.NEUTRAL)
    for key, section in sections:
        doc = (type(section).__doc__ or "").strip().splitlines()
        lines += ["", *(f"# {doc[0]}" for _ in doc[:1]), f"[{key}]"]
        tables = []
        for name in type(section).model_fields:
            value, comment = getattr(section, name), _comment(type(section), name)
            if dataclasses.is_dataclass(value):  # an options bundle (Sensing): its own sub-table
                tables.append((name, value))
            elif value is None:  # an optional key left unset: shown, commented out
                lines.append(f"# {name} ={comment}")
            elif isinstance(value, dict):
                inline = ", ".join(f"{json.dumps(str(k))} = {format_value(v)}" for k, v in value.items())
                lines.append(f"{name} = {{{inline}}}{comment}")
            else:
                lines.append(f"{name} = {format_value(value)}{comment}")
        for name, value in tables:
            lines += ["", f"[{key}.{name}]{_comment(type(section), name)}"]
            lines += [f"{f.name} = {format_value(getattr(value, f.name))}" for f in dataclasses.fields(value)]
    return "\n".join(lines) + "\n"


__all__ = [
    "BUDGETS",
    "EXPERIMENTS",
    "Experiment",
    "describe",
    "experiment_ids",
    "experiment_names",
    "get_experiment",
    "load_config",
    "parse_config",
    "resolve",
    "shipped_config",
    "to_toml",
]
