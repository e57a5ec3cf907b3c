"""The whole path without a GUI: (alignment file | audio + transcript) -> track -> solver problem -> curves.

    from viseme_editor import pipeline
    run = pipeline.run("line.TextGrid")                                  # an alignment of any format
    run = pipeline.run("line.wav", text="my name is not baldy")          # automatic (forced) alignment
    run.result.curve("lip_aperture"); run.track[0].viseme; run.to_json()

Used by the command line (``viseme_editor.cli``) and meant for the editor and batch jobs: no Qt, no
printing. Each step is also a function of its own (``load_input``, ``build``, ``solve_problem``,
``track_entries``) so that a caller that holds a document can run only what changed.

Steps and what they report
--------------------------
1. ``load_input``: INPUT is an audio file when its content starts like one (RIFF/WAVE, FLAC, Ogg,
   MP3, AIFF ...) or, failing that, when its extension is an audio one; otherwise it is an alignment
   file, read by :func:`viseme_editor.io.alignment.read_alignment` (content decides, extension breaks
   ties). Audio needs a transcript: ``timing="align"`` runs the pocketsphinx forced aligner
   (:func:`viseme_editor.phonetics.force_align`, with its own fallbacks), ``timing="distribute"``
   spreads the transcript's phonemes over the voiced regions without an acoustic model. An alignment
   file may come with its recording (``audio=``): the clip then lasts as long as the audio.
2. ``build``: :func:`viseme_editor.visemes.build_problem` with the given :class:`BuildSettings`.
3. ``solve_problem``: :func:`solver.solve`. The statuses "optimal" and "relaxed" are results; any
   other status (the solver did not converge) is a :class:`SolveFailed`.
4. ``track_entries``: per input phone its start, end, the instant the solver targets, the label, the
   viseme it resolved to and its word.

Every bad input ends in :class:`viseme_editor.core.errors.InputError` (naming the file and the problem).
"""

from __future__ import annotations

import dataclasses
import io
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

from viseme_editor.core.errors import InputError
from viseme_editor.core.alignment import Alignment

__all__ = [
    "AUDIO_EXTENSIONS", "TIMINGS", "Missed", "PipelineResult", "SolveFailed", "TrackEntry", "build", "is_audio_file",
    "load_input", "missed_visemes", "read_transcript", "refuse_special_file", "run", "solve_alignment", "solve_problem", "track_entries",
]

# Extensions taken as audio when the content does not say (libsndfile reads all of these).
AUDIO_EXTENSIONS = frozenset({".wav", ".wave", ".flac", ".ogg", ".oga", ".opus", ".mp3", ".aif", ".aiff", ".aifc",
                              ".au", ".snd", ".caf", ".w64", ".rf64", ".voc", ".sd2", ".wv"})
ALIGN = "align"
DISTRIBUTE = "distribute"
TIMINGS = (ALIGN, DISTRIBUTE)
MAX_TRANSCRIPT_BYTES = 1 << 20
# A miss smaller than this (parameter units) is round-off, not a missed viseme.
MISS_TOLERANCE = 1e-4

Progress = Callable[[str, str], None]  # (stage, message): called when a stage starts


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

    @property
    def status(self) -> str:
        return self.result.status

    @property
    def missed(self) -> tuple[Missed, ...]:
        return missed_visemes(self.problem, self.result, self.track)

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


_AUDIO_MAGIC = (b"RIFF", b"RIFX", b"RF64", b"fLaC", b"OggS", b"ID3", b"FORM", b".snd", b"caff", b"wvpk", b"riff")


def _sniff_audio(head: bytes) -> bool:
    if head.startswith(_AUDIO_MAGIC):
        return True
    # an MPEG audio frame (MP3 without an ID3 tag): 11 sync bits and a valid layer
    return len(head) >= 2 and head[0] == 0xFF and (head[1] & 0xE0) == 0xE0 and (head[1] & 0x06) != 0


