"""Fuzzing fuzzy system files: MATLAB ``.fis`` and fuzzylite ``.fll``, with one thing broken.

The valid inputs are the shipped ``armtune/data/rules/critical.fis`` and ``overdamped.fis``, the same
schedulers written as ``.fll``, and general systems armtune writes in both formats (Mamdani with every
set type and method, Sugeno with linear outputs and OR rules). Each input is one of them with one
mutation: a value replaced (wrong type, NaN, infinite, huge, empty), a number of a set or range
changed, a set's parameters replaced (wrong count, disordered, non-finite), a line removed, repeated
or moved, a section removed or repeated, a name made a duplicate of another, an unknown key or
keyword, a stray character, the text cut short.

What must hold: :func:`armtune.control.fuzzy_files.read_inference_system` returns a system whose
outputs are finite over (and beyond) its input ranges and that writes back to the same system, or
raises one line naming the file; :func:`~armtune.control.fuzzy_files.read_fuzzy_system` and
:meth:`armtune.control.SchedulerRules.load` likewise (finite levels and factors); a share of the
inputs goes through ``armtune fuzzy-file`` (to each other format) and ``armtune config check`` of a
Table 4 file whose ``[fuzzy] rules`` is the file.
"""

from __future__ import annotations

import re
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from tests.control._systems import general_system
from tests.fuzz._shared import check_config
from tests.fuzzing import fuzz_settings, guarded, guarded_call

RULES = resources.files("armtune") / "data" / "rules"


def _general(kind: str, system_type: str, sampling: str = "ends", **methods: str):
    """A two-input system with sets of type ``kind``: nine AND rules, one OR rule, one output."""
    return general_system(kind, system_type, sampling=sampling, or_rule=True, **methods)


def _bases() -> dict[str, str]:
    """Name (with its suffix) -> valid file text."""
    from armtune.control.fis import to_fis_text
    from armtune.control.fll import to_fll_text
    from armtune.control.fuzzy_files import read_inference_system

    out = {}
    for name in ("critical", "overdamped"):
        with resources.as_file(RULES / f"{name}.fis") as p:
            out[f"{name}.fis"] = p.read_text(encoding="utf-8")
            out[f"{name}.fll"] = to_fll_text(read_inference_system(p))
    out["mamdani-gbell.fis"] = to_fis_text(
        _general("gbellmf", "mamdani", or_method="probor", agg_method="sum")
    )
    out["mamdani-sig.fis"] = to_fis_text(
        _general("sigmf", "mamdani", defuzz_method="bisector", imp_method="prod")
    )
    out["sugeno-tri.fis"] = to_fis_text(_general("trimf", "sugeno"))
    out["mamdani-gauss2.fll"] = to_fll_text(_general("gauss2mf", "mamdani", "midpoints"))
    out["mamdani-trap.fll"] = to_fll_text(_general("trapmf", "mamdani", "midpoints", and_method="prod"))
    out["sugeno-gauss.fll"] = to_fll_text(_general("gaussmf", "sugeno", defuzz_method="wtsum"))
    return out


BASES = _bases()

ODD_VALUES = [
    "",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "0",
    "-1",
    "1e308",
    "-1e308",
    "5e-324",
    "99999999999999999999",
    "'x'",
    "''",
    "'",
    "x",
    "[1 2]",
    "[nan 0]",
    "[inf -inf]",
    "[]",
    "[1 2 3 4 5 6]",
    "true",
    "none",
    "2.0",
]
ODD_NUMBERS = [
    "nan",
    "-nan",
    "inf",
    "-inf",
    "Infinity",
    "1e999",
    "0",
    "-0",
    "-1",
    "1e308",
    "-1e308",
    "1e-300",
    "5e-324",
    "1e15",
    "x",
    "",
    "1 2",
    "0x10",
    "1_0",
    "1,5",
]
KEYWORDS = [
    "mamdani",
    "sugeno",
    "tsk",
    "min",
    "max",
    "prod",
    "probor",
    "sum",
    "centroid",
    "bisector",
    "mom",
    "wtaver",
    "wtsum",
    "trimf",
    "gaussmf",
    "gbellmf",
    "pimf",
    "constant",
    "linear",
    "Triangle",
    "Gaussian",
    "Bell",
    "Ramp",
    "Constant",
    "Linear",
    "Discrete",
    "Minimum",
    "AlgebraicProduct",
    "Bisector",
    "Centroid",
    "Centroid 1",
    "Centroid 0",
    "Centroid 99999999999",
    "WeightedAverage",
    "TakagiSugeno",
    "Automatic",
    "Highest",
    "none",
    "any",
    "not",
    "and",
    "or",
    "with",
    "false",
]
STRAY = ["\x00", "'", "[", "]", "=", ":", ",", "(", ")", "%", "#", "\r", "\u2028", "\x85", "\t", "é"]
NUMBER = re.compile(r"(?<![A-Za-z_\d.])-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")
PARAMS = st.lists(
    st.one_of(
        st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, -0.0, 1e308, -1e308, 5e-324])
    ),
    max_size=6,
)


