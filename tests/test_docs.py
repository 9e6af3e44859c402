"""The documentation: the Sphinx site builds with warnings as errors, and every code sample runs.

A page's fenced ``python`` blocks run in order in one namespace, in a fresh working folder; each line of
its ``bash`` blocks that starts with ``armtune `` runs there too, in document order between the Python
blocks, and must exit with status 0. A line ending in ``# not run in tests`` is skipped: it is kept for
commands that take minutes (a whole reproduce), and the test counts them so that they stay few.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
from markdown_it import MarkdownIt

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = [ROOT / "README.md", *sorted(DOCS.glob("*.md"))]
SKIP = "# not run in tests"
MAX_SKIPPED = 3


@dataclass(frozen=True)
class Sample:
    """One runnable piece of a page: a Python block or one ``armtune`` command line."""

    kind: str  # "python" or "armtune"
    code: str
    line: int  # 1-based line of the page where it starts


def samples(page: Path) -> tuple[list[Sample], list[str]]:
    """The runnable samples of a page in document order, and the ``armtune`` lines it skips."""
    tokens = MarkdownIt("commonmark").parse(page.read_text(encoding="utf-8"))
    out: list[Sample] = []
    skipped: list[str] = []
    for tok in tokens:
        if tok.type != "fence" or tok.map is None:
            continue
        lang = tok.info.strip().split()[0] if tok.info.strip() else ""
        first = tok.map[0] + 2
        if lang == "python":
            out.append(Sample("python", tok.content, first))
        elif lang == "bash":
            for k, line in enumerate(tok.content.splitlines()):
                stripped = line.strip()
                if not stripped.startswith("armtune "):
                    continue
                if stripped.endswith(SKIP):
                    skipped.append(f"{page.name}:{first + k}: {stripped}")
                    continue
                out.append(Sample("armtune", stripped, first + k))
    return out, skipped


RUNNABLE = [p for p in PAGES if samples(p)[0]]


def test_pages_have_samples_and_few_exceptions():
    assert any(p.name == "README.md" for p in RUNNABLE)
    skipped = [s for p in PAGES for s in samples(p)[1]]
    assert len(skipped) <= MAX_SKIPPED, "\n".join(skipped)
    assert all("armtune reproduce" in s for s in skipped), "\n".join(skipped)


def test_sample_collection_reads_blocks_in_order(tmp_path):
    page = tmp_path / "p.md"
    page.write_text(
        "# T\n\n```python\nx = 1\n```\n\n```bash\npip install x\narmtune info\n"
        f"armtune reproduce  {SKIP}\n```\n\n```text\narmtune no\n```\n\n```python\ny = x\n```\n"
    )
    found, skipped = samples(page)
    assert [(s.kind, s.code.strip(), s.line) for s in found] == [
        ("python", "x = 1", 4),
        ("armtune", "armtune info", 9),
        ("python", "y = x", 18),
    ]
    assert skipped == [f"p.md:10: armtune reproduce  {SKIP}"]


def test_docs_build_without_warnings(tmp_path):
    cmd = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", "-q"]
    cmd += ["-d", str(tmp_path / "doctrees"), str(DOCS), str(tmp_path / "html")]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert (tmp_path / "html" / "index.html").is_file()
    unresolved = []
    for page in DOCS.glob("*.md"):
        html = (tmp_path / "html" / f"{page.stem}.html").read_text(encoding="utf-8")
        for link, name in re.findall(
            r'(<a [^>]*>)?<code class="xref py[^"]*"><span class="pre">([^<]*)', html
        ):
            if not link:
                unresolved.append(f"{page.name}: {name}")
    assert not unresolved, "Python cross-references of the pages that resolve to nothing:\n" + "\n".join(
        unresolved
    )


def test_a_broken_cross_reference_fails_the_build(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    (src / "conf.py").write_text((DOCS / "conf.py").read_text())
    (src / "index.md").write_text("# Home\n\n```{toctree}\n:glob:\n\n*\n```\n")
    (src / "page.md").write_text("# Page\n\nSee [the missing page](missing.md) and [home](index.md).\n")
    cmd = [
        sys.executable,
        "-m",
        "sphinx",
        "-W",
        "--keep-going",
        "-b",
        "html",
        "-q",
        str(src),
        str(tmp_path / "out"),
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, env=_env())
    assert proc.returncode != 0
    assert "missing.md" in proc.stderr and "page.md" in proc.stderr
    (src / "page.md").write_text("# Page\n\nSee [home](index.md).\n")
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, env=_env())
    assert proc.returncode == 0, proc.stderr


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    env["PYTHONPATH"] = str(ROOT / "src") + os.pathsep + env.get("PYTHONPATH", "")
    env["MPLBACKEND"] = "Agg"
    env.setdefault("COLUMNS", "120")
    return env


@pytest.mark.slow
@pytest.mark.parametrize("page", RUNNABLE, ids=[p.name for p in RUNNABLE])
def test_samples_run(page, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    namespace: dict[str, object] = {"__name__": "__docs__"}
    env = _env()
    for sample in samples(page)[0]:
        where = f"{page.name}:{sample.line}"
        if sample.kind == "python":
            exec(compile(sample.code, where, "exec"), namespace)
            continue
        proc = subprocess.run(
            ["bash", "-c", sample.code], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600
        )
        assert proc.returncode == 0, f"{where}: {shlex.quote(sample.code)} exited {proc.returncode}\n" + (
            proc.stdout[-2000:] + proc.stderr[-2000:]
        )
