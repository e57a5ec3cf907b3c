"""``viseme-solve batch INPUTS... -o OUTDIR --format F [--jobs N] [--dask ADDRESS] [--force] [--speaker S]``.

INPUTS are files, folders (their alignment, audio and project files, by extension, not recursive) or glob
patterns. A file is a job when it is an alignment file, an editor project, or an audio file with its
transcript beside it (same stem, ``.txt``); ``.txt`` files themselves are transcripts, not jobs, and
hidden files are skipped. Every input is read as the single solve reads it: ``--speaker NAME|INDEX``
picks that speaker of each (an input without it fails alone, its error listing the speakers it has);
without it a multi-speaker input is read at its default speaker and stderr and the summary say which
were dropped; a Papagayo project keeps its frame rate unless ``--fps`` is given, an editor project its
frame rate, constraint, viseme set and recording unless options say otherwise. Each job writes
``OUTDIR/<stem><extension of F>`` (``<name><extension>`` where two inputs share a stem) atomically.

Jobs run in parallel across processes (``--jobs``, default: the number of cores), or on a Dask
distributed scheduler (``--dask ADDRESS``, the optional ``dask`` extra). A failing file is reported
(one line naming it) without stopping the others. A re-run skips a job whose output is newer than
its input and transcript (``--force`` redoes everything). On a terminal a progress bar runs on
stderr; at the end a summary table (file, status, frames, seconds, output or error) goes to stdout.

Faults: a worker process that dies (SIGKILL, the out-of-memory killer) is replaced and its job alone
is retried once; a job whose worker dies twice fails with that reason. Ctrl+C (SIGINT) or SIGTERM
starts nothing more, cuts off the running jobs (no partial output is left), prints the summary
(finished, failed, cut off, not started) and exits 130 or 143; the workers never outlive the batch.
On Dask, pending tasks are cancelled and a task whose worker is lost is retried once.
Exit status: 0 when no job failed, 1 when any did, 2 for bad usage, 130 / 143 interrupted.
"""

from __future__ import annotations

import argparse
import ctypes
import glob
import logging
import multiprocessing
import multiprocessing.connection
import os
import signal
import sys
import threading
import time
import uuid
from collections import deque
from dataclasses import dataclass
from typing import Any, Iterable, Sequence

from viseme_editor.core.errors import InputError
from viseme_editor.cli.options import (CONSTRAINT_DEFAULT, PROG, Parser, UsageError, add_export_options,
                                       add_format_option, add_solve_options, add_speaker_option, add_version,
                                       export_options, format_extension, fps_and_constraint, same_file,
                                       whole_number)
from viseme_editor.cli.status import say

EXIT_OK, EXIT_FAILED = 0, 1
TRANSCRIPT_EXT = ".txt"
# In a folder, only files with these extensions are jobs (a README or an image beside the takes is
# not a failed job); files named on the command line are always tried.
INPUT_EXTENSIONS = {".textgrid", ".lab", ".mlf", ".rec", ".tsv", ".json", ".xml", ".pgo", ".pg2", ".csv",
                    ".wav", ".flac", ".ogg", ".oga", ".opus", ".mp3", ".aif", ".aiff", ".vproj"}


@dataclass(frozen=True)
class Job:
    input: str
    output: str
    transcript: str | None = None  # audio input: its transcript file
    problem: str | None = None  # set when the input cannot be a job (reported as a failure)


@dataclass(frozen=True)
class JobResult:
    input: str
    output: str
    status: str  # "ok", "relaxed", "skipped", "failed"
    message: str = ""
    frames: int = 0
    seconds: float = 0.0
    dropped: tuple[str, ...] = ()  # the speakers of a multi-speaker input that were not read
    notes: tuple[str, ...] = ()  # lines for stderr about this input (the speakers dropped, a missing recording)


# ----------------------------------------------------------------------------- collecting


def _is_glob(s: str) -> bool:
    return any(c in s for c in "*?[")


