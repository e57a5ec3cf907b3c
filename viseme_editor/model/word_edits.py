"""Pure edits of words and the visemes inside them (no Qt): what a drag on the word row does.

A word owns the keys whose time lies inside [start, end]. Moving the word moves them with it;
moving one of its edges rescales them inside the new span; retyping it replaces them with the
phones of the new pronunciation, spread over the word by their typical durations. Every edit
keeps the track in strictly increasing time and the words from overlapping.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Sequence

from viseme_editor.core import track as tr
from viseme_editor.core.alignment import Word
from viseme_editor.core.errors import InputError

MIN_WORD = 0.02  # seconds: an edge drag stops this close to the other edge


def keys_in_word(track: Sequence[tr.VisemeKey], word: Word) -> list[int]:
    """Indices of the keys inside `word` (its phonemes)."""
    return [i for i, k in enumerate(track) if word.start <= k.time <= word.end]


def _neighbour_limits(track, words, index: int, inside: list[int]) -> tuple[float, float]:
    """How far the word may reach: the previous word's end and the last key before it, the next
    word's start and the first key after it."""
    w = words[index]
    lo = words[index - 1].end if index > 0 else 0.0
    hi = words[index + 1].start if index + 1 < len(words) else math.inf
    first = inside[0] if inside else sum(1 for k in track if k.time < w.start)
    last = inside[-1] if inside else first - 1
    if first > 0:
        lo = max(lo, track[first - 1].time + tr.MIN_SPACING)
    if last + 1 < len(track):
        hi = min(hi, track[last + 1].time - tr.MIN_SPACING)
    return lo, hi


def word_moved(track: tr.Track, words: tuple[Word, ...], index: int, dt: float, end: float,
               snap_fps: float | None = None) -> tuple[tr.Track, tuple[Word, ...]]:
    """Word `index` and its keys `dt` seconds later (earlier when negative), stopped by the
    neighbouring words and keys; with snap_fps the word's start lands on a frame."""
    w = words[index]
    inside = keys_in_word(track, w)
    lo, hi = _neighbour_limits(track, words, index, inside)
    dt_min, dt_max = min(0.0, lo - w.start), max(0.0, min(hi, end) - w.end)
    if snap_fps:  # the nearest frame for the start, or the nearest one inside the limits
        frame = round((w.start + dt) * snap_fps)
        frame = min(max(frame, math.ceil((w.start + dt_min) * snap_fps - 1e-9)),
                    math.floor((w.start + dt_max) * snap_fps + 1e-9))
        dt = frame / snap_fps - w.start
    dt = min(max(dt, dt_min), dt_max)
    new_words = words[:index] + (replace(w, start=w.start + dt, end=w.end + dt),) + words[index + 1:]
    sel = set(inside)
    new_track = tuple(k.moved(k.time + dt) if i in sel else k for i, k in enumerate(track))
    if snap_fps:
        new_track = _keys_on_frames(new_track, inside, snap_fps, w.start + dt, w.end + dt)
    return new_track, new_words


def _keys_on_frames(track: tr.Track, indices: Sequence[int], fps: float, start: float, stop: float) -> tr.Track:
    """The keys `indices` (in time order) each on its nearest frame, one frame apart at least, strictly
    inside start..stop (a key on a word's edge would belong to both words); the track unchanged when
    they do not fit (a word shorter than its keys' frames)."""
    lo, hi = math.floor(start * fps + 1e-9) + 1, math.ceil(stop * fps - 1e-9) - 1
    frames: list[int] = []
    for i in sorted(indices, key=lambda i: track[i].time):
        frame = max(round(track[i].time * fps), lo, frames[-1] + 1 if frames else lo)
        frames.append(frame)
    if frames and frames[-1] > hi:
        return track
    out = list(track)
    for i, frame in zip(sorted(indices, key=lambda i: track[i].time), frames):
        out[i] = replace(track[i], time=frame / fps)
    return tuple(out)


