"""The one solver thread: runs one request at a time on an engine and hands back what came of it.

It does not decide which request runs (the runner does: at most one is ever given to it at a time,
see services/solve/runner.py); it only runs it, lets the caller abandon it, and reports.

Threads
-------
- The caller's thread (the GUI thread) calls `submit`, `cancel` and `stop`.
- The worker thread ("viseme-solver") creates the engine, is the only one to use it, and closes it.
- What both touch is three fields, guarded by one condition: the job waiting to be taken, the id of
  the request to abandon, and the stop flag. `deliver` is called on the worker thread.
No Qt here.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Callable, Protocol

from viseme_editor.services.solve.engine import EngineStats, SolveOutcome, SolveRequest


class Engine(Protocol):
    """What the worker runs requests on: `SolveEngine` (in this thread) or `ProcessEngine`."""

    def run(self, request: SolveRequest, cancelled: Callable[[], bool], base: tuple | None = None) -> SolveOutcome: ...

    def stats(self) -> EngineStats: ...

    def close(self) -> None: ...


@dataclass(frozen=True)
class Delivery:
    """An outcome, the engine's counts just after it, and the thread that ran it."""

    outcome: SolveOutcome
    engine_stats: EngineStats
    thread_id: int


class SolveWorker:
    def __init__(self, make_engine: Callable[[], Engine], deliver: Callable[[Delivery], None]) -> None:
        self._make_engine = make_engine
        self._deliver = deliver
        self._cond = threading.Condition()
        self._job: tuple[SolveRequest, tuple | None] | None = None  # guarded by _cond
        self._abandon: int | None = None  # guarded by _cond
        self._stop = False  # guarded by _cond
        self._thread = threading.Thread(target=self._loop, name="viseme-solver", daemon=True)
        self._thread.start()

    def submit(self, request: SolveRequest, base: tuple | None = None) -> None:
        """Run `request` next. base: (result, targets) of request.previous_id as the caller holds
        them (the process engine answers with differences from them). One job at a time: the caller
        submits the next one only after the last was delivered."""
        with self._cond:
            if self._job is not None:
                raise RuntimeError("the solver thread has a request waiting already")
            self._job = (request, base)
            self._cond.notify()
        # let the woken worker take the GIL now (it sends the request to the solver process in a
        # fraction of a millisecond): else it waits for this thread to block, ~1-2 ms of a drag
        time.sleep(0)

    def cancel(self, request_id: int) -> None:
        """Ask the solve of `request_id` to stop (its outcome is then CANCELLED, or what it had done)."""
        with self._cond:
            self._abandon = request_id

    def stop(self, timeout: float = 5.0) -> None:
        """Abandon what runs, deliver nothing more, close the engine, join the thread."""
        with self._cond:
            self._stop = True
            self._job = None
            self._cond.notify()
        self._thread.join(timeout)

    def _abandoned(self, request_id: int) -> bool:
        with self._cond:
            return self._stop or self._abandon == request_id

    def _loop(self) -> None:
        try:
            engine = self._make_engine()
        except Exception as e:  # noqa: BLE001 - e.g. the solver process cannot start: every request says so
            engine = _Broken(f"Solver error: cannot start the solver ({type(e).__name__}: {e})")
        try:
            while True:
                with self._cond:
                    while self._job is None and not self._stop:
                        self._cond.wait()
                    if self._stop:
                        return
                    (request, base), self._job = self._job, None
                try:
                    outcome = engine.run(request, lambda: self._abandoned(request.id), base)
                except Exception as e:  # noqa: BLE001 - reported like any solver failure, never fatal
                    outcome = SolveOutcome.failed(request, f"Solver error: {type(e).__name__}: {e}")
                with self._cond:
                    if self._stop:
                        return
                    if self._abandon == request.id:
                        self._abandon = None
                self._deliver(Delivery(outcome, engine.stats(), threading.get_ident()))
        finally:
            engine.close()


class _Broken:
    """The engine when none could be made: every request fails with `message`."""

    def __init__(self, message: str) -> None:
        self._message = message

    def run(self, request: SolveRequest, cancelled, base=None) -> SolveOutcome:
        return SolveOutcome.failed(request, self._message)

    def stats(self) -> EngineStats:
        return EngineStats()

    def close(self) -> None:
        pass
