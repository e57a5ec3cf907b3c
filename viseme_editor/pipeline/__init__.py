"""The whole path without a GUI: (alignment file | audio + transcript) -> track -> solver problem -> curves.

    from viseme_editor import pipeline
    run = pipeline.run("line.TextGrid")                                  # an alignment of any format
    run = pipeline.run("line.wav", text="my name is not baldy")          # automatic (forced) alignment
    run.result.curve("lip_aperture"); run.track[0].viseme; run.to_json()

Used by the command line (``viseme_editor.cli``) and the editor (``services.session`` opens inputs
with :mod:`.document`, the solve engine builds with :mod:`.problem`): one path, so the editor and
``viseme-solve`` give the same curves for the same input. No Qt, no printing. Each step is also a
function of its own (``load_document``, ``build``, ``solve_problem``, ``track_entries``) so that a
caller that holds a document can run only what changed.

Steps and what they report
--------------------------
1. ``load_document`` (:mod:`.document`): INPUT is an audio file when
   :func:`viseme_editor.io.audio.is_audio_file` says so (its first bytes, else its extension);
   otherwise it is an alignment file, read by :func:`viseme_editor.io.alignment.read_alignment`.
   Audio needs a transcript: ``timing="align"`` runs the pocketsphinx forced aligner
   (:func:`viseme_editor.phonetics.force_align`, with its own fallbacks), ``timing="distribute"``
   spreads the transcript's phonemes over the voiced regions without an acoustic model. An alignment
   file may come with its recording (``audio=``): the clip then lasts as long as the audio. The
   timed phones become the editor's document: one key per phone at its target instant, spanning
   the phone, and a silence key per stretch no phone covers.
2. ``build``: the document's problem (:func:`.problem.build_document_problem`) with the given
   :class:`BuildSettings`.
3. ``solve_problem``: :func:`solver.solve`. The statuses "optimal" and "relaxed" are results; any
   other status (the solver did not converge) is a :class:`SolveFailed`.
4. ``track_entries``: per key its phone's start and end, the instant the solver targets, the label,
   the viseme it resolved to and its word (the input's phones, and the silence keys of its gaps).

Every bad input ends in :class:`viseme_editor.core.errors.InputError` (naming the file and the problem),
also a clip too long to solve in the memory there is (:class:`SolveTooLarge`, see :mod:`.memory`):
refused after reading, before the build and the solve allocate anything per frame.
"""

from __future__ import annotations

import bisect
import dataclasses
import io
import os
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

from viseme_editor.core.errors import InputError
from viseme_editor.core.alignment import Alignment

from viseme_editor.pipeline.memory import SolveTooLarge, check_document_memory
from viseme_editor.pipeline.document import (
    ALIGN, DISTRIBUTE, TIMINGS, LoadedInput, Progress, load_document, read_input, refuse_special_file,
    state_from_alignment,
)

__all__ = [
    "ALIGN", "AUDIO_EXTENSIONS", "DISTRIBUTE", "TIMINGS", "LoadedInput", "Missed", "PipelineResult", "SolveFailed",
    "SolveTooLarge",
    "TrackEntry", "build", "is_audio_file", "load_document", "load_input", "missed_visemes", "read_input",
    "read_transcript", "refuse_special_file", "run", "solve_alignment", "solve_document", "solve_problem",
    "state_from_alignment", "track_entries",
]

MAX_TRANSCRIPT_BYTES = 1 << 20
# A miss smaller than this (parameter units) is round-off, not a missed viseme.
MISS_TOLERANCE = 1e-4


class SolveFailed(Exception):
    """The solver stopped without a usable result (status other than optimal / relaxed)."""

    def __init__(self, status: str, message: str) -> None:
        self.status = status
        super().__init__(f"the solver did not finish (status {status}: {message})")


@dataclass(frozen=True)
class TrackEntry:
    """One phone of the input as the solver saw it. ``time`` is the instant it is targeted."""

    start: float
    end: float
    time: float
    phoneme: str
    viseme: str
    word: str

    def to_dict(self) -> dict[str, Any]:
        return {"start": self.start, "end": self.end, "time": self.time, "phoneme": self.phoneme,
                "viseme": self.viseme, "word": self.word}


@dataclass(frozen=True)
class Missed:
    """A viseme (track index) whose limits the relaxed solution could not meet."""

    index: int  # track index; -1 for the rest pose at an end or a gap rest
    phoneme: str
    viseme: str
    time: float
    parameters: tuple[str, ...]
    amount: float  # the largest miss, parameter units (per second for a release speed)

    def describe(self) -> str:
        return f"{self.phoneme} ({self.viseme}) at {self.time:.3f} s [{', '.join(self.parameters)}]"

    def to_dict(self) -> dict[str, Any]:
        return {"index": self.index, "phoneme": self.phoneme, "viseme": self.viseme, "time": self.time,
                "parameters": list(self.parameters), "amount": self.amount}


