"""The solver process: a `SolveEngine` in a child Python process, so numpy and the solver's Python
work never hold the GUI process's GIL.

The child is started with subprocess (not multiprocessing's spawn, which re-imports the caller's
main script) and imports only the engine, the wire format, the solver and the viseme data; it exits
when its pipes close. Requests, outcomes and cancel ids travel as pickles over three pipes, in the
compact forms of services/solve/wire.py. `ProcessEngine` has the engine's interface (`run`, `stats`,
`close`); a child that died is replaced at the next request. Not thread-safe: one thread uses it.
"""

from __future__ import annotations

import dataclasses
import os
import pickle
import subprocess
import sys
from collections import OrderedDict
from multiprocessing.connection import Connection
from typing import Callable

from viseme_editor.services.solve.engine import (ENGINE_CACHE, EngineStats, SolveEngine, SolveOutcome, SolveRequest,
                                                 Targets)
from viseme_editor.services.solve.wire import _StateMemory, decode_result, encode_result


def _serve(request_fd: int, result_fd: int, cancel_fd: int) -> None:
    """The child process: requests in, outcomes out; ids on the cancel pipe abandon a request.

    A message in is (request with encoded states, id of the result the GUI holds or None); a message
    out is (outcome without its request, ResultDelta or None, EngineStats)."""
    requests = Connection(request_fd, writable=False)
    results = Connection(result_fd, readable=False)
    cancels = Connection(cancel_fd, writable=False)
    engine = SolveEngine()
    memory = _StateMemory()
    sent: OrderedDict[int, Targets] = OrderedDict()  # the targets sent with each result (for deltas)
    cancelled: set[int] = set()
    stop = [False]
    warmed = False

    def drain() -> None:
        try:
            while cancels.poll():
                rid = cancels.recv()
                if rid is None:
                    stop[0] = True
                else:
                    cancelled.add(rid)
        except (EOFError, OSError):
            stop[0] = True

    while True:
        try:
            msg = requests.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        wire, delta_base = msg
        drain()
        delta = None
        try:
            req = dataclasses.replace(wire, state=memory.decode(wire.state), base_state=memory.decode(wire.base_state))
        except KeyError as e:  # cannot happen while both ends keep the same memory
            memory.add(wire.id, None)
            outcome = SolveOutcome.failed(wire, f"Solver error: the solver process lost state {e}", pid=os.getpid())
        else:
            memory.add(req.id, req.state)

            def cancel(rid=req.id) -> bool:
                drain()
                return rid in cancelled or stop[0]

            previous = engine.result_of(req.previous_id) if delta_base is not None else None
            outcome = engine.run(req, cancel)
            if outcome.targets is not None:
                previous_targets = sent.get(delta_base) if delta_base == req.previous_id else None
                sent[req.id] = outcome.targets
                while len(sent) > ENGINE_CACHE:
                    sent.popitem(last=False)
                if previous is not None and previous_targets is not None:
                    try:
                        outcome, delta = encode_result(outcome, previous, previous_targets)
                    except Exception:  # noqa: BLE001 - a result it cannot take apart goes whole
                        delta = None
        cancelled.discard(wire.id)
        try:
            # the request stays behind: the GUI end has it (and its state may be large)
            results.send((dataclasses.replace(outcome, request=None), delta, engine.stats()))
        except (BrokenPipeError, OSError):
            return
        if not warmed and not requests.poll():
            _warm_up()  # idle: load what a later request would otherwise wait for
            warmed = True


def _warm_up() -> None:
    """Import the baseline models (scipy.interpolate: ~0.2 s) while the process is idle, so the first
    model switch or comparison overlay does not stall on it (the first solve does not wait for it)."""
    import solver.baselines  # noqa: F401


class ProcessEngine:
    """An engine in a child process (started at once, started again when it died)."""

    def __init__(self) -> None:
        self._deltas = 0
        self._child_stats = EngineStats()
        self._start()

    def _start(self) -> None:
        r_req, w_req = os.pipe()
        r_res, w_res = os.pipe()
        r_can, w_can = os.pipe()
        code = ("import sys; from viseme_editor.services.solve.process import _serve; "
                "_serve(int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]))")
        self._proc = subprocess.Popen([sys.executable, "-c", code, str(r_req), str(w_res), str(r_can)],
                                      pass_fds=(r_req, w_res, r_can), stdin=subprocess.DEVNULL)
        for fd in (r_req, w_res, r_can):
            os.close(fd)
        self._requests = Connection(w_req, readable=False)
        self._results = Connection(r_res, writable=False)
        self._cancels = Connection(w_can, readable=False)
        self._memory = _StateMemory()  # in step with the child's
        self._lost = False  # its pipes broke: it is ending (maybe not yet reapable)

    def _restart(self) -> None:
        self._close_pipes()  # a child still running exits when its pipes close
        try:
            self._proc.wait(2.0)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait(2.0)
        self._start()

    @property
    def pid(self) -> int:
        return self._proc.pid

    @property
    def alive(self) -> bool:
        return not self._lost and self._proc.poll() is None

    def stats(self) -> EngineStats:
        return dataclasses.replace(self._child_stats, deltas=self._deltas)

    def run(self, req: SolveRequest, cancelled: Callable[[], bool], base: tuple | None = None) -> SolveOutcome:
        """Solve `req` in the child. base: (result, targets) of the request's previous_id as the caller
        holds them; the child then answers with differences from them (decoded here, exactly)."""
        if not self.alive:  # the solver process died: start another
            self._restart()
        if base is not None and (req.previous_id is None or base[0] is None or base[1] is None):
            base = None
        wire = dataclasses.replace(req, state=self._memory.encode(req.state),
                                   base_state=self._memory.encode(req.base_state))
        ended = SolveOutcome.failed(req, "Solver error: the solver process ended")
        try:
            self._requests.send_bytes(pickle.dumps((wire, req.previous_id if base is not None else None),
                                                   protocol=pickle.HIGHEST_PROTOCOL))
        except (BrokenPipeError, OSError):
            self._lost = True
            return ended
        self._memory.add(req.id, req.state)
        sent_cancel = False
        try:
            while not self._results.poll(0.01):
                if not sent_cancel and cancelled():
                    self._cancels.send(req.id)
                    sent_cancel = True
                if self._proc.poll() is not None:
                    self._lost = True
                    return ended
            outcome, delta, self._child_stats = self._results.recv()
        except (EOFError, BrokenPipeError, OSError):
            self._lost = True
            return ended
        outcome = dataclasses.replace(outcome, request=req)
        if delta is not None:
            outcome = decode_result(outcome, delta, *base)
            self._deltas += 1
        return outcome

    def close(self) -> None:
        for conn, msg in ((self._cancels, None), (self._requests, None)):
            try:
                conn.send(msg)
            except (BrokenPipeError, OSError):
                pass
        try:
            self._proc.wait(3.0)
        except subprocess.TimeoutExpired:
            self._proc.terminate()
            self._proc.wait(2.0)
        self._close_pipes()

    def _close_pipes(self) -> None:
        for conn in (self._requests, self._results, self._cancels):
            conn.close()
