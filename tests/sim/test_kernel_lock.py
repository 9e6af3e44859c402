"""Two processes that need one kernel at once compile it once: the second waits, then loads it.

The test holds the kernel's compile lock while both processes start, and lets go once the kernel
reports both of them waiting for it (``/proc/locks``), so without the lock both would compile. Each
process counts its compiles and cache loads with Numba's own counters of the kernel's functions.
"""

from __future__ import annotations

import fcntl
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from armtune.robot.pinocchio import inverse_dynamics
from armtune.sim.kernel.loader import load_kernel

from ..helpers import random_arm

_LOAD_AND_CALL = """
import json
import numpy as np
from numba.core.dispatcher import Dispatcher
from armtune.sim.dynamics import pack_inertials, pack_structure
from armtune.sim.kernel.loader import load_kernel
from tests.helpers import random_arm

robot = random_arm(np.random.default_rng(7), n=2)
kernel = load_kernel(robot)
rng = np.random.default_rng(1)
q, qd, qdd = (rng.normal(size=(3, 2)) for _ in range(3))
M, h, tau = np.empty((3, 2, 2)), np.empty((3, 2)), np.empty((3, 2))
S, P, arm = pack_structure(robot), pack_inertials(robot), np.ascontiguousarray(robot.armature)
kernel.nominal_on_reference(q, qd, qdd, S, P, arm, M, h, tau)
own = [d for d in vars(kernel).values() if isinstance(d, Dispatcher)]
print(json.dumps({
    "compiled": sum(sum(d._cache_misses.values()) for d in own),
    "loaded": sum(sum(d._cache_hits.values()) for d in own),
    "tau": tau.tolist(),
}))
"""


def _waiters(lock: Path) -> int:
    """How many processes wait for ``lock``'s flock, from the kernel's table of locks."""
    inode = os.stat(lock).st_ino
    lines = Path("/proc/locks").read_text().splitlines()
    return sum("->" in line and "FLOCK" in line and f":{inode} " in line for line in lines)


@pytest.mark.skipif(not Path("/proc/locks").is_file(), reason="needs Linux's /proc/locks")
def test_second_process_loads_the_kernel_the_first_compiled(tmp_path, monkeypatch):
    cache = tmp_path / "kernels"
    monkeypatch.setenv("ARMTUNE_CACHE_DIR", str(cache))
    # loading writes the module and compiles nothing: its functions compile on their first call
    robot = random_arm(np.random.default_rng(7), n=2)
    name = load_kernel(robot).__name__
    lock = cache / f"{name}.lock"
    env = dict(os.environ, ARMTUNE_CACHE_DIR=str(cache), NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    root = Path(__file__).resolve().parents[2]
    with open(lock, "a+") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        procs = [
            subprocess.Popen(
                [sys.executable, "-c", _LOAD_AND_CALL], cwd=root, env=env, stdout=subprocess.PIPE, text=True
            )
            for _ in range(2)
        ]
        deadline = time.monotonic() + 300
        while _waiters(lock) < 2:
            assert all(p.poll() is None for p in procs), "a process ended before it reached the lock"
            assert time.monotonic() < deadline, "the processes never waited for the lock"
            time.sleep(0.1)
    runs = []
    for p in procs:
        out, _ = p.communicate(timeout=600)
        assert p.returncode == 0
        runs.append(json.loads(out))
    runs.sort(key=lambda r: r["compiled"])
    assert runs[0]["compiled"] == 0 and runs[0]["loaded"] >= 1
    assert runs[1]["compiled"] >= 1 and runs[1]["loaded"] == 0
    np.testing.assert_array_equal(runs[0]["tau"], runs[1]["tau"])
    rng = np.random.default_rng(1)
    q, qd, qdd = (rng.normal(size=(3, 2)) for _ in range(3))
    pinocchio = [inverse_dynamics(robot, *state) for state in zip(q, qd, qdd, strict=True)]
    np.testing.assert_allclose(runs[0]["tau"], pinocchio, rtol=1e-10, atol=1e-12)
    with open(lock) as again:
        fcntl.flock(again, fcntl.LOCK_EX | fcntl.LOCK_NB)
