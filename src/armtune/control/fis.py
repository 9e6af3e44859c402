"""MATLAB ``.fis`` text: parse and write :class:`~armtune.control.inference.InferenceSystem`.

The text format of MATLAB's Fuzzy Logic Toolbox (``readfis``, ``writefis``)::

    [System]
    Name='scheduler'
    Type='sugeno'
    Version=2.0
    NumInputs=2
    NumOutputs=2
    NumRules=25
    AndMethod='prod'
    OrMethod='probor'
    ImpMethod='prod'
    AggMethod='sum'
    DefuzzMethod='wtaver'

    [Input1]
    Name='e'
    Range=[-1 1]
    NumMFs=5
    MF1='NL':'gaussmf',[0.21233045007200477 -1]
    ...

    [Output1]
    Name='kp'
    Range=[1 2]
    NumMFs=3
    MF1='c1':'constant',[1]
    ...

    [Rules]
    1 1, 3 2 (1) : 1

A rule line lists one set index per input, a comma, one per output, the weight in parentheses and
the connection (1: AND, 2: OR). Numbers are written in the shortest form that reads back to the
same double, so write, read and write again gives the same text, and read, write and read again the
same system. A malformed file raises :class:`~armtune.errors.FuzzyFileError` naming the file, the
line and the key. Files are read and written by suffix with
:func:`~armtune.control.fuzzy_files.read_inference_system` and
:func:`~armtune.control.fuzzy_files.write_inference_system`.
"""

from __future__ import annotations

import re

from armtune.control.inference import (
    AGG_METHODS,
    AND_METHODS,
    DEFAULT_POINTS,
    IMP_METHODS,
    MAMDANI_DEFUZZ,
    MAX_MAGNITUDE,
    OR_METHODS,
    SET_TYPES,
    SUGENO_DEFUZZ,
    SUGENO_TYPES,
    InferenceSystem,
    MembershipFunction,
    Rule,
    Variable,
    out_of_bounds,
)
from armtune.errors import FuzzyError, FuzzyFileError

_SYSTEM_KEYS = (
    "Name",
    "Type",
    "Version",
    "NumInputs",
    "NumOutputs",
    "NumRules",
    "AndMethod",
    "OrMethod",
    "ImpMethod",
    "AggMethod",
    "DefuzzMethod",
)
_METHOD_KEYS = {
    "AndMethod": "and_method",
    "OrMethod": "or_method",
    "ImpMethod": "imp_method",
    "AggMethod": "agg_method",
    "DefuzzMethod": "defuzz_method",
}
_SECTION = re.compile(r"^\[(System|Input(\d+)|Output(\d+)|Rules)\]$")
_MF = re.compile(r"^'([^']*)'\s*:\s*'([^']*)'\s*,\s*\[([^\]]*)\]$")
_RULE = re.compile(r"^([-\d\s]+),([-\d\s]+)\(\s*([^)]*)\)\s*:\s*(\S+)$")


def format_number(x: float) -> str:
    """``x`` as MATLAB writes it where that is exact (``1``, ``-0.5``), else the shortest exact form."""
    x = float(x)
    if x == 0.0:
        return "0"
    if x.is_integer() and abs(x) < 1e15:
        return str(int(x))
    return repr(x)


def _numbers(values: tuple[float, ...]) -> str:
    return "[" + " ".join(format_number(v) for v in values) + "]"


def to_fis_text(system: InferenceSystem) -> str:
    """The system as ``.fis`` text.

    Raises
    ------
    FuzzyError
        If the system samples its Mamdani outputs other than at 101 points from end to end
        (MATLAB's default, the only sampling a ``.fis`` file can express).
    """
    if system.type == "mamdani" and (system.points != DEFAULT_POINTS or system.sampling != "ends"):
        raise FuzzyError(
            f"system {system.name!r} defuzzifies on {system.points} {system.sampling} samples; a .fis "
            f"file evaluates on {DEFAULT_POINTS} evenly spaced from end to end (write it as .fll)"
        )
    lines = [
        "[System]",
        f"Name='{system.name}'",
        f"Type='{system.type}'",
        f"Version={system.version}",
        f"NumInputs={system.n_inputs}",
        f"NumOutputs={system.n_outputs}",
        f"NumRules={len(system.rules)}",
    ]
    lines += [f"{key}='{getattr(system, attr)}'" for key, attr in _METHOD_KEYS.items()]
    for kind, variables in (("Input", system.inputs), ("Output", system.outputs)):
        for i, var in enumerate(variables, start=1):
            lines += [
                "",
                f"[{kind}{i}]",
                f"Name='{var.name}'",
                f"Range={_numbers(var.range)}",
                f"NumMFs={len(var.mfs)}",
            ]
            lines += [
                f"MF{j}='{mf.name}':'{mf.kind}',{_numbers(mf.params)}"
                for j, mf in enumerate(var.mfs, start=1)
            ]
    lines += ["", "[Rules]"]
    for rule in system.rules:
        ante = " ".join(str(i) for i in rule.antecedent)
        cons = " ".join(str(i) for i in rule.consequent)
        lines.append(f"{ante}, {cons} ({format_number(rule.weight)}) : {rule.connection}")
    return "\n".join(lines) + "\n"