def expand_inputs(inputs: Sequence[str]) -> tuple[list[str], list[str]]:
    """(files, problems): the candidate files of INPUTS in order, without duplicates."""
    files: list[str] = []
    problems: list[str] = []
    seen: set[str] = set()

    def add(path: str) -> None:
        key = os.path.abspath(path)
        if key not in seen:
            seen.add(key)
            files.append(path)

    for item in inputs:
        if os.path.isdir(item):
            for name in sorted(os.listdir(item)):
                p = os.path.join(item, name)
                if not name.startswith(".") and os.path.isfile(p) \
                        and os.path.splitext(name)[1].lower() in INPUT_EXTENSIONS:
                    add(p)
        elif _is_glob(item):
            matches = sorted(glob.glob(item))
            if not matches:
                problems.append(f"{item}: no file matches this pattern")
            for p in matches:
                if os.path.isfile(p) and not os.path.basename(p).lower().endswith(TRANSCRIPT_EXT):
                    add(p)
        elif os.path.isfile(item):
            add(item)
        else:
            problems.append(f"{item}: file not found")
    return files, problems


def plan_jobs(files: Sequence[str], outdir: str, extension: str) -> list[Job]:
    from viseme_editor.pipeline import is_audio_file

    stems: dict[str, int] = {}
    for f in files:
        stem = os.path.splitext(os.path.basename(f))[0]
        stems[stem] = stems.get(stem, 0) + 1
    jobs = []
    for f in files:
        base = os.path.basename(f)
        stem = os.path.splitext(base)[0]
        out = os.path.join(outdir, (base if stems[stem] > 1 else stem) + extension)
        if same_file(out, f):
            jobs.append(Job(f, out, problem=f"{f}: the output would overwrite this input; choose another -o folder"))
            continue
        if is_audio_file(f):
            txt = os.path.splitext(f)[0] + TRANSCRIPT_EXT
            if not os.path.isfile(txt):
                jobs.append(Job(f, out, problem=f"{f}: is audio and has no transcript {os.path.basename(txt)} beside it"))
                continue
            jobs.append(Job(f, out, transcript=txt))
        else:
            jobs.append(Job(f, out))
    return jobs


def up_to_date(job: Job) -> bool:
    """True when the output exists and is newer than the input (and its transcript)."""
    try:
        out = os.stat(job.output).st_mtime_ns
        newest = max(os.stat(p).st_mtime_ns for p in (job.input, job.transcript) if p)
    except OSError:
        return False
    return out > newest


# ----------------------------------------------------------------------------- one job (in a worker)


def run_job(job: Job, fmt: str, settings: dict[str, Any], options: dict[str, Any]) -> JobResult:
    """Solve one input and write its output. Never raises for a bad input: the result says why.

    settings: fps, constraint, visemes, distribute, speaker, and fps_given / constraint_given (a
    Papagayo project keeps its own frame rate, an editor project its own settings, unless given)."""
    t0 = time.perf_counter()
    if job.problem:
        return JobResult(job.input, job.output, "failed", job.problem)

    def failed(message: str) -> JobResult:
        return JobResult(job.input, job.output, "failed", message, seconds=time.perf_counter() - t0)

    try:
        import warnings

        from viseme_editor import pipeline
        from viseme_editor.io.atomic import write_atomic
        from viseme_editor.cli.solve import render

        notes: list[str] = []
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                run, dropped = _solve_input(job, settings, notes)
            write_atomic(job.output, render(run, fmt, options))
        except (pipeline.SolveFailed, InputError) as e:
            return failed(str(e))
        except (ValueError, OSError) as e:
            return failed(f"{job.input}: {e}")
        status = "relaxed" if run.status == "relaxed" else "ok"
        return JobResult(job.input, job.output, status, "", int(run.result.trajectory.shape[0]),
                         time.perf_counter() - t0, dropped=dropped, notes=tuple(notes))
    except Exception as e:  # a bug in one job must not stop the batch
        return failed(f"{job.input}: internal error ({type(e).__name__}: {e})")


def _quiet(stage: str, message: str) -> None:
    pass


