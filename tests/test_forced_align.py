"""Forced alignment with the real pocketsphinx on real espeak-ng speech, measured against espeak-ng's own
phoneme events (the synthesizer says when each phoneme starts)."""

from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np
import pytest
import soundfile as sf

from viseme_editor.core.errors import InputError
from viseme_editor.core.audio import Audio
from viseme_editor.phonetics import espeak
from viseme_editor.phonetics.arpabet import VOWELS, base, is_valid, stress
from viseme_editor.phonetics.forced_align import force_align, get_decoder
from viseme_editor.phonetics.g2p import text_to_phonemes

pytestmark = pytest.mark.skipif(not espeak.espeak_available(), reason="espeak-ng library not installed")

SENTENCES = [
    "My name is not Baldy.",
    "The quick brown fox jumps over the lazy dog.",
    "Would you like a cup of tea with your breakfast?",
    "Peter Piper picked a peck of pickled peppers.",
    "I thought the weather was very pleasant, although rather cold.",
]

# espeak-ng en-us phoneme mnemonics -> ARPAbet (close enough to pair phones for timing)
ES2ARPA = {
    "p": "P", "b": "B", "t": "T", "d": "D", "k": "K", "g": "G", "f": "F", "v": "V", "s": "S", "z": "Z",
    "h": "HH", "m": "M", "n": "N", "l": "L", "r": "R", "w": "W", "T": "TH", "D": "DH", "S": "SH", "Z": "ZH",
    "tS": "CH", "dZ": "JH", "N": "NG", "j": "Y", "t#": "T", "d#": "D", "n-": "N", "l-": "L", "r-": "R",
    "@": "AH", "@2": "AH", "@5": "AH", "a#": "AH", "V": "AH", "I": "IH", "I2": "IH", "I#": "IH", "i": "IY",
    "i:": "IY", "E": "EH", "a": "AE", "aa": "AE", "A:": "AA", "0": "AA", "O:": "AO", "O@": "AO", "o@": "AO",
    "eI": "EY", "aI": "AY", "aU": "AW", "oU": "OW", "OI": "OY", "u:": "UW", "U": "UH", "3": "ER", "3:": "ER",
    "A@": "AA", "e@": "EH", "U@": "UH", "i@": "IH", "@L": "AH", "aI@": "AY", "aI3": "AY", "i@3": "IH",
}


def pair_phones(ref, hyp):
    """Pair reference (time, label) with aligned (time, label) by edit distance on labels."""
    m, n = len(ref), len(hyp)
    gap = 0.7

    def sub(a, b):
        if a == b:
            return 0.0
        return 0.6 if (a in VOWELS) == (b in VOWELS) else 1.2

    cost = np.zeros((m + 1, n + 1))
    cost[:, 0] = np.arange(m + 1) * gap
    cost[0, :] = np.arange(n + 1) * gap
    for i in range(1, m + 1):
        for j in range(1, n + 1):
            cost[i, j] = min(cost[i - 1, j] + gap, cost[i, j - 1] + gap, cost[i - 1, j - 1] + sub(ref[i - 1][1], hyp[j - 1][1]))
    pairs, i, j = [], m, n
    while i > 0 and j > 0:
        if np.isclose(cost[i, j], cost[i - 1, j - 1] + sub(ref[i - 1][1], hyp[j - 1][1])):
            if sub(ref[i - 1][1], hyp[j - 1][1]) < 1:
                pairs.append((ref[i - 1], hyp[j - 1], j - 1))
            i, j = i - 1, j - 1
        elif np.isclose(cost[i, j], cost[i - 1, j] + gap):
            i -= 1
        else:
            j -= 1
    return pairs[::-1]


def synth(text, lead=0.25, tail=0.4, rate=175):
    s = espeak.synthesize(text, rate_wpm=rate)
    sr = s.sample_rate
    x = np.concatenate([np.zeros(int(lead * sr), np.float32), s.samples, np.zeros(int(tail * sr), np.float32)])
    ref = [(e.time + lead, ES2ARPA.get(e.name, "?")) for e in s.phonemes if not e.name.startswith("_")]
    return Audio(x, sr), ref


@pytest.fixture(scope="module")
def aligned():
    out = []
    for text in SENTENCES:
        audio, ref = synth(text)
        out.append((text, audio, ref, force_align(audio, text)))
    return out


