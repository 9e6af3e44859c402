"""The optimize and bench-optimizers commands: one-cell and whole Table 1 runs through the runner."""

from __future__ import annotations

import csv
import json

from typer.testing import CliRunner

from armtune.cli import app

runner = CliRunner()

ONE_CELL = """experiment = "table1"

[benchmark]
runs = 2
evals = 600
seed = 1
algorithms = ["gwo"]
problems = ["three-bar-truss"]
handling = ["deb"]
"""


def _files(folder) -> dict[str, bytes | None]:
    """Every file but the checkpoint: the bytes of each table and JSON file; figures (matplotlib's
    SVGs carry random ids), the manifest (times, command) and config.toml (its header names the
    folder) by name only."""
    return {
        str(p.relative_to(folder)): None
        if p.suffix in (".png", ".svg") or p.name in ("manifest.json", "config.toml")
        else p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and "checkpoint" not in p.relative_to(folder).parts
    }


def test_optimize_is_a_one_cell_table1_run(tmp_path):
    opt, run = tmp_path / "opt", tmp_path / "run"
    args = ["--runs", "2", "--evals", "600", "--seed", "1", "--out", str(opt), "--no-report", "-q"]
    r = runner.invoke(app, ["optimize", "--problem", "three-bar-truss", "--algorithm", "gwo", *args])
    assert r.exit_code == 0, r.output
    (tmp_path / "cell.toml").write_text(ONE_CELL)
    r = runner.invoke(app, ["run", str(tmp_path / "cell.toml"), "--out", str(run), "--no-report", "-q"])
    assert r.exit_code == 0, r.output
    files = _files(opt)
    tables = {
        "table1.csv",
        "runs.csv",
        "table1.md",
        "tests.json",
        "summary.md",
        "summary.json",
        "config.json",
    }
    assert tables <= {k for k, v in files.items() if v is not None}
    assert {"manifest.json", "config.toml", "fig5_convergence_deb.png"} <= set(files)
    assert files == _files(run)
    a, b = (json.loads((f / "manifest.json").read_text()) for f in (opt, run))
    assert (a["experiment"], a["status"], a["seeds"]) == ("table1", "complete", {"seed": 1})
    assert a["files"] == b["files"] and a["budget"] == b["budget"] == "custom"
    rows = list(csv.DictReader((opt / "table1.csv").open()))
    assert [(r["handling"], r["problem"], r["algorithm"]) for r in rows] == [
        ("deb", "three-bar-truss", "gwo")
    ]
    assert 263.8958 < float(rows[0]["best"]) < 264.5  # the known optimum 263.8958434 from above
    assert len((opt / "runs.csv").read_text().splitlines()) == 3


def test_bad_input_is_one_line_and_exit_2(tmp_path):
    for args in (
        ["optimize", "--problem", "welded-beam", "--out", str(tmp_path / "x")],
        ["optimize", "--algorithm", "woa", "--out", str(tmp_path / "x")],
        ["optimize", "--handling", "lagrange", "--out", str(tmp_path / "x")],
        ["optimize", "--runs", "0", "--out", str(tmp_path / "x")],
        ["optimize", "--algorithm", "dbo", "--pop-size", "3", "--out", str(tmp_path / "x")],
        ["bench-optimizers", "--runs", "0", "--out", str(tmp_path / "y")],
    ):
        r = runner.invoke(app, args)
        assert r.exit_code == 2, (args, r.output)
        assert "error:" in r.output and "Traceback" not in r.output
        assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()


def test_bench_optimizers_is_run_of_the_shipped_table1_and_resumes(tmp_path):
    out = tmp_path / "t"
    args = ["bench-optimizers", "--quick", "--runs", "2", "--evals", "600", "--out", str(out), "--no-report"]
    args += [
        "--algorithms",
        "idbo,gwo,pso",
        "--problems",
        "three-bar-truss,pressure-vessel",
        "-q",
        "--workers",
        "1",
    ]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    assert (out / "fig5_convergence_deb.png").exists() and (out / "fig3_initial_population.png").exists()
    md = (out / "table1.md").read_text()
    assert "753.5014127" in md and "| pso |" in md and "| dbo |" not in md
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["experiment"] == "table1" and manifest["budget"] == "custom"
    first = (out / "table1.csv").read_bytes()
    r = runner.invoke(app, args)
    assert r.exit_code == 2 and "--resume" in r.output
    r = runner.invoke(app, [*args, "--resume"])
    assert r.exit_code == 0, r.output
    assert (out / "table1.csv").read_bytes() == first
