"""Stop boundaries refined on the waveform after forced alignment, on real espeak-ng speech aligned by
the real pocketsphinx.

The truth is read off the waveform itself: espeak-ng writes a voiceless stop's closure as digital
silence, so each run of exact zeros inside the speech (at least 10 ms) that ends where espeak-ng
reports a stop (its phoneme event is the release) is that stop's closure, its first zero the
closure onset. The aligned stop paired with it is the phone with that label whose middle lies
nearest the gap, found on the unrefined alignment and used for both.

The unrefined and refined alignments compared are one pocketsphinx result without and with
:func:`refine_alignment` (what ``force_align`` does by default): pocketsphinx's result can move by a
frame with what the shared decoder aligned before, which is not what is measured here.
"""

from __future__ import annotations

import numpy as np
import pytest

from viseme_editor.core.audio import Audio
from viseme_editor.core.alignment import Phone, Word
from viseme_editor.phonetics import espeak
from viseme_editor.phonetics.arpabet import base, is_vowel
from viseme_editor.phonetics.forced_align import force_align, force_align_report
from viseme_editor.phonetics.refine import STOPS, refine_alignment, refine_stops

pytestmark = pytest.mark.skipif(not espeak.espeak_available(), reason="espeak-ng library not installed")

SENTENCES = [
    "stand up please",
    "a big top",
    "pick a book",
    "keep it up",
    "Peter Piper picked a peck of pickled peppers.",
    "the cat sat on a hot mat",
    "what a great day to take a trip",
    "go get the bag",
    "stop talking",
    "a cup of coffee",
    "top it up quickly",
]
ESPEAK_STOPS = {"p": "P", "t": "T", "k": "K", "b": "B", "d": "D", "g": "G", "tS": "CH", "dZ": "JH"}
LEAD, TAIL = 0.25, 0.4


def synth(text: str):
    s = espeak.synthesize(text)
    sr = s.sample_rate
    x = np.concatenate([np.zeros(int(LEAD * sr), np.float32), s.samples, np.zeros(int(TAIL * sr), np.float32)])
    events = [(e.time + LEAD, e.name) for e in s.phonemes if not e.name.startswith("_")]
    return Audio(x, sr), events


def true_closures(audio: Audio, events):
    """(onset, end, ARPAbet label) of each stop closure: a run of zeros inside the speech, >= 10 ms,
    ending within 8 ms of an espeak-ng stop event."""
    x = audio.samples[:, 0]
    sr = audio.sample_rate
    sound = np.nonzero(x != 0)[0]
    zero = np.concatenate([[False], x[sound[0]:sound[-1]] == 0, [False]])
    edges = np.diff(zero.astype(int))
    starts, ends = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]
    out = []
    for a, b in zip(starts, ends):
        if (b - a) / sr < 0.010:
            continue
        t0, t1 = (sound[0] + a) / sr, (sound[0] + b) / sr
        stop = [ESPEAK_STOPS[n] for t, n in events if n in ESPEAK_STOPS and abs(t - t1) <= 0.008]
        if stop:
            out.append((t0, t1, stop[0]))
    return out


def paired_stop(phones, onset, end, label):
    middle = 0.5 * (onset + end)
    cands = [i for i, p in enumerate(phones) if base(p.label) == label]
    return min(cands, key=lambda i: abs(0.5 * (phones[i].start + phones[i].end) - middle), default=None)


@pytest.fixture(scope="module")
def runs():
    out = []
    for text in SENTENCES:
        audio, events = synth(text)
        raw, raw_report = force_align_report(audio, text, refine=False)
        refined, moved = refine_alignment(raw, audio)
        out.append((text, audio, events, raw, raw_report, refined, moved))
    return out


def closure_errors(runs):
    """(text, label, error before, error after) of every true closure, in seconds."""
    rows = []
    for text, audio, _events, raw, _rr, refined, _r in runs:
        for onset, end, label in true_closures(audio, _events):
            i = paired_stop(raw.phones, onset, end, label)
            if i is None:
                continue
            rows.append((text, label, raw.phones[i].start - onset, refined.phones[i].start - onset))
    return rows


