"""Campaign tasks: a pure function of (config, seed) with a stable id, and what running one gives back.

A task's function runs wherever an executor sends it (this process, a worker process, a Ray node), so
it must be picklable by reference (a module-level function of an importable module) and pure: its
result depends on ``config`` and ``seed`` only. The result must be JSON-able (numbers, strings, lists,
dicts; NumPy scalars and arrays are converted); what the caller gets back is that JSON read back, the
same text a checkpoint holds, so a fresh and a resumed campaign give the same numbers bit for bit.
"""

from __future__ import annotations

import json
import os
import re
import socket
import sys
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from armtune._io import json_default
from armtune.errors import ConfigError

#: A task's seed: an int, or ``(entropy, *spawn_key)`` (a child of ``SeedSequence(entropy)``).
Seed = int | tuple[int, ...]
TaskFn = Callable[[Mapping[str, Any], Seed], Any]

_ID = re.compile(r"[A-Za-z0-9][A-Za-z0-9._=+-]{0,199}")


def seed_sequence(seed: Seed) -> np.random.SeedSequence:
    """The :class:`numpy.random.SeedSequence` a task seed names.

    Parameters
    ----------
    seed : int or tuple of int
        ``s`` gives ``SeedSequence(s)``; ``(e, k1, ..., km)`` gives ``SeedSequence(e, spawn_key=(k1, ...,
        km))``, which is ``SeedSequence(e).spawn(n)[k1]`` (``m = 1``) and its descendants.
    """
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        return np.random.SeedSequence(int(seed))
    entropy, *key = seed
    return np.random.SeedSequence(int(entropy), spawn_key=tuple(int(k) for k in key))


def task_rng(seed: Seed) -> np.random.Generator:
    """``numpy.random.default_rng(seed_sequence(seed))``: the generator a task draws from."""
    return np.random.default_rng(seed_sequence(seed))


def to_json(value: Any) -> str:
    """Compact JSON text of ``value`` (NumPy scalars and arrays as numbers and lists; NaN and inf kept)."""
    return json.dumps(value, default=json_default, separators=(",", ":"), allow_nan=True)


def canonical(value: Any) -> Any:
    """``value`` as JSON reads it back (tuples become lists, NumPy values plain numbers)."""
    return json.loads(to_json(value))


def fn_name(fn: Callable[..., Any]) -> str:
    """``module:qualname`` of a task function (recorded in checkpoints)."""
    return f"{getattr(fn, '__module__', '?')}:{getattr(fn, '__qualname__', repr(fn))}"


@dataclass(frozen=True)
class Task:
    """One unit of a campaign.

    Attributes
    ----------
    id : str
        Stable, unique within the campaign, usable as a file name (letters, digits, ``._=+-``, at most
        200 characters); the checkpoint file is ``<id>.json``.
    fn : callable
        ``fn(config, seed) -> result``, module-level (picklable by reference) and pure.
    config : mapping
        JSON-able parameters of the task.
    seed : int or tuple of int
        See :func:`seed_sequence`.
    """

    id: str
    fn: TaskFn
    config: Mapping[str, Any]
    seed: Seed

    def __post_init__(self) -> None:
        if not isinstance(self.id, str) or not _ID.fullmatch(self.id):
            raise ConfigError(
                f"task id {self.id!r} is not usable: use 1-200 letters, digits or ._=+- "
                "(first a letter or digit)"
            )
        if not callable(self.fn):
            raise ConfigError(f"task {self.id}: fn must be callable, got {type(self.fn).__name__}")
        seed = self.seed
        if isinstance(seed, (list, tuple)):
            seed = tuple(seed)
            ok = len(seed) >= 1 and all(
                isinstance(s, (int, np.integer)) and not isinstance(s, bool) and s >= 0 for s in seed
            )
        else:
            ok = isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) and seed >= 0
        if not ok:
            raise ConfigError(
                f"task {self.id}: seed must be a non-negative int or a non-empty tuple of them, "
                f"got {self.seed!r}"
            )
        object.__setattr__(
            self, "seed", tuple(int(s) for s in seed) if isinstance(seed, tuple) else int(seed)
        )
        try:
            to_json(dict(self.config))
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"task {self.id}: config must be JSON-able ({exc})") from None

    def describe(self) -> str:
        """``config {...}, seed ...`` on one line."""
        seed = list(self.seed) if isinstance(self.seed, tuple) else self.seed
        return f"config {json.dumps(canonical(dict(self.config)))}, seed {json.dumps(seed)}"


@dataclass(frozen=True)
class TaskFailure:
    """A task that raised: what, and where to look.

    Attributes
    ----------
    task : Task
        The task that failed.
    error : str
        ``ExceptionType: message`` on one line.
    traceback : str
        The worker's traceback (empty when the worker itself was lost).
    worker : str
        Where it ran (Ray node id, or ``host:pid``).
    """

    task: Task
    error: str
    traceback: str = ""
    worker: str = ""

    def line(self) -> str:
        """One line naming the task, its config and seed, and the error."""
        return f"task {self.task.id} failed ({self.task.describe()}): {self.error}"


@dataclass(frozen=True)
class TaskProgress:
    """What a campaign's ``progress`` callback sees after each task (resumed ones first, in task order).

    Attributes
    ----------
    done, total : int
        Tasks finished (resumed and failed ones included) and all tasks.
    index : int
        Position of the task in the campaign's list.
    task : Task
    result : Any
        The result as JSON reads it back (None for a failure).
    failure : TaskFailure or None
    resumed : bool
        Loaded from its checkpoint rather than run.
    worker : str
        Where it ran (Ray node id, or ``host:pid``; empty when resumed).
    wall_time_s : float
        Time the function took on its worker [s] (0 when resumed).
    """

    done: int
    total: int
    index: int
    task: Task
    result: Any
    failure: TaskFailure | None
    resumed: bool
    worker: str = ""
    wall_time_s: float = 0.0


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def worker_name() -> str:
    """Where this process runs: the Ray node id inside a Ray worker, else ``host:pid``."""
    ray = sys.modules.get("ray")
    if ray is not None:
        try:
            if ray.is_initialized():
                return f"ray:{ray.get_runtime_context().get_node_id()}"
        except Exception:  # not inside a Ray worker after all
            pass
    return f"{socket.gethostname()}:{os.getpid()}"


def run_task(fn: TaskFn, config: Mapping[str, Any], seed: Seed) -> dict[str, Any]:
    """Run one task where it is sent; never raises for an error of the task itself.

    Returns
    -------
    dict
        ``{"ok": True, "result": <JSON text>, ...}`` or ``{"ok": False, "error": "Type: message",
        "traceback": ..., ...}``, with ``worker`` and ``wall_time_s`` in both.
    """
    t0 = time.perf_counter()
    try:
        text = to_json(fn(config, seed))
    except Exception as exc:
        return {
            "ok": False,
            "error": _one_line(exc),
            "traceback": traceback.format_exc(),
            "worker": worker_name(),
            "wall_time_s": time.perf_counter() - t0,
        }
    return {"ok": True, "result": text, "worker": worker_name(), "wall_time_s": time.perf_counter() - t0}


def check_tasks(tasks: Sequence[Task]) -> list[Task]:
    """``tasks`` as a list, refusing anything but :class:`Task` and duplicate ids."""
    out = list(tasks)
    seen: set[str] = set()
    for t in out:
        if not isinstance(t, Task):
            raise ConfigError(f"a campaign holds Task objects, got {type(t).__name__}")
        if t.id in seen:
            raise ConfigError(f"task id {t.id!r} appears twice; every task of a campaign needs its own id")
        seen.add(t.id)
    return out
