"""The fuzz suite writes what its inputs gave when ``ARMTUNE_FUZZ_REPORT`` names a file."""

from __future__ import annotations

from tests.fuzzing import write_tally


def pytest_sessionfinish(session, exitstatus):
    write_tally()
