"""From an input to the document: the one loader the editor's File > Open and `viseme-solve` share.

An alignment file (with its recording or without), or a recording and its transcript, becomes a
:class:`DocumentState`: one key per phone at the instant the solver targets it (the phone's centre,
or its onset for mouth-shape label sets: the builder's `target_times`), each key spanning its phone
(where a bilabial releases, where a pause lies), and an explicit silence key for every stretch of
>= gap_rest s that no phone covers, up to the audio's end. The solver problem is then built from that
state alone (pipeline/problem.py), for the editor and the command line alike.

No Qt; every bad input ends in :class:`InputError` naming the file and the problem.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass
from typing import Any, Callable, Mapping

from viseme_editor.core import track as tr
from viseme_editor.core.alignment import Alignment
from viseme_editor.core.audio import Audio
from viseme_editor.core.errors import InputError
from viseme_editor.core.track import DocumentState

ALIGN = "align"
DISTRIBUTE = "distribute"
TIMINGS = (ALIGN, DISTRIBUTE)

Progress = Callable[[str, str], None]  # (stage, message): called when a stage starts


def _quiet(stage: str, message: str) -> None:
    pass


# ----------------------------------------------------------------------------- alignment -> state


def silence_label(viseme_set: Any, label_set: str) -> str | None:
    """The label of `label_set` that `viseme_set` resolves to its silence viseme ("sil", Rhubarb's
    "X", Preston Blair's "rest"); None when it has none."""
    from viseme_editor.visemes import SILENCE

    if viseme_set.can_resolve(SILENCE, label_set) and viseme_set.viseme_for(SILENCE, label_set).is_silence:
        return SILENCE
    for label in viseme_set.labels(label_set):
        if label and viseme_set.viseme_for(label, label_set).is_silence:
            return label
    return None


def state_from_alignment(alignment: Alignment, *, audio_duration: float | None = None, settings: Any = None,
                         viseme_set: Any = None, base: DocumentState | None = None) -> DocumentState:
    """The document of `alignment` (see the module docstring).

    settings (a BuildSettings, default BuildSettings()) places the keys (target_time,
    shape_target_time, onset_offset), opens the silence keys (gap_rest), and its dominance_overrides
    (by phone index) become the keys' dominance; when given, it also sets the solve settings' fps
    and constraint (else they are base's).
    base: the document whose settings, viseme set and transcript the new one keeps (a re-alignment);
    without settings, an alignment timed at its own frame rate (Papagayo) sets the document's fps.
    viseme_set: the set that names the silence keys (default: base's, else the bundled one)."""
    from viseme_editor.visemes import BuildSettings, target_times
    from viseme_editor.visemes.builder import check_phone_times

    given, settings = settings, BuildSettings() if settings is None else settings
    base = base or DocumentState()
    if viseme_set is None:
        viseme_set = _viseme_set_of(base)
    check_phone_times(alignment)
    times = target_times(alignment, settings, audio_duration)
    silence = silence_label(viseme_set, alignment.label_set)
    track = tr.track_from_alignment(alignment, times, gap_rest=settings.gap_rest, silence=silence,
                                    audio_duration=audio_duration)
    if settings.dominance_overrides:
        gaps = set() if settings.gap_rest is None or silence is None else \
            set(tr.uncovered(alignment.phones, settings.gap_rest, audio_duration))
        track = _with_dominance(track, gaps, silence, settings.dominance_overrides, len(alignment.phones))
    solve = base.settings if given is None else \
        dataclasses.replace(base.settings, fps=float(settings.fps), constraint=float(settings.constraint))
    if given is None and alignment.fps:  # a Papagayo project keeps the frame rate it was timed in
        solve = dataclasses.replace(solve, fps=float(alignment.fps))
    text = " ".join(w.text for w in alignment.words)
    return DocumentState(track=track, words=alignment.words, label_set=alignment.label_set, settings=solve,
                         viseme_set_json=base.viseme_set_json, transcript=text or base.transcript)


def _viseme_set_of(state: DocumentState) -> Any:
    import json

    from viseme_editor.visemes import load_viseme_set, parse_viseme_set

    if state.viseme_set_json is None:
        return load_viseme_set()
    return parse_viseme_set(json.loads(state.viseme_set_json), source="project viseme set")


def _with_dominance(track: tr.Track, gaps: set, silence: str | None, overrides: Mapping[int, Any],
                    n_phones: int) -> tr.Track:
    """The phone keys (not the silence keys of gaps, which come after them in the phones' order)
    with the dominance the builder's dominance_overrides give phone i."""
    for index in overrides:
        if index >= n_phones:
            raise InputError("settings", f"dominance_overrides[{index}]: no such track index "
                                         f"(the track has {n_phones} phones)")
    out, phone = [], 0
    for key in track:
        if key.label == silence and key.span in gaps:
            out.append(key)
            continue
        value = overrides.get(phone)
        if isinstance(value, Mapping):
            key = dataclasses.replace(key, overrides=tuple(value.items()))
        elif value is not None:
            key = dataclasses.replace(key, dominance=float(value))
        out.append(key)
        phone += 1
    return tuple(out)


# ----------------------------------------------------------------------------- reading inputs


def refuse_special_file(path: str | os.PathLike[str]) -> None:
    """InputError for a pipe, socket or device: reading one can block for ever (load_audio and
    load_viseme_set would open it). Missing files and folders are left to the readers' own messages."""
    p = os.fspath(path)
    if os.path.exists(p) and not os.path.isdir(p) and not os.path.isfile(p):
        raise InputError(p, "is not a regular file (a device or a pipe?)")


def read_alignment_file(path: str | os.PathLike[str], speaker: str | int | None = None) -> Alignment:
    """An alignment file of any format, its source set to the path when the reader left it empty.
    ``speaker``: the speaker or voice to read (a name or 1-based index; None: the file's default)."""
    from viseme_editor.io.alignment import read_alignment

    p = os.fspath(path)
    alignment = read_alignment(p, speaker=speaker)
    return alignment if alignment.source else dataclasses.replace(alignment, source=p)


def load_recording(path: str | os.PathLike[str]) -> Audio:
    """The recording at `path` (never a pipe or a device)."""
    from viseme_editor.io.audio import load_audio

    refuse_special_file(path)
    return load_audio(path)


def time_transcript(recording: Audio, text: str, *, text_source: str | None = None, timing: str = ALIGN,
                    progress: Progress | None = None) -> Alignment:
    """The transcript's phones timed on the recording: by the pocketsphinx forced aligner (ALIGN,
    with its own fallbacks) or spread over the voiced regions (DISTRIBUTE)."""
    from viseme_editor.phonetics import distribute_phonemes, force_align, text_to_phonemes

    say = progress or _quiet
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


def read_input(input_path: str | os.PathLike[str], *, audio: str | os.PathLike[str] | None = None,
               text: str | None = None, text_source: str | None = None, timing: str = ALIGN,
               progress: Progress | None = None, speaker: str | int | None = None,
               ) -> tuple[Alignment, Audio | None]:
    """The timed phones of INPUT and its recording (None for an alignment file given without one).

    INPUT is audio when `io.audio.is_audio_file` says so (it then needs `text`), else an alignment
    file (`audio`: its recording, optional; without it, the recording the file names and that was
    found beside it, as Papagayo projects name theirs). `speaker`: see read_alignment_file."""
    from viseme_editor.io.audio import is_audio_file

    if timing not in TIMINGS:
        raise InputError(None, f"timing: expected one of {', '.join(TIMINGS)}, got {timing!r}")
    say = progress or _quiet
    path = os.fspath(input_path)
    if not path:
        raise InputError(None, "no input file was given (empty path)")
    if not os.path.exists(path):
        raise InputError(path, "file not found")
    if is_audio_file(path):
        if audio is not None and os.path.abspath(os.fspath(audio)) != os.path.abspath(path):
            raise InputError(path, "is audio; --audio is for the recording of an alignment file")
        if text is None:
            raise InputError(path, "is audio and needs its transcript (--text or --text-file) to be aligned")
        say("load", f"reading {path}")
        recording = load_recording(path)
        return time_transcript(recording, text, text_source=text_source, timing=timing, progress=say), recording
    if text is not None:
        raise InputError(path, "is an alignment file; --text/--text-file only apply to audio input")
    say("load", f"reading {path}")
    alignment = read_alignment_file(path, speaker=speaker)
    recording = None
    if audio is not None:
        say("load", f"reading {os.fspath(audio)}")
        recording = load_recording(audio)
    elif alignment.audio_path:
        say("load", f"reading {alignment.audio_path}")
        try:
            recording = load_recording(alignment.audio_path)
        except InputError as e:  # the file's own link is a convenience: solve without it
            alignment = dataclasses.replace(alignment, notes=alignment.notes + (
                f"the recording the file names could not be read ({e}); solved without it",))
    return alignment, recording


@dataclass(frozen=True)
class LoadedInput:
    """An input read: what was read or aligned (its source and notes), the recording, the document."""

    alignment: Alignment
    audio: Audio | None
    state: DocumentState

    @property
    def audio_duration(self) -> float | None:
        return None if self.audio is None else float(self.audio.duration)


def load_document(input_path: str | os.PathLike[str], *, audio: str | os.PathLike[str] | None = None,
                  text: str | None = None, text_source: str | None = None, timing: str = ALIGN,
                  settings: Any = None, viseme_set: Any = None, base: DocumentState | None = None,
                  progress: Progress | None = None, speaker: str | int | None = None) -> LoadedInput:
    """INPUT (see read_input) as the document the editor edits and the command line solves."""
    alignment, recording = read_input(input_path, audio=audio, text=text, text_source=text_source, timing=timing,
                                      progress=progress, speaker=speaker)
    duration = None if recording is None else float(recording.duration)
    state = state_from_alignment(alignment, audio_duration=duration, settings=settings, viseme_set=viseme_set,
                                 base=base)
    return LoadedInput(alignment, recording, state)
