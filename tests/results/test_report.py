"""The HTML report: content, escaping, tolerance of older folders, the CLI, and the page in headless Chromium.

The unit tests parse the page with the standard library's HTML parser and compare it with the files of
the results folder (tables cell by cell, figures by the files their links resolve to). The browser tests
load the page in
Debian's ``chromium`` through the DevTools protocol, collect every console message, exception and log
entry, check in the page that each image decoded, and take a full-page screenshot; they skip when
chromium is not installed.
"""

from __future__ import annotations

import base64
import contextlib
import functools
import io
import json
import re
import shutil
import subprocess
import time
import urllib.parse
import urllib.request
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

from armtune import __version__
from armtune.cli import app
from armtune.errors import ResultsError
from armtune.results.report import MAX_CSV_ROWS, build_report

MANIFEST_DEPS = {"numpy": "2.1.0", "numba": "0.61.0", "markdown-it-py": "4.0.0"}

TABLE_MD = """# Table 4 (table4-v1): PD, fuzzy-PD and DBO-fuzzy-PD

Plant: xarm6 with armature 0.05 kg m^2; *paper* disturbance (seed 0).

## Totals, paper vs ours

| controller | IAE (ours) | IAE (paper) |
|---|---:|---:|
| PD | 5.37 | 1.9876 |
| fuzzy-PD | 4.25 | 0.2332 |
| DBO-fuzzy-PD | 1.96 | 0.1843 |

## Orderings

- IAE: DBO-fuzzy-PD < fuzzy-PD < PD: holds
- ISE: DBO-fuzzy-PD < fuzzy-PD < PD: holds

## Per joint

| controller | joint 1 | joint 2 |
|---|---|---|
| PD | 0.3662 | 0.6061 |
| DBO-fuzzy-PD (paper) | 0.0007 | 0.0003 |
"""

HOSTILE = """# Notes <script>alert("md")</script>

A paragraph with <img src=x onerror=alert(1)> and [a link](javascript:alert(2)) and <b>bold?</b>.

| cell | value |
|---|---|
| <script>alert(3)</script> | </table><iframe src="http://example.com"></iframe> |
"""


@functools.cache
def _figure_bytes(fmt: str, seed: int = 0) -> bytes:
    """A small line plot as PNG or SVG (matplotlib's object API, no pyplot state)."""
    from matplotlib.figure import Figure

    t = np.linspace(0.0, 10.0, 400)
    fig = Figure(figsize=(5, 3), dpi=80)
    ax = fig.add_subplot()
    for j in range(3):
        ax.plot(t, np.sin(t + j + seed) * np.exp(-0.1 * j * t), label=f"joint {j + 1}")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("e [rad]")
    ax.legend()
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, metadata={"Date": None} if fmt == "svg" else None)
    return buf.getvalue()


def _manifest(name: str, **extra: Any) -> dict[str, Any]:
    data = {
        "experiment": name,
        "version": 1,
        "title": f"The {name} experiment",
        "wall_time_s": 12.5,
        "armtune_version": "0.1.0",
        "dependencies": MANIFEST_DEPS,
        "git_commit": "0123456789abcdef0123456789abcdef01234567",
        "budget": "quick",
        "seed": 7,
        "machine": {"cpu": "2 cores", "python": "3.11"},
    }
    data.update(extra)
    return data


def write_experiment(folder: Path, name: str = "table4", *, manifest: bool = True, seed: int = 0) -> Path:
    """An experiment folder as the contract has it: manifest, config, Markdown, CSV, JSON, npz, figures."""
    folder.mkdir(parents=True, exist_ok=True)
    if manifest:
        (folder / "manifest.json").write_text(json.dumps(_manifest(f"{name}-v1")))
    (folder / "config.toml").write_text(f'experiment = "{name}-v1"\npopulation = 6\nrobot = "xarm6"\n')
    (folder / f"{name}.md").write_text(TABLE_MD)
    (folder / f"{name}.csv").write_text("controller,IAE\nPD,5.37\nfuzzy-PD,4.25\n")
    (folder / "metrics.json").write_text(json.dumps({"IAE": {"PD": 5.37}}))
    np.savez_compressed(folder / "series.npz", t=np.arange(5.0), q=np.zeros((5, 6)))
    (folder / "fig8_reference.png").write_bytes(_figure_bytes("png", seed))
    (folder / "fig9_tracking.svg").write_bytes(_figure_bytes("svg", seed))
    return folder


