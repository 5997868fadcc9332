"""sfr.cluster.fit_probes on a Dask LocalCluster of worker processes: the single-machine result bit for bit, and
a worker killed mid-job costs its tasks a retry, not the job."""

import os
import signal
import threading
import time

import numpy as np
import pytest
from conftest import random_dirs

import sfr
import sfr.cluster

# CI installs dask[distributed] (python/requirements-ci.txt) and must run these tests; elsewhere they need it
if os.environ.get("CI") == "true":
    import distributed
else:
    distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def client():
    # three worker processes under nannies (a killed worker is restarted), one thread each
    cluster = distributed.LocalCluster(
        n_workers=3, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=40
    )
    with cluster, distributed.Client(cluster) as c:
        yield c


def stacked(fits):
    return np.stack([f.coefficients for f in fits])


def test_results_equal_the_single_machine_run(client):
    dirs = random_dirs(2000, seed=1)
    values = np.random.default_rng(2).normal(size=(37, 2000, 3))
    weights = np.random.default_rng(3).uniform(0.5, 1.0, size=2000)
    for options in ({"family": "sh", "degree": 6}, {"family": "hsh", "degree": 4, "method": "lsq"}):
        d = dirs if options["family"] == "sh" else np.abs(dirs)
        local = sfr.fit_probes(d, values, weights, **options)
        for per_task in (None, 1, 5, 64):
            remote = sfr.cluster.fit_probes(client, d, values, weights, probes_per_task=per_task, **options)
            assert len(remote) == len(local)
            np.testing.assert_array_equal(stacked(remote), stacked(local))
    assert sfr.cluster.fit_probes(client, dirs, np.ones((0, 2000)), family="sh", degree=2) == []


def test_errors_are_those_of_the_local_call(client):
    dirs = random_dirs(100, seed=4)
    with pytest.raises(sfr.ArrayError):
        sfr.cluster.fit_probes(client, dirs, np.ones(100), family="sh", degree=2)
    bad = np.ones((4, 100))
    bad[3, 5] = np.inf
    with pytest.raises(sfr.ArrayError, match="sample 5"):
        sfr.cluster.fit_probes(client, dirs, bad, family="sh", degree=2, probes_per_task=2)
    with pytest.raises(sfr.FitError, match="rank deficient"):
        sfr.cluster.fit_probes(client, dirs, np.ones((2, 100)), family="sh", degree=12)


def test_a_worker_killed_mid_job_costs_a_retry_not_the_job(client):
    # SH degree 20 on 30000 directions: each worker's first task factors a 30000 x 441 system (faer's SVD, one
    # thread: about 1.5 s here, 40 times the 20 ms this test needs to see a task start and kill its worker), so
    # the job is still running when one worker is killed
    dirs = random_dirs(30000, seed=5)
    values = np.random.default_rng(6).normal(size=(60, 30000))
    local = sfr.fit_probes(dirs, values, family="sh", degree=20)
    result, failure = {}, {}

    def job():
        try:
            result["fits"] = sfr.cluster.fit_probes(client, dirs, values, family="sh", degree=20, probes_per_task=2)
        except Exception as e:  # reported below
            failure["error"] = e

    pids = client.run(os.getpid)
    runner = threading.Thread(target=job)
    runner.start()
    victim = None
    deadline = time.monotonic() + 60
    while victim is None and time.monotonic() < deadline:
        busy = [w for w, keys in client.processing().items() if keys and w in pids]
        if busy:
            victim = busy[0]
        else:
            time.sleep(0.02)
    assert victim is not None, "no worker started a task"
    assert runner.is_alive(), "the job ended before a worker could be killed"
    os.kill(pids[victim], signal.SIGKILL)
    runner.join(timeout=120)
    assert not runner.is_alive() and not failure, failure
    np.testing.assert_array_equal(stacked(result["fits"]), stacked(local))
    # the killed process is gone; its nanny started a new one
    client.wait_for_workers(3, timeout=60)
    assert pids[victim] not in client.run(os.getpid).values()
