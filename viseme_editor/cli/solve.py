"""``viseme-solve``: mouth curves from an alignment file, or from audio and its transcript, without the GUI.

    viseme-solve INPUT [--audio FILE] [--text TEXT | --text-file FILE] [--distribute]
                 [--fps N] [--visemes SET.json] [--constraint X] [--format F] [-o OUT] [-v]
                 [--shapes rhubarb|preston_blair] [--hold FRAMES] [--twos] [--tolerance X] [--arkit-mapping FILE]
    viseme-solve batch INPUTS... -o OUTDIR --format F [--jobs N] [...the same options]

``--format`` is json, csv or an export of :mod:`viseme_editor.io.export` (arkit-csv, moho-dat,
rhubarb-json, textgrid, keys-json). ``batch`` is :mod:`viseme_editor.cli.batch`.

INPUT is an alignment file of any format ``read_alignment`` reads, or an audio file (told apart by
content, then extension). Audio needs its transcript (``--text`` or ``--text-file``) and is aligned
with pocketsphinx; ``--distribute`` spreads the transcript over the voiced regions instead (no
acoustic model). ``--audio`` gives an alignment file its recording (the clip then lasts as long as
the audio). The output (stdout without ``-o``) is JSON::

    {"fps", "n_frames", "parameters": [names], "curves": {name: [value per frame]},
     "track": [{"start", "end", "time", "phoneme", "viseme", "word"}], "status", ...extras}

(``time`` is the instant the solver targets; extras: message, missed, violations, source, label_set,
viseme_set, constraint, duration, notes), or CSV: ``frame,time,<parameters>``, one row per frame.
``--format`` defaults to csv when OUT ends in .csv, else json.

Exit status: 0 success (also for the solver's "relaxed" status, with a warning on stderr naming the
missed visemes), 1 bad input or a file that cannot be read or written, 2 bad usage, 3 the solver did
not finish, 4 an internal error, 130 interrupted. Every failure is one line on stderr, and leaves no
output file: the output is written to a temporary file beside OUT and renamed into place. Progress
is shown on stderr only when stderr is a terminal. Set VISEME_SOLVE_DEBUG=1 for tracebacks of
internal errors.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import os
import sys
import threading
import time
import warnings
from typing import Sequence, TextIO

from viseme_editor.core.errors import InputError
from viseme_editor.io.atomic import write_atomic

PROG = "viseme-solve"
EXIT_OK, EXIT_INPUT, EXIT_USAGE, EXIT_SOLVER, EXIT_INTERNAL, EXIT_INTERRUPTED = 0, 1, 2, 3, 4, 130
MAX_FPS = 1000.0
BASE_FORMATS = ("json", "csv")


def _formats() -> tuple[str, ...]:
    from viseme_editor.io.export import EXPORTERS

    return BASE_FORMATS + tuple(name for name in EXPORTERS if name not in BASE_FORMATS)


FORMATS = _formats()


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, not the usage block
        raise _UsageError(message)


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog=PROG, description="Mouth-parameter curves from a viseme track (spacetime constraints).",
                epilog="Exit status: 0 ok (also 'relaxed'), 1 bad input/file, 2 usage, 3 solver failed, 4 internal error.")
    p.add_argument("input", metavar="INPUT", help="alignment file (TextGrid, HTK .lab/.mlf, Rhubarb TSV/JSON/XML, "
                                                  "Papagayo .pgo/.pg2, pocketsphinx JSON, CSV) or audio file")
    p.add_argument("--audio", metavar="FILE", help="the recording of an alignment INPUT (sets the clip length)")
    text = p.add_mutually_exclusive_group()
    text.add_argument("--text", metavar="TEXT", help="transcript of an audio INPUT")
    text.add_argument("--text-file", metavar="FILE", help="file holding the transcript of an audio INPUT (UTF-8)")
    p.add_argument("--distribute", action="store_true",
                   help="audio INPUT: spread the transcript over the voiced regions instead of forced alignment")
    p.add_argument("--fps", metavar="N", default="30", help="frame rate of the curves (default 30)")
    p.add_argument("--visemes", metavar="SET.json", help="viseme set file (default: the bundled set)")
    p.add_argument("--constraint", metavar="X", default="1",
                   help="global physical-limit scale: 1 = the set's limits, larger = tighter (damped), 0 = none")
    p.add_argument("--format", choices=FORMATS, help="output format (default: csv if OUT ends in .csv, else json)")
    _export_options(p)
    p.add_argument("-o", "--output", metavar="OUT", help="output file (default: stdout)")
    p.add_argument("-v", "--verbose", action="store_true", help="print the importer's and aligner's notes on stderr")
    return p


def _export_options(p: argparse.ArgumentParser) -> None:
    """Options of the exporters (viseme_editor.io.export); each format uses the ones it needs."""
    g = p.add_argument_group("export options")
    g.add_argument("--shapes", choices=("rhubarb", "preston_blair"),
                   help="moho-dat / rhubarb-json: the mouth drawings (default: preston_blair for moho-dat, "
                        "rhubarb for rhubarb-json)")
    g.add_argument("--hold", metavar="FRAMES", default="1", help="moho-dat / rhubarb-json: minimum hold of a drawing")
    g.add_argument("--twos", action="store_true", help="moho-dat / rhubarb-json: animate on twos")
    g.add_argument("--tolerance", metavar="X", default="0.01", help="keys-json: largest error of the keys (default 0.01)")
    g.add_argument("--arkit-mapping", metavar="FILE", help="arkit-csv: parameter to blendshape mapping "
                                                          "(default: resources/export/arkit_mapping.json)")


def export_options(args: argparse.Namespace) -> dict:
    """The exporter keyword options from parsed arguments (usage errors for bad numbers)."""
    hold = _number("--hold", args.hold, low=1.0, low_open=False, what=" (frames)")
    if hold != int(hold):
        raise _UsageError(f"--hold: expected a whole number of frames, got {args.hold!r}")
    opts = {"min_hold": int(hold), "on_twos": bool(args.twos),
            "tolerance": _number("--tolerance", args.tolerance, low=0.0, low_open=True),
            "arkit_mapping": args.arkit_mapping}
    if args.shapes:
        opts["shapes"] = args.shapes
    return opts


def _number(option: str, raw: str, *, low: float, low_open: bool, high: float | None = None, what: str = "") -> float:
    try:
        value = float(raw)
    except (TypeError, ValueError):
        value = math.nan
    ok = math.isfinite(value) and (value > low if low_open else value >= low) and (high is None or value <= high)
    if not ok:
        rng = f"{'>' if low_open else '>='} {low:g}" + (f" and <= {high:g}" if high is not None else "")
        raise _UsageError(f"{option}: expected a number {rng}{what}, got {raw!r}")
    return value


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


def _render(run, fmt: str, options: dict | None = None) -> str:
    if fmt == "csv":
        return run.to_csv()
    if fmt == "json":
        return json.dumps(run.to_json(), allow_nan=False, separators=(",", ":")) + "\n"
    from viseme_editor.io.export import ExportData, render

    return render(ExportData.from_pipeline(run), fmt, **(options or {}))


# ----------------------------------------------------------------------------- main


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _fail(message: str, code: int) -> int:
    sys.stderr.write(f"{PROG}: error: {_one_line(message)}\n")
    sys.stderr.flush()
    return code


def main(argv: Sequence[str] | None = None) -> int:
    # library warnings (g2p guesses ...) go into the output's notes, not raw onto stderr; restored after,
    # so that calling main() in a process that logs (tests, the editor) changes nothing there
    logger = logging.getLogger("viseme_editor")
    quiet = logging.NullHandler()
    was_propagating = logger.propagate
    logger.addHandler(quiet)
    logger.propagate = False
    progress = _Progress(sys.stderr)
    try:
        return _main(argv, progress)
    except _UsageError as e:
        progress.close()
        return _fail(f"{e} (see {PROG} --help)", EXIT_USAGE)
    except InputError as e:
        progress.close()
        return _fail(str(e), EXIT_INPUT)
    except OSError as e:
        progress.close()
        where = f"{e.filename}: " if getattr(e, "filename", None) else ""
        return _fail(f"{where}{e.strerror or e}", EXIT_INPUT)
    except ValueError as e:
        progress.close()
        return _fail(str(e), EXIT_INPUT)
    except KeyboardInterrupt:
        progress.close()
        return _fail("interrupted", EXIT_INTERRUPTED)
    except Exception as e:  # a bug: still one line, unless asked for the traceback
        progress.close()
        if os.environ.get("VISEME_SOLVE_DEBUG"):
            raise
        return _fail(f"internal error ({type(e).__name__}: {e}); set VISEME_SOLVE_DEBUG=1 for details", EXIT_INTERNAL)
    finally:
        progress.close()
        logger.removeHandler(quiet)
        logger.propagate = was_propagating


def _main(argv: Sequence[str] | None, progress: _Progress) -> int:
    from viseme_editor import pipeline

    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["batch"]:
        from viseme_editor.cli.batch import batch_main

        return batch_main(argv[1:], sys.modules[__name__])  # this module (also as __main__): its _UsageError
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # --help
        return int(e.code or 0)
    fps = _number("--fps", args.fps, low=0.0, low_open=True, high=MAX_FPS, what=" (frames per second)")
    constraint = _number("--constraint", args.constraint, low=0.0, low_open=False)
    fmt = args.format or ("csv" if (args.output or "").lower().endswith(".csv") else "json")
    options = export_options(args)
    if args.output == "":
        raise _UsageError("-o: empty output file name")

    text, text_source = args.text, None
    if args.text is not None and not args.text.strip():
        raise InputError("--text", "the transcript is empty")
    if args.text_file is not None:
        text, text_source = pipeline.read_transcript(args.text_file), args.text_file
    if args.distribute and text is None:
        raise _UsageError("--distribute needs a transcript (--text or --text-file) and an audio INPUT")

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
        progress.close()
        return _fail(f"{args.input}: {e}", EXIT_SOLVER)
    numeric = [w for w in caught if issubclass(w.category, RuntimeWarning)]
    if numeric:
        run = dataclasses.replace(run, notes=run.notes + (
            f"{len(numeric)} numeric warning(s) during the solve, first: {_one_line(str(numeric[0].message))}",))
    progress("write", f"writing {args.output or 'stdout'}")
    data = _render(run, fmt, options)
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
            lines.append("warning: the limits conflict (status relaxed): " + _one_line(run.result.message))
    for line in lines:
        sys.stderr.write(f"{PROG}: {_one_line(line)}\n")
    sys.stderr.flush()
