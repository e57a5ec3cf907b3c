"""What the views draw of the solve: the targets of the latest applied problem and its result.

The solve runner writes here on the GUI thread; the curve plots and the track read from here.
`targets` (services.solve.engine.Targets) holds per parameter the target times, means and +- ranges
in track order; `result` is a solver.SolveResult whose trajectory belongs to those targets.
Results derived from them (which keys the solver relaxed) are computed once per applied result
and cached here, so every view reads the same answer whatever order it hears of the result in.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QObject, Signal

# A target missed by more than this (in the parameter's 0..1 units) marks its viseme as relaxed.
RELAXED_TOLERANCE = 1e-4

Misses = dict[int, tuple[tuple[str, float, float], ...]]


class Solution(QObject):
    result_changed = Signal()
    status_changed = Signal(str)

    def __init__(self, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self.targets = None
        self.result = None
        self.overlay = None
        self.status = ""
        self._relaxed: Misses | None = None  # of (targets, result); None until asked
        self._relaxed_by_parameter: dict[str, tuple[int, ...]] | None = None

    def set_result(self, targets, result, overlay) -> None:
        self.targets = targets
        self.result = result
        self.overlay = overlay
        self._relaxed = self._relaxed_by_parameter = None
        self.result_changed.emit()

    def set_status(self, text: str) -> None:
        self.status = text
        self.status_changed.emit(text)

    @property
    def relaxed_keys(self) -> Misses:
        """Keys the solver could not meet: {key index: ((parameter, missed by, allowed range), ...)},
        indices of the applied problem's track (a result older than the track may name keys past
        its end: views skip those)."""
        if self._relaxed is None:
            self._relaxed = _relaxed(self.result, self.targets)
        return self._relaxed

    @property
    def relaxed_by_parameter(self) -> dict[str, tuple[int, ...]]:
        """The relaxed keys per parameter: {parameter: (key index, ...)}."""
        if self._relaxed_by_parameter is None:
            by_name: dict[str, list[int]] = {}
            for i, misses in self.relaxed_keys.items():
                for name, _, _ in misses:
                    by_name.setdefault(name, []).append(i)
            self._relaxed_by_parameter = {name: tuple(keys) for name, keys in by_name.items()}
        return self._relaxed_by_parameter


def _relaxed(result, targets) -> Misses:
    out: dict[int, list[tuple[str, float, float]]] = {}
    if result is None or targets is None:
        return {}
    for j, name in enumerate(result.parameter_names):
        tv = result.target_violations[j]
        ranges = targets.ranges[targets.names.index(name)] if name in targets.names else np.zeros(len(tv))
        for i in np.flatnonzero(tv > RELAXED_TOLERANCE):
            out.setdefault(int(i), []).append((name, float(tv[i]), float(ranges[i]) if i < len(ranges) else 0.0))
    return {i: tuple(misses) for i, misses in out.items()}
