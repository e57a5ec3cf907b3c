"""load_audio and Audio: real files written with soundfile, every failure an InputError naming the file."""

from __future__ import annotations

import os

import numpy as np
import pytest
import soundfile as sf
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from viseme_editor.core.errors import InputError
from viseme_editor.core.audio import Audio
from viseme_editor.io.audio import load_audio

SR = 22050


def _tone(seconds=0.5, freq=440.0, sr=SR):
    t = np.arange(int(seconds * sr)) / sr
    return (0.5 * np.sin(2 * np.pi * freq * t)).astype(np.float32)


@pytest.fixture
def wav(tmp_path):
    path = tmp_path / "tone.wav"
    sf.write(path, _tone(), SR)
    return path


def test_load_mono_wav(wav):
    a = load_audio(wav)
    assert a.samples.shape == (int(0.5 * SR), 1)
    assert a.samples.dtype == np.float32
    assert a.sample_rate == SR and a.path == os.fspath(wav)
    assert a.duration == pytest.approx(0.5, abs=1e-4)
    assert np.max(np.abs(a.samples - _tone()[:, None])) < 1e-3  # 16-bit PCM round trip
    assert not a.samples.flags.writeable
    with pytest.raises(Exception):
        a.sample_rate = 8000  # frozen


def test_stereo_and_mono_mix(tmp_path):
    left, right = _tone(freq=300), _tone(freq=500)
    path = tmp_path / "stereo.flac"
    sf.write(path, np.stack([left, right], axis=1), SR)
    a = load_audio(path)
    assert a.channels == 2
    m = a.mono()
    assert m.channels == 1 and m.sample_rate == SR
    assert np.allclose(m.samples[:, 0], 0.5 * (a.samples[:, 0] + a.samples[:, 1]), atol=1e-6)
    assert m.mono() is m


