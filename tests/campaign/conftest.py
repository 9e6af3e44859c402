"""Fixtures of the campaign tests: the quick Table 1 config file and its tables computed once, in this
process, by the local executor: the reference every other executor must match byte for byte."""

from __future__ import annotations

from pathlib import Path

import pytest

from armtune.experiments.registry import load_config
from armtune.results.runner import run_config

from .helpers import QUICK_TOML, tables


@pytest.fixture(scope="session")
def quick_toml(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("campaign-config") / "quick_table1.toml"
    path.write_text(QUICK_TOML)
    return path


@pytest.fixture(scope="session")
def reference(quick_toml, tmp_path_factory) -> dict[str, bytes]:
    out = tmp_path_factory.mktemp("campaign-reference") / "local"
    run_config(load_config(quick_toml), out, executor="local")
    return tables(out)