def test_the_p_of_up_moves_onto_its_silent_gap(runs):
    text, audio, events, raw, _rr, refined, moved = runs[0]
    assert text == "stand up please"
    gaps = true_closures(audio, events)
    up_p = [g for g in gaps if g[2] == "P"][0]  # the first P closure: "up"
    i = paired_stop(raw.phones, *up_p)
    assert raw.phones[i].word == "up"
    assert abs(raw.phones[i].start - up_p[0]) > 0.020  # pocketsphinx starts it on the vowel
    assert abs(refined.phones[i].start - up_p[0]) <= 0.010
    assert refined.phones[i].end >= up_p[1]  # the closed lips last until the release
    assert moved >= 1
    # force_align refines by default, and its report says how many boundaries moved
    default, report = force_align_report(audio, text)
    assert report.refined and report.boundaries_moved >= 1
    assert f"{report.boundaries_moved} moved" in report.refinement_note
    assert abs(default.phones[i].start - up_p[0]) <= 0.010


def test_closure_onsets_within_10_ms_of_the_true_gaps(runs):
    rows = closure_errors(runs)
    assert len(rows) >= 15, rows
    before = np.abs([r[2] for r in rows])
    after = np.abs([r[3] for r in rows])
    # a closure onset more than the search window (60 ms) from pocketsphinx's start is left alone;
    # pocketsphinx is that far off on a few stops (measured: 5 to 8 of 43), which one depends on its state
    reachable = before <= 0.055
    assert reachable.sum() >= 0.75 * len(rows), rows
    assert np.mean(after[reachable] <= 0.010) >= 0.9, rows
    assert np.mean(after <= 0.010) >= 0.75, rows
    assert after.mean() < 0.5 * before.mean(), (before.mean(), after.mean())
    assert after.max() <= max(0.030, before.max()), rows
    # a closure that was off by more than 10 ms is now nearer in most cases
    off = before > 0.010
    assert off.sum() >= 5
    assert np.mean(after[off] < before[off]) >= 0.8, rows


def test_phones_stay_in_order_and_vowels_keep_their_length(runs):
    for text, audio, _e, raw, _rr, refined, _r in runs:
        assert [p.label for p in refined.phones] == [p.label for p in raw.phones]
        assert refined.phones[0].start == 0.0 and refined.phones[-1].end == pytest.approx(audio.duration)
        for a, b in zip(refined.phones, refined.phones[1:]):
            assert a.end == b.start and a.start < a.end, text
        for p, q in zip(raw.phones, refined.phones):
            if p.start != q.start or p.end != q.end:
                assert q.end - q.start >= 0.020 - 1e-9, (text, q)
            if is_vowel(p.label):
                # a vowel only loses time to a stop beside it, and keeps at least half of itself
                assert q.end - q.start >= 0.5 * (p.end - p.start) - 1e-9, (text, p, q)
        # boundaries between phones that are not stops are untouched
        for j in range(1, len(raw.phones)):
            if base(raw.phones[j].label) not in STOPS and base(raw.phones[j - 1].label) not in STOPS:
                assert refined.phones[j].start == raw.phones[j].start, (text, raw.phones[j])


def test_vowel_onsets_no_farther_from_espeak_than_before(runs):
    """espeak-ng's vowel events are its vowel starts; the refinement does not move vowel onsets away."""
    before, after = [], []
    for _t, _a, events, raw, _rr, refined, _r in runs:
        ev_vowels = [t for t, n in events if n not in ESPEAK_STOPS and n[0] in "@aAeEiIoOuUV03"]
        for p, q in zip(raw.phones, refined.phones):
            if is_vowel(p.label) and ev_vowels:
                nearest = min(ev_vowels, key=lambda t: abs(t - p.start))
                before.append(abs(p.start - nearest))
                after.append(abs(q.start - nearest))
    assert len(before) >= 40
    assert np.mean(after) <= np.mean(before) + 0.003, (np.mean(before), np.mean(after))


