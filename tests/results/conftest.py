"""Scenario files of vendor arms (example-robot-data) for the results layer's tests."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.robot._vendor import ARMS

MOTIONS = {
    "ur5": '[motion]\nkind = "sinusoid"\nduration = 2.0\namplitude = 0.2\n'
    "frequency = [0.5, 0.5, 0.4, 0.6, 0.5, 0.7]\nphase = 0.3\n",
    "panda": '[motion]\nkind = "joint_via"\ntimes = [0.0, 1.0, 2.0]\nrelative = true\n'
    "points = [[0, 0, 0, 0, 0, 0, 0], [0.2, -0.1, 0.1, 0.2, 0.1, -0.1, 0.3], [0, 0, 0, 0, 0, 0, 0]]\n",
}


def vendor_file(folder: Path, arm: str, tuning: str = "", extra: str = "") -> Path:
    """A scenario file for a vendor arm: its URDF, a motion of its own, no disturbance, a ``[tuning]``."""
    spec = ARMS[arm]
    text = (
        f'experiment = "table4-v2"\n\n[robot]\nname = "{spec.file}"\ntip_link = "{spec.tip_link}"\n'
        f'ready = {list(spec.ready)}\n\n{MOTIONS[arm]}\n[disturbance]\npreset = "none"\n\n'
        f"[optimizer]\npopulation = 4\n\n{extra}[tuning]\n{tuning}"
    )
    path = folder / f"{arm}.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="session")
def table4_v2_folder(tmp_path_factory):
    """A table4-v2 results folder (xArm6, the realistic loop, the 10 s paper circle) at a tiny budget."""
    from armtune.experiments.registry import shipped_config
    from armtune.results.runner import run_config

    cfg = shipped_config("table4-v2").override(
        {
            "optimizer": {"population": 4, "iterations": 1},
            "landscape": {"kp_points": 2, "kd_points": 2, "region_points": 5},
            "robustness": {"seeds": 0},
            "paper_plant": {"enabled": False},
            "output": {"figures": False},
        }
    )
    out = tmp_path_factory.mktemp("table4v2") / "out"
    run_config(cfg, out)
    return out
