#!/usr/bin/env python3
"""Rewrite the paper-vs-ours tables of the docs' results page and the README's headline table.

Usage::

    python scripts/update_readme.py RESULTS_QUICK [RESULTS_FULL] [--quick RESULTS_QUICK ...]
        [--standard RESULTS_STANDARD ...] [--readme README.md] [--page docs/results.md] [--check]

Each folder is a finished ``armtune reproduce`` (quick), ``armtune reproduce --budget standard`` or
``armtune reproduce --full`` run; ``--standard`` may be given once per standard folder (the tuner
comparison, the ablation and the Monte-Carlo each run into their own), and ``--quick`` once per further
quick folder (one that ran some experiments only). The script
reads its ``summary.json`` (the same cells as its ``summary.md``) and ``manifest.json`` (wall time,
commit, machine, whether the kernel cache was empty), replaces everything between the marker comments
``<!-- results:begin -->`` and ``<!-- results:end -->`` of the results page with every headline table
of every folder, and everything between ``<!-- headline:begin -->`` and ``<!-- headline:end -->`` of the
README with one of them (:data:`HEADLINE`, from the full folder if given) and, with a standard folder
holding it, the tuner comparison's verdict (:data:`VERDICT`), so that no table there is typed by hand.
The convergence figures (median best cost and its interquartile band over simulations, one per space) of
the standard and full folders' comparisons are copied into :data:`FIGURES` beside the page and shown
under their tables. ``--check`` only reports (exit status 1) whether a file is out of date.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

BEGIN = "<!-- results:begin"
END = "<!-- results:end -->"
HEAD_BEGIN = "<!-- headline:begin"
HEAD_END = "<!-- headline:end -->"
#: The README's headline: (experiment id, index of its table), the paper's Table 4 totals.
HEADLINE = ("table4-v1", 0)
#: The README's verdict under it: the tuner comparison's first table of the standard folder.
VERDICT = ("tuners-v2", 0)
ROOT = Path(__file__).resolve().parents[1]
#: The folder, beside the results page, that the copied figures go to.
FIGURES = "results-figures"
#: The figures of an experiment's folder shown under its tables (the tuner comparisons' curves).
FIGURE_GLOB = "convergence_*.png"


def _load(folder: Path) -> tuple[dict[str, Any], dict[str, Any]]:
    try:
        manifest = json.loads((folder / "manifest.json").read_text(encoding="utf-8"))
        summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        sys.exit(f"error: {folder} is not a finished 'armtune reproduce' folder ({exc})")
    if manifest.get("experiment") != "reproduce" or manifest.get("status") != "complete":
        sys.exit(f"error: {folder}/manifest.json is not a complete 'armtune reproduce' run")
    return manifest, summary


def _resumed(folder: Path) -> bool:
    """Whether the experiment folder's run resumed earlier work (its manifest says ``resumed``)."""
    try:
        return bool(json.loads((folder / "manifest.json").read_text(encoding="utf-8")).get("resumed"))
    except (OSError, json.JSONDecodeError):
        return False


def _figures(folder: Path) -> list[Path]:
    """The :data:`FIGURE_GLOB` figures of an experiment folder, in its comparison's space order (its
    ``config.json``), the others by name."""
    try:
        config = json.loads((folder / "config.json").read_text(encoding="utf-8"))
        config = config.get("config", config)  # the run's echo holds the resolved file under "config"
        spaces = list(config.get("comparison", {}).get("spaces", []))
    except (OSError, json.JSONDecodeError, AttributeError):
        spaces = []

    def order(path: Path) -> tuple[int, str]:
        what = path.stem.removeprefix("convergence_")
        return (spaces.index(what) if what in spaces else len(spaces), path.name)

    return sorted(folder.glob(FIGURE_GLOB), key=order)


def _table(t: dict[str, Any]) -> list[str]:
    rows = [t["columns"], *t["rows"]]
    esc = [[str(c).replace("|", "\\|") for c in r] for r in rows]
    out = [f"**{t['title']}**", "", "| " + " | ".join(esc[0]) + " |", "|" + "---|" * len(esc[0])]
    out += ["| " + " | ".join(r) + " |" for r in esc[1:]]
    for note in t.get("notes", ()):
        out += ["", note]
    return [*out, ""]


