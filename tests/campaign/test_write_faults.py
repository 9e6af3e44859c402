"""A full disk or an I/O error in the middle of a campaign: one line and exit 2, the checkpoints written
before it intact, and a resume that ends in the tables of an uninterrupted run, byte for byte."""

from __future__ import annotations

import errno
import json

import pytest
from typer.testing import CliRunner

from armtune.campaign import TaskCheckpoints
from armtune.cli import app

from ..helpers import FailingWrites
from .helpers import N_TASKS, tables

runner = CliRunner()


@pytest.mark.parametrize(
    ("match", "skip", "code"),
    [
        ("__run", 9, errno.ENOSPC),  # the 10th task checkpoint, part-written
        ("table1.csv", 0, errno.EIO),  # the table, after every run is checkpointed
    ],
    ids=["checkpoint ENOSPC", "table EIO"],
)
def test_failed_write_is_one_line_and_the_run_resumes_to_the_same_tables(
    quick_toml, reference, tmp_path, monkeypatch, match, skip, code
):
    out = tmp_path / "out"
    faults = FailingWrites(match, skip=skip, after=40, code=code).install(monkeypatch)
    res = runner.invoke(app, ["run", str(quick_toml), "--out", str(out), "-q", "--no-report"])
    monkeypatch.undo()
    assert len(faults.failed) == 1, faults.failed
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output and res.stdout == ""
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: cannot write "), res.stderr
    assert f"({errno.errorcode[code]})" in lines[0] and "--resume" in lines[0]
    ck = out / "checkpoint" / "tasks"
    saved = sorted(p for p in ck.glob("*.json"))
    assert not list(ck.glob(".*.tmp")) and not list(out.glob(".*.tmp"))
    for p in saved:  # every checkpoint on disk is whole and valid
        assert json.loads(p.read_text())["sha256"]
    assert len(saved) == (skip if match != "table1.csv" else N_TASKS)
    assert json.loads((out / "manifest.json").read_text())["status"] == "failed"
    again = runner.invoke(app, ["run", str(quick_toml), "--out", str(out), "-q", "--no-report", "--resume"])
    assert again.exit_code == 0, again.output
    assert tables(out) == reference
    assert len(list(TaskCheckpoints(ck).folder.glob("*.json"))) == N_TASKS


def test_damaged_checkpoint_stops_the_resume_with_one_line(quick_toml, tmp_path, monkeypatch):
    out = tmp_path / "out"
    FailingWrites("__run", skip=5, code=errno.ENOSPC).install(monkeypatch)
    assert runner.invoke(app, ["run", str(quick_toml), "--out", str(out), "-q"]).exit_code == 2
    monkeypatch.undo()
    victim = sorted((out / "checkpoint" / "tasks").glob("*.json"))[2]
    data = json.loads(victim.read_text())
    data["result"]["f"] = data["result"]["f"] * (1 + 1e-12)
    victim.write_text(json.dumps(data, separators=(",", ":")))
    res = runner.invoke(app, ["run", str(quick_toml), "--out", str(out), "-q", "--resume"])
    assert res.exit_code == 2, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in res.output
    assert lines[0] == (
        f"error: task checkpoint {victim} does not match its checksum (edited or damaged since it was "
        f"written); delete it to run the task again (or {victim.parent} to run every task again)"
    )
