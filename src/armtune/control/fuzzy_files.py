"""armtune's fuzzy systems in MATLAB ``.fis`` and fuzzylite ``.fll`` files.

armtune's :class:`~armtune.control.fuzzy.FuzzySystem` (and the scheduler's
:class:`~armtune.control.rules.SchedulerRules`) is the zero-order Sugeno system of the paper's eq. (10):
Gaussian sets, every combination of one set per input a rule, product AND, weighted average of
constant levels. As a file it is

* ``Type='sugeno'``, ``AndMethod='prod'``, ``DefuzzMethod='wtaver'`` (and MATLAB's fixed
  ``ImpMethod='prod'``, ``AggMethod='sum'``; ``OrMethod='probor'``, which no rule uses);
* each input a ``gaussmf [sigma c]`` per set, named by its label, over the input's universe;
* each output one ``constant`` per distinct level (``c1``, ``c2``, ... in increasing order), over
  ``[min, max]`` of its levels;
* the rules in row-major order of the sets (the last input varies fastest), weight 1, AND.

Numbers are written in their shortest exact form, so the scheduler read back from its file is the
same controller bit for bit. A file that armtune's system cannot express (Mamdani, another set
type, a partial or weighted rule base, OR rules, ...) raises :class:`~armtune.errors.FuzzyFileError`
naming the file, the line and the key; such a file is still read and evaluated as an
:class:`~armtune.control.inference.InferenceSystem` (:func:`read_inference_system`).
"""

from __future__ import annotations

import itertools
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from armtune._io import atomic_write_text
from armtune.control.fis import from_fis_text, to_fis_text
from armtune.control.fll import from_fll_text, to_fll_text
from armtune.control.fuzzy import FuzzySystem, GaussianSets
from armtune.control.inference import InferenceSystem, MembershipFunction, Rule, Variable
from armtune.errors import FuzzyError, FuzzyFileError

#: File suffixes of fuzzy systems armtune reads and writes.
SUFFIXES = (".fis", ".fll", ".toml", ".csv")

#: Suffix of an inference system file -> (its parser, its writer, the format's name for messages).
_FORMATS = {
    ".fis": (from_fis_text, to_fis_text, "a MATLAB .fis file"),
    ".fll": (from_fll_text, to_fll_text, "a fuzzylite .fll file"),
}


def _fuzzy_system(system: Any) -> FuzzySystem:
    """``system`` itself, or the :class:`FuzzySystem` of a scheduler's rules (its ``.system``)."""
    fs = system if isinstance(system, FuzzySystem) else getattr(system, "system", None)
    if not isinstance(fs, FuzzySystem):
        raise FuzzyError(f"expected a FuzzySystem or SchedulerRules, got {type(system).__name__}")
    return fs


def to_inference_system(system: Any) -> InferenceSystem:
    """The Sugeno :class:`InferenceSystem` that computes what ``system`` (a :class:`FuzzySystem` or
    :class:`~armtune.control.rules.SchedulerRules`) computes (module notes)."""
    fs = _fuzzy_system(system)
    inputs = tuple(
        Variable(
            name,
            sets.universe,
            tuple(
                MembershipFunction(lab, "gaussmf", (float(s), float(c)))
                for lab, s, c in zip(sets.labels, sets.sigma, sets.centers, strict=True)
            ),
        )
        for name, sets in zip(fs.input_names, fs.inputs, strict=True)
    )
    outputs, index = [], []
    for o, name in enumerate(fs.output_names):
        levels = np.unique(fs.rules[o])
        lo, hi = float(levels[0]), float(levels[-1])
        if lo == hi:
            lo, hi = lo - 0.5, hi + 0.5
        outputs.append(
            Variable(
                name,
                (lo, hi),
                tuple(MembershipFunction(f"c{j + 1}", "constant", (float(v),)) for j, v in enumerate(levels)),
            )
        )
        index.append(np.searchsorted(levels, fs.rules[o]) + 1)
    rules = tuple(
        Rule(tuple(i + 1 for i in idx), tuple(int(ix[idx]) for ix in index))
        for idx in itertools.product(*(range(s.m) for s in fs.inputs))
    )
    return InferenceSystem(
        name=fs.name,
        type="sugeno",
        inputs=inputs,
        outputs=tuple(outputs),
        rules=rules,
        and_method="prod",
        or_method="probor",
        imp_method="prod",
        agg_method="sum",
        defuzz_method="wtaver",
        description=fs.description,
    )


