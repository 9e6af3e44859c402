"""fuzzylite ``.fll`` text: parse and write :class:`~armtune.control.inference.InferenceSystem`.

The fuzzylite language (fuzzylite, pyfuzzylite, QtFuzzyLite)::

    Engine: scheduler
      description: gain factors of the two-input scheduler
    InputVariable: e
      enabled: true
      range: -1 1
      lock-range: true
      term: NL Gaussian -1 0.21233045007200477
    OutputVariable: kp
      enabled: true
      range: 1 2
      lock-range: false
      aggregation: none
      defuzzifier: WeightedAverage
      default: 1.5
      lock-previous: false
      term: c1 Constant 1
    RuleBlock: rules
      enabled: true
      conjunction: AlgebraicProduct
      disjunction: AlgebraicSum
      implication: none
      activation: General
      rule: if e is NL and de is NL then kp is c3 and kd is c2

Terms map to MATLAB's sets with fuzzylite's parameter order: ``Triangle a b c`` (trimf),
``Trapezoid a b c d`` (trapmf), ``Gaussian mean sd`` (gaussmf ``[sd mean]``),
``GaussianProduct meanA sdA meanB sdB`` (gauss2mf), ``Bell center width slope`` (gbellmf
``[width slope center]``), ``Sigmoid inflection slope`` (sigmf ``[slope inflection]``),
``Constant value``, ``Linear c_1 ... c_n k``. A Mamdani output's ``Centroid N`` samples its range at
N midpoints, as fuzzylite does; ``WeightedAverage`` and ``WeightedSum`` are Sugeno's ``wtaver`` and
``wtsum``. What fuzzylite computes differently from the inference armtune evaluates (its bisector,
mean of maximum with a tolerance, rule chaining, activation other than General, stateful outputs)
is refused with a :class:`~armtune.errors.FuzzyFileError` naming the file, the line and the key.
armtune clips every input to its range (``lock-range: true``). Files are read and written by suffix
with :func:`~armtune.control.fuzzy_files.read_inference_system` and
:func:`~armtune.control.fuzzy_files.write_inference_system`.
"""

from __future__ import annotations

import re

from armtune.control.fis import format_number
from armtune.control.inference import (
    MAX_MAGNITUDE,
    InferenceSystem,
    MembershipFunction,
    Rule,
    Variable,
    out_of_bounds,
)
from armtune.errors import FuzzyError, FuzzyFileError

#: fuzzylite term -> (MATLAB type, permutation from the fuzzylite to the MATLAB parameter order).
_TERMS = {
    "Triangle": ("trimf", (0, 1, 2)),
    "Trapezoid": ("trapmf", (0, 1, 2, 3)),
    "Gaussian": ("gaussmf", (1, 0)),
    "GaussianProduct": ("gauss2mf", (1, 0, 3, 2)),
    "Bell": ("gbellmf", (1, 2, 0)),
    "Sigmoid": ("sigmf", (1, 0)),
    "Constant": ("constant", (0,)),
}
_MATLAB = {kind: (term, order) for term, (kind, order) in _TERMS.items()}
_NORMS = {"Minimum": "min", "AlgebraicProduct": "prod"}
_SNORMS = {"Maximum": "max", "AlgebraicSum": "probor"}
_AGG = {"Maximum": "max", "UnboundedSum": "sum", "AlgebraicSum": "probor"}
_DEFUZZ = {"Centroid": "centroid", "WeightedAverage": "wtaver", "WeightedSum": "wtsum"}
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.]*")


def _inv(table: dict[str, str]) -> dict[str, str]:
    return {v: k for k, v in table.items()}


