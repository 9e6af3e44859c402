"""A registry of versioned experiments: each a config model with a shipped TOML file at three budgets.

An experiment is registered under a versioned id (``table1-v3``, ``table4-v1``) read off its config
model: a change that alters the numbers it reports bumps the version, so a results folder says which
definition produced it; an earlier version the code still runs stays accepted in a file (``experiment =
"table1-v2"``). A bare name (``"table4"``) means the first registered version; a later one
(``table4-v2``) has its own key, which names its results subfolder and its shipped file in the
registry's folder of configs (:meth:`Registry.shipped`, at the budgets of
:func:`~armtune.config_files.at_budget`). :meth:`Registry.resolve` is what ``armtune reproduce NAME
--budget B`` runs; :meth:`Registry.load` reads a user's file, :meth:`Registry.to_toml` writes a config
back as the commented TOML it accepts.

A model is an :class:`~armtune.sections.Section` with the class attributes ``EXPERIMENT`` (its id),
``EARLIER`` (earlier ids it accepts), ``TITLE``, ``OUTPUTS`` and ``NEUTRAL`` (the sections that do not
change the numbers); its run, headline and checks are functions found by name in the modules the
registry is given and in the model's own module.
"""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

from armtune.config_files import at_budget, check_budget, one_budget, read_toml, validate
from armtune.config_files import to_toml as section_toml
from armtune.errors import ConfigError
from armtune.sections import Section, format_value

if TYPE_CHECKING:
    from importlib.resources.abc import Traversable

__all__ = ["Experiment", "Registry"]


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
    runners, summaries : str
        The modules of its runner, ``run_<module>_config``, and of its headline, ``<module>_summary``
        (``<module>``: the last part of the schema's module name, or the experiment's name for a schema
        declared in a module named ``schema``).
    """

    schema: type[Section]
    slug: str
    version: int
    runners: str
    summaries: str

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

    def run(self, config: Section, folder: Path, resume: bool, progress: Any, executor: Any = None) -> Any:
        """Run ``config`` into ``folder`` with its runner (``run_<module>_config`` of :attr:`runners`);
        returns its result object (``executor``, an :class:`~armtune.campaign.Executor`, spec or name,
        goes to campaign runners)."""
        extra = {"executor": executor} if self.campaign else {}
        return self._named(self.runners, "run_{}_config")(config, folder, resume, progress, **extra)

    def preflight(self, config: Section) -> None:
        """Everything the run checks at its start (robot, motion, disturbance, step), nothing simulated."""
        if self.check is not None:
            self.check(config)

    def summarize(self, result: Any, budget: str) -> Any:
        """Its headline, ``<module>_summary`` of :attr:`summaries`, of a run's result."""
        return self._named(self.summaries, "{}_summary")(result, budget)


