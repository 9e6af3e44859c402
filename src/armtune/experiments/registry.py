"""The registered experiments, in the paper's order, and their configuration files.

Each experiment is registered by its config model (:class:`~armtune.campaign.registry.Registry`):
under its name, or under its id where an earlier-registered version has the name (``table4-v2``);
its shipped file is ``armtune/experiments/configs/<key>.toml``, its runner and headline live in
:mod:`armtune.results.runner` and :mod:`armtune.results.summary`. :func:`resolve` is what ``armtune
reproduce NAME --budget B`` runs; :func:`load_config` reads a user's file, :func:`to_toml` writes a
config back as the commented TOML it accepts (``armtune config show``, ``config.toml`` in every
results folder).
"""

from __future__ import annotations

from importlib import resources

from armtune.campaign.registry import Experiment, Registry
from armtune.experiments.ilc import ILCConfig
from armtune.experiments.montecarlo import MonteCarloConfig
from armtune.experiments.montecarlo_v2 import MonteCarloV2Config
from armtune.experiments.schema import Table1ConfigFile
from armtune.experiments.table4 import Table4Config
from armtune.experiments.table4_v2 import Table4V2Config
from armtune.experiments.table4_v3 import Table4V3Config
from armtune.experiments.tuners import AblationConfig, TunersConfig, TunersV2Config

REGISTRY = Registry(
    resources.files("armtune") / "experiments" / "configs",
    runners="armtune.results.runner",
    summaries="armtune.results.summary",
)
register = REGISTRY.register

register(Table1ConfigFile)
register(Table4Config)
register(Table4V2Config)
register(Table4V3Config)
register(ILCConfig)
register(MonteCarloConfig)
register(MonteCarloV2Config)
register(TunersConfig)
register(TunersV2Config)
register(AblationConfig)

EXPERIMENTS = REGISTRY.experiments
experiment_names = REGISTRY.names
experiment_ids = REGISTRY.ids
get_experiment = REGISTRY.get
resolve = REGISTRY.resolve
describe = REGISTRY.describe
parse_config = REGISTRY.parse
load_config = REGISTRY.load
shipped_config = REGISTRY.shipped
to_toml = REGISTRY.to_toml

__all__ = ["EXPERIMENTS", "REGISTRY", "Experiment", "describe", "experiment_ids", "experiment_names"]
__all__ += ["get_experiment", "load_config", "parse_config", "register", "resolve", "shipped_config"]
__all__ += ["to_toml"]
