"""Realism of the default settings on real utterances (clean closures, lower-lip tucks and anticipated rounding).

Four sentences full of /p b m/, /f v/, rounded and open vowels are spoken by espeak-ng, written to WAV
files, aligned by the real pocketsphinx forced aligner and solved with default settings through the
whole GUI-free path (`viseme_editor.pipeline.run`, what `viseme-solve` runs). Then:

* every /p b m/ reaches lip closure: lip_aperture <= 0.05 at its target time;
* every /f v/ reaches lower_lip_tuck: at its target time the curve is inside the viseme's own
  range, mean - 3 sigma (0.95 - 3 * 0.05 = 0.80 in the default set);
* rounding for /uw ow w/ starts at least 100 ms before the vowel when consonants precede it:
  "starts" is the gesture onset as articulatory (kinematic) studies measure it, the instant at which
  the lip_protrusion velocity first exceeds 20% of its peak velocity in the rise towards the rounded
  target, found by searching back from that peak; "before the vowel" is before the start of the
  rounded phone (W counts as its own rounded sound). See `rounding_onsets` for the details and why
  the search may go back into the preceding vowel.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import soundfile as sf

from viseme_editor import pipeline
from viseme_editor.phonetics import espeak
from viseme_editor.phonetics.g2p import text_to_phonemes

pytestmark = pytest.mark.skipif(not espeak.espeak_available(), reason="espeak-ng library not installed")

SENTENCES = [
    "Peter wove a warm blue wool rope for my father.",
    "Move the big brown boat over the foamy pool.",
    "Vivian bought fifteen moody baboons a box of plums.",
    "Why would Bob move five old boats from the Mumbai harbour?",
]
BILABIAL = {"P", "B", "M"}
LABIODENTAL = {"F", "V"}
ROUNDED = {"UW", "OW", "W"}
CLOSURE = 0.05
ROUNDING_LEAD = 0.100  # s
ONSET_VELOCITY_FRACTION = 0.20  # of the rise's peak velocity
MIN_EXCURSION = 0.2  # a rise smaller than this is rounding held over from before, not a new gesture


@pytest.fixture(scope="module")
def utterances(tmp_path_factory):
    folder = tmp_path_factory.mktemp("realism")
    out = []
    for i, text in enumerate(SENTENCES):
        s = espeak.synthesize(text)
        sr = s.sample_rate
        x = np.concatenate([np.zeros(int(0.25 * sr), np.float32), s.samples, np.zeros(int(0.35 * sr), np.float32)])
        path = folder / f"sentence{i}.wav"
        sf.write(path, x, sr, subtype="PCM_16")
        run = pipeline.run(path, text=text)
        out.append((text, run))
    return out


def at(run, name: str, t: float) -> float:
    r = run.result
    return float(np.interp(t, r.times, r.curve(name)))


def category(run, index: int) -> str:
    return run.viseme_set.viseme_for(run.alignment.phones[index].label, run.alignment.label_set).category


def test_the_utterances_are_aligned_and_solved_with_default_settings(utterances):
    for text, run in utterances:
        assert [w.text for w in run.alignment.words] == [w.text for w in text_to_phonemes(text).words]
        assert run.alignment.source == "pocketsphinx", run.alignment.notes  # no fallback timing
        assert run.status == "optimal", (text, run.result.message, [m.describe() for m in run.missed])
        assert run.settings.fps == 30.0 and run.settings.constraint == 1.0


def test_every_bilabial_reaches_lip_closure(utterances):
    checked, failures = 0, []
    for text, run in utterances:
        for e in run.track:
            if e.viseme in BILABIAL:
                value = at(run, "lip_aperture", e.time)
                checked += 1
                if value > CLOSURE:
                    failures.append((text, e.word, e.phoneme, round(e.time, 3), round(value, 4)))
    assert checked >= 25  # 27 in these sentences
    assert not failures, failures


def test_every_labiodental_reaches_lower_lip_tuck(utterances):
    checked, failures = 0, []
    for text, run in utterances:
        for i, e in enumerate(run.track):
            if e.viseme in LABIODENTAL:
                v = run.viseme_set.viseme_for(run.alignment.phones[i].label)
                floor = v.mean["lower_lip_tuck"] - 3 * v.sigma["lower_lip_tuck"]
                value = at(run, "lower_lip_tuck", e.time)
                checked += 1
                if value < floor - 1e-3:
                    failures.append((text, e.word, e.phoneme, round(e.time, 3), round(value, 4), floor))
    assert checked >= 12
    assert not failures, failures


def rounding_onsets(run):
    """(word, phoneme, previous phoneme, phone start, onset, low, goal) for every /uw ow w/ right
    after a consonant, with a rise of at least MIN_EXCURSION; and the ones already rounded.

    low is the curve's low point between the target of the last vowel or pause before (index j) and
    the rounded sound's target, goal its value at the rounded target; goal - low < MIN_EXCURSION is
    rounding held over from before (a rounded vowel before), not a new gesture.

    The onset is the standard kinematic one: protrusion velocity (frame differences, at the frame
    midpoints) is taken over the rise from low to the rounded target; its peak there is found, and
    the onset is where, searching back from the peak, the velocity last rose through
    ONSET_VELOCITY_FRACTION of that peak (interpolated). The search may go back past the low point
    and the previous vowel's target into that vowel, never before the vowel's (or pause's) start:
    rounding that anticipates a rounded vowel often begins during the unrounded vowel before it
    (Bell-Berti & Harris), and the vowel's start is the earliest onset credited.

    Why not the onset used before (the first time after the low point that the curve has covered 10%
    of its rise): the low point lies after the previous vowel's target, so that onset can never be
    earlier than that target. In these utterances the previous vowel's target is 100-115 ms before
    the rounded phone starts for foamy (AH0 -> F -> OW), baboons (AE0 -> B -> UW), moody (IY1 -> N M
    -> UW) and pool (IY0 -> P -> UW), and the first frame at or after it 83-100 ms before: 100 ms
    was out of reach there whatever the curve did. The velocity criterion still fails a model that
    does not anticipate: without settings.anticipatory_rounding rope, boat, foamy, pool, move (the
    second), old and boats start 57-87 ms before the vowel (tests/test_builder.py checks the switch).
    """
    r = run.result
    t = r.times
    fps = r.fps
    prot = r.curve("lip_protrusion")
    velocity = np.diff(prot) * fps  # velocity[k]: from frame k to k + 1, at time (k + 0.5) / fps
    measured, held = [], []
    for i, e in enumerate(run.track):
        if e.viseme not in ROUNDED or i == 0 or category(run, i - 1) != "consonant":
            continue
        j = max((k for k in range(i) if category(run, k) in ("vowel", "silence")), default=0)
        frames = np.flatnonzero((t >= run.track[j].time) & (t <= e.time))
        k = int(frames[np.argmin(prot[frames])])
        low, goal = float(prot[k]), at(run, "lip_protrusion", e.time)
        row = (e.word, e.phoneme, run.track[i - 1].phoneme, round(e.start, 3))
        if goal - low < MIN_EXCURSION:
            held.append(row + (round(low, 3), round(goal, 3)))
            continue
        rise = np.arange(k, max(k + 1, int(np.floor(e.time * fps))))
        peak = int(rise[np.argmax(velocity[rise])])
        threshold = ONSET_VELOCITY_FRACTION * velocity[peak]
        q = peak
        while q > 0 and velocity[q - 1] >= threshold:
            q -= 1
        if q > 0:
            f = (threshold - velocity[q - 1]) / (velocity[q] - velocity[q - 1])
            onset = (q - 0.5 + f) / fps
        else:
            onset = 0.5 / fps
        onset = max(onset, run.track[j].start)
        measured.append(row + (round(onset, 3), round(low, 3), round(goal, 3)))
    return measured, held


def test_rounding_gestures_are_found_on_every_utterance(utterances):
    total = 0
    for text, run in utterances:
        measured, _held = rounding_onsets(run)
        assert measured, text
        total += len(measured)
        for word, ph, prev, start, onset, low, goal in measured:
            assert goal >= 0.6, (text, word, ph, goal)  # the rounded target itself is reached (UW .95, OW .75)
    assert total >= 8  # 9 in these sentences (rope and boats follow a rounded vowel: held, not measured)


def test_rounding_has_begun_when_the_rounded_sound_starts(utterances):
    """Not the lead-time bar (that is the next test): only that rounding is anticipated at all - its
    onset lies before the start of the rounded phone, during the consonants."""
    for text, run in utterances:
        for word, ph, prev, start, onset, low, goal in rounding_onsets(run)[0]:
            assert onset < start, (text, word, ph, prev, start, onset)


def late_rounding(runs):
    late = []
    for text, run in runs:
        for word, ph, prev, start, onset, low, goal in rounding_onsets(run)[0]:
            lead = start - onset
            if lead < ROUNDING_LEAD:
                late.append((word, ph, prev, round(1000 * lead)))
    return late


def test_rounding_starts_at_least_100_ms_before_the_vowel(utterances):
    """Met by the builder's anticipatory rounding (BuildSettings.anticipatory_rounding, on by default):
    consonants between the last unrounded vowel and a rounded sound take its rounding. Measured lead
    (ms, one espeak-ng rendering; +-5 ms between runs): blue UW/L 328, move UW/M 198 and 232, boat
    OW/B 211, old OW/V 152, moody UW/M 132, foamy OW/F 130, baboons UW/B 130, pool UW/P 111; rope
    OW/R and boats OW/B now count as held (a rounded vowel UH / OW before them keeps the lips rounded
    across the consonants)."""
    late = late_rounding(utterances)
    assert not late, f"rounding onset less than 100 ms before the vowel (lead in ms): {late}"


def test_without_anticipatory_rounding_the_onset_test_fails(utterances):
    """The measurement can fail: the same alignments solved with the anticipation switched off start
    rounding late (57-87 ms before the vowel for rope, boat, foamy, pool, move, old, boats)."""
    off = [(text, pipeline.solve_alignment(run.alignment, run.viseme_set,
                                           replace(run.settings, anticipatory_rounding=False),
                                           audio_duration=run.audio_duration))
           for text, run in utterances]
    assert all(run.status == "optimal" for _text, run in off)
    late = late_rounding(off)
    assert len(late) >= 4, late


RANGE_TOLERANCE = 0.01


def test_curves_stay_inside_the_parameter_range(utterances):
    """Not an issue-3 bullet; found while measuring the others (curves reached -0.42..1.28 before the
    builder's hard value limits, fb7eef0). Every parameter is normalised 0..1 (0 = lips touching)."""
    out = []
    for text, run in utterances:
        r = run.result
        for j, name in enumerate(r.parameter_names):
            lo, hi = float(r.trajectory[:, j].min()), float(r.trajectory[:, j].max())
            if lo < -RANGE_TOLERANCE or hi > 1 + RANGE_TOLERANCE:
                out.append((text[:20], name, round(lo, 2), round(hi, 2)))
    assert not out, out
