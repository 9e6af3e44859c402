"""Shared fixtures: a seeded generator and a temporary results folder."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture
def rng() -> np.random.Generator:
    """A generator with a fixed seed, so every test draws the same numbers on every run."""
    return np.random.default_rng(20250331)


@pytest.fixture
def results_dir(tmp_path):
    """An empty folder for a test's results."""
    path = tmp_path / "results"
    path.mkdir()
    return path
