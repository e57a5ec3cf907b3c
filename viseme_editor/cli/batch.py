"""``viseme-solve batch INPUTS... -o OUTDIR --format F [--jobs N] [--dask ADDRESS] [--force]``.

INPUTS are files, folders (their alignment and audio files, by extension, not recursive) or glob patterns. A file is a job when it is an
alignment file, or an audio file with its transcript beside it (same stem, ``.txt``); ``.txt`` files
themselves are transcripts, not jobs, and hidden files are skipped. Each job writes
``OUTDIR/<stem><extension of F>`` (``<name><extension>`` where two inputs share a stem) atomically.

Jobs run in parallel across processes (``--jobs``, default: the number of cores), or on a Dask
distributed scheduler (``--dask ADDRESS``, the optional ``dask`` extra). A failing file is reported
(one line naming it) without stopping the others. A re-run skips a job whose output is newer than
its input and transcript (``--force`` redoes everything). On a terminal a progress bar runs on
stderr; at the end a summary table (file, status, frames, seconds, output or error) goes to stdout.
Exit status: 0 when no job failed, 1 when any did, 2 for bad usage.
"""

from __future__ import annotations

import argparse
import glob
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Any, Iterable, Sequence

from viseme_editor.core.errors import InputError
from viseme_editor.cli.options import (PROG, Parser, UsageError, add_export_options, add_format_option,
                                       add_solve_options, add_version, export_options, format_extension,
                                       fps_and_constraint, same_file, whole_number)
from viseme_editor.cli.status import say

EXIT_OK, EXIT_FAILED = 0, 1
TRANSCRIPT_EXT = ".txt"
# In a folder, only files with these extensions are jobs (a README or an image beside the takes is
# not a failed job); files named on the command line are always tried.
INPUT_EXTENSIONS = {".textgrid", ".lab", ".mlf", ".rec", ".tsv", ".json", ".xml", ".pgo", ".pg2", ".csv",
                    ".wav", ".flac", ".ogg", ".oga", ".opus", ".mp3", ".aif", ".aiff"}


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
    """Solve one input and write its output. Never raises for a bad input: the result says why."""
    t0 = time.perf_counter()
    if job.problem:
        return JobResult(job.input, job.output, "failed", job.problem)
    try:
        import warnings

        from viseme_editor import pipeline
        from viseme_editor.io.atomic import write_atomic
        from viseme_editor.visemes import BuildSettings, load_viseme_set
        from viseme_editor.cli.solve import render

        try:
            text = pipeline.read_transcript(job.transcript) if job.transcript else None
            vs = load_viseme_set(settings.get("visemes"))
            bs = BuildSettings(fps=settings.get("fps", 30.0), constraint=settings.get("constraint", 1.0))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                run = pipeline.run(job.input, text=text, text_source=job.transcript, settings=bs, viseme_set=vs,
                                   timing=pipeline.DISTRIBUTE if settings.get("distribute") else pipeline.ALIGN)
            data = render(run, fmt, options)
            write_atomic(job.output, data)
        except pipeline.SolveFailed as e:
            return JobResult(job.input, job.output, "failed", str(e), seconds=time.perf_counter() - t0)
        except InputError as e:
            return JobResult(job.input, job.output, "failed", str(e), seconds=time.perf_counter() - t0)
        except (ValueError, OSError) as e:
            return JobResult(job.input, job.output, "failed", f"{job.input}: {e}", seconds=time.perf_counter() - t0)
        status = "relaxed" if run.status == "relaxed" else "ok"
        return JobResult(job.input, job.output, status, "", int(run.result.trajectory.shape[0]),
                         time.perf_counter() - t0)
    except Exception as e:  # a bug in one job must not stop the batch
        return JobResult(job.input, job.output, "failed", f"{job.input}: internal error ({type(e).__name__}: {e})",
                         seconds=time.perf_counter() - t0)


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
              progress: ProgressBar | None = None) -> list[JobResult]:
    """Run every job (skipping up-to-date ones unless ``force``); results in the order of ``jobs``."""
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

    if dask_address:
        _run_dask(jobs, todo, fmt, settings, options, dask_address, done)
    elif n_jobs <= 1 or len(todo) <= 1:
        for i in todo:
            done(i, run_job(jobs[i], fmt, settings, options))
    else:
        with ProcessPoolExecutor(max_workers=min(n_jobs, len(todo))) as pool:
            futures = {pool.submit(run_job, jobs[i], fmt, settings, options): i for i in todo}
            for fut in as_completed(futures):
                i = futures[fut]
                try:
                    r = fut.result()
                except Exception as e:  # a worker died (killed, out of memory)
                    r = JobResult(jobs[i].input, jobs[i].output, "failed", f"{jobs[i].input}: worker failed ({e})")
                done(i, r)
    return [results[i] for i in range(len(jobs))]


def _run_dask(jobs, todo, fmt, settings, options, address, done) -> None:
    try:
        from distributed import Client, as_completed as dask_completed
    except ImportError:
        raise UsageError("--dask needs the optional extra: pip install 'viseme-editor[dask]'") from None
    try:
        client = Client(address, timeout=10)
    except Exception as e:  # OSError, TimeoutError, ValueError for a bad address ...
        raise UsageError(f"--dask {address}: cannot reach the scheduler ({' '.join(str(e).split())})") from None
    try:
        futures = {client.submit(run_job, jobs[i], fmt, settings, options, pure=False): i for i in todo}
        for fut in dask_completed(list(futures)):
            i = futures[fut]
            try:
                r = fut.result()
            except Exception as e:
                r = JobResult(jobs[i].input, jobs[i].output, "failed", f"{jobs[i].input}: worker failed ({e})")
            done(i, r)
    finally:
        client.close()


def summary_table(results: Iterable[JobResult]) -> str:
    rows = [("file", "status", "frames", "seconds", "output / error")]
    for r in results:
        rows.append((r.input, r.status, str(r.frames) if r.frames else "-",
                     f"{r.seconds:.2f}" if r.seconds else "-", " ".join((r.message or r.output).split())))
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
               epilog="Exit status: 0 no job failed, 1 any job failed, 2 usage.")
    add_version(p, PROG)
    p.add_argument("inputs", nargs="+", metavar="INPUTS", help="files, folders or glob patterns")
    p.add_argument("-o", "--output", required=True, metavar="OUTDIR", help="output folder (created if missing)")
    add_format_option(p, default="json", help="output format (default json)")
    p.add_argument("--jobs", default=str(os.cpu_count() or 1), metavar="N", help="worker processes (default: cores)")
    p.add_argument("--dask", metavar="ADDRESS", help="run on a Dask distributed scheduler (tcp://host:port)")
    p.add_argument("--force", action="store_true", help="redo jobs whose output is up to date")
    add_solve_options(p)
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
    settings = {"fps": fps, "constraint": constraint, "visemes": args.visemes, "distribute": args.distribute}
    bar = ProgressBar(len(jobs))
    try:
        results = run_batch(jobs, args.format, settings, options, n_jobs=n_jobs, dask_address=args.dask,
                            force=args.force, progress=bar)
    finally:
        bar.close()
    results += [JobResult(msg.split(": ", 1)[0], "", "failed", msg) for msg in problems]
    for r in results:
        if r.status == "failed":
            say(f"error: {r.message}")
    sys.stdout.write(summary_table(results))
    sys.stdout.flush()
    return EXIT_FAILED if any(r.status == "failed" for r in results) or not results else EXIT_OK
