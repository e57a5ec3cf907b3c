"""Latest request wins: frozen solve requests built on the GUI thread, solved on one worker thread.

Flow (napari's _layer_slicer pattern):

1. The document changes (GUI thread). `SolveRunner` freezes a `SolveRequest` with a new id: the
   document state (immutable data), the viseme set, the applied result to start from. If an identical document state was solved before (undo, redo), the
   cached exact result is applied at once and nothing is solved.
2. The request goes into a one-slot mailbox: a request still waiting there is dropped (replaced);
   a running *full* solve that is now stale is cancelled through the solver's `cancel` callable
   (window solves are short and are left to finish). During a gesture only one window request is
   in flight: edits meanwhile are coalesced and the newest state is sent when it returns, so each
   result that arrives is the latest request and the curves follow the drag at the solver's pace.
3. The worker (one Python thread, "viseme-solver") builds the problem and solves: during a drag, `solver.solve_window` over
   `solver.changed_region(applied problem, new problem)` on top of the applied result; otherwise (and
   when the gesture ends) a full `solver.solve` warm-started from the applied result; the baseline
   models through `solver.solve_model`.
4. The outcome comes back to the GUI thread through a queued signal; it is applied to the
   `Solution` only if its id is still the latest. Nothing on the worker touches a widget or the
   document; the GUI thread never waits on the worker (only `shutdown()` joins it, at exit).
"""

from __future__ import annotations

import itertools
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any, Hashable

from PySide6.QtCore import QObject, Signal

import solver
from solver import Problem, SolveResult
from viseme_editor.errors import InputError
from viseme_editor.model.problem import build_document_problem
from viseme_editor.model.track import DocumentState

FULL = "full"
CANCELLED_ERROR = "cancelled"
WINDOW = "window"
CACHE_SIZE = 32


@dataclass(frozen=True)
class SolveRequest:
    """Everything a solve needs, frozen on the GUI thread: the document state (immutable data), the
    viseme set (immutable), the audio length, and the applied result to start from. The worker turns
    it into a solver.Problem (building costs tens of ms on long clips: not on the GUI thread)."""

    id: int
    state: DocumentState
    viseme_set: Any
    audio_duration: float | None
    model: str
    mode: str  # FULL | WINDOW (WINDOW falls back to FULL when changed_region says so)
    previous: SolveResult | None = field(default=None, compare=False)  # warm start / window base
    base_problem: Problem | None = field(default=None, compare=False)  # the problem of `previous`
    overlay: str | None = None
    cache_key: Hashable = None
    created: float = 0.0


@dataclass(frozen=True)
class SolveOutcome:
    request: SolveRequest
    result: SolveResult | None
    overlay: SolveResult | None
    thread_id: int
    elapsed: float
    error: str | None = None
    problem: Problem | None = None
    mode: str = FULL  # what actually ran


class _Worker:
    """The one worker thread and its one-slot mailbox."""

    def __init__(self, deliver) -> None:
        self._deliver = deliver
        self._cond = threading.Condition()
        self._pending: SolveRequest | None = None
        self._running: SolveRequest | None = None
        self._cancelled: set[int] = set()
        self._stop = False
        self.dropped = 0
        self.cancelled = 0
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

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    def _loop(self) -> None:
        while True:
            with self._cond:
                while self._pending is None and not self._stop:
                    self._cond.wait()
                if self._stop:
                    return
                req, self._pending = self._pending, None
                self._running = req
            outcome = self._solve(req)
            with self._cond:
                self._running = None
                was_cancelled = req.id in self._cancelled
                self._cancelled.discard(req.id)
                if self._stop:
                    return
            if was_cancelled or outcome is None:
                self.cancelled += 1
                outcome = SolveOutcome(req, None, None, threading.get_ident(), 0.0, CANCELLED_ERROR)
            self._deliver(outcome)

    def _solve(self, req: SolveRequest) -> SolveOutcome | None:
        t0 = time.perf_counter()
        cancel = lambda: req.id in self._cancelled or self._stop  # noqa: E731
        try:
            problem = build_document_problem(req.state, req.viseme_set, req.audio_duration)
        except (InputError, ValueError) as e:
            return SolveOutcome(req, None, None, threading.get_ident(), time.perf_counter() - t0, f"Cannot solve: {e}")
        mode = FULL
        previous = req.previous
        base = req.base_problem
        if previous is not None and base is not None and (
                base.n_frames != problem.n_frames or base.parameter_names != problem.parameter_names):
            previous = None
        try:
            change = None
            if req.mode == WINDOW and previous is not None:
                change = solver.changed_region(base, problem)
            if change is not None and not change[0]:
                result, mode = previous, WINDOW  # nothing the solver sees changed
            elif change is not None:
                names, start, end = change
                result = solver.solve_window(problem, previous, start, end, parameters=list(names), cancel=cancel)
                mode = WINDOW
            elif req.model == "spacetime":
                result = solver.solve(problem, warm_start=previous, cancel=cancel)
            else:
                result = solver.solve_model(problem, req.model)
            overlay = None
            if req.overlay is not None and mode == FULL and not cancel():
                overlay = solver.solve_model(problem, req.overlay)
        except Exception as e:  # noqa: BLE001 - a solver failure is reported, never fatal
            return SolveOutcome(req, None, None, threading.get_ident(), time.perf_counter() - t0,
                                f"Solver error: {type(e).__name__}: {e}", problem, mode)
        if result.status == solver.CANCELLED:
            return None
        return SolveOutcome(req, result, overlay, threading.get_ident(), time.perf_counter() - t0, None, problem, mode)