def check_well_formed(al, audio, transcript_words):
    assert al.label_set == "arpabet"
    assert [w.text for w in al.words] == transcript_words
    phones = al.phones
    assert phones[0].start == pytest.approx(0.0) and phones[-1].end == pytest.approx(audio.duration)
    for a, b in zip(phones, phones[1:]):
        assert a.start < a.end and a.end == pytest.approx(b.start)  # increasing, no gaps, no overlaps
    for p in phones:
        assert 0.0 <= p.start < p.end <= audio.duration + 1e-9
        assert p.label == "sil" or is_valid(p.label), p
    for a, b in zip(al.words, al.words[1:]):
        assert a.start < a.end <= b.start + 1e-9
    # the phones of each word lie inside it, in the transcript's order
    for w in al.words:
        inside = [p for p in phones if p.word == w.text and w.start - 1e-9 <= p.start and p.end <= w.end + 1e-9]
        assert inside, w


def test_words_equal_the_transcript_and_phones_are_well_formed(aligned):
    for text, audio, _ref, al in aligned:
        tr = text_to_phonemes(text)
        check_well_formed(al, audio, [w.text for w in tr.words])
        assert al.source == "pocketsphinx", al.notes


def test_labels_are_the_dictionarys_stressed_labels(aligned):
    text, _audio, _ref, al = aligned[0]
    by_word = {}
    for p in al.phones:
        if p.label != "sil":
            by_word.setdefault(p.word, []).append(p.label)
    assert by_word["name"] == ["N", "EY1", "M"]
    assert by_word["my"] == ["M", "AY1"]
    assert by_word["baldy"] == ["B", "AO1", "L", "D", "IY0"]  # out of the dictionary: the fallback pronunciation
    assert any("baldy" in n for n in al.notes)  # the g2p warning is passed on
    for _t, _a, _r, al2 in aligned:
        for p in al2.phones:
            if base(p.label) in VOWELS:
                assert stress(p.label) is not None, p


def test_phone_boundaries_near_espeak_events(aligned):
    """espeak-ng's phoneme start times are the reference. Measured here (5 sentences): median error
    ~12 ms; stops differ most because espeak starts a stop at its burst, the CMU models at the closure."""
    errors, word_onsets = [], []
    for _text, _audio, ref, al in aligned:
        hyp_phones = [p for p in al.phones if p.label != "sil"]
        hyp = [(p.start, base(p.label)) for p in hyp_phones]
        pairs = pair_phones(ref, hyp)
        assert len(pairs) >= 0.85 * len(ref)
        errors += [h[0] - r[0] for r, h, _j in pairs]
        starts = {w.start for w in al.words}
        word_onsets += [h[0] - r[0] for r, h, j in pairs if any(abs(hyp_phones[j].start - s) < 1e-9 for s in starts)]
    err = np.abs(np.array(errors))
    assert np.median(err) < 0.030, np.median(err)
    assert np.mean(err < 0.100) > 0.9
    on = np.abs(np.array(word_onsets))
    assert len(on) >= 25
    assert np.mean(on < 0.080) > 0.9, np.sort(on)


def test_word_onsets_near_energy_onsets(aligned):
    """The first word starts where the sound starts (after the 0.25 s of silence put in front)."""
    for _text, _audio, _ref, al in aligned:
        assert al.words[0].start == pytest.approx(0.25, abs=0.08)
        assert al.phones[0].label == "sil"


def test_path_input_and_unreadable_audio(tmp_path):
    audio, _ref = synth("hello there")
    path = tmp_path / "hello.wav"
    sf.write(path, audio.samples, audio.sample_rate)
    al = force_align(os.fspath(path), "Hello there!")
    assert [w.text for w in al.words] == ["hello", "there"]
    bad = tmp_path / "broken.wav"
    bad.write_bytes(b"RIFF\x00\x00\x00\x00WAVEjunk" * 10)
    with pytest.raises(InputError) as info:
        force_align(bad, "hello there")
    assert os.fspath(bad) in str(info.value)
    with pytest.raises(InputError, match="not found"):
        force_align(tmp_path / "nowhere.wav", "hello")


def test_silence_only_is_an_input_error():
    silence = Audio(np.zeros(16000, np.float32), 16000, "silence.wav")
    with pytest.raises(InputError, match="no speech was found") as info:
        force_align(silence, "my name is not baldy")
    assert "silence.wav" in str(info.value)