class _Parser:
    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, line: int, key: str, message: str) -> FuzzyFileError:
        return FuzzyFileError(f"{self.source}, line {line}, {key}: {message}")

    def string(self, line: int, key: str, value: str) -> str:
        if len(value) < 2 or value[0] != "'" or value[-1] != "'" or "'" in value[1:-1]:
            raise self.fail(line, key, f"expected a quoted name like 'x', got {value!r}")
        return value[1:-1]

    def integer(self, line: int, key: str, value: str) -> int:
        if not re.fullmatch(r"\d+", value):
            raise self.fail(line, key, f"expected a non-negative integer, got {value!r}")
        return int(value)

    def floats(self, line: int, key: str, body: str) -> tuple[float, ...]:
        parts = [p for p in re.split(r"[\s,]+", body.strip()) if p]
        try:
            values = tuple(float(p) for p in parts)
        except ValueError:
            raise self.fail(line, key, f"expected numbers, got [{body}]") from None
        if out_of_bounds(values):
            raise self.fail(
                line, key, f"numbers must be finite and within {MAX_MAGNITUDE:g} in magnitude, got [{body}]"
            )
        return values


def from_fis_text(text: str, source: str = "<fis text>") -> InferenceSystem:
    """Parse ``.fis`` text; ``source`` names it in errors."""
    p = _Parser(source)
    sections: list[tuple[str, int, list[tuple[int, str, str]]]] = []
    rules_lines: list[tuple[int, str]] = []
    current: str | None = None
    for n, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("%") or line.startswith("#"):
            continue
        m = _SECTION.match(line)
        if m:
            current = m.group(1)
            if any(s[0] == current for s in sections):
                raise p.fail(n, f"[{current}]", "this section appears twice")
            sections.append((current, n, []))
            continue
        if current is None:
            raise p.fail(n, line.split("=")[0].strip(), "expected [System] before any key")
        if current == "Rules":
            rules_lines.append((n, line))
            continue
        if "=" not in line:
            raise p.fail(n, line, f"expected Key=value in [{current}]")
        key, value = (s.strip() for s in line.split("=", 1))
        sections[-1][2].append((n, key, value))
    if not sections or sections[0][0] != "System":
        raise p.fail(1, "[System]", "a .fis file starts with a [System] section")

    sys_entries = _keyed(p, sections[0], _SYSTEM_KEYS)
    sys_line = sections[0][1]

    def need(entries: dict[str, tuple[int, str]], key: str, where: str, at: int) -> tuple[int, str]:
        if key not in entries:
            raise p.fail(at, key, f"missing from {where}")
        return entries[key]

    def sys_str(key: str, default: str | None = None) -> str:
        if key not in sys_entries and default is not None:
            return default
        n, v = need(sys_entries, key, "[System]", sys_line)
        return p.string(n, key, v)

    name = sys_str("Name")
    kind = sys_str("Type")
    if kind not in ("mamdani", "sugeno"):
        raise p.fail(sys_entries["Type"][0], "Type", f"{kind!r} is not 'mamdani' or 'sugeno'")
    version = sys_entries.get("Version", (0, "2.0"))[1]
    counts = {}
    for key in ("NumInputs", "NumOutputs", "NumRules"):
        n, v = need(sys_entries, key, "[System]", sys_line)
        counts[key] = (n, p.integer(n, key, v))
    defaults = {
        "mamdani": {
            "AndMethod": "min",
            "OrMethod": "max",
            "ImpMethod": "min",
            "AggMethod": "max",
            "DefuzzMethod": "centroid",
        },
        "sugeno": {
            "AndMethod": "prod",
            "OrMethod": "probor",
            "ImpMethod": "prod",
            "AggMethod": "sum",
            "DefuzzMethod": "wtaver",
        },
    }[kind]
    methods = {}
    for key, attr in _METHOD_KEYS.items():
        value = sys_str(key, defaults[key])
        allowed = _allowed(kind, attr)
        if value not in allowed:
            raise p.fail(
                sys_entries[key][0], key, f"{value!r} is not a {kind} method; use one of {', '.join(allowed)}"
            )
        methods[attr] = value

    where: dict[str, tuple[int, str]] = {"system": (sys_line, "[System]")}
    where["type"] = (sys_entries["Type"][0], "Type")
    for key, attr in _METHOD_KEYS.items():
        where[attr] = (sys_entries[key][0], key) if key in sys_entries else (sys_line, key)
    variables: dict[str, list[Variable]] = {"Input": [], "Output": []}
    for sec, at, entries in sections[1:]:
        if sec == "System":
            raise p.fail(at, "[System]", "this section appears twice")
        if sec == "Rules":
            continue
        group = "Input" if sec.startswith("Input") else "Output"
        index = int(sec[len(group) :])
        if index != len(variables[group]) + 1:
            raise p.fail(
                at, f"[{sec}]", f"expected [{group}{len(variables[group]) + 1}] here (sections in order)"
            )
        allowed = SET_TYPES if group == "Input" or kind == "mamdani" else SUGENO_TYPES
        var, mf_lines = _variable(p, sec, at, entries, allowed, len(variables["Input"]))
        variables[group].append(var)
        where[f"{group.lower()}{index}"] = (at, f"[{sec}]")
        where |= {f"{group.lower()}{index}.mf{j}": (ln, f"MF{j}") for j, ln in mf_lines.items()}
    for group, key in (("Input", "NumInputs"), ("Output", "NumOutputs")):
        n, want = counts[key]
        if len(variables[group]) != want:
            raise p.fail(n, key, f"says {want} but the file has {len(variables[group])} [{group}N] sections")
    n_in, n_out = len(variables["Input"]), len(variables["Output"])
    if not any(s[0] == "Rules" for s in sections):
        raise p.fail(len(text.splitlines()), "[Rules]", "missing; a .fis file ends with its rules")
    rules = []
    for r, (n, line) in enumerate(rules_lines, start=1):
        rules.append(_rule(p, n, line, n_in, n_out, variables))
        where[f"rule{r}"] = (n, "[Rules]")
    rules_at = next(s[1] for s in sections if s[0] == "Rules")
    where["rules"] = (rules_at, "[Rules]")
    n, want = counts["NumRules"]
    if len(rules) != want:
        raise p.fail(n, "NumRules", f"says {want} but [Rules] has {len(rules)} rule lines")
    try:
        return InferenceSystem(
            name=name,
            type=kind,
            inputs=tuple(variables["Input"]),
            outputs=tuple(variables["Output"]),
            rules=tuple(rules),
            version=version,
            source=source,
            lines=where,
            **methods,
        )
    except FuzzyError as exc:
        m = re.match(r"rule (\d+): ", str(exc))
        if m:
            raise p.fail(rules_lines[int(m.group(1)) - 1][0], "[Rules]", str(exc)[m.end() :]) from None
        raise p.fail(sys_line, "[System]", str(exc)) from None


