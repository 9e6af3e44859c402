"""One self-contained HTML page from a results folder: ``armtune report RESULTS_DIR``.

A results folder is either one experiment's folder (``manifest.json``, ``config.toml``, Markdown, CSV,
``metrics.json``, ``.npz`` series, PNG/SVG/GIF figures, ``view3d.json``) or a ``reproduce`` folder whose
``manifest.json`` lists experiment sub-folders beside a ``summary.md``. :func:`build_report` turns either
into one ``report.html`` that opens offline: the figures stay files of the results folder and the page
shows them by relative links (each figure once: a PNG with its SVG twin as a link, an SVG alone as the
image), so the page stays light (a reproduce run's is about 0.3 MB instead of 11 MB with base64 copies)
and the results folder is the unit to archive or mail. The CSS is inline, and a Content-Security-Policy
forbids loading anything but the folder's own images (``img-src data: 'self'``): no network.

A folder with a ``view3d.json`` (written with the arm animation, :mod:`armtune.plotting.animation`) gets
an interactive 3D view of the arm: a canvas drawn by one small script shipped with armtune
(``data/view3d.js``, no three.js, no server), allowed by its SHA-256 hash in the CSP and nothing else;
the view's numbers are validated and embedded as a JSON data block.

Markdown is rendered with ``markdown-it-py`` (CommonMark plus pipe tables) with raw HTML switched off,
so whatever a results file contains is shown as text and cannot inject markup. Everything else taken
from the folder (CSV cells, config, JSON, file names) is HTML-escaped. Folders written before manifests
existed still give a page, built from what they hold, with a note saying what is missing.
"""

from __future__ import annotations

import base64
import csv
import datetime as _dt
import hashlib
import html
import json
import os
import re
import urllib.parse
import zipfile
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from armtune._io import atomic_write_text
from armtune._version import __version__
from armtune.errors import ResultsError

__all__ = ["MAX_CSV_ROWS", "build_report"]

MAX_CSV_ROWS = 50
"""Rows of a CSV file shown on the page; longer tables are cut with a note."""

