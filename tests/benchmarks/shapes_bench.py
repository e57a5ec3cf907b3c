"""Benchmark: the mouth drawings exported from solved curves, on 24 espeak-ng utterances.

    .venv/bin/python tests/benchmarks/shapes_bench.py [--fps 24]

Utterances (tests/shape_utterances.py): 24 sentences full of /p b m/, /f v/ and rounded vowels,
timed by espeak-ng, labelled with the product's ARPAbet transcription, solved at --fps. Every
utterance is exported in both drawing sets (Preston Blair, Rhubarb) at hold 1 and 2, on ones and on
twos (the shape choice that moho-dat, rhubarb-json, pgo and --format png share), and counted:

- closure -> MBP/A: speech frames whose lip_aperture is at closure (<= 0.02) that show the
  closed-mouth drawing; all closed -> closed: every frame at closure (silence too) that shows a
  closed drawing (MBP/A or rest/X);
- closed > half open: frames with lip_aperture above 0.5 that show a closed drawing (want 0);
- /f v/ -> FV/G, /p b m/ -> MBP/A: phones with that drawing on at least one of their frames;
- changes, twos breaks (changes on an even 1-based frame, only where the lips close or open or
  tuck between two frames), short holds (drawings held for fewer frames than the hold, the same).

Then keys-json's key counts at its default tolerance (0.01) on the same curves. Prints Markdown tables.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from shape_utterances import SENTENCES, Counts, check, solve, utterance  # noqa: E402

from viseme_editor.io.export import render  # noqa: E402


def pct(a: int, b: int) -> str:
    return f"{a}/{b} ({100.0 * a / b:.0f}%)" if b else "-"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fps", type=float, default=24.0)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    solved = [solve(utterance(text), args.fps) for text in SENTENCES]
    totals: dict[tuple[str, int, bool], Counts] = {}
    for data in solved:
        for shapes in ("preston_blair", "rhubarb"):
            for hold in (1, 2):
                for twos in (False, True):
                    key = (shapes, hold, twos)
                    totals[key] = totals.get(key, Counts()) + check(data, shapes, hold, twos)
    frames = sum(d.n_frames for d in solved)
    print(f"{len(SENTENCES)} utterances, {frames} frames at {args.fps:g} fps "
          f"({time.perf_counter() - t0:.1f} s with the solves)\n")
    print("| set | hold | | closure -> MBP/A | all closed -> closed | closed > half open | /f v/ -> FV/G | "
          "/p b m/ -> MBP/A | changes | twos breaks | short holds |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for (shapes, hold, twos), c in totals.items():
        print(f"| {shapes} | {hold} | {'twos' if twos else 'ones'} | {pct(c.closure_drawn, c.closure_frames)} | "
              f"{pct(c.closed_drawn, c.closed_frames)} | {c.open_closed} of {c.open_frames} | "
              f"{pct(c.fv_drawn, c.fv_phones)} | {pct(c.bilabials_drawn, c.bilabials)} | {c.changes} | "
              f"{c.twos_breaks} | {c.short_holds} |")
    keys = phones = 0
    per_param: dict[str, int] = {}
    for data in solved:
        doc = json.loads(render(data, "keys-json"))
        phones += sum(1 for p in data.phones)
        for name, ks in doc["parameters"].items():
            per_param[name] = per_param.get(name, 0) + len(ks)
            keys += len(ks)
    n_params = len(per_param)
    print(f"\nkeys-json (tolerance 0.01): {keys} keys for {frames} frames x {n_params} parameters "
          f"({keys / (frames * n_params):.1%} of the frames), {keys / (phones * n_params):.2f} keys per phone "
          f"per parameter ({phones} phones)\n")
    print("| parameter | keys | per phone |")
    print("|---|---|---|")
    for name, n in per_param.items():
        print(f"| {name} | {n} | {n / phones:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
