"""How much memory a solve takes, and the refusal of a solve that would not fit.

A 24 h clip at 30 fps is 2.6 million frames: its solve would need ~70 GB and end in a MemoryError or
the OOM killer. So the pipeline (``viseme-solve``) and the editor's solve engine estimate the solve
before building it and refuse, with one line naming the limit and the way around it, when the
estimate is over the limit: a fraction of the memory the machine has available, or
VISEME_MAX_MEMORY_MB.

The estimate is ``estimate_solve_memory`` alone: when the solver's memory changes, update that one
function. Clips longer than the solver's piece threshold are solved in overlapping pieces, so their
memory is one piece's plus a small amount per frame: an hour at 30 fps fits in a few hundred MB.
"""

from __future__ import annotations

import math
import os
from typing import Any

from viseme_editor.core.errors import InputError

MEMORY_LIMIT_ENV = "VISEME_MAX_MEMORY_MB"
# Solve at most this fraction of the memory available when the solve starts (the rest for the
# editor, the output and everything else running).
AVAILABLE_FRACTION = 0.5
# Without a way to read the available memory (not Linux): this many MB.
FALLBACK_LIMIT_MB = 4096
# Peak memory of solver.solve per frame x parameter. Measured on a 60 s x 10 parameter problem (1807
# frames, 590 phones, default set and settings): peak RSS grew by 2.58-2.62 KB per frame x parameter
# (resource.getrusage), tracemalloc's peak was 2.43 KB; 240 s and 600 s gave 2.47 and 2.45 KB.
SOLVER_BYTES_PER_FRAME_PARAMETER = 2600
# Clips solved in pieces: what stays for the whole clip per frame x parameter. Measured on 20 and 60
# minutes at 60 fps x 10 (tests/benchmarks/long_clip_bench.py): ~80-100 B above the process's base;
# twice that here for the margin.
WHOLE_CLIP_BYTES_PER_FRAME_PARAMETER = 200
# A piece's lookahead beyond its cut is at least 3 s and 40 distinct target times: 10 s covers both
# at a viseme every 0.25 s.
PIECE_MARGIN_SECONDS = 10.0


class SolveTooLarge(InputError):
    """A solve whose memory estimate is over the limit: refused before anything big is allocated."""

    def __init__(self, source: str | None, n_frames: int, n_parameters: int, fps: float, need: int,
                 limit: int, limit_from: str) -> None:
        self.n_frames, self.n_parameters, self.need, self.limit = n_frames, n_parameters, need, limit
        seconds = (n_frames - 1) / fps
        problem = (f"the clip is too long to solve at once: {_duration(seconds)} at {fps:g} fps is {n_frames} "
                   f"frames x {n_parameters} parameters, about {_size(need)} of memory, over the limit of "
                   f"{_size(limit)} ({limit_from}); use a lower frame rate (--fps) or split the clip into "
                   "shorter pieces")
        super().__init__(source, problem)
        if source is None:  # the editor's document: no file to name
            Exception.__init__(self, problem)


def estimate_solve_memory(n_frames: int, n_parameters: int, fps: float = 60.0) -> int:
    """Bytes the solve of n_frames x n_parameters needs at its peak.

    Up to solver.pieces.PIECE_THRESHOLD frames the solver holds the whole clip at once (its banded
    system over every frame): SOLVER_BYTES_PER_FRAME_PARAMETER each. A longer clip is solved in
    overlapping pieces: one piece's system (PIECE_FRAMES plus the lookahead beyond its cut, taken
    as PIECE_MARGIN_SECONDS) and the whole-clip arrays (trajectory, result, targets' arrays),
    WHOLE_CLIP_BYTES_PER_FRAME_PARAMETER each."""
    from solver.pieces import PIECE_FRAMES, PIECE_THRESHOLD

    n_frames, n_parameters = int(n_frames), int(n_parameters)
    if n_frames <= PIECE_THRESHOLD:
        return n_frames * n_parameters * SOLVER_BYTES_PER_FRAME_PARAMETER
    piece = min(n_frames, PIECE_FRAMES + int(math.ceil(PIECE_MARGIN_SECONDS * fps)))
    return (piece * n_parameters * SOLVER_BYTES_PER_FRAME_PARAMETER
            + n_frames * n_parameters * WHOLE_CLIP_BYTES_PER_FRAME_PARAMETER)


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation (Linux's MemAvailable, else free pages); None
    when the system does not say."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return None


def memory_limit() -> tuple[int, str]:
    """(bytes a solve may use, where that limit comes from, for the message)."""
    raw = os.environ.get(MEMORY_LIMIT_ENV, "").strip()
    if raw:
        try:
            mb = float(raw)
        except ValueError:
            mb = math.nan
        if not (math.isfinite(mb) and mb > 0):
            raise InputError(MEMORY_LIMIT_ENV, f"expected a number of megabytes > 0, got {raw!r}")
        return int(mb * 1024 * 1024), f"{MEMORY_LIMIT_ENV}={raw}"
    available = available_memory()
    if available is None:
        return FALLBACK_LIMIT_MB * 1024 * 1024, f"a default; set {MEMORY_LIMIT_ENV} to change it"
    return (int(available * AVAILABLE_FRACTION),
            f"{AVAILABLE_FRACTION:.0%} of the {_size(available)} available; set {MEMORY_LIMIT_ENV} to change it")


def check_solve_memory(n_frames: int, n_parameters: int, fps: float, source: str | None = None) -> None:
    """SolveTooLarge when the solve of n_frames x n_parameters would not fit in memory_limit()."""
    need = estimate_solve_memory(n_frames, n_parameters, fps)
    limit, limit_from = memory_limit()
    if need > limit:
        raise SolveTooLarge(source, n_frames, n_parameters, float(fps), need, limit, limit_from)


def check_document_memory(state: Any, viseme_set: Any, audio_duration: float | None, settings: Any = None,
                          source: str | None = None, keys: Any = None) -> None:
    """check_solve_memory for the problem build_document_problem would build of `state` (its frame
    count from the keys alone: linear in the keys, nothing per frame). `keys`: the state's
    alignment_from_track, when the caller has it."""
    from viseme_editor.core.track import alignment_from_track
    from viseme_editor.pipeline.problem import build_settings
    from viseme_editor.visemes import clip_frames

    build = build_settings(state, base=settings)
    if keys is None:
        keys = alignment_from_track(state.track, state.label_set, state.words, audio_duration)
    check_solve_memory(clip_frames(keys, build, audio_duration), len(viseme_set.parameter_names), build.fps, source)


def _size(n: int) -> str:
    return f"{n / 2**30:.1f} GB" if n >= 2**30 else f"{n / 2**20:.0f} MB"


def _duration(seconds: float) -> str:
    if seconds < 60:
        return f"{seconds:.1f} s"
    minutes, s = divmod(int(round(seconds)), 60)
    h, m = divmod(minutes, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"
