"""Utterances with bilabials, labiodentals and rounding, timed by espeak-ng, and the checks of the
mouth-drawing choice on their solved curves (shared by tests/test_shape_rules.py and
tests/benchmarks/shapes_bench.py).

Timing: espeak-ng synthesises each sentence (viseme_editor.phonetics.espeak) and reports its
phonemes' start times and its words; the labels are the product's own ARPAbet transcription
(viseme_editor.phonetics.g2p). Where a word has as many espeak phonemes as ARPAbet phones, each
phone takes its espeak phoneme's span; otherwise the word's span is shared out (vowels count 1.6
consonants). A quarter second of silence goes before and after.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from viseme_editor import pipeline
from viseme_editor.core.alignment import Alignment, Phone, Word
from viseme_editor.io.export import ExportData, nearest_shapes
from viseme_editor.io.export.shapes import speech_frames
from viseme_editor.mouth.shapes import CLOSED_APERTURE
from viseme_editor.phonetics import espeak
from viseme_editor.phonetics.g2p import text_to_phonemes
from viseme_editor.visemes import BuildSettings, load_viseme_set

SENTENCES = (
    "Maybe the blue boat will move five feet.",
    "Bob bought a big map of the bay.",
    "My mother made marmalade in May.",
    "Five brave wolves moved over the river.",
    "Please pass me the purple paper.",
    "We often view the waves from above.",
    "Move the blue box before the movie.",
    "Peter poured warm milk for the puppy.",
    "Vivid photos of fluffy muffins.",
    "Who wove the woollen robe for Bob?",
    "A vampire moved the umbrella.",
    "Ruby found a few beautiful shoes.",
    "The bumblebee buzzed above the moor.",
    "Mum baked fifty very fine buns.",
    "Bring the woven mop to the pool.",
    "Phil will improve the movie's format.",
    "Every week Bill visits Vermont.",
    "The wolf moved through the foggy woods.",
    "Maybe Paul prefers brown bread.",
    "Move forward, Bob, and wave above.",
    "Polly put ripe plums in the bowl.",
    "Eve found some waffles for breakfast.",
    "Old boots move slowly over marble.",
    "Mabel's movie was a wonderful hit.",
)
VOWELS = {"AA", "AE", "AH", "AO", "AW", "AY", "EH", "ER", "EY", "IH", "IY", "OW", "OY", "UH", "UW"}
BILABIALS = {"P", "B", "M"}
LABIODENTALS = {"F", "V"}
LEAD = 0.25
CLOSED = {"preston_blair": ("MBP", "rest"), "rhubarb": ("A", "X")}
TUCK = {"preston_blair": "FV", "rhubarb": "G"}
HALF_OPEN = 0.5  # lip_aperture, on its 0..1 scale


def _base(label: str) -> str:
    return label.rstrip("012")


def _share(start: float, end: float, labels: tuple[str, ...]) -> list[tuple[float, float]]:
    weights = np.array([1.6 if _base(p) in VOWELS else 1.0 for p in labels])
    edges = start + (end - start) * np.concatenate([[0.0], np.cumsum(weights) / weights.sum()])
    return list(zip(edges[:-1], edges[1:]))


def utterance(text: str) -> Alignment:
    """The sentence as a timed ARPAbet track with its words."""
    synth = espeak.synthesize(text)
    spoken = [(a, b) for a, b, name in synth.phone_boundaries() if not name.startswith("_") and b > a]
    words = text_to_phonemes(text).words
    starts = [w.time for w in synth.words] + [spoken[-1][1] + 1e-3]
    phones: list[Phone] = []
    out_words: list[Word] = []
    for i, w in enumerate(words):
        lo, hi = (starts[i], starts[i + 1]) if i + 1 < len(starts) else (starts[-2], starts[-1])
        mine = [(a, b) for a, b in spoken if lo - 0.02 <= a < hi - 0.02]
        if len(mine) == len(w.phonemes):
            spans = mine
        else:
            first = mine[0][0] if mine else lo
            last = mine[-1][1] if mine else hi
            spans = _share(first, last, w.phonemes)
        for (a, b), label in zip(spans, w.phonemes):
            phones.append(Phone(LEAD + a, LEAD + b, label, word=w.text))
        out_words.append(Word(LEAD + spans[0][0], LEAD + spans[-1][1], w.text))
    fixed = [phones[0]]
    for p in phones[1:]:  # keep phones in order and apart
        start = max(p.start, fixed[-1].end)
        fixed.append(Phone(start, max(p.end, start + 0.01), p.label, word=p.word))
    end = fixed[-1].end
    with_silence = [Phone(0.0, fixed[0].start, "sil")] + fixed + [Phone(end, end + LEAD, "sil")]
    return Alignment(tuple(with_silence), tuple(out_words), source=f"espeak-ng: {text}")


@dataclass(frozen=True)
class Counts:
    closure_frames: int = 0        # speech frames with the lips at closure
    closure_drawn: int = 0         # ... that show the closed-mouth drawing (MBP / A)
    closed_frames: int = 0         # every frame at closure (silence too)
    closed_drawn: int = 0          # ... that show a closed drawing (MBP / A or rest / X)
    open_frames: int = 0           # frames above half open
    open_closed: int = 0           # ... that show a closed drawing (must be 0)
    fv_phones: int = 0             # /f v/ phones
    fv_drawn: int = 0              # ... with the lip-tuck drawing (FV / G) on one of their frames
    bilabials: int = 0             # /p b m/ phones
    bilabials_drawn: int = 0       # ... with the closed-mouth drawing on one of their frames
    frames: int = 0
    changes: int = 0               # drawing changes
    twos_breaks: int = 0           # changes on an odd 0-based frame
    short_holds: int = 0           # drawings held for fewer frames than the hold

    def __add__(self, other: "Counts") -> "Counts":
        return Counts(*(a + b for a, b in zip(self.__dict__.values(), other.__dict__.values())))


def solve(alignment: Alignment, fps: float) -> ExportData:
    run = pipeline.solve_alignment(alignment, load_viseme_set(), BuildSettings(fps=fps))
    return ExportData.from_pipeline(run)


def check(data: ExportData, shapes: str, hold: int, twos: bool) -> Counts:
    cues = nearest_shapes(data, shapes, min_hold=hold, on_twos=twos)
    drawn = np.array([c.shape for c in cues for _ in range(c.frames)])
    aperture = data.curve("lip_aperture")
    speech = speech_frames(data.phones, data.n_frames, data.fps, data.viseme_set)
    closure_shape, rest_shape = CLOSED[shapes]
    at_closure = aperture <= CLOSED_APERTURE
    closure = at_closure & speech
    closed_drawn = np.isin(drawn, CLOSED[shapes])
    wide = aperture > HALF_OPEN
    times = np.arange(data.n_frames) / data.fps

    def phones_with(labels: set[str], shape: str) -> tuple[int, int]:
        total = shown = 0
        for p in data.phones:
            if _base(p.text) in labels:
                frames = (times >= p.start - 1e-9) & (times < p.end - 1e-9)
                if frames.any():
                    total += 1
                    shown += bool((drawn[frames] == shape).any())
        return total, shown

    fv, fv_shown = phones_with(LABIODENTALS, TUCK[shapes])
    bil, bil_shown = phones_with(BILABIALS, closure_shape)
    held = hold + (hold % 2 if twos and hold > 1 else 0)
    return Counts(
        closure_frames=int(closure.sum()), closure_drawn=int((drawn[closure] == closure_shape).sum()),
        closed_frames=int(at_closure.sum()), closed_drawn=int(closed_drawn[at_closure].sum()),
        open_frames=int(wide.sum()), open_closed=int(closed_drawn[wide].sum()),
        fv_phones=fv, fv_drawn=fv_shown, bilabials=bil, bilabials_drawn=bil_shown,
        frames=data.n_frames, changes=len(cues) - 1,
        twos_breaks=sum(c.first % 2 for c in cues[1:]) if twos else 0,
        short_holds=sum(c.frames < held for c in cues))
