"""``viseme-solve INPUT``: mouth curves from an alignment file, or from audio and its transcript.

    viseme-solve INPUT [--audio FILE] [--text TEXT | --text-file FILE] [--distribute]
                 [--fps N] [--visemes SET.json] [--constraint X] [--format F] [-o OUT] [-v]
                 [--shapes rhubarb|preston_blair] [--hold FRAMES] [--twos] [--tolerance X] [--arkit-mapping FILE]
                 [--mouths DIR] [--size WxH] [--background COLOUR]

``--format`` is json, csv, an export of :mod:`viseme_editor.io.export` (arkit-csv, moho-dat,
rhubarb-json, textgrid, keys-json, pgo) or png: one image per frame into the folder OUT
(:mod:`viseme_editor.cli.png`).

INPUT is an alignment file of any format ``read_alignment`` reads, or an audio file (told apart by
content, then extension). Audio needs its transcript (``--text`` or ``--text-file``) and is aligned
with pocketsphinx; ``--distribute`` spreads the transcript over the voiced regions instead (no
acoustic model). ``--audio`` gives an alignment file its recording (the clip then lasts as long as
the audio). The output (stdout without ``-o``) is JSON::

    {"fps", "n_frames", "parameters": [names], "curves": {name: [value per frame]},
     "track": [{"start", "end", "time", "phoneme", "viseme", "word"}], "status", ...extras}

(``time`` is the instant the solver targets; extras: message, missed, violations, source, label_set,
viseme_set, constraint, duration, notes), or CSV: ``frame,time,<parameters>``, one row per frame.
``--format`` defaults to csv when OUT ends in .csv, else json. The output is written to a temporary
file beside OUT and renamed into place; an OUT that is one of the files read (INPUT, ``--audio``,
``--text-file``, ``--visemes``, ``--arkit-mapping``, by any path or link) is a usage error, and
nothing is read or written. Progress is shown on stderr only when stderr is a terminal.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import threading
import time
import warnings
from typing import Sequence, TextIO

from viseme_editor.core.errors import InputError
from viseme_editor.io.atomic import write_atomic
from viseme_editor.cli.options import (PROG, Parser, UsageError, add_export_options, add_format_option,
                                       add_image_options, add_solve_options, add_version, export_options,
                                       fps_and_constraint, image_options, refuse_overwriting_inputs)
from viseme_editor.cli.status import EXIT_OK, EXIT_SOLVER, CommandFailed, one_line, say

USAGE = f"""%(prog)s INPUT [options]
       %(prog)s batch INPUTS... -o OUTDIR [options]   (many inputs in parallel: %(prog)s batch --help)"""


def parser() -> argparse.ArgumentParser:
    p = Parser(prog=PROG, usage=USAGE,
               description="Mouth-parameter curves from a viseme track (spacetime constraints).",
               epilog="Subcommand: 'batch' solves files, folders or glob patterns into a folder, in parallel "
                      f"(see {PROG} batch --help). Exit status: 0 ok (also 'relaxed'), 1 bad input/file, "
                      "2 usage, 3 solver failed, 4 internal error, 130 interrupted.")
    add_version(p, PROG)
    p.add_argument("input", metavar="INPUT", help="alignment file (TextGrid, HTK .lab/.mlf, Rhubarb TSV/JSON/XML, "
                                                  "Papagayo .pgo/.pg2, pocketsphinx JSON, CSV) or audio file")
    p.add_argument("--audio", metavar="FILE", help="the recording of an alignment INPUT (sets the clip length)")
    text = p.add_mutually_exclusive_group()
    text.add_argument("--text", metavar="TEXT", help="transcript of an audio INPUT")
    text.add_argument("--text-file", metavar="FILE", help="file holding the transcript of an audio INPUT (UTF-8)")
    add_solve_options(p)
    add_format_option(p, default=None, help="output format (default: csv if OUT ends in .csv, else json; "
                                            "png: one image per frame into the folder OUT)", images=True)
    add_export_options(p)
    add_image_options(p)
    p.add_argument("-o", "--output", metavar="OUT", help="output file (default: stdout)")
    p.add_argument("-v", "--verbose", action="store_true", help="print the importer's and aligner's notes on stderr")
    return p


# ----------------------------------------------------------------------------- progress


class _Progress:
    """One self-updating status line on a terminal (stage, message, elapsed seconds); silent otherwise."""

    def __init__(self, stream: TextIO) -> None:
        try:
            self.enabled = stream.isatty()
        except (AttributeError, ValueError, OSError):
            self.enabled = False
        self.stream = stream
        self._line = ""
        self._since = time.monotonic()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def __call__(self, stage: str, message: str) -> None:
        if not self.enabled:
            return
        with self._lock:
            self._line, self._since = message, time.monotonic()
            self._draw()
        if self._thread is None:
            self._thread = threading.Thread(target=self._tick, name="viseme-solve-progress", daemon=True)
            self._thread.start()

    def _draw(self) -> None:
        elapsed = time.monotonic() - self._since
        self.stream.write(f"\r\x1b[K{PROG}: {self._line} ({elapsed:.1f} s)")
        self.stream.flush()

    def _tick(self) -> None:
        while not self._stop.wait(0.25):
            with self._lock:
                if self._line:
                    self._draw()

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(1.0)
        if self.enabled and self._line:
            with self._lock:
                self.stream.write("\r\x1b[K")
                self.stream.flush()
                self._line = ""


# ----------------------------------------------------------------------------- output


def render(run, fmt: str, options: dict | None = None) -> str:
    """The text of a pipeline run in output format `fmt` (json, csv or an exporter's name)."""
    if fmt == "csv":
        return run.to_csv()
    if fmt == "json":
        return json.dumps(run.to_json(), allow_nan=False, separators=(",", ":")) + "\n"
    from viseme_editor.io.export import ExportData, render as render_export

    return render_export(ExportData.from_pipeline(run), fmt, **(options or {}))


# ----------------------------------------------------------------------------- the command


def solve_main(argv: Sequence[str]) -> int:
    """``viseme-solve INPUT ...``; raises UsageError, InputError, OSError ... for ``cli.main`` to report."""
    progress = _Progress(sys.stderr)
    try:
        return _solve(argv, progress)
    finally:
        progress.close()


def _solve(argv: Sequence[str], progress: _Progress) -> int:
    from viseme_editor import pipeline

    try:
        args = parser().parse_args(list(argv))
    except SystemExit as e:  # --help, --version
        return int(e.code or 0)
    fps, constraint = fps_and_constraint(args)
    fmt = args.format or ("csv" if (args.output or "").lower().endswith(".csv") else "json")
    options = export_options(args)
    images = image_options(args) if fmt == "png" else None
    if args.output == "":
        raise UsageError("-o: empty output file name")
    if images is not None:
        from viseme_editor.cli.png import check_output_folder

        if args.output is None:
            raise UsageError("--format png needs -o OUTDIR (the folder for the images)")
        check_output_folder(args.output)
    if args.output is not None:
        refuse_overwriting_inputs(args.output, _read_paths(args))

    text, text_source = args.text, None
    if args.text is not None and not args.text.strip():
        raise InputError("--text", "the transcript is empty")
    if args.text_file is not None:
        text, text_source = pipeline.read_transcript(args.text_file), args.text_file
    if args.distribute and text is None:
        raise UsageError("--distribute needs a transcript (--text or --text-file) and an audio INPUT")

    from viseme_editor.visemes import BuildSettings, load_viseme_set

    settings = BuildSettings(fps=fps, constraint=constraint)
    if args.visemes is not None:
        progress("visemes", f"reading {args.visemes}")
        pipeline.refuse_special_file(args.visemes)
    viseme_set = load_viseme_set(args.visemes)
    try:
        with warnings.catch_warnings(record=True) as caught:  # numeric warnings must not break the one-line stderr
            warnings.simplefilter("always", RuntimeWarning)
            run = pipeline.run(args.input, audio=args.audio, text=text, text_source=text_source,
                               timing=pipeline.DISTRIBUTE if args.distribute else pipeline.ALIGN,
                               settings=settings, viseme_set=viseme_set, progress=progress)
    except pipeline.SolveFailed as e:
        raise CommandFailed(f"{args.input}: {e}", EXIT_SOLVER) from None
    numeric = [w for w in caught if issubclass(w.category, RuntimeWarning)]
    if numeric:
        run = dataclasses.replace(run, notes=run.notes + (
            f"{len(numeric)} numeric warning(s) during the solve, first: {one_line(str(numeric[0].message))}",))
    progress("write", f"writing {args.output or 'stdout'}")
    if images is not None:
        from viseme_editor.cli.png import write_png_sequence

        write_png_sequence(run, args.output, options, images)
        progress.close()
        _warn(run, args)
        return EXIT_OK
    data = render(run, fmt, options)
    if args.output is None:
        progress.close()
        try:
            sys.stdout.write(data)
            sys.stdout.flush()
        except BrokenPipeError:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            return EXIT_OK
    else:
        write_atomic(args.output, data)
        progress.close()
    _warn(run, args)
    return EXIT_OK


def _read_paths(args: argparse.Namespace) -> list[tuple[str, str | None]]:
    """(option, path) of every file the command reads, which -o must never replace."""
    return [("INPUT", args.input), ("--audio", args.audio), ("--text-file", args.text_file),
            ("--visemes", args.visemes), ("--arkit-mapping", args.arkit_mapping),
            ("--mouths", args.mouths)]


def _warn(run, args) -> None:
    lines = []
    if args.verbose:
        lines += [f"note: {n}" for n in run.notes]
    elif run.alignment.source.endswith("+fallback"):
        lines.append("warning: forced alignment needed a fallback for part of the transcript; "
                     "the output's notes say what happened")
    if run.status == "relaxed":
        missed = run.missed
        if missed:
            shown = "; ".join(m.describe() for m in missed[:12])
            more = f"; and {len(missed) - 12} more" if len(missed) > 12 else ""
            lines.append(f"warning: the limits conflict (status relaxed): {len(missed)} viseme(s) missed: {shown}{more}")
        else:
            lines.append("warning: the limits conflict (status relaxed): " + one_line(run.result.message))
    for line in lines:
        say(line)
