"""The generic dynamics compile when a no-runtime kernel function is the first to call them.

A Numba function that does not set ``_nrt`` itself inherits the flag of the compilation that first
calls it. The generic recursive algorithms allocate their temporaries, so compiled first from one of
the kernel's ``_nrt=False`` functions (the friction solver, the plant step) they would not type.
Whether that happens depends on what is already compiled or cached, so each check runs in a fresh
interpreter whose Numba cache folder and kernel cache folder are empty.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from armtune.control import ComputedTorquePD
from armtune.robot import xarm6
from armtune.sim import dynamics as generic
from armtune.sim import simulate
from armtune.sim.dynamics import pack_inertials, pack_structure

from ..helpers import short_via_motion

_NO_RUNTIME_CALLER = """
import json, sys
import numpy as np
from numba import njit
from armtune.robot import xarm6
from armtune.sim.dynamics import bias, cholesky_solve, mass_matrix, pack_inertials, pack_structure

@njit(_nrt=False)
def forward(q, v, S, P, arm, W, M, h, x):
    mass_matrix(q, S, P, arm, M)
    bias(q, v, S, P, arm, W, h)
    return cholesky_solve(M, h, x)

robot = xarm6(armature=0.05)
q, v, W = (np.array(json.loads(a)) for a in sys.argv[1:4])
S, P, arm = pack_structure(robot), pack_inertials(robot), np.ascontiguousarray(robot.armature)
M, h, x = np.zeros((6, 6)), np.zeros(6), np.zeros(6)
assert forward(q, v, S, P, arm, W, M, h, x)
print(json.dumps(x.tolist()))
"""

_GENERIC_SIMULATION = """
import json
import numpy as np
from armtune.control import ComputedTorquePD
from armtune.robot import xarm6
from armtune.sim import simulate
from tests.helpers import short_via_motion

arm = xarm6()
res = simulate(arm, short_via_motion(arm), [ComputedTorquePD()], dynamics="generic")
print(json.dumps({"status": list(res.status), "q": res.q.tolist()}))
"""


def _fresh_python(tmp_path, code: str, *args: str) -> str:
    env = dict(os.environ)
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "numba")
    env["ARMTUNE_CACHE_DIR"] = str(tmp_path / "kernels")
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    env["PYTHONPATH"] = os.pathsep.join(p for p in (env.get("PYTHONPATH"), root) if p)
    proc = subprocess.run(
        [sys.executable, "-c", code, *args], env=env, cwd=root, capture_output=True, text=True, timeout=900
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout.strip().splitlines()[-1]


def test_generic_dynamics_compile_first_from_a_no_runtime_caller(tmp_path):
    rng = np.random.default_rng(5)
    q, v = rng.uniform(-2.0, 2.0, 6), rng.uniform(-1.5, 1.5, 6)
    W = np.array([3.0, -2.0, 5.0, 0.1, -0.2, 0.05])
    out = _fresh_python(tmp_path, _NO_RUNTIME_CALLER, *(json.dumps(a.tolist()) for a in (q, v, W)))
    robot = xarm6(armature=0.05)
    S, P, arm = pack_structure(robot), pack_inertials(robot), np.ascontiguousarray(robot.armature)
    M, h = np.zeros((6, 6)), np.zeros(6)
    generic.mass_matrix(q, S, P, arm, M)
    generic.bias(q, v, S, P, arm, W, h)
    expected = np.linalg.solve(M, h)
    scale = np.abs(expected).max()
    np.testing.assert_allclose(np.array(json.loads(out)), expected, rtol=1e-12, atol=1e-12 * scale)
    assert scale > 1.0


@pytest.mark.slow
def test_generic_kernel_compiles_first_in_a_fresh_process(tmp_path):
    arm = xarm6()
    motion = short_via_motion(arm)
    out = json.loads(_fresh_python(tmp_path, _GENERIC_SIMULATION))
    assert out["status"] == ["ok"]
    res = simulate(arm, motion, [ComputedTorquePD()])
    q = np.array(out["q"])
    assert np.max(np.abs(q - res.q)) < 1e-12
    assert np.max(np.abs(q[0, -1] - q[0, 0])) > 0.01