def test_empty_transcript_is_an_input_error():
    audio, _ref = synth("hello")
    with pytest.raises(InputError, match="no words"):
        force_align(audio, " ?! ")


def test_extra_words_not_spoken_still_give_a_full_alignment():
    audio, _ref = synth("my name is not baldy")
    text = "My name is not Baldy and I like green cheese."
    al = force_align(audio, text)
    check_well_formed(al, audio, [w.text for w in text_to_phonemes(text).words])
    assert al.source == "pocketsphinx+fallback"
    assert any("pocketsphinx could not align" in n for n in al.notes)
    with pytest.raises(InputError, match="forced alignment failed"):
        force_align(audio, text, fallback=False)


def test_unspoken_first_word_is_reported():
    """pocketsphinx may squeeze a word that is not in the recording into 30 ms a phone and report success;
    the result must still say so."""
    s = espeak.synthesize("my name is not baldy")
    audio = Audio(s.samples, s.sample_rate)
    text = "hello my name is not baldy"
    al = force_align(audio, text)
    check_well_formed(al, audio, ["hello", "my", "name", "is", "not", "baldy"])
    assert al.source == "pocketsphinx+fallback" or any("'hello'" in n for n in al.notes), al.notes


def test_truncated_speech_still_gives_a_full_alignment():
    s = espeak.synthesize("my name is not baldy")
    cut = Audio(s.samples[: int(0.62 * s.sample_rate)], s.sample_rate)
    al = force_align(cut, "my name is not baldy")
    check_well_formed(al, cut, ["my", "name", "is", "not", "baldy"])
    assert al.source == "pocketsphinx+fallback" and al.notes


def test_phrases_aligned_separately_when_one_phrase_is_wrong():
    """Too many unspoken words for pocketsphinx to squeeze in: the whole line fails; the audio has as
    many pauses as the text has sentences, so each sentence is aligned on its own stretch and the one
    that still fails is spread over its stretch."""
    audio, _ref = synth("Hello there. How are you today? I am fine.")
    text = "Hello there. How are you doing on this fine and sunny day today? I am fine."
    al = force_align(audio, text)
    check_well_formed(al, audio, [w.text for w in text_to_phonemes(text).words])
    assert al.source == "pocketsphinx+fallback"
    assert any("split into 3 phrases" in n for n in al.notes), al.notes
    assert any("how are you doing" in n and "spread" in n for n in al.notes), al.notes
    words = {w.text: w for w in al.words}
    # the phrases around the wrong one keep their acoustic timing, the wrong one stays between them
    assert words["there"].end < words["how"].start
    assert words["today"].end < words["i"].start
    assert words["am"].end - words["i"].start > 0.1
    # real pauses between the sentences stay silence (the mouth rests there)
    labels = [p.label for p in al.phones]
    assert "sil" in labels[1:-1]


def test_unspoken_word_can_go_unnoticed_documented():
    """A single unspoken word inside a phrase can be aligned without complaint (pocketsphinx fits it
    to neighbouring sounds); the result is still a full, well-formed alignment."""
    audio, _ref = synth("Hello there. How are you today? I am fine.")
    text = "Hello there. How are you doing today? I am fine."
    al = force_align(audio, text)
    check_well_formed(al, audio, [w.text for w in text_to_phonemes(text).words])


def test_decoder_is_loaded_once():
    assert get_decoder() is get_decoder()


DEMO = Path(__file__).resolve().parents[1] / "resources" / "demo"


def test_demo_files():
    """The shipped demo: small 22050 Hz mono WAV, its transcript, and the CSV our aligner makes from it."""
    wav = DEMO / "demo.wav"
    assert wav.stat().st_size < 200_000
    info = sf.info(wav)
    assert info.samplerate == 22050 and info.channels == 1
    text = (DEMO / "demo.txt").read_text().strip()
    assert text == "my name is not baldy"
    with open(DEMO / "demo_alignment.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["start", "end", "phoneme", "word"]
    rows = rows[1:]
    al = force_align(wav, text)
    assert [(p.label, p.word) for p in al.phones] == [(r[2], r[3]) for r in rows]
    for p, r in zip(al.phones, rows):
        assert abs(p.start - float(r[0])) < 0.0015 and abs(p.end - float(r[1])) < 0.0015
    # one phrase, no pause: silence only before and after it
    labels = [p.label for p in al.phones]
    assert labels[0] == labels[-1] == "sil" and "sil" not in labels[1:-1]