def _solve_input(job: Job, settings: dict[str, Any], notes: list[str]):
    """(the pipeline run, the speakers dropped) of one input, read the way the single solve reads it."""
    import dataclasses

    from viseme_editor import pipeline
    from viseme_editor.cli.solve import dropped_speakers_line, run_project
    from viseme_editor.io.project import is_project_file
    from viseme_editor.visemes import BuildSettings, load_viseme_set

    speaker = settings.get("speaker")
    bs = BuildSettings(fps=settings.get("fps", 30.0), constraint=settings.get("constraint", 1.0))
    if is_project_file(job.input):
        if speaker is not None:
            raise InputError(job.input, "is an editor project: it holds one track and has no speakers to choose "
                                        f"(--speaker {speaker})")
        vs = load_viseme_set(settings["visemes"]) if settings.get("visemes") is not None else None
        run = run_project(job.input, bs, vs, _quiet, fps_given=settings.get("fps_given", True),
                          constraint_given=settings.get("constraint_given", True), warn=notes.append)
        return run, ()
    text = pipeline.read_transcript(job.transcript) if job.transcript else None
    vs = load_viseme_set(settings.get("visemes"))
    alignment, recording = pipeline.read_input(
        job.input, text=text, text_source=job.transcript, speaker=speaker,
        timing=pipeline.DISTRIBUTE if settings.get("distribute") else pipeline.ALIGN)
    if speaker is None and alignment.dropped_speakers:
        notes.append(dropped_speakers_line(job.input, alignment))
    if not settings.get("fps_given", True) and alignment.fps:  # a Papagayo project: its own frame rate
        bs = dataclasses.replace(bs, fps=float(alignment.fps))
    duration = None if recording is None else float(recording.duration)
    run = pipeline.solve_alignment(alignment, vs, bs, audio_duration=duration)
    return run, alignment.dropped_speakers if speaker is None else ()


# ----------------------------------------------------------------------------- running


class ProgressBar:
    """``[#####-----] 5/10 name`` on a terminal (stderr); silent otherwise."""

    def __init__(self, total: int, stream=None, enabled: bool | None = None) -> None:
        self.stream = stream or sys.stderr
        if enabled is None:
            try:
                enabled = self.stream.isatty()
            except (AttributeError, ValueError, OSError):
                enabled = False
        self.enabled, self.total, self.done = enabled, total, 0

    def step(self, name: str) -> None:
        self.done += 1
        if not self.enabled or not self.total:
            return
        width = 30
        full = int(width * self.done / self.total)
        self.stream.write(f"\r\x1b[K[{'#' * full}{'-' * (width - full)}] {self.done}/{self.total} "
                          f"{os.path.basename(name)[:40]}")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.total:
            self.stream.write("\r\x1b[K")
            self.stream.flush()


def run_batch(jobs: Sequence[Job], fmt: str, settings: dict[str, Any], options: dict[str, Any], *,
              n_jobs: int = 1, dask_address: str | None = None, force: bool = False,
              progress: ProgressBar | None = None, stop: StopSignals | None = None) -> list[JobResult]:
    """Run every job (skipping up-to-date ones unless ``force``); results in the order of ``jobs``.

    When ``stop`` catches SIGINT / SIGTERM, nothing more is started, running jobs are cut off (no
    partial output is left) and the jobs not finished are reported as "interrupted" or "cancelled"."""
    stop = stop or StopSignals()
    results: dict[int, JobResult] = {}
    todo = []
    for i, job in enumerate(jobs):
        if not force and not job.problem and up_to_date(job):
            results[i] = JobResult(job.input, job.output, "skipped", "output is newer than the input")
            if progress:
                progress.step(job.input)
        else:
            todo.append(i)

    def done(i: int, r: JobResult) -> None:
        results[i] = r
        if progress:
            progress.step(r.input)

    runner = run_job  # looked up at call time, so a test entry point can wrap it
    if dask_address:
        _run_dask(jobs, todo, runner, (fmt, settings, options), dask_address, done, stop)
    elif n_jobs <= 1 or len(todo) <= 1:
        _run_here(jobs, todo, runner, (fmt, settings, options), done, stop)
    else:
        _WorkerPool(jobs, runner, (fmt, settings, options), min(n_jobs, len(todo)), done, stop).run(todo)
    for i in todo:
        if i not in results:
            results[i] = JobResult(jobs[i].input, jobs[i].output, "cancelled", "not started: the batch was interrupted")
    return [results[i] for i in range(len(jobs))]