def to_fll_text(system: InferenceSystem) -> str:
    """The system as ``.fll`` text.

    Raises
    ------
    FuzzyError
        For what the fuzzylite language cannot say of this system: a name that is not an
        identifier, a Mamdani defuzzification other than the centroid, a multi-line description.
    """
    for var in system.inputs + system.outputs:
        for name in (var.name, *(mf.name for mf in var.mfs)):
            if not _NAME.fullmatch(name):
                raise FuzzyError(
                    f"{name!r} is not a fuzzylite name (letters, digits, '_', '.'; no leading digit)"
                )
    if system.type == "mamdani" and (system.defuzz_method != "centroid" or system.sampling != "midpoints"):
        raise FuzzyError(
            f"defuzzification {system.defuzz_method!r} on {system.sampling} samples: fuzzylite computes "
            "the centroid on midpoints only (write the system as .fis)"
        )
    if "\n" in system.description:
        raise FuzzyError("a .fll description is one line; remove the line breaks")
    sugeno = system.type == "sugeno"
    lines = [f"Engine: {system.name}" if system.name else "Engine:"]
    if system.description:
        lines.append(f"  description: {system.description}")
    for var in system.inputs:
        lines += [
            f"InputVariable: {var.name}",
            "  enabled: true",
            f"  range: {format_number(var.range[0])} {format_number(var.range[1])}",
            "  lock-range: true",
        ]
        lines += [f"  term: {_term(mf)}" for mf in var.mfs]
    for var in system.outputs:
        if sugeno:
            defuzz = _inv(_DEFUZZ)[system.defuzz_method]
        else:
            defuzz = f"Centroid {system.points}"
        lines += [
            f"OutputVariable: {var.name}",
            "  enabled: true",
            f"  range: {format_number(var.range[0])} {format_number(var.range[1])}",
            "  lock-range: false",
            f"  aggregation: {'none' if sugeno else _inv(_AGG)[system.agg_method]}",
            f"  defuzzifier: {defuzz}",
            f"  default: {format_number(0.5 * (var.range[0] + var.range[1]))}",
            "  lock-previous: false",
        ]
        lines += [f"  term: {_term(mf)}" for mf in var.mfs]
    lines += [
        "RuleBlock: rules",
        "  enabled: true",
        f"  conjunction: {_inv(_NORMS)[system.and_method]}",
        f"  disjunction: {_inv(_SNORMS)[system.or_method]}",
        f"  implication: {'none' if sugeno else _inv(_NORMS)[system.imp_method]}",
        "  activation: General",
    ]
    lines += [f"  rule: {_rule_text(system, r)}" for r in system.rules]
    return "\n".join(lines) + "\n"


def _term(mf: MembershipFunction) -> str:
    if mf.kind == "linear":
        return f"{mf.name} Linear " + " ".join(format_number(v) for v in mf.params)
    term, order = _MATLAB[mf.kind]
    params = [0.0] * len(order)
    for fll_pos, matlab_pos in enumerate(order):
        params[fll_pos] = mf.params[matlab_pos]
    return f"{mf.name} {term} " + " ".join(format_number(v) for v in params)


def _rule_text(system: InferenceSystem, rule: Rule) -> str:
    join = " and " if rule.connection == 1 else " or "
    ante = [
        f"{var.name} is {'not ' if i < 0 else ''}{var.mfs[abs(i) - 1].name}"
        for var, i in zip(system.inputs, rule.antecedent, strict=True)
        if i != 0
    ]
    cons = [
        f"{var.name} is {'not ' if i < 0 else ''}{var.mfs[abs(i) - 1].name}"
        for var, i in zip(system.outputs, rule.consequent, strict=True)
        if i != 0
    ]
    text = f"if {join.join(ante)} then {' and '.join(cons)}"
    return text if rule.weight == 1.0 else f"{text} with {format_number(rule.weight)}"


_BLOCK_KEYS = {
    "Engine": ("description",),
    "InputVariable": ("description", "enabled", "range", "lock-range", "term"),
    "OutputVariable": (
        "description",
        "enabled",
        "range",
        "lock-range",
        "aggregation",
        "defuzzifier",
        "default",
        "lock-previous",
        "term",
    ),
    "RuleBlock": (
        "description",
        "enabled",
        "conjunction",
        "disjunction",
        "implication",
        "activation",
        "rule",
    ),
}


