"""Synthetic test speech from espeak-ng, with the synthesizer's own phoneme timings.

This is a tool for tests, benchmarks and the demo utterance, not part of the editing path. It calls
the espeak-ng shared library (``libespeak-ng.so.1``, Debian package ``libespeak-ng1``) through ctypes
so that the audio and the phoneme events come from one synthesis run: the events give the true
phone boundaries that an aligner is measured against.

``synthesize(text)`` returns a :class:`Synthesis` with the samples (22050 Hz mono float32) and the
phoneme events (espeak mnemonic and start time in seconds). espeak's phoneme names are its own
(``m``, ``aI``, ``n``, ``eI`` ...), not ARPAbet; tests compare boundaries, not labels.

The library keeps global state, so calls are serialised with a lock.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import threading
from dataclasses import dataclass

import numpy as np

__all__ = ["EspeakUnavailable", "PhonemeEvent", "Synthesis", "synthesize", "espeak_available"]

_AUDIO_OUTPUT_SYNCHRONOUS = 2
_INITIALIZE_PHONEME_EVENTS = 0x0001
_INITIALIZE_DONT_EXIT = 0x8000
_POS_CHARACTER = 1
_CHARS_UTF8 = 1
_EVENT_LIST_TERMINATED = 0
_EVENT_WORD = 1
_EVENT_END = 5
_EVENT_MSG_TERMINATED = 6
_EVENT_PHONEME = 7
_PARAM_RATE = 1
_PARAM_PITCH = 3


class EspeakUnavailable(RuntimeError):
    """The espeak-ng library could not be loaded or initialised."""


class _EventId(ctypes.Union):
    _fields_ = [("number", ctypes.c_int), ("name", ctypes.c_char_p), ("string", ctypes.c_char * 8)]


class _Event(ctypes.Structure):
    _fields_ = [
        ("type", ctypes.c_int),
        ("unique_identifier", ctypes.c_uint),
        ("text_position", ctypes.c_int),
        ("length", ctypes.c_int),
        ("audio_position", ctypes.c_int),  # milliseconds
        ("sample", ctypes.c_int),
        ("user_data", ctypes.c_void_p),
        ("id", _EventId),
    ]


_CALLBACK = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.POINTER(ctypes.c_short), ctypes.c_int, ctypes.POINTER(_Event))


@dataclass(frozen=True)
class PhonemeEvent:
    """espeak-ng reports the start of each phoneme; ``time`` is in seconds from the start of the audio."""

    time: float
    name: str


@dataclass(frozen=True)
class WordEvent:
    time: float
    text_position: int  # 1-based character position of the word in the text
    length: int


@dataclass(frozen=True)
class Synthesis:
    samples: np.ndarray  # float32, mono
    sample_rate: int
    phonemes: tuple[PhonemeEvent, ...]
    words: tuple[WordEvent, ...]
    end_time: float  # time of the end-of-message event (seconds)

    @property
    def duration(self) -> float:
        return len(self.samples) / self.sample_rate

    def phone_boundaries(self) -> list[tuple[float, float, str]]:
        """(start, end, espeak name) per phoneme; pauses are espeak's ``_`` names."""
        out = []
        ev = self.phonemes
        for i, e in enumerate(ev):
            end = ev[i + 1].time if i + 1 < len(ev) else self.end_time
            out.append((e.time, end, e.name))
        return out


_lock = threading.Lock()
_lib = None
_rate = 0


def _load():
    global _lib, _rate
    if _lib is not None:
        return _lib
    name = ctypes.util.find_library("espeak-ng") or "libespeak-ng.so.1"
    try:
        lib = ctypes.CDLL(name)
    except OSError as exc:  # pragma: no cover - depends on the machine
        raise EspeakUnavailable(f"cannot load the espeak-ng library ({name}): {exc}") from exc
    lib.espeak_Initialize.restype = ctypes.c_int
    lib.espeak_Initialize.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_char_p, ctypes.c_int]
    lib.espeak_SetSynthCallback.argtypes = [_CALLBACK]
    lib.espeak_Synth.argtypes = [
        ctypes.c_char_p, ctypes.c_size_t, ctypes.c_uint, ctypes.c_int, ctypes.c_uint, ctypes.c_uint,
        ctypes.c_void_p, ctypes.c_void_p,
    ]
    lib.espeak_SetVoiceByName.argtypes = [ctypes.c_char_p]
    lib.espeak_SetParameter.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_int]
    rate = lib.espeak_Initialize(_AUDIO_OUTPUT_SYNCHRONOUS, 0, None,
                                 _INITIALIZE_PHONEME_EVENTS | _INITIALIZE_DONT_EXIT)
    if rate <= 0:  # pragma: no cover
        raise EspeakUnavailable("espeak-ng failed to initialise (is espeak-ng-data installed?)")
    _lib, _rate = lib, rate
    return lib


def espeak_available() -> bool:
    try:
        with _lock:
            _load()
        return True
    except EspeakUnavailable:
        return False


def synthesize(text: str, *, voice: str = "en-us", rate_wpm: int = 175, pitch: int = 50) -> Synthesis:
    """Speak ``text`` with espeak-ng; return the samples and its phoneme and word events."""
    with _lock:
        lib = _load()
        chunks: list[np.ndarray] = []
        phonemes: list[PhonemeEvent] = []
        words: list[WordEvent] = []
        end = [0.0]

        def callback(wav, numsamples, events):  # runs inside espeak_Synth (synchronous mode)
            if numsamples > 0 and wav:
                chunks.append(np.ctypeslib.as_array(wav, shape=(numsamples,)).copy())
            i = 0
            while True:
                ev = events[i]
                if ev.type == _EVENT_LIST_TERMINATED:
                    break
                t = ev.audio_position / 1000.0
                if ev.type == _EVENT_PHONEME:
                    raw = bytes(ev.id.string).split(b"\0", 1)[0]
                    phonemes.append(PhonemeEvent(t, raw.decode("ascii", "replace")))
                elif ev.type == _EVENT_WORD:
                    words.append(WordEvent(t, ev.text_position, ev.length))
                elif ev.type in (_EVENT_END, _EVENT_MSG_TERMINATED):
                    end[0] = max(end[0], t)
                i += 1
            return 0

        cb = _CALLBACK(callback)
        lib.espeak_SetSynthCallback(cb)
        if lib.espeak_SetVoiceByName(voice.encode()) != 0:
            raise EspeakUnavailable(f"espeak-ng has no voice {voice!r}")
        lib.espeak_SetParameter(_PARAM_RATE, int(rate_wpm), 0)
        lib.espeak_SetParameter(_PARAM_PITCH, int(pitch), 0)
        data = text.encode("utf-8") + b"\0"
        err = lib.espeak_Synth(data, len(data), 0, _POS_CHARACTER, 0, _CHARS_UTF8, None, None)
        if err != 0:
            raise EspeakUnavailable(f"espeak_Synth failed with code {err}")
        samples = (np.concatenate(chunks) if chunks else np.zeros(0, np.int16)).astype(np.float32) / 32768.0
        n = len(samples)
        return Synthesis(samples, _rate, tuple(phonemes), tuple(words), max(end[0], n / _rate))
