"""The editable viseme track and the document's solve settings: frozen, hashable, Qt-free data.

A track is a tuple of :class:`VisemeKey` in strictly increasing time. Each key is one viseme target:
the instant the solver pulls the mouth towards the viseme of ``label`` (resolved by the viseme set in
the document's ``label_set``), with the animator's per-key dominance scale, per-parameter dominance
overrides and sigma scale. The pure functions here (bounded shifts, insert, delete) are what the
editing commands use; they are tested without Qt.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Iterable, Mapping, Sequence

from viseme_editor.core.alignment import ARPABET, Alignment, Phone, Word, uncovered

# Two keys never get closer than this (seconds): a drag stops at a neighbour.
MIN_SPACING = 0.005
# No key before this time: the solver pins the first frames to the rest pose (a target there is void).
EDGE = 0.05
MODELS = ("spacetime", "cohen_massaro", "spline")
MODEL_TITLES = {"spacetime": "Spacetime constraints", "cohen_massaro": "Cohen-Massaro", "spline": "Cubic spline"}
# NTSC rates are the exact ratios (24000/1001 ...): every frame time is k / fps of this one float
FPS_CHOICES = (12.0, 15.0, 24000 / 1001, 24.0, 25.0, 30000 / 1001, 30.0, 48.0, 50.0, 60000 / 1001, 60.0)


@dataclass(frozen=True)
class VisemeKey:
    """One viseme on the track.

    dominance: scales the viseme's dominance on every parameter (1.0 = the set's values).
    overrides: (parameter, dominance) pairs that replace the scaled value on those parameters.
    sigma_scale: multiplies the viseme's sigma (> 1 looser, < 1 tighter).
    span: (start, end) of the phone the key stands for, when it came from an alignment: where the
        lips release a bilabial and where a pause lies. It moves with the key (see `moved`); None for
        a key placed by hand (its phone then reaches half way to its neighbours).
    """

    time: float
    label: str
    dominance: float = 1.0
    overrides: tuple[tuple[str, float], ...] = ()
    sigma_scale: float = 1.0
    word: str = ""
    span: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "overrides", tuple(sorted((str(p), float(v)) for p, v in dict(self.overrides).items())))
        if self.span is not None:
            start, end = (float(t) for t in self.span)
            object.__setattr__(self, "span", (start, end))

    def moved(self, time: float) -> "VisemeKey":
        """The key at `time`, its phone's span shifted with it."""
        if self.span is None or time == self.time:
            return replace(self, time=time)
        dt = time - self.time
        return replace(self, time=time, span=(self.span[0] + dt, self.span[1] + dt))

    @property
    def override_map(self) -> dict[str, float]:
        return dict(self.overrides)

    def with_override(self, parameter: str, value: float | None) -> "VisemeKey":
        o = self.override_map
        if value is None:
            o.pop(parameter, None)
        else:
            o[parameter] = min(1.0, max(0.0, float(value)))
        return replace(self, overrides=tuple(o.items()))


Track = tuple[VisemeKey, ...]


@dataclass(frozen=True)
class SolveSettings:
    """Global settings of the solve: frame rate, the acceleration "constraint", the model shown and an overlay."""

    fps: float = 30.0
    constraint: float = 1.0
    model: str = "spacetime"
    overlay: str | None = None

    def __post_init__(self) -> None:
        if not (isinstance(self.fps, (int, float)) and math.isfinite(self.fps) and self.fps > 0):
            raise ValueError(f"fps: must be a positive number, got {self.fps!r}")
        if not (isinstance(self.constraint, (int, float)) and math.isfinite(self.constraint) and self.constraint >= 0):
            raise ValueError(f"constraint: must be a number >= 0, got {self.constraint!r}")
        if self.model not in MODELS:
            raise ValueError(f"model: expected one of {', '.join(MODELS)}, got {self.model!r}")
        if self.overlay is not None and self.overlay not in MODELS:
            raise ValueError(f"overlay: expected one of {', '.join(MODELS)} or none, got {self.overlay!r}")


