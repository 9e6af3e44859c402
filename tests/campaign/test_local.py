"""The executor contract on the local executor: task order, checkpoints, resume, progress, failures."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

from armtune.campaign import (
    ExecutorSpec,
    LocalExecutor,
    RayExecutor,
    Task,
    TaskFailure,
    get_executor,
    resolve_executor,
    seed_sequence,
)
from armtune.errors import CampaignError, ConfigError, ResultsError
from armtune.experiments.table1 import Table1Config
from armtune.experiments.table1 import tasks as table1_tasks
from armtune.optim.stats import spawn_generators

from .helpers import after_partner, draws, not_json


def campaign(n: int = 8, fail: tuple[int, ...] = (), sleep: float = 0.0) -> list[Task]:
    return [
        Task(f"draw-{k:02d}", draws, {"n": 10 + k, "fail": k in fail, "sleep": sleep}, (99, k))
        for k in range(n)
    ]


def expected(k: int) -> dict:
    """What task ``k`` must give, drawn from SeedSequence(99).spawn(...)[k] (not from the task's seed)."""
    x = np.random.default_rng(np.random.SeedSequence(99).spawn(k + 1)[k]).standard_normal(10 + k)
    return {"mean": float(np.mean(x)), "head": x[:3].tolist(), "n": 10 + k}


@pytest.mark.parametrize("workers", [1, 2])
def test_results_in_task_order_as_json(tmp_path, workers):
    seen = []
    with LocalExecutor(workers=workers) as ex:
        out = ex.map(campaign(sleep=0.05)[::-1], checkpoint_dir=tmp_path / "ck", progress=seen.append)
    assert out == [expected(k) for k in range(8)][::-1]
    assert sorted(p.done for p in seen) == list(range(1, 9)) and {p.total for p in seen} == {8}
    assert not any(p.resumed for p in seen) and all(p.wall_time_s >= 0 for p in seen)
    assert len({p.worker for p in seen}) == workers
    ck = json.loads((tmp_path / "ck" / "draw-03.json").read_text())
    assert ck["result"] == expected(3) and ck["seed"] == [99, 3] and ck["config"]["sleep"] == 0.05
    assert ck["fn"] == "tests.campaign.helpers:draws" and not list((tmp_path / "ck").glob(".*tmp"))


def test_seed_names_the_spawned_child():
    for k in (0, 5):
        a = np.random.default_rng(seed_sequence((42, k))).random(4)
        b = spawn_generators(42, 6)[k].random(4)
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(
        np.random.default_rng(seed_sequence(3)).random(3), np.random.default_rng(3).random(3)
    )
    cfg = Table1Config(runs=4, evals=300, algorithms=("idbo", "de"), problems=("i-beam",), handling=("deb",))
    ts = table1_tasks(cfg)
    assert [t.id for t in ts][:2] == ["deb__i-beam__idbo__run0000", "deb__i-beam__idbo__run0001"]
    assert (
        ts[5].seed == (cfg.seed, 1)
        and ts[5].config["params"] == {}
        and ts[1].config["params"]["pop_size"] == 30
    )


def test_resume_runs_only_the_missing_tasks(tmp_path):
    ck = tmp_path / "ck"

    class Stop(Exception):
        pass

    def stop_at(n):
        def cb(p):
            if p.done >= n:
                raise Stop

        return cb

    with pytest.raises(Stop):
        LocalExecutor().map(campaign(), checkpoint_dir=ck, progress=stop_at(3))
    assert sorted(f.name for f in ck.glob("*.json")) == ["draw-00.json", "draw-01.json", "draw-02.json"]
    seen = []
    out = LocalExecutor(workers=2).map(campaign(), checkpoint_dir=ck, resume=True, progress=seen.append)
    assert out == [expected(k) for k in range(8)]
    assert [p.index for p in seen if p.resumed] == [0, 1, 2] and sum(not p.resumed for p in seen) == 5
    # a checkpoint is reused only by the task that wrote it
    other = [Task("draw-00", draws, {"n": 11, "fail": False, "sleep": 0.0}, (99, 0))]
    with pytest.raises(ResultsError, match=r"draw-00.json was written by another task \(config differ"):
        LocalExecutor().map(other, checkpoint_dir=ck, resume=True)
    (ck / "draw-01.json").write_text('{"format": ')
    with pytest.raises(ResultsError, match=r"cannot read task checkpoint .*draw-01.json"):
        LocalExecutor().map(campaign(), checkpoint_dir=ck, resume=True)


def test_pool_interrupted_keeps_what_finished(tmp_path):
    ck = tmp_path / "ck"

    def interrupt(p):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        LocalExecutor(workers=2).map(campaign(sleep=0.2), checkpoint_dir=ck, progress=interrupt)
    kept = sorted(ck.glob("draw-*.json"))
    assert 1 <= len(kept) < 8
    for f in kept:
        k = int(f.stem.split("-")[1])
        assert json.loads(f.read_text())["result"] == expected(k)


@pytest.mark.parametrize("workers", [1, 2])
def test_failing_task_names_config_and_seed_and_the_rest_is_kept(tmp_path, workers):
    ck = tmp_path / "ck"
    with pytest.raises(CampaignError) as info:
        LocalExecutor(workers=workers).map(campaign(fail=(4,)), checkpoint_dir=ck)
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(
        'task draw-04 failed (config {"n": 14, "fail": true, "sleep": 0.0}, seed [99, 4]): '
    )
    assert "ValueError: refusing n = 14 as told" in msg and "7 of 8 tasks finished" in msg and str(ck) in msg
    assert [f.task.id for f in info.value.failures] == ["draw-04"]
    assert "Traceback" in info.value.failures[0].traceback
    assert len(list(ck.glob("draw-0?.json"))) == 7 and (ck / "draw-04.error.json").is_file()
    # fixed, a resume runs only the failed task and clears its error record
    seen = []
    out = LocalExecutor().map(campaign(), checkpoint_dir=ck, resume=True, progress=seen.append)
    assert out == [expected(k) for k in range(8)] and [p.index for p in seen if not p.resumed] == [4]
    assert not (ck / "draw-04.error.json").exists()


def test_failure_policies(tmp_path):
    out = LocalExecutor().map(campaign(fail=(1, 6)), on_error="return")
    assert [isinstance(r, TaskFailure) for r in out] == [k in (1, 6) for k in range(8)]
    assert out[0] == expected(0) and out[6].line().startswith("task draw-06 failed (config")
    with pytest.raises(CampaignError, match=r"draw-01 failed.*; 1 more failed; 6 of 8"):
        LocalExecutor().map(campaign(fail=(1, 6)))
    with pytest.raises(CampaignError, match=r"draw-01 failed.*; 1 of 8 tasks finished, checkpointed"):
        LocalExecutor().map(campaign(fail=(1, 6)), checkpoint_dir=tmp_path / "ck", on_error="stop")
    assert sorted(f.name for f in (tmp_path / "ck").glob("*.json")) == ["draw-00.json", "draw-01.error.json"]
    with pytest.raises(CampaignError, match="TypeError: object is not JSON-able"):
        LocalExecutor().map([Task("x", not_json, {}, 0)])


def test_bad_tasks_and_options(tmp_path):
    with pytest.raises(ConfigError, match="task id 'a/b' is not usable"):
        Task("a/b", draws, {}, 0)
    with pytest.raises(ConfigError, match="seed must be a non-negative int"):
        Task("a", draws, {}, -1)
    with pytest.raises(ConfigError, match="seed must be"):
        Task("a", draws, {}, (1, 2.5))
    with pytest.raises(ConfigError, match="config must be JSON-able"):
        Task("a", draws, {"x": object()}, 0)
    with pytest.raises(ConfigError, match="appears twice"):
        LocalExecutor().map(campaign()[:2] * 2)
    with pytest.raises(ConfigError, match="on_error must be one of continue, stop, return, got 'skip'"):
        LocalExecutor().map(campaign(), on_error="skip")
    with pytest.raises(ConfigError, match="resume needs a checkpoint_dir"):
        LocalExecutor().map(campaign(), resume=True)
    with pytest.raises(ConfigError, match="workers must be a positive integer, got 0"):
        LocalExecutor(workers=0)
    with pytest.raises(ConfigError, match="executor must be one of local, ray, got 'dask'"):
        ExecutorSpec("dask")
    with pytest.raises(ConfigError, match="an address is for the ray executor"):
        get_executor("local", address="10.0.0.1:6379")
    with pytest.raises(ConfigError, match="max_retries must be a non-negative integer"):
        RayExecutor(max_retries=-1)
    ex, owned = resolve_executor("local", workers=2)
    assert isinstance(ex, LocalExecutor) and ex.workers == 2 and owned
    assert resolve_executor(ex) == (ex, False)


def test_ray_missing_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)
    with pytest.raises(ConfigError, match=r'needs Ray: pip install "armtune\[ray\]"'):
        RayExecutor().connect()


