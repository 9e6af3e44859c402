"""A stopped resumable command: one line saying how to resume, and the stop's exit status."""

import pytest
import typer

from armtune.cli.app import saved_on_stop
from armtune.errors import Terminated


@pytest.mark.parametrize(("stop", "status"), [(KeyboardInterrupt, 130), (Terminated, 143)])
def test_a_stop_prints_the_resume_command_and_exits_with_its_status(capsys, stop, status):
    with pytest.raises(typer.Exit) as exited, saved_on_stop("armtune tune --out results/x"):
        raise stop()
    assert exited.value.exit_code == status
    err = " ".join(capsys.readouterr().err.split())  # rich wraps the line at the console width
    assert err == (
        "stopped; the evaluations so far are saved. Resume with: armtune tune --out results/x --resume "
        "(and the same options)"
    )


def test_a_run_that_is_not_stopped_passes_through():
    with saved_on_stop("armtune tune --out results/x"):
        value = 1 + 1
    assert value == 2


@pytest.mark.parametrize(("stop", "status"), [(KeyboardInterrupt, 130), (Terminated, 143)])
def test_a_stopped_tune_file_exits_with_its_status(monkeypatch, capsys, stop, status):
    import armtune.results.tunefile as tunefile
    from armtune.cli.tune import _tune_file

    def stopped(*args, **kwargs):
        raise stop()

    monkeypatch.setattr(tunefile, "tune_file", stopped)
    with pytest.raises(typer.Exit) as exited:
        _tune_file("arm.toml", "results/x", resume=False)
    assert exited.value.exit_code == status
    err = " ".join(capsys.readouterr().err.split())  # the progress bar shares stderr
    assert err.startswith("stopped; resume with: armtune tune arm.toml --out results/x --resume")
