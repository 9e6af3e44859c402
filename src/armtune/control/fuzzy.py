"""Fuzzy inference: Gaussian memberships, product inference, centre-average defuzzification.

Two layers share one definition of the inference (the paper's eq. 10):

* :func:`schedule_factors`, the compiled core that the simulation kernel calls every control step:
  a two-input (e, de) scheduler evaluated per joint, written as plain loops for Numba;
* :class:`FuzzySystem`, the general system in NumPy: any number of inputs, sets per input and
  outputs, vectorised over arbitrary leading dimensions (joints, batch, time), with its rule tables
  as data (TOML or CSV files a user can edit, validated on load).
  :class:`~armtune.control.rules.SchedulerRules` is the two-input, two-output (Kp factor, Kd factor)
  case that :class:`armtune.control.FuzzyPD` packs into the kernel.

The default sets are the paper's five Gaussians per input (NL, NS, ZO, PS, PL) on inputs normalised
to [-1, 1], centred at -1, -0.5, 0, 0.5, 1, with ``sigma = 0.25 / sqrt(2 ln 2)`` so that neighbours
cross at membership 0.5. A non-finite input is a :class:`~armtune.errors.FuzzyError`, never a NaN.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit

from armtune._checks import first_nonfinite, key_mismatch
from armtune.control.inference import input_points
from armtune.errors import FuzzyError

#: Labels of the paper's five sets: negative large, negative small, zero, positive small, positive large.
DEFAULT_LABELS = ("NL", "NS", "ZO", "PS", "PL")
#: Width of the default sets: neighbours 0.5 apart cross at membership 0.5.
DEFAULT_SIGMA = 0.25 / math.sqrt(2.0 * math.log(2.0))
#: Format tag written into rule files.
FILE_FORMAT = "armtune-fuzzy-1"


@njit(_nrt=False)
def schedule_factors(e, ed, e_max, de_max, centers, sigma, rules, raw, mx, my):
    """Gain factors of a two-input (e, de) fuzzy scheduler, per joint.

    Parameters
    ----------
    e, ed : ndarray, shape (n,)
        Error and error rate per joint [rad, rad/s].
    e_max, de_max : ndarray, shape (n,)
        Normalisation: the inputs are ``clip(e / e_max, -1, 1)`` and ``clip(ed / de_max, -1, 1)``.
    centers, sigma : ndarray, shape (m,)
        Gaussian membership centres and widths on the normalised inputs (same sets for both inputs).
    rules : ndarray, shape (n_out, m, m)
        Output level of each rule: ``rules[o, i, j]`` for e in set i and de in set j.
    raw : ndarray, shape (n_out, n)
        Output: the centre-average ``sum_ij mu_i(x) mu_j(y) r_oij / sum_ij mu_i(x) mu_j(y)``.
    mx, my : ndarray, shape (m,)
        Scratch for the memberships (the caller's, so that a control step allocates nothing).

    Notes
    -----
    The paper's eq. (10), with product inference.
    """
    n = e.shape[0]
    m = centers.shape[0]
    n_out = rules.shape[0]
    for j in range(n):
        x = min(max(e[j] / e_max[j], -1.0), 1.0)
        y = min(max(ed[j] / de_max[j], -1.0), 1.0)
        sx = 0.0
        sy = 0.0
        for i in range(m):
            u = (x - centers[i]) / sigma[i]
            v = (y - centers[i]) / sigma[i]
            mx[i] = np.exp(-0.5 * u * u)
            my[i] = np.exp(-0.5 * v * v)
            sx += mx[i]
            sy += my[i]
        den = sx * sy
        for o in range(n_out):
            num = 0.0
            for i in range(m):
                row = 0.0
                for k in range(m):
                    row += my[k] * rules[o, i, k]
                num += mx[i] * row
            raw[o, j] = num / den


# --- membership functions -------------------------------------------------------------------
def gaussian(x: Any, center: Any, sigma: Any) -> np.ndarray:
    """Gaussian membership ``exp(-((x - c) / sigma)^2 / 2)``, broadcast over all arguments.

    Where ``(x - c) / sigma`` overflows (a narrow set, a point far from it) the membership is its
    limit, 0, without a warning.
    """
    with np.errstate(over="ignore", divide="ignore"):
        u = (np.asarray(x, dtype=float) - center) / sigma
        return np.exp(-0.5 * u * u)


def crossing_sigma(spacing: float, level: float = 0.5) -> float:
    """Width at which two Gaussians ``spacing`` apart cross at membership ``level`` (0 < level < 1)."""
    if not (np.isfinite(spacing) and spacing > 0.0):
        raise FuzzyError(f"spacing must be a positive finite number, got {spacing!r}")
    if not 0.0 < level < 1.0:
        raise FuzzyError(f"the crossing level must lie strictly between 0 and 1, got {level!r}")
    return 0.5 * spacing / math.sqrt(-2.0 * math.log(level))


def _finite_vector(value: Any, name: str) -> np.ndarray:
    try:
        arr = np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError) as exc:
        raise FuzzyError(f"{name} must be numbers, got {value!r}") from exc
    if arr.ndim != 1:
        raise FuzzyError(f"{name} must be a scalar or a vector, got shape {arr.shape}")
    where = first_nonfinite(arr)
    if where is not None:
        raise FuzzyError(f"{name}[{where[0]}] is {arr[where]}; every entry must be finite")
    return arr


@dataclass(frozen=True, eq=False)
class GaussianSets:
    """The Gaussian fuzzy sets of one input, on its normalised universe.

    Parameters
    ----------
    centers : array_like, shape (m,)
        Set centres on the normalised input, strictly increasing.
    sigma : float or array_like, shape (m,)
        Widths (positive), one for all sets or one per set.
    labels : sequence of str, length m, optional
        Set names (default: NL, NS, ZO, PS, PL for five sets, else S1..Sm).
    universe : (float, float)
        The normalised input range; inputs are clipped to it before inference.

    Raises
    ------
    FuzzyError
        For non-finite or non-increasing centres, non-positive widths, duplicate or empty labels,
        mismatched sizes, or sets that leave part of the universe without membership (the
        centre average would divide by zero there).
    """

    centers: np.ndarray
    sigma: np.ndarray
    labels: tuple[str, ...] = ()
    universe: tuple[float, float] = (-1.0, 1.0)

    def __post_init__(self) -> None:
        c = _finite_vector(self.centers, "centers")
        m = c.size
        if m < 1:
            raise FuzzyError("a fuzzy input needs at least one set")
        if np.any(np.diff(c) <= 0.0):
            raise FuzzyError(f"centers must be strictly increasing, got {c}")
        s = _finite_vector(self.sigma, "sigma")
        if s.size == 1:
            s = np.full(m, float(s[0]))
        if s.size != m:
            raise FuzzyError(f"sigma must be one width or one per set ({m}), got {s.size}")
        if np.any(s <= 0.0):
            raise FuzzyError(f"every sigma must be positive, got {s}")
        labels = tuple(self.labels) if self.labels else _default_labels(m)
        if len(labels) != m:
            raise FuzzyError(f"give one label per set: {m} centres but {len(labels)} labels {labels}")
        for lab in labels:
            if not isinstance(lab, str) or not lab.strip() or lab != lab.strip():
                raise FuzzyError(
                    f"set labels must be non-empty strings without surrounding blanks, got {lab!r}"
                )
        if len(set(labels)) != m:
            raise FuzzyError(f"set labels must be unique, got {labels}")
        u = _finite_vector(self.universe, "universe")
        if u.size != 2 or not u[0] < u[1]:
            raise FuzzyError(f"universe must be (low, high) with low < high, got {self.universe!r}")
        c.setflags(write=False)
        s.setflags(write=False)
        object.__setattr__(self, "centers", c)
        object.__setattr__(self, "sigma", s)
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "universe", (float(u[0]), float(u[1])))
        grid = np.linspace(u[0], u[1], 2001)
        cover = self.memberships(grid).sum(axis=-1)
        worst = int(np.argmin(cover))
        if not cover[worst] > 1e-12:
            raise FuzzyError(
                f"the sets leave the input near {grid[worst]:.4g} without membership "
                f"(sum {cover[worst]:.3g}); widen sigma or add sets"
            )

    @classmethod
    def uniform(
        cls,
        m: int = 5,
        *,
        labels: Sequence[str] | None = None,
        universe: tuple[float, float] = (-1.0, 1.0),
        crossing: float = 0.5,
    ) -> GaussianSets:
        """``m`` sets evenly spaced over ``universe``, neighbours crossing at membership ``crossing``.

        ``GaussianSets.uniform()`` is the paper's five sets (centres -1, -0.5, 0, 0.5, 1, sigma
        0.2123).
        """
        if not isinstance(m, int | np.integer) or m < 2:
            raise FuzzyError(f"uniform sets need an integer m >= 2, got {m!r}")
        lo, hi = (float(v) for v in universe)
        centers = np.linspace(lo, hi, int(m))
        return cls(centers, crossing_sigma((hi - lo) / (m - 1), crossing), tuple(labels or ()), (lo, hi))

    @property
    def m(self) -> int:
        """Number of sets."""
        return int(self.centers.size)

    def clip(self, x: Any) -> np.ndarray:
        """``x`` clipped to the universe."""
        return np.clip(np.asarray(x, dtype=float), *self.universe)

    def memberships(self, x: Any) -> np.ndarray:
        """Membership of (already normalised) ``x`` in every set, shape ``x.shape + (m,)``; no clipping."""
        return gaussian(np.asarray(x, dtype=float)[..., None], self.centers, self.sigma)

    def index(self, label: str) -> int:
        """Position of the set named ``label``."""
        try:
            return self.labels.index(label)
        except ValueError:
            raise FuzzyError(f"unknown set label {label!r}; the sets are {', '.join(self.labels)}") from None

    def same_as(self, other: GaussianSets) -> bool:
        """Whether both describe the same sets (centres, widths, labels and universe)."""
        return (
            self.labels == other.labels
            and self.universe == other.universe
            and np.array_equal(self.centers, other.centers)
            and np.array_equal(self.sigma, other.sigma)
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form (the ``[[inputs]]`` entry of a rule file, less the name)."""
        sig: Any = float(self.sigma[0]) if np.all(self.sigma == self.sigma[0]) else self.sigma.tolist()
        return {
            "labels": list(self.labels),
            "centers": self.centers.tolist(),
            "sigma": sig,
            "universe": list(self.universe),
        }


