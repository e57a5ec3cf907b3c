"""Latest request wins: frozen solve requests built on the GUI thread, solved off it by one worker.

Flow (napari's _layer_slicer pattern):

1. The document changes (GUI thread). `SolveRunner` freezes a `SolveRequest` with a new id: the
   document state (immutable data), the audio length, the id of the applied result to start from and
   the state it belongs to. If an identical state was solved before (undo, redo), the cached exact
   result is applied at once and nothing is solved.
2. The request goes into a one-slot mailbox: a request still waiting there is dropped (replaced); a
   running *full* solve that is now stale is cancelled through the solver's `cancel` callable (window
   solves are short and are left to finish). During a gesture only one window request is in flight:
   edits meanwhile are coalesced and the newest state is sent when it returns, so every result that
   arrives is the latest request and the curves follow the drag at the solver's pace.
3. One worker thread ("viseme-solver") takes requests from the mailbox and hands each to the
   `SolveEngine`, which builds the problem and solves it: during a drag `solver.solve_window` over
   `solver.changed_region(base problem, new problem)` on top of the applied result; otherwise (and
   when the gesture ends) a full `solver.solve` warm-started from the applied result; the baseline
   models through `solver.solve_model`. By default the engine runs in a child process (spawned once),
   so the solver's Python work never competes with painting for the GIL; `in_process=True` runs it
   in the worker thread itself (same code, no pickling).
4. The outcome comes back to the GUI thread through a queued signal; it is applied to the `Solution`
   only if its id is still the latest. Nothing off the GUI thread touches a widget or the document;
   the GUI thread never waits on the worker (only `shutdown()` joins it, at exit).
"""

from __future__ import annotations

import dataclasses
import itertools
import multiprocessing as mp
import os
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any, Hashable

import numpy as np
from PySide6.QtCore import QObject, Signal

FULL = "full"
WINDOW = "window"
CANCELLED_ERROR = "cancelled"
CACHE_SIZE = 32  # exact full results kept for undo / redo (GUI side)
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
    cache_key: Hashable = None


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


@dataclass(frozen=True)
class SolveOutcome:
    request: SolveRequest
    result: Any  # SolveResult (without its warm-start memo) | None
    overlay: Any
    thread_id: int  # the thread that ran the request (the worker thread)
    elapsed: float
    error: str | None = None
    targets: Targets | None = None
    mode: str = FULL  # what actually ran
    pid: int = 0  # the process that solved


# ----------------------------------------------------------------------------- the engine (no Qt)


