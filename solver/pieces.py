"""Long clips in overlapping pieces: memory and time linear in the clip's length.

Every constraint row touches at most three consecutive frames, so pinning two consecutive frames
splits the problem exactly: given the true values at frames c, c+1, the rest of the clip is the
solution of its own problem with those frames pinned. The pieces are solved in sequence; piece i
covers frames lo_i .. hi_i, where lo_i, lo_i + 1 are pinned to the previous piece's values (they
are the previous cut c) and hi_i lies a lookahead beyond the next cut: past the cut the piece's end is
free, and the influence of that free end decays quickly through the targets and the acceleration
bound (measured in tests/benchmarks/long_clip_bench.py), so at the cut the piece agrees with the
whole-clip solution. The joined trajectory takes each piece up to its cut and the next one from there:
the two agree exactly at the pinned frames, so every row across a join is a row one of the pieces
kept. Cuts sit at quiet points: the frame farthest from any target near the nominal piece end.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .assemble import Stacked
from .driver import row_keys, unscale
from .ipm import IpmOutcome
from .problem import Problem
from .result import CANCELLED, OPTIMAL

# A problem of more frames than this is solved in pieces (measured: above it the whole-clip solve
# costs ~2.8 KB per frame x parameter and, on 20-minute clips, sometimes no longer converges).
PIECE_THRESHOLD = 18_000
# Frames each piece keeps (before the lookahead); a cut lands up to a tenth of it earlier, at a quiet point.
PIECE_FRAMES = 3_600
# The free end of a piece lies this far beyond its cut: at least this many seconds and distinct target
# times. Measured (tests/benchmarks/long_clip_bench.py): the deviation at targets from the whole-clip
# solve reached the solver's own accuracy (~1e-6 of the range, as far as the whole-clip solve is from
# a tight reference) from 20-40 targets on, under tight acceleration limits too (10 targets: 2e-3).
LOOKAHEAD_SECONDS = 3.0
LOOKAHEAD_TARGETS = 40

SolveRange = Callable[[int, int, dict], tuple[Stacked, IpmOutcome]]


@dataclass
class PiecesOutcome:
    """The joined trajectory (frames x params) and what the pieces did: the worst status, iterations
    summed, the largest residual, the duals of the rows each piece kept (for warm starts)."""

    trajectory: np.ndarray
    outcome: IpmOutcome
    duals: tuple[np.ndarray, np.ndarray, np.ndarray]
    cuts: tuple[int, ...]


def needs_pieces(problem: Problem, threshold: int | None) -> bool:
    limit = PIECE_THRESHOLD if threshold is None else threshold
    return problem.n_frames > limit


def target_times(problem: Problem, params: list[int]) -> np.ndarray:
    """Distinct target times of the parameters (each instant once), sorted."""
    parts = [np.fromiter((t.time for t in problem.parameters[p].targets), float) for p in params]
    return np.unique(np.round(np.concatenate(parts + [np.zeros(0)]), 9))


def quiet_cut(times: np.ndarray, fps: float, first: int, last: int) -> int:
    """The frame in first..last farthest from any target time (the middle of the widest gap)."""
    if len(times) == 0:
        return last
    frames = np.arange(first, last + 1)
    t = frames / fps
    pos = np.searchsorted(times, t)
    before = np.where(pos > 0, t - times[np.maximum(pos - 1, 0)], np.inf)
    after = np.where(pos < len(times), times[np.minimum(pos, len(times) - 1)] - t, np.inf)
    distance = np.minimum(before, after)
    return int(frames[np.argmax(distance)])


def lookahead_end(times: np.ndarray, fps: float, cut: int, n_frames: int, seconds: float, targets: int) -> int:
    """Last frame of a piece whose cut is `cut`: `seconds` and `targets` distinct target times beyond it,
    however far that is. With fewer targets left the piece runs to the clip's end: across a stretch
    without targets nothing damps a free end (the curve would drift on at its last velocity)."""
    t_cut = cut / fps
    later = times[times > t_cut]
    if len(later) < targets:
        return n_frames - 1
    t_end = max(t_cut + seconds, later[targets - 1])
    return min(n_frames - 1, int(np.ceil(t_end * fps)) + 2)


def plan_cuts(problem: Problem, params: list[int], piece_frames: int, lookahead_seconds: float,
              lookahead_targets: int) -> list[tuple[int, int, int | None]]:
    """(first frame, last frame, cut) of every piece; the last piece has no cut (it runs to the end)."""
    n, fps = problem.n_frames, problem.fps
    times = target_times(problem, params)
    plan, lo = [], 0
    while True:
        nominal = lo + piece_frames
        if nominal >= n - 1:
            plan.append((lo, n - 1, None))
            return plan
        cut = quiet_cut(times, fps, max(lo + 4, nominal - piece_frames // 10), nominal)
        hi = lookahead_end(times, fps, cut, n, lookahead_seconds, lookahead_targets)
        if hi >= n - 3 or cut >= n - 6:
            plan.append((lo, n - 1, None))
            return plan
        plan.append((lo, hi, cut))
        lo = cut


_STATUS_ORDER = (OPTIMAL, "inaccurate", "max_iterations", CANCELLED)


def solve_pieces(problem: Problem, params: list[int], solve_range: SolveRange, *, piece_frames: int = PIECE_FRAMES,
                 lookahead_seconds: float | None = None, lookahead_targets: int | None = None) -> PiecesOutcome:
    """Solve frames of `params` piece by piece; solve_range(lo, hi, pins) solves one piece (frames lo..hi,
    pins mapping (parameter, frame) to a value) and returns its stacked system and outcome.
    The lookahead defaults to the module's LOOKAHEAD_SECONDS / LOOKAHEAD_TARGETS."""
    seconds = LOOKAHEAD_SECONDS if lookahead_seconds is None else lookahead_seconds
    targets = LOOKAHEAD_TARGETS if lookahead_targets is None else lookahead_targets
    plan = plan_cuts(problem, params, piece_frames, seconds, targets)
    trajectory = np.empty((problem.n_frames, len(params)))
    keys, z_l, z_u = [], [], []
    status, iterations, residual, messages = OPTIMAL, 0, 0.0, []
    pins: dict[tuple[int, int], float] = {}
    done = 0  # frames 0..done-1 of the trajectory are final
    for lo, hi, cut in plan:
        st, outcome = solve_range(lo, hi, pins)
        iterations += outcome.iterations
        keep_hi = hi if cut is None else cut + 1  # the last frame this piece contributes
        if outcome.status == CANCELLED:
            trajectory[done:] = trajectory[done - 1] if done else unscale(st, outcome.state.x)[0]
            status, messages = CANCELLED, ["cancelled"]
            break
        x = unscale(st, outcome.state.x)
        trajectory[done:keep_hi + 1] = x[done - lo:keep_hi + 1 - lo]
        done = keep_hi + 1
        residual = max(residual, outcome.residual if np.isfinite(outcome.residual) else np.inf)
        if _STATUS_ORDER.index(_known(outcome.status)) > _STATUS_ORDER.index(_known(status)):
            status = outcome.status
        if outcome.status != OPTIMAL:
            messages.append(f"frames {lo}-{hi}: {outcome.message}")
        _keep_duals(st, outcome, lo, cut, keys, z_l, z_u)
        if cut is not None:
            pins = {(pi, f): float(trajectory[f, col]) for col, pi in enumerate(params) for f in (cut, cut + 1)}
    cuts = tuple(c for _, _, c in plan if c is not None)
    summary = f"solved in {len(plan)} pieces joined at frames {', '.join(map(str, cuts)) or '-'}"
    message = "; ".join([summary] + messages) if messages else f"converged; {summary}"
    merged = IpmOutcome(state=None, status=status, iterations=iterations, residual=residual, message=message)
    duals = tuple(np.concatenate(p) if p else np.zeros(0, dt) for p, dt in ((keys, np.int64), (z_l, float), (z_u, float)))
    return PiecesOutcome(trajectory=trajectory, outcome=merged, duals=duals, cuts=cuts)


def _known(status: str) -> str:
    return status if status in _STATUS_ORDER else "inaccurate"


def _keep_duals(st: Stacked, outcome: IpmOutcome, lo: int, cut: int | None, keys: list, z_l: list,
                z_u: list) -> None:
    """The duals of the rows that start in lo..cut-1 (the next piece owns those from its cut on)."""
    first_frame = st.idx0 - st.param_row * st.n + st.frame_lo
    own = first_frame >= lo if cut is None else (first_frame >= lo) & (first_frame < cut)
    keys.append(row_keys(st)[own])
    z_l.append(outcome.state.z_lower[own])
    z_u.append(outcome.state.z_upper[own])