class Registry:
    """Versioned experiments by key, in the order registered, and their configuration files.

    Parameters
    ----------
    configs : Traversable
        The folder of the shipped files, ``<slug>.toml`` each (a package resource).
    runners, summaries : str
        The modules of the experiments' runners and headlines (:class:`Experiment`).
    """

    def __init__(self, configs: Traversable, *, runners: str, summaries: str) -> None:
        self._configs = configs
        self._modules = {"runners": runners, "summaries": summaries}
        self._experiments: dict[str, Experiment] = {}
        #: The registered experiments by key (read only).
        self.experiments: Mapping[str, Experiment] = MappingProxyType(self._experiments)

    def register(self, schema: type[Section]) -> Experiment:
        """Register the experiment of ``schema``: under its name, or under its id where an
        earlier-registered version has the name."""
        name, version = schema.EXPERIMENT.rsplit("-v", 1)
        key = schema.EXPERIMENT if any(e.name == name for e in self._experiments.values()) else name
        self._experiments[key] = Experiment(schema, key, int(version), **self._modules)
        return self._experiments[key]

    def names(self) -> tuple[str, ...]:
        """Registered keys, in the order registered."""
        return tuple(self._experiments)

    def ids(self) -> tuple[str, ...]:
        """Registered versioned ids."""
        return tuple(e.id for e in self._experiments.values())

    def get(self, key: str) -> Experiment:
        """An experiment by name (``"table4"``) or versioned id (``"table4-v1"``, or an earlier version
        still accepted: ``"table1-v2"``, returned with that ``version``).

        Raises
        ------
        ConfigError
            For an unknown name or version; the message lists the registered ids.
        """
        for exp in self._experiments.values():
            if key in (exp.slug, exp.name, exp.id):
                return exp
        for exp in self._experiments.values():
            for v in exp.earlier:
                if key == f"{exp.name}-v{v}":
                    return dataclasses.replace(exp, version=v)
        name = str(key).rsplit("-v", 1)[0]
        hint = ""
        if name in self._experiments:
            exp = self._experiments[name]
            also = "".join(f"; {exp.name}-v{v} is still accepted" for v in exp.earlier)
            hint = f" ({name} is at {exp.id}{also})"
        raise ConfigError(f"unknown experiment {key!r}{hint}; registered: {', '.join(self.ids())}")

    def _shipped(self, exp: Experiment) -> tuple[dict[str, Any], Path]:
        """The shipped file of ``exp``: its data and its folder."""
        with resources.as_file(self._configs / f"{exp.slug}.toml") as path:
            return read_toml(Path(path), f"{exp.slug}.toml (shipped)"), Path(path).parent

    def _has_standard(self, exp: Experiment) -> bool:
        """Whether the shipped file of ``exp`` has a ``[standard]`` table."""
        return isinstance(self._shipped(exp)[0].get("standard"), dict)

    def resolve(self, name: str, budget: str = "quick") -> Experiment:
        """The experiment ``armtune reproduce name --budget budget`` runs.

        A versioned id or registry key (``"tuners-v1"``, ``"table4-v2"``) names exactly that experiment;
        a bare name (``"tuners"``) its first version at the ``quick`` and ``full`` budgets, and at the
        ``standard`` budget its newest version with a ``[standard]`` table (else its first).

        Raises
        ------
        ConfigError
            For an unknown name or budget.
        """
        check_budget(budget)
        exp = self.get(name)
        if budget != "standard" or name != exp.name:
            return exp
        versions = [e for e in self._experiments.values() if e.name == exp.name and self._has_standard(e)]
        return max(versions, key=lambda e: e.version) if versions else exp

    def describe(self, name: str, budget: str) -> str:
        """One line saying what :meth:`resolve` picked and at which budget its shipped file runs:
        ``"tuners-v2 at the standard budget ('tuners' at the standard budget: its newest version with
        one)"``, ``"table4-v1 at the quick budget (no standard budget of its own)"``."""
        exp = self.resolve(name, budget)
        if budget == "standard" and not self._has_standard(exp):
            return f"{exp.id} at the quick budget (no standard budget of its own)"
        picked = exp != self.get(name)
        return f"{exp.id} at the {budget} budget" + (
            f" ({name!r} at the standard budget: its newest version with one)" if picked else ""
        )

    def parse(self, data: Mapping[str, Any], source: str, base_dir: Path | None = None) -> Any:
        """Validate parsed TOML ``data`` (its ``experiment`` key picks the schema); ``source`` names it
        in messages, ``base_dir`` is the folder its relative paths are against (default: the working
        directory).

        Raises
        ------
        ConfigError
            One line naming the field, its value and what is allowed.
        """
        ids = ", ".join(self.ids())
        if "experiment" not in data:
            raise ConfigError(
                f'config {source}: experiment: missing; start the file with experiment = "<id>", one of {ids}'
            )
        key = data["experiment"]
        if not isinstance(key, str):
            raise ConfigError(f"config {source}: experiment = {format_value(key)}: must be a string")
        try:
            exp = self.get(key)
        except ConfigError:
            raise ConfigError(
                f"config {source}: experiment = {format_value(key)}: unknown experiment; registered: {ids}"
            ) from None
        return validate(exp.schema, {**data, "experiment": exp.id}, source, base_dir)

    def load(self, path: str | Path) -> Any:
        """Read and validate a user's experiment file (relative paths in it: against its folder)."""
        p = Path(path)
        data = read_toml(p, str(path))
        one_budget(data, str(path))
        return self.parse(data, str(path), p.parent.resolve())

    def shipped(self, name: str, budget: str = "quick") -> Any:
        """A registered experiment's shipped config at the ``quick``, ``standard`` or ``full`` (paper's)
        budget (:func:`~armtune.config_files.at_budget`)."""
        exp = self.get(name)
        check_budget(budget)
        data, base_dir = self._shipped(exp)
        return self.parse(at_budget(data, budget), f"{exp.slug} ({budget}, shipped)", base_dir)

    @staticmethod
    def to_toml(cfg: Any, header: str = "") -> str:
        """The resolved config as TOML with a comment per key (valid input to :meth:`load`): under its
        id, title and what it reproduces, and ``header``'s lines, the sections that do not change the
        numbers last."""
        top = [f"{cfg.experiment}: {cfg.TITLE}", f"reproduces {cfg.OUTPUTS}", *header.splitlines()]
        return section_toml(cfg, top, last=cfg.NEUTRAL)