class SolveEngine:
    """Builds problems and solves requests; keeps the last problems and results for warm starts."""

    def __init__(self) -> None:
        self._sets: dict[str | None, Any] = {}
        self._problems: OrderedDict[Hashable, Any] = OrderedDict()
        self._results: OrderedDict[int, Any] = OrderedDict()

    def _viseme_set(self, text_json: str | None):
        vs = self._sets.get(text_json)
        if vs is None:
            import json

            from viseme_editor.visemes import load_viseme_set, parse_viseme_set

            vs = load_viseme_set() if text_json is None else parse_viseme_set(json.loads(text_json), "project viseme set")
            self._sets[text_json] = vs
        return vs

    def problem(self, state, audio_duration):
        from viseme_editor.model.problem import build_document_problem

        key = (state, audio_duration)
        p = self._problems.get(key)
        if p is None:
            p = build_document_problem(state, self._viseme_set(state.viseme_set_json), audio_duration)
            self._problems[key] = p
            while len(self._problems) > ENGINE_CACHE:
                self._problems.popitem(last=False)
        else:
            self._problems.move_to_end(key)
        return p

    def run(self, req: SolveRequest, cancel) -> dict:
        import solver
        from viseme_editor.errors import InputError

        t0 = time.perf_counter()
        out: dict[str, Any] = {"pid": os.getpid(), "mode": FULL}
        try:
            problem = self.problem(req.state, req.audio_duration)
        except (InputError, ValueError) as e:
            out.update(error=f"Cannot solve: {e}", elapsed=time.perf_counter() - t0)
            return out
        previous = self._results.get(req.previous_id) if req.previous_id is not None else None
        if previous is not None and previous.trajectory.shape != (problem.n_frames, len(problem.parameters)):
            previous = None
        try:
            change = None
            if req.mode == WINDOW and previous is not None and req.base_state is not None:
                base = self.problem(req.base_state, req.audio_duration)
                if base.parameter_names == problem.parameter_names:
                    change = solver.changed_region(base, problem)
            if change is not None and not change[0]:
                result, mode = previous, WINDOW  # nothing the solver sees changed
            elif change is not None:
                names, start, end = change
                result = solver.solve_window(problem, previous, start, end, parameters=list(names), cancel=cancel,
                                             **WINDOW_OPTIONS)
                mode = WINDOW
            elif req.model == "spacetime":
                result, mode = solver.solve(problem, warm_start=previous, cancel=cancel), FULL
            else:
                result, mode = solver.solve_model(problem, req.model), FULL
            overlay = None
            if req.overlay is not None and mode == FULL and not cancel():
                overlay = solver.solve_model(problem, req.overlay)
        except Exception as e:  # noqa: BLE001 - a solver failure is reported, never fatal
            out.update(error=f"Solver error: {type(e).__name__}: {e}", elapsed=time.perf_counter() - t0)
            return out
        if result.status == solver.CANCELLED:
            out.update(error=CANCELLED_ERROR, elapsed=time.perf_counter() - t0)
            return out
        self._results[req.id] = result
        while len(self._results) > ENGINE_CACHE:
            self._results.popitem(last=False)
        out.update(result=dataclasses.replace(result, warm=None),
                   overlay=None if overlay is None else dataclasses.replace(overlay, warm=None),
                   targets=_targets(problem), mode=mode, elapsed=time.perf_counter() - t0)
        return out


def _targets(problem) -> Targets:
    times, means, ranges = [], [], []
    for par in problem.parameters:
        times.append(np.array([t.time for t in par.targets]))
        means.append(np.array([t.mean for t in par.targets]))
        rs = par.range_sigmas or 0.0
        ranges.append(np.array([(t.sigma or 0.0) * rs for t in par.targets]))
    return Targets(tuple(problem.parameter_names), tuple(times), tuple(means), tuple(ranges))


def _child_main(conn, cancel_id, stop) -> None:
    """The solver process: requests in, plain results out; `cancel_id` names the request to abandon."""
    engine = SolveEngine()
    while True:
        try:
            req = conn.recv()
        except (EOFError, OSError):
            return
        if req is None:
            return
        cancel = lambda: cancel_id.value == req.id or stop.value == 1  # noqa: E731
        try:
            conn.send(engine.run(req, cancel))
        except (BrokenPipeError, OSError):
            return


class _ProcessEngine:
    """The engine in a spawned child process (spawned once; Qt is never imported there)."""

    def __init__(self) -> None:
        ctx = mp.get_context("spawn")
        self._conn, child = ctx.Pipe()
        self._cancel_id = ctx.Value("q", 0, lock=False)
        self._stop = ctx.Value("b", 0, lock=False)
        self._proc = ctx.Process(target=_child_main, args=(child, self._cancel_id, self._stop),
                                 name="viseme-solver-process", daemon=True)
        self._proc.start()
        child.close()

    def run(self, req: SolveRequest, cancelled) -> dict:
        self._conn.send(req)
        while not self._conn.poll(0.01):
            if cancelled():
                self._cancel_id.value = req.id
            if not self._proc.is_alive():
                return {"error": "Solver error: the solver process ended", "elapsed": 0.0, "pid": 0}
        return self._conn.recv()

    def cancel(self, rid: int) -> None:
        self._cancel_id.value = rid

    def close(self) -> None:
        self._stop.value = 1
        try:
            self._conn.send(None)
        except (BrokenPipeError, OSError):
            pass
        self._proc.join(3.0)
        if self._proc.is_alive():
            self._proc.terminate()
            self._proc.join(2.0)
        self._conn.close()


