"""Benchmark: big alignments through the command line's path, stage by stage, with peak memory.

    .venv/bin/python tests/benchmarks/scale_bench.py [--limit-mb 4096] [--cases tiny-10k ...]

Cases (files written to a temporary folder, default set, 30 fps x 10 parameters):

* tiny-10k / tiny-100k: CSV of 10k / 100k phones of 1-10 ms each (the limits conflict everywhere:
  tens of thousands of violations for missed_visemes);
* ordinary-10k / ordinary-100k: CSV of speech-like phones of 50-150 ms with a pause now and then;
* 1h-textgrid: a TextGrid of one hour of those phones (~36k intervals);
* day-csv: a one-line CSV spanning 24 h (one phone, 2.6 million frames);
* read-1M-csv: reading a CSV of a million 1-10 ms rows (the importers' limit), nothing more.

Each case runs in a fresh process: wall time per stage (read the file, make the document, the memory
check, build the problem, solve, find the missed visemes, write JSON, write CSV) and the process's
peak RSS (resource.getrusage(RUSAGE_CHILDREN).ru_maxrss in a parent whose only child it is), and
whether it was solved or refused with the memory message. VISEME_MAX_MEMORY_MB is set to --limit-mb so that the refusals
do not depend on what else the machine runs. Prints a markdown table. Not collected by pytest.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
LABELS = ["AA", "AE", "AH", "AO", "AW", "AY", "B", "CH", "D", "DH", "EH", "ER", "EY", "F", "G", "HH", "IH", "IY",
          "JH", "K", "L", "M", "N", "NG", "OW", "OY", "P", "R", "S", "SH", "T", "TH", "UH", "UW", "V", "W", "Y",
          "Z", "ZH"]
STAGES = ("read", "document", "memory", "build", "solve", "missed", "json", "csv")

CHILD = r"""
import json, sys, time
from viseme_editor import pipeline
from viseme_editor.core.track import alignment_from_track
from viseme_editor.pipeline.document import read_input, state_from_alignment
from viseme_editor.pipeline.memory import check_document_memory
from viseme_editor.pipeline.problem import build_document_problem
from viseme_editor.visemes import BuildSettings, load_viseme_set

path, read_only = sys.argv[1], sys.argv[2] == "read"
out = {"stages": {}, "outcome": ""}
def stage(name, fn):
    t = time.perf_counter()
    try:
        return fn()
    finally:
        out["stages"][name] = time.perf_counter() - t
try:
    vs, settings = load_viseme_set(), BuildSettings()
    alignment, _ = stage("read", lambda: read_input(path))
    out["phones"] = len(alignment.phones)
    if read_only:
        out["outcome"] = "read"
    else:
        state = stage("document", lambda: state_from_alignment(alignment, settings=settings, viseme_set=vs))
        stage("memory", lambda: check_document_memory(state, vs, None, settings, path))
        problem = stage("build", lambda: build_document_problem(state, vs, None, settings))
        out["frames"] = problem.n_frames
        result, _ = stage("solve", lambda: pipeline.solve_problem(problem))
        keys = alignment_from_track(state.track, state.label_set, state.words, None)
        track = pipeline.track_entries(keys, vs, problem)
        missed = stage("missed", lambda: pipeline.missed_visemes(problem, result, track))
        run = pipeline.PipelineResult(alignment=alignment, viseme_set=vs, settings=settings, problem=problem,
                                      result=result, track=track, state=state)
        stage("json", lambda: json.dumps(run.to_json(), separators=(",", ":")))
        stage("csv", run.to_csv)
        out["outcome"] = f"{result.status}, {len(missed)} missed"
except pipeline.SolveTooLarge as e:
    out["outcome"] = "refused: " + e.problem.split(":")[0] + f" ({e.need / 2**30:.1f} GB > {e.limit / 2**30:.1f} GB)"
    out["frames"] = e.n_frames
except pipeline.SolveFailed as e:
    out["outcome"] = f"solver: {e.status}"
