"""Forced alignment of a long recording in chunks, on real espeak-ng speech (the command line, as a user
would make it), against the same audio aligned in one piece."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from benchmarks.align_bench import synthesize_wav
from viseme_editor.core.audio import Audio
from viseme_editor.core.errors import InputError
from viseme_editor.io.audio import load_audio
from viseme_editor.phonetics.forced_align import force_align, force_align_report
from viseme_editor.phonetics.g2p import text_to_phonemes
from viseme_editor.phonetics.voiced import detect_voiced_regions

pytestmark = pytest.mark.skipif(shutil.which("espeak-ng") is None, reason="espeak-ng is not installed")

CHUNK = 20.0


@pytest.fixture(scope="module")
def story(tmp_path_factory):
    # 500 words, 2.4 minutes: pocketsphinx aligns this one in one piece (it finds no alignment for
    # many recordings of this length, which is one more reason to cut them)
    wav, txt = synthesize_wav(tmp_path_factory.mktemp("long_speech"), 0.0, n_words=500)
    audio, text = load_audio(wav), txt.read_text()
    whole = force_align(audio, text, max_chunk_seconds=1e9)
    chunked, report = force_align_report(audio, text, max_chunk_seconds=CHUNK)
    return audio, text, whole, chunked, report


def test_chunks_are_bounded_and_all_aligned(story):
    audio, _text, _whole, _chunked, report = story
    assert audio.duration > 100.0
    assert len(report.chunks) >= 5
    assert all(ok for _s, _e, ok in report.chunks), report.chunks
    assert report.words_spread == 0
    for (s0, e0, _), (s1, _e1, _) in zip(report.chunks, report.chunks[1:]):
        assert e0 - s0 <= CHUNK and s1 <= e0 + 1e-9  # the chunks follow each other
    assert report.chunks[0][0] == 0.0 and report.chunks[-1][1] == pytest.approx(audio.duration)


def test_words_are_the_transcript_in_order(story):
    _audio, text, whole, chunked, _report = story
    expected = [w.text for w in text_to_phonemes(text).words]
    assert [w.text for w in chunked.words] == expected
    assert [w.text for w in whole.words] == expected


def test_word_starts_agree_with_the_alignment_in_one_piece(story):
    """Measured on this recording: median 2.5 ms, 98% within 50 ms; the few larger differences (up to
    ~0.35 s) are words that pocketsphinx squeezed next to a pause in one run and not in the other."""
    _audio, _text, whole, chunked, _report = story
    diff = np.abs([a.start - b.start for a, b in zip(chunked.words, whole.words)])
    assert np.median(diff) < 0.01, np.median(diff)
    assert np.mean(diff < 0.05) > 0.95, np.sort(diff)[-20:]
    assert np.mean(diff < 0.15) > 0.98, np.sort(diff)[-20:]
    assert diff.max() < 0.6, np.sort(diff)[-20:]


def test_times_are_monotonic_and_gaps_are_pauses(story):
    audio, _text, whole, chunked, _report = story
    words, phones = chunked.words, chunked.phones
    for a, b in zip(words, words[1:]):
        assert a.start < a.end <= b.start + 1e-9, (a, b)
    assert phones[0].start == 0.0 and phones[-1].end == pytest.approx(audio.duration)
    for a, b in zip(phones, phones[1:]):
        assert a.start < a.end and a.end == pytest.approx(b.start)
    # A gap between words lies on a pause; pocketsphinx itself sometimes stretches a pause over the
    # start of the next word (then squeezes that word), so the bound is what it does in one piece.
    regions = detect_voiced_regions(audio)

    def on_speech(a, b):
        return sum(max(0.0, min(b.start, r.end) - max(a.end, r.start)) for r in regions)

    chunked_gaps = np.array([on_speech(a, b) for a, b in zip(words, words[1:])])
    whole_gaps = np.array([on_speech(a, b) for a, b in zip(whole.words, whole.words[1:])])
    assert chunked_gaps.max() <= whole_gaps.max() + 0.1, (chunked_gaps.max(), whole_gaps.max())
    worse = np.flatnonzero(chunked_gaps > whole_gaps + 0.15)
    assert len(worse) <= 0.01 * len(words), [words[i:i + 2] for i in worse]


def test_notes_only_for_local_repairs(story):
    """No chunk fell back: the only notes are pocketsphinx's squeezed words next to a pause, which the
    alignment in one piece reports as well."""
    _audio, _text, whole, chunked, _report = story
    for note in chunked.notes:
        assert note.startswith("pocketsphinx put a pause on speech") or note.startswith("pocketsphinx pressed"), note
    assert len(chunked.notes) <= len(whole.notes) + 5


def test_a_chunk_that_fails_is_spread_with_a_note(story):
    """The first minute with twelve seconds replaced by loud noise: the words spoken there are not in
    the audio. Every word is still placed, in order, and the chunks that failed say where."""
    audio, _text, _whole, chunked, _report = story
    cut = next(b.start for a, b in zip(chunked.words, chunked.words[1:]) if a.end > 60.0 and b.start - a.end > 0.2)
    sr = audio.sample_rate
    x = audio.samples[: int(cut * sr)].copy()
    text = " ".join(w.text for w in chunked.words if w.end < cut)
    rng = np.random.default_rng(0)
    lo, hi = int(25 * sr), int(37 * sr)
    x[lo:hi, 0] = (0.3 * rng.standard_normal(hi - lo)).astype(np.float32)
    noisy = Audio(x, sr)
    al, report = force_align_report(noisy, text, max_chunk_seconds=CHUNK)
    assert [w.text for w in al.words] == [w.text for w in text_to_phonemes(text).words]
    for a, b in zip(al.words, al.words[1:]):
        assert a.start < a.end <= b.start + 1e-9
    failed = [c for c in report.chunks if not c[2]]
    assert failed and report.words_spread > 0, report
    assert any("could not align" in n for n in al.notes), al.notes
    assert al.source == "pocketsphinx+fallback"
    with pytest.raises(InputError, match="forced alignment failed"):
        force_align(noisy, text, max_chunk_seconds=CHUNK, fallback=False)


def test_short_chunk_limit_is_refused():
    with pytest.raises(ValueError, match="max_chunk_seconds"):
        force_align(Audio(np.zeros((1600, 1), np.float32), 16000), "hello", max_chunk_seconds=1.0)
