"""`viseme-solve batch` under faults, with real processes and signals: a worker killed by SIGKILL
(as the out-of-memory killer does), Ctrl+C (SIGINT), SIGTERM, and the batch itself killed."""

from __future__ import annotations

import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

ROOT = Path(__file__).resolve().parent.parent
TESTS = ROOT / "tests"
DATA = TESTS / "data" / "alignments"
SHORT = DATA / "mfa_my_name_is_not_baldy.TextGrid"
PHONES = "m ay n ey ih z aa t b ao l d iy sh s f v th w r k g p ch jh uw ow".split()

pytestmark = pytest.mark.skipif(sys.platform != "linux", reason="signals and process trees as on Linux")


def env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(TESTS)])}


def long_label_file(path: Path, seconds: float = 12.0, seed: int = 0) -> None:
    """An HTK label file of `seconds` of random phones: a job long enough (about a second) to be
    caught running by a signal."""
    rng = random.Random(seed)
    t, rows = 0.0, []
    while t < seconds:
        d = rng.uniform(0.07, 0.11)
        rows.append(f"{round(t * 1e7)} {round((t + d) * 1e7)} {rng.choice(PHONES)}")
        t += d
    path.write_text("\n".join(rows) + "\n")


def long_inputs(folder: Path, n: int = 40, seconds: float = 12.0) -> Path:
    folder.mkdir()
    long_label_file(folder / "line00.lab", seconds)
    for i in range(1, n):
        shutil.copy(folder / "line00.lab", folder / f"line{i:02d}.lab")
    return folder


def start_batch(inputs: Path, out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "viseme_editor.cli", "batch", str(inputs), "-o", str(out),
                             "--format", "json", "--jobs", "2", *extra], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env())


def outputs(out: Path) -> list[str]:
    return sorted(p.name for p in out.iterdir()) if out.exists() else []


def wait_for_outputs(out: Path, proc: subprocess.Popen, n: int = 1, timeout: float = 60) -> None:
    deadline = time.monotonic() + timeout
    while len([n_ for n_ in outputs(out) if not n_.startswith(".")]) < n:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no output appeared"
        time.sleep(0.05)


def workers_of(proc: subprocess.Popen) -> list[psutil.Process]:
    deadline = time.monotonic() + 10
    while True:
        children = psutil.Process(proc.pid).children(recursive=True)
        if len(children) >= 2 or time.monotonic() > deadline:
            return children
        time.sleep(0.05)


def running(p: psutil.Process) -> bool:
    try:
        return p.is_running() and p.status() != psutil.STATUS_ZOMBIE  # a zombie has ended (unreaped)
    except psutil.NoSuchProcess:
        return False


def assert_all_gone(processes: list[psutil.Process], timeout: float = 3.0) -> None:
    deadline = time.monotonic() + timeout
    while any(running(p) for p in processes) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not [p for p in processes if running(p)], "a worker outlived the batch"


def no_process_mentions(needle: str) -> bool:
    for p in psutil.process_iter(["cmdline"]):
        try:
            if any(needle in part for part in p.info["cmdline"] or ()) and running(p):
                return False
        except (psutil.NoSuchProcess, psutil.AccessDenied):
            continue
    return True


def summary_counts(stdout: str) -> dict[str, int]:
    counts = {}
    for part in stdout.strip().splitlines()[-1].split(", "):
        n, status = part.split(" ", 1)
        counts[status] = int(n)
    return counts


def test_a_job_that_kills_its_worker_is_retried_once_and_fails_alone_the_second_time(tmp_path):
    d = tmp_path / "in"
    d.mkdir()
    for i in range(22):
        shutil.copy(SHORT, d / f"line{i:02d}.TextGrid")
    shutil.copy(SHORT, d / "die_always.TextGrid")  # kills its worker on every attempt
    shutil.copy(SHORT, d / "die_once.TextGrid")  # kills its worker once; the retry succeeds
    (d / "die_once.TextGrid.armed").write_text("")
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-c", "import batch_fault_entry; batch_fault_entry.main()", str(d),
                        "-o", str(out), "--format", "json", "--jobs", "2"], capture_output=True, text=True,
                       env=env(), timeout=120)
    assert r.returncode == 1, r.stderr
    assert not (d / "die_once.TextGrid.armed").exists()  # it really did kill a worker once
    assert summary_counts(r.stdout) == {"failed": 1, "ok": 23}  # each input counted once
    assert r.stderr.splitlines() == [f"viseme-solve: error: {d / 'die_always.TextGrid'}: "
                                     "the worker process died (killed by signal 9?)"]
    assert outputs(out) == sorted([f"line{i:02d}.json" for i in range(22)] + ["die_once.json"])


def test_a_worker_killed_from_outside_is_replaced_and_its_job_redone(tmp_path):
    out = tmp_path / "out"
    proc = start_batch(long_inputs(tmp_path / "in", 10), out)
    wait_for_outputs(out, proc)
    victim = workers_of(proc)[0]
    victim.send_signal(signal.SIGKILL)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 0, stderr
    assert sum(summary_counts(stdout).values()) == 10
    assert set(summary_counts(stdout)) <= {"ok", "relaxed"}
    assert len(outputs(out)) == 10  # no temporary file left by the killed job either


@pytest.mark.parametrize("signum, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_stops_the_batch_at_once_and_leaves_no_worker_nor_partial_output(tmp_path, signum, status):
    out = tmp_path / "out"
    proc = start_batch(long_inputs(tmp_path / "in"), out)
    wait_for_outputs(out, proc)
    workers = workers_of(proc)
    assert len(workers) == 2
    t0 = time.monotonic()
    proc.send_signal(signum)
    stdout, stderr = proc.communicate(timeout=30)
    elapsed = time.monotonic() - t0
    assert proc.returncode == status, stderr
    assert elapsed < 4.0  # about a second per running job at most, not the rest of the batch
    written = outputs(out)
    assert all(not n.startswith(".") for n in written)  # a cut-off job leaves no temporary file
    assert_all_gone(workers, timeout=1.0)
    assert no_process_mentions(str(out))
    time.sleep(2.0)
    assert outputs(out) == written  # nothing more is written after the exit
    counts = summary_counts(stdout)
    assert sum(counts.values()) == 40
    assert counts.get("ok", 0) + counts.get("relaxed", 0) == len(written) < 40
    assert counts["cancelled"] >= 30  # the pending jobs were never started
    name = signal.Signals(signum).name
    last = stderr.strip().splitlines()[-1]
    assert last.startswith(f"viseme-solve: error: interrupted by {name}: {len(written)} finished, 0 failed, ")
    assert last.endswith(f"{counts['cancelled']} not started")


def test_workers_die_with_the_batch_even_when_it_is_killed(tmp_path):
    out = tmp_path / "out"
    proc = start_batch(long_inputs(tmp_path / "in", 4, seconds=120.0), out)  # jobs of several seconds
    workers = workers_of(proc)
    assert len(workers) == 2
    time.sleep(1.0)  # both are in the middle of a job now
    proc.send_signal(signal.SIGKILL)  # no handler runs in the batch: the kernel tells the workers
    proc.communicate(timeout=30)
    assert_all_gone(workers, timeout=1.5)  # long before their jobs would have ended
    assert no_process_mentions(str(out))
    assert outputs(out) == []  # cut off by SIGTERM, they removed their temporary files
