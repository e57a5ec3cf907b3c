"""What the views draw of the solve: the targets of the latest applied problem and its result.

The solve runner writes here on the GUI thread; the curve plots and the track read from here.
`targets` (services.solve_runner.Targets) holds per parameter the target times, means and +- ranges
in track order; `result` is a solver.SolveResult whose trajectory belongs to those targets.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QObject, Signal

# A target missed by more than this (in the parameter's 0..1 units) marks its viseme as relaxed.
RELAXED_TOLERANCE = 1e-4


class Solution(QObject):
    problem_changed = Signal()
    result_changed = Signal()
    status_changed = Signal(str)

    def __init__(self, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self.targets = None
        self.result = None
        self.overlay = None
        self.status = ""

    def set_targets(self, targets) -> None:
        self.targets = targets
        self.problem_changed.emit()

    def set_result(self, targets, result, overlay) -> None:
        self.targets = targets
        self.result = result
        self.overlay = overlay
        self.result_changed.emit()

    def set_status(self, text: str) -> None:
        self.status = text
        self.status_changed.emit(text)

    def relaxed(self, n_keys: int) -> dict[int, list[tuple[str, float, float]]]:
        """Keys the solver could not meet: {key index: [(parameter, missed by, allowed range)]}."""
        out: dict[int, list[tuple[str, float, float]]] = {}
        r, tg = self.result, self.targets
        if r is None or tg is None:
            return out
        for j, name in enumerate(r.parameter_names):
            tv = r.target_violations[j]
            ranges = tg.ranges[tg.names.index(name)] if name in tg.names else np.zeros(len(tv))
            for i in np.flatnonzero(tv[:n_keys] > RELAXED_TOLERANCE):
                out.setdefault(int(i), []).append((name, float(tv[i]), float(ranges[i]) if i < len(ranges) else 0.0))
        return out
