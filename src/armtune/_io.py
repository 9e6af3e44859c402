"""File writing shared by every layer: atomic text and JSON writes, the JSON encoder, package versions.

A write goes to a temporary file in the target's folder (``.<name>.<random>.tmp``), is flushed to
disk, and is moved into place with :func:`os.replace`, so a reader (or a resumed run after a crash)
sees either the old file or the new one, never a half-written one.
"""

from __future__ import annotations

import errno
import json
import os
import sys
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from armtune._version import __version__
from armtune.errors import ResultsError

#: The packages whose versions a results folder's manifest records (and ``armtune info`` prints).
DEPENDENCIES = ("numpy", "scipy", "pin", "numba", "matplotlib", "pandas", "typer", "rich", "pydantic", "cma")
#: Optional packages of the independent engines the tests compare against (``armtune info`` shows them).
REFERENCE_PACKAGES = ("mujoco", "simpful")


def write_error(path: str | Path, exc: OSError) -> ResultsError:
    """The one-line :class:`~armtune.errors.ResultsError` for a write to ``path`` that the system refused
    (a full disk, an I/O error, no permission): the errno's name and text, and that the file is as before."""
    code = errno.errorcode.get(exc.errno or 0, "")
    why = f"{exc.strerror or exc} ({code})" if code else str(exc.strerror or exc)
    return ResultsError(
        f"cannot write {path}: {why}; the file is as it was before this write (everything written "
        "earlier is intact): fix the cause, then resume with --resume"
    )


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically, creating its folder; returns the path.

    Raises
    ------
    ResultsError
        If the system refuses the write (:func:`write_error`); the temporary file is removed and
        ``path`` keeps its previous content.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        raise write_error(path, exc) from exc
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(exc, OSError) and not isinstance(exc, ResultsError):
            raise write_error(path, exc) from exc
        raise
    return path


def json_default(obj: Any) -> Any:
    """The JSON encoding of NumPy arrays and scalars (as lists and Python numbers) and paths (strings).

    Raises
    ------
    TypeError
        For any other object, as :func:`json.dumps` expects of its ``default``.
    """
    import numpy as np

    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"{type(obj).__name__} is not JSON-able")


def dumps_json(data: Any, *, indent: int | None = 2) -> str:
    """``data`` as JSON text with :func:`json_default` (``indent=None``: one compact line)."""
    return json.dumps(data, indent=indent, default=json_default)


def atomic_write_json(path: str | Path, data: Any, *, indent: int | None = 2) -> Path:
    """Write ``data`` as JSON (see :func:`dumps_json`, plus a final newline) atomically."""
    return atomic_write_text(path, dumps_json(data, indent=indent) + "\n")


def atomic_write_csv(path: str | Path, rows: Sequence[Mapping[str, Any]]) -> Path:
    """Write ``rows`` (dicts sharing the first row's keys) as CSV atomically; floats as ``repr`` (exact)."""
    import csv
    import io

    buf = io.StringIO()
    if rows:
        w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow(
                {k: (repr(float(v)) if isinstance(v, (float, np.floating)) else v) for k, v in r.items()}
            )
    return atomic_write_text(path, buf.getvalue())


def package_versions(names: Iterable[str] = DEPENDENCIES) -> dict[str, str]:
    """Installed versions of ``names`` (``"not installed"`` where missing)."""
    out = {}
    for name in names:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def runtime_versions(names: Iterable[str] = DEPENDENCIES) -> dict[str, str]:
    """``python`` and ``armtune`` versions, then :func:`package_versions` of ``names``."""
    return {"python": sys.version.split()[0], "armtune": __version__, **package_versions(names)}


__all__ = [
    "DEPENDENCIES",
    "REFERENCE_PACKAGES",
    "atomic_write_csv",
    "atomic_write_json",
    "atomic_write_text",
    "dumps_json",
    "json_default",
    "package_versions",
    "runtime_versions",
    "write_error",
]