class SolveRunner(QObject):
    """Owns the worker; turns document changes into requests and applies only the latest outcome."""

    _delivered = Signal(object)  # emitted on the worker thread, received (queued) on the GUI thread
    applied = Signal(object)  # SolveOutcome, after the Solution was updated (GUI thread)

    def __init__(self, document, solution, parent: QObject | None = None, *, auto: bool = True) -> None:
        super().__init__(parent)
        self._doc = document
        self._solution = solution
        self._ids = itertools.count(1)
        self.latest_id = 0
        self.solve_thread_ids: set[int] = set()
        self.last_outcome: SolveOutcome | None = None
        self._cache: OrderedDict[Hashable, tuple[Problem, SolveResult, SolveResult | None]] = OrderedDict()
        self._in_flight: int | None = None  # the window request the worker is on during a gesture
        self._deferred = False  # the document changed while it was in flight
        self._delivered.connect(self._on_delivered)
        self._worker = _Worker(self._delivered.emit)
        if auto:
            document.changed.connect(self._on_changed)
            document.reset.connect(self._on_reset)
            document.audio_changed.connect(self.schedule)
            document.gesture_finished.connect(self.schedule)

    # ------------------------------------------------------------------ GUI thread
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
        s = self._doc.state
        return (s.track, s.label_set, s.settings, s.viseme_set_json, self._doc.audio_duration)

    def schedule(self) -> SolveRequest | None:
        """Freeze and send the request for the document as it is now (window mode during a gesture)."""
        doc = self._doc
        if doc.gesture_active and self._in_flight is not None:
            # one window solve at a time during a gesture: the newest state goes when it returns,
            # so every result that comes back is the latest request and the curves keep up
            self._deferred = True
            return None
        self._deferred = False
        settings = doc.settings
        key = self._key()
        rid = next(self._ids)
        self.latest_id = rid
        hit = self._cache.get(key)
        if hit is not None and not doc.gesture_active:
            self._cache.move_to_end(key)
            cproblem, result, overlay = hit
            req = SolveRequest(rid, doc.state, doc.viseme_set, doc.audio_duration, settings.model, FULL,
                               overlay=settings.overlay, cache_key=key)
            outcome = SolveOutcome(req, result, overlay, 0, 0.0, None, cproblem, FULL)
            self._in_flight = None
            self._apply(outcome, cached=True)
            return req
        applied = self._solution.result
        same_model = self.last_outcome is not None and self.last_outcome.request.model == settings.model
        previous = base = None
        if applied is not None and settings.model == "spacetime" and same_model:
            previous, base = applied, self._solution.result_problem
        mode = WINDOW if doc.gesture_active and previous is not None else FULL
        req = SolveRequest(rid, doc.state, doc.viseme_set, doc.audio_duration, settings.model, mode, previous, base,
                           settings.overlay, cache_key=key if mode == FULL else None, created=time.perf_counter())
        self._in_flight = rid if doc.gesture_active else None
        self._worker.submit(req)
        return req

    def _on_delivered(self, outcome: SolveOutcome) -> None:
        self.solve_thread_ids.add(outcome.thread_id)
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
        self.last_outcome = outcome
        if outcome.error is not None or outcome.result is None:
            self._solution.set_status(outcome.error or "Solver error")
            self.applied.emit(outcome)
            return
        overlay = outcome.overlay
        if overlay is None and outcome.request.overlay is not None:
            overlay = self._solution.overlay  # window solves keep the last overlay
        self._solution.set_problem(outcome.problem)
        self._solution.set_result(outcome.problem, outcome.result, overlay)
        if (not cached and outcome.mode == FULL and outcome.request.cache_key is not None
                and outcome.result.status in (solver.OPTIMAL, solver.RELAXED)):
            self._cache[outcome.request.cache_key] = (outcome.problem, outcome.result, overlay)
            while len(self._cache) > CACHE_SIZE:
                self._cache.popitem(last=False)
        self._solution.set_status(_status_text(outcome, cached))
        self.applied.emit(outcome)

    def shutdown(self) -> None:
        self._worker.stop()


def _status_text(outcome: SolveOutcome, cached: bool = False) -> str:
    r = outcome.result
    req = outcome.request
    what = {"spacetime": "Spacetime", "cohen_massaro": "Cohen-Massaro", "spline": "Spline"}[req.model]
    if cached:
        return f"{what}: {r.status} (restored)"
    kind = "window" if outcome.mode == WINDOW else "full"
    extra = f", {len(r.violations)} limit(s) relaxed" if r.violations else ""
    return f"{what} {kind} solve: {r.status} in {outcome.elapsed * 1000:.1f} ms{extra}"