class _Worker:
    """The one worker thread and its one-slot mailbox."""

    def __init__(self, deliver, in_process: bool) -> None:
        self._deliver = deliver
        self._cond = threading.Condition()
        self._pending: SolveRequest | None = None
        self._running: SolveRequest | None = None
        self._cancelled: set[int] = set()
        self._stop = False
        self.dropped = 0
        self.cancelled = 0
        self._engine = SolveEngine() if in_process else None
        self._process = None if in_process else _ProcessEngine()
        self._thread = threading.Thread(target=self._loop, name="viseme-solver", daemon=True)
        self._thread.start()

    def submit(self, request: SolveRequest) -> None:
        with self._cond:
            if self._pending is not None:
                self.dropped += 1
            self._pending = request
            running = self._running
            if running is not None and running.mode == FULL:
                self._cancelled.add(running.id)
            self._cond.notify()

    def stop(self, timeout: float = 5.0) -> None:
        with self._cond:
            self._stop = True
            self._pending = None
            if self._running is not None:
                self._cancelled.add(self._running.id)
            self._cond.notify()
        self._thread.join(timeout)
        if self._process is not None:
            self._process.close()

    def _loop(self) -> None:
        while True:
            with self._cond:
                while self._pending is None and not self._stop:
                    self._cond.wait()
                if self._stop:
                    return
                req, self._pending = self._pending, None
                self._running = req
            cancelled = lambda: req.id in self._cancelled or self._stop  # noqa: E731
            try:
                if self._process is not None:
                    out = self._process.run(req, cancelled)
                else:
                    out = self._engine.run(req, cancelled)
            except Exception as e:  # noqa: BLE001
                out = {"error": f"Solver error: {type(e).__name__}: {e}", "elapsed": 0.0}
            with self._cond:
                self._running = None
                was_cancelled = req.id in self._cancelled
                self._cancelled.discard(req.id)
                if self._stop:
                    return
            error = out.get("error")
            if was_cancelled or error == CANCELLED_ERROR:
                self.cancelled += 1
                error = CANCELLED_ERROR
            self._deliver(SolveOutcome(req, out.get("result"), out.get("overlay"), threading.get_ident(),
                                       out.get("elapsed", 0.0), error, out.get("targets"), out.get("mode", FULL),
                                       out.get("pid", 0)))


# ----------------------------------------------------------------------------- GUI side