def write_reproduce(root: Path, names: tuple[str, ...] = ("table4", "ilc")) -> Path:
    """A reproduce folder: top manifest listing the experiments, summary.md, one sub-folder each."""
    root.mkdir(parents=True, exist_ok=True)
    (root / "manifest.json").write_text(
        json.dumps(_manifest("reproduce", experiments=list(names), wall_time_s=250.0, budget="quick"))
    )
    (root / "summary.md").write_text(
        "# Paper vs ours\n\n| experiment | paper | ours |\n|---|---|---|\n| Table 4 | 0.1843 | 1.96 |\n"
    )
    for i, name in enumerate(names):
        write_experiment(root / name, name, seed=i)
    return root


class _Page(HTMLParser):
    """Tables (as lists of rows of cell texts), tags with their attributes, and all text of a page."""

    def __init__(self, text: str) -> None:
        super().__init__(convert_charrefs=True)
        self.tables: list[list[list[str]]] = []
        self.tags: list[tuple[str, dict[str, str | None]]] = []
        self.text: list[str] = []
        self._cell: list[str] | None = None
        self.feed(text)
        self.close()

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append((tag, dict(attrs)))
        if tag == "table":
            self.tables.append([])
        elif tag == "tr" and self.tables:
            self.tables[-1].append([])
        elif tag in ("td", "th"):
            self._cell = []

    def handle_endtag(self, tag: str) -> None:
        if tag in ("td", "th") and self._cell is not None and self.tables and self.tables[-1]:
            self.tables[-1][-1].append("".join(self._cell).strip())
            self._cell = None

    def handle_data(self, data: str) -> None:
        self.text.append(data)
        if self._cell is not None:
            self._cell.append(data)


def md_tables(text: str) -> list[list[list[str]]]:
    """The pipe tables of a Markdown text, without the delimiter row (an independent small parser)."""
    tables, current = [], None
    for line in text.splitlines():
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if all(re.fullmatch(r":?-+:?", c) for c in cells):
                continue
            if current is None:
                current = []
                tables.append(current)
            current.append(cells)
        else:
            current = None
    return tables


def linked(page: _Page, base: Path, tag: str = "img", key: str = "src") -> list[Path]:
    """The files the page's relative ``tag key`` links resolve to (from the page's folder)."""
    out = []
    for t, attrs in page.tags:
        value = attrs.get(key) or ""
        if t == tag and value and not value.startswith(("data:", "#")):
            assert "://" not in value and not value.startswith("/"), value
            out.append((base / urllib.parse.unquote(value)).resolve())
    return out


def data_uris(page: _Page) -> dict[str, list[bytes]]:
    """Every data URI in an ``src`` or ``href``, decoded, by MIME type."""
    out: dict[str, list[bytes]] = {}
    for _, attrs in page.tags:
        for key in ("src", "href"):
            value = attrs.get(key) or ""
            m = re.fullmatch(r"data:([\w.+/-]+);base64,(.*)", value, flags=re.S)
            if m:
                out.setdefault(m.group(1), []).append(base64.b64decode(m.group(2), validate=True))
    return out


# --- content --------------------------------------------------------------------------------------
def test_page_has_every_markdown_table_cell_by_cell(tmp_path):
    folder = write_experiment(tmp_path / "table4")
    page = _Page(build_report(folder).read_text())
    expected = md_tables(TABLE_MD)
    assert len(expected) == 2
    for table in expected:
        assert table in page.tables, table
    assert ["PD", "5.37", "1.9876"] in page.tables[page.tables.index(expected[0])]


