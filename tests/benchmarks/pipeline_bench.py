"""Benchmark: the automatic path (audio + transcript -> curves) against real time.

    .venv/bin/python tests/benchmarks/pipeline_bench.py [--reps 5] [--durations 5 20 60]

The goal is at least 10x faster than real time on a 20 s line, decoder load included. Test speech
is espeak-ng (en-us, 175 wpm) reading sentences with 0.3 s pauses between them until the line is at
least as long as asked; it is written to a WAV file with its transcript.

Two measurements per length, medians over --reps runs:

* cold: the real command, ``viseme-solve line.wav --text-file line.txt -o out.json``, in a fresh
  process each run - interpreter start, imports, the CMU dictionary, the pocketsphinx decoder load,
  alignment, building, solving and writing. Its wall time is what a batch user waits; "x real time"
  is the speech duration over it.
* stages: in a fresh process each run, the same path timed step by step (imports, audio loading,
  text to phonemes with the dictionary load, decoder load, forced alignment, build, solve), plus the
  alignment, build and solve again with everything loaded (warm: what the editor pays per re-run), per
  second of audio.

Prints markdown tables of medians. Not collected by pytest.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import soundfile as sf

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from viseme_editor.phonetics import espeak  # noqa: E402

SCRIPT = Path(sys.executable).with_name("viseme-solve")
SENTENCES = [
    "My name is not Baldy.",
    "Peter wove a warm blue wool rope for my father.",
    "Move the big brown boat over the foamy pool.",
    "Vivian bought fifteen moody baboons a box of plums.",
    "The quick brown fox jumps over the lazy dog.",
    "Would you like a cup of tea with your breakfast?",
    "I thought the weather was very pleasant, although rather cold.",
    "We often walk along the harbour when the evening is calm.",
    "Please remember to feed the cat before you leave for work.",
    "Six small boys played football in the muddy field all afternoon.",
]
PAUSE = 0.3
LEAD, TAIL = 0.25, 0.35

STAGES_CODE = r"""
import json, sys, time
t0 = time.perf_counter()
from viseme_editor import pipeline
from viseme_editor.io.audio import load_audio
from viseme_editor.phonetics import force_align, text_to_phonemes
from viseme_editor.phonetics.forced_align import get_decoder
from viseme_editor.visemes import BuildSettings, load_viseme_set
t1 = time.perf_counter()
wav, txt = sys.argv[1], sys.argv[2]
audio = load_audio(wav)
t2 = time.perf_counter()
transcription = text_to_phonemes(open(txt, encoding="utf-8").read())
t3 = time.perf_counter()
get_decoder()
t4 = time.perf_counter()
al = force_align(audio, transcription)
t5 = time.perf_counter()
vs = load_viseme_set()
problem = pipeline.build(al, vs, BuildSettings(), audio.duration)
t6 = time.perf_counter()
result, notes = pipeline.solve_problem(problem)
t7 = time.perf_counter()
# warm: everything loaded
al2 = force_align(audio, transcription)
t8 = time.perf_counter()
problem2 = pipeline.build(al2, vs, BuildSettings(), audio.duration)
t9 = time.perf_counter()
pipeline.solve_problem(problem2)
t10 = time.perf_counter()
print(json.dumps({"imports": t1 - t0, "audio": t2 - t1, "g2p": t3 - t2, "decoder": t4 - t3, "align": t5 - t4,
                  "build": t6 - t5, "solve": t7 - t6, "warm_align": t8 - t7, "warm_build": t9 - t8,
                  "warm_solve": t10 - t9, "frames": problem.n_frames, "status": result.status,
                  "source": al.source, "iterations": result.iterations}))
