"""The guard every fuzzed input runs under, and the hypothesis settings of the fuzz suite.

:func:`guarded` runs one ``armtune`` command (in process through typer's ``CliRunner``, or as a real
subprocess) and fails the test unless the outcome is one of the two the command line promises: exit 0,
or exit 2 with exactly one line on stderr that names the file or field. Any traceback, any other exit
status, a message over several lines, or a NaN / inf in a file the command wrote fails it.

The number of generated inputs per format is :func:`examples`: :data:`CI_EXAMPLES` of the format, or
``ARMTUNE_FUZZ_EXAMPLES`` for every format in a campaign; :data:`TALLY` counts what every format gave,
for the testing page.
"""

from __future__ import annotations

import contextlib
import functools
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
from collections import Counter, defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from unittest import mock

from hypothesis import HealthCheck, settings
from typer.testing import CliRunner

#: Inputs per format in CI: 1,000 for each format a user hands every experiment (configs, URDFs, CSV
#: motions, rule tables, checkpoints), fewer for fuzzy system files and MJCF models (each input compiles
#: a model or evaluates a whole system); ``ARMTUNE_FUZZ_EXAMPLES`` replaces them all.
CI_EXAMPLES = {
    "config": 1000,
    "urdf": 1000,
    "csv": 1000,
    "rules": 1000,
    "checkpoint": 1000,
    "fuzzy": 250,
    "mjcf": 200,
}

#: What each format's generated inputs gave: ``TALLY[format]["ok" | "error"]``.
TALLY: defaultdict[str, Counter] = defaultdict(Counter)


class _Runner(CliRunner):
    """typer's runner, building the click command of the app once instead of on every call."""

    def invoke(self, app, *args, **kwargs):
        import typer.testing

        with mock.patch.object(typer.testing, "_get_command", _command):
            return super().invoke(app, *args, **kwargs)


@functools.lru_cache(maxsize=4)
def _command(app):
    import typer.main

    return typer.main.get_command(app)


_runner = _Runner()
_NONFINITE = re.compile(r"(?<![A-Za-z_])(nan|inf|infinity)(?![A-Za-z_])", re.IGNORECASE)
_TEXT_SUFFIXES = (".csv", ".json", ".md", ".tex", ".txt", ".toml")


def campaign() -> int | None:
    """The inputs per format of a campaign (``ARMTUNE_FUZZ_EXAMPLES``), None in CI."""
    value = os.environ.get("ARMTUNE_FUZZ_EXAMPLES")
    return int(value) if value else None


def examples(fmt: str, share: float = 1.0) -> int:
    """Generated inputs for a test holding ``share`` of format ``fmt``'s inputs (at least one)."""
    total = campaign() or CI_EXAMPLES[fmt]
    return max(1, math.ceil(total * share))


def fuzz_settings(fmt: str, share: float = 1.0, **extra) -> settings:
    """Deterministic hypothesis settings for ``examples(fmt, share)`` inputs, no deadline, no database.

    ``too_slow`` is suppressed because one input is a whole command (a config check builds the robot,
    the motion and the disturbance); the inputs are generated fast.
    """
    return settings(
        max_examples=examples(fmt, share),
        deadline=None,
        derandomize=True,
        database=None,
        suppress_health_check=[HealthCheck.too_slow],
        **extra,
    )


#: Seconds one fuzzed input may take (``ARMTUNE_FUZZ_TIME_LIMIT``): a command that hangs on an input
#: (a million-sample motion, a thousand-sample delay) fails its test instead of stalling the suite.
TIME_LIMIT = float(os.environ.get("ARMTUNE_FUZZ_TIME_LIMIT", 60))


class TookTooLong(AssertionError):
    """One fuzzed input ran past :data:`TIME_LIMIT`."""


@contextlib.contextmanager
def time_limit(what: Sequence[str]):
    """Raise :class:`TookTooLong` in the block after :data:`TIME_LIMIT` seconds (main thread, POSIX)."""
    if not hasattr(signal, "setitimer") or threading.current_thread() is not threading.main_thread():
        yield
        return

    def alarm(signum, frame):
        raise TookTooLong(f"{' '.join(map(str, what))}: ran past {TIME_LIMIT:g} s on one input")

    old = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, TIME_LIMIT)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


@dataclass(frozen=True)
class Outcome:
    """The result of one guarded command: its exit status and its error line ("" on success)."""

    code: int
    error: str
    stdout: str


def _fail(message: str, args: Sequence[str], detail: str) -> None:
    raise AssertionError(f"armtune {' '.join(map(str, args))}: {message}\n{detail}")


def _nonfinite_json(value, where: str = "") -> str | None:
    if isinstance(value, float) and not math.isfinite(value):
        return where or "(top)"
    if isinstance(value, dict):
        for k, v in value.items():
            bad = _nonfinite_json(v, f"{where}.{k}" if where else str(k))
            if bad:
                return bad
    if isinstance(value, list):
        for i, v in enumerate(value):
            bad = _nonfinite_json(v, f"{where}[{i}]")
            if bad:
                return bad
    return None


def nonfinite_in(path: Path) -> str | None:
    """Where a NaN or infinity is written in ``path`` (a JSON key path, or the line), else None."""
    text = path.read_text(encoding="utf-8", errors="replace")
    if path.suffix == ".json":
        try:
            data = json.loads(text)
        except ValueError:
            data = None
        if data is not None:
            return _nonfinite_json(data)
    for n, line in enumerate(text.splitlines(), 1):
        if not line.lstrip().startswith("#") and _NONFINITE.search(line):
            return f"line {n}: {line.strip()[:200]}"
    return None


