"""The registry of versioned experiments and their configuration files.

Every paper experiment is registered under a versioned id (``table1-v3``, ``table4-v1``): a change that
alters the numbers it reports bumps the version, so a results folder says which definition produced
it. An earlier version the code still runs stays accepted in a file (``experiment = "table1-v2"``) and
its folder says that version. Each ships a TOML file in ``armtune/experiments/configs/`` with the
paper's budget (``full``), a ``[quick]`` table of overrides for ``armtune reproduce`` and, where it has
one, a ``[standard]`` table (without it the standard budget is the quick one): :func:`shipped_config`.
:func:`load_config` reads and validates a user's file, :func:`to_toml` writes a resolved config back
as commented TOML it accepts (``armtune config show``, ``config.toml`` in every results folder).

A bare name (``"table4"``) in a file means the first registered version; a later version registered
beside it (``table4-v2``) has its own key, which is also its subfolder and shipped file's name.
:func:`resolve` is what ``armtune reproduce NAME --budget B`` runs: a versioned id or key exactly that
experiment; a bare name its first version at the quick and full budgets, and at the standard budget
its newest version with a ``[standard]`` table (``tuners``: ``tuners-v2``).
"""

from __future__ import annotations

import dataclasses
import importlib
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
from armtune.experiments.schema import ExperimentConfigFile, Table1ConfigFile, format_value, merge, validate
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
    name, version : str, int
        Short name (``"table4"``) and the version, bumped by every change to the reported numbers.
    title, outputs : str
        One line for tables and reports; what it reproduces (tables and figures of the paper).
    schema : type
        The pydantic model of its TOML file.
    runner, summary : str
        ``"module:function"`` of its runner, ``f(config, folder, resume, progress) -> result``, and of
        its headline, ``f(result, budget) -> Summary`` (imported when first used).
    check : str, optional
        ``"module:function"`` of what its run checks before the work starts, ``f(config)``, raising
        :class:`~armtune.errors.ConfigError` (``armtune config check`` runs it too).
    campaign : bool
        Its work is a campaign (:mod:`armtune.campaign`): the runner takes an ``executor`` keyword.
    key : str, optional
        Its registry key, subfolder and shipped TOML name (default: ``name``).
    earlier : tuple of int
        Earlier versions still accepted in a file, run by the same runner with that version's
        definition (read off the config's ``experiment``); not shipped, not part of ``armtune reproduce``.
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
        """Run ``config`` into ``folder`` with the registered runner; returns its result object
        (``executor``, an :class:`~armtune.campaign.Executor`, spec or name, goes to campaign runners)."""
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
    module, _, attr = ref.partition(":")
    return getattr(importlib.import_module(module), attr)


def _register(schema: type[ExperimentConfigFile]) -> None:
    """Register ``schema``'s experiment: its ``EXPERIMENT`` id, ``EARLIER`` ids, ``TITLE`` and ``OUTPUTS``;
    the runner and headline named after its module, its check that module's ``preflight`` where it has
    one, a campaign where it has an ``[execution]`` section, the key its id where an earlier version of
    the name is registered before it."""
    name, version = schema.EXPERIMENT.rsplit("-v", 1)
    module = importlib.import_module(schema.__module__)
    stem = name if schema.__module__.endswith(".schema") else schema.__module__.rsplit(".", 1)[1]
    key = schema.EXPERIMENT if any(e.name == name for e in _REGISTERED.values()) else name
    _REGISTERED[key] = Experiment(
        name,
        int(version),
        schema.TITLE,
        schema,
        schema.OUTPUTS,
        f"armtune.results.runner:run_{stem}_config",
        f"armtune.results.summary:{stem}_summary",
        f"{schema.__module__}:preflight" if hasattr(module, "preflight") else None,
        "execution" in schema.model_fields,
        key if key != name else "",
        tuple(int(e.rsplit("-v", 1)[1]) for e in schema.EARLIER),
    )


_REGISTERED: dict[str, Experiment] = {}
for _schema in (Table1ConfigFile, Table4Config, Table4V2Config, Table4V3Config, ILCConfig, MonteCarloConfig):
    _register(_schema)
for _schema in (MonteCarloV2Config, TunersConfig, TunersV2Config, AblationConfig):
    _register(_schema)
EXPERIMENTS: Mapping[str, Experiment] = MappingProxyType(_REGISTERED)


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


def _shipped(exp: Experiment) -> tuple[dict[str, Any], Path]:
    """The shipped file of ``exp``: its data and its folder."""
    with resources.as_file(
        resources.files("armtune") / "experiments" / "configs" / f"{exp.slug}.toml"
    ) as path:
        return _read_toml(Path(path), f"{exp.slug}.toml (shipped)"), Path(path).parent


def _has_standard(exp: Experiment) -> bool:
    """Whether the shipped file of ``exp`` has a ``[standard]`` table."""
    return isinstance(_shipped(exp)[0].get("standard"), dict)


def _check_budget(budget: str) -> None:
    if budget not in BUDGETS:
        raise ConfigError(f"budget must be one of {', '.join(BUDGETS)}, got {budget!r}")


def resolve(name: str, budget: str = "quick") -> Experiment:
    """The experiment ``armtune reproduce name --budget budget`` runs.

    A versioned id or registry key (``"tuners-v1"``, ``"table4-v2"``) names exactly that experiment; a
    bare name (``"tuners"``) its first version at the ``quick`` and ``full`` budgets, and at the
    ``standard`` budget its newest version with a ``[standard]`` table (else its first).

    Raises
    ------
    ConfigError
        For an unknown name or budget.
    """
    _check_budget(budget)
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
def parse_config(data: Mapping[str, Any], source: str, base_dir: Path | None = None) -> ExperimentConfigFile:
    """Validate parsed TOML ``data`` (its ``experiment`` key picks the schema); ``source`` names it in
    messages, ``base_dir`` is the folder its relative paths are against (default: the working directory).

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
    _check_budget(budget)
    data, base_dir = _shipped(exp)
    quick = data.pop("quick", {})
    standard = data.pop("standard", None)
    if budget == "quick" or (budget == "standard" and standard is None):
        data = merge(data, quick)
    elif budget == "standard":
        data = merge(data, standard)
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


__all__ = ["BUDGETS", "EXPERIMENTS", "Experiment", "describe", "experiment_ids", "experiment_names"]
__all__ += ["get_experiment", "load_config", "parse_config", "resolve", "shipped_config", "to_toml"]
