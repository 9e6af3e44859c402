"""An experiment's public run function, declared once from its config model, its computation and the
writer of its tables and figures: the results folder, the default config, the progress notes."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TypeVar

from armtune.tuning.recipes import Table4Progress

__all__ = ["Note", "declare_run"]

C = TypeVar("C")
R = TypeVar("R")
#: What a computation reports its stages through.
Note = Callable[[Table4Progress], Any]


def declare_run(
    name: str,
    default: Callable[[], C],
    compute: Callable[[C, Path, bool, Note], R],
    write: Callable[[R, bool, tuple[str, ...]], None],
    doc: str,
) -> Callable[..., R]:
    """The function ``name(out_dir, config=None, *, resume=False, figures=True, progress=None,
    extra_formats=())`` of an experiment.

    Parameters
    ----------
    name : str
        The function's name.
    default : callable
        The default config (the config model, called with no arguments).
    compute : callable
        ``compute(cfg, out, resume, note)``: everything the experiment computes, its result.
    write : callable
        ``write(result, figures, extra_formats)``: its tables and, with ``figures``, its figures.
    doc : str
        The function's docstring.
    """

    def run(
        out_dir: str | Path,
        config: C | None = None,
        *,
        resume: bool = False,
        figures: bool = True,
        progress: Note | None = None,
        extra_formats: Sequence[str] = (),
    ) -> R:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        note = progress or (lambda p: None)
        res = compute(default() if config is None else config, out, resume, note)
        note(Table4Progress("writing tables and figures"))
        write(res, figures, tuple(extra_formats))
        return res

    run.__name__ = run.__qualname__ = name
    run.__doc__ = doc
    return run