_MAX_TEXT_CHARS = 100_000
_MAX_NPZ_ARRAYS = 40
_PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
_GIF_MAGIC = (b"GIF87a", b"GIF89a")
_FIGURE_SUFFIXES = (".png", ".svg", ".gif")
_VIEW_FILE = "view3d.json"
_MAX_VIEW_FRAMES = 2000
_CONFIG_ORDER = ("config.toml", "config.json", "config.yaml", "config.yml")
_HEADER_KEYS = (
    ("experiment", "experiment"),
    ("version", "experiment version"),
    ("armtune_version", "armtune version"),
    ("git_commit", "git commit"),
    ("budget", "budget"),
    ("seed", "seed"),
    ("wall_time_s", "wall time"),
    ("machine", "machine"),
    ("created", "created"),
)
_CSP = (
    "default-src 'none'; img-src data: 'self'; style-src 'unsafe-inline'; base-uri 'none'; form-action 'none'"
)
_CSS = """
:root { --fg: #1d2430; --muted: #5b6577; --line: #d5dbe5; --accent: #1f5fa8; --note: #fff6d8; }
* { box-sizing: border-box; }
body { margin: 0; font: 15px/1.5 system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; color: var(--fg);
  background: #f4f6f9; }
header.page { background: #17324f; color: #fff; padding: 1.2rem 2rem 1rem; }
header.page h1 { margin: 0 0 .6rem; font-size: 1.5rem; }
header.page table.facts { border-collapse: collapse; background: transparent; }
header.page table.facts th, header.page table.facts td { border: 0; padding: .1rem 1.2rem .1rem 0;
  background: transparent; color: #fff; text-align: left; vertical-align: top; }
header.page table.facts th { color: #b8cce4; font-weight: 600; }
nav.toc { padding: .5rem 2rem; background: #e4eaf2; border-bottom: 1px solid var(--line); }
nav.toc a { margin-right: 1.2rem; color: var(--accent); text-decoration: none; }
main { padding: 1rem 2rem 2rem; }
section.experiment { background: #fff; border: 1px solid var(--line); border-radius: 6px;
  padding: .5rem 1.5rem 1.2rem; margin: 1rem 0 1.5rem; }
section.experiment > h2 { border-bottom: 2px solid var(--accent); padding-bottom: .3rem; }
h3 { margin-top: 1.4rem; }
.source { color: var(--muted); font-size: .85rem; margin: 1.2rem 0 0; }
.note { background: var(--note); border-left: 4px solid #e0b000; padding: .4rem .8rem; margin: .6rem 0; }
table { border-collapse: collapse; margin: .6rem 0 1rem; font-variant-numeric: tabular-nums; }
th, td { border: 1px solid var(--line); padding: .25rem .6rem; text-align: left; vertical-align: top; }
thead th { background: #e9eef5; }
tbody tr:nth-child(even) td { background: #f8fafc; }
.figures { display: grid; grid-template-columns: repeat(auto-fill, minmax(460px, 1fr)); gap: 1rem; }
figure { margin: 0; border: 1px solid var(--line); border-radius: 4px; padding: .5rem; background: #fff; }
figure img { display: block; max-width: 100%; height: auto; margin: 0 auto; }
figcaption { color: var(--muted); font-size: .85rem; text-align: center; margin-top: .3rem; }
pre { background: #f3f5f8; border: 1px solid var(--line); padding: .6rem .8rem; overflow-x: auto;
  font-size: .85rem; line-height: 1.35; }
code { font-family: ui-monospace, "DejaVu Sans Mono", Menlo, monospace; }
.cols { display: grid; grid-template-columns: repeat(auto-fit, minmax(380px, 1fr)); gap: 1.5rem; }
details { margin: .5rem 0; }
summary { cursor: pointer; color: var(--accent); }
.page-notes { padding: 0 2rem; }
.view3d { display: inline-block; border: 1px solid var(--line); border-radius: 4px; padding: .5rem; }
.view3d canvas { display: block; cursor: grab; touch-action: none; }
.view3d .controls { display: flex; gap: .8rem; align-items: center; margin-top: .4rem; }
.view3d input { flex: 1; }
footer { color: var(--muted); font-size: .8rem; padding: 0 2rem 2rem; }
"""


@dataclass
class _Ctx:
    """Page-wide state: the folder links are relative to, and the 3D views placed so far."""

    base: Path
    views: int = 0


@dataclass
class _Section:
    """What the page shows for one folder (one experiment, or the top of a reproduce run)."""

    folder: Path
    name: str
    manifest: dict[str, Any] | None = None
    notes: list[str] = field(default_factory=list)
    summary: bool = False


def build_report(results_dir: str | Path, *, out: str | Path | None = None) -> Path:
    """Write one self-contained HTML page for a results folder.

    Parameters
    ----------
    results_dir : str or Path
        An experiment's results folder, or a ``reproduce`` folder whose ``manifest.json`` lists its
        experiment sub-folders under ``experiments``. A folder without a manifest is accepted: its own
        files, and every sub-folder that holds a manifest or Markdown, are shown, with a note.
    out : str or Path, optional
        Where to write the page; default ``results_dir / "report.html"``. Parent folders are created.

    Returns
    -------
    Path
        The page written.

    Raises
    ------
    ResultsError
        If ``results_dir`` does not exist, is not a folder, or holds nothing a report could show.

    Notes
    -----
    The page loads nothing from outside the results folder: figures are relative links to the folder's
    files (an SVG is shown through ``<img>``, so any script inside it never runs), the CSS is inline,
    and the Content-Security-Policy is ``default-src 'none'`` with images from the page's own origin
    and, when a 3D view is shown, the one viewer script by its hash. CSV tables are cut at
    :data:`MAX_CSV_ROWS` rows.
    """
    root = Path(results_dir)
    if not root.exists():
        raise ResultsError(
            f"results folder {str(root)!r} does not exist; give the folder a run wrote "
            "(e.g. the one `armtune reproduce` printed)"
        )
    if not root.is_dir():
        raise ResultsError(f"{str(root)!r} is a file, not a results folder; give the folder that holds it")
    target = Path(out) if out is not None else root / "report.html"
    top = _Section(root, root.resolve().name)
    top.manifest = _read_manifest(root, top.notes)
    sections = _experiment_sections(root, top)
    if not sections:
        raise ResultsError(
            f"results folder {str(root)!r} holds nothing to report (no manifest.json, .md, .png, .svg, .csv "
            "or config file); give the folder a run wrote"
        )
    skip = {target.resolve()} | {s.folder.resolve() for s in sections}
    return atomic_write_text(target, _page(top, sections, skip=skip, ctx=_Ctx(target.parent.resolve())))


