"""General fuzzy inference systems (Mamdani and Sugeno), as MATLAB's Fuzzy Logic Toolbox defines them.

:class:`InferenceSystem` holds what a ``.fis`` or ``.fll`` file holds: input and output variables
with their membership functions, a rule list (antecedent set per input, ``0`` for "any" and a
negative index for NOT; consequent set per output; weight; AND or OR), and the methods of each
inference step. :meth:`InferenceSystem.evaluate` runs the inference vectorised over any number of
input points in NumPy. armtune's own :class:`~armtune.control.fuzzy.FuzzySystem` is the zero-order Sugeno
case with Gaussian sets, a complete rule grid, product AND and weighted average;
:mod:`armtune.control.fuzzy_files` converts between the two.

Inference, per input point (the inputs are first clipped to each input's range):

1. membership of each input in each of its sets (``1 - mu`` for a negated antecedent);
2. firing strength of each rule: its memberships combined by the AND method (``min`` or ``prod``)
   or the OR method (``max`` or ``probor``), times the rule's weight; an input the rule leaves
   out (index 0) does not take part;
3. Sugeno: each rule's output level (``constant`` ``[k]`` or ``linear`` ``[p_1 ... p_n k]``, the
   inputs after clipping) averaged with the firing strengths as weights (``wtaver``) or summed
   (``wtsum``);
4. Mamdani: each rule's output set clipped (``min``) or scaled (``prod``) by its firing strength,
   the rules' sets combined (``max``, ``sum`` or ``probor``) on ``points`` evenly spaced samples
   of the output range, including both ends (MATLAB's ``NumSamplePoints``, 101 by default), and
   defuzzified: ``centroid`` ``sum(y mu) / sum(mu)``; ``bisector`` the first sample at which the
   running sum of ``mu`` reaches half its total; ``mom``, ``som``, ``lom`` the mean, smallest and
   largest sample at which ``mu`` is at its maximum.

Where no rule fires for an output (zero total weight or area) the output is the middle of its
range, as MATLAB returns.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from armtune._checks import first_nonfinite
from armtune.errors import FuzzyError

#: Number of parameters of each membership-function type (``linear``: one per input, plus one).
MF_PARAMS = {
    "trimf": 3,
    "trapmf": 4,
    "gaussmf": 2,
    "gauss2mf": 4,
    "gbellmf": 3,
    "sigmf": 2,
    "constant": 1,
    "linear": None,
}
#: Membership functions of inputs and Mamdani outputs.
SET_TYPES = ("trimf", "trapmf", "gaussmf", "gauss2mf", "gbellmf", "sigmf")
#: Output functions of Sugeno systems.
SUGENO_TYPES = ("constant", "linear")
AND_METHODS = ("min", "prod")
OR_METHODS = ("max", "probor")
IMP_METHODS = ("min", "prod")
AGG_METHODS = ("max", "sum", "probor")
MAMDANI_DEFUZZ = ("centroid", "bisector", "mom", "som", "lom")
SUGENO_DEFUZZ = ("wtaver", "wtsum")
#: MATLAB's default number of output samples of a Mamdani system.
DEFAULT_POINTS = 101
#: Largest magnitude of a range end or a set parameter: beyond it the differences of the membership
#: functions overflow, and a fuzzy variable spanning more is not a physical quantity.
MAX_MAGNITUDE = 1e15


def out_of_bounds(values: Sequence[float]) -> bool:
    """Whether any of ``values`` is not finite or exceeds :data:`MAX_MAGNITUDE` in magnitude."""
    return not all(math.isfinite(v) and abs(v) <= MAX_MAGNITUDE for v in values)


def _gauss(x: np.ndarray, sigma: float, c: float) -> np.ndarray:
    u = (x - c) / sigma
    return np.exp(-0.5 * u * u)


def membership(kind: str, params: Sequence[float], x: Any) -> np.ndarray:
    """Membership of ``x`` in a set of MATLAB type ``kind`` with MATLAB's parameter order.

    Parameters
    ----------
    kind : str
        ``trimf [a b c]``, ``trapmf [a b c d]``, ``gaussmf [sigma c]``, ``gauss2mf [s1 c1 s2 c2]``,
        ``gbellmf [a b c]`` (``1 / (1 + |(x - c) / a|^(2b))``) or ``sigmf [a c]``
        (``1 / (1 + exp(-a (x - c)))``).
    params : sequence of float
        The set's parameters in that order, in the units of the variable's range.
    x : array_like
        Any shape.

    Returns
    -------
    ndarray, shape of ``x``, values in [0, 1]
    """
    x = np.asarray(x, dtype=float)
    p = [float(v) for v in params]
    with np.errstate(over="ignore", divide="ignore"):
        return _membership(kind, p, x)


def _membership(kind: str, p: list[float], x: np.ndarray) -> np.ndarray:
    # A ratio that overflows (a narrow set, a point far from it) tends to the limit the set has there.
    if kind == "trimf":
        a, b, c = p
        y = np.zeros_like(x)
        if a != b:
            y = np.where((a < x) & (x < b), (x - a) / (b - a), y)
        if b != c:
            y = np.where((b < x) & (x < c), (c - x) / (c - b), y)
        return np.where(x == b, 1.0, y)
    if kind == "trapmf":
        a, b, c, d = p
        y1 = np.where(x >= b, 1.0, 0.0)
        if a != b:
            y1 = np.where((a <= x) & (x < b), (x - a) / (b - a), y1)
        y2 = np.where(x <= c, 1.0, 0.0)
        if c != d:
            y2 = np.where((c < x) & (x <= d), (d - x) / (d - c), y2)
        return np.minimum(y1, y2)
    if kind == "gaussmf":
        return _gauss(x, p[0], p[1])
    if kind == "gauss2mf":
        s1, c1, s2, c2 = p
        y1 = np.where(x < c1, _gauss(x, s1, c1), 1.0)
        y2 = np.where(x > c2, _gauss(x, s2, c2), 1.0)
        return y1 * y2
    if kind == "gbellmf":
        a, b, c = p
        return 1.0 / (1.0 + np.abs((x - c) / a) ** (2.0 * b))
    if kind == "sigmf":
        a, c = p
        return 1.0 / (1.0 + np.exp(-a * (x - c)))
    raise FuzzyError(f"unknown membership function type {kind!r}; use one of {', '.join(SET_TYPES)}")


def _check_params(kind: str, params: tuple[float, ...], n_inputs: int | None) -> str | None:
    """What is wrong with ``params`` for a set of type ``kind`` (None: nothing)."""
    want = MF_PARAMS[kind]
    if kind == "linear":
        if n_inputs is not None and len(params) != n_inputs + 1:
            return f"a linear output takes {n_inputs + 1} coefficients (one per input, then a constant)"
        return None
    if len(params) != want:
        return f"{kind} takes {want} parameters, got {len(params)}"
    if kind == "trimf" and not params[0] <= params[1] <= params[2]:
        return "trimf [a b c] needs a <= b <= c"
    if kind == "trapmf" and not params[0] <= params[1] <= params[2] <= params[3]:
        return "trapmf [a b c d] needs a <= b <= c <= d"
    if kind == "gaussmf" and not params[0] > 0.0:
        return "gaussmf [sigma c] needs sigma > 0"
    if kind == "gauss2mf" and not (params[0] > 0.0 and params[2] > 0.0):
        return "gauss2mf [sigma1 c1 sigma2 c2] needs both sigmas > 0"
    if kind == "gbellmf" and not (params[0] != 0.0 and params[1] > 0.0):
        return "gbellmf [a b c] needs a != 0 and b > 0"
    return None


def input_points(x: Any, k: int, hint: str = "") -> np.ndarray:
    """Fuzzy input points ``x`` as floats, shape (..., k) (a scalar where ``k`` is 1: shape (1,)).

    Raises
    ------
    FuzzyError
        If the last dimension is not ``k``, or an entry is not finite (``hint`` ends that message).
    """
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 0 and k == 1:
        arr = arr[None]
    if arr.ndim == 0 or arr.shape[-1] != k:
        raise FuzzyError(f"inputs must have shape (..., {k}) (one column per input), got {arr.shape}")
    where = first_nonfinite(arr)
    if where is not None:
        raise FuzzyError(f"input {where} is {arr[where]}; fuzzy inputs must be finite{hint}")
    return arr


@dataclass(frozen=True)
class MembershipFunction:
    """One named set (or Sugeno output function) of a variable.

    Parameters
    ----------
    name : str
        The set's name (a linguistic term such as ``'NB'``); rules refer to the set by it.
    kind : str
        One of :data:`SET_TYPES` or :data:`SUGENO_TYPES`.
    params : tuple of float
        MATLAB's parameter order (see :func:`membership`).
    """

    name: str
    kind: str
    params: tuple[float, ...]

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name or "'" in self.name:
            raise FuzzyError(f"a set name must be a non-empty string without quotes, got {self.name!r}")
        if self.kind not in MF_PARAMS:
            raise FuzzyError(
                f"unknown membership function type {self.kind!r}; use one of {', '.join(MF_PARAMS)}"
            )
        params = tuple(float(v) for v in self.params)
        if out_of_bounds(params):
            raise FuzzyError(
                f"the parameters of {self.name!r} must be finite and within {MAX_MAGNITUDE:g} in "
                f"magnitude, got {list(params)}"
            )
        problem = _check_params(self.kind, params, None)
        if problem:
            raise FuzzyError(f"set {self.name!r}: {problem}")
        object.__setattr__(self, "params", params)

    def __call__(self, x: Any) -> np.ndarray:
        """Membership of ``x`` (a set type only)."""
        return membership(self.kind, self.params, x)


@dataclass(frozen=True)
class Variable:
    """An input or output variable: a name, a range ``(low, high)`` and its sets."""

    name: str
    range: tuple[float, float]
    mfs: tuple[MembershipFunction, ...]

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name or "'" in self.name:
            raise FuzzyError(f"a variable name must be a non-empty string without quotes, got {self.name!r}")
        lo, hi = (float(v) for v in self.range)
        if out_of_bounds((lo, hi)) or not lo < hi:
            raise FuzzyError(
                f"variable {self.name!r}: range must be [low high] with low < high, both within "
                f"{MAX_MAGNITUDE:g} in magnitude, got {self.range}"
            )
        mfs = tuple(self.mfs)
        names = [mf.name for mf in mfs]
        if len(set(names)) != len(names):
            raise FuzzyError(f"variable {self.name!r}: set names must be unique, got {names}")
        object.__setattr__(self, "range", (lo, hi))
        object.__setattr__(self, "mfs", mfs)

    def memberships(self, x: Any) -> np.ndarray:
        """Membership of ``x`` in every set, shape ``x.shape + (n_sets,)``."""
        x = np.asarray(x, dtype=float)
        return np.stack([mf(x) for mf in self.mfs], axis=-1)


@dataclass(frozen=True)
class Rule:
    """One rule: ``if x_1 is A_1 and/or ... then y_1 is B_1, ...``.

    Parameters
    ----------
    antecedent : tuple of int, length n_inputs
        1-based set index per input; 0: the input is not in the rule; negative: NOT that set.
    consequent : tuple of int, length n_outputs
        1-based set index per output; 0: the rule says nothing of that output; negative: NOT
        (Mamdani only).
    weight : float
        In [0, 1]; multiplies the firing strength.
    connection : int
        1: AND, 2: OR (MATLAB's codes).
    """

    antecedent: tuple[int, ...]
    consequent: tuple[int, ...]
    weight: float = 1.0
    connection: int = 1

    def __post_init__(self) -> None:
        object.__setattr__(self, "antecedent", tuple(int(v) for v in self.antecedent))
        object.__setattr__(self, "consequent", tuple(int(v) for v in self.consequent))
        w = float(self.weight)
        if not 0.0 <= w <= 1.0:
            raise FuzzyError(f"a rule weight must lie in [0, 1], got {self.weight!r}")
        object.__setattr__(self, "weight", w)
        if self.connection not in (1, 2):
            raise FuzzyError(f"a rule's connection is 1 (AND) or 2 (OR), got {self.connection!r}")


@dataclass(frozen=True)
class InferenceSystem:
    """A Mamdani or Sugeno fuzzy inference system (what a MATLAB ``.fis`` file describes).

    Parameters
    ----------
    name : str
        The system's name (the file's ``Name``).
    type : {'mamdani', 'sugeno'}
        Mamdani (fuzzy output sets, defuzzified) or Sugeno (weighted average of output functions).
    inputs, outputs : tuple of Variable
        The input and output variables, in the order the rules list them.
    rules : tuple of Rule
        The rule base, in the file's order.
    and_method, or_method, imp_method, agg_method, defuzz_method : str
        See the module notes; Sugeno systems take ``imp_method='prod'`` and ``agg_method='sum'``
        (MATLAB's only choices there, which the inference does not use).
    version : str
        The file format's version, kept for writing the file back.
    points : int
        Samples of each output range for Mamdani defuzzification.
    sampling : {'ends', 'midpoints'}
        Where the samples lie: ``'ends'``, evenly spaced including both ends of the range (MATLAB);
        ``'midpoints'``, the midpoints of ``points`` equal cells (fuzzylite's resolution).
    description : str
        Free text (``.fll`` files keep it).
    source, lines
        Where the system was read from: the file, and for each part (``'and_method'``,
        ``'input1'``, ``'input1.mf2'``, ``'output1.mf3'``, ``'rule4'``, ...) its line number and
        the file's key, so that a later check can name them. Not compared.

    Raises
    ------
    FuzzyError
        Naming the offending variable, set or rule.
    """

    name: str
    type: str
    inputs: tuple[Variable, ...]
    outputs: tuple[Variable, ...]
    rules: tuple[Rule, ...]
    and_method: str = "min"
    or_method: str = "max"
    imp_method: str = "min"
    agg_method: str = "max"
    defuzz_method: str = "centroid"
    version: str = "2.0"
    points: int = DEFAULT_POINTS
    description: str = ""
    sampling: str = "ends"
    source: str = field(default="", compare=False, repr=False)
    lines: Mapping[str, tuple[int, str]] = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        for key in ("inputs", "outputs", "rules"):
            object.__setattr__(self, key, tuple(getattr(self, key)))
        for problem in self.problems():
            raise FuzzyError(problem)

    def problems(self) -> list[str]:
        """Everything that makes this system invalid, one line each (empty when valid)."""
        out: list[str] = []
        sugeno = self.type == "sugeno"
        if self.type not in ("mamdani", "sugeno"):
            return [f"Type is {self.type!r}; use 'mamdani' or 'sugeno'"]
        for key, allowed in (
            ("and_method", AND_METHODS),
            ("or_method", OR_METHODS),
            ("imp_method", ("prod",) if sugeno else IMP_METHODS),
            ("agg_method", ("sum",) if sugeno else AGG_METHODS),
            ("defuzz_method", SUGENO_DEFUZZ if sugeno else MAMDANI_DEFUZZ),
        ):
            if getattr(self, key) not in allowed:
                out.append(
                    f"{key} of a {self.type} system is {getattr(self, key)!r}; "
                    f"use one of {', '.join(allowed)}"
                )
        if not self.inputs:
            out.append("a fuzzy system needs at least one input")
        if not self.outputs:
            out.append("a fuzzy system needs at least one output")
        names = [v.name for v in self.inputs + self.outputs]
        if len(set(names)) != len(names):
            out.append(f"variable names must be unique, got {names}")
        for v in self.inputs:
            for mf in v.mfs:
                if mf.kind not in SET_TYPES:
                    out.append(
                        f"input {v.name!r}, set {mf.name!r}: {mf.kind} is an output function, not a set"
                    )
        for v in self.outputs:
            for mf in v.mfs:
                if sugeno and mf.kind not in SUGENO_TYPES:
                    out.append(
                        f"output {v.name!r}, set {mf.name!r}: "
                        f"a Sugeno output is constant or linear, not {mf.kind}"
                    )
                elif not sugeno and mf.kind not in SET_TYPES:
                    out.append(
                        f"output {v.name!r}, set {mf.name!r}: a Mamdani output is a set, not {mf.kind}"
                    )
                elif mf.kind == "linear":
                    problem = _check_params("linear", mf.params, len(self.inputs))
                    if problem:
                        out.append(f"output {v.name!r}, set {mf.name!r}: {problem}")
        if not isinstance(self.points, int) or self.points < 2:
            out.append(f"points must be an integer >= 2, got {self.points!r}")
        if self.sampling not in ("ends", "midpoints"):
            out.append(f"sampling must be 'ends' or 'midpoints', got {self.sampling!r}")
        for r, rule in enumerate(self.rules, start=1):
            out += [f"rule {r}: {p}" for p in self._rule_problems(rule)]
        return out

    def _rule_problems(self, rule: Rule) -> list[str]:
        out = []
        for what, idx, vars_ in (
            ("antecedent", rule.antecedent, self.inputs),
            ("consequent", rule.consequent, self.outputs),
        ):
            if len(idx) != len(vars_):
                out.append(
                    f"{what} has {len(idx)} entries for {len(vars_)} "
                    f"{'inputs' if what == 'antecedent' else 'outputs'}"
                )
                continue
            for i, v in zip(idx, vars_, strict=True):
                if abs(i) > len(v.mfs):
                    out.append(f"{what} names set {i} of {v.name!r}, which has {len(v.mfs)} sets")
                if i < 0 and what == "consequent" and self.type == "sugeno":
                    out.append(f"a Sugeno consequent cannot be negated (set {i} of {v.name!r})")
        if len(rule.antecedent) == len(self.inputs) and not any(rule.antecedent):
            out.append("the antecedent names no input")
        return out

    def where(self, part: str) -> str:
        """``'file, line n, key'`` of a part of the system read from a file (else the part's name)."""
        if part in self.lines:
            line, key = self.lines[part]
            return f"{self.source or self.name}, line {line}, {key}"
        return f"{self.source or self.name}, {part}"

    # -- inference ---------------------------------------------------------------------------
    @property
    def n_inputs(self) -> int:
        return len(self.inputs)

    @property
    def n_outputs(self) -> int:
        return len(self.outputs)

    def clip(self, x: Any) -> np.ndarray:
        """Inputs ``x``, shape (..., n_inputs), checked finite and clipped to each input's range."""
        arr = input_points(x, self.n_inputs)
        lo = np.array([v.range[0] for v in self.inputs])
        hi = np.array([v.range[1] for v in self.inputs])
        return np.clip(arr, lo, hi)

    def firing(self, x: Any) -> np.ndarray:
        """Firing strength of every rule (weight included), shape (..., n_rules)."""
        u = self.clip(x)
        return self._firing(u)

    def _firing(self, u: np.ndarray) -> np.ndarray:
        lead = u.shape[:-1]
        n_rules = len(self.rules)
        if n_rules == 0:
            return np.zeros(lead + (0,))
        ante = np.array([r.antecedent for r in self.rules], dtype=int)
        conn_or = np.array([r.connection == 2 for r in self.rules])
        weight = np.array([r.weight for r in self.rules])
        fire_and = np.ones(lead + (n_rules,))
        fire_or = np.zeros(lead + (n_rules,))
        for i, var in enumerate(self.inputs):
            mu = var.memberships(u[..., i])
            idx = ante[:, i]
            used = idx != 0
            m = mu[..., np.maximum(np.abs(idx) - 1, 0)]
            m = np.where(idx < 0, 1.0 - m, m)
            m_and = np.where(used, m, 1.0)
            m_or = np.where(used, m, 0.0)
            fire_and = np.minimum(fire_and, m_and) if self.and_method == "min" else fire_and * m_and
            fire_or = (
                np.maximum(fire_or, m_or) if self.or_method == "max" else fire_or + m_or - fire_or * m_or
            )
        return np.where(conn_or, fire_or, fire_and) * weight

    def evaluate(self, x: Any) -> np.ndarray:
        """Crisp outputs for inputs ``x``.

        Parameters
        ----------
        x : array_like, shape (..., n_inputs)
            Inputs in the units of each input's range; clipped to it.

        Returns
        -------
        ndarray, shape (..., n_outputs)
        """
        u = self.clip(x)
        w = self._firing(u)
        cons = np.array([r.consequent for r in self.rules], dtype=int).reshape(
            len(self.rules), self.n_outputs
        )
        outs = []
        for o, var in enumerate(self.outputs):
            idx = cons[:, o] if len(self.rules) else np.zeros(0, dtype=int)
            if self.type == "sugeno":
                outs.append(self._sugeno(u, w, idx, var))
            else:
                outs.append(self._mamdani(w, idx, var))
        return np.stack(outs, axis=-1)

    __call__ = evaluate

    def _sugeno(self, u: np.ndarray, w: np.ndarray, idx: np.ndarray, var: Variable) -> np.ndarray:
        levels = []
        for mf in var.mfs:
            if mf.kind == "constant":
                levels.append(np.full(u.shape[:-1], mf.params[0]))
            else:
                levels.append(u @ np.array(mf.params[:-1]) + mf.params[-1])
        z = np.stack(levels, axis=-1)[..., np.maximum(idx - 1, 0)] if levels else np.zeros(w.shape)
        wo = np.where(idx > 0, w, 0.0)
        num = (wo * z).sum(axis=-1)
        if self.defuzz_method == "wtsum":
            return num
        den = wo.sum(axis=-1)
        mid = 0.5 * (var.range[0] + var.range[1])
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(den > 0.0, num / np.where(den > 0.0, den, 1.0), mid)

    def output_samples(self, var: Variable) -> np.ndarray:
        """The samples of an output's range on which a Mamdani output is defuzzified, shape (points,)."""
        lo, hi = var.range
        if self.sampling == "midpoints":
            return lo + (np.arange(self.points) + 0.5) * ((hi - lo) / self.points)
        return np.linspace(lo, hi, self.points)

    def aggregate(self, x: Any, output: int | str = 0) -> tuple[np.ndarray, np.ndarray]:
        """The aggregated output set of a Mamdani system: samples ``y`` (points,) and ``mu`` (..., points)."""
        if self.type != "mamdani":
            raise FuzzyError("only a Mamdani system has an aggregated output set")
        o = [v.name for v in self.outputs].index(output) if isinstance(output, str) else int(output)
        u = self.clip(x)
        w = self._firing(u)
        idx = np.array([r.consequent[o] for r in self.rules], dtype=int)
        return self.output_samples(self.outputs[o]), self._aggregated(w, idx, self.outputs[o])

    def _aggregated(self, w: np.ndarray, idx: np.ndarray, var: Variable) -> np.ndarray:
        y = self.output_samples(var)
        sets = var.memberships(y)  # (points, n_sets)
        agg = np.zeros(w.shape[:-1] + (y.size,))
        for r in np.flatnonzero(idx != 0):
            s = sets[:, abs(idx[r]) - 1]
            if idx[r] < 0:
                s = 1.0 - s
            wr = w[..., r, None]
            part = np.minimum(wr, s) if self.imp_method == "min" else wr * s
            if self.agg_method == "max":
                agg = np.maximum(agg, part)
            elif self.agg_method == "sum":
                agg = agg + part
            else:
                agg = agg + part - agg * part
        return agg

    def _mamdani(self, w: np.ndarray, idx: np.ndarray, var: Variable) -> np.ndarray:
        y = self.output_samples(var)
        mu = self._aggregated(w, idx, var)
        return defuzzify(y, mu, self.defuzz_method, 0.5 * (var.range[0] + var.range[1]))


def defuzzify(y: np.ndarray, mu: np.ndarray, method: str, empty: float) -> np.ndarray:
    """Defuzzify sampled sets ``mu`` (..., P) over samples ``y`` (P,); ``empty`` where ``mu`` is all 0."""
    total = mu.sum(axis=-1)
    some = total > 0.0
    safe = np.where(some, total, 1.0)
    if method == "centroid":
        out = (mu * y).sum(axis=-1) / safe
    elif method == "bisector":
        k = np.argmax(np.cumsum(mu, axis=-1) >= 0.5 * total[..., None], axis=-1)
        out = y[k]
    elif method in ("mom", "som", "lom"):
        top = mu == mu.max(axis=-1, keepdims=True)
        if method == "mom":
            out = (top * y).sum(axis=-1) / top.sum(axis=-1)
        elif method == "som":
            out = y[np.argmax(top, axis=-1)]
        else:
            out = y[y.size - 1 - np.argmax(top[..., ::-1], axis=-1)]
    else:
        raise FuzzyError(f"unknown defuzzification {method!r}; use one of {', '.join(MAMDANI_DEFUZZ)}")
    return np.where(some, out, empty)
