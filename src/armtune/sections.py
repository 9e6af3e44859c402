"""The building blocks of configuration sections: a strict, frozen pydantic model and its field types.

Every table of a config file (``[robot]``, ``[motion]``, ``[optimizer]``, ...) is a :class:`Section`:
strict types (``30.0`` is not an integer, ``"30"`` not a number; an integer is a valid number),
unknown keys forbidden, immutable. Sections are declared where what they configure lives (the motion
kinds in :mod:`armtune.motion.kinds`, the scenario in :mod:`armtune.sim.scenario`, each experiment's own in
its module); :mod:`armtune.experiments.schema` turns their validation errors into one-line messages.

A path given in a section (a URDF file, a rule table) is resolved against the folder of the config
file (``base_dir`` in the validation context) and stored absolute.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo

PositiveInt = Annotated[int, Field(ge=1)]
NonNegativeInt = Annotated[int, Field(ge=0)]
PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegativeFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Fraction = Annotated[float, Field(gt=0, le=1, allow_inf_nan=False)]


class Section(BaseModel):
    """A table of a config file: strict types, no unknown keys, immutable."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


def one_of(value: str, allowed: Sequence[str], what: str = "") -> str:
    """``value`` if it is in ``allowed``, else a ValueError listing them (for field validators)."""
    if value not in allowed:
        raise ValueError(f"must be one of {', '.join(repr(a) for a in allowed)}{what}")
    return value


def resolve_file(value: str, info: ValidationInfo, kind: str, suffixes: tuple[str, ...]) -> str:
    """An existing file, resolved against the config file's folder, as an absolute path."""
    path = Path(value).expanduser()
    if not path.is_absolute():
        base = (info.context or {}).get("base_dir")
        path = (Path(base) if base is not None else Path.cwd()) / path
    if not path.is_file():
        raise ValueError(f"no such {kind} file ({path})")
    if path.suffix.lower() not in suffixes:
        raise ValueError(f"a {kind} file must end in {' or '.join(suffixes)}")
    return str(path.resolve())


__all__ = [
    "Fraction",
    "NonNegativeFloat",
    "NonNegativeInt",
    "PositiveFloat",
    "PositiveInt",
    "Section",
    "one_of",
    "resolve_file",
]
