"""campaign.grid: a (cell, seed) grid as one claimed, checkpointed campaign, split back by cell."""

from __future__ import annotations

import numpy as np
import pytest

from armtune.campaign import LocalExecutor
from armtune.campaign.grid import check_workers, decode_record, grid_tasks, run_grid
from armtune.errors import ConfigError, ResultsError

from .helpers import draws

CELLS = [("a", 1), ("a", 2), ("b", 1)]


def _tasks(seeds: int = 3):
    return grid_tasks(
        CELLS,
        seeds,
        99,
        draws,
        lambda cell: {"n": 5 * cell[1], "fail": False, "sleep": 0.0},
        lambda cell, s: f"{cell[0]}-{cell[1]}-s{s}",
    )


def _expected(n: int, s: int, seeds: int = 3) -> float:
    x = np.random.default_rng(np.random.SeedSequence(99).spawn(seeds)[s]).standard_normal(n)
    return float(np.mean(x))


def test_tasks_pair_by_seed_and_records_split_by_cell(tmp_path):
    tasks = _tasks()
    assert [t.id for t in tasks[:4]] == ["a-1-s0", "a-1-s1", "a-1-s2", "a-2-s0"]
    assert [t.seed for t in tasks[:3]] == [(99, 0), (99, 1), (99, 2)] == [t.seed for t in tasks[6:]]
    with LocalExecutor(workers=1) as ex:
        out = run_grid(
            tasks, CELLS, checkpoint=tmp_path / "ck", identity={"k": 1}, what="a test", executor=ex
        )
    assert list(out) == CELLS
    for (_, m), recs in out.items():
        assert [r["mean"] for r in recs] == pytest.approx([_expected(5 * m, s) for s in range(3)], rel=1e-15)
    assert len(list((tmp_path / "ck" / "tasks").glob("*.json"))) == 9


def test_an_existing_grid_is_refused_resumed_or_overwritten(tmp_path):
    ck = tmp_path / "ck"
    first = run_grid(_tasks(), CELLS, checkpoint=ck, identity={"k": 1}, what="a test")
    with pytest.raises(ConfigError, match="a test"):
        run_grid(_tasks(), CELLS, checkpoint=ck, identity={"k": 1}, what="a test")
    with pytest.raises(ConfigError):
        run_grid(_tasks(), CELLS, checkpoint=ck, identity={"k": 2}, what="a test", resume=True)
    assert run_grid(_tasks(), CELLS, checkpoint=ck, identity={"k": 1}, what="a test", resume=True) == first
    assert run_grid(_tasks(), CELLS, checkpoint=ck, identity={"k": 2}, what="a test", overwrite=True) == first


@pytest.mark.parametrize("bad", [0, -1, 1.5, True])
def test_workers_must_be_a_positive_integer(bad):
    with pytest.raises(ConfigError, match=rf"^grid: workers must be a positive integer, got {bad!r}$"):
        check_workers(bad, "grid")
    assert check_workers(3, "grid") == 3


def test_a_malformed_record_is_named_by_its_checkpoint(tmp_path):
    def decode(rec):
        raise ResultsError("field 'x' is missing")

    task = _tasks()[4]
    with pytest.raises(ResultsError) as err:
        decode_record({}, task, tmp_path, decode)
    assert str(err.value) == (
        f"task checkpoint {tmp_path / 'a-2-s1.json'}: field 'x' is missing; delete it to run the task again"
    )
    assert decode_record({"v": 2}, task, tmp_path, lambda r: r["v"]) == 2