@dataclass(frozen=True)
class DocumentState:
    """Everything undo restores: the track, the words, the settings, the viseme set and snap to frames.

    viseme_set_doc is None for the bundled default set, else the custom set's JSON object (kept as a
    canonical JSON string so the state stays hashable).
    """

    track: Track = ()
    words: tuple[Word, ...] = ()
    label_set: str = ARPABET
    settings: SolveSettings = field(default_factory=SolveSettings)
    viseme_set_json: str | None = None
    transcript: str = ""
    snap_to_frames: bool = True  # dragged, nudged and inserted visemes land on frames (saved with the project)


# ----------------------------------------------------------------------------- pure track edits


def sorted_track(keys: Iterable[VisemeKey]) -> Track:
    return tuple(sorted(keys, key=lambda k: k.time))


def shift_bounds(track: Sequence[VisemeKey], indices: Iterable[int], end: float) -> tuple[float, float]:
    """How far the keys `indices` may move together (dt_min <= 0 <= dt_max) without passing an
    unselected neighbour (MIN_SPACING kept) or leaving [0, end]."""
    sel = sorted(set(indices))
    if not sel:
        return 0.0, 0.0
    # the unselected neighbours of each run of consecutive selected keys, found in one pass each
    # way (select all and nudge: tens of thousands of keys)
    below = [0] * len(sel)
    for pos, i in enumerate(sel):
        below[pos] = below[pos - 1] if pos and sel[pos - 1] == i - 1 else i - 1
    above = [0] * len(sel)
    for pos in range(len(sel) - 1, -1, -1):
        i = sel[pos]
        above[pos] = above[pos + 1] if pos + 1 < len(sel) and sel[pos + 1] == i + 1 else i + 1
    lo, hi = -math.inf, math.inf
    for pos, i in enumerate(sel):
        t = track[i].time
        j = below[pos]
        floor = track[j].time + MIN_SPACING if j >= 0 else min(EDGE, t)
        j = above[pos]
        ceil = track[j].time - MIN_SPACING if j < len(track) else end
        lo = max(lo, floor - t)
        hi = min(hi, ceil - t)
    return min(lo, 0.0), max(hi, 0.0)


def shifted(track: Track, indices: Iterable[int], dt: float, end: float) -> Track:
    """The track with keys `indices` moved by dt, clamped by shift_bounds (order never changes)."""
    sel = set(indices)
    lo, hi = shift_bounds(track, sel, end)
    dt = min(max(dt, lo), hi)
    return tuple(k.moved(k.time + dt) if i in sel else k for i, k in enumerate(track))


def moved_to(track: Track, base: Track, indices: Iterable[int], dt: float, end: float,
             snap_fps: float | None = None) -> Track:
    """`base` with keys `indices` shifted by dt (a drag measured from its start); with snap_fps the
    grabbed keys land on frames (the shift is rounded so the first selected key is on a frame)."""
    sel = sorted(set(indices))
    if snap_fps and sel:
        t0 = base[sel[0]].time
        dt = round((t0 + dt) * snap_fps) / snap_fps - t0
    return shifted(base, sel, dt, end)


def nudged(track: Track, indices: Iterable[int], frames: int, fps: float, end: float, snap: bool = False) -> Track:
    """Keys `indices` moved by `frames` frames; with snap the first selected key lands on a frame
    (from between frames, the next one in the direction of the nudge)."""
    sel = sorted(set(indices))
    dt = frames / fps
    if snap and sel and frames:
        t0 = track[sel[0]].time
        k = t0 * fps
        if abs(k - round(k)) < 1e-6:
            target = round(k) + frames
        else:
            target = (math.floor(k) if frames > 0 else math.ceil(k)) + frames
        dt = target / fps - t0
    return shifted(track, sel, dt, end)


def snapped(time: float, fps: float) -> float:
    """The frame time nearest to `time`."""
    return round(time * fps) / fps


