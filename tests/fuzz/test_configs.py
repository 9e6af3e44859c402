"""Fuzzing experiment files: every shipped config with one key mutated, through ``armtune config check``.

Each input is a shipped file (its ``[quick]`` table left out: a user's file has none) with one
mutation (:func:`tests.fuzz._mutate.mutated`), or its text cut short. ``armtune config check`` must
accept it (exit 0) or refuse it in one line that names the file (exit 2), never a traceback.
"""

from __future__ import annotations

import sys
from importlib import resources
from pathlib import Path

import pytest
import tomli_w
from hypothesis import example, given
from hypothesis import strategies as st

from tests.fuzz._mutate import leaves, mutated
from tests.fuzzing import fuzz_settings, guarded

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

CONFIGS = resources.files("armtune") / "experiments" / "configs"

#: Share of the format's inputs per shipped file: the arm experiments' check builds the robot, the
#: motion and the disturbance (0.1 s to 1 s), Table 1's only validates.
SHARES = {
    "table1": 0.40,
    "table4": 0.12,
    "montecarlo": 0.10,
    "tuners": 0.08,
    "tuners-v2": 0.05,
    "ablation": 0.04,
    "table4-v2": 0.05,
    "table4-v3": 0.05,
    "montecarlo-v2": 0.05,
    "ilc": 0.06,
}


def shipped(name: str) -> dict:
    """The shipped file ``name.toml`` parsed, without its ``[quick]`` overrides."""
    data = tomllib.loads((CONFIGS / f"{name}.toml").read_text(encoding="utf-8"))
    data.pop("quick", None)
    return data


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("configs")


def fields(name: str) -> list[str]:
    """Every ``section.key`` of the shipped file (what an error may name instead of the file)."""
    return [".".join(map(str, p)) for p in leaves(shipped(name)) if len(p) > 1]


def check(folder: Path, name: str, text: str):
    path = folder / f"{name}-fuzzed.toml"
    path.write_text(text, encoding="utf-8")
    return guarded(["config", "check", path], names=[path.name, *fields(name)], fmt="config")


def _document(name: str):
    doc = shipped(name)
    text = tomli_w.dumps(doc)
    return st.one_of(
        mutated(doc).map(lambda m: tomli_w.dumps(m[0])),
        st.integers(0, len(text) - 1).map(lambda k: text[:k]),
    )


#: Inputs that gave a two-line error: a key or value with a line break (``\\n``, NEL) was echoed raw.
LINE_BREAKS = ['experiment = "\\u0085"\n', '"\\n" = nan\nexperiment = "table1"\n']


def changed(name: str, path: str, value) -> str:
    """The shipped file ``name`` with the key ``path`` ("motion.duration") set to ``value``, as TOML."""
    doc = shipped(name)
    *tables, key = path.split(".")
    node = doc
    for t in tables:
        node = node.setdefault(t, {})
    node[key] = value
    return tomli_w.dumps(doc)


#: One-key changes that broke ``config check``: a traceback (MemoryError, OverflowError, a NumPy
#: overflow warning as an error), or a check that never ended.
FOUND = {
    "table4": [
        ("motion.duration", 1e15),  # MemoryError: 1e18 samples allocated
        ("motion.duration", 1e308),  # overflow in the circle's phase
        ("motion.n_via", 10**15),  # MemoryError: 1e15 via points
        ("simulation.dt", 5e-324),  # OverflowError: duration / dt is infinite
        ("simulation.dt", 1e-9),  # MemoryError: 1e10 samples
        ("simulation.substeps", 10**15),  # accepted: a run that would never end
        ("simulation.friction_velocity", 5e-324),  # overflow in the step check's friction mode
        ("plant.viscous", 1e308),  # overflow in the step check's loop mode
        ("controller.kp", 1e308),  # overflow in the step check's loop mode
    ],
    "tuners": [("simulation.sensing.delay", 2000)],  # the stability check of a 2000-sample delay: hours
}


def _test(name: str):
    @fuzz_settings("config", SHARES[name])
    @given(text=_document(name))
    @example(text=LINE_BREAKS[0])
    @example(text=LINE_BREAKS[1])
    def test(folder, text):
        check(folder, name, text)

    for path, value in FOUND.get(name, []):
        test = example(text=changed(name, path, value))(test)
    test.__name__ = f"test_{name.replace('-', '_')}_config_mutated_one_key"
    return test


test_table1_config_mutated_one_key = _test("table1")
test_table4_config_mutated_one_key = _test("table4")
test_montecarlo_config_mutated_one_key = _test("montecarlo")
test_tuners_config_mutated_one_key = _test("tuners")
test_table4_v2_config_mutated_one_key = _test("table4-v2")
test_table4_v3_config_mutated_one_key = _test("table4-v3")
test_montecarlo_v2_config_mutated_one_key = _test("montecarlo-v2")
test_tuners_v2_config_mutated_one_key = _test("tuners-v2")
test_ablation_config_mutated_one_key = _test("ablation")
test_ilc_config_mutated_one_key = _test("ilc")


def test_shares_cover_every_shipped_config():
    names = sorted(p.name[: -len(".toml")] for p in CONFIGS.iterdir() if p.name.endswith(".toml"))
    assert sorted(SHARES) == names
    assert sum(SHARES.values()) == pytest.approx(1.0)