def test_every_figure_is_shown_once_by_a_link_to_its_file(tmp_path):
    root = write_reproduce(tmp_path / "rep")
    (root / "table4" / "fig8_reference.svg").write_bytes(_figure_bytes("svg", 5))
    text = build_report(root).read_text()
    page = _Page(text)
    assert data_uris(page) == {}
    assert "base64" not in text
    t4, ilc = root / "table4", root / "ilc"
    images, twins = linked(page, root), linked(page, root, "a", "href")
    # a PNG is the image, its SVG twin a link; an SVG without a PNG is the image; each file once
    want = [t4 / "fig8_reference.png", t4 / "fig9_tracking.svg", ilc / "fig8_reference.png"]
    want.append(ilc / "fig9_tracking.svg")
    assert sorted(images) == sorted(p.resolve() for p in want)
    assert twins == [(t4 / "fig8_reference.svg").resolve()]
    assert {p.resolve() for p in root.rglob("*.svg")} | {p.resolve() for p in root.rglob("*.png")} == set(
        images + twins
    )
    captions = "".join(page.text)
    for p in root.rglob("*.png"):
        assert p.name in captions


def test_links_follow_the_page_when_it_is_written_elsewhere(tmp_path):
    folder = write_experiment(tmp_path / "exp")
    page = build_report(folder, out=tmp_path / "pages" / "deep" / "exp.html")
    images = linked(_Page(page.read_text()), page.parent)
    assert sorted(images) == sorted(
        p.resolve() for p in (folder / "fig8_reference.png", folder / "fig9_tracking.svg")
    )
    assert all(p.is_file() for p in images)


def test_reproduce_page_is_light(tmp_path):
    root = write_reproduce(tmp_path / "rep", names=("table4", "ilc", "table1"))
    figures = sum(p.stat().st_size for p in root.rglob("*") if p.suffix in (".png", ".svg"))
    size = build_report(root).stat().st_size
    assert size < 60_000 < figures


def test_page_loads_nothing_from_outside(tmp_path):
    root = write_reproduce(tmp_path / "rep")
    text = build_report(root).read_text()
    page = _Page(text)
    for tag, attrs in page.tags:
        assert tag not in ("script", "iframe", "object", "embed", "base")
        for key in ("src", "href"):
            value = attrs.get(key)
            if value is not None and not value.startswith(("data:", "#")):
                target = (root / urllib.parse.unquote(value)).resolve()
                assert root.resolve() in target.parents and target.is_file(), (tag, key, value)
    csp = [a for t, a in page.tags if t == "meta" and a.get("http-equiv") == "Content-Security-Policy"]
    assert csp and "default-src 'none'" in csp[0]["content"]
    assert "script-src" not in csp[0]["content"]


def test_header_shows_run_facts_and_sections_follow_the_manifest(tmp_path):
    root = write_reproduce(tmp_path / "rep", names=("table4", "ilc"))
    text = build_report(root).read_text()
    page = _Page(text)
    facts = dict(tuple(r) for r in page.tables[0] if len(r) == 2)
    assert facts["experiments"] == "table4, ilc"
    assert facts["armtune version"] == "0.1.0"
    assert facts["git commit"] == "0123456789abcdef0123456789abcdef01234567"
    assert facts["budget"] == "quick"
    assert facts["wall time"].startswith("250.0 s")
    assert "2 cores" in facts["machine"]
    sections = [a["id"] for t, a in page.tags if t == "section"]
    assert sections == ["exp-summary", "exp-table4", "exp-ilc"]
    assert ["Table 4", "0.1843", "1.96"] in [r for t in page.tables for r in t]
    assert ["numba", "0.61.0"] in [r for t in page.tables for r in t]
    assert 'population = 6\nrobot = "xarm6"' in "".join(page.text)


def test_hostile_markdown_csv_and_config_are_shown_as_text(tmp_path):
    folder = write_experiment(tmp_path / "exp")
    (folder / "notes.md").write_text(HOSTILE)
    (folder / "evil.csv").write_text('a,b\n<script>alert(4)</script>,"<img src=x onerror=alert(5)>"\n')
    (folder / "config.toml").write_text('title = "</pre><script>alert(6)</script>"\n')
    (folder / "<b>x.png").write_bytes(_figure_bytes("png"))
    text = build_report(folder).read_text()
    assert "<script" not in text.lower()
    assert "<iframe" not in text.lower()
    page = _Page(text)
    for _, attrs in page.tags:
        assert not any(k.startswith("on") for k in attrs)
        assert "javascript:" not in (attrs.get("href") or "")
    shown = "".join(page.text)
    for needle in ('<script>alert("md")</script>', "<img src=x onerror=alert(1)>", "alert(6)", "<b>x.png"):
        assert needle in shown
    assert [
        ["cell", "value"],
        ["<script>alert(3)</script>", '</table><iframe src="http://example.com"></iframe>'],
    ] in (page.tables)


