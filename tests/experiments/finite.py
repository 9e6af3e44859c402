"""Find NaN and infinities in the files an experiment writes (tables, JSON, Markdown).

A non-finite number is allowed only where its column or field says it is a failure: a name whose
first word is in :data:`FAILURE_LABEL` (``failed``, ``error``, ``diverged``, ...; ``rel_error`` is
not), or the ``+inf`` cost of a failed candidate in a tuning log, whose ``counts.failures`` counts it.
A row of a table whose ``status`` is not ``ok`` is a labelled failure. The resolved configuration
(``config.json``, ``config.toml``, a task checkpoint's ``config``) is the input echoed, where ``inf``
means "no limit"; so is a written loop's ``sensing.torque_rate_limit = "inf"`` (no rate limit).
Everywhere else a non-finite number could mislead a reader (an empty cell says "no value").
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
from pathlib import Path
from typing import Any

TOKEN = re.compile(r"[-+]?(?:nan|inf(?:inity)?)", re.IGNORECASE)
#: A column or field whose first word is one of these says its non-finite values are failures.
FAILURE_LABEL = re.compile(r"(?:failed|failures?|error|diverged|unstable)(?:[_ ].*)?", re.IGNORECASE)
#: The written files that hold numbers: tables, data, the Markdown tables.
SUFFIXES = (".csv", ".json", ".md")


def _labelled(*names: Any) -> bool:
    return any(FAILURE_LABEL.fullmatch(str(n).strip()) for n in names)


def _csv(text: str, where: str) -> list[str]:
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        return []
    header, out = rows[0], []
    status = header.index("status") if "status" in header else None
    for i, row in enumerate(rows[1:], start=2):
        failed = status is not None and status < len(row) and row[status] not in ("", "ok")
        for j, cell in enumerate(row):
            col = header[j] if j < len(header) else f"column {j + 1}"
            if any(TOKEN.fullmatch(part) for part in cell.split()) and not (failed or _labelled(col)):
                out.append(f"{where}:{i}: {col} = {cell}")
    return out


def _json(value: Any, path: tuple[str, ...], where: str, out: list[str]) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            _json(v, (*path, str(k)), where, out)
    elif isinstance(value, list):
        for k, v in enumerate(value):
            _json(v, (*path, f"[{k}]"), where, out)
    elif (isinstance(value, float) and not math.isfinite(value)) or (
        isinstance(value, str) and TOKEN.fullmatch(value.strip())
    ):
        if not _labelled(*path) and not (path[-2:] == ("sensing", "torque_rate_limit") and value == "inf"):
            out.append(f"{where}: {'.'.join(path) or '(top)'} = {value}")


def _tuning_log(data: dict[str, Any], where: str) -> list[str]:
    """A tuning log's non-finite costs: each must be ``+inf`` (a failed candidate), and counted."""
    costs = [float(v) for v in data["costs"].values()]
    bad = [c for c in costs if not math.isfinite(c)]
    failures = int((data.get("counts") or {}).get("failures", 0))
    out = [f"{where}: costs = {c} (a failed candidate costs +inf)" for c in bad if c != math.inf]
    if len(bad) > failures:
        out.append(f"{where}: {len(bad)} non-finite costs but counts.failures = {failures}")
    return out


def _markdown(text: str, where: str) -> list[str]:
    out: list[str] = []
    header: list[str] | None = None
    for i, line in enumerate(text.splitlines(), start=1):
        if not line.lstrip().startswith("|"):
            header = None
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if header is None:
            header = cells
            continue
        for j, cell in enumerate(cells):
            col = header[j] if j < len(header) else f"column {j + 1}"
            words = re.findall(r"[-+]?[A-Za-z]+", cell.replace("*", ""))
            if any(TOKEN.fullmatch(w) for w in words) and not _labelled(col, cells[0]):
                out.append(f"{where}:{i}: {col} = {cell}")
    return out


def nonfinite(folder: Path) -> list[str]:
    """Every non-finite number outside a failure-labelled column or field, as ``file:line: where = value``,
    over the tables, JSON and Markdown under ``folder`` (checkpoints included)."""
    out: list[str] = []
    for path in sorted(Path(folder).rglob("*")):
        if not path.is_file() or path.suffix not in SUFFIXES:
            continue
        where = str(path.relative_to(folder))
        text = path.read_text(encoding="utf-8")
        if path.suffix == ".csv":
            out += _csv(text, where)
        elif path.suffix == ".json":
            if path.name == "config.json":
                continue
            data = json.loads(text)
            if isinstance(data, dict):  # a task checkpoint's config is the task's input echoed
                data = {k: v for k, v in data.items() if k != "config"}
            if isinstance(data, dict) and {"costs", "counts"} <= set(data):
                out += _tuning_log(data, where)
                data = {k: v for k, v in data.items() if k != "costs"}
            _json(data, (), where, out)
        else:
            out += _markdown(text, where)
    return out