# --- discovery ------------------------------------------------------------------------------------
def _read_manifest(folder: Path, notes: list[str]) -> dict[str, Any] | None:
    path = folder / "manifest.json"
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8", errors="replace"))
    except (OSError, ValueError) as exc:
        notes.append(f"manifest.json could not be read ({exc}); the facts below come from the files alone.")
        return None
    if not isinstance(data, dict):
        notes.append("manifest.json is not a JSON object; it is ignored.")
        return None
    return data


def _has_material(folder: Path) -> bool:
    for p in folder.iterdir():
        if not p.is_file():
            continue
        if p.suffix.lower() in (".md", ".csv", *_FIGURE_SUFFIXES) or p.name.startswith("config."):
            return True
        if p.name in ("manifest.json", "metrics.json", _VIEW_FILE):
            return True
    return False


def _experiment_sections(root: Path, top: _Section) -> list[_Section]:
    """The sections of the page: the root's own material first, then one per experiment sub-folder."""
    listed = top.manifest.get("experiments") if top.manifest else None
    if top.manifest is None and not (root / "manifest.json").is_file():
        top.notes.append(
            "This folder has no manifest.json (an older run, or one written by hand): versions, git commit, "
            "budget and wall time are unknown, and the page shows what the files hold."
        )
    subs: list[_Section] = []
    if isinstance(listed, list):
        base = root.resolve()
        for entry in listed:
            if not isinstance(entry, str) or not entry:
                top.notes.append(f"manifest.json lists an experiment {entry!r} that is not a folder name.")
                continue
            folder = root / entry
            if base not in folder.resolve().parents:
                top.notes.append(f"manifest.json lists {entry!r}, which lies outside the results folder.")
                continue
            if not folder.is_dir():
                top.notes.append(f"manifest.json lists the experiment {entry!r}, but its folder is missing.")
                continue
            subs.append(_Section(folder, entry))
    else:
        for folder in sorted((p for p in root.iterdir() if p.is_dir()), key=lambda p: _natural(p.name)):
            if (folder / "manifest.json").is_file() or any(folder.glob("*.md")):
                subs.append(_Section(folder, folder.name))
    sections: list[_Section] = []
    if _has_material(root):
        sections.append(_Section(root, "Summary" if subs else top.name, top.manifest, summary=bool(subs)))
    for sub in subs:
        sub.manifest = _read_manifest(sub.folder, sub.notes)
        if sub.manifest is None and not (sub.folder / "manifest.json").is_file():
            sub.notes.append(
                "No manifest.json in this experiment's folder: its versions and budget are unknown."
            )
        sections.append(sub)
    return sections


