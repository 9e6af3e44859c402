"""What the fuzz tests of several formats share: the experiment file they hand ``armtune config check``
(a short motion without disturbance, the fuzzed file named in one section), the mutations every XML
robot format gets (a number, an element or attribute removed, a cut or garbage in the text), and the
checks on a robot model a loader returned."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from hypothesis import strategies as st

#: A short sinusoid without disturbance: ``config check`` builds it, nothing is simulated.
SHORT_MOTION = """[motion]
kind = "sinusoid"
duration = 1.0
amplitude = 0.05
frequency = 0.5

[disturbance]
preset = "none"
"""

#: The mutations of an XML robot file drawn most often: four numbers for each removal.
XML_KINDS = ("number", "number", "number", "number", "remove_element", "remove_attribute")


def check_config(*, robot: str | None = None, robot_lines: str = "", rules: str | None = None) -> str:
    """A ``table4`` experiment file over :data:`SHORT_MOTION`, with ``[robot] name = robot`` (and
    ``robot_lines``, each ending in a newline) and ``[fuzzy] rules = rules`` when given."""
    text = 'experiment = "table4"\n\n'
    if robot is not None:
        text += f'[robot]\nname = "{robot}"\n{robot_lines}\n'
    text += SHORT_MOTION
    if rules is not None:
        text += f'\n[fuzzy]\nrules = "{rules}"\n'
    return text


def xml_mutation(
    draw: Any, kind: str, elems: list[ET.Element], numeric: Sequence[tuple[ET.Element, str]], numbers: Any
) -> None:
    """Apply one of :data:`XML_KINDS` in place: a number of ``numeric`` set to one of ``numbers``,
    a child element or an attribute removed."""
    if kind == "number":
        elem, attr = draw(st.sampled_from(list(numeric)))
        elem.set(attr, draw(numbers))
    elif kind == "remove_element":
        parent, child = draw(st.sampled_from([(p, c) for p in elems for c in p]))
        parent.remove(child)
    elif kind == "remove_attribute":
        elem = draw(st.sampled_from([e for e in elems if e.attrib]))
        del elem.attrib[draw(st.sampled_from(sorted(elem.attrib)))]


def damaged(draw: Any, kind: str, text: str, tokens: Sequence[str]) -> str:
    """``text`` cut short (``kind == "cut"``), or with one of ``tokens`` inserted (``"garbage"``),
    else as it is."""
    if kind == "cut":
        return text[: draw(st.integers(0, len(text) - 1))]
    if kind == "garbage":
        at = draw(st.integers(0, len(text)))
        return text[:at] + draw(st.sampled_from(list(tokens))) + text[at:]
    return text


def load_fuzzed(
    reader: Any,
    path: Path,
    text: str,
    kwargs: dict,
    *,
    fmt: str,
    finite: Sequence[str],
    not_nan: Sequence[str],
) -> Any:
    """Write ``text`` to ``path`` and read it with ``reader(path, **kwargs)`` under the fuzz guard:
    the model, its numbers checked by :func:`check_model`, or None where the reader refused the file
    in one line naming it."""
    from tests.fuzzing import guarded_call

    path.write_text(text, encoding="utf-8")
    model = guarded_call(reader, path, **kwargs, names=[path.name], fmt=fmt)
    if model is not None:
        check_model(model, path, finite, not_nan)
    return model


def check_model(model: Any, path: Path, finite: Sequence[str], not_nan: Sequence[str]) -> None:
    """Fail unless the arrays ``finite`` of a loaded model are finite, ``not_nan`` (ranges, which may
    be infinite) hold no NaN, and ``M(q)`` at zero (clipped into the range) is finite."""
    from armtune.robot.pinocchio import mass_matrix

    for name in finite:
        assert np.all(np.isfinite(getattr(model, name))), f"{path.name}: {name} is not finite"
    for name in not_nan:
        assert not np.any(np.isnan(getattr(model, name))), f"{path.name}: {name} is NaN"
    q = np.clip(np.zeros(model.n), model.lower, model.upper)
    assert np.all(np.isfinite(mass_matrix(model, q))), f"{path.name}: M(q) is not finite"
