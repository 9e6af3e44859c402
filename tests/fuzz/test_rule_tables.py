"""Fuzzing fuzzy rule tables: the shipped TOML tables and their CSV form, with one thing broken.

Each input is ``armtune/data/rules/critical.toml`` or ``overdamped.toml`` with one key mutated
(:func:`tests.fuzz._mutate.mutated`: a level NaN or not a number, a row of the wrong size or missing, a
set's centres, width or universe off, an unknown key, a table emptied) or its text cut short, or the
same tables as CSV rows ``e, de, kp, kd`` with a cell, row, column or header broken.
:meth:`armtune.control.SchedulerRules.load` must return rules whose levels and factors are finite or
raise one line naming the file; a share of the inputs also goes through ``armtune config check`` of an
experiment file whose ``[fuzzy] rules`` is the mutated table.
"""

from __future__ import annotations

import sys
from importlib import resources

import numpy as np
import pytest
import tomli_w
from hypothesis import example, given
from hypothesis import strategies as st

from tests.fuzz._mutate import mutated
from tests.fuzz._shared import check_config
from tests.fuzz.test_csv_motions import CELLS
from tests.fuzzing import fuzz_settings, guarded, guarded_call

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

RULES = resources.files("armtune") / "data" / "rules"
NAMES = ("critical", "overdamped")
DOCS = {n: tomllib.loads((RULES / f"{n}.toml").read_text(encoding="utf-8")) for n in NAMES}


def _csv_rows(name: str) -> list[list[str]]:
    from armtune.control import SchedulerRules

    rules = SchedulerRules.load(name)
    labels = rules.sets.labels
    rows = [["e", "de", "kp", "kd"]]
    for i, a in enumerate(labels):
        for j, b in enumerate(labels):
            rows.append([a, b, repr(float(rules.kp[i, j])), repr(float(rules.kd[i, j]))])
    return rows


CSVS = {n: _csv_rows(n) for n in NAMES}


@st.composite
def mutated_toml(draw) -> tuple[str, str]:
    name = draw(st.sampled_from(NAMES))
    text = tomli_w.dumps(DOCS[name])
    if draw(st.integers(0, 9)) == 0:
        return ".toml", text[: draw(st.integers(0, len(text) - 1))]
    doc, _ = draw(mutated(DOCS[name]))
    return ".toml", tomli_w.dumps(doc)


@st.composite
def mutated_csv(draw) -> tuple[str, str]:
    rows = [list(r) for r in CSVS[draw(st.sampled_from(NAMES))]]
    kind = draw(
        st.sampled_from(
            [
                "cell",
                "cell",
                "label",
                "drop_row",
                "repeat_row",
                "drop_column",
                "header",
                "extra",
                "cut",
                "swap_outputs",
            ]
        )
    )
    r = draw(st.integers(1, len(rows) - 1))
    c = draw(st.integers(0, 3))
    if kind == "cell":
        rows[r][draw(st.integers(2, 3))] = draw(CELLS)
    elif kind == "label":
        rows[r][draw(st.integers(0, 1))] = draw(st.sampled_from(["XL", "", "zo", " NL", "PL "]) | CELLS)
    elif kind == "drop_row":
        del rows[r]
    elif kind == "repeat_row":
        rows.append(list(rows[r]))
    elif kind == "drop_column":
        rows = [row[:c] + row[c + 1 :] for row in rows]
    elif kind == "header":
        rows[0][c] = draw(st.sampled_from(["", "x", "kp", "e", "Kp", "kd [-]"]))
    elif kind == "extra":
        rows[r].append("1.0")
    elif kind == "swap_outputs":
        rows = [[a, b, d, e] for a, b, e, d in rows]
    text = "\n".join(",".join(row) for row in rows) + "\n"
    if kind == "cut":
        text = text[: draw(st.integers(0, len(text) - 1))]
    return ".csv", text


#: A text that starts with this is written as Latin-1 (not UTF-8), without it.
LATIN1 = "\x00latin-1:"

TABLES = st.tuples(st.one_of(mutated_toml(), mutated_csv()), st.integers(0, 9)).map(
    lambda c: c[0] if c[1] else (c[0][0], LATIN1 + "\xe9" + c[0][1])
)


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("rules")


def load(folder, suffix: str, text: str):
    from armtune.control import SchedulerRules

    path = folder / f"rules-fuzzed{suffix}"
    path.write_bytes(
        text.encode("utf-8")
        if not text.startswith(LATIN1)
        else text[len(LATIN1) :].encode("latin-1", "replace")
    )
    rules = guarded_call(SchedulerRules.load, path, names=[path.name], fmt="rules")
    if rules is not None:
        assert np.all(np.isfinite(rules.levels)), f"{path.name}: levels are not finite"
        x = np.linspace(-1.5, 1.5, 7)
        kp, kd = rules.factors(x, x[::-1], np.ones(7), np.ones(7))
        assert np.all(np.isfinite(kp)) and np.all(np.isfinite(kd)), f"{path.name}: factors not finite"
    return rules


@fuzz_settings("rules", 0.97)
@given(case=TABLES)
@example(case=(".csv", "\n".join(",".join(r) for r in CSVS["critical"]) + "\n"))
@example(case=(".csv", LATIN1 + "e,de,kp,kd\n\xe9,NL,1,1\n"))  # UnicodeDecodeError
@example(case=(".toml", LATIN1 + 'name = "\xe9"\n'))  # UnicodeDecodeError
@example(
    case=(".csv", "\n".join(",".join(r) for r in [["", *CSVS["critical"][0][1:]], *CSVS["critical"][1:]]))
)
def test_rule_table_mutated(folder, case):
    load(folder, *case)


@fuzz_settings("rules", 0.03)
@given(case=TABLES)
def test_rule_table_mutated_through_config_check(folder, case):
    suffix, text = case
    table = folder / f"config-rules{suffix}"
    table.write_bytes(
        text.encode("utf-8")
        if not text.startswith(LATIN1)
        else text[len(LATIN1) :].encode("latin-1", "replace")
    )
    path = folder / "rules-config.toml"
    path.write_text(check_config(rules=table.name), encoding="utf-8")
    guarded(["config", "check", path], names=[table.name, "fuzzy.", "simulation."], fmt="rules")