def from_fll_text(text: str, source: str = "<fll text>") -> InferenceSystem:
    """Parse ``.fll`` text; ``source`` names it in errors."""

    def fail(line: int, key: str, message: str) -> FuzzyFileError:
        return FuzzyFileError(f"{source}, line {line}, {key}: {message}")

    blocks: list[tuple[str, str, int, list[tuple[int, str, str]]]] = []
    for n, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if ":" not in line:
            raise fail(n, line, "expected 'key: value'")
        key, value = (s.strip() for s in line.split(":", 1))
        if key in _BLOCK_KEYS:
            if key == "Engine" and blocks:
                raise fail(n, "Engine", "a .fll file holds one Engine, first")
            blocks.append((key, value, n, []))
            continue
        if not blocks:
            raise fail(n, key, "expected 'Engine:' first")
        kind = blocks[-1][0]
        if key not in _BLOCK_KEYS[kind]:
            raise fail(n, key, f"unknown key in {kind}; allowed: {', '.join(_BLOCK_KEYS[kind])}")
        blocks[-1][3].append((n, key, value))
    if not blocks or blocks[0][0] != "Engine":
        raise fail(1, "Engine", "a .fll file starts with 'Engine: name'")
    name = blocks[0][1]
    description = next((v for _, k, v in blocks[0][3] if k == "description"), "")

    def single(entries: list[tuple[int, str, str]], key: str) -> tuple[int, str] | None:
        found = [(n, v) for n, k, v in entries if k == key]
        if len(found) > 1:
            raise fail(found[1][0], key, f"appears twice (first on line {found[0][0]})")
        return found[0] if found else None

    def floats(n: int, key: str, value: str, count: int | None = None) -> tuple[float, ...]:
        try:
            vals = tuple(float(v) for v in value.split())
        except ValueError:
            raise fail(n, key, f"expected numbers, got {value!r}") from None
        if out_of_bounds(vals):
            raise fail(
                n, key, f"numbers must be finite and within {MAX_MAGNITUDE:g} in magnitude, got {value!r}"
            )
        if count is not None and len(vals) != count:
            raise fail(n, key, f"expected {count} numbers, got {value!r}")
        return vals

    def flag(entries: list[tuple[int, str, str]], key: str, want: str, why: str) -> None:
        got = single(entries, key)
        if got is not None and got[1] != want:
            raise fail(got[0], key, f"{got[1]!r} is not supported ({why}); use {want}")

    where: dict[str, tuple[int, str]] = {"system": (blocks[0][2], "Engine")}
    inputs: list[Variable] = []
    outputs: list[Variable] = []
    out_settings: list[dict[str, tuple[int, str]]] = []
    rule_blocks = [b for b in blocks if b[0] == "RuleBlock"]
    if len(rule_blocks) != 1:
        at = rule_blocks[1][2] if len(rule_blocks) > 1 else len(text.splitlines())
        raise fail(at, "RuleBlock", f"armtune reads one rule block, the file has {len(rule_blocks)}")
    for kind, vname, at, entries in blocks[1:]:
        if kind == "RuleBlock":
            continue
        flag(entries, "enabled", "true", "a disabled variable is not part of the system")
        rng = single(entries, "range")
        if rng is None:
            raise fail(at, "range", f"missing from {kind} {vname}")
        low_high = floats(rng[0], "range", rng[1], 2)
        mfs = []
        group = "input" if kind == "InputVariable" else "output"
        index = (len(inputs) if group == "input" else len(outputs)) + 1
        where[f"{group}{index}"] = (at, kind)
        for n, key, value in entries:
            if key != "term":
                continue
            where[f"{group}{index}.mf{len(mfs) + 1}"] = (n, "term")
            parts = value.split()
            if len(parts) < 2:
                raise fail(n, "term", f"expected 'name Type parameters', got {value!r}")
            tname, ttype, params = parts[0], parts[1], floats(n, "term", " ".join(parts[2:]))
            try:
                if ttype == "Linear":
                    mfs.append(MembershipFunction(tname, "linear", params))
                    continue
                if ttype not in _TERMS:
                    raise fail(
                        n,
                        "term",
                        f"{ttype!r} is not a term armtune reads; use {', '.join([*_TERMS, 'Linear'])}",
                    )
                mkind, order = _TERMS[ttype]
                if len(params) != len(order):
                    raise fail(n, "term", f"{ttype} takes {len(order)} parameters, got {len(params)}")
                mfs.append(
                    MembershipFunction(tname, mkind, tuple(params[order.index(i)] for i in range(len(order))))
                )
            except FuzzyError as exc:
                if isinstance(exc, FuzzyFileError):
                    raise
                raise fail(n, "term", str(exc)) from None
        try:
            var = Variable(vname, low_high, tuple(mfs))
        except FuzzyError as exc:
            raise fail(at, kind, str(exc)) from None
        if kind == "InputVariable":
            inputs.append(var)
        else:
            outputs.append(var)
            flag(entries, "lock-range", "false", "armtune does not clip outputs")
            flag(entries, "lock-previous", "false", "a stateful output")
            out_settings.append(
                {k: v for k in ("aggregation", "defuzzifier") if (v := single(entries, k)) is not None}
                | {"at": (at, vname)}
            )
    if not outputs:
        raise fail(len(text.splitlines()), "OutputVariable", "the file has no output")

    # the system's methods: one defuzzifier and one aggregation for every output
    first = out_settings[0]
    if "defuzzifier" not in first:
        raise fail(first["at"][0], "defuzzifier", f"missing from OutputVariable {first['at'][1]}")
    n_d, d_text = first["defuzzifier"]
    d_parts = d_text.split()
    if not d_parts or d_parts[0] not in _DEFUZZ:
        raise fail(
            n_d,
            "defuzzifier",
            f"{d_text!r}: armtune evaluates Centroid, WeightedAverage and WeightedSum as fuzzylite does; "
            "its other defuzzifiers differ from MATLAB's (write the system as .fis)",
        )
    for s in out_settings[1:]:
        if s.get("defuzzifier", (0, ""))[1] != d_text:
            line = s.get("defuzzifier", s["at"])[0]
            raise fail(line, "defuzzifier", f"every output must use the same defuzzifier ({d_text!r} first)")
    method = _DEFUZZ[d_parts[0]]
    sugeno = method in ("wtaver", "wtsum")
    points = 101
    if sugeno:
        if len(d_parts) > 1 and d_parts[1] not in ("Automatic", "TakagiSugeno"):
            raise fail(n_d, "defuzzifier", f"{d_parts[1]!r}: armtune evaluates TakagiSugeno (Automatic)")
    else:
        if len(d_parts) != 2 or not d_parts[1].isdigit() or int(d_parts[1]) < 2:
            raise fail(
                n_d, "defuzzifier", f"expected 'Centroid resolution' (an integer >= 2), got {d_text!r}"
            )
        points = int(d_parts[1])
    aggs = []
    for s in out_settings:
        n_a, a_text = s.get("aggregation", (s["at"][0], "none"))
        if sugeno:
            if a_text != "none":
                raise fail(
                    n_a, "aggregation", f"{a_text!r}: a Sugeno output aggregates by its defuzzifier; use none"
                )
        elif a_text not in _AGG:
            raise fail(n_a, "aggregation", f"{a_text!r}; use one of {', '.join(_AGG)}")
        else:
            aggs.append((n_a, _AGG[a_text]))
    if aggs and any(a != aggs[0][1] for _, a in aggs):
        raise fail(
            next(n for n, a in aggs if a != aggs[0][1]), "aggregation", "every output must aggregate alike"
        )

    _, _, rb_at, rb = rule_blocks[0]
    flag(rb, "enabled", "true", "a disabled rule block")
    flag(rb, "activation", "General", "armtune fires every rule")

    def norm(key: str, table: dict[str, str], default: str) -> str:
        got = single(rb, key)
        if got is None or got[1] == "none":
            return default
        if got[1] not in table:
            raise fail(got[0], key, f"{got[1]!r}; use one of {', '.join(table)}")
        return table[got[1]]

    and_method = norm("conjunction", _NORMS, "prod" if sugeno else "min")
    or_method = norm("disjunction", _SNORMS, "probor" if sugeno else "max")
    imp_method = "prod" if sugeno else norm("implication", _NORMS, "min")
    if sugeno:
        got = single(rb, "implication")
        if got is not None and got[1] != "none":
            raise fail(got[0], "implication", f"{got[1]!r}: a Sugeno system has no implication; use none")
    rule_lines = [(n, v) for n, k, v in rb if k == "rule"]
    rules = [_parse_rule(fail, n, v, inputs, outputs) for n, v in rule_lines]
    where |= {f"rule{r}": (n, "rule") for r, (n, _) in enumerate(rule_lines, start=1)}
    where["rules"] = (rb_at, "RuleBlock")
    where["type"] = where["defuzz_method"] = (n_d, "defuzzifier")
    for attr, key in (
        ("and_method", "conjunction"),
        ("or_method", "disjunction"),
        ("imp_method", "implication"),
    ):
        got = single(rb, key)
        where[attr] = (got[0] if got else rb_at, key)
    where["agg_method"] = (aggs[0][0], "aggregation") if aggs else (n_d, "defuzzifier")
    try:
        return InferenceSystem(
            name=name,
            type="sugeno" if sugeno else "mamdani",
            inputs=tuple(inputs),
            outputs=tuple(outputs),
            rules=tuple(rules),
            and_method=and_method,
            or_method=or_method,
            imp_method=imp_method,
            agg_method="sum" if sugeno else aggs[0][1],
            defuzz_method=method,
            points=points,
            description=description,
            sampling="ends" if sugeno else "midpoints",
            source=source,
            lines=where,
        )
    except FuzzyError as exc:
        raise fail(rb_at, "RuleBlock", str(exc)) from None


