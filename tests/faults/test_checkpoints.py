"""A damaged task checkpoint (truncated, a field removed, a number changed, another task's) is refused
by name: never run again silently, never trusted."""

from __future__ import annotations

import json

import numpy as np
import pytest

from armtune.campaign import LocalExecutor, Task, TaskCheckpoints
from armtune.errors import ResultsError

from ..campaign.helpers import draws


def _tasks(n: int = 3) -> list[Task]:
    return [Task(f"draw-{k}", draws, {"n": 5 + k}, (3, k)) for k in range(n)]


@pytest.fixture
def folder(tmp_path):
    with LocalExecutor() as ex:
        ex.map(_tasks(), checkpoint_dir=tmp_path / "ck")
    return tmp_path / "ck"


def _resume(folder):
    with LocalExecutor() as ex:
        return ex.map(_tasks(), checkpoint_dir=folder, resume=True)


def _one_line(exc: pytest.ExceptionInfo, path) -> str:
    msg = str(exc.value)
    assert "\n" not in msg and str(path) in msg and "delete it" in msg
    return msg


def test_intact_checkpoints_resume_without_running(folder, monkeypatch):
    def never(*args):
        raise AssertionError("a checkpointed task ran again")

    monkeypatch.setattr(LocalExecutor, "_start", never)
    out = _resume(folder)
    assert [r["n"] for r in out] == [5, 6, 7]
    data = json.loads((folder / "draw-1.json").read_text())
    assert data["format"] == "armtune-task-checkpoint-2" and len(data["sha256"]) == 64


@pytest.mark.parametrize("keep", [0.0, 0.1, 0.5, 0.9, 0.99])
def test_truncated_checkpoint_is_named(folder, keep):
    path = folder / "draw-1.json"
    text = path.read_text()
    path.write_text(text[: int(keep * len(text))])
    with pytest.raises(ResultsError, match="cannot read task checkpoint") as info:
        _resume(folder)
    _one_line(info, path)


@pytest.mark.parametrize("field", ["format", "id", "fn", "config", "seed", "result", "sha256"])
def test_checkpoint_with_a_field_removed_is_named(folder, field):
    path = folder / "draw-2.json"
    data = json.loads(path.read_text())
    del data[field]
    path.write_text(json.dumps(data))
    with pytest.raises(ResultsError) as info:
        _resume(folder)
    msg = _one_line(info, path)
    assert field in msg or "checksum" in msg


@pytest.mark.parametrize(
    "edit",
    [
        lambda d: d["result"].update(mean=d["result"]["mean"] + 1e-12),
        lambda d: d["result"]["head"].__setitem__(0, np.nextafter(d["result"]["head"][0], 9.0)),
        lambda d: d["result"].update(n=d["result"]["n"] + 1),
        lambda d: d.update(wall_time_s=0.0),
    ],
    ids=["mean", "one draw by one ulp", "count", "wall time"],
)
def test_checkpoint_with_a_number_changed_is_refused(folder, edit):
    path = folder / "draw-0.json"
    data = json.loads(path.read_text())
    edit(data)
    path.write_text(json.dumps(data, separators=(",", ":")))
    with pytest.raises(ResultsError, match="does not match its checksum") as info:
        _resume(folder)
    _one_line(info, path)


def test_another_tasks_checkpoint_with_a_valid_checksum_is_refused(tmp_path):
    """A consistent file of another task (its config or seed) says which and is not reused."""
    store = TaskCheckpoints(tmp_path)
    other = Task("draw-0", draws, {"n": 9}, (3, 0))
    store.save(other, json.dumps({"mean": 0.5, "head": [], "n": 9}, separators=(",", ":")))
    with pytest.raises(ResultsError, match=r"written by another task \(config differ") as info:
        store.load(_tasks(1)[0])
    assert "\n" not in str(info.value)


def test_checkpoint_of_an_older_format_is_named(folder):
    path = folder / "draw-0.json"
    data = json.loads(path.read_text())
    data["format"] = "armtune-task-checkpoint-1"
    path.write_text(json.dumps(data))
    with pytest.raises(ResultsError, match="has format 'armtune-task-checkpoint-1'") as info:
        _resume(folder)
    _one_line(info, path)