def test_table1_two_local_workers_identical(tmp_path, quick_toml, reference):
    """The quick Table 1 on two local worker processes gives the reference's bytes."""
    from armtune.experiments.registry import load_config
    from armtune.results.runner import run_config

    from .helpers import tables

    run_config(load_config(quick_toml), tmp_path / "two", executor=LocalExecutor(workers=2))
    assert tables(tmp_path / "two") == reference


def test_results_in_task_order_when_tasks_finish_in_reverse(tmp_path):
    """Each pair's second task finishes first on two workers; the results still come in task order."""
    n = 6
    tasks = [Task(f"pair-{k}", after_partner, {"k": k, "dir": str(tmp_path)}, (5, k)) for k in range(n)]
    finished = []
    with LocalExecutor(workers=2) as ex:
        out = ex.map(tasks, checkpoint_dir=tmp_path / "ck", progress=lambda p: finished.append(p.index))
    assert all(finished.index(k + 1) < finished.index(k) for k in range(0, n, 2)), finished
    assert [r["k"] for r in out] == list(range(n))
    for k, r in enumerate(out):
        x = np.random.default_rng(np.random.SeedSequence(5).spawn(k + 1)[k]).standard_normal()
        assert r["x"] == x
        assert json.loads((tmp_path / "ck" / f"pair-{k}.json").read_text())["result"] == r
