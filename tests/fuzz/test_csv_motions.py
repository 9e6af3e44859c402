"""Fuzzing CSV motions: a valid file of samples or via points with one thing broken, read by the
``csv`` motion kind.

Each input is a CSV motion the xArm6 can follow (samples every 20 ms, or six via points) with one
mutation: a cell made NaN, infinite, empty, huge or not a number, time made non-monotone or a time
stamp repeated, a column dropped, renamed (a units header ``q1 [deg]``), duplicated or added, the file
cut to one row or to its header, a row dropped or given a cell too many, the text cut short, another
delimiter, a byte-order mark, bytes that are not UTF-8. The motion kind must build it or raise one
line naming the file; a motion it builds holds finite numbers only. A share of the inputs also goes
through ``armtune config check`` of an experiment file naming the CSV.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from tests.fuzzing import fuzz_settings, guarded, guarded_call

N = 6


def _samples() -> list[list[str]]:
    """A 1 s sinusoid about the xArm6's start pose, every 20 ms: t, q1..q6."""
    from armtune.robot import xarm6

    q0 = xarm6().q_start
    t = np.round(np.arange(0.0, 1.0 + 1e-9, 0.02), 10)
    q = q0 + 0.2 * np.sin(np.outer(t, np.pi * np.arange(1, N + 1) / 4))
    head = ["t", *(f"q{j}" for j in range(1, N + 1))]
    return [head, *([f"{ti:.10g}", *(f"{v:.10g}" for v in row)] for ti, row in zip(t, q, strict=True))]


def _via() -> list[list[str]]:
    """Six via points over 3 s with boundary velocities: t, q1..q6, qd1..qd6."""
    from armtune.robot import xarm6

    q0 = xarm6().q_start
    head = ["t", *(f"q{j}" for j in range(1, N + 1)), *(f"qd{j}" for j in range(1, N + 1))]
    rows = [head]
    for k, tk in enumerate(np.linspace(0.0, 3.0, 6)):
        q = q0 + 0.3 * np.sin(k + np.arange(N))
        qd = ["0"] * N if k in (0, 5) else [""] * N
        rows.append([f"{tk:.10g}", *(f"{v:.10g}" for v in q), *qd])
    return rows


BASES = {"samples": _samples(), "via": _via()}
CELLS = st.one_of(
    st.sampled_from(["nan", "NaN", "inf", "-inf", "", " ", "abc", "1e308", "-1e308", "1e999", "0x10", "1,5"]),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.text(st.characters(exclude_categories=("Cs",), exclude_characters="\r\n"), max_size=8),
)


def _text(rows: list[list[str]], sep: str = ",") -> str:
    return "\n".join(sep.join(r) for r in rows) + "\n"


