"""The ray executor on a real multi-node Ray cluster on this machine (``ray.cluster_utils.Cluster``): a
head without CPUs and two worker nodes of one CPU each. Tables must match the local reference byte for
byte: on the cluster, with a node removed mid-campaign, and after the driver is killed and resumed."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time

import numpy as np
import pytest

ray = pytest.importorskip("ray")

from ray.cluster_utils import Cluster  # noqa: E402

from armtune.campaign import RayExecutor, Task, canonical  # noqa: E402
from armtune.errors import CampaignError  # noqa: E402
from armtune.experiments.registry import load_config  # noqa: E402
from armtune.results.runner import read_manifest, run_config  # noqa: E402

from . import helpers  # noqa: E402
from .helpers import N_TASKS, tables  # noqa: E402

STORE = 80 * 1024 * 1024


@pytest.fixture(scope="module")
def cluster():
    c = Cluster(
        initialize_head=True,
        connect=True,
        head_node_args={
            "num_cpus": 0,
            "object_store_memory": STORE,
            "include_dashboard": False,
            # a lost node is declared dead after ~1 s instead of Ray's default ~15 s
            "_system_config": {
                "health_check_period_ms": 300,
                "health_check_timeout_ms": 300,
                "health_check_failure_threshold": 3,
            },
        },
    )
    for _ in range(2):
        c.add_node(num_cpus=1, object_store_memory=STORE)
    c.wait_for_nodes()
    ray.cloudpickle.register_pickle_by_value(helpers)
    yield c
    ray.cloudpickle.unregister_pickle_by_value(helpers)
    ray.shutdown()
    c.shutdown()


class Watched(RayExecutor):
    """The ray executor, with every progress event recorded and handed to ``hook`` first."""

    def __init__(self, hook=None, **kw):
        super().__init__(**kw)
        self.events, self.hook = [], hook

    def map(self, tasks, *, progress=None, **kw):
        def spy(p):
            self.events.append(p)
            if self.hook is not None:
                self.hook(p)
            if progress is not None:
                progress(p)

        return super().map(tasks, progress=spy, **kw)


def test_cluster_gives_the_local_tables(cluster, quick_toml, reference, tmp_path):
    ex = Watched()
    out = run_config(load_config(quick_toml), tmp_path / "ray", executor=ex)
    assert tables(tmp_path / "ray") == reference
    assert read_manifest(out.folder)["executor"] == "ray (the cluster this process joined)"
    assert len(ex.events) == N_TASKS and not any(p.resumed for p in ex.events)
    workers = {p.worker for p in ex.events}
    worker_nodes = {f"ray:{n.node_id}" for n in cluster.worker_nodes}
    assert workers == worker_nodes, "both one-CPU nodes ran tasks, the CPU-less head none"


def test_failing_task_on_the_cluster(cluster, tmp_path):
    tasks = [Task(f"d{k}", helpers.draws, {"n": 5 + k, "fail": k == 2}, (11, k)) for k in range(5)]
    with pytest.raises(CampaignError) as info:
        RayExecutor().map(tasks, checkpoint_dir=tmp_path / "ck")
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(
        'task d2 failed (config {"n": 7, "fail": true}, seed [11, 2]): ValueError: refusing n = 7 as told'
    )
    assert "4 of 5 tasks finished" in msg
    assert sorted(f.name for f in (tmp_path / "ck").glob("*.json")) == [
        "d0.json",
        "d1.json",
        "d2.error.json",
        "d3.json",
        "d4.json",
    ]
    fail = info.value.failures[0]
    assert fail.worker.startswith("ray:") and "ValueError" in fail.traceback
    for k in (0, 1, 3, 4):
        got = json.loads((tmp_path / "ck" / f"d{k}.json").read_text())["result"]
        assert got == canonical(helpers.draws(tasks[k].config, tasks[k].seed))


@pytest.mark.slow
def test_driver_killed_then_resumed(cluster, quick_toml, reference, tmp_path):
    """``armtune run --executor ray --address`` killed with SIGKILL after 4 checkpoints; --resume finishes."""
    out = tmp_path / "killed"
    ck = out / "checkpoint" / "tasks"
    cmd = helpers.run_command(quick_toml, out)
    proc = subprocess.Popen(
        [*cmd, "--executor", "ray", "--address", cluster.address],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 120
        while len(list(ck.glob("*__run*.json"))) < 4:
            assert proc.poll() is None, "the driver ended before it was killed"
            assert time.monotonic() < deadline, "no checkpoints within 120 s"
            time.sleep(0.005)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    kept = len(list(ck.glob("*__run*.json")))
    assert 4 <= kept < N_TASKS, kept
    assert read_manifest(out)["status"] == "running"
    res = subprocess.run([*cmd, "--resume"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    assert read_manifest(out)["status"] == "complete" and read_manifest(out)["sessions"] == 2
    assert tables(out) == reference


@pytest.mark.slow
def test_node_removed_mid_campaign(cluster, quick_toml, reference, tmp_path):
    """After the first result, the other worker node (running a task) is removed: its task reruns."""
    nodes = {f"ray:{n.node_id}": n for n in cluster.worker_nodes}
    removed = []

    def remove_other(p):
        if not removed:
            (victim,) = [w for w in nodes if w != p.worker]
            cluster.remove_node(nodes[victim], allow_graceful=False)
            removed.append(victim)

    ex = Watched(hook=remove_other, max_retries=3)
    try:
        run_config(load_config(quick_toml), tmp_path / "ray", executor=ex)
    finally:
        cluster.add_node(num_cpus=1, object_store_memory=STORE)
        cluster.wait_for_nodes()
    assert tables(tmp_path / "ray") == reference
    assert len(ex.events) == N_TASKS and removed
    survivor = ex.events[0].worker
    late = [p.task.id for p in ex.events if p.worker == removed[0]]
    assert len(late) <= 1, f"only a result already on its way may come from the removed node: {late}"
    assert sum(p.worker == survivor for p in ex.events) >= N_TASKS - 1
    if not late:
        order = [p.index for p in ex.events]
        assert order != sorted(order), "the removed node's task was rerun after later ones"


def test_results_in_task_order_when_tasks_finish_out_of_order(cluster, tmp_path):
    """Even tasks wait for their odd partners: on two 1-CPU nodes some later task always finishes
    before an earlier one, whichever two tasks Ray starts first; the results keep the task order."""
    tasks = [
        Task(f"pair-{k}", helpers.after_partner, {"k": k, "dir": str(tmp_path), "patience": 5.0}, (5, k))
        for k in range(4)
    ]
    ex = Watched()
    out = ex.map(tasks, checkpoint_dir=tmp_path / "ck")
    finished = [p.index for p in ex.events]
    assert sorted(finished) == [0, 1, 2, 3] and finished != [0, 1, 2, 3], finished
    assert [r["k"] for r in out] == [0, 1, 2, 3]
    for k, r in enumerate(out):
        rng = np.random.default_rng(np.random.SeedSequence(5).spawn(k + 1)[k])
        assert r["x"] == rng.standard_normal()
