"""One run per results folder: a live holder refuses a second run, a dead one's lock does not block."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time

import pytest

from armtune.errors import ResultsError
from armtune.results.lock import LOCK_NAME, FolderLock

HOLD = """
import sys, time
from armtune.results.lock import FolderLock
lock = FolderLock(sys.argv[1]).acquire()
print("held", flush=True)
time.sleep(120)
"""


def _holder(folder) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-c", HOLD, str(folder)], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "held"
    return proc


def test_live_holder_refuses_a_second_lock_with_one_line(tmp_path):
    proc = _holder(tmp_path)
    try:
        with pytest.raises(ResultsError) as info:
            FolderLock(tmp_path).acquire()
        msg = str(info.value)
        assert "\n" not in msg
        assert msg.startswith(
            f"{tmp_path} is in use by another armtune run (pid {proc.pid} on {socket.gethostname()}"
        )
        assert "choose another --out" in msg
    finally:
        proc.kill()
        proc.wait()


def test_lock_of_a_killed_run_does_not_block_and_is_named(tmp_path):
    proc = _holder(tmp_path)
    recorded = json.loads((tmp_path / LOCK_NAME).read_text())
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert (tmp_path / LOCK_NAME).is_file()  # left behind: kill -9 runs no clean-up
    with FolderLock(tmp_path) as lock:
        assert lock.stale is not None and lock.stale.pid == proc.pid
        assert lock.stale_note() == (
            f"took over the lock of an earlier run that is gone (pid {proc.pid} on {recorded['host']}, "
            f"started {recorded['started']})"
        )
        assert json.loads((tmp_path / LOCK_NAME).read_text())["pid"] == os.getpid()
    assert not (tmp_path / LOCK_NAME).exists()


def test_release_lets_the_next_run_in_and_a_fresh_lock_is_not_stale(tmp_path):
    with FolderLock(tmp_path / "new") as lock:
        assert lock.stale is None and lock.stale_note() == ""
        with pytest.raises(ResultsError, match="in use by another armtune run"):
            FolderLock(tmp_path / "new").acquire()  # one holder, even within a process
    again = FolderLock(tmp_path / "new").acquire()
    assert again.stale is None
    again.release()
    again.release()


def test_many_runs_racing_for_one_folder_get_one_lock(tmp_path):
    race = """
import sys, time
from armtune.errors import ResultsError
from armtune.results.lock import FolderLock
time.sleep(max(0.0, float(sys.argv[2]) - time.time()))
try:
    FolderLock(sys.argv[1]).acquire()
    print("won", flush=True)
    time.sleep(3)
except ResultsError:
    print("refused", flush=True)
"""
    start = time.time() + 3.0
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", race, str(tmp_path), str(start)], stdout=subprocess.PIPE, text=True
        )
        for _ in range(6)
    ]
    out = sorted(p.communicate(timeout=60)[0].strip() for p in procs)
    assert out == ["refused"] * 5 + ["won"]