def _default_labels(m: int) -> tuple[str, ...]:
    return DEFAULT_LABELS if m == 5 else tuple(f"S{i + 1}" for i in range(m))


def default_sets() -> GaussianSets:
    """The paper's five Gaussian sets NL, NS, ZO, PS, PL on [-1, 1], neighbours crossing at 0.5."""
    return GaussianSets.uniform(5, labels=DEFAULT_LABELS)


# --- the general system ---------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class FuzzySystem:
    """A complete-grid fuzzy rule base with product inference and centre-average defuzzification.

    Every combination of one set per input is a rule; ``rules[o, i1, ..., ik]`` is the output
    level (a crisp consequent, zero-order Sugeno) of output ``o`` for input 1 in set ``i1``, ...,
    input k in set ``ik``.

    Parameters
    ----------
    inputs : sequence of GaussianSets, length k
        The sets of each input.
    rules : array_like, shape (n_out, m_1, ..., m_k)
        Output levels.
    input_names : sequence of str, length k, optional
        Default ``x1, ..., xk``.
    output_names : sequence of str, length n_out, optional
        Default ``y1, ...``.
    name, description : str
        What the system is and why its levels are what they are (kept in the rule file).

    Notes
    -----
    For inputs ``x`` (normalised by their scale and clipped to each universe) the output is the
    paper's eq. (10) with product inference:

    ``y_o = sum_r w_r(x) r_o / sum_r w_r(x)``, ``w_r(x) = prod_i mu_{i, r_i}(x_i)``,

    a convex combination of the levels, so it stays within ``[min, max]`` of each output's table.
    The denominator factorises, ``sum_r w_r = prod_i sum_s mu_{i, s}(x_i)``.
    """

    inputs: tuple[GaussianSets, ...]
    rules: np.ndarray
    input_names: tuple[str, ...] = ()
    output_names: tuple[str, ...] = ()
    name: str = ""
    description: str = ""

    def __post_init__(self) -> None:
        inputs = tuple(self.inputs) if not isinstance(self.inputs, GaussianSets) else (self.inputs,)
        if not inputs:
            raise FuzzyError("a fuzzy system needs at least one input")
        for s in inputs:
            if not isinstance(s, GaussianSets):
                raise FuzzyError(f"inputs must be GaussianSets, got {type(s).__name__}")
        k = len(inputs)
        try:
            rules = np.array(self.rules, dtype=float)
        except (TypeError, ValueError) as exc:
            raise FuzzyError(f"rules must be an array of numbers: {exc}") from exc
        shape = tuple(s.m for s in inputs)
        if rules.shape == shape:
            rules = rules[None]
        if rules.ndim != k + 1 or rules.shape[1:] != shape or rules.shape[0] < 1:
            raise FuzzyError(
                f"rules must have shape (n_out, {', '.join(map(str, shape))}) for {k} inputs with "
                f"{shape} sets, got {rules.shape}"
            )
        where = first_nonfinite(rules)
        if where is not None:
            raise FuzzyError(f"rules{where} is {rules[where]}; levels must be finite")
        in_names = _names(self.input_names, k, "x", "input_names")
        out_names = _names(self.output_names, rules.shape[0], "y", "output_names")
        rules.setflags(write=False)
        object.__setattr__(self, "inputs", inputs)
        object.__setattr__(self, "rules", rules)
        object.__setattr__(self, "input_names", in_names)
        object.__setattr__(self, "output_names", out_names)
        object.__setattr__(self, "name", str(self.name))
        object.__setattr__(self, "description", str(self.description))

    # -- shape -------------------------------------------------------------------------------
    @property
    def n_inputs(self) -> int:
        return len(self.inputs)

    @property
    def n_outputs(self) -> int:
        return int(self.rules.shape[0])

    def table(self, output: str | int) -> np.ndarray:
        """The levels of one output, shape (m_1, ..., m_k) (read-only)."""
        return self.rules[self._output_index(output)]

    def _output_index(self, output: str | int) -> int:
        if isinstance(output, str):
            if output not in self.output_names:
                raise FuzzyError(f"unknown output {output!r}; outputs are {', '.join(self.output_names)}")
            return self.output_names.index(output)
        o = int(output)
        if not 0 <= o < self.n_outputs:
            raise FuzzyError(f"output index {output} out of range for {self.n_outputs} outputs")
        return o

    def output_range(self) -> np.ndarray:
        """``[min, max]`` of each output's levels, shape (n_out, 2): the outputs never leave it."""
        flat = self.rules.reshape(self.n_outputs, -1)
        return np.stack([flat.min(axis=1), flat.max(axis=1)], axis=1)

    # -- inference ---------------------------------------------------------------------------
    def normalize(self, x: Any, scale: Any = None) -> np.ndarray:
        """Inputs divided by ``scale`` and clipped to each input's universe, shape (..., k).

        Raises
        ------
        FuzzyError
            If ``x`` has the wrong last dimension or a non-finite entry, or ``scale`` is not positive
            and finite.
        """
        hint = " (a diverged state has no gain); check the simulation status before scheduling"
        arr = input_points(x, self.n_inputs, hint)
        if scale is not None:
            sc = np.asarray(scale, dtype=float)
            if not (np.all(np.isfinite(sc)) and np.all(sc > 0.0)):
                raise FuzzyError(f"input scales must be positive and finite, got {sc}")
            with np.errstate(over="ignore"):
                arr = arr / sc
        lo = np.array([s.universe[0] for s in self.inputs])
        hi = np.array([s.universe[1] for s in self.inputs])
        return np.clip(arr, lo, hi)

    def firing(self, x: Any, scale: Any = None) -> np.ndarray:
        """Rule firing strengths ``w_r`` (product of memberships), shape (..., m_1, ..., m_k)."""
        w, _ = self._weights(self.normalize(x, scale))
        return w.reshape(w.shape[:-1] + tuple(s.m for s in self.inputs))

    def _weights(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        lead = u.shape[:-1]
        w = self.inputs[0].memberships(u[..., 0])
        den = w.sum(axis=-1)
        for i in range(1, self.n_inputs):
            mu = self.inputs[i].memberships(u[..., i])
            den = den * mu.sum(axis=-1)
            w = (w[..., :, None] * mu[..., None, :]).reshape(lead + (-1,))
        return w, den

    def evaluate(self, x: Any, scale: Any = None) -> np.ndarray:
        """Crisp outputs for inputs ``x``.

        Parameters
        ----------
        x : array_like, shape (..., k)
            Inputs in their own units; any leading dimensions (joints, batch, time).
        scale : array_like, broadcastable to (..., k), optional
            Normalisation (e.g. ``e_max_j, de_max_j`` per joint): the rules see ``x / scale``,
            clipped to each input's universe. Default: ``x`` is already normalised.

        Returns
        -------
        ndarray, shape (..., n_out)
        """
        w, den = self._weights(self.normalize(x, scale))
        num = w @ self.rules.reshape(self.n_outputs, -1).T
        return num / den[..., None]

    __call__ = evaluate

    # -- files -------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Plain-data form of the system (what :meth:`to_toml` writes)."""
        return {
            "format": FILE_FORMAT,
            "name": self.name,
            "description": self.description,
            "outputs": list(self.output_names),
            "inputs": [
                {"name": nm, **s.to_dict()} for nm, s in zip(self.input_names, self.inputs, strict=True)
            ],
            "tables": {o: _nest(self.rules[i], self.inputs) for i, o in enumerate(self.output_names)},
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "rule data") -> FuzzySystem:
        """Build a system from plain data (a parsed rule file); every bad entry is named in the error.

        Layout: ``outputs`` (list of names); ``inputs`` (list of tables with ``name`` and optional
        ``labels``, ``centers``, ``sigma``, ``universe``: omitted ones default to evenly spaced
        Gaussians crossing at 0.5 on [-1, 1], five sets NL..PL unless ``labels`` says otherwise);
        ``tables.<output>``: for one input a list of levels, for k inputs tables keyed by the first
        input's labels, nested k - 1 deep, ending in a list over the last input's sets.
        """
        if not isinstance(data, Mapping):
            raise FuzzyError(f"{source}: expected a table of keys, got {type(data).__name__}")
        fmt = data.get("format", FILE_FORMAT)
        if fmt != FILE_FORMAT:
            raise FuzzyError(
                f"{source}: format {fmt!r} is not {FILE_FORMAT!r}; this file is not an armtune rule file"
            )
        known = {"format", "name", "description", "outputs", "inputs", "tables"}
        extra = sorted(set(data) - known)
        if extra:
            raise FuzzyError(f"{source}: unknown key(s) {extra}; allowed: {sorted(known)}")
        raw_inputs = data.get("inputs")
        if not isinstance(raw_inputs, list) or not raw_inputs:
            raise FuzzyError(f"{source}: 'inputs' must be a non-empty list of [[inputs]] tables")
        inputs, names = [], []
        for i, item in enumerate(raw_inputs):
            where = f"{source}: inputs[{i}]"
            if not isinstance(item, Mapping):
                raise FuzzyError(f"{where} must be a table")
            inputs.append(_sets_from_dict(item, where))
            nm = item.get("name", f"x{i + 1}")
            if not isinstance(nm, str) or not nm:
                raise FuzzyError(f"{where}.name must be a non-empty string, got {nm!r}")
            names.append(nm)
        outputs = data.get("outputs")
        tables = data.get("tables")
        if not isinstance(tables, Mapping) or not tables:
            raise FuzzyError(f"{source}: 'tables' must hold one table per output")
        if outputs is None:
            outputs = list(tables)
        if not isinstance(outputs, list) or not all(isinstance(o, str) and o for o in outputs):
            raise FuzzyError(f"{source}: 'outputs' must be a list of output names, got {outputs!r}")
        missing, unused = key_mismatch(outputs, tables)
        if missing or unused:
            raise FuzzyError(
                f"{source}: outputs {outputs} and tables {list(tables)} differ "
                f"(missing tables: {missing}, tables of no output: {unused})"
            )
        rules = np.stack([_unnest(tables[o], inputs, names, f"{source}: tables.{o}") for o in outputs])
        name = data.get("name", "")
        description = data.get("description", "")
        for key, val in (("name", name), ("description", description)):
            if not isinstance(val, str):
                raise FuzzyError(f"{source}: '{key}' must be a string, got {val!r}")
        try:
            return cls(tuple(inputs), rules, tuple(names), tuple(outputs), name, description)
        except FuzzyError as exc:
            raise FuzzyError(f"{source}: {exc}") from None

    def to_toml_text(self) -> str:
        """The system as TOML text: one line per table row, levels written to round-trip exactly."""
        lines = [
            "# armtune fuzzy rule tables (armtune.control.fuzzy.FuzzySystem.from_toml); "
            "edit the levels freely.",
            f"format = {_toml_str(FILE_FORMAT)}",
            f"name = {_toml_str(self.name)}",
            f"description = {_toml_str(self.description)}",
            f"outputs = [{', '.join(_toml_str(o) for o in self.output_names)}]",
        ]
        for nm, sets in zip(self.input_names, self.inputs, strict=True):
            d = sets.to_dict()
            sig = d["sigma"]
            lines += [
                "",
                "[[inputs]]",
                f"name = {_toml_str(nm)}",
                f"labels = [{', '.join(_toml_str(lab) for lab in sets.labels)}]",
                f"centers = {_toml_floats(sets.centers)}",
                f"sigma = {_toml_floats(sig) if isinstance(sig, list) else repr(float(sig))}",
                f"universe = {_toml_floats(sets.universe)}",
            ]
        if self.n_inputs == 1:
            lines += [
                "",
                f"[tables]  # one level per {self.input_names[0]} set: {', '.join(self.inputs[0].labels)}",
            ]
            width = max(len(repr(float(v))) for v in self.rules.ravel())
            lines += [
                f"{_toml_key(o)} = {_toml_floats(self.rules[i], width)}"
                for i, o in enumerate(self.output_names)
            ]
            return "\n".join(lines) + "\n"
        rows, cols = self.inputs[-2], self.inputs[-1]
        note = (
            f"  # rows: {self.input_names[-2]} = {', '.join(rows.labels)}; "
            f"columns: {self.input_names[-1]} = {', '.join(cols.labels)}"
        )
        for o, out in enumerate(self.output_names):
            table = self.rules[o]
            width = max(len(repr(float(v))) for v in table.ravel())
            for idx in itertools.product(*(range(s.m) for s in self.inputs[:-2])):
                keys = [_toml_key(out)] + [
                    _toml_key(s.labels[i]) for s, i in zip(self.inputs, idx, strict=False)
                ]
                lines += ["", f"[tables.{'.'.join(keys)}]" + note]
                block = table[idx]
                pad = max(len(_toml_key(lab)) for lab in rows.labels)
                lines += [
                    f"{_toml_key(lab).ljust(pad)} = {_toml_floats(block[r], width)}"
                    for r, lab in enumerate(rows.labels)
                ]
        return "\n".join(lines) + "\n"

    def to_toml(self, path: str | Path) -> Path:
        """Write the system to a TOML file a user can edit (read it back with :meth:`from_toml`)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(self.to_toml_text(), encoding="utf-8")
        return path

    @classmethod
    def from_toml(cls, path: str | Path) -> FuzzySystem:
        """Read a system from a TOML rule file (see :meth:`from_dict` for the layout)."""
        return cls.from_dict(_read_toml(path), str(path))

    def to_csv(self, path: str | Path) -> Path:
        """Write the rules as CSV, one rule per row: the input set labels, then each output's level.

        The sets are not in the CSV; :meth:`from_csv` takes them (default: the paper's five).
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow([*self.input_names, *self.output_names])
        for idx in itertools.product(*(range(s.m) for s in self.inputs)):
            labels = [s.labels[i] for s, i in zip(self.inputs, idx, strict=True)]
            writer.writerow(labels + [repr(float(self.rules[(o, *idx)])) for o in range(self.n_outputs)])
        path.write_text(buf.getvalue(), encoding="utf-8")
        return path

    @classmethod
    def from_csv(
        cls,
        path: str | Path,
        *,
        n_inputs: int,
        sets: GaussianSets | Sequence[GaussianSets] | None = None,
        name: str = "",
        description: str = "",
    ) -> FuzzySystem:
        """Read rules written by :meth:`to_csv` (header: input names, then output names).

        Parameters
        ----------
        path : str or Path
            The CSV file.
        n_inputs : int
            How many leading columns are inputs.
        sets : GaussianSets or sequence of GaussianSets, optional
            The sets of every input (one shared, or one per input); default the paper's five.

        Raises
        ------
        FuzzyError
            Naming the line and column of a bad label or level, a missing or repeated rule.
        """
        path = Path(path)
        text = _read_rule_text(path)
        rows = [r for r in csv.reader(io.StringIO(text)) if r and not r[0].lstrip().startswith("#")]
        if not rows:
            raise FuzzyError(f"{path}: empty file; expected a header row of input and output names")
        header = [h.strip() for h in rows[0]]
        k = int(n_inputs)
        if not 1 <= k < len(header):
            raise FuzzyError(
                f"{path}: header {header} must hold {k} input names and at least one output name"
            )
        if sets is None:
            per = [default_sets()] * k
        elif isinstance(sets, GaussianSets):
            per = [sets] * k
        else:
            per = list(sets)
            if len(per) != k:
                raise FuzzyError(f"give one GaussianSets per input ({k}), got {len(per)}")
        n_out = len(header) - k
        rules = np.full((n_out, *(s.m for s in per)), np.nan)
        for line, row in enumerate(rows[1:], start=2):
            if len(row) != len(header):
                raise FuzzyError(f"{path}: line {line} has {len(row)} fields, the header {len(header)}")
            idx = []
            for col in range(k):
                lab = row[col].strip()
                if lab not in per[col].labels:
                    raise FuzzyError(
                        f"{path}: line {line}, column {header[col]!r}: unknown set {lab!r}; "
                        f"use one of {', '.join(per[col].labels)}"
                    )
                idx.append(per[col].labels.index(lab))
            if not np.isnan(rules[(0, *idx)]):
                raise FuzzyError(f"{path}: line {line} repeats the rule {row[:k]}; each rule appears once")
            for o in range(n_out):
                rules[(o, *idx)] = _level(row[k + o], f"{path}: line {line}, column {header[k + o]!r}")
        missing = np.argwhere(np.isnan(rules[0]))
        if missing.size:
            labs = [per[i].labels[j] for i, j in enumerate(missing[0])]
            raise FuzzyError(
                f"{path}: no rule for {dict(zip(header[:k], labs, strict=True))}; give every combination"
            )
        try:
            return cls(tuple(per), rules, tuple(header[:k]), tuple(header[k:]), name, description)
        except FuzzyError as exc:
            raise FuzzyError(f"{path}: {exc}") from None


def _toml_str(text: str) -> str:
    return json.dumps(str(text), ensure_ascii=False)


def _toml_key(key: str) -> str:
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else _toml_str(key)


def _toml_floats(values: Any, width: int = 0) -> str:
    return "[" + ", ".join(repr(float(v)).rjust(width) for v in np.ravel(values)) + "]"


def _names(value: Sequence[str], count: int, prefix: str, what: str) -> tuple[str, ...]:
    names = tuple(value) if value else tuple(f"{prefix}{i + 1}" for i in range(count))
    if len(names) != count:
        raise FuzzyError(f"{what} must have {count} entries, got {len(names)}: {names}")
    if len(set(names)) != count or not all(isinstance(nm, str) and nm for nm in names):
        raise FuzzyError(f"{what} must be unique non-empty strings, got {names}")
    return names


def _level(value: Any, where: str) -> float:
    if isinstance(value, bool):
        raise FuzzyError(f"{where}: expected a number, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise FuzzyError(f"{where}: expected a number, got {value!r}") from None
    if not math.isfinite(x):
        raise FuzzyError(f"{where}: the level must be finite, got {value!r}")
    return x


def _sets_from_dict(item: Mapping[str, Any], where: str) -> GaussianSets:
    allowed = {"name", "labels", "centers", "sigma", "universe"}
    extra = sorted(set(item) - allowed)
    if extra:
        raise FuzzyError(f"{where}: unknown key(s) {extra}; allowed: {sorted(allowed)}")
    labels = item.get("labels")
    if labels is not None and (not isinstance(labels, list) or not all(isinstance(s, str) for s in labels)):
        raise FuzzyError(f"{where}.labels must be a list of strings, got {labels!r}")
    universe = item.get("universe", [-1.0, 1.0])
    try:
        if "centers" not in item:
            m = len(labels) if labels else 5
            sets = GaussianSets.uniform(m, labels=labels, universe=tuple(universe))
            if "sigma" in item:
                sets = GaussianSets(sets.centers, item["sigma"], sets.labels, sets.universe)
            return sets
        centers = np.asarray(item["centers"], dtype=float)
        sigma = item.get("sigma")
        if sigma is None:
            if centers.size < 2:
                raise FuzzyError("one set needs an explicit sigma")
            sigma = crossing_sigma(float(np.min(np.diff(centers))))
        return GaussianSets(centers, sigma, tuple(labels or ()), tuple(universe))
    except FuzzyError as exc:
        raise FuzzyError(f"{where}: {exc}") from None
    except (TypeError, ValueError) as exc:
        raise FuzzyError(f"{where}: {exc}") from None


def _nest(table: np.ndarray, inputs: Sequence[GaussianSets]) -> Any:
    if len(inputs) == 1:
        return [float(v) for v in table]
    return {lab: _nest(table[i], inputs[1:]) for i, lab in enumerate(inputs[0].labels)}


def _unnest(node: Any, inputs: Sequence[GaussianSets], names: Sequence[str], where: str) -> np.ndarray:
    sets = inputs[0]
    if len(inputs) == 1:
        if not isinstance(node, list):
            raise FuzzyError(
                f"{where}: expected a list of {sets.m} levels (one per {names[0]!r} set), got {node!r}"
            )
        if len(node) != sets.m:
            raise FuzzyError(
                f"{where} has {len(node)} levels, expected {sets.m} (one per {names[0]!r} set: "
                f"{', '.join(sets.labels)})"
            )
        return np.array(
            [_level(v, f"{where}[{i}] ({names[0]} = {sets.labels[i]})") for i, v in enumerate(node)]
        )
    if not isinstance(node, Mapping):
        raise FuzzyError(f"{where}: expected a table keyed by the {names[0]!r} sets {', '.join(sets.labels)}")
    missing, unknown = key_mismatch(sets.labels, node)
    if unknown:
        raise FuzzyError(f"{where}: unknown {names[0]!r} set(s) {unknown}; use {', '.join(sets.labels)}")
    if missing:
        raise FuzzyError(f"{where}: no row for {names[0]!r} set(s) {missing}; every set needs one")
    return np.stack([_unnest(node[lab], inputs[1:], names[1:], f"{where}.{lab}") for lab in sets.labels])


def _read_rule_text(path: Path) -> str:
    """The text of a rule file; :class:`FuzzyError` naming the file where it cannot be read or is not
    UTF-8."""
    try:
        return path.read_text(encoding="utf-8")
    except OSError as exc:
        raise FuzzyError(f"cannot read rule file {path}: {exc.strerror}") from exc
    except UnicodeDecodeError as exc:
        raise FuzzyError(f"rule file {path} is not UTF-8 text ({exc.reason} at byte {exc.start})") from None


def _read_toml(path: str | Path) -> dict[str, Any]:
    try:
        import tomllib
    except ModuleNotFoundError:  # pragma: no cover - Python 3.10
        import tomli as tomllib

    path = Path(path)
    text = _read_rule_text(path)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise FuzzyError(f"{path} is not valid TOML: {exc}") from None
