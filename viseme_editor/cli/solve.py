"""``viseme-solve INPUT``: mouth curves from an alignment file, or from audio and its transcript.

    viseme-solve INPUT [--audio FILE] [--text TEXT | --text-file FILE] [--distribute]
                 [--fps N] [--visemes SET.json] [--constraint X] [--format F] [-o OUT] [-v]
                 [--shapes rhubarb|preston_blair] [--hold FRAMES] [--twos] [--tolerance X] [--arkit-mapping FILE]
                 [--mouths DIR] [--size WxH] [--background COLOUR]

``--format`` is json, csv, an export of :mod:`viseme_editor.io.export` (arkit-csv, moho-dat,
rhubarb-json, textgrid, keys-json, pgo) or png: one image per frame into the folder OUT
(:mod:`viseme_editor.cli.png`).

INPUT is an alignment file of any format ``read_alignment`` reads, an editor project (solved with its
own keys, frame rate, constraint, viseme set and recording unless options say otherwise), or an
audio file (told apart by content, then extension). ``--speaker NAME|INDEX`` picks one speaker of a
file with several (an MFA tier pair, a Papagayo voice); without it the default one is read and stderr
says which were dropped. A Papagayo project is solved at its own frame rate unless ``--fps`` is given,
and its recording is found beside it. Audio needs its transcript (``--text`` or ``--text-file``) and is aligned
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
from viseme_editor.cli.options import (CONSTRAINT_DEFAULT, PROG, Parser, UsageError, add_export_options,
                                       add_format_option, add_image_options, add_solve_options, add_speaker_option, add_version,
                                       export_options, fps_and_constraint, image_options,
                                       refuse_overwriting_inputs)
from viseme_editor.io.project import is_project_file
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
                                                  "Papagayo .pgo/.pg2, pocketsphinx JSON, MFA CSV/JSON, CSV), "
                                                  "an editor project (.vproj) or an audio file")
    p.add_argument("--audio", metavar="FILE", help="the recording of an alignment INPUT (sets the clip length)")
    text = p.add_mutually_exclusive_group()
    text.add_argument("--text", metavar="TEXT", help="transcript of an audio INPUT")
    text.add_argument("--text-file", metavar="FILE", help="file holding the transcript of an audio INPUT (UTF-8)")
    add_solve_options(p)
    add_speaker_option(p)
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
    viseme_set = load_viseme_set(args.visemes) if args.visemes is not None or not is_project_file(args.input) \
        else None  # a project may carry its own set
    try:
        with warnings.catch_warnings(record=True) as caught:  # numeric warnings must not break the one-line stderr
            warnings.simplefilter("always", RuntimeWarning)
            run = _run(args, text, text_source, settings, viseme_set, progress)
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
    data = render(run, fmt, {**options, "output": args.output})  # pgo: the sound path relative to it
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


def _run(args: argparse.Namespace, text: str | None, text_source: str | None, settings, viseme_set, progress):
    """Read INPUT (an editor project, an alignment file, or audio with its transcript) and solve it."""
    from viseme_editor import pipeline

    if is_project_file(args.input):
        if text is not None:
            raise InputError(args.input, "is an editor project; --text/--text-file only apply to audio input")
        if args.speaker is not None:
            raise UsageError("--speaker: an editor project holds one track, it has no speakers to choose")
        return run_project(args.input, settings, viseme_set, progress, fps_given=args.fps is not None,
                           constraint_given=args.constraint != CONSTRAINT_DEFAULT, audio=args.audio)
    t0 = time.perf_counter()
    alignment, recording = pipeline.read_input(
        args.input, audio=args.audio, text=text, text_source=text_source, speaker=args.speaker,
        timing=pipeline.DISTRIBUTE if args.distribute else pipeline.ALIGN, progress=progress)
    if args.speaker is None and alignment.dropped_speakers:
        say(dropped_speakers_line(args.input, alignment))
    if args.fps is None and alignment.fps:  # a Papagayo project is solved at its own frame rate
        settings = dataclasses.replace(settings, fps=float(alignment.fps))
    duration = None if recording is None else float(recording.duration)
    return pipeline.solve_alignment(alignment, viseme_set, settings, audio_duration=duration, progress=progress,
                                    timings={"input": time.perf_counter() - t0})


def dropped_speakers_line(path: str, alignment) -> str:
    """The line that says which speakers of a multi-speaker `path` were not read."""
    return (f"{path}: read the speaker {alignment.speaker!r} and dropped "
            + ", ".join(repr(s) for s in alignment.dropped_speakers) + " (choose another with --speaker NAME|INDEX)")


def run_project(path: str, settings, viseme_set, progress, *, fps_given: bool, constraint_given: bool,
                audio: str | None = None, warn=say):
    """An editor project: its own keys, and unless the options say otherwise (``fps_given``,
    ``constraint_given``, ``audio``, a `viseme_set`) its frame rate, constraint, viseme set and
    recording. `warn` is told when the project's recording is missing."""
    from viseme_editor import pipeline
    from viseme_editor.core.track import alignment_from_track
    from viseme_editor.io.project import load_project
    from viseme_editor.pipeline.document import load_recording
    from viseme_editor.visemes import parse_viseme_set

    progress("load", f"reading {path}")
    data = load_project(path)
    state = data.state
    if viseme_set is None:
        viseme_set = _project_viseme_set(state, parse_viseme_set)
    changes = {}
    if not fps_given:
        changes["fps"] = float(state.settings.fps)
    if not constraint_given:
        changes["constraint"] = float(state.settings.constraint)
    settings = dataclasses.replace(settings, **changes)
    state = dataclasses.replace(state, settings=dataclasses.replace(
        state.settings, fps=float(settings.fps), constraint=float(settings.constraint)))  # the document is solved
    audio_path = audio or data.audio_path
    duration = None
    if audio_path:
        if audio is None and not os.path.isfile(audio_path):
            warn(f"{path}: the project's recording {audio_path} is missing; solved without it")
        else:
            duration = float(load_recording(audio_path).duration)
    keys = alignment_from_track(state.track, state.label_set, state.words, duration)
    return pipeline.solve_document(state, viseme_set, settings, audio_duration=duration, progress=progress,
                                   alignment=dataclasses.replace(keys, source=os.fspath(path)))


def _project_viseme_set(state, parse_viseme_set):
    from viseme_editor.visemes import load_viseme_set

    if state.viseme_set_json is None:
        return load_viseme_set()
    return parse_viseme_set(json.loads(state.viseme_set_json), source="the project's viseme set")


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