def is_audio_file(path: str | os.PathLike[str]) -> bool:
    """True when ``path`` should be read as audio: by its first bytes, else by its extension."""
    p = Path(os.fspath(path))
    head = b""
    try:
        if p.is_file():  # never open a pipe or device here (it could block); the readers refuse them
            with open(p, "rb") as fh:
                head = fh.read(16)
        else:
            return False
    except OSError:
        pass
    if head.startswith((b"\xef\xbb\xbf", b"\xff\xfe", b"\xfe\xff")):  # a text BOM (FF FE is no MP3 frame here)
        return False
    if head and _sniff_audio(head):
        return True
    if head and not head.strip(b"\x00"):
        return p.suffix.lower() in AUDIO_EXTENSIONS
    if head and _looks_like_text(head):
        return False
    return p.suffix.lower() in AUDIO_EXTENSIONS


def _looks_like_text(head: bytes) -> bool:
    if head.startswith((b"\xef\xbb\xbf", b"\xff\xfe", b"\xfe\xff")):
        return True
    try:
        head.decode("utf-8")
    except UnicodeDecodeError as e:
        if e.start < len(head) - 3:  # not just a character cut at the end of the sample
            return False
    return all(b >= 0x20 or b in b"\t\r\n" for b in head)


def refuse_special_file(path: str | os.PathLike[str]) -> None:
    """InputError for a pipe, socket or device: reading one can block for ever (load_audio and
    load_viseme_set would open it). Missing files and folders are left to the readers' own messages."""
    p = os.fspath(path)
    if os.path.exists(p) and not os.path.isdir(p) and not os.path.isfile(p):
        raise InputError(p, "is not a regular file (a device or a pipe?)")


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
    """The timed track of INPUT and the audio duration (None without audio).

    ``text_source`` names where ``text`` came from (a file) in messages. InputError for every bad input.
    """
    if timing not in TIMINGS:
        raise InputError(None, f"timing: expected one of {', '.join(TIMINGS)}, got {timing!r}")
    say = progress or (lambda stage, message: None)
    path = os.fspath(input_path)
    if not path:
        raise InputError(None, "no input file was given (empty path)")
    if not os.path.exists(path):
        raise InputError(path, "file not found")
    if is_audio_file(path):
        from viseme_editor.io.audio import load_audio

        if audio is not None and os.path.abspath(os.fspath(audio)) != os.path.abspath(path):
            raise InputError(path, "is audio; --audio is for the recording of an alignment file")
        if text is None:
            raise InputError(path, "is audio and needs its transcript (--text or --text-file) "
                                   "to be aligned")
        say("load", f"reading {path}")
        recording = load_audio(path)
        return _time_transcript(recording, text, text_source, timing, say), recording.duration
    if text is not None:
        raise InputError(path, "is an alignment file; --text/--text-file only apply to audio input")
    from viseme_editor.io.alignment import read_alignment

    say("load", f"reading {path}")
    alignment = read_alignment(path)
    if not alignment.source:
        alignment = dataclasses.replace(alignment, source=path)
    duration = None
    if audio is not None:
        from viseme_editor.io.audio import load_audio

        say("load", f"reading {os.fspath(audio)}")
        refuse_special_file(audio)
        duration = load_audio(audio).duration
    return alignment, duration


def _time_transcript(recording: Any, text: str, text_source: str | None, timing: str, say: Progress) -> Alignment:
    from viseme_editor.phonetics import distribute_phonemes, force_align, text_to_phonemes

    try:
        transcription = text_to_phonemes(text)
    except ValueError as e:
        raise InputError(text_source or "--text", str(e)) from None
    if not transcription.words:
        raise InputError(text_source or "--text", "the transcript has no words to align")
    if timing == DISTRIBUTE:
        say("align", f"spreading {len(transcription.phonemes)} phonemes over the speech in "
                     f"{recording.duration:.1f} s of audio")
        return distribute_phonemes(recording, transcription)
    say("align", f"aligning {len(transcription.words)} words to {recording.duration:.1f} s of audio (pocketsphinx)")
    return force_align(recording, transcription)


# ----------------------------------------------------------------------------- build and solve


def build(alignment: Alignment, viseme_set: Any, settings: Any, audio_duration: float | None = None) -> Any:
    """The solver problem (a thin wrapper over build_problem)."""
    from viseme_editor.visemes import build_problem

    return build_problem(alignment, viseme_set, settings, audio_duration=audio_duration)


