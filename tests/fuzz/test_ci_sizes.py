"""The testing page states each fuzz test's CI inputs: its table agrees with the tests' settings."""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import pytest

from tests.fuzzing import CI_EXAMPLES, campaign

PAGE = Path(__file__).resolve().parents[2] / "docs" / "testing.md"
MODULES = ("configs", "console", "urdfs", "csv_motions", "rule_tables", "checkpoints", "fuzzy_files", "mjcf")


def _stated() -> dict[str, list[tuple[int, int]]]:
    """Module -> [(inputs, explicit)] in the order of the page's row for it."""
    out = {}
    for line in PAGE.read_text(encoding="utf-8").splitlines():
        m = re.match(r"\| `test_(\w+)\.py[`:].*\| ([\d (+),]+) \|$", line)
        if m:
            counts = re.findall(r"(\d+)(?: \(\+(\d+)\))?", m.group(2))
            out[m.group(1)] = [(int(n), int(e or 0)) for n, e in counts]
    return out


def _settings(module: str) -> list[tuple[int, int]]:
    mod = importlib.import_module(f"tests.fuzz.test_{module}")
    return [
        (
            fn._hypothesis_internal_use_settings.max_examples,
            len(getattr(fn, "hypothesis_explicit_examples", [])),
        )
        for name, fn in vars(mod).items()
        if name.startswith("test_") and hasattr(fn, "hypothesis")
    ]


@pytest.mark.skipif(campaign() is not None, reason="a campaign's sizes are not the CI sizes the page states")
def test_the_testing_page_states_every_fuzz_tests_ci_inputs():
    stated = _stated()
    assert sorted(stated) == sorted(MODULES)
    for module in MODULES:
        assert stated[module] == _settings(module), module


def test_every_format_has_a_ci_size():
    used = set()
    for module in MODULES:
        text = (Path(__file__).parent / f"test_{module}.py").read_text(encoding="utf-8")
        used |= set(re.findall(r'fuzz_settings\("(\w+)"', text))
    assert used == set(CI_EXAMPLES)