def inserted(track: Track, key: VisemeKey) -> tuple[Track, int]:
    """The track with `key` inserted (nudged to keep MIN_SPACING), and its index."""
    times = [k.time for k in track]
    index = sum(1 for t in times if t <= key.time)
    t = key.time
    if index > 0:
        t = max(t, times[index - 1] + MIN_SPACING)
    if index < len(times):
        t = min(t, times[index] - MIN_SPACING)
        if index > 0 and t <= times[index - 1]:
            t = 0.5 * (times[index - 1] + times[index])
    new = key.moved(max(EDGE if index == 0 else 0.0, t))
    return track[:index] + (new,) + track[index:], index


def deleted(track: Track, indices: Iterable[int]) -> Track:
    drop = set(indices)
    return tuple(k for i, k in enumerate(track) if i not in drop)


def replaced(track: Track, indices: Iterable[int], **changes) -> Track:
    sel = set(indices)
    return tuple(replace(k, **changes) if i in sel else k for i, k in enumerate(track))


# ----------------------------------------------------------------------------- alignment <-> track


def track_from_alignment(alignment: Alignment, target_times: Sequence[float] | None = None,
                         gap_rest: float | None = 0.1, silence: str | None = "sil",
                         audio_duration: float | None = None) -> Track:
    """One key per phone at its target time (the builder's target_times, default the phone centres),
    spanning its phone; stretches of >= gap_rest s without a phone (HTK, CSV leave them where there
    is silence), up to the audio's end, become explicit `silence` keys at their centre spanning the
    stretch, where the builder would put a rest target (silence None: no such keys)."""
    phones = list(alignment.phones)
    times = list(target_times) if target_times is not None else [p.centre for p in phones]
    keys = [VisemeKey(time=float(t), label=p.label, word=p.word, span=(p.start, p.end)) for p, t in zip(phones, times)]
    if gap_rest is not None and silence is not None:
        keys += [VisemeKey(time=0.5 * (a + b), label=silence, span=(a, b))
                 for a, b in uncovered(phones, gap_rest, audio_duration)]
    out: list[VisemeKey] = []
    for k in sorted_track(keys):
        if out and k.time < out[-1].time + MIN_SPACING:
            k = replace(k, time=out[-1].time + MIN_SPACING)
        out.append(k)
    return tuple(out)


# A hand-placed last key's phone lasts this long (or to the audio's end).
LAST_PHONE = 0.1


def alignment_from_track(track: Sequence[VisemeKey], label_set: str, words: Sequence[Word] = (),
                         audio_duration: float | None = None) -> Alignment:
    """Phones for the builder, one per key, each targeted exactly at its key (Phone.target).

    A key with a span keeps it, clipped to its neighbours' key times (a drag may push it over
    them). A key without one (placed by hand) reaches from where the previous phone ends to where
    the next one starts, or half way to a neighbour without a span; the last one lasts LAST_PHONE
    s, or to the audio's end. A phone starts no later than the one before ends: a pause is a
    silence key of its own (what the animator sees), never a gap between two keys' spans."""
    n = len(track)
    phones: list[Phone] = []
    for i, k in enumerate(track):
        if k.span is not None:
            start, end = _clipped_span(track, i)
        else:
            start = phones[-1].end if phones else k.time
            if i + 1 < n:
                nxt = track[i + 1]
                end = _clipped_span(track, i + 1)[0] if nxt.span is not None else 0.5 * (k.time + nxt.time)
            else:
                end = max(k.time + LAST_PHONE, audio_duration or 0.0)
        if phones:  # no gap between keys' phones: pauses are silence keys, so a drag never opens one
            start = min(start, phones[-1].end)
        phones.append(Phone(start=min(start, k.time), end=max(end, k.time), label=k.label, word=k.word,
                            target=k.time))
    return Alignment(phones=tuple(phones), words=tuple(words), label_set=label_set, source="track")


def _clipped_span(track: Sequence[VisemeKey], i: int) -> tuple[float, float]:
    k = track[i]
    start, end = k.span  # type: ignore[misc]
    if i > 0:
        start = max(start, track[i - 1].time)
    if i + 1 < len(track):
        end = min(end, track[i + 1].time)
    return min(start, k.time), max(end, k.time)