@dataclass(frozen=True)
class PipelineResult:
    alignment: Alignment
    viseme_set: Any  # viseme_editor.visemes.VisemeSet
    settings: Any  # viseme_editor.visemes.BuildSettings
    problem: Any  # solver.Problem
    result: Any  # solver.SolveResult
    track: tuple[TrackEntry, ...]
    audio_duration: float | None = None
    notes: tuple[str, ...] = ()
    timings: dict[str, float] = field(default_factory=dict)  # seconds per stage
    state: Any = None  # the DocumentState solved (what the editor would open)
    # the visemes the solution misses (missed_visemes): found once, when the result is made, for the
    # JSON output and the command line's warning alike (dataclasses.replace finds them again)
    missed: tuple[Missed, ...] = field(init=False, default=(), compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "missed", missed_visemes(self.problem, self.result, self.track))

    @property
    def status(self) -> str:
        return self.result.status

    def to_json(self) -> dict[str, Any]:
        """The ``--format json`` document: fps, n_frames, parameters, curves, track, status (+ extras)."""
        r = self.result
        names = list(r.parameter_names)
        return {
            "fps": float(self.problem.fps),
            "n_frames": int(r.trajectory.shape[0]),
            "parameters": names,
            "curves": {name: [float(v) for v in r.trajectory[:, j]] for j, name in enumerate(names)},
            "track": [e.to_dict() for e in self.track],
            "status": r.status,
            # extras
            "message": r.message,
            "missed": [m.to_dict() for m in self.missed],
            "violations": [v.to_dict() for v in r.violations],
            "source": self.alignment.source,
            "label_set": self.alignment.label_set,
            "viseme_set": self.viseme_set.name,
            "constraint": float(self.settings.constraint),
            "duration": (r.trajectory.shape[0] - 1) / float(self.problem.fps),
            "notes": list(self.notes),
        }

    def to_csv(self) -> str:
        """The ``--format csv`` text: header ``frame,time,<parameters>``, one row per frame."""
        r = self.result
        out = io.StringIO()
        out.write(",".join(["frame", "time", *r.parameter_names]) + "\n")
        fps = float(self.problem.fps)
        for k in range(r.trajectory.shape[0]):
            values = ",".join(_fmt(v) for v in r.trajectory[k])
            out.write(f"{k},{_fmt(k / fps)},{values}\n")
        return out.getvalue()


def _fmt(v: float) -> str:
    s = f"{float(v) + 0.0:.6f}"
    return "0.000000" if s == "-0.000000" else s


# ----------------------------------------------------------------------------- input


def __getattr__(name: str) -> Any:
    if name == "AUDIO_EXTENSIONS":
        from viseme_editor.io.audio import AUDIO_EXTENSIONS

        return AUDIO_EXTENSIONS
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def is_audio_file(path: str | os.PathLike[str]) -> bool:
    """True when ``path`` should be read as audio (:func:`viseme_editor.io.audio.is_audio_file`)."""
    from viseme_editor.io.audio import is_audio_file as sniff

    return sniff(path)


def read_transcript(path: str | os.PathLike[str]) -> str:
    """The text of a transcript file (UTF-8, with or without BOM). InputError naming the file otherwise."""
    p = os.fspath(path)
    if not os.path.exists(p):
        raise InputError(p, "transcript file not found")
    if os.path.isdir(p):
        raise InputError(p, "is a folder, not a transcript file")
    if not os.path.isfile(p):
        raise InputError(p, "is not a regular file (a device or a pipe?)")
    try:
        with open(p, "rb") as fh:
            data = fh.read(MAX_TRANSCRIPT_BYTES + 1)
    except OSError as e:
        raise InputError(p, f"cannot read the transcript ({e.strerror or e})") from None
    if len(data) > MAX_TRANSCRIPT_BYTES:
        raise InputError(p, "is too large for a transcript (over 1 MB)")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise InputError(p, f"the transcript is not UTF-8 text (byte {e.start})") from None
    if "\x00" in text:
        raise InputError(p, "the transcript is not text (it contains NUL bytes)")
    if not text.strip():
        raise InputError(p, "the transcript is empty")
    return text


def load_input(input_path: str | os.PathLike[str], *, audio: str | os.PathLike[str] | None = None,
               text: str | None = None, text_source: str | None = None, timing: str = ALIGN,
               progress: Progress | None = None) -> tuple[Alignment, float | None]:
    """The timed track of INPUT and the audio duration (None without audio): see read_input.

    ``text_source`` names where ``text`` came from (a file) in messages. InputError for every bad input.
    """
    alignment, recording = read_input(input_path, audio=audio, text=text, text_source=text_source, timing=timing,
                                      progress=progress)
    return alignment, None if recording is None else float(recording.duration)


