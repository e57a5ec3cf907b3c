"""Energy speech regions and the phoneme distribution, on real espeak-ng speech."""

from __future__ import annotations

import numpy as np
import pytest

from viseme_editor.core.errors import InputError
from viseme_editor.core.audio import Audio
from viseme_editor.phonetics import espeak
from viseme_editor.phonetics.arpabet import phone_class
from viseme_editor.phonetics.g2p import text_to_phonemes
from viseme_editor.phonetics.voiced import detect_voiced_regions, distribute_phonemes, frame_levels_db

pytestmark = pytest.mark.skipif(not espeak.espeak_available(), reason="espeak-ng library not installed")

LEAD, TAIL = 0.4, 0.6


def _padded(samples, sr, lead=LEAD, tail=TAIL, noise_db=None, seed=0):
    x = np.concatenate([np.zeros(int(lead * sr), np.float32), samples, np.zeros(int(tail * sr), np.float32)])
    if noise_db is not None:
        x = x + (10 ** (noise_db / 20) * np.random.default_rng(seed).standard_normal(len(x))).astype(np.float32)
    return Audio(x, sr)


@pytest.fixture(scope="module")
def line():
    s = espeak.synthesize("my name is not baldy")
    return s, _padded(s.samples, s.sample_rate)


def test_regions_cover_the_speech(line):
    s, audio = line
    regions = detect_voiced_regions(audio)
    assert regions
    # regions are padded by 20 ms on each side
    assert regions[0].start == pytest.approx(LEAD - 0.02, abs=0.03)
    assert regions[-1].end == pytest.approx(LEAD + s.duration + 0.02, abs=0.06)
    for a, b in zip(regions, regions[1:]):
        assert a.end < b.start
    assert all(0.0 <= r.start < r.end <= audio.duration for r in regions)


def test_regions_in_noise_and_at_a_pause():
    s1 = espeak.synthesize("hello there")
    s2 = espeak.synthesize("how are you")
    sr = s1.sample_rate
    gap = np.zeros(int(0.5 * sr), np.float32)
    audio = _padded(np.concatenate([s1.samples, gap, s2.samples]), sr, noise_db=-55)
    regions = detect_voiced_regions(audio)
    # the half-second pause separates two regions; noise at -55 dBFS is not speech
    pause_start = LEAD + s1.duration
    assert any(r.end <= pause_start + 0.1 for r in regions)
    assert any(r.start >= pause_start + 0.4 for r in regions)
    assert regions[0].start == pytest.approx(LEAD, abs=0.05)


def test_levels_frame_grid(line):
    _s, audio = line
    levels = frame_levels_db(audio)
    assert len(levels) == int(np.ceil(audio.n_frames / round(0.01 * audio.sample_rate)))
    assert levels[:10].max() < -100  # leading digital silence


@pytest.mark.parametrize("kind", ["zeros", "faint noise"])
def test_silence_only_is_an_input_error(kind):
    n = 22050
    x = np.zeros(n, np.float32) if kind == "zeros" else (1e-4 * np.random.default_rng(1).standard_normal(n)).astype(np.float32)
    audio = Audio(x, 22050, "quiet.wav")
    assert detect_voiced_regions(audio) == ()
    with pytest.raises(InputError, match="no speech was found") as info:
        distribute_phonemes(audio, "my name is not baldy")
    assert "quiet.wav" in str(info.value)


def test_distribution_covers_the_audio_in_order(line):
    _s, audio = line
    t = text_to_phonemes("my name is not baldy")
    al = distribute_phonemes(audio, t)
    assert al.label_set == "arpabet" and al.source == "distribute"
    assert al.notes and "without an acoustic model" in al.notes[0]
    assert any("baldy" in n for n in al.notes)  # the fallback warning travels with the result
    phones = al.phones
    assert phones[0].start == 0.0 and phones[-1].end == pytest.approx(audio.duration)
    for a, b in zip(phones, phones[1:]):
        assert a.end == pytest.approx(b.start) and a.start < a.end
    assert [p.label for p in phones if p.label != "sil"] == list(t.phonemes)
    assert [w.text for w in al.words] == ["my", "name", "is", "not", "baldy"]
    regions = detect_voiced_regions(audio)
    assert al.words[0].start == pytest.approx(regions[0].start)
    assert al.words[-1].end == pytest.approx(regions[-1].end)
    # durations by class: vowels longer than stops
    dur = {}
    for p in phones:
        dur.setdefault(phone_class(p.label), []).append(p.end - p.start)
    vowels = dur.get("vowel", []) + dur.get("diphthong", [])
    assert np.mean(vowels) > 1.3 * np.mean(dur["stop"])


def test_distribution_follows_phrases_to_regions():
    s1 = espeak.synthesize("hello there")
    s2 = espeak.synthesize("how are you")
    sr = s1.sample_rate
    audio = _padded(np.concatenate([s1.samples, np.zeros(int(0.6 * sr), np.float32), s2.samples]), sr)
    regions = detect_voiced_regions(audio)
    assert len(regions) == 2
    al = distribute_phonemes(audio, "Hello there. How are you?")
    words = {w.text: w for w in al.words}
    assert words["there"].end <= regions[0].end + 1e-9
    assert words["how"].start >= regions[1].start - 1e-9


def test_distribution_needs_words(line):
    _s, audio = line
    with pytest.raises(InputError, match="no words"):
        distribute_phonemes(audio, "...")