def solve_problem(problem: Any, *, cancel: Callable[[], bool] | None = None) -> tuple[Any, tuple[str, ...]]:
    """``solver.solve``; returns (result, notes). Raises SolveFailed when the solver gives no usable
    result (a status other than optimal / relaxed)."""
    import solver

    result = solver.solve(problem, cancel=cancel)
    if result.status not in (solver.OPTIMAL, solver.RELAXED):
        raise SolveFailed(result.status, result.message)
    return result, ()


def track_entries(alignment: Alignment, viseme_set: Any, problem: Any) -> tuple[TrackEntry, ...]:
    """Per input phone: times, the instant targeted (from the problem itself), label, viseme, word."""
    from viseme_editor.visemes import resolve_track

    visemes = resolve_track(alignment, viseme_set)
    targets = problem.parameters[0].targets if problem.parameters else ()
    out = []
    for i, (ph, v) in enumerate(zip(alignment.phones, visemes)):
        t = targets[i].time if i < len(targets) else ph.centre
        out.append(TrackEntry(float(ph.start), float(ph.end), float(t), ph.label, v.name, ph.word))
    return tuple(out)


def missed_visemes(problem: Any, result: Any, track: Sequence[TrackEntry]) -> tuple[Missed, ...]:
    """The visemes (and rest poses) whose limits the solution misses, one entry per viseme, in time order."""
    scale = {}
    for par in problem.parameters:
        values = [t.mean for t in par.targets] + [v for v in (par.rest_start, par.rest_end) if v is not None]
        scale[par.name] = max(1.0, (max(values) - min(values)) if values else 1.0)
    hits: dict[tuple[int, float], dict[str, Any]] = {}
    n_track = len(track)
    for v in result.violations:
        if v.amount <= MISS_TOLERANCE * (1.0 if v.kind == "velocity" else scale.get(v.parameter, 1.0)):
            continue
        index, label, vis, t = -1, "", "", float(v.time)
        if v.kind == "range":
            par = problem.parameter(v.parameter)
            if v.index < n_track:
                index = v.index
            else:
                label, vis, t = "(gap)", "sil", float(par.targets[v.index].time)
        elif v.kind in ("value_bound", "velocity"):
            index = _track_index_at(track, t, release=v.kind == "velocity")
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


def _track_index_at(track: Sequence[TrackEntry], t: float, *, release: bool) -> int:
    if not track:
        return -1
    if release:  # a release speed sits at the end of its bilabial
        return min(range(len(track)), key=lambda i: abs(track[i].end - t))
    return min(range(len(track)), key=lambda i: abs(track[i].time - t))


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
    alignment, duration = load_input(input_path, audio=audio, text=text, text_source=text_source, timing=timing,
                                     progress=say)
    timings = {"input": time.perf_counter() - t0}
    return solve_alignment(alignment, viseme_set, settings, audio_duration=duration, progress=say, cancel=cancel,
                           timings=timings)


def solve_alignment(alignment: Alignment, viseme_set: Any, settings: Any = None, *,
                    audio_duration: float | None = None, progress: Progress | None = None,
                    cancel: Callable[[], bool] | None = None, timings: dict[str, float] | None = None,
                    ) -> PipelineResult:
    """A track already in hand (the editor's document, a batch job's import) to solved curves."""
    from viseme_editor.visemes import BuildSettings

    say = progress or (lambda stage, message: None)
    settings = BuildSettings() if settings is None else settings
    timings = dict(timings or {})
    t1 = time.perf_counter()
    say("build", f"building the problem for {len(alignment.phones)} phones")
    problem = build(alignment, viseme_set, settings, audio_duration)
    track = track_entries(alignment, viseme_set, problem)
    t2 = time.perf_counter()
    timings["build"] = t2 - t1
    say("solve", f"solving {problem.n_frames} frames x {len(problem.parameters)} parameters")
    result, solve_notes = solve_problem(problem, cancel=cancel)
    timings["solve"] = time.perf_counter() - t2
    notes = tuple(alignment.notes) + solve_notes
    return PipelineResult(alignment=alignment, viseme_set=viseme_set, settings=settings, problem=problem,
                          result=result, track=track, audio_duration=audio_duration, notes=notes, timings=timings)

