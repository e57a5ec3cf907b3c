"""Benchmark: batch throughput of ``viseme-solve batch`` in lines per minute, 1 job against 2.

    .venv/bin/python tests/benchmarks/batch_bench.py [--lines 100] [--reps 3] [--format json] [--audio]

Generates --lines lines: random sentences of 4-12 words from a fixed vocabulary, turned into phonemes
by the project's own G2P (CMU dictionary), timed at 70-110 ms per phone with short pauses between
words, and written as HTK label files (100 ns units) - so the batch does real import, build, solve and
export work per line. With --audio each line is also spoken by espeak-ng into a WAV beside its
transcript and the batch aligns them (pocketsphinx) instead.

Each run is the real command in a fresh process, ``viseme-solve batch DIR -o OUT --format F --jobs N
--force`` (the interpreter start and the pool start-up included), timed by wall clock; the table gives
the median over --reps runs, lines per minute and the speed-up of 2 jobs over 1. Not collected by pytest.
"""

from __future__ import annotations

import argparse
import random
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

VOCAB = ("my name is not baldy the quick brown fox jumps over lazy dog she sells sea shells by shore "
         "please open window when you leave we will meet again tomorrow morning at seven look how far "
         "they walked through forest before night fell").split()


def make_lines(folder: Path, n: int, seed: int = 1, audio: bool = False) -> float:
    """Write n lines; returns their total duration in seconds."""
    import logging

    from viseme_editor.phonetics import text_to_phonemes

    logging.getLogger("viseme_editor").setLevel(logging.ERROR)  # G2P guesses for OOV words

    rng = random.Random(seed)
    total = 0.0
    for i in range(n):
        words = [rng.choice(VOCAB) for _ in range(rng.randint(4, 12))]
        text = " ".join(words)
        if audio:
            (folder / f"line{i:03d}.txt").write_text(text + "\n")
            subprocess.run(["espeak-ng", "-w", str(folder / f"line{i:03d}.wav"), text], check=True)
            continue
        tr = text_to_phonemes(text)
        t = 0.25
        rows = [(0.0, t, "sil", "")]
        for w in tr.words:
            for k, ph in enumerate(w.phonemes):
                d = rng.uniform(0.07, 0.11)
                rows.append((t, t + d, ph, w.text.upper() if k == 0 else ""))
                t += d
            if rng.random() < 0.2:
                rows.append((t, t + 0.15, "sil", ""))
                t += 0.15
        rows.append((t, t + 0.3, "sil", ""))
        t += 0.3
        total += t
        with open(folder / f"line{i:03d}.lab", "w") as fh:
            for a, b, ph, word in rows:
                fh.write(f"{round(a * 1e7)} {round(b * 1e7)} {ph.lower()}{(' 0 ' + word) if word else ''}\n")
    return total


def run_batch(folder: Path, out: Path, fmt: str, jobs: int) -> float:
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "viseme_editor.cli", "batch", str(folder), "-o", str(out),
                        "--format", fmt, "--jobs", str(jobs), "--force"], capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"batch failed ({r.returncode}): {r.stderr.strip()[-500:]}")
    return dt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--lines", type=int, default=100)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--format", default="json")
    ap.add_argument("--audio", action="store_true", help="espeak-ng audio + transcripts (forced alignment)")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="batch_bench_"))
    try:
        src = tmp / "in"
        src.mkdir()
        speech = make_lines(src, args.lines, audio=args.audio)
        print(f"{args.lines} generated lines ({'espeak-ng audio + transcript' if args.audio else 'HTK labels'}"
              + (f", {speech:.0f} s of speech" if speech else "") + f"), format {args.format}, "
              f"median of {args.reps} runs\n")
        print("| jobs | wall time (s) | lines per minute | speed-up |")
        print("|---|---|---|---|")
        base = None
        for jobs in (1, 2):
            times = [run_batch(src, tmp / f"out{jobs}", args.format, jobs) for _ in range(args.reps)]
            med = statistics.median(times)
            base = base or med
            print(f"| {jobs} | {med:.2f} | {args.lines / med * 60:.0f} | {base / med:.2f}x |")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