# ----------------------------------------------------------------------------- build and solve


def build(alignment: Alignment, viseme_set: Any, settings: Any, audio_duration: float | None = None) -> Any:
    """The solver problem of the alignment's document (state_from_alignment, then build_document_problem)."""
    from viseme_editor.pipeline.problem import build_document_problem

    state = _checked_state(alignment, viseme_set, settings, audio_duration)
    check_document_memory(state, viseme_set, audio_duration, settings, alignment.source or None)
    return build_document_problem(state, viseme_set, audio_duration, settings)


def _checked_state(alignment: Alignment, viseme_set: Any, settings: Any, audio_duration: float | None) -> Any:
    """The document of the alignment; a label the set cannot resolve is an InputError naming the
    input's file and phone (not the document's key)."""
    from viseme_editor.visemes import BuildSettings, resolve_track

    resolve_track(alignment, viseme_set)
    return state_from_alignment(alignment, audio_duration=audio_duration,
                                settings=BuildSettings() if settings is None else settings, viseme_set=viseme_set)


def solve_problem(problem: Any, *, cancel: Callable[[], bool] | None = None) -> tuple[Any, tuple[str, ...]]:
    """``solver.solve``; returns (result, notes). Raises SolveFailed when the solver gives no usable
    result (a status other than optimal / relaxed)."""
    import solver

    result = solver.solve(problem, cancel=cancel)
    if result.status not in (solver.OPTIMAL, solver.RELAXED):
        raise SolveFailed(result.status, result.message)
    return result, ()


def track_entries(alignment: Alignment, viseme_set: Any, problem: Any) -> tuple[TrackEntry, ...]:
    """Per phone of ``alignment`` (a document's: one per key, track.alignment_from_track): times, the
    instant targeted (from the problem itself), label, viseme, word."""
    from viseme_editor.visemes import resolve_track

    visemes = resolve_track(alignment, viseme_set)
    targets = problem.parameters[0].targets if problem.parameters else ()
    out = []
    for i, (ph, v) in enumerate(zip(alignment.phones, visemes)):
        t = targets[i].time if i < len(targets) else ph.centre
        out.append(TrackEntry(float(ph.start), float(ph.end), float(t), ph.label, v.name, ph.word))
    return tuple(out)


def missed_visemes(problem: Any, result: Any, track: Sequence[TrackEntry]) -> tuple[Missed, ...]:
    """The visemes (and rest poses) whose limits the solution misses, one entry per viseme, in time order.

    Linear in the violations (a nearest-key look-up is a bisection): 100k tiny phones have tens of
    thousands of violations."""
    scale = {}
    for par in problem.parameters:
        values = [t.mean for t in par.targets] + [v for v in (par.rest_start, par.rest_end) if v is not None]
        scale[par.name] = max(1.0, (max(values) - min(values)) if values else 1.0)
    by_name = {par.name: par for par in problem.parameters}
    nearest_target = _Nearest([e.time for e in track])
    nearest_release = _Nearest([e.end for e in track])  # a release speed sits at the end of its bilabial
    hits: dict[tuple[int, float], dict[str, Any]] = {}
    n_track = len(track)
    for v in result.violations:
        if v.amount <= MISS_TOLERANCE * (1.0 if v.kind == "velocity" else scale.get(v.parameter, 1.0)):
            continue
        index, label, vis, t = -1, "", "", float(v.time)
        if v.kind == "range":
            if v.index < n_track:
                index = v.index
            else:
                label, vis, t = "(gap)", "sil", float(by_name[v.parameter].targets[v.index].time)
        elif v.kind in ("value_bound", "velocity"):
            index = (nearest_release if v.kind == "velocity" else nearest_target).index(t)
        else:
            label, vis = ("(rest at start)" if v.kind == "rest_start" else "(rest at end)"), "rest"
        if index >= 0:
            e = track[index]
            label, vis, t = e.phoneme, e.viseme, e.time
        key = (index, round(t, 6)) if index < 0 else (index, 0.0)
        entry = hits.setdefault(key, {"index": index, "phoneme": label, "viseme": vis, "time": t,
                                      "parameters": [], "amount": 0.0})
        if v.parameter not in entry["parameters"]:
            entry["parameters"].append(v.parameter)
        entry["amount"] = max(entry["amount"], float(v.amount))
    out = [Missed(h["index"], h["phoneme"], h["viseme"], h["time"], tuple(h["parameters"]), h["amount"])
           for h in hits.values()]
    return tuple(sorted(out, key=lambda m: (m.time, m.index)))