# ----------------------------------------------------------------------------- signals and worker death

CUT_OFF = "interrupted"  # the status of a job that was running when the batch was stopped
RETRIES_AFTER_WORKER_DEATH = 1
_GRACE_SECONDS = 1.0  # a cut-off worker gets this long to clean up before it is killed
_POLL_SECONDS = 0.1


class Interrupted(BaseException):
    """Raised inside a job that is being cut off (a BaseException, so no ``except Exception`` keeps
    it: it unwinds through the atomic write, which removes its temporary file)."""


class StopSignals:
    """While active, SIGINT and SIGTERM only set ``signum`` (the batch loops look at it and stop);
    ``raise_now`` makes the handler raise Interrupted instead, to cut off a job running in this process."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.signum: int | None = None
        self.raise_now = False
        self._previous: dict[int, Any] = {}

    def _handle(self, signum: int, frame: object) -> None:
        self.signum = self.signum or signum
        if self.raise_now:
            self.raise_now = False
            raise Interrupted(signum)

    def __enter__(self) -> "StopSignals":
        if threading.current_thread() is threading.main_thread():
            for s in self.SIGNALS:
                self._previous[s] = signal.signal(s, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        for s, handler in self._previous.items():
            signal.signal(s, handler)
        self._previous.clear()

    @property
    def exit_status(self) -> int:
        """128 + the signal number, the shell's convention: 130 for SIGINT, 143 for SIGTERM."""
        return 128 + int(self.signum or signal.SIGINT)


def worker_died_message(exitcode: int | None) -> str:
    if exitcode is not None and exitcode < 0:
        return f"the worker process died (killed by signal {-exitcode}?)"
    return f"the worker process died (exit status {exitcode})"


def remove_partial_output(job: Job) -> None:
    """Remove the temporary file a killed job may have left beside its output (the atomic write
    renames a complete file into place, so the output itself is never partial)."""
    folder = os.path.dirname(os.path.abspath(job.output))
    for tmp in glob.glob(os.path.join(glob.escape(folder), f".{glob.escape(os.path.basename(job.output))}.*.tmp")):
        try:
            os.unlink(tmp)
        except OSError:
            pass


def _run_here(jobs, todo, runner, args, done, stop: StopSignals) -> None:
    """One job at a time in this process; a signal cuts the running job off."""
    for i in todo:
        if stop.signum:
            return
        stop.raise_now = True
        try:
            r = runner(jobs[i], *args)
        except Interrupted:
            remove_partial_output(jobs[i])
            done(i, JobResult(jobs[i].input, jobs[i].output, CUT_OFF, "cut off by the interrupt; no output written"))
            return
        finally:
            stop.raise_now = False
        done(i, r)


# ----------------------------------------------------------------------------- the local worker pool


def _die_with_parent(parent_pid: int) -> None:
    """Make this worker end when the batch process ends, however it ends (even by SIGKILL)."""
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            PR_SET_PDEATHSIG = 1
            libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
        except (OSError, AttributeError):
            _watch_parent(parent_pid)
    elif os.name == "posix":
        _watch_parent(parent_pid)
    if os.name == "posix" and os.getppid() != parent_pid:  # the parent died before prctl took effect
        os._exit(1)


def _watch_parent(parent_pid: int) -> None:
    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(0.5)
        os.kill(os.getpid(), signal.SIGTERM)

    threading.Thread(target=watch, name="watch-parent", daemon=True).start()


def _preload_job_modules() -> None:
    import viseme_editor.cli.solve  # noqa: F401  (render, and through it the pipeline and exporters)
    import viseme_editor.io.atomic  # noqa: F401
    import viseme_editor.visemes  # noqa: F401


def _cut_off(signum: int, frame: object) -> None:
    raise Interrupted(signum)


