"""A test-only entry point: ``viseme-solve batch`` whose jobs can kill their own worker process.

    python -c "import batch_fault_entry; batch_fault_entry.main()" INPUTS... -o OUTDIR ...

(with this folder on the path). A job whose input is named ``die_always*`` kills its worker with
SIGKILL every time, as the out-of-memory killer would; one named ``die_once*`` does so only while a
file ``<input>.armed`` exists (it removes the file first), so its retry succeeds. Every other job runs
as in the real command. The production code has no such hook: this module wraps its job function.
"""

from __future__ import annotations

import os
import signal
import sys

from viseme_editor import cli
from viseme_editor.cli import batch

_real_run_job = batch.run_job


def run_job_or_die(job, *args):
    name = os.path.basename(job.input)
    armed = job.input + ".armed"
    if name.startswith("die_always"):
        os.kill(os.getpid(), signal.SIGKILL)
    if name.startswith("die_once") and os.path.exists(armed):
        os.unlink(armed)
        os.kill(os.getpid(), signal.SIGKILL)
    return _real_run_job(job, *args)


def main() -> None:
    batch.run_job = run_job_or_die
    sys.exit(cli.main(["batch", *sys.argv[1:]]))
