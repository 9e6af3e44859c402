"""``armtune animate RESULTS_DIR``: the arm of a recorded run, moving, from a results folder.

A Table 4 results folder holds the recorded joint angles of its three controllers in ``series.npz``
(``t``, ``q_ref``, ``PD_q``, ``fuzzy_PD_q``, ``DBO_fuzzy_PD_q``) and the resolved ``config.toml``; the
robot is rebuilt from that config's ``[robot]`` section by the scenario's own code
(:meth:`~armtune.sim.scenario.ScenarioConfig.build_models`), so the animation shows the arm that was
simulated.
"""

from __future__ import annotations

import zipfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from armtune.errors import ResultsError
from armtune.plotting.animation import link_meshes, run_animation

__all__ = ["animate_results", "link_meshes", "run_animation"]


def _series_key(run: str) -> str:
    return run.replace("-", "_") + "_q"


def animate_results(
    results_dir: str | Path,
    *,
    run: str = "DBO-fuzzy-PD",
    out: str | Path | None = None,
    fps: float = 15.0,
    stride: int | None = None,
    size: int | Sequence[int] = 480,
) -> Path:
    """Write an animation of one recorded run of a results folder (and its 3D view, ``view3d.json``).

    Parameters
    ----------
    results_dir : str or Path
        A Table 4 results folder (``series.npz`` and ``config.toml``).
    run : str
        Which controller's run: ``"PD"``, ``"fuzzy-PD"`` or ``"DBO-fuzzy-PD"``.
    out : str or Path, optional
        ``.gif`` or ``.mp4``; default ``results_dir / "animation.gif"``.
    fps : float
        Frames per second.
    stride : int, optional
        Samples per frame; default real-time playback at ``fps``.
    size : int or (int, int)
        Frame size [px].

    Returns
    -------
    Path
        The animation written.
    """
    from armtune.experiments.registry import load_config
    from armtune.sim.scenario import ScenarioConfig

    folder = Path(results_dir)
    if not folder.is_dir():
        raise ResultsError(
            f"results folder {str(folder)!r} does not exist; give the folder a table4 run wrote"
        )
    series, config = folder / "series.npz", folder / "config.toml"
    for need in (series, config):
        if not need.is_file():
            raise ResultsError(
                f"{str(folder)!r} has no {need.name}: `armtune animate` needs a table4 results folder "
                "(series.npz with the recorded joint angles, config.toml)"
            )
    cfg = load_config(config)
    if not isinstance(cfg, ScenarioConfig):
        raise ResultsError(f"{config}: experiment {cfg.experiment!r} has no robot; animate a table4 folder")
    try:
        with np.load(series) as data:
            arrays = {k: data[k] for k in data.files}
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise ResultsError(f"{series} could not be read: {exc}") from None
    key = _series_key(run)
    runs = sorted(k[:-2].replace("_", "-") for k in arrays if k.endswith("_q") and k != "q_ref")
    if key not in arrays:
        raise ResultsError(f"{series} has no run {run!r}; runs recorded: {', '.join(runs) or 'none'}")
    if "t" not in arrays or "q_ref" not in arrays:
        raise ResultsError(f"{series} lacks the arrays t and q_ref")
    nominal, _ = cfg.build_models()
    target = Path(out) if out is not None else folder / "animation.gif"
    return run_animation(
        cfg.robot.name,
        nominal,
        arrays["t"],
        arrays[key],
        arrays["q_ref"],
        target,
        fps=fps,
        stride=stride,
        size=size,
        title=f"{run} (ghost: desired)",
    )
