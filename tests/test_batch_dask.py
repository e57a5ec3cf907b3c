"""`viseme-solve batch --dask ADDRESS` on a local Dask cluster bound to 127.0.0.1 (the optional extra)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

distributed = pytest.importorskip("distributed", reason="the optional dask extra is not installed")

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "tests" / "data" / "alignments"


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
