"""The declared files of an experiment against what lands on disk."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from armtune.experiments.outputs import files_writer


def test_files_writer_writes_every_declared_file(tmp_path):
    @dataclass
    class Config:
        def model_dump(self, mode: str) -> dict:
            return {"mode": mode}

    @dataclass
    class Result:
        config: Config
        out_dir: Path
        files: dict = field(default_factory=dict)

    def tables(res):
        return {"a.md": "# A\n", "b.json": {"x": np.arange(3)}, "c.npz": {"q": np.eye(2)}}

    drawn = []
    res = Result(Config(), tmp_path)
    write = files_writer(tables, lambda r, fmt: drawn.append(fmt) or {"fig": tmp_path / "fig.png"})
    write(res, False, ())
    assert json.loads((tmp_path / "config.json").read_text()) == {"mode": "json"}
    assert (tmp_path / "a.md").read_text() == "# A\n"
    assert json.loads((tmp_path / "b.json").read_text()) == {"x": [0, 1, 2]}
    np.testing.assert_array_equal(np.load(tmp_path / "c.npz")["q"], np.eye(2))
    assert sorted(res.files) == ["a.md", "b.json", "c.npz", "config.json"] and drawn == []
    write(res, True, ("svg",))
    assert drawn == [("svg",)] and res.files["fig"] == tmp_path / "fig.png"
