"""The solve runner: document changes in, the latest result into the `Solution`; the GUI side (Qt).

One path for every solve:

1. The document changes (GUI thread). If an identical state was solved in full before (undo, redo),
   the cached exact result is applied at once and nothing is solved.
2. Otherwise, with nothing in flight, `SolveRunner` freezes a `SolveRequest` with a new id (the
   document state: immutable data; the audio length; the id of the applied result to start from and
   the state it belongs to) and gives it to the one `SolveWorker` thread. With a request in flight,
   the change is only noted; a full solve that is now stale is cancelled (window solves are short
   and left to finish). When the in-flight outcome comes back, the newest state is frozen and sent.
   So exactly one request is in flight, and this class is the one place where requests are
   coalesced (latest wins). During a gesture every result that arrives is therefore the latest
   request's, and the curves follow the drag at the solver's pace.
3. The worker hands the request to the engine: by default a `ProcessEngine` (services/solve/
   process.py), a child Python process, so numpy and the solver never compete with painting for the
   GIL; with `in_process=True` (or VISEME_EDITOR_SOLVE_IN_PROCESS=1, for tests) a `SolveEngine` in
   the worker thread itself (same code, no pickling). During a gesture the engine solves a window
   (`solver.solve_window` over the changed region, on top of the applied result); otherwise, and
   when the gesture ends, a full solve warm-started from the applied result.
4. The `SolveOutcome` comes back to the GUI thread through a queued signal and is applied only if it
   is the latest request's (a preview during a gesture, or the answer for the state as it is now).

Threads: everything in this class runs on the GUI thread (the document, the Solution, the cache,
the in-flight bookkeeping and the counts); the GUI thread never waits on the worker (only
`shutdown()` joins it, at exit). `full_solve()` (for exports) solves on the GUI thread itself.
"""

from __future__ import annotations

import dataclasses
import itertools
import os
from collections import OrderedDict
from dataclasses import dataclass
from typing import Hashable

from PySide6.QtCore import QObject, Signal

from viseme_editor.services.solve.engine import (FULL, WINDOW, EngineStats, SolveEngine, SolveOutcome, SolveRequest,
                                                 Status, Targets)
from viseme_editor.services.solve.process import ProcessEngine
from viseme_editor.services.solve.worker import Delivery, SolveWorker

CACHE_SIZE = 32  # exact full results kept for undo / redo

__all__ = ["SolveRunner", "SolveRequest", "SolveOutcome", "Status", "Targets", "RunnerStats", "FULL", "WINDOW"]


@dataclass(frozen=True)
class RunnerStats:
    """Counts for tests and benchmarks (a snapshot)."""

    thread_ids: frozenset[int]  # the threads that ran solves
    pids: frozenset[int]  # the processes that solved
    coalesced: int  # document changes folded into a later request
    cancelled: int  # outcomes that came back cancelled
    engine: EngineStats  # the engine's counts as of its last outcome