def test_folder_without_manifest_still_gives_a_page_with_a_note(tmp_path):
    folder = tmp_path / "old-run"
    folder.mkdir()
    (folder / "ilc.md").write_text(TABLE_MD)
    (folder / "ilc_trials.png").write_bytes(_figure_bytes("png"))
    (folder / "config.json").write_text('{"trials": 4}')
    page = _Page(build_report(folder).read_text())
    shown = " ".join(page.text)
    assert "no manifest.json" in shown
    assert "unknown (no manifest)" in shown
    assert '{"trials": 4}' in shown
    for table in md_tables(TABLE_MD):
        assert table in page.tables
    assert linked(page, folder) == [(folder / "ilc_trials.png").resolve()]


def test_folder_without_manifest_shows_experiment_subfolders_and_skips_others(tmp_path):
    root = tmp_path / "rep"
    write_experiment(root / "table4", manifest=False)
    write_experiment(root / "ilc", "ilc")
    (root / "table4" / "checkpoint").mkdir()
    (root / "table4" / "checkpoint" / "tuning.json").write_text("{}")
    page = _Page(build_report(root).read_text())
    assert [a["id"] for t, a in page.tags if t == "section"] == ["exp-ilc", "exp-table4"]
    assert "No manifest.json in this experiment's folder" in " ".join(page.text)


def test_listed_experiment_without_folder_is_a_note(tmp_path):
    root = write_reproduce(tmp_path / "rep", names=("table4",))
    manifest = json.loads((root / "manifest.json").read_text())
    manifest["experiments"] = ["table4", "fig3", "../outside"]
    (root / "manifest.json").write_text(json.dumps(manifest))
    shown = " ".join(_Page(build_report(root).read_text()).text)
    assert "lists the experiment 'fig3', but its folder is missing" in shown
    assert "'../outside', which lies outside the results folder" in shown


def test_unreadable_manifest_is_a_note_not_a_crash(tmp_path):
    folder = write_experiment(tmp_path / "exp")
    (folder / "manifest.json").write_text("{not json")
    assert "manifest.json could not be read" in build_report(folder).read_text()


def test_large_csv_is_cut_with_a_note(tmp_path):
    folder = write_experiment(tmp_path / "exp")
    rows = "\n".join(f"{i},{i * i}" for i in range(500))
    (folder / "big.csv").write_text("i,i2\n" + rows + "\n")
    page = _Page(build_report(folder).read_text())
    big = [t for t in page.tables if t and t[0] == ["i", "i2"]]
    assert len(big) == 1 and len(big[0]) == MAX_CSV_ROWS + 1
    assert big[0][-1] == [str(MAX_CSV_ROWS - 1), str((MAX_CSV_ROWS - 1) ** 2)]
    assert f"Showing the first {MAX_CSV_ROWS} of 500 rows" in " ".join(page.text)


def test_npz_arrays_are_listed_from_their_headers(tmp_path):
    page = _Page(build_report(write_experiment(tmp_path / "exp")).read_text())
    rows = [r for t in page.tables for r in t]
    assert ["q", "(5, 6)", "float64"] in rows and ["t", "(5,)", "float64"] in rows


def test_markdown_images_are_embedded_or_shown_as_text(tmp_path):
    folder = write_experiment(tmp_path / "exp")
    (folder / "figs.md").write_text(
        "![reference](fig8_reference.png)\n\n![remote](http://example.com/a.png)\n"
    )
    text = build_report(folder).read_text()
    page = _Page(text)
    assert linked(page, folder).count((folder / "fig8_reference.png").resolve()) == 2
    assert "[image 'http://example.com/a.png' not shown" in " ".join(page.text)


