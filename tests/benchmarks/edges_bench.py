"""Benchmark: speech realism at the edges on ordinary utterances, at default settings.

    .venv/bin/python tests/benchmarks/edges_bench.py [--quick] [--verbose] [--set KEY=VALUE ...]

Utterances: SENTENCES spoken by espeak-ng in several voices and rates, cut tight (the recording
starts and ends on speech, as clips are cut) or with silence around them, forced-aligned by
pocketsphinx from the text (`viseme_editor.pipeline.run`, what viseme-solve runs); plus every real
alignment file under tests/data/alignments and the demo's alignment with its recording.

Prints, over all of them: the share solved `optimal`, the misses near a clip boundary, the pause
metrics (tests/speech_edges_support.py: at most one extremum, overshoot <= 0.03, at rest within
0.4 s and still after), acceleration bound violations and the realism checks of tests/test_realism.py.
`--set` changes a BuildSettings field (e.g. --set rest_pose=False) to compare. Not collected by pytest.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import soundfile as sf

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from speech_edges_support import (acceleration_excess, boundary_misses, pause_reports,  # noqa: E402
                                  realism)
from viseme_editor import pipeline  # noqa: E402
from viseme_editor.phonetics import espeak  # noqa: E402
from viseme_editor.visemes import BuildSettings, load_viseme_set  # noqa: E402

SENTENCES = [
    "Five wives viewed the vivid violet vase.",
    "Would you like a cup of warm milk?",
    "The quick brown fox jumps over the lazy dog.",
    "Peter wove a warm blue wool rope for my father.",
    "Move the big brown boat over the foamy pool.",
    "We were away a year ago.",
    "Bob bought a bumpy map, and then he left.",
    "She sells sea shells by the sea shore.",
    "Please pass me the butter, Mum.",
    "Why would anyone move to Memphis in May?",
    "Only four of them were at home.",
    "Maybe we should wait. It is too windy for the boat.",
]
# (voice, rate in words per minute, seconds of silence before, after)
READINGS = [("en-us", 175, 0.0, 0.0), ("en", 140, 0.0, 0.0), ("en-gb-scotland", 220, 0.0, 0.0),
            ("en-029", 175, 0.4, 0.6)]
QUICK_READINGS = READINGS[:1] + READINGS[-1:]
ALIGNMENTS = sorted((ROOT / "tests" / "data" / "alignments").iterdir())
DEMO = ROOT / "resources" / "demo"


def espeak_runs(folder: Path, readings, settings, viseme_set):
    for i, text in enumerate(SENTENCES):
        for voice, rate, before, after in readings[i % 2::2] if len(readings) > 2 else readings:
            s = espeak.synthesize(text, voice=voice, rate_wpm=rate)
            sr = s.sample_rate
            x = np.concatenate([np.zeros(int(before * sr), np.float32), s.samples,
                                np.zeros(int(after * sr), np.float32)])
            path = folder / f"s{i}_{voice}_{rate}_{before}.wav"
            sf.write(path, x, sr, subtype="PCM_16")
            name = f"{voice}/{rate}{' padded' if before else ''}: {text[:34]}"
            yield name, pipeline.run(path, text=text, settings=settings, viseme_set=viseme_set)


def file_runs(settings, viseme_set):
    for path in ALIGNMENTS:
        try:
            yield path.name, pipeline.run(path, settings=settings, viseme_set=viseme_set)
        except Exception as e:  # an importer refusing a file is not this benchmark's business
            print(f"  skipped {path.name}: {e}", file=sys.stderr)
    yield "demo alignment + wav", pipeline.run(DEMO / "demo_alignment.csv", audio=DEMO / "demo.wav",
                                               settings=settings, viseme_set=viseme_set)


def parse_sets(items: list[str]) -> dict:
    out = {}
    for item in items:
        key, _, value = item.partition("=")
        out[key] = ast.literal_eval(value)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="two readings per sentence instead of all")
    ap.add_argument("--verbose", action="store_true", help="list every failure")
    ap.add_argument("--set", action="append", default=[], help="BuildSettings field=value")
    args = ap.parse_args()
    settings = dataclasses.replace(BuildSettings(), **parse_sets(args.set))
    viseme_set = load_viseme_set()
    t0 = time.perf_counter()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        runs = list(espeak_runs(Path(tmp), QUICK_READINGS if args.quick else READINGS, settings, viseme_set))
        runs += list(file_runs(settings, viseme_set))
    for name, run in runs:
        reports = pause_reports(run)
        bad = [p for p in reports if not p.ok]
        accel_frames, accel_worst = acceleration_excess(run)
        real = realism(run)
        traj = run.result.trajectory
        rows.append(dict(outside=int(np.count_nonzero((traj < 0.0) | (traj > 1.0))), lo=float(traj.min()),
                         hi=float(traj.max()), name=name, status=run.status, missed=run.missed, boundary=boundary_misses(run),
                         pauses=len({(p.start, p.end) for p in reports}), bad_pauses=bad, reports=reports,
                         accel_frames=accel_frames, accel_worst=accel_worst, realism=real))
    n = len(rows)
    optimal = sum(r["status"] == "optimal" for r in rows)
    print(f"settings: {args.set or 'defaults'}; {n} utterances in {time.perf_counter() - t0:.0f} s\n")
    print(f"solved optimal:                 {optimal}/{n} ({100 * optimal / n:.0f}%)")
    print(f"utterances with a missed viseme: {sum(bool(r['missed']) for r in rows)}")
    print(f"misses near a clip boundary:    {sum(len(r['boundary']) for r in rows)} "
          f"(in {sum(bool(r['boundary']) for r in rows)} utterances)")
    reports = [p for r in rows for p in r["reports"]]
    pause_count = sum(r["pauses"] for r in rows)
    print(f"pauses >= 150 ms (incl. final):  {pause_count}, parameter curves checked: {len(reports)}")
    for label, failing in (("  more than one extremum", [p for p in reports if p.extrema > 1]),
                           ("  overshoot > 0.03", [p for p in reports if p.overshoot > 0.03]),
                           ("  not at rest 0.4 s in (> 0.02)", [p for p in reports if p.rest_distance > 0.02]),
                           ("  moving while at rest (> 0.05/s)", [p for p in reports if p.rest_speed > 0.05])):
        worst = max((max(p.overshoot, p.rest_distance) for p in failing), default=0.0)
        print(f"{label}: {len(failing)} curves (worst distance {worst:.3f})")
    print(f"  pause curves passing all four:  {sum(p.ok for p in reports)}/{len(reports)}")
    print(f"acceleration over the bound:    {sum(r['accel_frames'] for r in rows)} frames "
          f"(worst ratio {max(r['accel_worst'] for r in rows):.4f})")
    print(f"values outside 0..1:            {sum(r['outside'] for r in rows)} "
          f"(range {min(r['lo'] for r in rows):.4f} .. {max(r['hi'] for r in rows):.4f})")
    for key in ("bilabial", "labiodental", "rounding"):
        total = sum(r["realism"]["counts"][0][key] for r in rows)
        fails = sum(len(r["realism"][key]) for r in rows)
        print(f"realism {key:12s}: {total - fails}/{total} pass")
    if args.verbose:
        print()
        for r in rows:
            flags = []
            if r["status"] != "optimal":
                flags.append(f"{r['status']}: " + "; ".join(m.describe() for m in r["missed"]))
            for p in r["bad_pauses"]:
                flags.append(f"pause {p.start:.2f}-{p.end:.2f} {p.parameter}: ext {p.extrema} over "
                             f"{p.overshoot:.3f} rest {p.rest_distance:.3f} speed {p.rest_speed:.3f}")
            for key in ("bilabial", "labiodental", "rounding"):
                if r["realism"][key]:
                    flags.append(f"{key}: {r['realism'][key]}")
            if flags:
                print(f"{r['name']}:\n    " + "\n    ".join(flags))


if __name__ == "__main__":
    main()
