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
   arrives is the latest request and the curves follow the drag at the solver's pace. When nothing
   is running, a short request goes straight from the GUI thread into the idle solver process's
   pipe (a few hundred bytes: see services/solve/engine.py on what travels) and the worker only
   waits for its answer.
3. One worker thread ("viseme-solver") takes requests from the mailbox and hands each to the
   `SolveEngine`, which builds the problem and solves it: during a drag `solver.solve_window` over
   `solver.changed_region(base problem, new problem)` on top of the applied result; otherwise (and
   when the gesture ends) a full `solver.solve` warm-started from the applied result; the baseline
   models through `solver.solve_model`. By default the engine runs in a child Python process (services/solve/engine.py, started once),
   so the solver's Python work never competes with painting for the GIL; `in_process=True` runs it
   in the worker thread itself (same code, no pickling).
4. The outcome comes back to the GUI thread through a queued signal; it is applied to the `Solution`
   only if its id is still the latest. Nothing off the GUI thread touches a widget or the document;
   the GUI thread never waits on the worker (only `shutdown()` joins it, at exit).
"""

from __future__ import annotations

import dataclasses
import itertools
import os
import threading
import time
from collections import OrderedDict
from typing import Hashable

from PySide6.QtCore import QObject, Signal

from viseme_editor.services.solve.engine import (CACHE_SIZE, CANCELLED_ERROR, FULL, WINDOW, ProcessEngine, SolveEngine,
                                              SolveOutcome, SolveRequest, Targets)

SEND_NOW_BYTES = 16384  # requests up to this long are sent by the GUI thread when the process is idle

__all__ = ["SolveRunner", "SolveRequest", "SolveOutcome", "Targets", "FULL", "WINDOW"]

class _Worker:
    """The one worker thread and its one-slot mailbox."""

    def __init__(self, deliver, in_process: bool) -> None:
        self._deliver = deliver
        self._cond = threading.Condition()
        self._pending: tuple | None = None  # (request, base) waiting for the worker
        self._sent: tuple | None = None  # (request, base) the GUI thread sent to the idle solver process
        self._running: SolveRequest | None = None
        self._cancelled: set[int] = set()
        self._stop = False
        self.dropped = 0
        self.cancelled = 0
        self.sent_now = 0  # requests the GUI thread sent to the idle process itself
        self._engine = SolveEngine() if in_process else None
        self._process = None if in_process else ProcessEngine()
        self._thread = threading.Thread(target=self._loop, name="viseme-solver", daemon=True)
        self._thread.start()

    def submit(self, request: SolveRequest, base: tuple | None = None) -> None:
        """base: (result, targets) of request.previous_id (lets the solver process send differences)."""
        with self._cond:
            if self._pending is None and self._running is None and self._sent is None and self._send_now(request, base):
                self._sent = (request, base)
                self._running = request
                self.sent_now += 1
                self._cond.notify()
                return
            if self._pending is not None:
                self.dropped += 1
            self._pending = (request, base)
            running = self._running
            if running is not None and running.mode == FULL:
                self._cancelled.add(running.id)
            self._cond.notify()
        # let the woken worker take the GIL now (it sends the request to the solver process in a
        # fraction of a millisecond): else it waits for the GUI thread to block, ~1-2 ms of a drag
        time.sleep(0)

    def _send_now(self, request: SolveRequest, base) -> bool:
        """With nothing running the solver process is idle, reading its pipe: a short request goes
        straight to it from here (a drag's: a few hundred bytes), sparing the hand-over to the worker
        thread (~1-2 ms waiting for the GIL). Longer ones, or a process that died, go the worker's way."""
        if self._process is None or self._stop or not self._process.alive:
            return False
        try:
            return self._process.send(request, base, max_bytes=SEND_NOW_BYTES)
        except (BrokenPipeError, OSError):
            return False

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
                while self._pending is None and self._sent is None and not self._stop:
                    self._cond.wait()
                if self._stop:
                    return
                sent = self._sent is not None
                if sent:
                    (req, base), self._sent = self._sent, None  # already running in the process
                else:
                    (req, base), self._pending = self._pending, None
                    self._running = req
            cancelled = lambda: req.id in self._cancelled or self._stop  # noqa: E731
            try:
                if self._process is not None and sent:
                    out = self._process.wait(req, cancelled, base)
                elif self._process is not None:
                    if not self._process.alive:  # the solver process died: start another
                        self._process.close()
                        self._process = ProcessEngine()
                    out = self._process.run(req, cancelled, base)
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
        self._focus = None  # callable -> (start, end) s on screen, for previews during a gesture
        self._delivered.connect(self._on_delivered)
        self._worker = _Worker(self._delivered.emit, in_process)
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
        return self.last_outcome is None or self.last_outcome.request.id != self.latest_id

    @property
    def stats(self) -> dict[str, int]:
        return {"dropped": self._worker.dropped, "cancelled": self._worker.cancelled, "sent_now": self._worker.sent_now}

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
        # the undo cache holds full results: not looked up (the state hashed) during a gesture
        key = None if doc.gesture_active else self._key()
        rid = next(self._ids)
        self.latest_id = rid
        hit = self._cache.get(key) if key is not None else None
        if hit is not None:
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
        focus = self._focus() if mode == WINDOW and self._focus is not None else None
        req = SolveRequest(rid, doc.state, doc.audio_duration, settings.model, mode, previous_id, base_state,
                           settings.overlay, cache_key=key if mode == FULL else None, focus=focus)
        self._in_flight = rid if doc.gesture_active else None
        self._worker.submit(req, (last.result, last.targets) if previous_id is not None else None)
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
        # one signal: the views redraw targets and curves together (set_result sets the targets too)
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
    if outcome.request.model != "spacetime":
        # a baseline blends or interpolates: nothing is solved, it just misses some ranges
        extra = f", misses {len(r.violations)} viseme range(s)" if r.violations else ""
        return f"{what} curves in {outcome.elapsed * 1000:.1f} ms{extra}"
    kind = "window" if outcome.mode == WINDOW else "full"
    extra = f", {len(r.violations)} limit(s) relaxed" if r.violations else ""
    return f"{what} {kind} solve: {r.status} in {outcome.elapsed * 1000:.1f} ms{extra}"
