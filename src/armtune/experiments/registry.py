"""The registry of versioned experiments, read off their config models, and their configuration files.

Every paper experiment is registered under a versioned id (``table1-v3``, ``table4-v1``): a change that
alters the numbers it reports bumps the version, so a results folder says which definition produced it;
an earlier version the code still runs stays accepted in a file (``experiment = "table1-v2"``). A bare
name (``"table4"``) means the first registered version; a later one (``table4-v2``) has its own key, its
subfolder and shipped file's name in ``armtune/experiments/configs/`` (:func:`shipped_config`, at the
budgets of :func:`~armtune.config_files.at_budget`). :func:`resolve` is what ``armtune reproduce NAME
--budget B`` runs; :func:`load_config` reads a user's file, :func:`to_toml` writes a config back as the
commented TOML it accepts (``armtune config show``, ``config.toml`` in every results folder).
"""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Any

from armtune.config_files import at_budget, check_budget, one_budget, read_toml, validate
from armtune.config_files import to_toml as section_toml
from armtune.errors import ConfigError
from armtune.experiments.ilc import ILCConfig
from armtune.experiments.montecarlo import MonteCarloConfig
from armtune.experiments.montecarlo_v2 import MonteCarloV2Config
from armtune.experiments.schema import ExperimentConfigFile, Table1ConfigFile
from armtune.experiments.table4 import Table4Config
from armtune.experiments.table4_v2 import Table4V2Config
from armtune.experiments.table4_v3 import Table4V3Config
from armtune.experiments.tuners import AblationConfig, TunersConfig, TunersV2Config
from armtune.sections import format_value


@dataclass(frozen=True)
class Experiment:
    """A registered experiment, read off its config model.

    Attributes
    ----------
    schema : type
        The pydantic model of its TOML file: its id (``EXPERIMENT``), the earlier ids it still accepts
        (``EARLIER``), ``TITLE`` and ``OUTPUTS``; a campaign (:mod:`armtune.campaign`, the runner takes
        an ``executor``) when it has an ``[execution]`` section.
    slug : str
        Its registry key, subfolder and shipped TOML name: the name (``"table4"``), or the id where an
        earlier-registered version has the name.
    version : int
        The version, bumped by every change to the reported numbers (an earlier one still accepted in a
        file is run by the same runner with that version's definition, read off the config).
    """

    schema: type[ExperimentConfigFile]
    slug: str
    version: int

    name = property(lambda self: self.schema.EXPERIMENT.rsplit("-v", 1)[0], doc="The name, ``table4``.")
    id = property(lambda self: f"{self.name}-v{self.version}", doc="The versioned id, ``name-vN``.")
    title = property(lambda self: self.schema.TITLE, doc="One line for tables and reports.")
    outputs = property(lambda self: self.schema.OUTPUTS, doc="What it reproduces of the paper.")
    campaign = property(lambda self: "execution" in self.schema.model_fields, doc="Its work is a campaign.")

    @property
    def earlier(self) -> tuple[int, ...]:
        """Earlier versions still accepted in a file (not shipped, not part of ``armtune reproduce``)."""
        return tuple(int(e.rsplit("-v", 1)[1]) for e in self.schema.EARLIER)

    @property
    def check(self) -> Callable[[Any], Any] | None:
        """Its module's ``preflight(config)``, what its run checks before the work starts, raising
        :class:`~armtune.errors.ConfigError` (``armtune config check`` runs it too), if it has one."""
        return getattr(importlib.import_module(self.schema.__module__), "preflight", None)

    def _named(self, module: str, pattern: str) -> Any:
        """``module``'s function ``pattern`` of the schema's module name (the name for the schema's own)."""
        stem = self.schema.__module__.rsplit(".", 1)[1]
        name = pattern.format(self.name if stem == "schema" else stem)
        return getattr(importlib.import_module(module), name)

    def run(
        self, config: ExperimentConfigFile, folder: Path, resume: bool, progress: Any, executor: Any = None
    ) -> Any:
        """Run ``config`` into ``folder`` with its runner, ``armtune.results.runner.run_<module>_config``;
        returns its result object (``executor``, an :class:`~armtune.campaign.Executor`, spec or name,
        goes to campaign runners)."""
        extra = {"executor": executor} if self.campaign else {}
        runner = self._named("armtune.results.runner", "run_{}_config")
        return runner(config, folder, resume, progress, **extra)

    def preflight(self, config: ExperimentConfigFile) -> None:
        """Everything the run checks at its start (robot, motion, disturbance, step), nothing simulated."""
        if self.check is not None:
            self.check(config)

    def summarize(self, result: Any, budget: str) -> Any:
        """Its headline, :mod:`armtune.results.summary`'s ``<module>_summary`` of a run's result."""
        return self._named("armtune.results.summary", "{}_summary")(result, budget)


def _registered(*schemas: type[ExperimentConfigFile]) -> dict[str, Experiment]:
    """The experiments of ``schemas`` by key, in order (a later version of a name under its id)."""
    out: dict[str, Experiment] = {}
    for schema in schemas:
        name, version = schema.EXPERIMENT.rsplit("-v", 1)
        key = schema.EXPERIMENT if any(e.name == name for e in out.values()) else name
        out[key] = Experiment(schema, key, int(version))
    return out


_SCHEMAS = (Table1ConfigFile, Table4Config, Table4V2Config, Table4V3Config, ILCConfig, MonteCarloConfig)
_SCHEMAS += (MonteCarloV2Config, TunersConfig, TunersV2Config, AblationConfig)
EXPERIMENTS: Mapping[str, Experiment] = MappingProxyType(_registered(*_SCHEMAS))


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
        return read_toml(Path(path), f"{exp.slug}.toml (shipped)"), Path(path).parent


def _has_standard(exp: Experiment) -> bool:
    """Whether the shipped file of ``exp`` has a ``[standard]`` table."""
    return isinstance(_shipped(exp)[0].get("standard"), dict)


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
    check_budget(budget)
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


def load_config(path: str | Path) -> ExperimentConfigFile:
    """Read and validate a user's experiment file (relative paths in it: against its folder)."""
    p = Path(path)
    data = read_toml(p, str(path))
    one_budget(data, str(path))
    return parse_config(data, str(path), p.parent.resolve())


def shipped_config(name: str, budget: str = "quick") -> ExperimentConfigFile:
    """A registered experiment's shipped config at the ``quick``, ``standard`` or ``full`` (paper's)
    budget (:func:`~armtune.config_files.at_budget`)."""
    exp = get_experiment(name)
    check_budget(budget)
    data, base_dir = _shipped(exp)
    return parse_config(at_budget(data, budget), f"{exp.slug} ({budget}, shipped)", base_dir)


def to_toml(cfg: ExperimentConfigFile, header: str = "") -> str:
    """The resolved config as TOML with a comment per key (valid input to :func:`load_config`): under
    its id, title and what it reproduces, and ``header``'s lines, the sections that do not change the
    numbers last."""
    top = [f"{cfg.experiment}: {cfg.TITLE}", f"reproduces {cfg.OUTPUTS}", *header.splitlines()]
    return section_toml(cfg, top, last=cfg.NEUTRAL)


__all__ = ["EXPERIMENTS", "Experiment", "describe", "experiment_ids", "experiment_names"]
__all__ += ["get_experiment", "load_config", "parse_config", "resolve", "shipped_config", "to_toml"]
