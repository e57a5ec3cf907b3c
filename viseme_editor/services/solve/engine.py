"""The solve engine: document state in, solver outcome out. Pure Python (numpy, the solver), no Qt.

`SolveEngine.run(request, cancelled)` builds the `solver.Problem` of a frozen `SolveRequest` and
solves it (window or full, see services/solve/runner.py); it answers with a `SolveOutcome` whose
`status` says whether it was solved, cancelled or failed (with the message for the user). The same
engine runs in the solver process (services/solve/process.py) or, for tests, in the worker thread.
"""

from __future__ import annotations

import dataclasses
import enum
import os
import time
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any, Callable, Hashable

import numpy as np

FULL = "full"
WINDOW = "window"
ENGINE_CACHE = 12  # problems and warm-start results kept by the engine
# Drag previews: a window of 5 visemes each side and a looser tolerance (the full solve on release is
# exact); measured on a 60 s clip: ~30% faster than the defaults, within 1e-3 of them.
WINDOW_OPTIONS = {"margin_targets": 5, "margin_seconds": 0.2, "tol": 1e-6}


@dataclass(frozen=True)
class SolveRequest:
    """Everything a solve needs, frozen on the GUI thread (all immutable, picklable data)."""

    id: int
    state: Any  # DocumentState
    audio_duration: float | None
    model: str
    mode: str  # FULL | WINDOW (WINDOW falls back to FULL when changed_region says so)
    previous_id: int | None = None  # the applied result to warm-start from / window on
    base_state: Any = None  # the state that result belongs to
    overlay: str | None = None
    # WINDOW mode: the time range on screen (s). An edit that reaches further (a global slider) is
    # previewed there only; the full solve at the end of the gesture does the rest.
    focus: tuple[float, float] | None = None