def test_words_follow_their_phones(runs):
    for text, _a, _e, _raw, _rr, refined, _r in runs:
        starts = {p.start for p in refined.phones}
        ends = {p.end for p in refined.phones}
        for w in refined.words:
            assert w.start in starts and w.end in ends, (text, w)
            inside = [p for p in refined.phones if p.word == w.text and w.start <= p.start and p.end <= w.end]
            assert inside, (text, w)


def test_refinement_off_leaves_the_alignment_as_pocketsphinx_gave_it(runs):
    text, audio, _e, raw, raw_report, refined, moved = runs[0]
    assert raw_report.refined is False and raw_report.boundaries_moved == 0 and raw_report.refinement_note == ""
    # pocketsphinx's boundaries lie on its 10 ms frames; off, every one still does
    for _t, _a, _ev, raw_i, _rr, _ref, _m in runs:
        inner = [p.start for p in raw_i.phones[1:]]
        assert all(abs(t * 100 - round(t * 100)) < 1e-6 for t in inner), raw_i.phones
    # the refinement moved exactly the boundaries it counted, and no others
    changed = sum(1 for p, q in zip(raw.phones, refined.phones) if p.start != q.start)
    assert changed == moved
    assert raw.notes == refined.notes and raw.source == refined.source
    again = force_align(audio, text, refine=False)
    assert all(abs(t * 100 - round(t * 100)) < 1e-6 for t in (p.start for p in again.phones))


def test_no_clear_gap_moves_nothing():
    """A continuous voiced signal (a voice bar through the 'stop') gives no closure: nothing moves."""
    sr = 16000
    t = np.arange(int(0.6 * sr)) / sr
    loud = 0.5 * np.sin(2 * np.pi * 150 * t)
    loud[int(0.25 * sr):int(0.32 * sr)] *= 0.05  # 26 dB down: a voiced closure, not silence
    phones = [Phone(0.0, 0.1, "sil"), Phone(0.1, 0.2, "AA1", "a"), Phone(0.2, 0.3, "B", "ab"),
              Phone(0.3, 0.5, "AA1", "ab"), Phone(0.5, 0.6, "sil")]
    words = [Word(0.1, 0.2, "a"), Word(0.2, 0.5, "ab")]
    r = refine_stops(phones, words, loud.astype(np.float32), sr)
    assert r.moved == 0 and list(r.phones) == phones and list(r.words) == words


def test_a_clear_gap_and_burst_move_the_stop_onto_them():
    sr = 16000
    rng = np.random.default_rng(1)
    t = np.arange(int(0.6 * sr)) / sr
    x = 0.5 * np.sin(2 * np.pi * 150 * t)
    x[int(0.23 * sr):int(0.28 * sr)] = 0.0  # closure 230-280 ms
    burst = slice(int(0.28 * sr), int(0.29 * sr))
    x[burst] = 0.3 * rng.standard_normal(burst.stop - burst.start)  # release burst
    phones = [Phone(0.0, 0.1, "sil"), Phone(0.1, 0.2, "AH1", "up"), Phone(0.2, 0.26, "P", "up"),
              Phone(0.26, 0.5, "AA1", "pa"), Phone(0.5, 0.6, "sil")]
    words = [Word(0.1, 0.26, "up"), Word(0.26, 0.5, "pa")]
    r = refine_stops(phones, words, x.astype(np.float32), sr)
    p = r.phones[2]
    assert p.start == pytest.approx(0.23, abs=0.005)
    assert 0.28 <= p.end <= 0.30
    assert r.moved == 2
    assert r.words[0] == Word(0.1, p.end, "up") and r.words[1].start == p.end
    # a stop after a pause keeps its start: its closure cannot be told from the pause
    after_pause = [Phone(0.0, 0.2, "sil"), Phone(0.2, 0.26, "P"), Phone(0.26, 0.6, "AA1")]
    assert refine_stops(after_pause, [], x.astype(np.float32), sr).phones[1].start == 0.2