_CLAUSE = re.compile(r"^(\S+)\s+is\s+(not\s+)?(\S+)$")


def _parse_rule(fail, n: int, text: str, inputs: list[Variable], outputs: list[Variable]) -> Rule:
    m = re.fullmatch(r"if\s+(.+?)\s+then\s+(.+?)(?:\s+with\s+(\S+))?", text.strip())
    if not m:
        raise fail(n, "rule", f"expected 'if ... then ... [with weight]', got {text!r}")
    ante_text, cons_text, weight_text = m.groups()
    if "(" in ante_text or ")" in ante_text:
        raise fail(n, "rule", "parentheses: armtune reads rules joined by one connective, as MATLAB's")
    has_and = re.search(r"\sand\s", ante_text) is not None
    has_or = re.search(r"\sor\s", ante_text) is not None
    if has_and and has_or:
        raise fail(n, "rule", "a rule joins its clauses with 'and' or with 'or', not both")
    connection = 2 if has_or else 1
    clauses = re.split(r"\s+(?:and|or)\s+", ante_text)
    ante = [0] * len(inputs)
    names = [v.name for v in inputs]
    for clause in clauses:
        i, negate, term = _clause(fail, n, clause, names, ante, "input", "variable")
        if term == "any":
            if negate or connection == 2:
                raise fail(n, "rule", "'any' is only read in an 'and' rule, without 'not'")
            continue
        ante[i] = _index(fail, n, inputs[i], term) * (-1 if negate else 1)
    if not any(ante):
        raise fail(n, "rule", "the rule names no input set")
    cons = [0] * len(outputs)
    onames = [v.name for v in outputs]
    for clause in re.split(r"\s+and\s+", cons_text):
        o, negate, term = _clause(fail, n, clause, onames, cons, "output", "output")
        cons[o] = _index(fail, n, outputs[o], term) * (-1 if negate else 1)
    try:
        weight = 1.0 if weight_text is None else float(weight_text)
        return Rule(tuple(ante), tuple(cons), weight, connection)
    except (ValueError, FuzzyError) as exc:
        raise fail(n, "rule", f"the weight must be a number in [0, 1] ({exc})") from None


def _clause(
    fail, n: int, clause: str, names: list[str], taken: list[int], role: str, word: str
) -> tuple[int, str | None, str]:
    """``(index, not, term)`` of a ``'<word> is [not] term'`` clause of rule ``n`` naming one of the
    ``role`` variables ``names`` not yet set in ``taken``."""
    c = _CLAUSE.match(clause.strip())
    if not c:
        raise fail(n, "rule", f"expected '{word} is [not] term', got {clause!r}")
    var, negate, term = c.groups()
    if var not in names:
        raise fail(n, "rule", f"unknown {role} {var!r}; {role}s are {', '.join(names)}")
    i = names.index(var)
    if taken[i] != 0:
        raise fail(n, "rule", f"{role} {var!r} appears twice")
    return i, negate, term


def _index(fail, n: int, var: Variable, term: str) -> int:
    names = [mf.name for mf in var.mfs]
    if term not in names:
        raise fail(n, "rule", f"{var.name!r} has no term {term!r}; its terms are {', '.join(names)}")
    return names.index(term) + 1
