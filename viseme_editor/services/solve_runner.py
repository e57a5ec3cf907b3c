"""Latest request wins: frozen solve requests built on the GUI thread, solved on one worker thread.

Flow (napari's _layer_slicer pattern):

1. The document changes (GUI thread). `SolveRunner` builds the `solver.Problem` and freezes a
   `SolveRequest` with a new id. If an identical document state was solved before (undo, redo), the
   cached exact result is applied at once and nothing is solved.
2. The request goes into a one-slot mailbox: a request still waiting there is dropped (replaced);
   a running *full* solve that is now stale is cancelled through the solver's `cancel` callable
   (window solves take milliseconds and are left to finish).
3. The worker (one Python thread, "viseme-solver") solves: during a drag, `solver.solve_window` over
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

FULL = "full"
CANCELLED_ERROR = "cancelled"
WINDOW = "window"
CACHE_SIZE = 32


@dataclass(frozen=True)
class SolveRequest:
    id: int
    problem: Problem
    model: str
    mode: str  # FULL | WINDOW
    previous: SolveResult | None = field(default=None, compare=False)  # warm start / window base
    region: tuple[tuple[str, ...], float, float] | None = None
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
            if req.mode == WINDOW and req.previous is not None and req.region is not None:
                names, start, end = req.region
                result = solver.solve_window(req.problem, req.previous, start, end, parameters=list(names),
                                             cancel=cancel)
            elif req.model == "spacetime":
                result = solver.solve(req.problem, warm_start=req.previous, cancel=cancel)
            else:
                result = solver.solve_model(req.problem, req.model)
            overlay = None
            if req.overlay is not None and req.mode == FULL and not cancel():
                overlay = solver.solve_model(req.problem, req.overlay)
        except Exception as e:  # noqa: BLE001 - a solver failure is reported, never fatal
            return SolveOutcome(req, None, None, threading.get_ident(), time.perf_counter() - t0, f"{type(e).__name__}: {e}")
        if result.status == solver.CANCELLED:
            return None
        return SolveOutcome(req, result, overlay, threading.get_ident(), time.perf_counter() - t0)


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
        """Build and send the request for the document as it is now (window mode during a gesture)."""
        doc = self._doc
        try:
            problem = build_document_problem(doc.state, doc.viseme_set, doc.audio_duration)
        except (InputError, ValueError) as e:
            self._solution.set_problem(None, str(e))
            self._solution.set_status(f"Cannot solve: {e}")
            return None
        self._solution.set_problem(problem)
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
            self._solution.set_result(cproblem, result, overlay)
            req = SolveRequest(rid, cproblem, settings.model, FULL, overlay=settings.overlay, cache_key=key)
            outcome = SolveOutcome(req, result, overlay, 0, 0.0)
            self.last_outcome = outcome
            self._solution.set_status(_status_text(outcome, cached=True))
            self.applied.emit(outcome)
            return req
        applied = self._solution.result
        applied_problem = self._solution.result_problem
        mode, region = FULL, None
        previous = None
        same_model = self.last_outcome is not None and self.last_outcome.request.model == settings.model
        if applied is not None and applied_problem is not None and settings.model == "spacetime" and same_model:
            if applied_problem.n_frames == problem.n_frames and applied_problem.parameter_names == problem.parameter_names:
                previous = applied
            if doc.gesture_active and previous is not None:
                change = solver.changed_region(applied_problem, problem)
                if change is not None:
                    names, start, end = change
                    mode, region = WINDOW, (tuple(names), start, end)
        req = SolveRequest(rid, problem, settings.model, mode, previous, region, settings.overlay,
                           cache_key=key if mode == FULL else None, created=time.perf_counter())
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

    def _apply(self, outcome: SolveOutcome) -> None:
        self.last_outcome = outcome
        if outcome.error is not None or outcome.result is None:
            self._solution.set_status(f"Solver error: {outcome.error}")
            self.applied.emit(outcome)
            return
        overlay = outcome.overlay
        if overlay is None and outcome.request.overlay is not None:
            overlay = self._solution.overlay  # window solves keep the last overlay
        self._solution.set_result(outcome.request.problem, outcome.result, overlay)
        if outcome.request.cache_key is not None and outcome.result.status in (solver.OPTIMAL, solver.RELAXED):
            self._cache[outcome.request.cache_key] = (outcome.request.problem, outcome.result, overlay)
            while len(self._cache) > CACHE_SIZE:
                self._cache.popitem(last=False)
        self._solution.set_status(_status_text(outcome))
        self.applied.emit(outcome)

    def shutdown(self) -> None:
        self._worker.stop()


def _status_text(outcome: SolveOutcome, cached: bool = False) -> str:
    r = outcome.result
    req = outcome.request
    what = {"spacetime": "Spacetime", "cohen_massaro": "Cohen-Massaro", "spline": "Spline"}[req.model]
    if cached:
        return f"{what}: {r.status} (restored)"
    kind = "window" if req.mode == WINDOW else "full"
    extra = f", {len(r.violations)} limit(s) relaxed" if r.violations else ""
    return f"{what} {kind} solve: {r.status} in {outcome.elapsed * 1000:.1f} ms{extra}"
