"""Timed phones and words: what importers, aligners and the track share. Pure data, no Qt."""

from __future__ import annotations

from dataclasses import dataclass, field

# Label sets a phone label can come from. "arpabet": CMU phonemes with optional stress digit
# (AA1), "sil" for silence; the others are mouth-shape sets that map onto visemes directly.
ARPABET = "arpabet"
RHUBARB = "rhubarb"  # A B C D E F G H X
PRESTON_BLAIR = "preston_blair"  # AI E O U etc FV L MBP WQ rest
OCULUS = "oculus"  # sil PP FF TH DD kk CH SS nn RR aa E ih oh ou
LABEL_SETS = (ARPABET, RHUBARB, PRESTON_BLAIR, OCULUS)


@dataclass(frozen=True)
class Phone:
    """One phone (or mouth shape) from start to end, in seconds."""

    start: float
    end: float
    label: str
    word: str = ""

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

    @property
    def duration(self) -> float:
        ends = [p.end for p in self.phones] + [w.end for w in self.words]
        return max(ends) if ends else 0.0