class _Nearest:
    """The index of the value nearest to t, the lowest index on a tie: what
    ``min(range(n), key=lambda i: abs(values[i] - t))`` gives, in O(log n) per look-up. Values need
    not be sorted (a dragged key's span may overlap its neighbours')."""

    def __init__(self, values: Sequence[float]) -> None:
        first: dict[float, int] = {}
        for i, x in enumerate(values):
            first.setdefault(x, i)
        self._values = sorted(first)
        self._first = [first[x] for x in self._values]

    def index(self, t: float) -> int:
        values = self._values
        if not values:
            return -1
        # |x - t| grows (weakly, in floating point) away from t on either side, so the nearest are
        # the neighbours of t's insertion point and the run of equal distances next to them
        right = bisect.bisect_left(values, t)
        best = min(abs(values[i] - t) for i in (right - 1, right) if 0 <= i < len(values))
        lo = right - 1
        while lo >= 0 and abs(values[lo] - t) == best:
            lo -= 1
        hi = right
        while hi < len(values) and abs(values[hi] - t) == best:
            hi += 1
        nearest = self._first[lo + 1:hi]
        return min(nearest) if nearest else 0  # t is NaN: min() over NaN distances keeps the first


# ----------------------------------------------------------------------------- everything


def run(input_path: str | os.PathLike[str], *, audio: str | os.PathLike[str] | None = None,
        text: str | None = None, text_source: str | None = None, timing: str = ALIGN,
        settings: Any = None, viseme_set: Any = None, visemes_path: str | os.PathLike[str] | None = None,
        progress: Progress | None = None, cancel: Callable[[], bool] | None = None) -> PipelineResult:
    """INPUT (alignment file, or audio with ``text``) to solved curves. See the module docstring."""
    from viseme_editor.visemes import BuildSettings, load_viseme_set

    say = progress or (lambda stage, message: None)
    settings = BuildSettings() if settings is None else settings
    t0 = time.perf_counter()
    if viseme_set is None:
        viseme_set = load_viseme_set(visemes_path)
    alignment, recording = read_input(input_path, audio=audio, text=text, text_source=text_source, timing=timing,
                                      progress=say)
    timings = {"input": time.perf_counter() - t0}
    duration = None if recording is None else float(recording.duration)
    return solve_alignment(alignment, viseme_set, settings, audio_duration=duration, progress=say, cancel=cancel,
                           timings=timings)


def solve_alignment(alignment: Alignment, viseme_set: Any, settings: Any = None, *,
                    audio_duration: float | None = None, progress: Progress | None = None,
                    cancel: Callable[[], bool] | None = None, timings: dict[str, float] | None = None,
                    ) -> PipelineResult:
    """A timed track in hand (a batch job's import, an aligner's result) to solved curves, through
    its document (state_from_alignment) like the editor."""
    from viseme_editor.visemes import BuildSettings

    settings = BuildSettings() if settings is None else settings
    state = _checked_state(alignment, viseme_set, settings, audio_duration)
    return solve_document(state, viseme_set, settings, audio_duration=audio_duration, alignment=alignment,
                          progress=progress, cancel=cancel, timings=timings)


def solve_document(state: Any, viseme_set: Any, settings: Any = None, *, audio_duration: float | None = None,
                   alignment: Alignment | None = None, progress: Progress | None = None,
                   cancel: Callable[[], bool] | None = None, timings: dict[str, float] | None = None,
                   ) -> PipelineResult:
    """A document (DocumentState) to solved curves. ``alignment``: the input it came from (its
    source, label set and notes go into the result); default the document's own phones."""
    from viseme_editor.core.track import alignment_from_track
    from viseme_editor.pipeline.problem import build_document_problem
    from viseme_editor.visemes import BuildSettings

    say = progress or (lambda stage, message: None)
    settings = BuildSettings() if settings is None else settings
    timings = dict(timings or {})
    t1 = time.perf_counter()
    keys = alignment_from_track(state.track, state.label_set, state.words, audio_duration)
    source = None if alignment is None else alignment.source or None  # the document's keys name no file
    alignment = keys if alignment is None else alignment
    check_document_memory(state, viseme_set, audio_duration, settings, source, keys)
    say("build", f"building the problem for {len(state.track)} keys")
    problem = build_document_problem(state, viseme_set, audio_duration, settings)
    track = tuple(e if k.span is None else dataclasses.replace(e, start=k.span[0], end=k.span[1])
                  for e, k in zip(track_entries(keys, viseme_set, problem), state.track))  # the phones as read
    t2 = time.perf_counter()
    timings["build"] = t2 - t1
    say("solve", f"solving {problem.n_frames} frames x {len(problem.parameters)} parameters")
    result, solve_notes = solve_problem(problem, cancel=cancel)
    timings["solve"] = time.perf_counter() - t2
    notes = tuple(alignment.notes) + solve_notes
    return PipelineResult(alignment=alignment, viseme_set=viseme_set, settings=settings, problem=problem,
                          result=result, track=track, audio_duration=audio_duration, notes=notes, timings=timings,
                          state=state)