@st.composite
def mutated_csv(draw) -> tuple[str, bytes]:
    """(content, file bytes): one base CSV with one mutation."""
    content = draw(st.sampled_from(sorted(BASES)))
    rows = [list(r) for r in BASES[content]]
    kind = draw(
        st.sampled_from(
            [
                "cell",
                "cell",
                "cell",
                "time_swap",
                "time_repeat",
                "time_scale",
                "drop_column",
                "rename_column",
                "duplicate_column",
                "add_column",
                "one_row",
                "header_only",
                "drop_row",
                "extra_cell",
                "missing_cell",
                "scale",
                "cut",
                "delimiter",
                "bom",
                "latin1",
                "comment",
                "transpose",
            ]
        )
    )
    n_rows, n_cols = len(rows), len(rows[0])
    r = draw(st.integers(1, n_rows - 1))
    c = draw(st.integers(0, n_cols - 1))
    if kind == "cell":
        rows[r][c] = draw(CELLS)
    elif kind == "time_swap":
        r2 = draw(st.integers(1, n_rows - 1))
        rows[r][0], rows[r2][0] = rows[r2][0], rows[r][0]
    elif kind == "time_repeat":
        rows[r][0] = rows[max(r - 1, 1)][0]
    elif kind == "time_scale":
        factor = draw(st.sampled_from([-1.0, 0.0, 1e-9, 1e-3, 1e3, 1e12]))
        for row in rows[1:]:
            row[0] = repr(float(row[0]) * factor)
    elif kind == "drop_column":
        rows = [row[:c] + row[c + 1 :] for row in rows]
    elif kind == "rename_column":
        rows[0][c] = draw(st.sampled_from(["time", "t [s]", "q1 [deg]", "Q1", "q0", "q7", "", "qd1", "qdd1"]))
    elif kind == "duplicate_column":
        rows = [[*row, row[c]] for row in rows]
    elif kind == "add_column":
        name = draw(st.sampled_from(["q7", "qd1", "qdd1", "x", "t"]))
        rows = [[*rows[0], name]] + [[*row, "0.0"] for row in rows[1:]]
    elif kind == "one_row":
        rows = rows[:2]
    elif kind == "header_only":
        rows = rows[:1]
    elif kind == "drop_row":
        rows = rows[:r] + rows[r + 1 :]
    elif kind == "extra_cell":
        rows[r] = [*rows[r], "0"]
    elif kind == "missing_cell":
        rows[r] = rows[r][:-1]
    elif kind == "scale":
        factor = draw(st.sampled_from([1e3, 1e300, -1e300, 0.0]))
        for row in rows[1:]:
            if row[c] and c > 0:
                row[c] = repr(float(row[c]) * factor)
    text = _text(rows)
    if kind == "cut":
        text = text[: draw(st.integers(0, len(text) - 1))]
    elif kind == "delimiter":
        text = _text(rows, draw(st.sampled_from([";", "\t", " ", "|"])))
    elif kind == "comment":
        text = "# a motion\n\n" + text.replace("\n", "\n# note\n", 3)
    elif kind == "transpose":
        text = _text([list(col) for col in zip(*rows, strict=False)])
    data = text.encode("utf-8")
    if kind == "bom":
        data = b"\xef\xbb\xbf" + data
    elif kind == "latin1":
        data = text.replace("t", "\xe9", 1).encode("latin-1")
    return content, data


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("csv")


@pytest.fixture(scope="module")
def robot():
    from armtune.robot import xarm6

    return xarm6()


def build(folder, robot, content: str, data: bytes):
    from armtune.motion import CsvMotion

    path = folder / "motion.csv"
    path.write_bytes(data)
    spec = CsvMotion.model_validate(
        {"kind": "csv", "file": path.name, "content": content}, context={"base_dir": folder}
    )
    traj = guarded_call(spec.build, robot, dt=1e-3, names=[path.name], fmt="csv")
    if traj is not None:
        for key in ("t", "q", "qd", "qdd", "jerk"):
            assert np.all(np.isfinite(getattr(traj, key))), f"{key} of {path.name} is not finite"
    return traj


def _cell(content: str, row: int, col: int, value: str) -> tuple[str, bytes]:
    rows = [list(r) for r in BASES[content]]
    rows[row][col] = value
    return content, _text(rows).encode()


def _times(content: str, factor: float) -> tuple[str, bytes]:
    rows = [list(r) for r in BASES[content]]
    for r in rows[1:]:
        r[0] = repr(float(r[0]) * factor)
    return content, _text(rows).encode()


@fuzz_settings("csv", 0.95)
@given(case=mutated_csv())
@example(case=("samples", _text(_samples()).encode()))
@example(case=("via", _text(_via()).encode()))
@example(case=_cell("samples", 2, 1, "1e308"))  # the spline through it overflowed: a NaN motion accepted
@example(case=_times("samples", 1e12))  # 2e15 samples after resampling: MemoryError
@example(case=_times("samples", 1e-9))  # the resampling error did not name the file
@example(case=_cell("via", 1, 0, "-1e308"))  # LinAlgError: the spline over 1e308 s, before the sample check
def test_csv_motion_mutated(folder, robot, case):
    build(folder, robot, *case)


CONFIG = """experiment = "table4"

[motion]
kind = "csv"
file = "motion.csv"
content = "{content}"

[disturbance]
preset = "none"
"""


@fuzz_settings("csv", 0.05)
@given(case=mutated_csv())
def test_csv_motion_mutated_through_config_check(folder, case):
    content, data = case
    (folder / "motion.csv").write_bytes(data)
    path = folder / "csv-motion.toml"
    path.write_text(CONFIG.format(content=content), encoding="utf-8")
    guarded(["config", "check", path], names=["motion.csv", "motion.file"], fmt="csv")
