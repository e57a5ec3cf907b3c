"""Render the demo's mouth as a PNG sequence and pick telling frames.

    .venv/bin/python tests/scripts/render_mouth.py [OUT_DIR] [--fps 30] [--screenshots]

Solves the demo track (resources/demo/demo_alignment.csv with the default viseme set, the real
pipeline: importer -> builder -> solver), writes OUT_DIR/mouth_NNNNN.png (default: a temp dir),
prints the frame nearest to the target time of each chosen phone, and with --screenshots copies
those frames (a bilabial, an f/v-like tuck if the line has one, a rounded vowel, AA ...) to
resources/screenshots/mouth_<label>.png. The demo line "my name is not baldy" has no F or V, so
the f/v screenshot is rendered from the F viseme's mean pose instead (named so).
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("out", nargs="?")
    ap.add_argument("--fps", type=float, default=30.0)
    ap.add_argument("--size", default="320x240")
    ap.add_argument("--screenshots", action="store_true")
    args = ap.parse_args(argv)
    os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
    from PySide6.QtGui import QGuiApplication

    app = QGuiApplication.instance() or QGuiApplication(sys.argv[:1])  # noqa: F841
    import solver
    from viseme_editor.io.alignment import read_csv
    from viseme_editor.mouth.png_sequence import export_png_sequence
    from viseme_editor.mouth import MouthTrack, mouth_pose
    from viseme_editor.mouth.render import render_image
    from viseme_editor.visemes import BuildSettings, build_problem, load_viseme_set, target_times

    alignment = read_csv(ROOT / "resources/demo/demo_alignment.csv")
    vs = load_viseme_set()
    settings = BuildSettings(fps=args.fps)
    result = solver.solve(build_problem(alignment, vs, settings))
    track = MouthTrack.from_result(result, alignment.phones)
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="mouth_demo_"))
    w, h = (int(v) for v in args.size.split("x"))
    paths = export_png_sequence(track, out, size=(w, h), show_label=True)
    print(f"{len(paths)} frames at {args.fps:g} fps in {out} (solve: {result.status})")
    times = target_times(alignment, settings)
    picks: dict[str, Path] = {}
    wanted = {"M": "bilabial_m", "B": "bilabial_b", "AO1": "rounded_ao", "AA1": "open_aa", "IY0": "spread_iy"}
    for phone, t in zip(alignment.phones, times):
        k = int(round(t * args.fps))
        print(f"  {phone.label:4s} target {t:.3f} s -> frame {k:5d}  "
              + " ".join(f"{n}={v:.2f}" for n, v in track.values_at(k / args.fps).items()
                         if n in ("jaw_open", "lip_aperture", "lip_protrusion", "lower_lip_tuck")))
        if phone.label in ("M", "B", "P"):
            # a bilabial: the frame inside the phone where the lips are most closed
            import math

            ks = range(math.ceil(phone.start * args.fps), math.floor(phone.end * args.fps) + 1) or [k]
            k = min(ks, key=lambda j: track.values_at(j / args.fps)["lip_aperture"])
        if phone.label in wanted and (wanted[phone.label] not in picks or phone.label == "M"):
            picks[wanted[phone.label]] = paths[min(k, len(paths) - 1)]
    if args.screenshots:
        dest = ROOT / "resources/screenshots"
        dest.mkdir(parents=True, exist_ok=True)
        for name, src in picks.items():
            shutil.copyfile(src, dest / f"mouth_{name}.png")
            print(f"  {dest / f'mouth_{name}.png'} <- {src.name}")
        for v in ("F", "UW"):
            img = render_image(mouth_pose(dict(vs.visemes[v].mean)), w, h, f"{v} (viseme mean)")
            img.save(str(dest / f"mouth_mean_{v.lower()}.png"))
            print(f"  {dest / f'mouth_mean_{v.lower()}.png'} <- {v} mean pose")
    return 0


if __name__ == "__main__":
    sys.exit(main())
