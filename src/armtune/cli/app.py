"""The ``armtune`` application: the Typer app, its global options and the one-line error policy.

Every :class:`~armtune.errors.ArmtuneError`, and a file the system refuses to read or write, becomes one
line on stderr and exit status 2; ``--debug`` shows the traceback instead. SIGTERM stops a command as
Ctrl-C does (exit status 143; Ctrl-C: 130).
"""

from __future__ import annotations

import errno
import functools
import inspect
import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, TypeVar

import typer
from rich.console import Console
from rich.markup import escape

from armtune._version import __version__
from armtune.errors import ArmtuneError, Terminated

app = typer.Typer(
    name="armtune",
    help="Robot-arm trajectory tracking: model, simulate, control and tune (the I-DBO fuzzy-PD paper).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
console = Console()
err_console = Console(stderr=True)
_STATE: dict[str, bool] = {"debug": False}

F = TypeVar("F", bound=Callable[..., Any])


def handle_errors(func: F) -> F:
    """Turn library errors into one line and exit status 2 (a traceback only with ``--debug``), and
    SIGTERM during the command into :class:`~armtune.errors.Terminated` (handled as Ctrl-C)."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        main = threading.current_thread() is threading.main_thread()
        previous = signal.signal(signal.SIGTERM, _terminate) if main else None
        try:
            return func(*args, **kwargs)
        except ArmtuneError as exc:
            if _STATE["debug"]:
                raise
            err_console.print(f"[bold red]error:[/] {escape(str(exc))}", highlight=False, soft_wrap=True)
            raise typer.Exit(2) from None
        except OSError as exc:
            if _STATE["debug"]:
                raise
            err_console.print(
                f"[bold red]error:[/] {escape(os_error_line(exc))}", highlight=False, soft_wrap=True
            )
            raise typer.Exit(2) from None
        except KeyboardInterrupt as exc:
            err_console.print(stop_word(exc), highlight=False)
            raise typer.Exit(stop_status(exc)) from None
        finally:
            if main:
                signal.signal(signal.SIGTERM, previous)

    return wrapper  # type: ignore[return-value]


def os_error_line(exc: OSError) -> str:
    """One line for a file the system refused: the file, the reason and the errno's name."""
    code = errno.errorcode.get(exc.errno or 0, "")
    what = f"{exc.strerror or exc}" + (f" ({code})" if code else "")
    return f"{exc.filename}: {what}" if exc.filename else what


def stop_word(exc: BaseException) -> str:
    """``terminated`` for SIGTERM, ``interrupted`` for Ctrl-C."""
    return "terminated" if isinstance(exc, Terminated) else "interrupted"


def stop_status(exc: BaseException) -> int:
    """The exit status of a stopped command: 143 for SIGTERM (128 + 15), 130 for Ctrl-C (128 + 2)."""
    return 128 + (signal.SIGTERM if isinstance(exc, Terminated) else signal.SIGINT)


@contextmanager
def saved_on_stop(resume: str) -> Iterator[None]:
    """Stop a resumable command on Ctrl-C or SIGTERM: one line saying its evaluations are saved and the
    command ``resume`` that continues it, then the stop's exit status (:func:`stop_status`)."""
    try:
        yield
    except KeyboardInterrupt as exc:
        err_console.print(
            f"stopped; the evaluations so far are saved. Resume with: {resume} "
            "--resume (and the same options)"
        )
        raise typer.Exit(stop_status(exc)) from None


def _terminate(signum: int, frame: Any) -> None:
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # a second SIGTERM ends the process at once
    raise Terminated()


def _version_callback(value: bool) -> None:
    if value:
        console.print(f"armtune {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: bool = typer.Option(
        False, "--version", callback=_version_callback, is_eager=True, help="Print the version and exit."
    ),
    debug: bool = typer.Option(False, "--debug", help="Show tracebacks instead of one-line errors."),
) -> None:
    """armtune command line."""
    _STATE["debug"] = debug


def literal_help(typer_app: typer.Typer, seen: set[int] | None = None) -> None:
    """Show the help texts of every command of ``typer_app`` as written.

    Rich reads a bracket that starts with a lower-case letter as a style tag, so the units of the help
    texts (``[kg m^2]``, ``[deg]``) and the config sections they name (``[controller]``) would vanish
    from ``--help``; this escapes them in the commands' docstrings and their options' help, once each
    (commands share option declarations), after every command is registered.
    """
    seen = set() if seen is None else seen
    for cmd in typer_app.registered_commands:
        if cmd.callback is None:
            continue
        cmd.help = escape(cmd.help or inspect.getdoc(cmd.callback) or "")
        for param in inspect.signature(cmd.callback).parameters.values():
            for info in (param.default, *getattr(param.annotation, "__metadata__", ())):
                if isinstance(info, typer.models.ParameterInfo) and info.help and id(info) not in seen:
                    seen.add(id(info))
                    info.help = escape(info.help)
    for group in typer_app.registered_groups:
        if group.typer_instance is not None:
            literal_help(group.typer_instance, seen)
