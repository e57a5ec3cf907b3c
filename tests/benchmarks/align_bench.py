"""Benchmark: forced alignment of long recordings (1, 10 and 60 minutes of espeak-ng speech).

    .venv/bin/python tests/benchmarks/align_bench.py [--minutes 1 10 60]

The speech is espeak-ng (en-us, 175 wpm, the command line: ``espeak-ng -w out.wav -f text.txt``)
reading a made-up story, sentences built from the word lists below in a fixed pseudo-random order,
until it is at least as long as asked. Each length is aligned in a fresh process
(``force_align(wav, text)``, decoder load included) so its peak RSS is its own; the table gives wall
time, x real time, peak RSS, the number of chunks and the words aligned by pocketsphinx against those
that fell back to the spread over speech regions. Not collected by pytest.
"""

from __future__ import annotations

import argparse
import json
import random
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

_SUBJECTS = ["the old miller", "a tired farmer", "my younger sister", "the captain of the ship", "our neighbour",
             "a quiet boy", "the baker", "the teacher", "an old woman", "the small dog", "the king", "a traveller"]
_VERBS = ["walked slowly to", "looked carefully at", "talked about", "painted a picture of", "dreamed of",
          "wrote a letter about", "carried a basket to", "sang a song about", "ran quickly past", "waited beside"]
_PLACES = ["the river", "the green hill", "the market in the town", "the garden behind the house",
           "the church on the corner", "the little bridge", "the forest", "the harbour", "the kitchen window",
           "the field of yellow corn", "the mountain road", "the station"]
_TIMES = ["in the morning", "after dinner", "on a cold winter day", "before the rain came", "every Sunday",
          "late at night", "when the bells rang", "during the long summer"]
_TAILS = ["and nobody said a word.", "because the weather was fine.", "while the children played outside.",
          "and then went home again.", "but it was already too late.", "as the sun went down.",
          "and everyone was very happy.", "without telling anyone."]


def story_text(n_words: int, seed: int = 1) -> str:
    """At least ``n_words`` words of plain English sentences (the same text for the same seed)."""
    rng = random.Random(seed)
    sentences: list[str] = []
    count = 0
    while count < n_words:
        s = f"{rng.choice(_SUBJECTS)} {rng.choice(_VERBS)} {rng.choice(_PLACES)} {rng.choice(_TIMES)} {rng.choice(_TAILS)}"
        if rng.random() < 0.3:
            s = s.replace(" and ", ", and ", 1)
        s = s[0].upper() + s[1:]
        sentences.append(s)
        count += len(s.split())
    return " ".join(sentences)


WORDS_PER_MINUTE = 210  # espeak-ng at -s 175 on this text, its pauses included (measured)


def synthesize_wav(folder: Path, seconds: float, seed: int = 1, *, n_words: int | None = None) -> tuple[Path, Path]:
    """espeak-ng speech of about ``seconds`` (or of ``n_words`` words) and its transcript, written to
    ``folder`` (kept there: a second call with the same arguments reuses it)."""
    if n_words is None:
        n_words = int(seconds / 60.0 * WORDS_PER_MINUTE) + 5
    text = story_text(n_words, seed)
    txt, wav = folder / f"story_{n_words}w_{seed}.txt", folder / f"story_{n_words}w_{seed}.wav"
    if not wav.exists():
        txt.write_text(text + "\n")
        part = wav.with_suffix(".part.wav")
        subprocess.run(["espeak-ng", "-v", "en-us", "-s", "175", "-w", str(part), "-f", str(txt)], check=True)
        part.rename(wav)
    return wav, txt


_CHILD = """
import json, sys, time
sys.path.insert(0, {root!r})
t0 = time.perf_counter()
from viseme_editor.phonetics.forced_align import force_align_report
from viseme_editor.phonetics.g2p import text_to_phonemes
from viseme_editor.io.audio import load_audio
text = open({txt!r}).read()
audio = load_audio({wav!r})
al, report = force_align_report(audio, text{extra})
wall = time.perf_counter() - t0
expected = [w.text for w in text_to_phonemes(text).words]
print(json.dumps(dict(wall=wall, duration=audio.duration, words=len(al.words), spread=report.words_spread,
                      chunks=len(report.chunks), failed_chunks=sum(1 for c in report.chunks if not c[2]),
                      words_equal=[w.text for w in al.words] == expected, notes=list(al.notes))))
"""


def run_one(wav: Path, txt: Path, extra: str = "") -> dict:
    code = _CHILD.format(root=str(ROOT), wav=str(wav), txt=str(txt), extra=extra)
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    result = json.loads(out.stdout.strip().splitlines()[-1])
    result["peak_mb"] = peak / 1024.0 if peak > before else float("nan")
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, nargs="+", default=[1, 10, 60])
    parser.add_argument("--cache", type=Path, default=Path(tempfile.gettempdir()) / "viseme_align_bench")
    parser.add_argument("--extra", default="", help="more arguments to force_align, e.g. ', max_chunk_seconds=1e9'")
    args = parser.parse_args()
    args.cache.mkdir(parents=True, exist_ok=True)
    print("| speech (min) | wall (s) | x real time | peak RSS (MB) | chunks (failed) | words aligned | words fallen back |")
    print("|---:|---:|---:|---:|---:|---:|---:|")
    for minutes in args.minutes:
        t0 = time.perf_counter()
        wav, txt = synthesize_wav(args.cache, minutes * 60.0)
        print(f"synthesized {minutes:g} min in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
        r = run_one(wav, txt, args.extra)
        assert r["words_equal"], "the aligned words differ from the transcript"
        print(f"| {r['duration'] / 60:.1f} | {r['wall']:.1f} | {r['duration'] / r['wall']:.1f}x | {r['peak_mb']:.0f} | "
              f"{r['chunks']} ({r['failed_chunks']}) | {r['words'] - r['spread']} | {r['spread']} |", flush=True)


if __name__ == "__main__":
    main()