def check_written(folders: Iterable[Path | str], args: Sequence[str] = ()) -> None:
    """Fail if any table, JSON or text file under ``folders`` holds a NaN or an infinity."""
    for folder in folders:
        root = Path(folder)
        files = [root] if root.is_file() else sorted(root.rglob("*")) if root.exists() else []
        for f in files:
            if f.is_file() and f.suffix in _TEXT_SUFFIXES:
                bad = nonfinite_in(f)
                if bad is not None:
                    _fail(f"wrote a non-finite number into {f}", args, bad)


def _judge(args, code, stdout, stderr, names, written, fmt) -> Outcome:
    for stream, text in (("stderr", stderr), ("stdout", stdout)):
        if "Traceback (most recent call last)" in text:
            _fail(f"traceback on {stream}", args, text[-4000:])
    if code not in (0, 2):
        _fail(f"exit status {code} (allowed: 0, or 2 with one line)", args, (stderr + stdout)[-4000:])
    error = ""
    if code == 2:
        lines = [line for line in stderr.splitlines() if line.strip()]
        if len(lines) != 1:
            _fail(f"{len(lines)} lines on stderr with exit 2 (allowed: exactly one)", args, stderr[-4000:])
        error = lines[0]
        if names and not any(str(n) in error for n in names):
            _fail(f"the error names none of {list(names)}", args, error)
    check_written(written, args)
    if fmt:
        TALLY[fmt]["ok" if code == 0 else "error"] += 1
    return Outcome(code, error, stdout)


def guarded(
    args: Sequence[str],
    *,
    names: Sequence[str] = (),
    written: Iterable[Path | str] = (),
    fmt: str = "",
) -> Outcome:
    """Run ``armtune ARGS`` in process and hold it to the command line's promise.

    Parameters
    ----------
    args : sequence of str
        The command line after ``armtune``.
    names : sequence of str
        On exit 2, the error line must contain at least one of these (the file's name, the field).
    written : iterable of path
        Folders or files the command may write; none may hold a NaN or an infinity afterwards.
    fmt : str
        The format the input belongs to, for :data:`TALLY` (empty: not counted).

    Returns
    -------
    Outcome
        The exit status (0 or 2), the error line and stdout.
    """
    args = [str(a) for a in args]
    with time_limit(args):
        result = _runner.invoke(_app(), args, catch_exceptions=True)
    exc = result.exception
    if exc is not None and not isinstance(exc, SystemExit):
        import traceback

        tb = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
        _fail(f"raised {type(exc).__name__}", args, tb[-6000:])
    return _judge(args, result.exit_code, result.stdout, result.stderr, names, written, fmt)


def guarded_subprocess(
    args: Sequence[str],
    *,
    names: Sequence[str] = (),
    written: Iterable[Path | str] = (),
    cwd: Path | str | None = None,
    timeout: float = 300.0,
    fmt: str = "",
) -> Outcome:
    """:func:`guarded` through the installed console script in a real process (its stderr as a user sees
    it); ``python -c`` on the entry point where the script is not on ``PATH``."""
    script = shutil.which("armtune")
    cmd = [script] if script else [sys.executable, "-c", "from armtune.cli import app; app()"]
    args = [str(a) for a in args]
    proc = subprocess.run(
        [*cmd, *args], capture_output=True, text=True, cwd=cwd, timeout=timeout, env=os.environ.copy()
    )
    return _judge(args, proc.returncode, proc.stdout, proc.stderr, names, written, fmt)


def guarded_call(fn, *args, names: Sequence[str] = (), fmt: str = "", **kwargs):
    """The library side of :func:`guarded`: ``fn(*args, **kwargs)`` returns, or raises an
    :class:`~armtune.errors.ArmtuneError` whose one-line message names one of ``names``.

    Returns the value (None after an error); any other exception fails the test with its traceback.
    """
    from armtune.errors import ArmtuneError

    try:
        with time_limit((getattr(fn, "__name__", str(fn)),)):
            value = fn(*args, **kwargs)
    except ArmtuneError as exc:
        text = str(exc)
        if len(text.splitlines()) != 1:
            raise AssertionError(f"{type(exc).__name__} over several lines: {text!r}") from exc
        if names and not any(str(n) in text for n in names):
            raise AssertionError(f"{type(exc).__name__} names none of {list(names)}: {text}") from exc
        if fmt:
            TALLY[fmt]["error"] += 1
        return None
    if fmt:
        TALLY[fmt]["ok"] += 1
    return value


def _app():
    from armtune.cli import app

    return app


def write_tally(path: Path | str | None = None) -> None:
    """Write :data:`TALLY` as JSON to ``path`` (default ``ARMTUNE_FUZZ_REPORT``; nothing if unset)."""
    target = path or os.environ.get("ARMTUNE_FUZZ_REPORT")
    if not target:
        return
    p = Path(target)
    old = json.loads(p.read_text()) if p.is_file() else {}
    for fmt, counts in TALLY.items():
        old[fmt] = {k: old.get(fmt, {}).get(k, 0) + v for k, v in counts.items()}
    p.write_text(json.dumps(old, indent=1, sort_keys=True) + "\n")