@dataclass(frozen=True)
class Targets:
    """What the plots draw of the problem: per parameter, target times, means and +- ranges (key order)."""

    names: tuple[str, ...]
    times: tuple[np.ndarray, ...]
    means: tuple[np.ndarray, ...]
    ranges: tuple[np.ndarray, ...]

    def of(self, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        j = self.names.index(name)
        return self.times[j], self.means[j], self.ranges[j]


class Status(enum.Enum):
    SOLVED = "solved"  # result and targets are set
    CANCELLED = "cancelled"  # a newer request made it stale; nothing to show
    FAILED = "failed"  # message says why (a label the viseme set lacks, a solver error)


@dataclass(frozen=True)
class SolveOutcome:
    """What came of a request: made by the engine that ran it."""

    request: SolveRequest
    status: Status
    result: Any = None  # SolveResult (without its warm-start memo), when solved
    overlay: Any = None  # the comparison model's SolveResult, when asked for and a full solve ran
    targets: Targets | None = None
    mode: str = FULL  # what actually ran: WINDOW, or FULL (also when a window request fell back)
    elapsed: float = 0.0  # seconds, building and solving
    pid: int = 0  # the process that solved
    message: str = ""  # FAILED: what to tell the user

    @property
    def solved(self) -> bool:
        return self.status is Status.SOLVED

    @classmethod
    def failed(cls, request: SolveRequest, message: str, elapsed: float = 0.0, pid: int = 0) -> "SolveOutcome":
        return cls(request, Status.FAILED, elapsed=elapsed, pid=pid, message=message)


@dataclass(frozen=True)
class EngineStats:
    """Counts for tests and benchmarks (a snapshot)."""

    derived: int = 0  # problems derived from a base problem by moving keys, instead of built
    derive_mismatches: int = 0  # derived problems a full build contradicted (derivation then stops)
    deriving: bool = True
    deltas: int = 0  # results that came over the pipe as differences (the process engine)


# ----------------------------------------------------------------------------- the engine (no Qt)


class SolveEngine:
    """Builds problems and solves requests; keeps the last problems and results for warm starts.

    A window request (a drag) whose state differs from its base state only in key times gets its
    problem derived from the base problem (pipeline.problem.moved_keys_problem) instead of a full
    build. A full request (the end of a gesture) always solves the builder's own problem: a derived
    one cached for its state is built again and compared; should they ever differ (a builder change
    that makes targets depend on more than key times), derivation is switched off for good."""

    def __init__(self) -> None:
        self._sets: dict[str | None, Any] = {}
        self._problems: OrderedDict[Hashable, Any] = OrderedDict()
        self._times: dict[Hashable, np.ndarray] = {}  # target times of the problems derived by moving keys
        self._results: OrderedDict[int, Any] = OrderedDict()
        self._restricted: dict = {}
        self._arrays: OrderedDict[int, tuple] = OrderedDict()  # id(Parameter) -> (Parameter, plot arrays)
        self._derived_keys: set = set()
        self._derive_enabled = True
        self._derived = 0
        self._derive_mismatches = 0

    def stats(self) -> EngineStats:
        return EngineStats(self._derived, self._derive_mismatches, self._derive_enabled)

    def result_of(self, request_id: int):
        """The full SolveResult (with its warm-start memo) of a recent request, or None."""
        return self._results.get(request_id)

    def close(self) -> None:
        """Nothing to release (the same interface as ProcessEngine)."""

    def _viseme_set(self, text_json: str | None):
        vs = self._sets.get(text_json)
        if vs is None:
            import json

            from viseme_editor.visemes import load_viseme_set, parse_viseme_set

            vs = load_viseme_set() if text_json is None else parse_viseme_set(json.loads(text_json), "project viseme set")
            self._sets[text_json] = vs
        return vs

    def _store(self, key, p, times=None, derived: bool = False) -> None:
        self._problems[key] = p
        if times is not None:
            self._times[key] = times
        if derived:
            self._derived_keys.add(key)
        else:
            self._derived_keys.discard(key)
        while len(self._problems) > ENGINE_CACHE:
            old, _ = self._problems.popitem(last=False)
            self._times.pop(old, None)
            self._derived_keys.discard(old)

    def problem(self, state, audio_duration, base_state=None, exact: bool = False):
        """The problem of `state` (cached); derived from the cached problem of `base_state` when given
        and only key times differ; with `exact`, the builder's own (see the class docstring)."""
        from viseme_editor.pipeline.memory import check_document_memory
        from viseme_editor.pipeline.problem import build_document_problem, moved_keys_problem

        key = (state, audio_duration)
        p = self._problems.get(key)
        if p is not None and exact and key in self._derived_keys:
            built = build_document_problem(state, self._viseme_set(state.viseme_set_json), audio_duration)
            if built != p:
                self._derive_mismatches += 1
                self._derive_enabled = False
            else:
                built = p  # the same problem: keep the object (the solver caches per Parameter)
            self._store(key, built, self._times.get(key))
            return built
        if p is not None:
            self._problems.move_to_end(key)
            return p
        vs = self._viseme_set(state.viseme_set_json)
        base_key = (base_state, audio_duration)
        base = self._problems.get(base_key) if base_state is not None and self._derive_enabled else None
        if base is not None:
            try:
                derived = moved_keys_problem(base_state, base, state, vs, audio_duration,
                                             old_times=self._times.get(base_key), restricted=self._restricted)
            except Exception:  # noqa: BLE001 - whatever the derivation trips on, the full build says it properly
                derived = None
            if derived is not None:
                p, times, moved = derived
                self._derived += 1
                for j, changed in moved.items():
                    self._derive_arrays(base.parameters[j], p.parameters[j], changed, times)
                self._store(key, p, times, derived=True)
                return p
        check_document_memory(state, vs, audio_duration)  # SolveTooLarge (an InputError) before the build
        p = build_document_problem(state, vs, audio_duration)
        self._store(key, p)
        return p

    # the plots' arrays of each parameter (Targets), cached per Parameter object
    def _arrays_of(self, par) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        hit = self._arrays.get(id(par))
        if hit is not None and hit[0] is par:
            self._arrays.move_to_end(id(par))
            return hit[1]
        times = np.array([t.time for t in par.targets], float)
        means = np.array([t.mean for t in par.targets], float)
        rs = par.range_sigmas or 0.0
        ranges = np.array([(t.sigma or 0.0) * rs for t in par.targets], float)
        arrays = (times, means, ranges)
        self._keep_arrays(par, arrays)
        return arrays

    def _keep_arrays(self, par, arrays) -> None:
        for a in arrays:
            a.flags.writeable = False
        self._arrays[id(par)] = (par, arrays)
        while len(self._arrays) > 4 * ENGINE_CACHE * 16:
            self._arrays.popitem(last=False)

    def _derive_arrays(self, old, new, changed, times) -> None:
        """`new` is `old` with the targets `changed` moved to `times`: its arrays follow from old's."""
        hit = self._arrays.get(id(old))
        if hit is None or hit[0] is not old or new is old:
            return
        t, means, ranges = hit[1]
        t = t.copy()
        t[changed] = times[changed]
        self._keep_arrays(new, (t, means, ranges))

    def targets(self, problem) -> Targets:
        arrays = [self._arrays_of(par) for par in problem.parameters]
        return Targets(tuple(problem.parameter_names), tuple(a[0] for a in arrays), tuple(a[1] for a in arrays),
                       tuple(a[2] for a in arrays))

    def run(self, req: SolveRequest, cancelled: Callable[[], bool], base: tuple | None = None) -> SolveOutcome:
        """Solve `req`; `cancelled()` is polled by the solver (True: stop, the outcome is CANCELLED).
        base: ignored here (the process engine's delta encoding uses it)."""
        import solver
        from viseme_editor.core.errors import InputError

        t0 = time.perf_counter()
        pid = os.getpid()
        previous = self._results.get(req.previous_id) if req.previous_id is not None else None
        window = req.mode == WINDOW and previous is not None and req.base_state is not None
        try:
            base_problem = self.problem(req.base_state, req.audio_duration) if window else None
            problem = self.problem(req.state, req.audio_duration, req.base_state if window else None,
                                   exact=req.mode == FULL)
        except (InputError, ValueError) as e:
            return SolveOutcome.failed(req, f"Cannot solve: {e}", time.perf_counter() - t0, pid)
        if previous is not None and previous.trajectory.shape != (problem.n_frames, len(problem.parameters)):
            previous = None
        try:
            change = None
            if window and previous is not None and base_problem.parameter_names == problem.parameter_names:
                change = _focused(solver.changed_region(base_problem, problem), req.focus, problem)
            result, mode = self._solve(solver, req, problem, previous, change, cancelled)
            overlay = None
            if req.overlay is not None and mode == FULL and not cancelled():
                overlay = solver.solve_model(problem, req.overlay)
        except Exception as e:  # noqa: BLE001 - a solver failure is reported, never fatal
            return SolveOutcome.failed(req, f"Solver error: {type(e).__name__}: {e}", time.perf_counter() - t0, pid)
        if result.status == solver.CANCELLED:
            return SolveOutcome(req, Status.CANCELLED, elapsed=time.perf_counter() - t0, pid=pid)
        self._results[req.id] = result
        while len(self._results) > ENGINE_CACHE:
            self._results.popitem(last=False)
        return SolveOutcome(req, Status.SOLVED, dataclasses.replace(result, warm=None),
                            None if overlay is None else dataclasses.replace(overlay, warm=None),
                            self.targets(problem), mode, time.perf_counter() - t0, pid)

    @staticmethod
    def _solve(solver, req: SolveRequest, problem, previous, change, cancelled) -> tuple[Any, str]:
        """(result, mode): a window on top of `previous` when `change` names one, else in full."""
        if change is not None and not change[0]:
            return previous, WINDOW  # nothing the solver sees changed
        if change is not None:
            names, start, end = change
            try:
                return solver.solve_window(problem, previous, start, end, parameters=list(names),
                                           cancel=cancelled, **WINDOW_OPTIONS), WINDOW
            except (AssertionError, ValueError, FloatingPointError, np.linalg.LinAlgError):
                pass  # a window the solver cannot take: solve everything instead
        if req.model == "spacetime":
            return solver.solve(problem, warm_start=previous, cancel=cancelled), FULL
        return solver.solve_model(problem, req.model), FULL


def _focused(change, focus, problem):
    """A drag preview's region: the edit's, cut to the range on screen when it reaches beyond it, and
    the range on screen for an edit of the limits (which changed_region leaves to a full solve)."""
    if focus is None:
        return change
    f0, f1 = max(0.0, float(focus[0])), min(problem.duration, float(focus[1]))
    if not f1 > f0:
        return change
    if change is None:
        return list(problem.parameter_names), f0, f1
    names, start, end = change
    if names and start < f1 and end > f0 and (start < f0 or end > f1):
        return names, max(start, f0), min(end, f1)
    return change