class SolveRunner(QObject):
    """Owns the worker; turns document changes into requests and applies only the latest outcome."""

    _delivered = Signal(object)  # emitted on the worker thread, received (queued) on the GUI thread
    applied = Signal(object)  # SolveOutcome, after the Solution was updated (GUI thread)

    def __init__(self, document, solution, parent: QObject | None = None, *, auto: bool = True,
                 in_process: bool | None = None) -> None:
        super().__init__(parent)
        if in_process is None:
            in_process = os.environ.get("VISEME_EDITOR_SOLVE_IN_PROCESS", "") == "1"
        self._doc = document
        self._solution = solution
        self._ids = itertools.count(1)
        self.latest_id = 0
        self.solve_thread_ids: set[int] = set()
        self.solve_pids: set[int] = set()
        self.last_outcome: SolveOutcome | None = None
        self._applied_state = None  # the document state of the applied result
        self._cache: OrderedDict[Hashable, SolveOutcome] = OrderedDict()
        self._in_flight: int | None = None  # the window request the worker is on during a gesture
        self._deferred = False  # the document changed while it was in flight
        self._delivered.connect(self._on_delivered)
        self._worker = _Worker(self._delivered.emit, in_process)
        if auto:
            document.changed.connect(self._on_changed)
            document.reset.connect(self._on_reset)
            document.audio_changed.connect(self.schedule)
            document.gesture_finished.connect(self.schedule)

    @property
    def busy(self) -> bool:
        return self.last_outcome is None or self.last_outcome.request.id != self.latest_id

    @property
    def stats(self) -> dict[str, int]:
        return {"dropped": self._worker.dropped, "cancelled": self._worker.cancelled}

    def _on_reset(self) -> None:
        self._cache.clear()

    def _on_changed(self, what) -> None:
        self.schedule()

    def _key(self) -> Hashable:
        return (self._doc.state, self._doc.audio_duration)

    def schedule(self) -> SolveRequest | None:
        """Freeze and send the request for the document as it is now (window mode during a gesture)."""
        doc = self._doc
        if doc.gesture_active and self._in_flight is not None:
            self._deferred = True  # sent when the in-flight window solve returns
            return None
        self._deferred = False
        settings = doc.settings
        key = self._key()
        rid = next(self._ids)
        self.latest_id = rid
        hit = self._cache.get(key)
        if hit is not None and not doc.gesture_active:
            self._cache.move_to_end(key)
            req = dataclasses.replace(hit.request, id=rid, cache_key=key)
            outcome = dataclasses.replace(hit, request=req)
            self._in_flight = None
            self._apply(outcome, cached=True)
            return req
        last = self.last_outcome
        same_model = last is not None and last.request.model == settings.model and last.result is not None
        previous_id = base_state = None
        if same_model and settings.model == "spacetime":
            previous_id, base_state = last.request.id, self._applied_state
        mode = WINDOW if doc.gesture_active and previous_id is not None else FULL
        req = SolveRequest(rid, doc.state, doc.audio_duration, settings.model, mode, previous_id, base_state,
                           settings.overlay, cache_key=key if mode == FULL else None)
        self._in_flight = rid if doc.gesture_active else None
        self._worker.submit(req)
        return req

    def _on_delivered(self, outcome: SolveOutcome) -> None:
        self.solve_thread_ids.add(outcome.thread_id)
        if outcome.pid:
            self.solve_pids.add(outcome.pid)
        if outcome.request.id == self._in_flight:
            self._in_flight = None
            if self._deferred and self._doc.gesture_active:
                if outcome.request.id == self.latest_id and outcome.result is not None:
                    self._apply(outcome)
                self.schedule()
                return
        if outcome.request.id != self.latest_id or outcome.error == CANCELLED_ERROR:
            return  # stale: a newer request exists
        self._apply(outcome)

    def _apply(self, outcome: SolveOutcome, cached: bool = False) -> None:
        if outcome.error is not None or outcome.result is None:
            self._solution.set_status(outcome.error or "Solver error")
            self.applied.emit(outcome)
            return
        self.last_outcome = outcome
        self._applied_state = outcome.request.state
        overlay = outcome.overlay
        if overlay is None and outcome.request.overlay is not None:
            overlay = self._solution.overlay  # window solves keep the last overlay
        self._solution.set_targets(outcome.targets)
        self._solution.set_result(outcome.targets, outcome.result, overlay)
        import solver

        if (not cached and outcome.mode == FULL and outcome.request.cache_key is not None
                and outcome.result.status in (solver.OPTIMAL, solver.RELAXED)):
            self._cache[outcome.request.cache_key] = dataclasses.replace(outcome, overlay=overlay)
            while len(self._cache) > CACHE_SIZE:
                self._cache.popitem(last=False)
        self._solution.set_status(_status_text(outcome, cached))
        self.applied.emit(outcome)

    def shutdown(self) -> None:
        self._worker.stop()


def _status_text(outcome: SolveOutcome, cached: bool = False) -> str:
    r = outcome.result
    what = {"spacetime": "Spacetime", "cohen_massaro": "Cohen-Massaro", "spline": "Spline"}[outcome.request.model]
    if cached:
        return f"{what}: {r.status} (restored)"
    kind = "window" if outcome.mode == WINDOW else "full"
    extra = f", {len(r.violations)} limit(s) relaxed" if r.violations else ""
    return f"{what} {kind} solve: {r.status} in {outcome.elapsed * 1000:.1f} ms{extra}"