def test_out_option_and_report_page_not_listed_as_a_file(tmp_path):
    folder = write_experiment(tmp_path / "exp")
    first = build_report(folder)
    assert first == folder / "report.html"
    second = build_report(folder, out=tmp_path / "pages" / "exp.html")
    assert second.is_file()
    assert "report.html (" in second.read_text()
    assert "report.html (" not in build_report(folder).read_text()


def test_missing_folder_file_and_empty_folder_raise_results_error(tmp_path):
    with pytest.raises(ResultsError, match="does not exist; give the folder a run wrote"):
        build_report(tmp_path / "nope")
    (tmp_path / "a.txt").write_text("x")
    with pytest.raises(ResultsError, match="is a file, not a results folder"):
        build_report(tmp_path / "a.txt")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ResultsError, match="holds nothing to report"):
        build_report(tmp_path / "empty")


def test_real_ilc_run_gives_its_table_and_figure(ilc_run):
    page = _Page(build_report(ilc_run, out=ilc_run.parent / "ilc.html").read_text())
    for table in md_tables((ilc_run / "ilc.md").read_text()):
        assert table in page.tables
    assert linked(page, ilc_run.parent) == [(ilc_run / "ilc_trials.png").resolve()]


# --- the 3D view ----------------------------------------------------------------------------------
def write_view(folder: Path, frames: int = 6) -> Path:
    """A real ``view3d.json`` (and ``animation.gif``) of the xArm6 moving, as table4 writes them."""
    from armtune.plotting.animation import animate_run
    from armtune.robot import xarm6

    robot = xarm6()
    t = np.linspace(0.0, 1.0, 10 * frames)
    q_ref = robot.configurations["ready"] + 0.5 * np.sin(np.outer(t, [2.0, 1.0, 1.0, 1.5, 1.0, 3.0]))
    animate_run(robot, t, q_ref + 0.03, q_ref, folder / "animation.gif", stride=10, size=96, title="PD")
    return folder / "view3d.json"


class _Scripts(HTMLParser):
    def __init__(self, text: str) -> None:
        super().__init__(convert_charrefs=False)
        self.scripts: list[tuple[dict[str, str | None], str]] = []
        self._open: dict[str, str | None] | None = None
        self.feed(text)

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if tag == "script":
            self._open = dict(attrs)
            self.scripts.append((self._open, ""))

    def handle_data(self, data: str) -> None:
        if self._open is not None:
            self.scripts[-1] = (self._open, self.scripts[-1][1] + data)

    def handle_endtag(self, tag: str) -> None:
        if tag == "script":
            self._open = None


def _csp(text: str) -> str:
    return next(
        a for t, a in _Page(text).tags if t == "meta" and a.get("http-equiv") == "Content-Security-Policy"
    )["content"]


def test_view3d_is_embedded_and_only_its_script_may_run(tmp_path):
    import hashlib

    folder = write_experiment(tmp_path / "exp")
    view = json.loads(write_view(folder).read_text())
    text = build_report(folder).read_text()
    scripts = _Scripts(text).scripts
    data = [body for attrs, body in scripts if attrs.get("type") == "application/json"]
    code = [body for attrs, body in scripts if attrs.get("type") is None]
    assert len(data) == 1 and len(code) == 1
    shown = json.loads(data[0])
    for key in ("t", "points", "ghost", "path_ref"):
        np.testing.assert_array_equal(shown[key], view[key])
    digest = base64.b64encode(hashlib.sha256(code[0].encode()).digest()).decode()
    csp = _csp(text)
    assert f"script-src 'sha256-{digest}'" in csp
    assert csp.count("script-src") == 1 and "'unsafe-eval'" not in csp
    assert linked(_Page(text), folder).count((folder / "animation.gif").resolve()) == 1


def test_hostile_or_broken_view3d_cannot_inject_markup(tmp_path):
    folder = write_experiment(tmp_path / "exp")
    path = write_view(folder)
    view = json.loads(path.read_text())
    view["title"] = "</script><script>alert(1)</script><!--"
    path.write_text(json.dumps(view))
    text = build_report(folder).read_text()
    scripts = _Scripts(text).scripts
    assert len(scripts) == 2
    body = next(b for a, b in scripts if a.get("type") == "application/json")
    assert "<" not in body and json.loads(body)["title"] == view["title"]
    view["points"][0][0][0] = "alert(2)"
    path.write_text(json.dumps(view))
    text = build_report(folder).read_text()
    assert "<script" not in text and "script-src" not in _csp(text)
    assert "view3d.json could not be shown" in " ".join(_Page(text).text)