def _worker_main(conn, parent_pid: int, runner, args) -> None:
    """A pool worker: jobs in, results out, over its own pipe, until the pipe closes or SIGTERM."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl+C reaches the whole group: the batch decides
    signal.signal(signal.SIGTERM, _cut_off)
    try:
        _die_with_parent(parent_pid)
        while True:
            task = conn.recv()
            if task is None:
                return
            i, job = task
            conn.send((i, runner(job, *args)))
    except (Interrupted, EOFError, OSError):
        return


@dataclass
class _Worker:
    process: Any
    conn: Any
    job: int | None = None


class _WorkerPool:
    """Worker processes that each run one job at a time over their own pipe, so that the batch knows
    which job a dead worker was running: that job alone is retried (once) in a new worker."""

    def __init__(self, jobs: Sequence[Job], runner, args, size: int, done, stop: StopSignals) -> None:
        self.jobs, self.runner, self.args, self.size, self.done, self.stop = jobs, runner, args, size, done, stop
        fork = sys.platform.startswith("linux")
        self.context = multiprocessing.get_context("fork" if fork else "spawn")
        if fork:
            _preload_job_modules()  # imported once here, so a new worker (a replacement too) starts warm
        self.workers: list[_Worker] = []
        self.deaths: dict[int, int] = {}

    def run(self, todo: Sequence[int]) -> None:
        queue = deque(todo)
        try:
            while (queue or self._busy()) and not self.stop.signum:
                self._hand_out(queue)
                self._collect(queue)
        finally:
            self._shut_down()

    def _busy(self) -> list[_Worker]:
        return [w for w in self.workers if w.job is not None]

    def _hand_out(self, queue: deque) -> None:
        for w in [w for w in self.workers if w.job is None and not w.process.is_alive()]:
            self._forget(w)  # died between jobs: nothing to retry
        while queue and not self.stop.signum:
            idle = next((w for w in self.workers if w.job is None), None)
            if idle is None:
                if len(self.workers) >= self.size:
                    return
                idle = self._start_worker()
            idle.job = queue.popleft()
            try:
                idle.conn.send((idle.job, self.jobs[idle.job]))
            except OSError:  # it died meanwhile; _collect sees its sentinel
                pass

    def _start_worker(self) -> _Worker:
        ours, theirs = self.context.Pipe()
        process = self.context.Process(target=_worker_main, args=(theirs, os.getpid(), self.runner, self.args),
                                       name="viseme-solve-batch-worker", daemon=True)
        process.start()
        theirs.close()
        worker = _Worker(process, ours)
        self.workers.append(worker)
        return worker

    def _collect(self, queue: deque) -> None:
        busy = self._busy()
        ready = set(multiprocessing.connection.wait([w.conn for w in busy] + [w.process.sentinel for w in busy],
                                                    timeout=_POLL_SECONDS))
        for w in busy:
            if w.conn in ready or w.process.sentinel in ready:
                self._take_result(w)
                if w.job is not None and not w.process.is_alive():
                    self._worker_died(w, queue)

    def _take_result(self, w: _Worker) -> None:
        try:
            if not w.conn.poll():
                return
            i, result = w.conn.recv()
        except Exception:  # EOF, or a message cut short by the worker's death: no result
            return
        w.job = None
        self.done(i, result)

    def _forget(self, w: _Worker) -> None:
        w.process.join()
        self.workers.remove(w)
        w.conn.close()

    def _worker_died(self, w: _Worker, queue: deque) -> None:
        self._forget(w)
        i, job = w.job, self.jobs[w.job]
        remove_partial_output(job)
        self.deaths[i] = self.deaths.get(i, 0) + 1
        if self.deaths[i] <= RETRIES_AFTER_WORKER_DEATH:
            queue.appendleft(i)  # a new worker takes it next
        else:
            self.done(i, JobResult(job.input, job.output, "failed",
                                   f"{job.input}: {worker_died_message(w.process.exitcode)}"))

    def _shut_down(self) -> None:
        """Stop every worker: idle ones are told to quit, running ones are cut off (SIGTERM, then
        SIGKILL after a grace period); none outlives the batch."""
        for w in self.workers:
            try:
                if w.job is None:
                    w.conn.send(None)
                else:
                    w.process.terminate()
            except OSError:
                pass
        deadline = time.monotonic() + _GRACE_SECONDS
        for w in self.workers:
            w.process.join(max(0.0, deadline - time.monotonic()))
            if w.process.is_alive():
                w.process.kill()
                w.process.join()
            if w.job is not None:
                self._take_result(w)  # it may have finished just before the signal
            if w.job is not None:
                job = self.jobs[w.job]
                remove_partial_output(job)
                self.done(w.job, JobResult(job.input, job.output, CUT_OFF,
                                           "cut off by the interrupt; no output written"))
            w.conn.close()
        self.workers.clear()


# ----------------------------------------------------------------------------- Dask


def _run_dask(jobs, todo, runner, args, address, done, stop: StopSignals) -> None:
    try:
        from distributed import Client, KilledWorker
    except ImportError:
        raise UsageError("--dask needs the optional extra: pip install 'viseme-editor[dask]'") from None
    quiet = _DaskLogsQuiet()  # lost workers and rescheduled keys are ours to report, on one line each
    try:
        client = Client(address, timeout=10)
    except Exception as e:  # OSError, TimeoutError, ValueError for a bad address ...
        quiet.restore()
        raise UsageError(f"--dask {address}: cannot reach the scheduler ({' '.join(str(e).split())})") from None
    pending: dict[Any, int] = {}
    deaths: dict[int, int] = {}
    # Keys (name, job, attempt) put the jobs in one task group, so that the scheduler queues them and
    # hands each worker only as many as it has threads: a lost worker then takes only its own jobs down.
    name = f"viseme-solve-batch-{uuid.uuid4().hex[:12]}"

    def submit(i: int) -> None:
        pending[client.submit(runner, jobs[i], *args, key=(name, i, deaths.get(i, 0)))] = i

    try:
        for i in todo:
            submit(i)
        while pending:
            finished = [f for f in pending if f.done()]  # taken even after a signal: they are done
            for fut in finished:
                i = pending.pop(fut)
                try:
                    r = fut.result()
                except KilledWorker:  # the scheduler gave up on it after its worker(s) died
                    deaths[i] = deaths.get(i, 0) + 1
                    if deaths[i] <= RETRIES_AFTER_WORKER_DEATH and not stop.signum:
                        submit(i)
                        continue
                    r = JobResult(jobs[i].input, jobs[i].output, "failed",
                                  f"{jobs[i].input}: the Dask worker process died running it")
                except Exception as e:
                    r = JobResult(jobs[i].input, jobs[i].output, "failed", f"{jobs[i].input}: worker failed ({e})")
                done(i, r)
            if stop.signum:
                break
            if not finished:
                time.sleep(_POLL_SECONDS)
    finally:
        if pending:  # interrupted: nothing more may start on the cluster
            client.cancel(list(pending), force=True)
            for i in pending.values():
                done(i, JobResult(jobs[i].input, jobs[i].output, "cancelled",
                                  "cancelled on the cluster when the batch was interrupted"))
        client.close()
        quiet.restore()


class _DaskLogsQuiet:
    """Raise the ``distributed`` loggers (each has its own level) above their warnings for the run."""

    def __init__(self) -> None:
        names = ["distributed"] + [n for n in logging.root.manager.loggerDict if n.startswith("distributed.")]
        self.levels = {n: logging.getLogger(n).level for n in names}
        for n in names:
            logging.getLogger(n).setLevel(logging.CRITICAL)

    def restore(self) -> None:
        for n, level in self.levels.items():
            logging.getLogger(n).setLevel(level)


def _dropped_column(r: JobResult) -> str:
    return f" (dropped the speakers {', '.join(repr(s) for s in r.dropped)})" if r.dropped else ""


def summary_table(results: Iterable[JobResult]) -> str:
    rows = [("file", "status", "frames", "seconds", "output / error")]
    for r in results:
        rows.append((r.input, r.status, str(r.frames) if r.frames else "-",
                     f"{r.seconds:.2f}" if r.seconds else "-", " ".join((r.message or r.output).split())
                     + _dropped_column(r)))
    widths = [max(len(row[c]) for row in rows) for c in range(4)]
    lines = ["  ".join(row[c].ljust(widths[c]) for c in range(4)) + "  " + row[4] for row in rows]
    counts: dict[str, int] = {}
    for r in rows[1:]:
        counts[r[1]] = counts.get(r[1], 0) + 1
    lines.append(", ".join(f"{v} {k}" for k, v in sorted(counts.items())) or "no files")
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- command line


def parser() -> argparse.ArgumentParser:
    p = Parser(prog=f"{PROG} batch", description="Solve many inputs into OUTDIR, in parallel.",
               epilog="Exit status: 0 no job failed, 1 any job failed, 2 usage, 130 / 143 interrupted "
                      "(SIGINT / SIGTERM).")
    add_version(p, PROG)
    p.add_argument("inputs", nargs="+", metavar="INPUTS", help="files, folders or glob patterns")
    p.add_argument("-o", "--output", required=True, metavar="OUTDIR", help="output folder (created if missing)")
    add_format_option(p, default="json", help="output format (default json)")
    p.add_argument("--jobs", default=str(os.cpu_count() or 1), metavar="N", help="worker processes (default: cores)")
    p.add_argument("--dask", metavar="ADDRESS", help="run on a Dask distributed scheduler (tcp://host:port)")
    p.add_argument("--force", action="store_true", help="redo jobs whose output is up to date")
    add_solve_options(p)
    add_speaker_option(p)
    add_export_options(p)
    return p


def batch_main(argv: Sequence[str]) -> int:
    """The ``batch`` subcommand; raises UsageError / InputError for ``viseme_editor.cli.main`` to report."""
    try:
        args = parser().parse_args(list(argv))
    except SystemExit as e:  # --help, --version
        return int(e.code or 0)
    n_jobs = whole_number("--jobs", args.jobs, low=1, high=1024.0)
    fps, constraint = fps_and_constraint(args)
    options = export_options(args)
    outdir = args.output
    if os.path.exists(outdir) and not os.path.isdir(outdir):
        raise InputError(outdir, "is not a folder (-o names the output folder in batch mode)")
    try:
        os.makedirs(outdir, exist_ok=True)
    except OSError as e:
        raise InputError(outdir, f"cannot create the output folder ({e.strerror or e})") from None
    files, problems = expand_inputs(args.inputs)
    jobs = plan_jobs(files, outdir, format_extension(args.format))
    settings = {"fps": fps, "constraint": constraint, "visemes": args.visemes, "distribute": args.distribute,
                "speaker": args.speaker, "fps_given": args.fps is not None,
                "constraint_given": args.constraint != CONSTRAINT_DEFAULT}
    bar = ProgressBar(len(jobs))
    with StopSignals() as stop:
        try:
            results = run_batch(jobs, args.format, settings, options, n_jobs=n_jobs, dask_address=args.dask,
                                force=args.force, progress=bar, stop=stop)
        finally:
            bar.close()
        results += [JobResult(msg.split(": ", 1)[0], "", "failed", msg) for msg in problems]
        for r in results:
            for note in r.notes:
                say(note)
            if r.status == "failed":
                say(f"error: {r.message}")
        sys.stdout.write(summary_table(results))
        sys.stdout.flush()
        if stop.signum:
            say(f"error: {interrupted_summary(stop.signum, results)}")
            return stop.exit_status
    return EXIT_FAILED if any(r.status == "failed" for r in results) or not results else EXIT_OK


def interrupted_summary(signum: int, results: Iterable[JobResult]) -> str:
    """``interrupted by SIGINT: 3 finished, 1 failed, 2 cut off, 34 not started``."""
    counts = {"finished": 0, "failed": 0, "cut off": 0, "not started": 0}
    for r in results:
        key = {"failed": "failed", CUT_OFF: "cut off", "cancelled": "not started"}.get(r.status, "finished")
        counts[key] += 1
    return f"interrupted by {signal.Signals(signum).name}: " + ", ".join(f"{v} {k}" for k, v in counts.items())
