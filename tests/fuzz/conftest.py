"""The fuzz suite: a campaign larger than CI's is marked ``slow``; what the inputs gave is written to the
file ``ARMTUNE_FUZZ_REPORT`` names (if set)."""

from __future__ import annotations

import pytest

from tests.fuzzing import CI_EXAMPLES, campaign, write_tally


def pytest_collection_modifyitems(config, items):
    if (campaign() or 0) > max(CI_EXAMPLES.values()):
        for item in items:
            if "tests/fuzz/" in item.nodeid.replace("\\", "/"):
                item.add_marker(pytest.mark.slow)


def pytest_sessionfinish(session, exitstatus):
    write_tally()