# --- CLI ------------------------------------------------------------------------------------------
def test_cli_report_prints_the_page(tmp_path):
    folder = write_experiment(tmp_path / "exp")
    result = CliRunner().invoke(app, ["report", str(folder)])
    assert result.exit_code == 0, result.output
    assert result.stdout.strip() == str(folder / "report.html")
    out = tmp_path / "elsewhere.html"
    result = CliRunner().invoke(app, ["report", str(folder), "--out", str(out)])
    assert result.exit_code == 0 and out.is_file()


def test_cli_report_missing_folder_is_one_line_and_status_2(tmp_path):
    result = CliRunner().invoke(app, ["report", str(tmp_path / "nope")])
    assert result.exit_code == 2
    assert "does not exist" in result.output
    assert "Traceback" not in result.output
    assert len(result.output.strip().splitlines()) == 1


# --- headless Chromium ----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def ilc_run(tmp_path_factory):
    """A real ILC run (two trials) with the manifest and config.toml the results contract adds."""
    from armtune.experiments.ilc import ILCConfig, run_ilc

    out = tmp_path_factory.mktemp("real") / "ilc"
    run_ilc(out, ILCConfig().override({"learning": {"trials": 2}}))
    (out / "manifest.json").write_text(json.dumps(_manifest("ilc-v1", armtune_version=__version__)))
    (out / "config.toml").write_text('experiment = "ilc-v1"\ntrials = 2\n')
    return out


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser"):
        if path := shutil.which(name):
            return path
    return None