def _allowed(kind: str, attr: str) -> tuple[str, ...]:
    sugeno = kind == "sugeno"
    return {
        "and_method": AND_METHODS,
        "or_method": OR_METHODS,
        "imp_method": ("prod",) if sugeno else IMP_METHODS,
        "agg_method": ("sum",) if sugeno else AGG_METHODS,
        "defuzz_method": SUGENO_DEFUZZ if sugeno else MAMDANI_DEFUZZ,
    }[attr]


def _keyed(
    p: _Parser, section: tuple[str, int, list[tuple[int, str, str]]], allowed: tuple[str, ...]
) -> dict[str, tuple[int, str]]:
    name, _, entries = section
    out: dict[str, tuple[int, str]] = {}
    for n, key, value in entries:
        if key not in allowed and not re.fullmatch(r"MF\d+", key):
            raise p.fail(n, key, f"unknown key in [{name}]; allowed: {', '.join(allowed)}")
        if key in out:
            raise p.fail(n, key, f"appears twice in [{name}] (first on line {out[key][0]})")
        out[key] = (n, value)
    return out


def _variable(
    p: _Parser, sec: str, at: int, entries: list[tuple[int, str, str]], allowed: tuple[str, ...], n_in: int
) -> tuple[Variable, dict[int, int]]:
    keyed = _keyed(p, (sec, at, entries), ("Name", "Range", "NumMFs"))
    for key in ("Name", "Range", "NumMFs"):
        if key not in keyed:
            raise p.fail(at, key, f"missing from [{sec}]")
    name = p.string(keyed["Name"][0], "Name", keyed["Name"][1])
    n, value = keyed["Range"]
    m = re.fullmatch(r"\[([^\]]*)\]", value)
    rng = p.floats(n, "Range", m.group(1)) if m else None
    if rng is None or len(rng) != 2 or not rng[0] < rng[1]:
        raise p.fail(n, "Range", f"expected [low high] with low < high, got {value!r}")
    n_mfs_line, n_mfs_text = keyed["NumMFs"]
    n_mfs = p.integer(n_mfs_line, "NumMFs", n_mfs_text)
    mfs = []
    for j in range(1, n_mfs + 1):
        key = f"MF{j}"
        if key not in keyed:
            raise p.fail(n_mfs_line, "NumMFs", f"says {n_mfs} but [{sec}] has no {key}")
        ln, text = keyed[key]
        mm = _MF.match(text)
        if not mm:
            raise p.fail(ln, key, f"expected 'name':'type',[parameters], got {text!r}")
        params = p.floats(ln, key, mm.group(3))
        if mm.group(2) not in allowed:
            what = "an input" if sec.startswith("Input") else "this system's outputs"
            raise p.fail(
                ln, key, f"{mm.group(2)!r} is not a type for {what}; use one of {', '.join(allowed)}"
            )
        if mm.group(2) == "linear" and len(params) != n_in + 1:
            raise p.fail(
                ln, key, f"a linear output takes {n_in + 1} coefficients (one per input, then a constant)"
            )
        try:
            mfs.append(MembershipFunction(mm.group(1), mm.group(2), params))
        except FuzzyError as exc:
            raise p.fail(ln, key, str(exc)) from None
    extra = sorted((v[0], k) for k, v in keyed.items() if k.startswith("MF") and int(k[2:]) > n_mfs)
    if extra:
        raise p.fail(extra[0][0], extra[0][1], f"beyond NumMFs={n_mfs}")
    try:
        return Variable(name, rng, tuple(mfs)), {j: keyed[f"MF{j}"][0] for j in range(1, n_mfs + 1)}
    except FuzzyError as exc:
        raise p.fail(keyed["Name"][0], "Name", str(exc)) from None