def render(
    folder: Path, label: str, command: str | None = None, figures: list[tuple[Path, str]] | None = None
) -> list[str]:
    """The Markdown of one reproduce folder: a heading, how it was measured, every headline table.

    ``command`` defaults to ``armtune reproduce`` with the folder's experiments and budget. With
    ``figures`` (a list), each experiment's :data:`FIGURE_GLOB` figures are shown under its tables and
    appended to it as ``(source, name in FIGURES)``.
    """
    manifest, summary = _load(folder)
    m = manifest.get("machine", {})
    cache = manifest.get("kernel_cache", {})
    commit = manifest.get("git_commit")
    times = manifest.get("experiment_wall_times_s", {})
    per = ", ".join(f"{k} {v:.0f} s" for k, v in times.items())
    compiled = " (empty kernel cache: includes the one-time kernel compile)"
    if not cache.get("empty_at_start"):
        compiled = ""
    keys = manifest.get("experiments", [])
    resumed = [k for k in keys if _resumed(folder / k)]
    if resumed:
        per += f"; {', '.join(resumed)} resumed from checkpointed work, which these times leave out"
    load = manifest.get("load_average_at_start"), manifest.get("load_average")
    busy = ""
    if load[0] and load[1]:
        busy = f"; load average {load[0][0]:.1f} at the start, {load[1][0]:.1f} at the end"
    budget = manifest.get("budget", summary.get("budget", "quick"))
    if command is None:
        command = " ".join(
            ["armtune reproduce", *manifest.get("experiments", [])]
            + ([f"--budget {budget}"] if budget != "quick" else [])
        )
    lines = [
        f"### {label}: `{command}`",
        "",
        f"Measured {manifest.get('finished', '')[:10]} with armtune {manifest.get('armtune_version')}"
        + (f" at commit `{commit[:10]}`" if commit else "")
        + f", Python {m.get('python')} on {m.get('cpu_count')} CPUs:"
        + f" wall time {manifest['wall_time_s']:.0f} s"
        + f"{compiled} ({per}){busy}.",
        "",
    ]
    for i, exp in enumerate(summary["experiments"]):
        lines += [f"#### {exp['title']} ({exp['id']}, {exp['budget']} budget)", ""]
        for t in exp["tables"]:
            lines += _table(t)
        if figures is None or i >= len(keys):
            continue
        for src in _figures(folder / keys[i]):
            name = f"{budget}-{exp['id']}-{src.name}"
            figures.append((src, name))
            what = src.stem.removeprefix("convergence_")
            lines += [
                f"![{exp['id']}, {what}: median best cost and its interquartile band over the simulations]"
                f"({FIGURES}/{name})",
                "",
            ]
    return lines


def headline(folder: Path | list[Path], command: str, which: tuple[str, int] = HEADLINE) -> list[str]:
    """The Markdown of one README table: :data:`HEADLINE` (or ``which``) of one reproduce folder (of
    the first of several holding that experiment)."""
    folders = folder if isinstance(folder, list) else [folder]
    exp_id, index = which
    for f in folders:
        manifest, summary = _load(f)
        found = [e for e in summary["experiments"] if e["id"] == exp_id]
        if found and len(found[0]["tables"]) > index:
            break
    else:
        names = ", ".join(f"{f}/summary.json" for f in folders)
        sys.exit(f"error: {names} has no table {index} of experiment {exp_id!r}")
    commit = manifest.get("git_commit")
    at = f" at commit `{commit[:10]}`" if commit else ""
    lines = [f"From `{command}` ({found[0]['budget']} budget{at}):", ""]
    return lines + _table(found[0]["tables"][index])


def _replace(path: Path, begin: str, end: str, body: list[str]) -> tuple[str, str]:
    """The file's text and the text with the region between the markers replaced by ``body``."""
    text = path.read_text(encoding="utf-8")
    if begin not in text or end not in text:
        sys.exit(f"error: {path} has no '{begin} ... -->' / '{end}' markers")
    head, rest = text.split(begin, 1)
    _, tail = rest.split(end, 1)
    return text, head + "\n".join(body) + end + tail


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("quick", type=Path, help="results of 'armtune reproduce'")
    ap.add_argument("full", type=Path, nargs="?", help="results of 'armtune reproduce --full'")
    ap.add_argument(
        "--quick",
        dest="quick_more",
        type=Path,
        action="append",
        default=[],
        help="another quick folder, e.g. of 'armtune reproduce ablation montecarlo-v2' (once per folder)",
    )
    ap.add_argument(
        "--standard",
        type=Path,
        action="append",
        default=[],
        help="results of 'armtune reproduce ... --budget standard' (once per folder)",
    )
    ap.add_argument("--readme", type=Path, default=ROOT / "README.md")
    ap.add_argument("--page", type=Path, default=ROOT / "docs" / "results.md", help="the results page")
    ap.add_argument("--check", action="store_true", help="exit 1 if the README or the page is out of date")
    args = ap.parse_args(argv)
    folders = (args.quick, *args.quick_more, *args.standard, args.full)
    sources = " and ".join(str(p) for p in folders if p is not None)
    note = f" generated by scripts/update_readme.py from {sources}; do not edit by hand -->"
    figures: list[tuple[Path, str]] = []
    body = [BEGIN + note, ""]
    body += render(args.quick, "Quick budget", "armtune reproduce")
    for quick in args.quick_more:
        body += render(quick, "Quick budget")
    for standard in args.standard:
        body += render(standard, "Standard budget", figures=figures)
    if args.full is not None:
        body += render(args.full, "Full budget (the paper's)", "armtune reproduce --full", figures)
    top = (args.quick, "armtune reproduce")
    if args.full is not None:
        top = (args.full, "armtune reproduce --full")
    head = [HEAD_BEGIN + note, "", *headline(*top)]
    if args.standard:
        head += headline(args.standard, "armtune reproduce tuners --budget standard", VERDICT)
    updates = [
        (args.page, *_replace(args.page, BEGIN, END, body)),
        (args.readme, *_replace(args.readme, HEAD_BEGIN, HEAD_END, head)),
    ]
    out = args.page.parent / FIGURES
    copies = [(src, out / name) for src, name in figures]
    if args.check:
        stale = [path for path, old, new in updates if new != old]
        stale += [dst for src, dst in copies if not dst.exists() or dst.read_bytes() != src.read_bytes()]
        for path in stale:
            print(f"{path} is out of date; run scripts/update_readme.py", file=sys.stderr)
        return 1 if stale else 0
    for path, _, new in updates:
        path.write_text(new, encoding="utf-8")
        print(f"updated {path}")
    for src, dst in copies:
        dst.parent.mkdir(exist_ok=True)
        dst.write_bytes(src.read_bytes())
        print(f"copied {dst}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
