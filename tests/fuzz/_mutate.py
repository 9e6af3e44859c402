"""Hypothesis strategies that mutate one thing of a parsed TOML document (a nested dict).

A mutation picks one place (a key of a table, or a table) and does one thing to it: a value of the
wrong type, out of range, NaN, infinite, empty, huge, a random one; a key added that no schema knows,
a key moved to another table, a key or a table removed. What the schema then says is the test's.
"""

from __future__ import annotations

import copy
import math
from typing import Any

from hypothesis import strategies as st

#: Text without surrogates (not encodable in a UTF-8 file).
TEXT = st.text(st.characters(exclude_categories=("Cs",)), max_size=20)

#: Values that are wrong for most keys, or right by accident.
ODD_VALUES = st.one_of(
    st.sampled_from(
        [
            float("nan"),
            float("inf"),
            float("-inf"),
            "",
            {},
            [],
            True,
            False,
            0,
            -1,
            0.0,
            -0.0,
            -1e-9,
            1e308,
            -1e308,
            5e-324,
            2**63 - 1,
            -(2**63),
            10**15,
            "nan",
            "inf",
            "30",
            [float("nan")],
            [1.0, 2.0],
            [[]],
            {"kind": "csv"},
            "../../../../etc/passwd",
            ".",
        ]
    ),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    TEXT,
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=8),
    st.lists(st.integers(-(2**31), 2**31), max_size=8),
)


def leaves(doc: dict, prefix: tuple = ()) -> list[tuple]:
    """Every key path of ``doc`` (tables and values), depth first."""
    out = []
    for k, v in doc.items():
        out.append((*prefix, k))
        if isinstance(v, dict):
            out += leaves(v, (*prefix, k))
    return out


def tables(doc: dict, prefix: tuple = ()) -> list[tuple]:
    """Every table's path, ``()`` for the top level."""
    out = [prefix]
    for k, v in doc.items():
        if isinstance(v, dict):
            out += tables(v, (*prefix, k))
    return out


def _at(doc: dict, path: tuple) -> dict:
    for p in path:
        doc = doc[p]
    return doc


def near(value: Any) -> st.SearchStrategy:
    """Values of the same type as ``value`` but off: scaled, negated, shifted, off by one."""
    if isinstance(value, bool):
        return st.just(not value)
    if isinstance(value, int):
        return st.sampled_from([value - 1, value + 1, -value, value * 1000, 0, float(value)])
    if isinstance(value, float) and not math.isfinite(value):
        return st.sampled_from([-value, 0.0, 1e308, 1.0])
    if isinstance(value, float):
        return st.one_of(
            st.sampled_from([-value, value * 1e6, value * 1e-6, 0.0, value + 1.0, int(value)]),
            st.floats(min_value=-10 * abs(value) - 1, max_value=10 * abs(value) + 1),
        )
    if isinstance(value, str):
        return st.sampled_from([value + "x", value.upper(), value[:-1], " " + value, value + ".toml"])
    if isinstance(value, list):
        return st.sampled_from([value[:-1], value + value[-1:], value[::-1], [value], []])
    return st.just(value)


@st.composite
def mutated(draw, doc: dict) -> tuple[dict, str]:
    """A deep copy of ``doc`` with one mutation, and a one-line description of it."""
    out = copy.deepcopy(doc)
    kind = draw(
        st.sampled_from(["odd", "odd", "near", "near", "unknown", "moved", "missing", "missing_table"])
    )
    paths = leaves(out)
    if kind in ("odd", "near"):
        path = draw(st.sampled_from(paths))
        parent, key = _at(out, path[:-1]), path[-1]
        value = draw(ODD_VALUES if kind == "odd" else near(parent[key]))
        parent[key] = value
        return out, f"{'.'.join(map(str, path))} = {value!r}"
    if kind == "unknown":
        where = draw(st.sampled_from(tables(out)))
        key = draw(st.sampled_from(["bogus", "Kp", "dt ", "seed2", "kind_"]) | TEXT.filter(bool))
        value = draw(ODD_VALUES)
        _at(out, where).setdefault(key, value)
        return out, f"{'.'.join(map(str, where))}.{key!r} = {value!r} (added)"
    if kind == "moved":
        path = draw(st.sampled_from([p for p in paths if not isinstance(_at(out, p), dict)]))
        target = draw(st.sampled_from(tables(out)))
        parent = _at(out, path[:-1])
        value = parent.pop(path[-1])
        _at(out, target).setdefault(path[-1], value)
        return out, f"{'.'.join(map(str, path))} moved to [{'.'.join(map(str, target))}]"
    if kind == "missing":
        path = draw(st.sampled_from(paths))
        del _at(out, path[:-1])[path[-1]]
        return out, f"{'.'.join(map(str, path))} removed"
    table = draw(st.sampled_from(tables(out)))
    if table:
        _at(out, table[:-1])[table[-1]] = {}
    return out, f"[{'.'.join(map(str, table))}] emptied"
