"""Fuzz the solver: random valid problems, cold, warm and window solves; status counts and the worst
break of a hard limit (acceleration / velocity as a multiple of the limit, value limits in units of the
parameter's range of targets).

    PYTHONPATH=$PWD python tests/benchmarks/solver_fuzz.py [--count 500] [--family realistic|adversarial|both]
"""

from __future__ import annotations

import argparse
import collections
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fuzz_problems import adversarial_problem, hard_limit_breaks, realistic_problem  # noqa: E402
from problem_factory import move_target  # noqa: E402

import solver  # noqa: E402
from solver.evaluate import hard_violation  # noqa: E402

FAMILIES = {"realistic": realistic_problem, "adversarial": adversarial_problem}


def _moved(problem: solver.Problem, rng: np.random.Generator) -> tuple[solver.Problem, float, float]:
    """The problem with one viseme moved by up to 60 ms in every parameter that has it (a drag)."""
    counts = [len(p.targets) for p in problem.parameters]
    j = int(np.argmax(counts))
    i = int(rng.integers(0, counts[j]))
    t = problem.parameters[j].targets[i].time
    dt = float(rng.uniform(-0.06, 0.06))
    return move_target(problem, j, i, dt), min(t, t + dt), max(t, t + dt)


def fuzz(family: str, count: int, verbose: bool = False) -> dict:
    make = FAMILIES[family]
    statuses = {mode: collections.Counter() for mode in ("cold", "warm", "window")}
    worst = {mode: {"accel": (0.0, -1), "velocity": (0.0, -1), "value": (0.0, -1), "scaled": (0.0, -1)}
             for mode in statuses}
    gaps = {mode: [] for mode in statuses}
    t0 = time.perf_counter()
    for seed in range(count):
        problem = make(seed)
        rng = np.random.default_rng(seed)
        cold = solver.solve(problem)
        moved, lo, hi = _moved(problem, rng)
        runs = {"cold": (problem, cold)}
        runs["warm"] = (moved, solver.solve(moved, warm_start=cold))
        runs["window"] = (moved, solver.solve_window(moved, cold, lo, hi))
        for mode, (prob, res) in runs.items():
            statuses[mode][res.status] += 1
            breaks = hard_limit_breaks(prob, res.trajectory)
            breaks["scaled"] = hard_violation(prob, list(range(len(prob.parameters))), res.trajectory)
            for key, value in breaks.items():
                if value > worst[mode][key][0]:
                    worst[mode][key] = (value, seed)
            if res.status not in ("optimal", "relaxed", "cancelled"):
                gaps[mode].append(res.residual)
                if verbose:
                    print(f"  {family} seed {seed} {mode}: {res.status} ({res.message}) "
                          f"{prob.n_frames} frames x {len(prob.parameters)}", flush=True)
    return {"statuses": statuses, "worst": worst, "gaps": gaps, "seconds": time.perf_counter() - t0}


def report(family: str, out: dict) -> None:
    print(f"\n{family}: {sum(out['statuses']['cold'].values())} problems in {out['seconds']:.0f} s")
    for mode, counts in out["statuses"].items():
        w = out["worst"][mode]
        cells = "  ".join(f"{k} {v[0]:.2g} (seed {v[1]})" for k, v in w.items())
        gap = f"  residual of the others <= {max(out['gaps'][mode]):.1e}" if out["gaps"][mode] else ""
        print(f"  {mode:6s} {dict(sorted(counts.items()))}")
        print(f"         worst hard-limit break: {cells}{gap}")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=500)
    ap.add_argument("--family", choices=[*FAMILIES, "both"], default="both")
    ap.add_argument("--verbose", action="store_true", help="name every problem that ends otherwise")
    args = ap.parse_args(argv)
    for family in (FAMILIES if args.family == "both" else [args.family]):
        report(family, fuzz(family, args.count, args.verbose))


if __name__ == "__main__":
    main()