def _sep(suffix: str) -> str:
    return "=" if suffix == ".fis" else ":"


def _sections(lines: list[str], suffix: str) -> list[tuple[int, int]]:
    """(first, end) line index of every section (``.fis``) or block (``.fll``)."""
    if suffix == ".fis":
        starts = [i for i, line in enumerate(lines) if line.startswith("[")]
    else:
        starts = [i for i, line in enumerate(lines) if line and not line.startswith(" ")]
    return list(zip(starts, [*starts[1:], len(lines)], strict=True))


def _names(text: str, suffix: str) -> list[str]:
    if suffix == ".fis":
        return sorted(set(re.findall(r"'([^']*)'", text)))
    out = re.findall(r"^\s*(?:InputVariable|OutputVariable):\s*(\S+)", text, re.M)
    out += re.findall(r"^\s*term:\s*(\S+)", text, re.M)
    return sorted(set(out))


@st.composite
def mutated(draw) -> tuple[str, str]:
    """(file name, text): a valid fuzzy system file with one mutation."""
    base = draw(st.sampled_from(sorted(BASES)))
    suffix = Path(base).suffix
    text = BASES[base]
    lines = text.splitlines()
    sep = _sep(suffix)
    kind = draw(
        st.sampled_from(
            [
                "value",
                "number",
                "number",
                "params",
                "params",
                "remove_line",
                "repeat_line",
                "move_line",
                "remove_section",
                "repeat_section",
                "duplicate_name",
                "unknown_key",
                "keyword",
                "stray",
                "cut",
            ]
        )
    )
    if kind == "value":
        i = draw(st.sampled_from([i for i, line in enumerate(lines) if sep in line]))
        key = lines[i].split(sep, 1)[0]
        lines[i] = f"{key}{sep}{'' if suffix == '.fis' else ' '}{draw(st.sampled_from(ODD_VALUES))}"
    elif kind == "number":
        spans = [m.span() for m in NUMBER.finditer(text)]
        a, b = draw(st.sampled_from(spans))
        text = text[:a] + draw(st.sampled_from(ODD_NUMBERS) | st.floats().map(repr)) + text[b:]
        return base, text
    elif kind == "params":
        values = " ".join(map(repr, draw(PARAMS)))
        if suffix == ".fis":
            i = draw(
                st.sampled_from([i for i, line in enumerate(lines) if re.match(r"(MF\d+|Range)=", line)])
            )
            key, _ = lines[i].split("=", 1)
            lines[i] = (
                f"Range=[{values}]" if key == "Range" else re.sub(r"\[[^\]]*\]$", f"[{values}]", lines[i])
            )
        else:
            i = draw(
                st.sampled_from([i for i, line in enumerate(lines) if re.match(r"\s*(term|range):", line)])
            )
            head = lines[i].split()
            lines[i] = "  " + " ".join(head[:3] if head[0] == "term:" else head[:1]) + " " + values
    elif kind == "remove_line":
        del lines[draw(st.integers(0, len(lines) - 1))]
    elif kind == "repeat_line":
        i = draw(st.integers(0, len(lines) - 1))
        lines.insert(draw(st.integers(0, len(lines))), lines[i])
    elif kind == "move_line":
        line = lines.pop(draw(st.integers(0, len(lines) - 1)))
        lines.insert(draw(st.integers(0, len(lines))), line)
    elif kind in ("remove_section", "repeat_section"):
        a, b = draw(st.sampled_from(_sections(lines, suffix)))
        block = lines[a:b]
        if kind == "remove_section":
            del lines[a:b]
        else:
            at = draw(st.sampled_from([s for s, _ in _sections(lines, suffix)] + [len(lines)]))
            lines[at:at] = block
    elif kind == "duplicate_name":
        names = _names(text, suffix)
        old, new = draw(st.sampled_from(names)), draw(st.sampled_from(names))
        i = draw(st.sampled_from([i for i, line in enumerate(lines) if old in line]))
        if suffix == ".fis":
            lines[i] = lines[i].replace(f"'{old}'", f"'{new}'", 1)
        else:
            lines[i] = re.sub(rf"(?<![\w.]){re.escape(old)}(?![\w.])", new, lines[i], count=1)
    elif kind == "unknown_key":
        key = draw(
            st.sampled_from(["Bogus", "NumMFs", "Name", "MF0", "MF99", "enabled", "bogus", "term", "rule"])
        )
        value = draw(st.sampled_from(ODD_VALUES))
        at = draw(st.integers(0, len(lines)))
        lines.insert(at, f"{key}={value}" if suffix == ".fis" else f"  {key}: {value}")
    elif kind == "keyword":
        words = sorted(
            {w for w in re.findall(r"[A-Za-z][A-Za-z0-9]*", text)} & set(KEYWORDS) | {"Type", "Engine"}
        )
        old = draw(st.sampled_from(words))
        new = draw(st.sampled_from(KEYWORDS))
        spans = [m.span() for m in re.finditer(rf"(?<![\w]){re.escape(old)}(?![\w])", text)]
        if spans:
            a, b = draw(st.sampled_from(spans))
            text = text[:a] + new + text[b:]
        return base, text
    elif kind == "stray":
        at = draw(st.integers(0, len(text)))
        return base, text[:at] + draw(st.sampled_from(STRAY)) + text[at:]
    else:
        return base, text[: draw(st.integers(0, len(text) - 1))]
    return base, "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzzy-files")


