"""``armtune robots``: the arms armtune knows, registered and from installed robot packages."""

from __future__ import annotations

from pathlib import Path

from armtune.cli.app import app, console, handle_errors


@app.command()
@handle_errors
def robots() -> None:
    """List the registered arms and those of installed robot packages (example-robot-data): joints,
    the suggested base and tip links, and the file to give as [robot] name."""
    from armtune.robot.zoo import catalogue, robots_dir

    rows = catalogue()
    width = max(len(r.name) for r in rows)
    for r in rows:
        if r.source == "registered":
            console.print(
                f'{r.name:<{width}}  {r.joints} joints  registered: [robot] name = "{r.name}"',
                highlight=False,
                soft_wrap=True,
                markup=False,
            )
    zoo = [r for r in rows if r.source != "registered"]
    if not zoo:
        console.print("example-robot-data is not installed: pip install example-robot-data for its arms")
        return
    folder = robots_dir()
    console.print(f"example-robot-data, in {folder}:", highlight=False, soft_wrap=True, markup=False)
    for r in zoo:
        chain = f"base {r.base_link or '(root)'}, tip {r.tip_link or '(end of the chain)'}"
        rel = Path(r.source).relative_to(folder)
        if r.status == "ok":
            line = f"{r.name:<{width}}  {r.joints} joints  {chain}  {rel}"
        else:
            line = f"{r.name:<{width}}  cannot be modelled: {r.status}"
        console.print(line, highlight=False, soft_wrap=True, markup=False)
