"""The Ray backend: same store as the local backend, on a local Ray and on a two-node cluster
whose worker node is killed part-way; an error inside a run is reported with its unit.

Ray is an optional extra (``pip install 'ibsr[ray]'``): without it these tests are skipped,
with the reason shown. Ray's start-up takes seconds and about a gigabyte, so there are few.
"""

from __future__ import annotations

import io
import threading
import time

import pytest
from store_helpers import same_files, stored_units, tiny_args, unit_results

import ibsr
from ibsr import experiment
from ibsr.experiment import Chunk, ConditionSpec, Protocol, RunProgress, UnitError
from ibsr.experiment.ray_backend import RayBackend

ray = pytest.importorskip("ray", reason="Ray is not installed: pip install 'ibsr[ray]'")
pytestmark = pytest.mark.ray


@pytest.fixture(scope="module")
def local_store(tmp_path_factory):
    """The tiny study on the local backend: what every Ray run must reproduce."""
    out = tmp_path_factory.mktemp("local")
    experiment.reproduce(tiny_args(out), stream=io.StringIO())
    return out


@pytest.fixture
def local_ray(monkeypatch):
    # A new local instance whatever else runs on the machine (a `ray start` cluster, a
    # leftover /tmp/ray/ray_current_cluster, RAY_ADDRESS).
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def test_local_ray_gives_the_local_backends_store(local_ray, local_store, tmp_path):
    log = io.StringIO()
    experiment.reproduce(
        tiny_args(tmp_path, backend="ray", chunk_runs=2), stream=io.StringIO(), progress=log
    )
    assert unit_results(tmp_path) == unit_results(local_store)
    same_files(tmp_path, local_store)
    assert "20/20" in log.getvalue().splitlines()[-1]

    # An error inside a run is not retried: it stops the study, reported with its unit.
    good = ConditionSpec("maze4x4", "gridworld", "q-sr")
    bad = ConditionSpec("maze4x4", "gridworld", "q-sr", {"lambda": 7.0})
    chunks = [Chunk(1, good, 0, 2), Chunk(2, bad, 0, 1)]
    protocol = Protocol(2, 1, 1, 100, "latch", {}, False)
    done = []
    with RunProgress(3, None) as bar, pytest.raises(UnitError) as e:
        for chunk, _rows in RayBackend().run(protocol, chunks, bar):
            done.append(chunk)
    assert "maze4x4 / q-sr lambda=7.0, run 0 failed" in str(e.value)
    assert isinstance(e.value.cause, ibsr.IbsrError)
    assert done == [chunks[0]]


def test_killing_a_worker_node_part_way_loses_nothing(tmp_path):
    from ray.cluster_utils import Cluster

    out, reference = tmp_path / "ray", tmp_path / "local"
    # Longer units than the tiny study's (about 0.1 s), so that the kill lands part-way.
    study = {"task": "grid", "runs": 10, "steps": 3600}
    # A head and a worker node of one CPU each: two tasks run at a time, one on each node.
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    stored_at_kill: list[int] = []
    try:
        worker = cluster.add_node(num_cpus=1)
        cluster.wait_for_nodes()
        cluster.connect()

        def kill_the_worker_node() -> None:
            deadline = time.monotonic() + 600
            # Once both nodes have run units and a few are stored.
            while time.monotonic() < deadline:
                units, workers = stored_units(out)
                if units >= 3 and workers >= 2:
                    cluster.remove_node(worker, allow_graceful=False)
                    stored_at_kill.append(units)
                    return
                time.sleep(0.01)

        killer = threading.Thread(target=kill_the_worker_node)
        killer.start()
        experiment.reproduce(
            tiny_args(out, backend="ray", chunk_runs=1, **study), stream=io.StringIO()
        )
        killer.join()
    finally:
        ray.shutdown()
        cluster.shutdown()
    total = 2 * 2 * study["runs"]
    assert stored_at_kill and stored_at_kill[0] < total, "the node was not killed part-way"

    experiment.reproduce(tiny_args(reference, chunk_runs=3, **study), stream=io.StringIO())
    assert len(unit_results(out)) == total
    assert unit_results(out) == unit_results(reference)
    same_files(out, reference)
