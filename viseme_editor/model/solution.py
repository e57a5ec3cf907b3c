"""What the views draw of the solve: the latest problem built from the document and the latest result.

The solve runner writes here on the GUI thread; the curve plots and the track read from here.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QObject, Signal

from solver import Problem, SolveResult

# A target missed by more than this (in the parameter's 0..1 units) marks its viseme as relaxed.
RELAXED_TOLERANCE = 1e-4


class Solution(QObject):
    problem_changed = Signal()
    result_changed = Signal()
    status_changed = Signal(str)

    def __init__(self, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self.problem: Problem | None = None
        self.result: SolveResult | None = None
        self.result_problem: Problem | None = None
        self.overlay: SolveResult | None = None
        self.status = ""
        self.error: str | None = None

    def set_problem(self, problem: Problem | None, error: str | None = None) -> None:
        self.problem = problem
        self.error = error
        self.problem_changed.emit()

    def set_result(self, problem: Problem, result: SolveResult, overlay: SolveResult | None) -> None:
        self.result_problem = problem
        self.result = result
        self.overlay = overlay
        self.result_changed.emit()

    def set_status(self, text: str) -> None:
        self.status = text
        self.status_changed.emit(text)

    def relaxed(self, n_keys: int) -> dict[int, list[tuple[str, float, float]]]:
        """Keys the solver could not meet: {key index: [(parameter, missed by, allowed range)]}."""
        out: dict[int, list[tuple[str, float, float]]] = {}
        r, p = self.result, self.result_problem
        if r is None or p is None:
            return out
        for j, par in enumerate(p.parameters):
            tv = r.target_violations[j]
            for i in np.flatnonzero(tv[:n_keys] > RELAXED_TOLERANCE):
                t = par.targets[i]
                allowed = (par.range_sigmas or 0.0) * (t.sigma or 0.0)
                out.setdefault(int(i), []).append((par.name, float(tv[i]), allowed))
        return out