def _rule(p: _Parser, n: int, line: str, n_in: int, n_out: int, variables: dict[str, list[Variable]]) -> Rule:
    m = _RULE.match(line)
    if not m:
        raise p.fail(n, "[Rules]", f"expected 'i1 ... ik, o1 ... om (weight) : connection', got {line!r}")
    ante = [int(v) for v in m.group(1).split()]
    cons = [int(v) for v in m.group(2).split()]
    if len(ante) != n_in or len(cons) != n_out:
        raise p.fail(
            n,
            "[Rules]",
            f"{len(ante)} input and {len(cons)} output indices; "
            f"the system has {n_in} inputs and {n_out} outputs",
        )
    for what, idx, vars_ in (("input", ante, variables["Input"]), ("output", cons, variables["Output"])):
        for i, v in zip(idx, vars_, strict=True):
            if abs(i) > len(v.mfs):
                raise p.fail(n, "[Rules]", f"{what} {v.name!r} has {len(v.mfs)} sets, the rule names set {i}")
    try:
        weight = float(m.group(3))
    except ValueError:
        raise p.fail(n, "[Rules]", f"the weight must be a number in [0, 1], got {m.group(3)!r}") from None
    if m.group(4) not in ("1", "2"):
        raise p.fail(n, "[Rules]", f"the connection is 1 (AND) or 2 (OR), got {m.group(4)!r}")
    try:
        return Rule(tuple(ante), tuple(cons), weight, int(m.group(4)))
    except FuzzyError as exc:
        raise p.fail(n, "[Rules]", str(exc)) from None
