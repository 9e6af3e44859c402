"""An experiment's files declared once: the tables it writes (by file name) and the figures it draws,
written by one writer that also keeps the config and lists every file in the result's ``files``."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from armtune._io import atomic_write_json, atomic_write_text

__all__ = ["files_writer"]

#: ``tables(result)``: per file name, its content (``.json``: a JSON value; ``.npz``: the arrays by
#: name; any other: the text).
Tables = Callable[[Any], Mapping[str, Any]]
#: ``figures(result, extra_formats)``: per figure key, the path of the PNG written.
Figures = Callable[[Any, tuple[str, ...]], Mapping[str, Path]]


def files_writer(
    tables: Tables, figures: Figures | None = None
) -> Callable[[Any, bool, tuple[str, ...]], None]:
    """The ``write(result, figures, extra_formats)`` of :func:`~armtune.campaign.runs.declare_run`
    for an experiment whose result has ``config``, ``out_dir`` and ``files``.

    It writes ``config.json`` (the config, JSON mode), then every file of ``tables(result)`` into
    ``out_dir`` (atomically; ``.npz`` compressed), then, when asked, the figures; every path lands in
    ``result.files`` under its file name (figures under their key).
    """

    def write(res: Any, draw: bool, extra_formats: tuple[str, ...]) -> None:
        out = Path(res.out_dir)
        res.files["config.json"] = atomic_write_json(out / "config.json", res.config.model_dump(mode="json"))
        for name, content in tables(res).items():
            if name.endswith(".npz"):
                np.savez_compressed(out / name, **content)
                res.files[name] = out / name
            elif name.endswith(".json"):
                res.files[name] = atomic_write_json(out / name, content)
            else:
                res.files[name] = atomic_write_text(out / name, content)
        if draw and figures is not None:
            res.files.update(figures(res, extra_formats))

    return write
