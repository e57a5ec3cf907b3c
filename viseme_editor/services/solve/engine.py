"""The solve engine: document state in, solver result out. Pure Python (numpy, the solver), no Qt.

`SolveEngine.run(request, cancel)` builds the `solver.Problem` of a frozen `SolveRequest` and solves
it (window or full, see services/solve/runner.py). `ProcessEngine` runs an engine in a child Python
process started with subprocess (not multiprocessing's spawn, which re-imports the caller's main
script): requests, results and cancel ids travel as pickles over three pipes. The child imports
only this module, the solver and the viseme data; it exits when its pipes close.

What crosses the pipes is kept small during a drag: a request names a state the child saw in one of
the last STATE_MEMORY requests instead of sending it again (`_Ref`), and sends the dragged state as
that state plus the keys that differ (`_Delta`); a result whose request started from a result the
GUI holds comes back as the block of the trajectory that differs from it (the rows and columns of
all bitwise-different values), the target violations and plot arrays that differ, and the rest of
the SolveResult (`encode_result` / `decode_result`, exact: decode gives the very same arrays).
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
import time
from collections import OrderedDict
from dataclasses import dataclass
from multiprocessing.connection import Connection
from typing import Any, Hashable

import numpy as np

FULL = "full"
WINDOW = "window"
CANCELLED_ERROR = "cancelled"
CACHE_SIZE = 32  # exact full results kept for undo / redo (GUI side)
ENGINE_CACHE = 12  # problems and warm-start results kept by the engine
# Drag previews: a window of 5 visemes each side and a looser tolerance (the full solve on release is
# exact); measured on a 60 s clip: ~30% faster than the defaults, within 1e-3 of them.
WINDOW_OPTIONS = {"margin_targets": 5, "margin_seconds": 0.2, "tol": 1e-6}
STATE_MEMORY = 16  # states of the last requests both ends of the pipe remember (for _Ref / _Delta)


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
    """Builds problems and solves requests; keeps the last problems and results for warm starts.

    A window request (a drag) whose state differs from its base state only in key times gets its
    problem derived from the base problem (model.problem.moved_keys_problem) instead of a full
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
        self.derived = 0  # problems derived from a base problem (tests, benchmarks)
        self._derived_keys: set = set()
        self.derive_enabled = True
        self.derive_mismatches = 0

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
        from viseme_editor.pipeline.problem import build_document_problem, moved_keys_problem

        key = (state, audio_duration)
        p = self._problems.get(key)
        if p is not None and exact and key in self._derived_keys:
            built = build_document_problem(state, self._viseme_set(state.viseme_set_json), audio_duration)
            if built != p:
                self.derive_mismatches += 1
                self.derive_enabled = False
            else:
                built = p  # the same problem: keep the object (the solver caches per Parameter)
            self._store(key, built, self._times.get(key))
            return built
        if p is not None:
            self._problems.move_to_end(key)
            return p
        vs = self._viseme_set(state.viseme_set_json)
        base_key = (base_state, audio_duration)
        base = self._problems.get(base_key) if base_state is not None and self.derive_enabled else None
        if base is not None:
            try:
                derived = moved_keys_problem(base_state, base, state, vs, audio_duration,
                                             old_times=self._times.get(base_key), restricted=self._restricted)
            except Exception:  # noqa: BLE001 - whatever the derivation trips on, the full build says it properly
                derived = None
            if derived is not None:
                p, times, moved = derived
                self.derived += 1
                for j, changed in moved.items():
                    self._derive_arrays(base.parameters[j], p.parameters[j], changed, times)
                self._store(key, p, times, derived=True)
                return p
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

    def run(self, req: SolveRequest, cancel) -> dict:
        import solver
        from viseme_editor.core.errors import InputError

        t0 = time.perf_counter()
        out: dict[str, Any] = {"pid": os.getpid(), "mode": FULL}
        previous = self._results.get(req.previous_id) if req.previous_id is not None else None
        window = req.mode == WINDOW and previous is not None and req.base_state is not None
        try:
            base = self.problem(req.base_state, req.audio_duration) if window else None
            problem = self.problem(req.state, req.audio_duration, req.base_state if window else None,
                                   exact=req.mode == FULL)
        except (InputError, ValueError) as e:
            out.update(error=f"Cannot solve: {e}", elapsed=time.perf_counter() - t0)
            return out
        if previous is not None and previous.trajectory.shape != (problem.n_frames, len(problem.parameters)):
            previous = None
        try:
            change = None
            if window and previous is not None and base.parameter_names == problem.parameter_names:
                change = _focused(solver.changed_region(base, problem), req.focus, problem)
            if change is not None and not change[0]:
                result, mode = previous, WINDOW  # nothing the solver sees changed
            elif change is not None:
                names, start, end = change
                try:
                    result = solver.solve_window(problem, previous, start, end, parameters=list(names),
                                                 cancel=cancel, **WINDOW_OPTIONS)
                    mode = WINDOW
                except (AssertionError, ValueError, FloatingPointError, np.linalg.LinAlgError):
                    # a window the solver cannot take: solve everything instead
                    result, mode = solver.solve(problem, warm_start=previous, cancel=cancel), FULL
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
                   targets=self.targets(problem), mode=mode, elapsed=time.perf_counter() - t0)
        return out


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