def _natural(name: str) -> list[Any]:
    return [int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", name)]


def _files(folder: Path, suffixes: Iterable[str], skip: set[Path]) -> list[Path]:
    suffixes = tuple(suffixes)
    found = [
        p
        for p in folder.iterdir()
        if p.is_file() and p.suffix.lower() in suffixes and p.resolve() not in skip
    ]
    return sorted(found, key=lambda p: (p.name != "summary.md", _natural(p.name)))


# --- page -----------------------------------------------------------------------------------------
def _esc(value: Any) -> str:
    return html.escape(str(value), quote=True)


def _slug(name: str, used: set[str]) -> str:
    base = "exp-" + (re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-") or "x")
    slug, i = base, 2
    while slug in used:
        slug, i = f"{base}-{i}", i + 1
    used.add(slug)
    return slug


def _page(top: _Section, sections: list[_Section], *, skip: set[Path], ctx: _Ctx) -> str:
    manifest = top.manifest or {}
    title = manifest.get("title") or (
        f"{manifest['experiment']} results" if manifest.get("experiment") else f"results in {top.name}"
    )
    facts = _facts(top, sections)
    notes = "".join(f'<p class="note">{_esc(n)}</p>' for n in top.notes)
    if notes:
        notes = f'<div class="page-notes">{notes}</div>\n'
    used: set[str] = set()
    ids = [_slug(s.name, used) for s in sections]
    toc = " ".join(f'<a href="#{i}">{_esc(s.name)}</a>' for s, i in zip(sections, ids, strict=True))
    body = "\n".join(
        _section_html(s, i, top_level=s.folder == top.folder, skip=skip, ctx=ctx)
        for s, i in zip(sections, ids, strict=True)
    )
    built = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    csp, script = _CSP, ""
    if ctx.views:
        js = _viewer_js()
        digest = base64.b64encode(hashlib.sha256(js.encode("utf-8")).digest()).decode("ascii")
        csp += f"; script-src 'sha256-{digest}'"
        script = f"<script>{js}</script>\n"
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
        f'<meta http-equiv="Content-Security-Policy" content="{csp}">\n'
        '<link rel="icon" href="data:,">\n'
        f"<title>{_esc(title)}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n"
        f'<header class="page">\n<h1>{_esc(title)}</h1>\n{facts}\n</header>\n{notes}'
        f'<nav class="toc">{toc}</nav>\n<main>\n{body}\n</main>\n'
        f"<footer>Report built {built} by armtune {_esc(__version__)} from {_esc(top.folder.resolve())}."
        f"</footer>\n{script}</body>\n</html>\n"
    )


def _facts(top: _Section, sections: list[_Section]) -> str:
    manifest = top.manifest or {}
    rows: list[tuple[str, str]] = []
    names = [s.name for s in sections if s.folder != top.folder]
    rows.append(("experiments", ", ".join(names) if names else str(manifest.get("experiment", top.name))))
    for key, label in _HEADER_KEYS:
        if key == "experiment" and not names:
            continue
        if key in manifest:
            rows.append((label, _plain(key, manifest[key])))
        elif key in ("armtune_version", "git_commit", "budget", "wall_time_s", "machine"):
            rows.append((label, "unknown (no manifest)" if not top.manifest else "not recorded"))
    cells = "".join(f"<tr><th>{_esc(k)}</th><td>{_esc(v)}</td></tr>" for k, v in rows)
    return f'<table class="facts">{cells}</table>'


def _plain(key: str, value: Any) -> str:
    """A manifest value as one line of text (dicts as ``k: v`` pairs)."""
    if value is None:
        return "none"
    if key == "wall_time_s" and isinstance(value, (int, float)) and not isinstance(value, bool):
        seconds = float(value)
        return f"{seconds:.1f} s ({_dt.timedelta(seconds=round(seconds))})"
    if isinstance(value, Mapping):
        return ", ".join(f"{k}: {_plain('', v)}" for k, v in value.items())
    if isinstance(value, (list, tuple)):
        return ", ".join(_plain("", v) for v in value)
    return str(value)


def _section_html(section: _Section, anchor: str, *, top_level: bool, skip: set[Path], ctx: _Ctx) -> str:
    manifest = section.manifest or {}
    heading = section.name
    if not top_level and manifest.get("title"):
        heading = f"{section.name}: {manifest['title']}"
    parts = [f'<section class="experiment" id="{anchor}">', f"<h2>{_esc(heading)}</h2>"]
    parts += [f'<p class="note">{_esc(n)}</p>' for n in section.notes]
    if not top_level and manifest:
        line = [
            _plain(k, manifest[k])
            for k in ("experiment", "version", "wall_time_s")
            if k in manifest and manifest[k] is not None
        ]
        if line:
            parts.append(f'<p class="source">{_esc(" · ".join(line))}</p>')
    folder = section.folder
    for md_path in _files(folder, (".md",), skip):
        parts.append(f'<p class="source">from {_esc(md_path.name)}</p>')
        parts.append(f'<div class="md">{_markdown(_read_text(md_path), folder, ctx)}</div>')
    parts.append(_view_html(folder, skip, ctx))
    parts.append(_figures_html(folder, skip, ctx))
    parts.append(_csv_html(folder, skip))
    config = _config_file(folder)
    parts.append(_config_manifest_html(config, section.manifest, note_missing=not section.summary))
    parts.append(_data_html(folder, skip | ({config.resolve()} if config else set())))
    parts.append("</section>")
    return "\n".join(p for p in parts if p)


def _read_text(path: Path) -> str:
    return path.read_text(encoding="utf-8", errors="replace")


def _clip(text: str) -> str:
    if len(text) <= _MAX_TEXT_CHARS:
        return _esc(text)
    return _esc(text[:_MAX_TEXT_CHARS]) + _esc(f"\n... cut at {_MAX_TEXT_CHARS} of {len(text)} characters")


# --- Markdown -------------------------------------------------------------------------------------
def _markdown(text: str, folder: Path, ctx: _Ctx) -> str:
    """CommonMark with pipe tables, raw HTML shown as text, headings shifted below the section's."""
    from markdown_it import MarkdownIt

    md = MarkdownIt("commonmark", {"html": False}).enable("table")
    tokens = md.parse(text)
    for tok in tokens:
        if tok.type in ("heading_open", "heading_close"):
            tok.tag = f"h{min(int(tok.tag[1]) + 2, 6)}"
        for child in tok.children or ():
            if child.type == "image":
                _embed_md_image(child, folder, ctx)
    return md.renderer.render(tokens, md.options, {})


def _embed_md_image(token: Any, folder: Path, ctx: _Ctx) -> None:
    """Point a Markdown image at the figure file if it names one of the folder, else show it as text."""
    src = str(token.attrGet("src") or "")
    path = folder / src
    uri = None
    if src and ":" not in src and path.is_file() and folder.resolve() in path.resolve().parents:
        uri = _figure_src(path, ctx)
    if uri is not None:
        token.attrSet("src", uri)
        return
    token.type, token.tag, token.children, token.attrs = "text", "", None, {}
    token.content = f"[image {src!r} not shown: not a PNG, SVG or GIF figure in this folder]"


# --- figures --------------------------------------------------------------------------------------
def _is_figure(path: Path) -> bool:
    """Whether ``path`` holds what its suffix says (PNG or GIF signature, an ``<svg`` element)."""
    try:
        with path.open("rb") as fh:
            head = fh.read(65536)
    except OSError:
        return False
    suffix = path.suffix.lower()
    if suffix == ".png":
        return head.startswith(_PNG_MAGIC)
    if suffix == ".gif":
        return head.startswith(_GIF_MAGIC)
    return suffix == ".svg" and b"<svg" in head


def _link(path: Path, ctx: _Ctx) -> str:
    """A relative URL from the page's folder to ``path`` (percent-encoded, '/' separators)."""
    rel = os.path.relpath(path.resolve(), ctx.base)
    return urllib.parse.quote(Path(rel).as_posix())


def _figure_src(path: Path, ctx: _Ctx) -> str | None:
    return _link(path, ctx) if _is_figure(path) else None


def _figures_html(folder: Path, skip: set[Path], ctx: _Ctx) -> str:
    figures = _files(folder, _FIGURE_SUFFIXES, skip)
    if not figures:
        return ""
    shown = {p.stem for p in figures if p.suffix.lower() in (".png", ".gif")}
    svgs = {p.stem: p for p in figures if p.suffix.lower() == ".svg"}
    items = []
    for path in figures:
        is_svg = path.suffix.lower() == ".svg"
        if is_svg and path.stem in shown:
            continue
        src = _figure_src(path, ctx)
        if src is None:
            items.append(
                f'<p class="note">{_esc(path.name)} is not a valid {path.suffix[1:].upper()} file; '
                "it is not shown.</p>"
            )
            continue
        caption = _esc(path.name)
        twin = svgs.get(path.stem)
        if not is_svg and twin is not None and _is_figure(twin):
            caption += f' · <a href="{_link(twin, ctx)}">{_esc(twin.name)}</a>'
        items.append(
            f'<figure><img src="{src}" alt="{_esc(path.name)}"><figcaption>{caption}</figcaption></figure>'
        )
    return '<h3>Figures</h3>\n<div class="figures">\n' + "\n".join(items) + "\n</div>"


# --- the interactive 3D view ----------------------------------------------------------------------
def _viewer_js() -> str:
    from importlib import resources

    return (resources.files("armtune") / "data" / "view3d.js").read_text(encoding="utf-8")


def _view_data(path: Path) -> dict[str, Any]:
    """The validated content of a ``view3d.json`` (numbers only, plus an escaped title)."""
    import numpy as np

    data = json.loads(path.read_text(encoding="utf-8"))
    if not isinstance(data, dict) or data.get("format") != "armtune-view3d-1":
        raise ValueError("not an armtune-view3d-1 file")
    t = np.asarray(data["t"], dtype=float)
    points = np.asarray(data["points"], dtype=float)
    F = len(t)
    if t.ndim != 1 or not 1 <= F <= _MAX_VIEW_FRAMES or points.ndim != 3 or points.shape[::2] != (F, 3):
        raise ValueError(f"t has shape {t.shape} and points {points.shape}; want (F,) and (F, m, 3)")
    ghost = data.get("ghost")
    ghost = None if ghost is None else np.asarray(ghost, dtype=float)
    if ghost is not None and ghost.shape != points.shape:
        raise ValueError(f"ghost has shape {ghost.shape}, points {points.shape}")
    path_ref = np.asarray(data["path_ref"], dtype=float)
    if path_ref.shape != (F, 3):
        raise ValueError(f"path_ref has shape {path_ref.shape}, want ({F}, 3)")
    meshes, poses, ghost_poses = _view_meshes(data, F)
    radius, azimuth, elevation = (float(data[k]) for k in ("radius", "azimuth", "elevation"))
    arrays = [t, points, path_ref, np.array([radius, azimuth, elevation])]
    if ghost is not None:
        arrays.append(ghost)
    if not all(np.all(np.isfinite(a)) for a in arrays) or not radius > 0:
        raise ValueError("holds non-finite numbers or a radius <= 0")
    return {
        "title": str(data.get("title", "")),
        "t": t.tolist(),
        "radius": radius,
        "points": points.tolist(),
        "ghost": None if ghost is None else ghost.tolist(),
        "path_ref": path_ref.tolist(),
        "azimuth": azimuth,
        "elevation": elevation,
        "meshes": meshes,
        "poses": poses,
        "ghost_poses": ghost_poses,
    }


def _view_meshes(data: dict[str, Any], frames: int) -> tuple[list[dict[str, Any]], Any, Any]:
    """The optional link meshes of a view (hull vertices per body) and the body poses per frame."""
    import numpy as np

    if not data.get("meshes"):
        return [], None, None
    poses = np.asarray(data["poses"], dtype=float)
    if poses.ndim != 4 or poses.shape[0] != frames or poses.shape[2:] != (3, 4):
        raise ValueError(f"poses has shape {poses.shape}, want ({frames}, bodies, 3, 4)")
    ghost = data.get("ghost_poses")
    ghost = None if ghost is None else np.asarray(ghost, dtype=float)
    if ghost is not None and ghost.shape != poses.shape:
        raise ValueError(f"ghost_poses has shape {ghost.shape}, poses {poses.shape}")
    meshes, total = [], 0
    for m in data["meshes"]:
        body, v = int(m["body"]), np.asarray(m["v"], dtype=float)
        if not 0 <= body < poses.shape[1] or v.ndim != 2 or v.shape[1] != 3 or not np.all(np.isfinite(v)):
            raise ValueError(f"a mesh on body {body} has vertices of shape {v.shape}")
        total += len(v)
        meshes.append({"body": body, "v": v.tolist()})
    if (
        total > 20_000
        or not np.all(np.isfinite(poses))
        or (ghost is not None and not np.all(np.isfinite(ghost)))
    ):
        raise ValueError("meshes too large (over 20000 vertices) or poses not finite")
    return meshes, poses.tolist(), None if ghost is None else ghost.tolist()


def _view_html(folder: Path, skip: set[Path], ctx: _Ctx) -> str:
    path = folder / _VIEW_FILE
    if not path.is_file() or path.resolve() in skip:
        return ""
    try:
        data = _view_data(path)
    except (OSError, ValueError, KeyError, TypeError) as exc:
        return f'<h3>3D view</h3><p class="note">{_VIEW_FILE} could not be shown: {_esc(exc)}</p>'
    ctx.views += 1
    ident = f"view3d-data-{ctx.views}"
    text = json.dumps(data, separators=(",", ":"))
    text = text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")
    title = f" {_esc(data['title'])}" if data["title"] else ""
    return (
        f"<h3>3D view</h3>\n<p>The arm{title} (ghost: desired pose; orange: flange path so far). "
        "Drag to turn, scroll to zoom, play or move the slider.</p>\n"
        f'<div class="view3d" data-src="{ident}"><canvas width="720" height="520"></canvas>'
        '<div class="controls"><button type="button">play</button>'
        '<input type="range" min="0" max="0" value="0" aria-label="frame"><output></output></div></div>\n'
        f'<script type="application/json" id="{ident}">{text}</script>'
    )


# --- CSV, config, manifest, data ------------------------------------------------------------------
def _csv_html(folder: Path, skip: set[Path]) -> str:
    tables = _files(folder, (".csv",), skip)
    if not tables:
        return ""
    parts = ["<h3>Tables (CSV)</h3>"]
    for path in tables:
        rows: list[list[str]] = []
        total = 0
        try:
            with path.open(newline="", encoding="utf-8", errors="replace") as fh:
                for row in csv.reader(fh):
                    if total <= MAX_CSV_ROWS:
                        rows.append(row)
                    total += 1
        except (OSError, csv.Error) as exc:
            parts.append(f'<p class="note">{_esc(path.name)} could not be read: {_esc(exc)}</p>')
            continue
        n_data = max(total - 1, 0)
        shown = max(len(rows) - 1, 0)
        label = f"{path.name}: {n_data} rows" + (f", the first {shown} shown" if shown < n_data else "")
        table = _table(rows[0] if rows else [], rows[1:])
        cut = (
            f'<p class="note">Showing the first {shown} of {n_data} rows; the whole table is in '
            f"{_esc(path.name)}.</p>"
            if shown < n_data
            else ""
        )
        parts.append(f"<details><summary>{_esc(label)}</summary>{cut}{table}</details>")
    return "\n".join(parts)


def _table(header: list[str], rows: Iterable[Iterable[Any]]) -> str:
    head = "".join(f"<th>{_esc(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{_esc(c)}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _config_file(folder: Path) -> Path | None:
    for name in _CONFIG_ORDER:
        if (folder / name).is_file():
            return folder / name
    found = sorted(p for p in folder.glob("config.*") if p.is_file())
    return found[0] if found else None


def _config_manifest_html(config: Path | None, manifest: dict[str, Any] | None, *, note_missing: bool) -> str:
    if config is not None:
        left = f"<h3>Config ({_esc(config.name)})</h3><pre><code>{_clip(_read_text(config))}</code></pre>"
    elif note_missing:
        left = '<h3>Config</h3><p class="note">No config file in this folder.</p>'
    else:
        left = ""
    if manifest:
        deps = manifest.get("dependencies")
        other = [(k, _plain(k, v)) for k, v in manifest.items() if k != "dependencies"]
        right = "<h3>Manifest</h3>" + _table(["field", "value"], other)
        if isinstance(deps, Mapping) and deps:
            right += "<h4>Dependency versions</h4>" + _table(
                ["package", "version"], sorted((str(k), _plain("", v)) for k, v in deps.items())
            )
    else:
        right = ""
    return f'<div class="cols"><div>{left}</div><div>{right}</div></div>'


def _data_html(folder: Path, skip: set[Path]) -> str:
    parts = []
    metrics = folder / "metrics.json"
    if metrics.is_file():
        text = _read_text(metrics)
        try:
            text = json.dumps(json.loads(text), indent=2)
        except ValueError:
            pass
        parts.append(
            f"<details><summary>metrics.json</summary><pre><code>{_clip(text)}</code></pre></details>"
        )
    for path in _files(folder, (".npz",), skip):
        parts.append(_npz_html(path))
    shown = {".md", ".csv", ".npz", *_FIGURE_SUFFIXES}
    others = [
        p
        for p in sorted(folder.iterdir(), key=lambda p: _natural(p.name))
        if p.resolve() not in skip
        and not (p.is_file() and p.suffix.lower() in shown)
        and p.name not in ("metrics.json", "manifest.json")
    ]
    if others:
        items = "".join(
            f"<li>{_esc(p.name)}/</li>" if p.is_dir() else f"<li>{_esc(p.name)} ({_size(p)})</li>"
            for p in others
        )
        parts.append(f"<details><summary>Other files ({len(others)})</summary><ul>{items}</ul></details>")
    return "<h3>Data</h3>\n" + "\n".join(parts) if parts else ""


def _size(path: Path) -> str:
    n = float(path.stat().st_size)
    for unit in ("B", "kB", "MB", "GB"):
        if n < 1000 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000
    return ""  # pragma: no cover


def _npz_html(path: Path) -> str:
    """The arrays of an ``.npz`` file, read from the ``.npy`` headers only (the data stays on disk)."""
    import numpy as np

    rows: list[tuple[str, str, str]] = []
    note = ""
    try:
        with zipfile.ZipFile(path) as zf:
            members = [m for m in zf.namelist() if m.endswith(".npy")]
            for name in members[:_MAX_NPZ_ARRAYS]:
                with zf.open(name) as fh:
                    version = np.lib.format.read_magic(fh)
                    if version == (1, 0):
                        shape, _, dtype = np.lib.format.read_array_header_1_0(fh)
                    else:
                        shape, _, dtype = np.lib.format.read_array_header_2_0(fh)
                rows.append((name[:-4], str(tuple(shape)), str(dtype)))
            if len(members) > _MAX_NPZ_ARRAYS:
                note = f'<p class="note">First {_MAX_NPZ_ARRAYS} of {len(members)} arrays listed.</p>'
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        return f'<p class="note">{_esc(path.name)} could not be read: {_esc(exc)}</p>'
    label = f"{path.name} ({_size(path)}, {len(rows)} arrays)"
    table = _table(["array", "shape", "dtype"], rows)
    return f"<details><summary>{_esc(label)}</summary>{note}{table}</details>"