class SolveRunner(QObject):
    """Owns the worker; turns document changes into requests and applies only the latest outcome."""

    _delivered = Signal(object)  # Delivery: emitted on the worker thread, received (queued) on the GUI thread
    applied = Signal(object)  # SolveOutcome, after the Solution was updated (GUI thread)

    def __init__(self, document, solution, parent: QObject | None = None, *, auto: bool = True,
                 in_process: bool | None = None) -> None:
        super().__init__(parent)
        if in_process is None:
            in_process = os.environ.get("VISEME_EDITOR_SOLVE_IN_PROCESS", "") == "1"
        self._doc = document
        self._solution = solution
        self._ids = itertools.count(1)
        self.latest_id = 0  # the newest request frozen (or answered from the cache)
        self.last_outcome: SolveOutcome | None = None  # the applied one
        self._cache: OrderedDict[Hashable, SolveOutcome] = OrderedDict()
        self._in_flight: SolveRequest | None = None  # the one request the worker has
        self._changed = False  # the document changed after the in-flight request was frozen
        self._focus = None  # callable -> (start, end) s on screen, for previews during a gesture
        self._export_engine: SolveEngine | None = None
        self._closed = False
        self._thread_ids: set[int] = set()
        self._pids: set[int] = set()
        self._coalesced = 0
        self._cancelled = 0
        self._engine_stats = EngineStats()
        self._delivered.connect(self._on_delivered)
        self._worker = SolveWorker(SolveEngine if in_process else ProcessEngine, self._delivered.emit)
        if auto:
            document.changed.connect(self._on_changed)
            document.reset.connect(self._on_reset)  # the cache first, then the new document's solve
            document.reset.connect(self.schedule)
            document.audio_changed.connect(self.schedule)
            document.gesture_finished.connect(self.schedule)

    def set_focus(self, visible_range) -> None:
        """visible_range() -> (start, end) in seconds: what is on screen. During a gesture whose edit
        reaches beyond it (the constraint slider, a frame-rate-free global change), previews solve
        only there; the full solve at its end covers the whole clip."""
        self._focus = visible_range

    @property
    def busy(self) -> bool:
        """The applied result is not (yet) that of the document as it is now."""
        return (self._changed or self.last_outcome is None
                or self.last_outcome.request.id != self.latest_id)

    def stats(self) -> RunnerStats:
        return RunnerStats(frozenset(self._thread_ids), frozenset(self._pids), self._coalesced, self._cancelled,
                           self._engine_stats)

    def _on_reset(self) -> None:
        self._cache.clear()

    def _on_changed(self, what) -> None:
        self.schedule()

    def _key(self) -> Hashable:
        return (self._doc.state, self._doc.audio_duration)

    # ------------------------------------------------------------------ the one place requests are coalesced

    def schedule(self) -> SolveRequest | None:
        """The document as it is now: from the cache, sent to the worker, or noted until the request
        in flight comes back. The request sent or answered from the cache, or None."""
        if self._closed:
            return None
        doc = self._doc
        # the undo cache holds full results: not looked up (the state hashed) during a gesture
        key = None if doc.gesture_active else self._key()
        hit = self._cache.get(key) if key is not None else None
        if hit is not None:
            self._changed = False
            self._cancel_stale()
            return self._apply_cached(hit, key)
        if self._in_flight is not None:
            self._changed = True  # sent when the in-flight request comes back
            self._coalesced += 1
            self._cancel_stale()
            return None
        return self._send()

    def _cancel_stale(self) -> None:
        """A full solve in flight is stale now: stop it (a window solve is short: it finishes)."""
        if self._in_flight is not None and self._in_flight.mode == FULL:
            self._worker.cancel(self._in_flight.id)

    def _send(self) -> SolveRequest:
        doc, settings = self._doc, self._doc.settings
        rid = next(self._ids)
        self.latest_id = rid
        last = self.last_outcome
        warm = last is not None and last.request.model == settings.model == "spacetime"
        previous_id, base_state = (last.request.id, last.request.state) if warm else (None, None)
        mode = WINDOW if doc.gesture_active and warm else FULL
        focus = self._focus() if mode == WINDOW and self._focus is not None else None
        req = SolveRequest(rid, doc.state, doc.audio_duration, settings.model, mode, previous_id, base_state,
                           settings.overlay, focus=focus)
        self._in_flight = req
        self._changed = False
        self._worker.submit(req, (last.result, last.targets) if warm else None)
        return req

    def _on_delivered(self, delivery: Delivery) -> None:
        outcome = delivery.outcome
        self._thread_ids.add(delivery.thread_id)
        if outcome.pid:
            self._pids.add(outcome.pid)
        self._engine_stats = delivery.engine_stats
        if self._closed or self._in_flight is None or outcome.request.id != self._in_flight.id:
            return
        self._in_flight = None
        if outcome.status is Status.CANCELLED:
            self._cancelled += 1
        elif outcome.request.id == self.latest_id and (not self._changed or self._is_preview(outcome)):
            self._apply(outcome)
        if self._changed:
            self.schedule()

    @staticmethod
    def _is_preview(outcome: SolveOutcome) -> bool:
        """A solved window request: shown even when the document moved on (the drag follows)."""
        return outcome.solved and outcome.request.mode == WINDOW

    # ------------------------------------------------------------------ applying

    def _apply_cached(self, hit: SolveOutcome, key: Hashable) -> SolveRequest:
        self._cache.move_to_end(key)
        rid = next(self._ids)
        self.latest_id = rid
        req = dataclasses.replace(hit.request, id=rid)
        self._apply(dataclasses.replace(hit, request=req), cached=True)
        return req

    def _apply(self, outcome: SolveOutcome, cached: bool = False) -> None:
        if not outcome.solved:
            self._solution.set_status(outcome.message or "Solver error")
            self.applied.emit(outcome)
            return
        self.last_outcome = outcome
        overlay = outcome.overlay
        if overlay is None and outcome.request.overlay is not None:
            overlay = self._solution.overlay  # window solves keep the last overlay
        # one signal: the views redraw targets and curves together (set_result sets the targets too)
        self._solution.set_result(outcome.targets, outcome.result, overlay)
        if not cached and _exact(outcome):
            key = (outcome.request.state, outcome.request.audio_duration)
            self._cache[key] = dataclasses.replace(outcome, overlay=overlay)
            while len(self._cache) > CACHE_SIZE:
                self._cache.popitem(last=False)
        self._solution.set_status(_status_text(outcome, cached))
        self.applied.emit(outcome)

    # ------------------------------------------------------------------ exports

    def full_solve(self) -> SolveOutcome:
        """The full solve (never a window preview) of the document as it is now: the applied or a
        cached one when it is that state's, else solved here.

        Solving here blocks the GUI thread: this is for exports, modal user actions that must write
        the current state whatever the worker is busy with (a drag preview, a stale request); the
        worker and the solver process are left alone."""
        doc = self._doc
        state, duration = doc.state, doc.audio_duration
        last = self.last_outcome
        if (last is not None and last.mode == FULL and last.result.window is None
                and last.request.audio_duration == duration and last.request.state == state):
            return last
        hit = self._cache.get((state, duration))
        if hit is not None:
            return hit
        if self._export_engine is None:
            self._export_engine = SolveEngine()
        req = SolveRequest(0, state, duration, doc.settings.model, FULL)
        return self._export_engine.run(req, lambda: False)

    def shutdown(self) -> None:
        self._closed = True
        self._worker.stop()


def _exact(outcome: SolveOutcome) -> bool:
    """A full solve of a full request, optimal or relaxed: what the undo cache keeps."""
    import solver

    return (outcome.request.mode == FULL and outcome.mode == FULL
            and outcome.result.status in (solver.OPTIMAL, solver.RELAXED))


def _status_text(outcome: SolveOutcome, cached: bool = False) -> str:
    r = outcome.result
    what = {"spacetime": "Spacetime", "cohen_massaro": "Cohen-Massaro", "spline": "Spline"}[outcome.request.model]
    if cached:
        return f"{what}: {r.status} (restored)"
    if outcome.request.model != "spacetime":
        # a baseline blends or interpolates: nothing is solved, it just misses some ranges
        extra = f", misses {len(r.violations)} viseme range(s)" if r.violations else ""
        return f"{what} curves in {outcome.elapsed * 1000:.1f} ms{extra}"
    kind = "window" if outcome.mode == WINDOW else "full"
    extra = f", {len(r.violations)} limit(s) relaxed" if r.violations else ""
    return f"{what} {kind} solve: {r.status} in {outcome.elapsed * 1000:.1f} ms{extra}"
