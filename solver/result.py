"""The frozen outcome of a solve."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

# Status values. `relaxed`: the hard limits conflicted; the elastic solution is returned and
# `violations` say which limits were missed and by how much. Every status carries a finite trajectory.
OPTIMAL = "optimal"
RELAXED = "relaxed"
CANCELLED = "cancelled"
MAX_ITERATIONS = "max_iterations"
INACCURATE = "inaccurate"


@dataclass(frozen=True)
class Violation:
    """A soft limit the solution could not meet: `amount` in the parameter's units (per second for velocity)."""

    parameter: str
    kind: str  # "range" | "rest_start" | "rest_end" | "velocity" | "value_bound"
    index: int  # index into the parameter's targets / velocity_constraints / value_bounds (0 for rest)
    time: float
    amount: float

    def to_dict(self) -> dict[str, Any]:
        return {"parameter": self.parameter, "kind": self.kind, "index": self.index,
                "time": self.time, "amount": self.amount}


@dataclass(frozen=True)
class SolveResult:
    """Trajectories (n_frames x n_params) and how they were reached.

    target_violations[j][i] is how far target i of parameter j lies outside its +-range_sigmas*sigma
    band (0 when met). `objective` is the paper's sum_i w_i (S(t_i) - mean_i)^2 over all parameters;
    `smoothing_objective` the tie-break term; `residual` the largest scaled KKT residual.
    """

    trajectory: np.ndarray
    parameter_names: tuple[str, ...]
    fps: float
    status: str
    message: str
    iterations: int
    objective: float
    smoothing_objective: float
    residual: float
    target_violations: tuple[np.ndarray, ...]
    violations: tuple[Violation, ...] = ()
    solve_time: float = 0.0
    # solve_window only: the frames (first, last) that were re-solved; everything else is the previous result
    window: tuple[int, int] | None = None
    # Internal state for warm starts (scaled slacks and duals per constraint row); not part of to_dict.
    warm: Any = field(default=None, repr=False, compare=False)

    @property
    def success(self) -> bool:
        return self.status in (OPTIMAL, RELAXED)

    @property
    def times(self) -> np.ndarray:
        return np.arange(self.trajectory.shape[0]) / self.fps

    def curve(self, name: str) -> np.ndarray:
        return self.trajectory[:, self.parameter_names.index(name)]

    def to_dict(self) -> dict[str, Any]:
        return {
            "status": self.status,
            "message": self.message,
            "iterations": self.iterations,
            "objective": self.objective,
            "smoothing_objective": self.smoothing_objective,
            "residual": self.residual if np.isfinite(self.residual) else None,
            "solve_time": self.solve_time,
            "fps": self.fps,
            "n_frames": int(self.trajectory.shape[0]),
            "parameters": list(self.parameter_names),
            "curves": {name: self.trajectory[:, j].tolist() for j, name in enumerate(self.parameter_names)},
            "target_violations": {name: self.target_violations[j].tolist()
                                  for j, name in enumerate(self.parameter_names)},
            "violations": [v.to_dict() for v in self.violations],
            **({"window": list(self.window)} if self.window is not None else {}),
        }
