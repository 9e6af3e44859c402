"""A write the system refuses (a full disk, an I/O error) leaves the previous file as it was."""

from __future__ import annotations

import errno
import os

import pytest

from armtune._io import atomic_write_json, atomic_write_text
from armtune.errors import ResultsError

from ..helpers import FailingWrites


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EIO])
@pytest.mark.parametrize("after", [0, 7, 5000])
def test_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path, monkeypatch, code, after):
    path = tmp_path / "table.csv"
    atomic_write_text(path, "old,content\n1,2\n")
    faults = FailingWrites("table.csv", after=after, code=code).install(monkeypatch)
    with pytest.raises(ResultsError) as info:
        atomic_write_text(path, "new," * 3000)
    assert len(faults.failed) == 1 and faults.failed[0].startswith(".table.csv.")  # the temporary
    assert path.read_text() == "old,content\n1,2\n"
    assert os.listdir(tmp_path) == ["table.csv"]
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(
        f"cannot write {path}: {os.strerror(code)} ({errno.errorcode[code]})"
    )
    assert "intact" in msg and "--resume" in msg
    monkeypatch.undo()
    atomic_write_json(path, {"a": 1})  # the next write, once the disk has room, goes through
    assert path.read_text() == '{\n  "a": 1\n}\n'


def test_failing_sync_is_an_io_error_and_keeps_the_old_file(tmp_path, monkeypatch):
    path = tmp_path / "manifest.json"
    atomic_write_text(path, "{}\n")

    def broken(fd):
        raise OSError(errno.EIO, os.strerror(errno.EIO))

    monkeypatch.setattr(os, "fsync", broken)
    with pytest.raises(ResultsError, match=r"Input/output error \(EIO\)"):
        atomic_write_text(path, '{"status": "complete"}\n')
    assert path.read_text() == "{}\n" and os.listdir(tmp_path) == ["manifest.json"]


def test_unwritable_folder_is_one_line(tmp_path, monkeypatch):
    def denied(*args, **kwargs):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS))

    monkeypatch.setattr("tempfile.mkstemp", denied)
    with pytest.raises(ResultsError, match=r"cannot write .*x.json: Read-only file system \(EROFS\)"):
        atomic_write_text(tmp_path / "x.json", "{}")


def test_cli_turns_a_refused_file_into_one_line(tmp_path):
    """A command whose folder the system refuses (here, a folder inside /proc) says so in one line."""
    from typer.testing import CliRunner

    from armtune.cli import app

    res = CliRunner().invoke(app, ["demo", "--out", "/proc/armtune-refused"])
    assert res.exit_code == 2, res.output
    assert res.stderr.strip() == "error: /proc/armtune-refused: No such file or directory (ENOENT)"
    assert "Traceback" not in res.output
