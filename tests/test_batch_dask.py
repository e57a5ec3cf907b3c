"""`viseme-solve batch --dask ADDRESS` on a local Dask cluster bound to 127.0.0.1 (the optional extra)."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

distributed = pytest.importorskip("distributed", reason="the optional dask extra is not installed")

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "tests" / "data" / "alignments"
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(ROOT / "tests")])}


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(host="127.0.0.1", n_workers=1, threads_per_worker=2, processes=True,
                                  dashboard_address=None) as c:
        yield c


def test_batch_runs_on_a_dask_cluster(cluster, tmp_path):
    d = tmp_path / "in"
    d.mkdir()
    for name in ("mfa_my_name_is_not_baldy.TextGrid", "htk_my_name_is_not_baldy.lab"):
        shutil.copy(DATA / name, d / name)
    (d / "broken.lab").write_text("not labels\n")
    assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "viseme_editor.cli", "batch", str(d), "-o", str(out), "--format",
                        "textgrid", "--dask", cluster.scheduler_address], capture_output=True, text=True, timeout=180)
    assert r.returncode == 1, r.stderr
    assert "broken.lab" in r.stderr
    assert sorted(p.name for p in out.iterdir()) == ["htk_my_name_is_not_baldy.TextGrid",
                                                      "mfa_my_name_is_not_baldy.TextGrid"]
    with distributed.Client(cluster) as client:  # the work really ran on the cluster's worker
        logs = client.run(lambda: __import__("sys").modules.get("viseme_editor.cli.batch") is not None)
    assert any(logs.values())


def test_unreachable_scheduler_is_a_usage_error(tmp_path):
    r = subprocess.run([sys.executable, "-m", "viseme_editor.cli", "batch", str(DATA / "htk_my_name_is_not_baldy.lab"),
                        "-o", str(tmp_path / "o"), "--dask", "tcp://127.0.0.1:9"], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2
    assert "--dask tcp://127.0.0.1:9: cannot reach the scheduler" in r.stderr


@pytest.fixture(scope="module")
def fragile_cluster():
    """A cluster whose scheduler gives up on a task at its first lost worker (allowed-failures 0), so
    that what the test sees beyond it is the batch's own retry."""
    import dask

    with dask.config.set({"distributed.scheduler.allowed-failures": 0}), \
            distributed.LocalCluster(host="127.0.0.1", n_workers=1, threads_per_worker=1, processes=True,
                                     dashboard_address=None) as c:
        yield c


def batch_that_can_kill_workers(cluster, inputs, out) -> subprocess.CompletedProcess:
    """The test entry point wraps the job so that it can kill its worker (the workers import it from tests/)."""
    return subprocess.run([sys.executable, "-c", "import batch_fault_entry; batch_fault_entry.main()", str(inputs),
                           "-o", str(out), "--format", "textgrid", "--dask", cluster.scheduler_address],
                          capture_output=True, text=True, timeout=180, env=ENV)


def test_a_task_whose_worker_is_lost_is_retried_once(fragile_cluster, tmp_path):
    d = tmp_path / "in"
    d.mkdir()
    for name in ("die_once.TextGrid", "line0.TextGrid", "line1.TextGrid"):
        shutil.copy(DATA / "mfa_my_name_is_not_baldy.TextGrid", d / name)
    (d / "die_once.TextGrid.armed").write_text("")
    r = batch_that_can_kill_workers(fragile_cluster, d, tmp_path / "out")
    assert r.returncode == 0, r.stderr
    assert not (d / "die_once.TextGrid.armed").exists()  # it did kill its worker once
    assert r.stdout.splitlines()[-1] == "3 ok" and r.stderr == ""
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["die_once.TextGrid", "line0.TextGrid",
                                                                   "line1.TextGrid"]


def test_a_task_that_loses_its_worker_twice_fails_with_the_reason(fragile_cluster, tmp_path):
    d = tmp_path / "in"
    d.mkdir()
    shutil.copy(DATA / "mfa_my_name_is_not_baldy.TextGrid", d / "die_always.TextGrid")
    r = batch_that_can_kill_workers(fragile_cluster, d, tmp_path / "out")
    assert r.returncode == 1, r.stderr
    assert r.stderr.splitlines() == [f"viseme-solve: error: {d / 'die_always.TextGrid'}: "
                                     "the Dask worker process died running it"]
    assert r.stdout.splitlines()[-1] == "1 failed"
    assert list((tmp_path / "out").iterdir()) == []


@pytest.mark.parametrize("signum, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_cancels_the_pending_tasks_on_the_cluster(cluster, tmp_path, signum, status):
    from test_batch_faults import long_inputs, outputs, summary_counts, wait_for_outputs

    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "viseme_editor.cli", "batch", str(long_inputs(tmp_path / "in")),
                             "-o", str(out), "--format", "json", "--dask", cluster.scheduler_address],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    wait_for_outputs(out, proc)
    at_signal = len(outputs(out))
    t0 = time.monotonic()
    proc.send_signal(signum)
    stdout, stderr = proc.communicate(timeout=30)
    elapsed = time.monotonic() - t0
    assert proc.returncode == status, stderr
    assert elapsed < 6.0, (elapsed, stderr)  # cancelling and closing the client are round trips
    counts = summary_counts(stdout)
    assert sum(counts.values()) == 40 and counts["cancelled"] >= 30, stdout
    with distributed.Client(cluster) as client:  # nothing of the batch is left to run on the cluster
        assert eventually(lambda: not client.run_on_scheduler(lambda dask_scheduler: list(dask_scheduler.tasks)))
        # a task running at the signal goes on (Dask cannot stop a running task) and writes atomically
        assert eventually(lambda: not any(client.run(lambda dask_worker: dask_worker.state.executing_count)
                                          .values()))
    written = outputs(out)
    assert all(not n.startswith(".") for n in written)
    finished = counts.get("ok", 0) + counts.get("relaxed", 0)
    # at most the tasks on the worker at the signal (3 for its 2 threads) are written after it
    assert finished <= len(written) <= at_signal + 3, (at_signal, written, stdout)


def eventually(condition, timeout: float = 15.0) -> bool:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.1)
    return True