def from_inference_system(isys: InferenceSystem) -> FuzzySystem:
    """armtune's :class:`FuzzySystem` of a Sugeno system it can express.

    Raises
    ------
    FuzzyFileError
        For the first part of ``isys`` that armtune's system cannot express, naming the file, line
        and key where ``isys`` was read from a file; the message says what to change.
    """

    def fail(part: str, message: str) -> FuzzyFileError:
        return FuzzyFileError(f"{isys.where(part)}: {message}")

    general = "it is still evaluated by armtune.control.inference.InferenceSystem"
    if isys.type != "sugeno":
        raise fail(
            "type",
            f"a {isys.type} system; armtune's fuzzy system (the scheduler's) is zero-order Sugeno with "
            f"weighted-average defuzzification (Type='sugeno', DefuzzMethod='wtaver'); {general}",
        )
    if isys.and_method != "prod":
        raise fail("and_method", f"{isys.and_method!r}; armtune's rules combine by product ('prod')")
    if isys.defuzz_method != "wtaver":
        raise fail(
            "defuzz_method", f"{isys.defuzz_method!r}; armtune's system is the weighted average ('wtaver')"
        )
    inputs = []
    for i, var in enumerate(isys.inputs, start=1):
        for j, mf in enumerate(var.mfs, start=1):
            if mf.kind != "gaussmf":
                raise fail(f"input{i}.mf{j}", f"{mf.kind}; armtune's inputs have Gaussian sets (gaussmf)")
        try:
            inputs.append(
                GaussianSets(
                    [mf.params[1] for mf in var.mfs],
                    [mf.params[0] for mf in var.mfs],
                    tuple(mf.name for mf in var.mfs),
                    var.range,
                )
            )
        except FuzzyError as exc:
            raise fail(f"input{i}", f"input {var.name!r}: {exc}") from None
    for o, var in enumerate(isys.outputs, start=1):
        for j, mf in enumerate(var.mfs, start=1):
            if mf.kind != "constant":
                raise fail(f"output{o}.mf{j}", f"{mf.kind}; armtune's output levels are constants")
    shape = tuple(s.m for s in inputs)
    rules = np.full((isys.n_outputs, *shape), np.nan)
    for r, rule in enumerate(isys.rules, start=1):
        if rule.connection != 1:
            raise fail(f"rule{r}", "an OR rule; armtune's rules are AND (connection 1)")
        if rule.weight != 1.0:
            raise fail(f"rule{r}", f"weight {rule.weight:g}; armtune's rules have weight 1")
        if any(i <= 0 for i in rule.antecedent):
            raise fail(
                f"rule{r}", "an input left out or negated; each armtune rule names one set of every input"
            )
        if any(i <= 0 for i in rule.consequent):
            raise fail(f"rule{r}", "an output left out; each armtune rule gives a level of every output")
        cell = tuple(i - 1 for i in rule.antecedent)
        if not np.isnan(rules[(0, *cell)]):
            raise fail(
                f"rule{r}", "repeats the sets of an earlier rule; armtune has one rule per combination"
            )
        for o, c in enumerate(rule.consequent):
            rules[(o, *cell)] = isys.outputs[o].mfs[c - 1].params[0]
    missing = np.argwhere(np.isnan(rules[0]))
    if missing.size:
        labels = {v.name: s.labels[k] for v, s, k in zip(isys.inputs, inputs, missing[0], strict=True)}
        raise fail("rules", f"no rule for {labels}; armtune's rule base has every combination of sets")
    return FuzzySystem(
        tuple(inputs),
        rules,
        tuple(v.name for v in isys.inputs),
        tuple(v.name for v in isys.outputs),
        isys.name,
        isys.description,
    )


def _format(path: Path) -> tuple[Any, Any, str]:
    """The parser, writer and format name of an inference system file, by its suffix."""
    fmt = _FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise FuzzyFileError(f"{path}: a fuzzy inference system file ends in .fis or .fll")
    return fmt


