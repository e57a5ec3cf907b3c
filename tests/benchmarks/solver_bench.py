"""Benchmark: solver.solve against PIQP, Clarabel and OSQP on the same random problems.

    .venv/bin/python tests/benchmarks/solver_bench.py [--quick]

Problems (tests/problem_factory.py): a viseme every ~100 ms (jittered), random means, sigmas and
weights, rest poses at both ends, acceleration limits per parameter log-uniform from active (0.2x
what a spline through the targets needs) to loose (10x). Sizes 600, 3600, 7200 frames (10, 60,
120 s at 60 fps) x 1 and 12 parameters.

Timing: time.perf_counter, median over repetitions, the solvers interleaved in every repetition (in
a rotating order) so that machine noise hits all alike. For OUR solver the whole `solve(problem)`
call is timed, setup (assembly, scaling) included. For the PEERS only the solve call is timed: the
sparse matrices are built and the solver object is set up (OSQP/PIQP/Clarabel `setup`, which for
OSQP includes the KKT factorisation) before the clock starts, a fresh object per repetition so none
warm-starts from the previous repetition. Peers run at their default tolerances.

Accuracy: the max deviation |S(t_i) - S_ref(t_i)| over targets of positive weight (values are in
0..1 units), against a tight Clarabel reference refined by an active-set polish (tests/reference_qp.py;
PIQP at tight settings if Clarabel does not converge); 'ref check' is a tight, polished PIQP solve's
deviation from that reference.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE.parent.parent))

import reference_qp as ref  # noqa: E402
from problem_factory import move_target, random_problem  # noqa: E402

import solver  # noqa: E402

FPS = 60.0
SIZES = [(600, 1), (600, 12), (3600, 1), (3600, 12), (7200, 1), (7200, 12)]
PEERS = ("piqp", "clarabel", "osqp")
PEER_DEFAULTS = {"piqp": {}, "clarabel": {}, "osqp": {}}  # their own defaults
# ours/PIQP at most this, per size (frames, parameters)
GOAL_RATIO = {(600, 12): 0.8, (3600, 12): 0.5, (7200, 12): 0.5, (600, 1): 2.0, (3600, 1): 1.0, (7200, 1): 1.0}
GOAL_WARM = 2.0
# one interior-point iteration at most this multiple of the bare iteration (12 parameters)
GOAL_ITERATION = 1.5


def machine() -> str:
    model = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import clarabel, osqp, piqp, scipy  # noqa: E401
    return (f"CPU: {model}; {os.cpu_count()} cores; Python {platform.python_version()}, numpy {np.__version__}, "
            f"scipy {scipy.__version__}, piqp {piqp.__version__}, clarabel {clarabel.__version__}, "
            f"osqp {osqp.__version__}")


def deviation(problem, traj, ref_values) -> float:
    mine = ref.target_values(problem, traj)
    return max((float(np.max(np.abs(a - b))) if a.size else 0.0) for a, b in zip(mine, ref_values))


def reference_values(problem, qp):
    """Target values of the tight Clarabel reference, and how far a tight PIQP solve is from them."""
    r = ref.solve_reference(problem, "clarabel", qp=qp, polished=True)
    check = ref.solve_reference(problem, "piqp", qp=qp, polished=True)
    name = "clarabel"
    if not r.ok or r.hard_violation_scaled > 1e-7:
        r, name = check, "piqp-tight"
    values = ref.target_values(problem, r.trajectory)
    return values, name, deviation(problem, check.trajectory, values)


def time_peer(name, qp):
    obj = ref.SETUP[name](qp, PEER_DEFAULTS[name])
    z, status, ok, dt, it = ref.run(qp, name, obj)
    return dt, z, ok


def fmt_ms(s):
    return f"{s * 1e3:.3g}" if s < 10 else f"{s * 1e3:.0f}"


def bench_size(n_frames, n_params, reps, seed):
    problem = random_problem(seed, n_frames=n_frames, n_params=n_params, fps=FPS, limit="mixed")
    qp = ref.build_qp(problem)  # excluded from the peers' timings
    ref_values, ref_name, ref_check = reference_values(problem, qp)
    solver.solve(problem)  # warm-up (imports, caches)
    times = {k: [] for k in ("ours",) + PEERS}
    dev = {}
    status = {}
    order = ["ours", *PEERS]
    for rep in range(reps):
        rot = order[rep % len(order):] + order[:rep % len(order)]
        for name in rot:
            if name == "ours":
                t0 = time.perf_counter()
                res = solver.solve(problem)
                times["ours"].append(time.perf_counter() - t0)
                dev["ours"] = deviation(problem, res.trajectory, ref_values)
                status["ours"] = f"{res.status}/{res.iterations} it"
            else:
                dt, z, ok = time_peer(name, qp)
                times[name].append(dt)
                traj = qp.trajectory(z) if np.all(np.isfinite(z)) else np.full((n_frames, n_params), np.nan)
                dev[name] = deviation(problem, traj, ref_values)
                status[name] = "ok" if ok else "not converged"
    med = {k: statistics.median(v) for k, v in times.items()}

    # edit: move the middle viseme by one frame in every parameter
    index = len(problem.parameters[0].targets) // 2
    edited = move_target(problem, None, index, 1.0 / FPS)
    t_old = problem.parameters[0].targets[index].time
    t_new = edited.parameters[0].targets[index].time
    first = solver.solve(problem)
    edit_times = {"cold": [], "warm": [], "window": []}
    edit_dev = {}
    for rep in range(reps):
        for name in (["cold", "warm", "window"][rep % 3:] + ["cold", "warm", "window"][:rep % 3]):
            t0 = time.perf_counter()
            if name == "cold":
                cold = solver.solve(edited)
            elif name == "warm":
                warm = solver.solve(edited, warm_start=first)
            else:
                win = solver.solve_window(edited, first, min(t_old, t_new), max(t_old, t_new))
            edit_times[name].append(time.perf_counter() - t0)
    # a drag goes on: the next one-frame move, warm from the warm result (what the editor does)
    edited2 = move_target(edited, None, index, 1.0 / FPS)
    chain_times = {"cold": [], "chained": []}
    for rep in range(reps):
        for name in (["cold", "chained"] if rep % 2 == 0 else ["chained", "cold"]):
            t0 = time.perf_counter()
            if name == "cold":
                cold2 = solver.solve(edited2)
            else:
                chained = solver.solve(edited2, warm_start=warm)
            chain_times[name].append(time.perf_counter() - t0)
    chain_dev = deviation(edited2, chained.trajectory, ref.target_values(edited2, cold2.trajectory))
    cold_values = ref.target_values(edited, cold.trajectory)
    edit_dev["warm"] = deviation(edited, warm.trajectory, cold_values)
    edit_dev["window"] = float(np.max(np.abs(win.trajectory - cold.trajectory)))
    edit_med = {k: statistics.median(v) for k, v in edit_times.items()}
    return dict(n_frames=n_frames, n_params=n_params, reps=reps, med=med, dev=dev, status=status, ref=ref_name,
                n_rows=qp.A.shape[0],
                ref_check=ref_check,
                edit=edit_med, edit_dev=edit_dev, edit_status=(cold.status, warm.status, win.status),
                chain={k: statistics.median(v) for k, v in chain_times.items()}, chain_dev=chain_dev,
                chain_iters=chained.iterations,
                iters=(cold.iterations, warm.iterations, win.iterations),
                iteration_ms=ipm_iteration_ms(problem))


def ipm_iteration_ms(problem, iterations: int = 12, reps: int = 5) -> float:
    """Median ms per interior-point iteration on the whole stacked system, from the cold start
    (assembly and start excluded; no split, so every iteration runs on all parameters)."""
    from solver.assemble import assemble
    from solver.driver import unconstrained_start
    from solver.ipm import Rows, feasible_start, initial_state, interior_point

    st = assemble(problem)
    rows = Rows(st)
    state = initial_state(st, rows, feasible_start(st, rows, unconstrained_start(st)))
    out = []
    for _ in range(reps):
        t0 = time.perf_counter()
        done = interior_point(st, state, tol=1e-9, max_iter=iterations)
        out.append((time.perf_counter() - t0) / max(done.iterations, 1))
    return statistics.median(out) * 1e3


def linear_algebra_floor(n_unknowns: int, n_rows: int, reps: int = 200) -> tuple[float, float, float]:
    """Median ms of dpbtrf and of dpbtrs on a pentadiagonal SPD matrix of n_unknowns, and of 60
    elementwise multiplies of n_rows doubles (the vector work of one iteration, at its cheapest)."""
    from scipy.linalg import lapack

    ab = np.zeros((3, n_unknowns))
    ab[0], ab[1], ab[2] = 6.0, -4.0, 1.0
    ab[0] += 1e-3
    factor, info = lapack.dpbtrf(ab, lower=1)
    assert info == 0
    rhs = np.ones((n_unknowns, 1))
    a, b = np.random.default_rng(0).random((2, n_rows))

    def med(fn, k=reps):
        out = []
        for _ in range(k):
            t0 = time.perf_counter()
            fn()
            out.append(time.perf_counter() - t0)
        return statistics.median(out) * 1e3

    def vector_ops():
        for _ in range(60):
            np.multiply(a, b)

    return (med(lambda: lapack.dpbtrf(ab, lower=1)), med(lambda: lapack.dpbtrs(factor, rhs, lower=1)),
            med(vector_ops, max(20, reps // 10)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repetitions (about a minute)")
    ap.add_argument("--seed", type=int, default=2024)
    args = ap.parse_args(argv)
    reps_for = {600: 3, 3600: 2, 7200: 1} if args.quick else {600: 21, 3600: 9, 7200: 5}
    print(f"# solver benchmark{' (--quick)' if args.quick else ''}\n")
    print(machine())
    print(f"\nProblems: a viseme every ~100 ms, random means/sigmas/weights, rest poses, acceleration limits "
          f"per parameter from active (0.2x) to loose (10x); fps {FPS:g}. Median of N interleaved repetitions.")
    print("Ours: the whole solve(problem) call, setup included. Peers: the solve call only (matrices built and "
          "solver set up beforehand, excluded), default tolerances. dev: max |S(t_i) - reference| at targets of "
          "positive weight (values in 0..1), reference = tight Clarabel + active-set polish; 'ref check' = the "
          "same for a tight, polished PIQP solve (how well the reference itself is determined).\n")
    rows = []
    t_start = time.perf_counter()
    for n_frames, n_params in SIZES:
        rows.append(bench_size(n_frames, n_params, reps_for[n_frames], args.seed + n_frames + n_params))
        print(f"  ... {n_frames} x {n_params} done ({time.perf_counter() - t_start:.0f} s)", file=sys.stderr)

    print("| size | N | ours ms | PIQP ms | Clarabel ms | OSQP ms | ours/PIQP | Clarabel/PIQP | OSQP/PIQP "
          "| ours ns/(frame*param) | dev ours | dev PIQP | dev Clarabel | dev OSQP | ref check | ours status |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    goals = []
    for r in rows:
        m, d = r["med"], r["dev"]
        label = f"{r['n_frames'] / FPS:g} s x {r['n_params']} ({r['n_frames']} x {r['n_params']})"
        ns = m["ours"] / (r["n_frames"] * r["n_params"]) * 1e9
        flag = lambda k: "" if r["status"][k] == "ok" else " (not converged)"  # noqa: E731
        print(f"| {label} | {r['reps']} | {fmt_ms(m['ours'])} | {fmt_ms(m['piqp'])} | {fmt_ms(m['clarabel'])} | "
              f"{fmt_ms(m['osqp'])} | {m['ours'] / m['piqp']:.2f} | {m['clarabel'] / m['piqp']:.2f} | "
              f"{m['osqp'] / m['piqp']:.2f} | {ns:.0f} | {d['ours']:.1e} | {d['piqp']:.1e}{flag('piqp')} | "
              f"{d['clarabel']:.1e}{flag('clarabel')} | {d['osqp']:.1e}{flag('osqp')} | {r['ref_check']:.1e} | "
              f"{r['status']['ours']} |")
        goal = GOAL_RATIO[(r["n_frames"], r["n_params"])]
        goals.append((f"ours/PIQP <= {goal:g} at {label}", m["ours"] / m["piqp"] <= goal,
                      f"{m['ours'] / m['piqp']:.2f}"))

    print("\nEdit: the middle viseme moved by one frame in every parameter. cold = solve(problem2); "
          "warm = solve(problem2, warm_start=result1); window = solve_window(problem2, result1, t_old, t_new) "
          "(all parameters).\n")
    print("| size | cold ms | warm ms | window ms | cold/warm | cold/window | iterations cold/warm/window "
          "| warm dev vs cold (at targets) | window max dev vs cold | status cold/warm/window |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        e = r["edit"]
        label = f"{r['n_frames'] / FPS:g} s x {r['n_params']}"
        print(f"| {label} | {fmt_ms(e['cold'])} | {fmt_ms(e['warm'])} | {fmt_ms(e['window'])} | "
              f"{e['cold'] / e['warm']:.2f} | {e['cold'] / e['window']:.1f} | {'/'.join(map(str, r['iters']))} | "
              f"{r['edit_dev']['warm']:.1e} | {r['edit_dev']['window']:.1e} | {'/'.join(r['edit_status'])} |")
        goals.append((f"warm >= 2x faster than cold at {label}", e["cold"] / e["warm"] >= GOAL_WARM,
                      f"{e['cold'] / e['warm']:.2f}x"))

    print("\nA drag goes on: the same viseme moved one more frame, solved warm from the warm result above "
          "(chained), against a cold solve of that problem:\n")
    print("| size | cold ms | chained warm ms | cold/chained | iterations | dev vs cold (at targets) |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        c = r["chain"]
        label = f"{r['n_frames'] / FPS:g} s x {r['n_params']}"
        print(f"| {label} | {fmt_ms(c['cold'])} | {fmt_ms(c['chained'])} | {c['cold'] / c['chained']:.2f} | "
              f"{r['chain_iters']} | {r['chain_dev']:.1e} |")

    print("\nCost per frame and parameter (ours, ns), to show linearity: "
          + ", ".join(f"{r['n_frames']}x{r['n_params']}: {r['med']['ours'] / (r['n_frames'] * r['n_params']) * 1e9:.0f}"
                      for r in rows))
    print("\nWhat numpy/scipy cannot go below: one interior-point iteration needs at least one banded Cholesky "
          "(LAPACK dpbtrf, bandwidth 2) and two solves (dpbtrs) of the stacked system, plus ~60 vector "
          "operations over its rows (timed here: a multiply of that length each). 'fit' = how many such bare "
          "iterations fit in a third of PIQP's time; our interior point needs 8-22, PIQP itself 10-20.\n")
    print("| size | dpbtrf ms | 2 x dpbtrs ms | 60 vector ops ms | bare iteration ms | PIQP / 3 ms | fit "
          "| our iteration ms | ours / bare |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        f_ms, s_ms, v_ms = linear_algebra_floor(r["n_frames"] * r["n_params"], r["n_rows"])
        bare = f_ms + 2 * s_ms + v_ms
        third = r["med"]["piqp"] * 1e3 / 3
        ratio = r["iteration_ms"] / bare
        label = f"{r['n_frames'] / FPS:g} s x {r['n_params']}"
        print(f"| {label} | {f_ms:.3f} | {2 * s_ms:.3f} | {v_ms:.3f} | "
              f"{bare:.3f} | {third:.3f} | {third / bare:.1f} | {r['iteration_ms']:.3f} | {ratio:.2f} |")
        if r["n_params"] == 12:
            goals.append((f"interior-point iteration <= {GOAL_ITERATION:g}x the bare one at {label}",
                          ratio <= GOAL_ITERATION, f"{ratio:.2f}x"))
    print("\n## Goals\n")
    for text, ok, value in goals:
        print(f"- [{'x' if ok else ' '}] {text}: {value} -> {'met' if ok else 'NOT met'}")
    print(f"\n(total benchmark time {time.perf_counter() - t_start:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
