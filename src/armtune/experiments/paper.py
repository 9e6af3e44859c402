"""Whether a run is on the paper's scenario, where its tables print the paper's numbers beside ours.

The paper's Table 4 and figures are of one arm (the xArm6), one motion (its circle through IK) and
one disturbance draw: those of the shipped ``table4`` config, which the shipped ``table4-v2``,
``ilc`` and (at the full budget) ``montecarlo`` configs share. A run compares with the paper only
when its ``[robot]``, ``[motion]`` and ``[disturbance]`` sections equal those, key for key; on any
other arm, motion or disturbance (a URDF of the user's, seven joints, a Cartesian figure eight, a
different disturbance draw) the tables, summaries, figures and report speak of that run only.
"""

from __future__ import annotations

import functools
import json
from importlib import resources
from pathlib import Path
from typing import Any

from armtune.config_files import read_toml, validate
from armtune.sim.scenario import ScenarioConfig

#: The config sections that make a scenario the paper's.
SCENARIO_SECTIONS = ("robot", "motion", "disturbance")


@functools.cache
def _paper_sections() -> tuple[str, ...]:
    """The shipped ``table4`` config's scenario sections, validated, as canonical JSON."""
    shipped = resources.files("armtune") / "experiments" / "configs" / "table4.toml"
    with resources.as_file(shipped) as path:
        source = "table4.toml (shipped)"
        data = read_toml(Path(path), source)
        cfg = validate(ScenarioConfig, {k: data[k] for k in SCENARIO_SECTIONS}, source, Path(path).parent)
    return tuple(_canonical(getattr(cfg, k)) for k in SCENARIO_SECTIONS)


def _canonical(section: Any) -> str:
    return json.dumps(section.model_dump(mode="json"), sort_keys=True)


def is_paper_scenario(cfg: Any) -> bool:
    """Whether ``cfg`` (an experiment config with scenario sections) runs the paper's scenario.

    ``True`` when its :data:`SCENARIO_SECTIONS` equal those of the shipped ``table4`` config;
    ``False`` for a config without them.
    """
    if not all(hasattr(cfg, s) for s in SCENARIO_SECTIONS):
        return False
    return tuple(_canonical(getattr(cfg, s)) for s in SCENARIO_SECTIONS) == _paper_sections()


def scenario_words(cfg: Any, n_joints: int) -> str:
    """``'7 joints, a sinusoid per joint'``: the arm's joint count and the kind of motion run."""
    motion = getattr(cfg, "motion", None)
    what = (motion.title or motion.kind) if motion is not None else "its motion"
    return f"{n_joints} joints, {what}"