def test_resample_exact_ratio_keeps_frequency(wav):
    a = load_audio(wav)
    b = a.resampled(16000)
    assert b.sample_rate == 16000
    # resample_poly at 320/441 gives ceil(n * 320 / 441) frames
    assert b.n_frames == -(-a.n_frames * 320 // 441)
    spec = np.abs(np.fft.rfft(b.samples[:, 0]))
    peak_hz = np.argmax(spec) * 16000 / b.n_frames
    assert peak_hz == pytest.approx(440.0, abs=3.0)
    assert a.resampled(SR) is a
    with pytest.raises(ValueError, match="rate"):
        a.resampled(0)


def test_audio_validates_arguments():
    with pytest.raises(ValueError, match="sample_rate"):
        Audio(np.zeros(10, np.float32), 0)
    with pytest.raises(ValueError, match="shape"):
        Audio(np.zeros((2, 2, 2), np.float32), 100)


@pytest.mark.parametrize("fmt", ["ogg", "mp3"])
def test_compressed_formats_read(tmp_path, fmt):
    path = tmp_path / f"tone.{fmt}"
    sf.write(path, _tone(1.0), SR)
    a = load_audio(path)
    assert a.duration == pytest.approx(1.0, abs=0.06)


def _bad_files(tmp_path):
    """(path, words expected in the message) for every kind of bad input."""
    good = tmp_path / "good.wav"
    sf.write(good, _tone(1.0), SR)
    data = good.read_bytes()
    cases = []
    p = tmp_path / "empty.wav"
    p.write_bytes(b"")
    cases.append((p, "empty"))
    p = tmp_path / "garbage.wav"
    p.write_bytes(np.random.default_rng(0).integers(0, 256, 4000, dtype=np.uint8).tobytes())
    cases.append((p, "not an audio file"))
    p = tmp_path / "notes.wav"
    p.write_text("this is a text file, not a recording\n" * 20)
    cases.append((p, "not an audio file"))
    p = tmp_path / "truncated.wav"
    p.write_bytes(data[: len(data) // 2])
    cases.append((p, "truncated"))
    p = tmp_path / "header_only.wav"
    p.write_bytes(data[:44])
    cases.append((p, "truncated"))
    p = tmp_path / "cut_header.wav"
    p.write_bytes(data[:30])
    cases.append((p, "damaged or truncated"))
    p = tmp_path / "zero.wav"
    sf.write(p, np.zeros(0, np.float32), SR)
    cases.append((p, "zero length"))
    flac = tmp_path / "good.flac"
    sf.write(flac, _tone(1.0), SR)
    p = tmp_path / "truncated.flac"
    p.write_bytes(flac.read_bytes()[: flac.stat().st_size // 2])
    cases.append((p, "damaged or truncated"))
    p = tmp_path / "nan.wav"
    sf.write(p, np.array([0.0, np.nan, 0.5], np.float32), SR, subtype="FLOAT")
    cases.append((p, "NaN"))
    cases.append((tmp_path / "missing.wav", "not found"))
    cases.append((tmp_path, "directory"))
    return cases


def test_every_bad_file_is_an_input_error_naming_it(tmp_path):
    for path, words in _bad_files(tmp_path):
        with pytest.raises(InputError) as info:
            load_audio(path)
        msg = str(info.value)
        assert os.fspath(path) in msg, msg
        assert words.lower() in msg.lower(), msg
        assert "Error opening" not in msg and "psf_" not in msg  # libsndfile's wording is translated
        assert info.value.source == os.fspath(path)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.binary(min_size=0, max_size=600), cut=st.integers(0, 200), flips=st.lists(st.integers(0, 10_000), max_size=8))
def test_fuzz_only_input_errors(tmp_path, data, cut, flips):
    """Random bytes, and real WAV files cut short or with bytes flipped, never raise anything but InputError."""
    base = bytearray(b"RIFF" + (36 + 400).to_bytes(4, "little") + b"WAVEfmt " + (16).to_bytes(4, "little")
                     + (1).to_bytes(2, "little") + (1).to_bytes(2, "little") + SR.to_bytes(4, "little")
                     + (2 * SR).to_bytes(4, "little") + (2).to_bytes(2, "little") + (16).to_bytes(2, "little")
                     + b"data" + (400).to_bytes(4, "little") + bytes(400))
    for f in flips:
        base[f % len(base)] ^= 0xFF
    for i, blob in enumerate((data, bytes(base[: len(base) - cut]))):
        path = tmp_path / f"fuzz{i}.wav"
        path.write_bytes(blob)
        try:
            a = load_audio(path)
        except InputError as exc:
            assert os.fspath(path) in str(exc)
        else:
            assert a.n_frames > 0 and np.isfinite(a.samples).all()


def test_resampling_matches_a_polyphase_filter_and_keeps_event_times():
    from scipy.signal import resample_poly

    rng = np.random.default_rng(3)
    sr = 22050
    t = np.arange(int(1.5 * sr)) / sr
    x = 0.3 * np.sin(2 * np.pi * 440 * t) + 0.2 * np.sin(2 * np.pi * 3000 * t) + 0.01 * rng.standard_normal(t.size)
    x[int(0.5 * sr)] += 1.0  # a click at 0.5 s
    a = Audio(x.astype(np.float32)[:, None], sr)
    for rate in (16000, 48000, 44100):
        b = a.resampled(rate)
        up, down = rate // np.gcd(rate, sr), sr // np.gcd(rate, sr)
        ref = resample_poly(x, up, down)
        assert b.n_frames == ref.size
        middle = slice(rate // 10, -rate // 10)
        err = np.abs(b.samples[middle, 0] - ref[middle])
        assert np.median(err) < 2e-3 and err.max() < 0.05, (rate, np.median(err), err.max())
        click = np.argmax(np.abs(b.samples[:, 0] - np.median(b.samples[:, 0])))
        assert abs(click / rate - 0.5) <= 1.0 / rate