def read_inference_system(path: str | Path) -> InferenceSystem:
    """Read a MATLAB ``.fis`` or fuzzylite ``.fll`` file (by the suffix) as a general
    :class:`InferenceSystem`.

    Raises
    ------
    FuzzyFileError
        One line naming the file (and for a malformed one the line number and the key of the first
        problem), if it has another suffix, cannot be read, is not UTF-8 text or is malformed.
    """
    path = Path(path)
    parse, _, expected = _format(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise FuzzyFileError(f"cannot read fuzzy system file {path}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise FuzzyFileError(f"{path} is not a text file; expected {expected}") from None
    return parse(text, str(path))


def write_inference_system(system: InferenceSystem, path: str | Path) -> Path:
    """Write a general :class:`InferenceSystem` as ``.fis`` or ``.fll`` (by the suffix)."""
    path = Path(path)
    _, to_text, _ = _format(path)
    return atomic_write_text(path, to_text(system))


def read_fuzzy_system(path: str | Path) -> FuzzySystem:
    """armtune's :class:`FuzzySystem` from a ``.fis``, ``.fll`` or TOML rule file (by the suffix).

    CSV rule files carry no sets; read them with :meth:`FuzzySystem.from_csv`.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".toml":
        return FuzzySystem.from_toml(path)
    if suffix in (".fis", ".fll"):
        return from_inference_system(read_inference_system(path))
    raise FuzzyFileError(f"{path}: armtune reads fuzzy systems from {', '.join(SUFFIXES[:3])} files")


def write_fuzzy_system(system: Any, path: str | Path) -> Path:
    """Write armtune's system (or a scheduler's rules) as ``.fis``, ``.fll``, TOML or CSV (by the suffix)."""
    path = Path(path)
    fs = _fuzzy_system(system)
    suffix = path.suffix.lower()
    if suffix == ".toml":
        return fs.to_toml(path)
    if suffix == ".csv":
        return fs.to_csv(path)
    if suffix in (".fis", ".fll"):
        return write_inference_system(to_inference_system(fs), path)
    raise FuzzyFileError(f"{path}: armtune writes fuzzy systems as {', '.join(SUFFIXES)}")


def convert(source: str | Path, out: str | Path) -> Path:
    """Write the fuzzy system of ``source`` to ``out``, in the format of ``out``'s suffix.

    Parameters
    ----------
    source : str or Path
        A shipped rule table's name (``'critical'``) or a ``.toml``, ``.csv`` (the scheduler's rows
        ``e, de, kp, kd`` over the default sets), ``.fis`` or ``.fll`` file.
    out : str or Path
        ``.fis``, ``.fll``, ``.toml`` or ``.csv``. Between ``.fis`` and ``.fll`` any system the
        formats share is converted (Mamdani included); to and from TOML and CSV, armtune's system.

    Returns
    -------
    Path
        ``out``.
    """
    src, dst = Path(source), Path(out)
    s, d = src.suffix.lower(), dst.suffix.lower()
    if d not in SUFFIXES:
        raise FuzzyFileError(f"{dst}: armtune writes fuzzy systems as {', '.join(SUFFIXES)}")
    if s in SUFFIXES and not src.is_file():
        raise FuzzyFileError(f"no fuzzy system file at {src}")
    if s in (".fis", ".fll") and d in (".fis", ".fll"):
        return _written(src, dst, write_inference_system, read_inference_system(src))
    if s == ".csv":
        return _written(src, dst, write_fuzzy_system, FuzzySystem.from_csv(src, n_inputs=2))
    if s in SUFFIXES:
        return _written(src, dst, write_fuzzy_system, read_fuzzy_system(src))
    shipped = resources.files("armtune") / "data" / "rules" / f"{source}.toml"
    if not shipped.is_file():
        raise FuzzyFileError(f"{source!r} is neither a shipped rule table nor a {', '.join(SUFFIXES)} file")
    with resources.as_file(shipped) as p:
        return _written(src, dst, write_fuzzy_system, FuzzySystem.from_toml(p))


def _written(src: Path, dst: Path, write: Any, system: Any) -> Path:
    """``write(system, dst)``; what the format of ``dst`` cannot say of ``system`` names both files."""
    try:
        return write(system, dst)
    except FuzzyFileError:
        raise
    except FuzzyError as exc:
        raise FuzzyFileError(f"{src} cannot be written as {dst}: {exc}") from None
