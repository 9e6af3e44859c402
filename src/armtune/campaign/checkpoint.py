"""Task checkpoints: one JSON file per finished task, ``<dir>/<task id>.json``, written atomically.

The driver writes them as results arrive (workers need no shared file system). A file records the
task's function, config and seed beside its result, so a resumed campaign only reuses a checkpoint
made by the same task, and ends with the SHA-256 of everything before it, so a file truncated, edited or
damaged on disk is refused by name instead of trusted. A task that raised leaves
``<task id>.error.json`` (error and traceback) instead; it is run again on resume.

:func:`claim_folder` guards a campaign's checkpoint folder: the settings a campaign was started with
are written beside its tasks, and a later run resumes only under the same settings.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from armtune._io import atomic_write_text as atomic_write
from armtune.campaign.task import Task, TaskFailure, canonical, fn_name, to_json
from armtune.errors import ConfigError, ResultsError

FORMAT = "armtune-task-checkpoint-2"


def _sha256(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


class TaskCheckpoints:
    """The checkpoint folder of a campaign.

    Parameters
    ----------
    folder : str or Path
        Created if missing.
    """

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)

    def path(self, task: Task) -> Path:
        return self.folder / f"{task.id}.json"

    def error_path(self, task: Task) -> Path:
        return self.folder / f"{task.id}.error.json"

    def _header(self, task: Task) -> dict[str, Any]:
        seed = list(task.seed) if isinstance(task.seed, tuple) else task.seed
        return {
            "format": FORMAT,
            "id": task.id,
            "fn": fn_name(task.fn),
            "config": dict(task.config),
            "seed": seed,
        }

    def save(self, task: Task, result_json: str, worker: str = "", wall_time_s: float = 0.0) -> None:
        """Record a finished task; ``result_json`` is the result's JSON text (see :func:`run_task`)."""
        head = to_json({**self._header(task), "worker": worker, "wall_time_s": wall_time_s})
        body = head[:-1] + ',"result":' + result_json + "}"
        atomic_write(self.path(task), body[:-1] + f',"sha256":"{_sha256(body)}"}}\n')
        self.error_path(task).unlink(missing_ok=True)

    def save_failure(self, failure: TaskFailure) -> None:
        """Record a task that raised (kept for reading; a resume runs the task again)."""
        body = {
            **self._header(failure.task),
            "worker": failure.worker,
            "error": failure.error,
            "traceback": failure.traceback,
        }
        atomic_write(self.error_path(failure.task), to_json(body) + "\n")

    def load(self, task: Task) -> tuple[bool, Any]:
        """``(True, result)`` if ``task`` has a checkpoint, else ``(False, None)``.

        Raises
        ------
        ResultsError
            For an unreadable file, one whose checksum does not match its content (truncated, edited,
            damaged), one of another format, or one another task (function, config or seed) wrote.
        """
        path = self.path(task)
        if not path.is_file():
            return False, None
        again = f"delete it to run the task again (or {self.folder} to run every task again)"
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
            if not isinstance(data, dict):
                raise TypeError(f"a JSON {type(data).__name__}, not an object")
            if data.get("format") != FORMAT:
                raise ResultsError(
                    f"task checkpoint {path} has format {data.get('format')!r}, not {FORMAT!r} (another "
                    f"armtune wrote it); {again}"
                )
            stored = data.pop("sha256", None)
            if not isinstance(stored, str):
                raise KeyError("sha256")
            if stored != _sha256(to_json(data)):
                raise ResultsError(
                    f"task checkpoint {path} does not match its checksum (edited or damaged since it was "
                    f"written); {again}"
                )
            head = {k: data[k] for k in ("format", "id", "fn", "config", "seed")}
            result = data["result"]
        except (OSError, ValueError, KeyError, TypeError) as exc:
            if isinstance(exc, ResultsError):
                raise
            why = f"no field {exc}" if isinstance(exc, KeyError) else str(exc)
            raise ResultsError(f"cannot read task checkpoint {path}: {why}; {again}") from None
        want = canonical(self._header(task))
        diff = [k for k in want if head.get(k) != want[k]]
        if diff:
            raise ResultsError(
                f"task checkpoint {path} was written by another task ({', '.join(diff)} differ: "
                f"{json.dumps({k: head.get(k) for k in diff})}); resume with the same campaign or delete "
                f"{self.folder}"
            )
        return True, result

    def clear(self) -> int:
        """Delete every task checkpoint (and error record) in the folder; returns how many files."""
        n = 0
        for f in self.folder.glob("*.json"):
            f.unlink()
            n += 1
        return n


def claim_folder(ckpt: Path, identity: dict[str, Any], *, resume: bool, overwrite: bool, what: str) -> None:
    """Make ``ckpt`` the checkpoint folder of the campaign with settings ``identity`` (JSON data).

    A new folder gets ``config.json`` with ``identity``. A folder that already holds one is resumed
    when ``resume`` and the settings are the same; with ``overwrite`` its JSON files and its task
    checkpoints (``ckpt/tasks``) are discarded first.

    Parameters
    ----------
    ckpt : Path
        The checkpoint folder (created).
    identity : dict
        The settings the results depend on.
    resume, overwrite : bool
        What to do with a folder that holds a checkpoint already.
    what : str
        The campaign in words, for the message (``"a Table 1"``).

    Raises
    ------
    ConfigError
        A checkpoint with other settings on resume, or one neither resumed nor overwritten.
    ResultsError
        An unreadable ``config.json``.
    """
    ckpt.mkdir(parents=True, exist_ok=True)
    cfg_file = ckpt / "config.json"
    if cfg_file.exists():
        if resume:
            try:
                old = json.loads(cfg_file.read_text())
            except (OSError, json.JSONDecodeError) as exc:
                raise ResultsError(f"cannot read checkpoint configuration {cfg_file}: {exc}") from None
            if old != identity:
                diff = sorted(k for k in set(old) | set(identity) if old.get(k) != identity.get(k))
                raise ConfigError(
                    f"the checkpoint in {ckpt} was made with other settings ({', '.join(diff)}); resume with "
                    "the same settings, or start afresh with overwrite"
                )
        elif overwrite:
            for f in ckpt.glob("*.json"):
                f.unlink()
            TaskCheckpoints(ckpt / "tasks").clear()
        else:
            raise ConfigError(
                f"{ckpt.parent} already holds {what} checkpoint; pass resume to continue it or overwrite to "
                "discard it"
            )
    atomic_write(cfg_file, json.dumps(identity, indent=1))
