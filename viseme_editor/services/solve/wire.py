"""What crosses the pipes between the GUI's process and the solver process, kept small during a drag.

Requests: a state the child saw in one of the last STATE_MEMORY requests is named instead of sent
again (`_Ref`); a dragged state goes as such a state plus the track keys that differ (`_Delta`).
Both ends keep a `_StateMemory` in step (every request sent is remembered on both sides).

Results: an outcome whose request started from a result the GUI holds comes back as the block of
the trajectory that differs from it (the rows and columns of all bitwise-different values), the
target violations and plot arrays that differ, and the rest of the SolveResult (`encode_result` /
`decode_result`, exact: decoding gives the very same arrays). Pure Python and numpy, no Qt.
"""

from __future__ import annotations

import dataclasses
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

import numpy as np

from viseme_editor.services.solve.engine import SolveOutcome, Targets

STATE_MEMORY = 16  # states of the last requests both ends of the pipe remember (for _Ref / _Delta)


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
            if known is None or known.track is state.track or len(known.track) != len(state.track) or not known.track:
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


@dataclass(frozen=True)
class ResultDelta:
    """A result and its targets as differences from the ones its request started from."""

    lo: int  # trajectory rows lo:hi, columns `cols`, hold `block`; the rest is the previous trajectory's
    hi: int
    cols: np.ndarray
    block: np.ndarray
    violations: tuple  # per parameter: the new target violations, or None where they did not change
    targets: tuple  # (times, means, ranges), each per parameter: the new array or None (unchanged)


def _bits(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    return a.view(np.dtype(f"u{a.dtype.itemsize}")) if a.dtype.itemsize in (1, 2, 4, 8) else a.view(np.uint8)


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """Bitwise equal (NaN equals NaN, -0.0 differs from 0.0)."""
    return a is b or (a.shape == b.shape and a.dtype == b.dtype and bool((_bits(a) == _bits(b)).all()))


def encode_result(outcome: SolveOutcome, previous, previous_targets: Targets | None
                  ) -> tuple[SolveOutcome, ResultDelta | None]:
    """`outcome` with its result and targets as differences from `previous` (the result the request
    started from) and `previous_targets` (the targets sent with it): (outcome without the arrays,
    delta); (outcome, None) when it goes whole."""
    r, tg = outcome.result, outcome.targets
    if r is None or tg is None or previous is None or previous_targets is None \
            or r.trajectory.shape != previous.trajectory.shape or r.trajectory.dtype != previous.trajectory.dtype \
            or tuple(r.parameter_names) != tuple(previous.parameter_names) or tg.names != previous_targets.names \
            or len(r.target_violations) != len(previous.target_violations):
        return outcome, None
    new, old = np.ascontiguousarray(r.trajectory), np.ascontiguousarray(previous.trajectory)
    if new.ndim != 2 or new.dtype.itemsize not in (1, 2, 4, 8):
        return outcome, None
    differ = _bits(new) != _bits(old)
    rows, cols = np.flatnonzero(differ.any(axis=1)), np.flatnonzero(differ.any(axis=0))
    lo, hi = (int(rows[0]), int(rows[-1]) + 1) if len(rows) else (0, 0)
    block = new[lo:hi][:, cols].copy()
    violations = tuple(None if _same(a, b) else a for a, b in zip(r.target_violations, previous.target_violations))
    fields = tuple(tuple(None if _same(a, b) else a for a, b in zip(now, before))
                   for now, before in ((tg.times, previous_targets.times), (tg.means, previous_targets.means),
                                       (tg.ranges, previous_targets.ranges)))
    stripped = dataclasses.replace(outcome, result=dataclasses.replace(r, trajectory=None, target_violations=None),
                                   targets=None)
    return stripped, ResultDelta(lo, hi, cols, block, violations, fields)


def decode_result(outcome: SolveOutcome, delta: ResultDelta | None, previous, previous_targets: Targets | None
                  ) -> SolveOutcome:
    """The inverse of encode_result, given the same previous result and targets."""
    if delta is None:
        return outcome
    trajectory = previous.trajectory.copy()
    trajectory[delta.lo:delta.hi, delta.cols] = delta.block
    violations = tuple(b if a is None else a for a, b in zip(delta.violations, previous.target_violations))
    arrays = [tuple(b if a is None else a for a, b in zip(now, before))
              for now, before in zip(delta.targets, (previous_targets.times, previous_targets.means,
                                                     previous_targets.ranges))]
    result = dataclasses.replace(outcome.result, trajectory=trajectory, target_violations=violations)
    return dataclasses.replace(outcome, result=result, targets=Targets(previous_targets.names, *arrays))