# ----------------------------------------------------------------------------- the wire (process engine)


@dataclass(frozen=True)
class _Ref:
    """The state of request `rid` (both ends remember the last STATE_MEMORY)."""

    rid: int


@dataclass(frozen=True)
class _Delta:
    """The state of request `rid` with the track keys `changes` ((index, VisemeKey), ...) replaced."""

    rid: int
    changes: tuple


class _StateMemory:
    """request id -> state of the last STATE_MEMORY requests, in send order (kept in step on both ends)."""

    def __init__(self) -> None:
        self._states: OrderedDict[int, Any] = OrderedDict()

    def add(self, rid: int, state) -> None:
        self._states[rid] = state
        while len(self._states) > STATE_MEMORY:
            self._states.popitem(last=False)

    def get(self, rid: int):
        return self._states[rid]

    def find(self, state) -> int | None:
        for rid, known in reversed(self._states.items()):
            if known is state:
                return rid
        return None

    def encode(self, state):
        """`state` as _Ref, _Delta (when only a few track keys differ from a remembered state) or itself."""
        if state is None:
            return None
        rid = self.find(state)
        if rid is not None:
            return _Ref(rid)
        for rid, known in reversed(self._states.items()):
            if known.track is state.track or len(known.track) != len(state.track) or not known.track:
                continue
            if any(getattr(known, f.name) is not getattr(state, f.name) and getattr(known, f.name) != getattr(state, f.name)
                   for f in dataclasses.fields(state) if f.name != "track"):
                continue
            changes = tuple((i, k) for i, (a, k) in enumerate(zip(known.track, state.track)) if a is not k)
            if len(changes) <= max(4, len(state.track) // 8):
                return _Delta(rid, changes)
        return state

    def decode(self, token):
        if isinstance(token, _Ref):
            return self.get(token.rid)
        if isinstance(token, _Delta):
            base = self.get(token.rid)
            track = list(base.track)
            for i, k in token.changes:
                track[i] = k
            return dataclasses.replace(base, track=tuple(track))
        return token


def _bits(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    return a.view(np.dtype(f"u{a.dtype.itemsize}")) if a.dtype.itemsize in (1, 2, 4, 8) else a.view(np.uint8)


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """Bitwise equal (NaN equals NaN, -0.0 differs from 0.0)."""
    return a is b or (a.shape == b.shape and a.dtype == b.dtype and bool((_bits(a) == _bits(b)).all()))


def encode_result(out: dict, previous, previous_targets: Targets) -> dict:
    """`out` (SolveEngine.run's answer) with its result and targets as differences from `previous`
    (the result the request started from) and `previous_targets` (the targets sent with it)."""
    r, tg = out.get("result"), out.get("targets")
    if r is None or tg is None or previous is None or previous_targets is None \
            or r.trajectory.shape != previous.trajectory.shape or r.trajectory.dtype != previous.trajectory.dtype \
            or tuple(r.parameter_names) != tuple(previous.parameter_names) or tg.names != previous_targets.names \
            or len(r.target_violations) != len(previous.target_violations):
        return out
    new, old = np.ascontiguousarray(r.trajectory), np.ascontiguousarray(previous.trajectory)
    if new.ndim != 2 or new.dtype.itemsize not in (1, 2, 4, 8):
        return out
    differ = _bits(new) != _bits(old)
    rows, cols = np.flatnonzero(differ.any(axis=1)), np.flatnonzero(differ.any(axis=0))
    lo, hi = (int(rows[0]), int(rows[-1]) + 1) if len(rows) else (0, 0)
    block = new[lo:hi][:, cols].copy()
    violations = tuple(None if _same(a, b) else a for a, b in zip(r.target_violations, previous.target_violations))
    fields = []
    for now, before in ((tg.times, previous_targets.times), (tg.means, previous_targets.means),
                        (tg.ranges, previous_targets.ranges)):
        fields.append(tuple(None if _same(a, b) else a for a, b in zip(now, before)))
    delta = {"lo": lo, "hi": hi, "cols": cols, "block": block, "violations": violations, "targets": tuple(fields)}
    return dict(out, result=dataclasses.replace(r, trajectory=None, target_violations=None), targets=None,
                delta=delta)


def decode_result(out: dict, previous, previous_targets: Targets) -> dict:
    """The inverse of encode_result, given the same previous result and targets."""
    delta = out.get("delta")
    if delta is None:
        return out
    trajectory = previous.trajectory.copy()
    trajectory[delta["lo"]:delta["hi"], delta["cols"]] = delta["block"]
    violations = tuple(b if a is None else a for a, b in zip(delta["violations"], previous.target_violations))
    arrays = [tuple(b if a is None else a for a, b in zip(now, before))
              for now, before in zip(delta["targets"], (previous_targets.times, previous_targets.means,
                                                        previous_targets.ranges))]
    result = dataclasses.replace(out["result"], trajectory=trajectory, target_violations=violations)
    out = {k: v for k, v in out.items() if k != "delta"}
    out.update(result=result, targets=Targets(previous_targets.names, *arrays))
    return out


def _serve(request_fd: int, result_fd: int, cancel_fd: int) -> None:
    """The child process: requests in, plain results out; ids on the cancel pipe abandon a request."""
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
        try:
            req = dataclasses.replace(wire, state=memory.decode(wire.state), base_state=memory.decode(wire.base_state))
        except KeyError as e:  # cannot happen while both ends keep the same memory
            memory.add(wire.id, None)
            out = {"error": f"Solver error: the solver process lost state {e}", "elapsed": 0.0, "pid": os.getpid()}
        else:
            memory.add(req.id, req.state)

            def cancel(rid=req.id) -> bool:
                drain()
                return rid in cancelled or stop[0]

            previous = engine._results.get(req.previous_id) if delta_base is not None else None
            out = engine.run(req, cancel)
            if out.get("targets") is not None:
                previous_targets = sent.get(delta_base) if delta_base == req.previous_id else None
                sent[req.id] = out["targets"]
                while len(sent) > ENGINE_CACHE:
                    sent.popitem(last=False)
                if previous is not None and previous_targets is not None:
                    try:
                        out = encode_result(out, previous, previous_targets)
                    except Exception:  # noqa: BLE001 - a result it cannot take apart goes whole
                        pass
        cancelled.discard(wire.id)
        try:
            results.send(out)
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
    """An engine in a child process (started once)."""

    def __init__(self) -> None:
        r_req, w_req = os.pipe()
        r_res, w_res = os.pipe()
        r_can, w_can = os.pipe()
        code = ("import sys; from viseme_editor.services.solve.engine import _serve; "
                "_serve(int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]))")
        self._proc = subprocess.Popen([sys.executable, "-c", code, str(r_req), str(w_res), str(r_can)],
                                      pass_fds=(r_req, w_res, r_can), stdin=subprocess.DEVNULL)
        for fd in (r_req, w_res, r_can):
            os.close(fd)
        self._requests = Connection(w_req, readable=False)
        self._results = Connection(r_res, writable=False)
        self._cancels = Connection(w_can, readable=False)
        self._memory = _StateMemory()
        self.deltas = 0  # results that came as differences (tests, benchmarks)
        self.pid = self._proc.pid

    @property
    def alive(self) -> bool:
        return self._proc.poll() is None

    @staticmethod
    def _base(req: SolveRequest, base: tuple | None) -> tuple | None:
        if base is not None and (req.previous_id is None or base[0] is None or base[1] is None):
            return None
        return base

    def send(self, req: SolveRequest, base: tuple | None = None, max_bytes: int | None = None) -> bool:
        """Send `req` to the child (without waiting for it); False (nothing sent) when its message
        would be longer than max_bytes. base: see run()."""
        import pickle

        base = self._base(req, base)
        wire = dataclasses.replace(req, state=self._memory.encode(req.state),
                                   base_state=self._memory.encode(req.base_state), cache_key=None)
        data = pickle.dumps((wire, req.previous_id if base is not None else None), protocol=pickle.HIGHEST_PROTOCOL)
        if max_bytes is not None and len(data) > max_bytes:
            return False
        self._requests.send_bytes(data)
        self._memory.add(req.id, req.state)
        return True

    def run(self, req: SolveRequest, cancelled, base: tuple | None = None) -> dict:
        """Solve `req` in the child. base: (result, targets) of the request's previous_id as the caller
        holds them; the child then answers with differences from them (decoded here)."""
        self.send(req, base)
        return self.wait(req, cancelled, base)

    def wait(self, req: SolveRequest, cancelled, base: tuple | None = None) -> dict:
        """The answer to `req` (sent with send() and the same base)."""
        base = self._base(req, base)
        sent_cancel = False
        while not self._results.poll(0.01):
            if cancelled() and not sent_cancel:
                self._cancels.send(req.id)
                sent_cancel = True
            if self._proc.poll() is not None:
                return {"error": "Solver error: the solver process ended", "elapsed": 0.0, "pid": 0}
        out = self._results.recv()
        if "delta" in out:
            out = decode_result(out, *base)
            self.deltas += 1
        return out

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
        for conn in (self._requests, self._results, self._cancels):
            conn.close()