"""


def make_line(seconds: float, folder: Path) -> tuple[Path, Path, float]:
    parts, texts, total, i = [], [], 0.0, 0
    sr = None
    while total < seconds:
        text = SENTENCES[i % len(SENTENCES)]
        s = espeak.synthesize(text)
        sr = s.sample_rate
        if parts:
            parts.append(np.zeros(int(PAUSE * sr), np.float32))
        parts.append(s.samples)
        texts.append(text)
        total = sum(len(p) for p in parts) / sr
        i += 1
    x = np.concatenate([np.zeros(int(LEAD * sr), np.float32), *parts, np.zeros(int(TAIL * sr), np.float32)])
    wav = folder / f"line_{seconds:g}s.wav"
    txt = folder / f"line_{seconds:g}s.txt"
    sf.write(wav, x, sr, subtype="PCM_16")
    txt.write_text(" ".join(texts) + "\n", encoding="utf-8")
    return wav, txt, len(x) / sr


def cold_cli(wav: Path, txt: Path, out: Path) -> float:
    t0 = time.perf_counter()
    proc = subprocess.run([str(SCRIPT), str(wav), "--text-file", str(txt), "-o", str(out)], capture_output=True,
                          text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"viseme-solve failed on {wav}: {proc.stderr.strip()}")
    return wall


def stages(wav: Path, txt: Path) -> dict:
    proc = subprocess.run([sys.executable, "-c", STAGES_CODE, str(wav), str(txt)], capture_output=True, text=True,
                          cwd=ROOT)
    if proc.returncode != 0:
        raise SystemExit(f"stage run failed on {wav}: {proc.stderr.strip()[-2000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def med(values) -> float:
    return statistics.median(values)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--durations", type=float, nargs="+", default=[5.0, 20.0, 60.0])
    args = ap.parse_args()
    if not espeak.espeak_available():
        raise SystemExit("espeak-ng library not available")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        lines = [make_line(d, folder) for d in args.durations]
        cold: dict[float, list[float]] = {d: [] for _w, _t, d in lines}
        staged: dict[float, list[dict]] = {d: [] for _w, _t, d in lines}
        for _rep in range(args.reps):  # interleaved, so that machine noise hits every length alike
            for wav, txt, d in lines:
                cold[d].append(cold_cli(wav, txt, folder / "out.json"))
                staged[d].append(stages(wav, txt))

    print(f"\nAutomatic path, audio + transcript -> curves (espeak-ng speech, default settings, 30 fps); "
          f"medians of {args.reps} runs, each in a fresh process.\n")
    print("| speech (s) | viseme-solve wall, cold (s) | x real time | goal | status | alignment | frames |")
    print("|---:|---:|---:|---|---|---|---:|")
    for _w, _t, d in lines:
        wall = med(cold[d])
        s0 = staged[d][0]
        statuses = sorted({s["status"] for s in staged[d]})
        sources = sorted({s["source"] for s in staged[d]})
        goal = ">= 10x" if abs(d - 20) < 3 else ""
        verdict = (" met" if d / wall >= 10 else " NOT met") if goal else ""
        print(f"| {d:.1f} | {wall:.2f} | {d / wall:.1f}x | {goal}{verdict} | {'/'.join(statuses)} | "
              f"{'/'.join(sources)} | {s0['frames']} |")

    print("\nStages, cold process (seconds; medians):\n")
    keys = ["imports", "audio", "g2p", "decoder", "align", "build", "solve"]
    print("| speech (s) | " + " | ".join(keys) + " | sum | x real time (sum) |")
    print("|---:|" + "---:|" * (len(keys) + 2))
    for _w, _t, d in lines:
        row = [med([s[k] for s in staged[d]]) for k in keys]
        total = sum(row)
        print(f"| {d:.1f} | " + " | ".join(f"{v:.3f}" for v in row) + f" | {total:.2f} | {d / total:.1f}x |")

    print("\nWarm (dictionary and decoder loaded; what a re-run in the editor costs), per second of speech:\n")
    print("| speech (s) | align (s) | build (s) | solve (s) | align ms/s | build ms/s | solve ms/s | solver iterations |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    for _w, _t, d in lines:
        a, b, s = (med([x[k] for x in staged[d]]) for k in ("warm_align", "warm_build", "warm_solve"))
        it = med([x["iterations"] for x in staged[d]])
        print(f"| {d:.1f} | {a:.3f} | {b:.3f} | {s:.3f} | {1000 * a / d:.1f} | {1000 * b / d:.2f} | "
              f"{1000 * s / d:.1f} | {it:.0f} |")


if __name__ == "__main__":
    main()