class Browser:
    """Headless Chromium driven over the DevTools protocol (one page, every console message kept)."""

    FLAGS = (
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--remote-debugging-port=0",
        "--window-size=1280,900",
    )

    def __init__(self, binary: str, profile: Path) -> None:
        from websockets.sync.client import connect

        self.log = profile.parent / "chromium.log"
        with open(self.log, "wb") as fh:
            self.proc = subprocess.Popen(
                [binary, *self.FLAGS, f"--user-data-dir={profile}", "about:blank"],
                stdout=fh,
                stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL,
            )
        port_file = profile / "DevToolsActivePort"
        deadline = time.monotonic() + 60
        while not (port_file.is_file() and port_file.read_text().count("\n") >= 1):
            if self.proc.poll() is not None or time.monotonic() > deadline:
                self.close()
                raise RuntimeError(f"chromium did not start: {self.log.read_text(errors='replace')[-2000:]}")
            time.sleep(0.1)
        port = int(port_file.read_text().split()[0])
        opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))
        targets: list[dict[str, Any]] = []
        while not targets and time.monotonic() < deadline:
            with opener.open(f"http://127.0.0.1:{port}/json/list", timeout=10) as r:
                targets = [t for t in json.load(r) if t.get("type") == "page"]
            time.sleep(0.05)
        self._stack = contextlib.ExitStack()
        url = targets[0]["webSocketDebuggerUrl"]
        self.ws = self._stack.enter_context(connect(url, max_size=None, proxy=None, open_timeout=30))
        self.events: list[dict[str, Any]] = []
        self._id = 0
        for domain in ("Runtime", "Log", "Page"):
            self.call(f"{domain}.enable")

    def call(self, method: str, timeout: float = 60.0, **params: Any) -> dict[str, Any]:
        self._id += 1
        self.ws.send(json.dumps({"id": self._id, "method": method, "params": params}))
        deadline = time.monotonic() + timeout
        while True:
            msg = json.loads(self.ws.recv(timeout=max(deadline - time.monotonic(), 0.01)))
            if msg.get("id") == self._id:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})
            self.events.append(msg)

    def wait_for(self, event: str, timeout: float = 60.0) -> None:
        deadline = time.monotonic() + timeout
        while not any(e.get("method") == event for e in self.events):
            self.events.append(json.loads(self.ws.recv(timeout=max(deadline - time.monotonic(), 0.01))))

    def evaluate(self, expression: str) -> Any:
        res = self.call("Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in res:
            raise RuntimeError(f"evaluating {expression!r}: {res['exceptionDetails']}")
        return res["result"].get("value")

    def load(self, path: Path) -> None:
        self.events.clear()
        self.call("Page.navigate", url=path.resolve().as_uri())
        self.wait_for("Page.loadEventFired")
        self.evaluate("new Promise(r => setTimeout(r, 300))")

    def errors(self) -> list[str]:
        """Console errors and assertions, uncaught exceptions, and error log entries (CSP, loading)."""
        found = []
        for e in self.events:
            method, p = e.get("method"), e.get("params", {})
            if method == "Runtime.exceptionThrown":
                found.append(f"exception: {p['exceptionDetails'].get('text')}")
            elif method == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
                found.append(f"console.{p['type']}: {[a.get('value') for a in p.get('args', [])]}")
            elif method == "Log.entryAdded" and p["entry"].get("level") == "error":
                found.append(f"log ({p['entry'].get('source')}): {p['entry'].get('text')}")
        return found

    def screenshot(self) -> tuple[bytes, int, int]:
        size = self.call("Page.getLayoutMetrics")["cssContentSize"]
        w, h = int(size["width"]), int(size["height"])
        shot = self.call(
            "Page.captureScreenshot",
            format="png",
            captureBeyondViewport=True,
            clip={"x": 0, "y": 0, "width": w, "height": h, "scale": 1},
        )
        return base64.b64decode(shot["data"]), w, h

    def close(self) -> None:
        if getattr(self, "_stack", None) is not None:
            self._stack.close()
        self.proc.terminate()
        try:
            self.proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    binary = _chromium()
    if binary is None:
        pytest.skip(
            "chromium is not installed: the report's browser test needs Debian's chromium "
            "(apt-get install -y chromium chromium-driver)"
        )
    pytest.importorskip("websockets.sync.client", reason="the browser test needs websockets (the dev extras)")
    b = Browser(binary, tmp_path_factory.mktemp("chromium") / "profile")
    yield b
    b.close()


INSPECT = """(() => ({
  images: Array.from(document.images).map(i => ({alt: i.alt, complete: i.complete, w: i.naturalWidth,
    h: i.naturalHeight, box: i.getBoundingClientRect().toJSON()})),
  tables: Array.from(document.querySelectorAll('.md table')).map(t => ({
    rows: Array.from(t.rows).map(r => Array.from(r.cells).map(c => c.textContent.trim())),
    box: t.getBoundingClientRect().toJSON()})),
  sections: Array.from(document.querySelectorAll('section')).map(s => s.id),
  resources: performance.getEntriesByType('resource').map(e => e.name),
  scroll: [window.scrollX, window.scrollY],
}))()"""


def _distinct_colours(image: Any) -> int:
    colours = image.convert("RGB").getcolors(maxcolors=1 << 24)
    return len(colours)


def test_report_in_headless_chromium(browser, ilc_run, tmp_path):
    from PIL import Image

    root = write_reproduce(tmp_path / "rep", names=("table4",))
    shutil.copytree(ilc_run, root / "ilc")
    manifest = json.loads((root / "manifest.json").read_text())
    manifest["experiments"] = ["ilc", "table4"]
    (root / "manifest.json").write_text(json.dumps(manifest))
    page = build_report(root)
    browser.load(page)
    assert browser.errors() == []
    info = browser.evaluate(INSPECT)
    assert info["sections"] == ["exp-summary", "exp-ilc", "exp-table4"]
    assert info["resources"] == []
    n_figures = len(list(root.rglob("*.png"))) + len(list(root.rglob("*.svg")))
    assert len(info["images"]) == n_figures == 3
    for img in info["images"]:
        assert img["complete"] and img["w"] > 0 and img["h"] > 0, img
    expected = [md_tables((root / "summary.md").read_text())]
    expected += [md_tables(p.read_text()) for p in sorted((root / "ilc").glob("*.md"))]
    expected += [md_tables(TABLE_MD)]
    assert [t["rows"] for t in info["tables"]] == [t for group in expected for t in group]

    png, w, h = browser.screenshot()
    (tmp_path / "report.png").write_bytes(png)
    shot = Image.open(io.BytesIO(png))
    assert shot.size == (w, h)
    assert w >= 1200 and h > 2000
    assert _distinct_colours(shot) > 500
    for thing in [*info["images"], *(t for t in info["tables"])]:
        box = thing["box"]
        crop = shot.crop(
            (int(box["x"]), int(box["y"] + info["scroll"][1]), int(box["right"]), int(box["bottom"]))
        )
        assert crop.size[0] > 50 and crop.size[1] > 30, box
        assert _distinct_colours(crop) > 8, box


def test_browser_harness_sees_errors_and_broken_images(browser, tmp_path):
    bad = tmp_path / "bad.html"
    bad.write_text(
        "<!DOCTYPE html><html><head><title>bad</title></head><body>"
        '<img src="missing.png"><script>console.error("boom"); undefined_function();</script></body></html>'
    )
    browser.load(bad)
    errors = browser.errors()
    assert any("boom" in e for e in errors), errors
    assert any("exception" in e for e in errors), errors
    assert any("missing.png" in e or "ERR_FILE_NOT_FOUND" in e for e in errors), errors
    assert browser.evaluate("document.images[0].naturalWidth") == 0


VIEW_PIXELS = """(() => {
  const c = document.querySelector('.view3d canvas');
  const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
  let ink = 0, arm = 0;
  for (let k = 0; k < d.length; k += 4) {
    if (d[k] < 235 || d[k + 1] < 235 || d[k + 2] < 235) ink++;
    if (d[k + 2] - d[k] > 60) arm++;
  }
  const box = c.getBoundingClientRect();
  return {ink, arm, w: c.width, h: c.height, label: document.querySelector('.view3d output').textContent,
          box: [box.x, box.y + window.scrollY, box.width, box.height], data: c.toDataURL()};
})()"""


def test_view3d_renders_and_moves_in_headless_chromium(browser, tmp_path):
    from PIL import Image

    folder = write_experiment(tmp_path / "exp")
    view = json.loads(write_view(folder, frames=8).read_text())
    page = build_report(folder)
    browser.load(page)
    assert browser.errors() == []
    first = browser.evaluate(VIEW_PIXELS)
    assert (first["w"], first["h"]) == (720, 520)
    assert first["arm"] > 2000 and first["ink"] > first["arm"]
    assert first["label"] == f"t = {view['t'][0]:.2f} s"
    images = browser.evaluate("Array.from(document.images).map(i => [i.alt, i.complete, i.naturalWidth])")
    assert ["animation.gif", True, 96] in images and all(ok and w > 0 for _, ok, w in images)
    browser.evaluate(
        "(() => { const s = document.querySelector('.view3d input'); s.value = '7'; "
        "s.dispatchEvent(new Event('input')); })()"
    )
    moved = browser.evaluate(VIEW_PIXELS)
    assert moved["label"] == f"t = {view['t'][7]:.2f} s" and moved["data"] != first["data"]
    vx, vy = browser.evaluate(
        "(() => { const c = document.querySelector('.view3d canvas'); c.scrollIntoView(); "
        "const r = c.getBoundingClientRect(); return [r.x + r.width / 2, r.y + r.height / 2]; })()"
    )
    for kind, dx in (("mousePressed", 0), ("mouseMoved", 40), ("mouseMoved", 80), ("mouseReleased", 80)):
        browser.call(
            "Input.dispatchMouseEvent", type=kind, x=vx + dx, y=vy, button="left", buttons=1, clickCount=1
        )
    turned = browser.evaluate(VIEW_PIXELS)
    assert turned["data"] != moved["data"] and turned["arm"] > 2000
    assert browser.errors() == []
    x, y, w, h = first["box"]
    shot = browser.call(
        "Page.captureScreenshot",
        format="png",
        captureBeyondViewport=True,
        clip={"x": x, "y": y, "width": w, "height": h + 40, "scale": 1},
    )
    png = base64.b64decode(shot["data"])
    (tmp_path / "view3d.png").write_bytes(png)
    assert _distinct_colours(Image.open(io.BytesIO(png))) > 50
