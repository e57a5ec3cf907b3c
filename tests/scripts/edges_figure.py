"""Before/after figure of speech at the edges: one utterance's curves from two versions of the code.

    .venv/bin/python tests/scripts/edges_figure.py BEFORE_ROOT [--out resources/figures/edges.png]

BEFORE_ROOT is a checkout of the older version (e.g. `git archive <commit> | tar -x -C /tmp/before`,
with its viseme_editor/resources linked to its resources). The utterance is espeak-ng (en-us, 175
wpm) reading "Five wives viewed the vivid violet vase." cut tight at the start (the F begins in the
first frames, as clips are cut) with 0.6 s of silence after it, forced-aligned by pocketsphinx with
default settings; each version solves it in its own process. A script, not a test.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
TEXT = "Five wives viewed the vivid violet vase."
SHOWN = ("jaw_open", "lip_aperture", "lip_width", "lip_protrusion", "lower_lip_tuck")

SOLVE = r"""
import json, sys
import numpy as np
from viseme_editor import pipeline
run = pipeline.run(sys.argv[1], text=sys.argv[2])
r = run.result
json.dump({"times": r.times.tolist(), "names": list(r.parameter_names), "curves": r.trajectory.T.tolist(),
           "status": run.status, "missed": [m.describe() for m in run.missed],
           "track": [[e.start, e.end, e.time, e.phoneme, e.viseme] for e in run.track]}, sys.stdout)
"""


def solve_with(root: Path, wav: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(root), PYTHONDONTWRITEBYTECODE="1")
    out = subprocess.run([sys.executable, "-c", SOLVE, str(wav), TEXT], env=env, capture_output=True, text=True,
                         check=True, cwd=root)
    return json.loads(out.stdout)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("before", type=Path)
    ap.add_argument("--out", type=Path, default=ROOT / "resources" / "figures" / "edges.png")
    args = ap.parse_args()
    sys.path.insert(0, str(ROOT))
    import soundfile as sf

    from viseme_editor.phonetics import espeak

    s = espeak.synthesize(TEXT, voice="en-us", rate_wpm=175)
    with tempfile.TemporaryDirectory() as tmp:
        wav = Path(tmp) / "five.wav"
        sf.write(wav, np.concatenate([s.samples, np.zeros(int(0.6 * s.sample_rate), np.float32)]), s.sample_rate,
                 subtype="PCM_16")
        runs = {"before": solve_with(args.before.resolve(), wav), "after": solve_with(ROOT, wav)}

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(12, 7.5), sharex=True)
    for ax, (label, run) in zip(axes, runs.items()):
        t = np.asarray(run["times"])
        for name in SHOWN:
            ax.plot(t, run["curves"][run["names"].index(name)], label=name, lw=1.6)
        for start, end, time, phoneme, viseme in run["track"]:
            if viseme == "sil":
                ax.axvspan(start, end, color="0.92", zorder=0)
            else:
                ax.text(time, 1.07, phoneme.rstrip("012"), ha="center", fontsize=7)
        ax.axhline(0, color="0.6", lw=0.6)
        ax.axhline(1, color="0.6", lw=0.6)
        ax.set_ylim(-0.05, 1.15)
        missed = "; ".join(run["missed"][:3]) or "nothing missed"
        ax.set_title(f"{label}: {run['status']} ({missed}); {len(t)} frames", fontsize=9, loc="left")
        ax.set_ylabel("value")
    axes[0].legend(ncol=5, fontsize=8, loc="lower left", bbox_to_anchor=(0, 1.1))
    axes[-1].set_xlabel("time (s); grey = silence")
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(args.out)


if __name__ == "__main__":
    main()
