"""The ray executor through a cluster started the way a user starts one: ``ray start --head`` in a
subprocess, joined with ``armtune run --executor ray --address``. Its tables match the local reference."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("ray")

from armtune.results.runner import read_manifest

from .helpers import run_command, tables


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _session(sid: int) -> list[int]:
    """Processes of session ``sid`` (everything ``ray start`` spawned)."""
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                if os.getsid(int(d)) == sid and Path(f"/proc/{d}/stat").read_text().split()[2] != "Z":
                    out.append(int(d))
            except (OSError, IndexError):
                pass
    return out


def _stop(proc: subprocess.Popen) -> None:
    """Stop this head and only it (``ray stop`` would stop every Ray process of the machine)."""
    for sig, wait in ((signal.SIGTERM, 3.0), (signal.SIGKILL, 15.0)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        deadline = time.monotonic() + wait
        while _session(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.2)
        if not _session(proc.pid):
            break
    proc.wait(timeout=30)


@pytest.fixture
def head(tmp_path):
    """``ray start --head`` on a free port with one CPU; yields ``127.0.0.1:port``; always stopped."""
    if not sys.platform.startswith("linux"):
        pytest.skip("process-session cleanup reads /proc")
    port = _free_port()
    log = tmp_path / "ray_start.log"
    with open(log, "w") as fh:
        proc = subprocess.Popen(
            [
                "ray",
                "start",
                "--head",
                f"--port={port}",
                "--num-cpus=1",
                "--node-ip-address=127.0.0.1",
                "--include-dashboard=false",
                "--object-store-memory=80000000",
                "--disable-usage-stats",
                "--block",
            ],
            stdout=fh,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
    try:
        deadline = time.monotonic() + 120
        while "Ray runtime started" not in log.read_text():
            assert proc.poll() is None, log.read_text()[-2000:]
            assert time.monotonic() < deadline, "ray start took over 120 s"
            time.sleep(0.2)
        yield f"127.0.0.1:{port}"
    finally:
        _stop(proc)
        assert not _session(proc.pid), "processes of the Ray head outlived it"


def test_ray_start_head_and_address(head, quick_toml, reference, tmp_path):
    out = tmp_path / "ray-start"
    cmd = run_command(quick_toml, out)
    res = subprocess.run(
        [*cmd, "--executor", "ray", "--address", head], capture_output=True, text=True, timeout=300
    )
    assert res.returncode == 0, res.stderr[-3000:]
    assert tables(out) == reference
    assert read_manifest(out)["executor"] == f"ray ({head})"


def test_address_for_local_is_one_line(tmp_path, quick_toml):
    cmd = [sys.executable, "-m", "armtune.cli", "run", str(quick_toml), "--out", str(tmp_path / "x"), "-q"]
    res = subprocess.run(
        [*cmd, "--executor", "local", "--address", "127.0.0.1:1"], capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [
        "error: an address is for the ray executor, not 'local'; pass --executor ray"
    ]


def test_unreachable_address_is_one_line(tmp_path, quick_toml):
    cmd = [sys.executable, "-m", "armtune.cli", "run", str(quick_toml), "--out", str(tmp_path / "x"), "-q"]
    port = _free_port()
    res = subprocess.run(
        [*cmd, "--executor", "ray", "--address", f"127.0.0.1:{port}"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [
        f"error: cannot reach the Ray cluster at 127.0.0.1:{port} (Connection refused); start one with "
        "'ray start --head --port=PORT' and pass --address HOST:PORT"
    ]
