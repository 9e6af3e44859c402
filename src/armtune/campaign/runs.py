"""An experiment's public run function, declared once from its config model, its computation and the
writer of its files: the results folder, the default config, the progress notes and the docstring."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TypeVar

from armtune.tuning.recipes import Table4Progress

__all__ = ["PROGRESS_DOC", "Note", "declare_run", "run_doc"]

C = TypeVar("C")
R = TypeVar("R")
#: What a computation reports its stages through.
Note = Callable[[Any], Any]
#: The docstring's ``progress`` of a run that reports :class:`~armtune.tuning.recipes.Table4Progress`.
PROGRESS_DOC = (
    "Called with :class:`~armtune.tuning.recipes.Table4Progress` at every stage and tuning iteration."
)


def run_doc(summary: str, config: str, default: str, resume: str | None, progress: str = PROGRESS_DOC) -> str:
    """The numpydoc docstring of a run function of :func:`declare_run`: ``summary``, then the
    parameters, with the config class's name ``config``, what the default config holds, what ``resume``
    continues from its checkpoints (None: a run without checkpoints) and what ``progress`` is called
    with."""
    resumes = (
        f"Continue {resume} (bit-identical end result)." if resume else "Ignored: the run has no checkpoint."
    )
    return f"""{summary}

    Parameters
    ----------
    out_dir : str or Path
        Results folder (created).
    config : {config}, optional
        Defaults: {default}.
    resume : bool
        {resumes}
    figures : bool
        Write the PNG figures.
    progress : callable, optional
        {progress}
    extra_formats : sequence of str
        Further figure formats written beside each PNG, e.g. ``("svg",)``.
    """


def declare_run(
    name: str,
    default: type[C],
    compute: Callable[[C, Path, bool, Note], R],
    write: Callable[[R, bool, tuple[str, ...]], None],
    *,
    summary: str,
    defaults: str,
    resume: str | None,
    progress: str = PROGRESS_DOC,
    writing: Any = Table4Progress("writing tables and figures"),
) -> Callable[..., R]:
    """The function ``name(out_dir, config=None, *, resume=False, figures=True, progress=None,
    extra_formats=())`` of an experiment.

    Parameters
    ----------
    name : str
        The function's name.
    default : type
        The config model (called with no arguments: the default config).
    compute : callable
        ``compute(cfg, out, resume, note)``: everything the experiment computes, its result.
    write : callable
        ``write(result, figures, extra_formats)``: its files and, with ``figures``, its figures
        (:func:`~armtune.experiments.outputs.files_writer`).
    summary, defaults, resume, progress : str
        The docstring's parts (:func:`run_doc`): its first line, what the default config holds, what
        ``resume`` continues (None: the run has no checkpoint), what ``progress`` is called with.
    writing : object
        The note passed to ``progress`` before the files are written.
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
        note(writing)
        write(res, figures, tuple(extra_formats))
        return res

    run.__name__ = run.__qualname__ = name
    run.__doc__ = run_doc(summary, default.__name__, defaults, resume, progress)
    return run