print(json.dumps(out))
"""


def speech_like(n: int, lo: float, hi: float, *, seed: int = 1, pauses: bool = True,
                until: float | None = None) -> list[tuple[float, float, str]]:
    rnd = random.Random(seed)
    out, t = [], 0.1
    while (until is None and len(out) < n) or (until is not None and t < until):
        if pauses and rnd.random() < 0.03:
            t += rnd.uniform(0.15, 0.4)
        d = rnd.uniform(lo, hi)
        out.append((t, t + d, rnd.choice(LABELS)))
        t += d
    return out


def write_csv(path: Path, phones) -> Path:
    path.write_text("".join(f"{a:.4f},{b:.4f},{label}\n" for a, b, label in phones))
    return path


def write_textgrid(path: Path, phones) -> Path:
    end = phones[-1][1] + 0.2
    items, cursor = [], 0.0
    for a, b, label in phones:
        if a > cursor:
            items.append((cursor, a, ""))
        items.append((a, b, label))
        cursor = b
    items.append((cursor, end, ""))
    body = "".join(f'        intervals [{i}]:\n            xmin = {a:.4f}\n            xmax = {b:.4f}\n'
                   f'            text = "{label}"\n' for i, (a, b, label) in enumerate(items, 1))
    path.write_text(f'File type = "ooTextFile"\nObject class = "TextGrid"\n\nxmin = 0\nxmax = {end:.4f}\n'
                    f'tiers? <exists>\nsize = 1\nitem []:\n    item [1]:\n        class = "IntervalTier"\n'
                    f'        name = "phones"\n        xmin = 0\n        xmax = {end:.4f}\n'
                    f'        intervals: size = {len(items)}\n{body}')
    return path


CASES = {
    "tiny-10k": lambda d: write_csv(d / "tiny10k.csv", speech_like(10_000, 0.001, 0.010, pauses=False)),
    "tiny-100k": lambda d: write_csv(d / "tiny100k.csv", speech_like(100_000, 0.001, 0.010, pauses=False)),
    "ordinary-10k": lambda d: write_csv(d / "ordinary10k.csv", speech_like(10_000, 0.05, 0.15)),
    "ordinary-100k": lambda d: write_csv(d / "ordinary100k.csv", speech_like(100_000, 0.05, 0.15)),
    "1h-textgrid": lambda d: write_textgrid(d / "hour.TextGrid", speech_like(0, 0.05, 0.15, until=3600.0)),
    "day-csv": lambda d: write_csv(d / "day.csv", [(0.0, 86399.0, "AA")]),
    "read-1M-csv": lambda d: write_csv(d / "million.csv", speech_like(1_000_000, 0.001, 0.010, pauses=False)),
}


def run_case(path: Path, read_only: bool, limit_mb: float) -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT), VISEME_MAX_MEMORY_MB=f"{limit_mb:g}")
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(path), "read" if read_only else "all"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    stdout, stderr = proc.communicate()
    if proc.returncode != 0:
        raise RuntimeError(f"{path.name}: exit {proc.returncode}: {stderr.strip()[-500:]}")
    return json.loads(stdout.strip().splitlines()[-1])


def peak_rss_of(path: Path, read_only: bool, limit_mb: float) -> tuple[dict, float]:
    """run_case in a process of its own whose RUSAGE_CHILDREN is this one child's peak RSS."""
    code = ("import json, resource, sys; sys.path.insert(0, sys.argv[1]); "
            "from scale_bench import run_case; from pathlib import Path; "
            "out = run_case(Path(sys.argv[2]), sys.argv[3] == 'read', float(sys.argv[4])); "
            "out['rss_mb'] = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024; print(json.dumps(out))")
    done = subprocess.run([sys.executable, "-c", code, str(Path(__file__).parent), str(path),
                           "read" if read_only else "all", str(limit_mb)], capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(done.stderr.strip()[-800:])
    out = json.loads(done.stdout.strip().splitlines()[-1])
    return out, out["rss_mb"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--limit-mb", type=float, default=4096, help="VISEME_MAX_MEMORY_MB for the solves")
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    args = ap.parse_args()
    print(f"VISEME_MAX_MEMORY_MB={args.limit_mb:g}; wall seconds per stage; peak RSS of the case's process\n")
    print("| case | phones | frames | " + " | ".join(STAGES) + " | peak RSS | outcome |")
    print("|---" * (len(STAGES) + 5) + "|")
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.cases:
            path = CASES[name](Path(tmp))
            out, rss = peak_rss_of(path, name.startswith("read-"), args.limit_mb)
            cells = [f"{out['stages'][s]:.2f}" if s in out["stages"] else "-" for s in STAGES]
            print(f"| {name} | {out.get('phones', '-')} | {out.get('frames', '-')} | " + " | ".join(cells)
                  + f" | {rss:.0f} MB | {out['outcome']} |", flush=True)
            path.unlink()


if __name__ == "__main__":
    main()