def word_resized(track: tr.Track, words: tuple[Word, ...], index: int, edge: str, t: float, end: float,
                 snap_fps: float | None = None) -> tuple[tr.Track, tuple[Word, ...]]:
    """Word `index` with its `edge` ("start" or "end") at time `t`; its keys (and their phones'
    spans) rescaled inside the new span. An edge the next (or previous) word shares moves for both:
    the boundary between two words, each word's phonemes rescaled inside it."""
    w = words[index]
    if snap_fps:
        t = round(t * snap_fps) / snap_fps
    other = index + 1 if edge == "end" else index - 1
    shared = 0 <= other < len(words) and abs((words[other].start if edge == "end" else words[other].end)
                                             - (w.end if edge == "end" else w.start)) < 1e-9
    if shared:
        first, second = (index, other) if edge == "end" else (other, index)
        a, b = words[first], words[second]
        t = min(max(t, a.start + MIN_WORD), b.end - MIN_WORD)
        spans = {first: (a.start, t), second: (t, b.end)}
    else:
        lo, hi = _neighbour_limits(track, words, index, keys_in_word(track, w))
        if edge == "start":
            spans = {index: (min(max(t, lo), w.end - MIN_WORD), w.end)}
        else:
            spans = {index: (w.start, max(min(t, hi, end), w.start + MIN_WORD))}
    new_track = list(track)
    taken: set[int] = set()
    for i, (start, stop) in spans.items():
        old = words[i]
        scale = (stop - start) / max(old.end - old.start, 1e-9)

        def mapped(x: float, old=old, start=start, scale=scale) -> float:
            return start + (x - old.start) * scale

        for k in keys_in_word(track, old):
            if k in taken:
                continue  # a key on the shared boundary belongs to the first word
            taken.add(k)
            key = track[k]
            new_track[k] = replace(key, time=mapped(key.time), span=None if key.span is None else
                                   (mapped(key.span[0]), mapped(key.span[1])))
    new_words = tuple(replace(x, start=spans[i][0], end=spans[i][1]) if i in spans else x for i, x in enumerate(words))
    new_track = tuple(new_track)
    if snap_fps:
        for i, (start, stop) in spans.items():
            moved = [k for k in keys_in_word(track, words[i]) if k in taken]
            new_track = _keys_on_frames(new_track, moved, snap_fps, start, stop)
    return new_track, new_words


def word_retyped(track: tr.Track, words: tuple[Word, ...], index: int, text: str,
                 phones: Sequence[str], weights: Sequence[float]) -> tuple[tr.Track, tuple[Word, ...]]:
    """Word `index` as `text` spoken as `phones`: its keys replaced by one per phone, each phone's
    share of the word proportional to its weight (its typical duration), the key at its centre."""
    w = words[index]
    if not phones:
        raise InputError("pronunciation", f"no phonemes for {text!r}")
    if (w.end - w.start) < len(phones) * 2 * tr.MIN_SPACING:
        raise InputError("word", f"{text!r} is too short for {len(phones)} phonemes: widen it first")
    inside = set(keys_in_word(track, w))
    total = float(sum(weights))
    edges = [w.start]
    for weight in weights:
        edges.append(edges[-1] + (w.end - w.start) * weight / total)
    edges[-1] = w.end
    new_keys = [tr.VisemeKey(time=0.5 * (a + b), label=p, word=text, span=(a, b))
                for p, a, b in zip(phones, edges, edges[1:])]
    kept = [k for i, k in enumerate(track) if i not in inside]
    new_track = tr.sorted_track(kept + new_keys)
    new_words = words[:index] + (replace(w, text=text),) + words[index + 1:]
    return new_track, new_words


def word_at(words: Sequence[Word], t: float) -> int | None:
    for i, w in enumerate(words):
        if w.start <= t <= w.end:
            return i
    return None


def snapped_to_frames(track: tr.Track, fps: float) -> tr.Track:
    """Every key on its nearest frame, in order: a key whose frame is taken by the key before it
    goes to the next free frame; none before the first frame after tr.EDGE unless it was there."""
    first_frame = math.ceil(tr.EDGE * fps - 1e-9)
    out: list[tr.VisemeKey] = []
    last = -1
    for k in track:
        frame = round(k.time * fps)
        if k.time >= tr.EDGE:
            frame = max(frame, first_frame)
        frame = max(frame, last + 1)
        last = frame
        out.append(k.moved(frame / fps))
    return tuple(out)
