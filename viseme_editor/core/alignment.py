"""Timed phones and words: what importers, aligners and the track share. Pure data, no Qt."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

# Label sets a phone label can come from. "arpabet": CMU phonemes with optional stress digit
# (AA1), "sil" for silence; the others are mouth-shape sets that map onto visemes directly.
ARPABET = "arpabet"
RHUBARB = "rhubarb"  # A B C D E F G H X
PRESTON_BLAIR = "preston_blair"  # AI E O U etc FV L MBP WQ rest
OCULUS = "oculus"  # sil PP FF TH DD kk CH SS nn RR aa E ih oh ou
LABEL_SETS = (ARPABET, RHUBARB, PRESTON_BLAIR, OCULUS)


@dataclass(frozen=True)
class Phone:
    """One phone (or mouth shape) from start to end, in seconds.

    target: the instant the solver targets when it is fixed (a document's key); None: the build
    settings place it (the centre or the onset).
    """

    start: float
    end: float
    label: str
    word: str = ""
    target: float | None = None

    @property
    def centre(self) -> float:
        return 0.5 * (self.start + self.end)


@dataclass(frozen=True)
class Word:
    start: float
    end: float
    text: str


@dataclass(frozen=True)
class Alignment:
    """Phones in time order (non-overlapping), words if the source had them."""

    phones: tuple[Phone, ...]
    words: tuple[Word, ...] = ()
    label_set: str = ARPABET
    source: str = ""
    notes: tuple[str, ...] = field(default=())  # what an importer or aligner had to do (for the user)
    speaker: str = ""  # the speaker (tier pair, voice) read, when the file names speakers
    speakers: tuple[str, ...] = ()  # every speaker of the file, in file order (empty: the file has none)
    fps: float | None = None  # the frame rate the file was timed in (Papagayo), None when it has none
    audio_path: str = ""  # the recording the file names, resolved beside it ("" when none was found)

    @property
    def dropped_speakers(self) -> tuple[str, ...]:
        """The speakers of the file that were not read."""
        return tuple(s for s in self.speakers if s != self.speaker)

    @property
    def duration(self) -> float:
        ends = [p.end for p in self.phones] + [w.end for w in self.words]
        return max(ends) if ends else 0.0


def uncovered(phones: Sequence[Phone], gap_rest: float, audio_duration: float | None = None) -> list[tuple[float, float]]:
    """The stretches of >= gap_rest s that no phone covers: before, between and after the phones
    (to the audio's end). The builder's gap_times are their centres."""
    out: list[tuple[float, float]] = []
    cursor = 0.0
    for p in sorted(phones, key=lambda p: p.start):
        if p.start - cursor >= gap_rest:
            out.append((cursor, p.start))
        cursor = max(cursor, p.end)
    end = max(audio_duration or 0.0, cursor)
    if phones and end - cursor >= gap_rest:
        out.append((cursor, end))
    return out
