"""Benchmark: long clips solved in pieces (solver/pieces.py), time and memory per minute of clip.

    .venv/bin/python tests/benchmarks/long_clip_bench.py [--quick] [--decay]

Problems: 60 fps x 10 parameters, tests/problem_factory.random_problem (a viseme every ~100 ms,
acceleration limits "mixed": from active to loose per parameter, feasible by construction) with
pauses cut into the speech: every 5-15 s a 0.5-2.5 s pause whose targets are replaced by one rest
target (the parameter's rest value, weight 1, no range). Every size is solved in a fresh subprocess,
which reports its wall time (time.perf_counter around solve()) and its peak RSS (getrusage
ru_maxrss, the problem included; "base" is the peak before the solve). For 5 minutes the whole clip
is also solved in one piece (piece_threshold above its length), and the max deviation at targets of
positive weight from that solve is reported.

--decay: how fast a piece's free end stops mattering: 3-minute problems x 3 parameters in pieces of
1800 frames, the lookahead cut to N distinct target times, against the whole-clip solve.
"""

from __future__ import annotations

import argparse
import json
import re
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE.parent.parent))

import reference_qp as ref  # noqa: E402
from problem_factory import random_problem  # noqa: E402

import solver  # noqa: E402
from solver import Parameter, Problem, Target  # noqa: E402

FPS = 60.0
N_PARAMS = 10
MINUTES = (5, 20, 60)


def long_problem(minutes: float, *, seed: int = 0, n_params: int = N_PARAMS, fps: float = FPS,
                 limit: str = "mixed") -> Problem:
    """Speech with pauses: random_problem's visemes, every 5-15 s a pause held at the rest pose."""
    n_frames = int(round(minutes * 60 * fps)) + 1
    base = random_problem(seed, n_frames=n_frames, n_params=n_params, fps=fps, limit=limit)
    rng = np.random.default_rng(seed + 1)
    pauses, t = [], 0.5
    while True:
        t += rng.uniform(5.0, 15.0)
        length = rng.uniform(0.5, 2.5)
        if t + length > base.duration - 0.5:
            break
        pauses.append((t, t + length))
        t += length
    starts = np.array([a for a, _ in pauses])
    ends = np.array([b for _, b in pauses])
    params = []
    for par in base.parameters:
        rest = par.rest_start
        times = np.array([tg.time for tg in par.targets])
        slot = np.searchsorted(starts, times, side="right") - 1
        in_pause = (slot >= 0) & (times < ends[np.maximum(slot, 0)])
        kept = [tg for tg, p in zip(par.targets, in_pause) if not p]
        rests = [Target(time=float(0.5 * (a + b)), mean=rest, weight=1.0, sigma=None, label="rest") for a, b in pauses]
        targets = tuple(sorted(kept + rests, key=lambda tg: tg.time))
        params.append(Parameter(**{**{k: getattr(par, k) for k in Parameter.__dataclass_fields__}, "targets": targets}))
    return Problem(fps=base.fps, n_frames=base.n_frames, parameters=tuple(params))


def child(minutes: float, whole: bool) -> None:
    """Solve one problem in this process and print what it cost as JSON."""
    problem = long_problem(minutes)
    base_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    t0 = time.perf_counter()
    result = solver.solve(problem, piece_threshold=10 ** 9 if whole else None)
    wall = time.perf_counter() - t0
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    found = re.search(r"solved in (\d+) pieces", result.message)
    values = [v.tolist() for v in ref.target_values(problem, result.trajectory)]
    print(json.dumps({"wall": wall, "peak_mb": peak_mb, "base_mb": base_mb, "status": result.status,
                      "iterations": result.iterations, "pieces": int(found.group(1)) if found else 1,
                      "frames": problem.n_frames, "values": values}))


def run_child(minutes: float, whole: bool = False) -> dict:
    out = subprocess.run([sys.executable, __file__, "--child", str(minutes)] + (["--whole"] if whole else []),
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def deviation(a: dict, b: dict) -> float:
    """Max |S(t_i) - S'(t_i)| over the targets of positive weight (the values are of those only)."""
    return max((float(np.max(np.abs(np.subtract(va, vb)))) if len(va) else 0.0)
               for va, vb in zip(a["values"], b["values"]))


def size_table(minutes: tuple[float, ...]) -> None:
    print(f"{'clip':>8} {'frames':>7} {'status':>8} {'pieces':>6} {'iters':>6} {'wall s':>7} {'ms/min':>7} "
          f"{'peak MB':>8} {'base MB':>8} {'MB/min':>7} {'dev vs whole':>12}")
    for m in minutes:
        r = run_child(m)
        dev = "-"
        if m == minutes[0]:
            whole = run_child(m, whole=True)
            dev = f"{deviation(r, whole):.1e}"
            print(f"{'(whole)':>8} {whole['frames']:>7} {whole['status']:>8} {1:>6} {whole['iterations']:>6} "
                  f"{whole['wall']:>7.2f} {1000 * whole['wall'] / m:>7.0f} {whole['peak_mb']:>8.0f} "
                  f"{whole['base_mb']:>8.0f} {(whole['peak_mb'] - whole['base_mb']) / m:>7.1f} {'-':>12}")
        print(f"{str(m) + ' min':>8} {r['frames']:>7} {r['status']:>8} {r['pieces']:>6} {r['iterations']:>6} "
              f"{r['wall']:>7.2f} {1000 * r['wall'] / m:>7.0f} {r['peak_mb']:>8.0f} {r['base_mb']:>8.0f} "
              f"{(r['peak_mb'] - r['base_mb']) / m:>7.1f} {dev:>12}", flush=True)


def decay_table() -> None:
    from solver import pieces

    counts = (3, 5, 10, 20, 40)
    print(f"{'limits':>8} " + " ".join(f"{n:>9}" for n in counts) + "   (max deviation at targets, lookahead N targets)")
    for limit in ("tight", "active", "mixed"):
        problem = random_problem(3, n_frames=10800, n_params=3, limit=limit)
        whole = ref.target_values(problem, solver.solve(problem, piece_threshold=10 ** 9).trajectory)
        row = []
        for n in counts:
            saved = pieces.LOOKAHEAD_SECONDS, pieces.LOOKAHEAD_TARGETS
            pieces.LOOKAHEAD_SECONDS, pieces.LOOKAHEAD_TARGETS = 0.0, n
            try:
                joined = solver.solve(problem, piece_threshold=100, piece_frames=1800)
            finally:
                pieces.LOOKAHEAD_SECONDS, pieces.LOOKAHEAD_TARGETS = saved
            got = ref.target_values(problem, joined.trajectory)
            row.append(max(float(np.max(np.abs(a - b))) for a, b in zip(got, whole)))
        print(f"{limit:>8} " + " ".join(f"{d:>9.1e}" for d in row), flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="5 and 20 minutes only")
    ap.add_argument("--decay", action="store_true", help="also the lookahead decay table")
    ap.add_argument("--child", type=float, help=argparse.SUPPRESS)
    ap.add_argument("--whole", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child is not None:
        child(args.child, args.whole)
        return
    size_table(MINUTES[:2] if args.quick else MINUTES)
    if args.decay:
        decay_table()


if __name__ == "__main__":
    main()
