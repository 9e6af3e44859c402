"""The ``armtune`` command line: thin commands over the library and the experiments.

Each command parses its options, makes one library call and prints. The application and its error
policy live in :mod:`armtune.cli.app`; importing this package registers every command on it, in the
order ``armtune --help`` lists them.
"""

# ruff: noqa: I001
from armtune.cli.app import app
from armtune.cli import info
from armtune.cli import robots
from armtune.cli import experiments
from armtune.cli import simulate
from armtune.cli import tune
from armtune.cli import results
from armtune.cli import stability
from armtune.cli import fuzzy
from armtune.cli import deploy
from armtune.cli.app import literal_help

literal_help(app)

__all__ = [
    "app",
    "deploy",
    "experiments",
    "fuzzy",
    "info",
    "results",
    "robots",
    "simulate",
    "stability",
    "tune",
]
