"""``armtune stability``: the linearised loop's margins and stability region."""

from __future__ import annotations

import typer

from armtune.cli.app import app, console, handle_errors


@app.command()
@handle_errors
def stability(
    source: str = typer.Argument(..., help="An experiment TOML file or a results folder (its config.toml)."),
    out: str = typer.Option(
        "", "--out", help="Where to write (default: the results folder, else results/stability)."
    ),
    kp: float = typer.Option(-1.0, "--kp", help="Kp to analyse (default: the config's [controller] kp)."),
    kd: float = typer.Option(-1.0, "--kd", help="Kd to analyse (default: the config's [controller] kd)."),
    points: int = typer.Option(81, "--points", help="Grid points per axis of the (Kp, Kd) region."),
) -> None:
    """The stability picture of a scenario: each joint's loop linearised about the motion (its sensing,
    delay and lag), the (Kp, Kd) region over the tuner's box and the margins at the gains."""
    from pathlib import Path

    import numpy as np

    from armtune.analysis.stability import LoopParameters, analyse, linearise, stability_region
    from armtune.control import ComputedTorquePD
    from armtune.errors import ConfigError
    from armtune.experiments.registry import load_config
    from armtune.plotting.stability import plot_landscape, plot_margins
    from armtune.sim.scenario import ScenarioConfig
    from armtune.tuning.cost_landscape import Landscape

    src = Path(source)
    folder = src if src.is_dir() else None
    cfg = load_config(src / "config.toml" if folder is not None else src)
    if not isinstance(cfg, ScenarioConfig):
        raise ConfigError(f"{source}: a {cfg.experiment} config has no scenario to analyse")
    if points < 5 or points > 401:
        raise ConfigError(f"--points = {points}: must be 5 to 401")
    section = getattr(cfg, "controller", None)
    base = section.build() if section is not None and hasattr(section, "build") else ComputedTorquePD()
    n0 = base.gains(1)
    gains = (float(n0[0][0]) if kp < 0 else kp, float(n0[1][0]) if kd < 0 else kd)
    ctrl = base.with_gains(*gains)
    o = getattr(cfg, "optimizer", None)
    box = (tuple(o.kp_bounds), tuple(o.kd_bounds)) if o is not None else ((0.0, 200.0), (0.0, 200.0))
    target = Path(out) if out else (folder if folder is not None else Path("results/stability"))
    target.mkdir(parents=True, exist_ok=True)
    with console.status("building the scenario and linearising the loops..."):
        scenario = cfg.build()
        loop = LoopParameters.from_sensing(scenario.options.sensing, scenario.dt)
        lin = linearise(scenario.plants[0], scenario.reference, ctrl, nominal=scenario.nominal)
        axes = (np.linspace(*box[0], points), np.linspace(*box[1], points))
        region = stability_region(lin, loop, *axes)
        report = analyse(lin, loop)
    radius = Landscape(
        kp=axes[0],
        kd=axes[1],
        cost=region.max_radius,
        status=np.full(region.max_radius.shape, "ok"),
        metric="worst spectral radius",
        controller=type(ctrl).__name__,
        units=("1/s^2", "1/s"),
    )
    fig_region = plot_landscape(
        radius,
        target / "stability_region.png",
        tuned=gains,
        box=box,
        region=region,
        log=False,
        title=f"Worst closed-loop spectral radius over (Kp, Kd)\n{loop.describe()}",
    )
    fig_margins = plot_margins(
        report, target / "stability_margins.png", title=f"Margins at Kp = {gains[0]:g}, Kd = {gains[1]:g}"
    )
    region.to_frame().to_csv(target / "stability_region.csv", index=False)
    report.to_frame().to_csv(target / "stability_margins.csv", index=False)
    limits = region.limits("kd")
    st = region.stable
    kp_max = float(axes[0][np.nonzero(st.any(axis=1))[0][-1]]) if st.any() else float("nan")
    console.print(
        f"{loop.describe()}: stable at Kp = {gains[0]:g}, Kd = {gains[1]:g}: {report.stable}; smallest phase "
        f"margin {np.nanmin(report.phase_margin):.3g} deg, gain margin {np.nanmin(report.gain_margin):.3g}; "
        f"highest stable Kd {np.nanmax(limits[:, 1]):.4g} 1/s, highest stable Kp on the grid "
        f"{kp_max:.4g} 1/s^2",
        highlight=False,
        soft_wrap=True,
    )
    console.print(f"figures: {fig_region}, {fig_margins}", highlight=False, soft_wrap=True)