def _write(folder: Path, base: str, text: str, tag: str = "fuzzed") -> Path:
    path = folder / f"{Path(base).stem}-{tag}{Path(base).suffix}"
    path.write_bytes(text.encode("utf-8", "surrogatepass"))
    return path


def _grid(isys) -> np.ndarray:
    """Points over every input's range and beyond it (clipped), shape (k, n_inputs)."""
    axes = []
    for var in isys.inputs:
        lo, hi = var.range
        axes.append(np.array([lo - 1.0, lo, 0.5 * lo + 0.5 * hi, hi, hi + 1.0, lo + 0.3 * (hi - lo)]))
    if len(axes) > 3:
        return np.stack([a for a in axes], axis=-1)
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(axes))


def read(path: Path) -> None:
    """Hold the readers of ``path`` to the promise (module notes)."""
    from armtune.control.fis import from_fis_text, to_fis_text
    from armtune.control.fll import from_fll_text, to_fll_text
    from armtune.control.fuzzy_files import read_fuzzy_system, read_inference_system
    from armtune.control.rules import SchedulerRules
    from armtune.errors import FuzzyError

    isys = guarded_call(read_inference_system, path, names=[path.name], fmt="fuzzy")
    if isys is None:
        return
    y = isys.evaluate(_grid(isys))
    assert np.all(np.isfinite(y)), f"{path.name}: the system's outputs are not finite: {y}"
    to_text, from_text = (
        (to_fis_text, from_fis_text) if path.suffix == ".fis" else (to_fll_text, from_fll_text)
    )
    try:
        again = from_text(to_text(isys), path.name)
    except FuzzyError as exc:  # what the format cannot say of a system read from it is a writer's refusal
        assert path.suffix == ".fis" and "\n" not in str(exc), str(exc)
    else:
        assert again == isys, f"{path.name}: the system written back and read again differs"
    fs = guarded_call(read_fuzzy_system, path, names=[path.name])
    if fs is not None:
        assert np.all(np.isfinite(fs.rules)), f"{path.name}: levels are not finite"
    rules = guarded_call(SchedulerRules.load, path, names=[path.name])
    if rules is not None:
        x = np.linspace(-1.5, 1.5, 7)
        kp, kd = rules.factors(x, x[::-1], np.ones(7), np.ones(7))
        assert np.all(np.isfinite(kp)) and np.all(np.isfinite(kd)), f"{path.name}: factors not finite"


def _replaced(base: str, old: str, new: str) -> tuple[str, str]:
    text = BASES[base]
    assert old in text, (base, old)
    return base, text.replace(old, new, 1)


@fuzz_settings("fuzzy", 0.9)
@given(case=mutated())
@example(case=("critical.fis", BASES["critical.fis"]))
@example(case=("critical.fll", BASES["critical.fll"]))
@example(case=("mamdani-gbell.fis", BASES["mamdani-gbell.fis"]))
@example(case=("sugeno-gauss.fll", BASES["sugeno-gauss.fll"]))
@example(case=_replaced("critical.fis", "Range=[-1 1]", "Range=[-1e308 1]"))  # overflow evaluating
@example(case=_replaced("critical.fll", "range: -1 1", "range: -1 1e308"))  # the same
@example(case=_replaced("critical.fll", "NS Gaussian -0.5 0.21233045007200477", "NS Gaussian -0.5 1e-308"))
@example(case=("mamdani-gauss2.fll", BASES["mamdani-gauss2.fll"].split("  rule:")[0]))  # no rule: ValueError
def test_fuzzy_file_mutated(folder, case):
    read(_write(folder, *case))


@fuzz_settings("fuzzy", 0.07)
@given(case=mutated(), to=st.sampled_from([".fis", ".fll", ".toml", ".csv"]))
@example(case=("mamdani-trap.fll", BASES["mamdani-trap.fll"]), to=".fis")  # the error named no file
def test_fuzzy_file_mutated_through_convert(folder, case, to):
    src = _write(folder, *case, tag="convert")
    out = folder / f"converted{to}"
    out.unlink(missing_ok=True)
    guarded(["fuzzy-file", src, out], names=[src.name], written=[out], fmt="fuzzy")


@fuzz_settings("fuzzy", 0.03)
@given(case=mutated())
def test_fuzzy_file_mutated_through_config_check(folder, case):
    rules = _write(folder, *case, tag="config")
    path = folder / "fuzzy-config.toml"
    path.write_text(check_config(rules=rules.name), encoding="utf-8")
    guarded(["config", "check", path], names=[rules.name, "fuzzy."], fmt="fuzzy")
