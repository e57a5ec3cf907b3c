"""The spacetime-constraints problem: frames, parameters, targets and limits.

Everything here is plain data with validation; the numerics live in `ipm.py`.
Times are in seconds, frames k = 0..n_frames-1 sit at k / fps, and values are in
the parameter's own units. See README.md ("Solver") for the exact mathematics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

# Tie-break weight lambda of lambda * integral(S''(t)^2 dt), in s^3 (target weights are dimensionless).
# It shifts a target's value by roughly lambda / weight: at 5e-9 s^3 values at targets of weight
# >= 0.005 stay within 1e-3 of a 0..1 range of the exact problem (tests/test_solver_paper.py measures
# it; a weight-0.01 target moves ~4e-4). Smaller values cost iterations and conditioning for nothing.
DEFAULT_SMOOTHING = 5e-9
DEFAULT_RANGE_SIGMAS = 3.0
# Sanity bounds: a clip of more than MAX_FRAMES frames, a frame rate above MAX_FPS or values beyond
# MAX_MAGNITUDE are mistakes (and would overflow the arithmetic), not problems to solve.
MAX_FRAMES = 10_000_000
MAX_FPS = 10_000.0
MAX_MAGNITUDE = 1e12

_PROBLEM_KEYS = {"fps", "n_frames", "parameters", "smoothing"}
_PARAMETER_KEYS = {
    "name", "targets", "accel_limit", "range_sigmas", "rise_limit", "fall_limit",
    "rest_start", "rest_end", "velocity_constraints", "value_bounds", "value_min", "value_max", "silences",
}
_TARGET_KEYS = {"time", "mean", "sigma", "weight", "label"}
_VELOCITY_KEYS = {"time", "min", "max"}
_BOUND_KEYS = {"time", "min", "max"}
_SILENCE_KEYS = {"start", "end", "value", "weight", "damping"}


@dataclass(frozen=True)
class Target:
    """A viseme's pull on one parameter: S(time) should be near mean.

    sigma None means no range limit (only the pull); otherwise |S(time) - mean| <= range_sigmas * sigma.
    """

    time: float
    mean: float
    weight: float = 1.0
    sigma: float | None = None
    label: str = ""


@dataclass(frozen=True)
class VelocityConstraint:
    """One-sided (or two-sided) velocity at a time, units per second: min <= S'(time) <= max."""

    time: float
    min: float | None = None
    max: float | None = None


@dataclass(frozen=True)
class ValueBound:
    """min <= S(time) <= max at one instant (linear interpolation between frames)."""

    time: float
    min: float | None = None
    max: float | None = None


@dataclass(frozen=True)
class Silence:
    """A stretch start..end (s) in which the articulator relaxes to `value` and stays there.

    It adds weight * integral (S - value)^2 dt + damping * integral S'^2 dt over the stretch to the
    objective (sums over its frames / fps; S' from frame differences): a pull towards rest that
    acts all through the silence, and a damping of motion there, so the curve settles onto rest
    without the ringing of an interpolation between sparse rest targets, and holds it. weight is in
    1/s (a stretch of T seconds pulls about like weight * T targets of weight 1), damping in s.
    """

    start: float
    end: float
    value: float
    weight: float = 1.0
    damping: float = 0.0


@dataclass(frozen=True)
class Parameter:
    """One mouth parameter's targets and limits.

    accel_limit: |S''| bound in units/s^2 at every interior frame (None: no bound).
    rise_limit / fall_limit: bounds on S' > 0 and S' < 0 in units/s (None: no bound).
    rest_start / rest_end: value held with zero velocity at the first / last frame.
    value_min / value_max: hard bounds on the value at every frame (a 0..1 parameter cannot leave 0..1:
    lips cannot be closer than touching).
    silences: stretches in which the value relaxes to rest and stays (see Silence).
    """

    name: str
    targets: tuple[Target, ...] = ()
    accel_limit: float | None = None
    range_sigmas: float | None = DEFAULT_RANGE_SIGMAS
    rise_limit: float | None = None
    fall_limit: float | None = None
    rest_start: float | None = None
    rest_end: float | None = None
    velocity_constraints: tuple[VelocityConstraint, ...] = ()
    value_bounds: tuple[ValueBound, ...] = ()
    value_min: float | None = None
    value_max: float | None = None
    silences: tuple[Silence, ...] = ()

    @property
    def limits(self) -> tuple:
        """The whole-clip limits (not the per-time ones), to tell whether two versions differ in them.
        The silences count too: an edit of one is then solved in full, not in a window."""
        return tuple(getattr(self, key) for key in LIMIT_FIELDS) + ((self.silences,) if self.silences else ())


# the Parameter fields that hold whole-clip limits
LIMIT_FIELDS = ("accel_limit", "range_sigmas", "rise_limit", "fall_limit", "rest_start", "rest_end",
                "value_min", "value_max")


@dataclass(frozen=True)
class Problem:
    """A whole solve: all parameters share the frame grid."""

    fps: float
    n_frames: int
    parameters: tuple[Parameter, ...]
    smoothing: float = DEFAULT_SMOOTHING

    def __post_init__(self) -> None:
        object.__setattr__(self, "parameters", tuple(self.parameters))
        _validate_problem(self)
        for par in self.parameters:  # lists given by hand become tuples (hashable, comparable)
            for key in ("targets", "velocity_constraints", "value_bounds", "silences"):
                if not isinstance(getattr(par, key), tuple):
                    object.__setattr__(par, key, tuple(getattr(par, key)))

    @property
    def duration(self) -> float:
        """Time of the last frame, seconds."""
        return (self.n_frames - 1) / self.fps

    @property
    def times(self) -> np.ndarray:
        return np.arange(self.n_frames) / self.fps

    @property
    def parameter_names(self) -> list[str]:
        return [p.name for p in self.parameters]

    def parameter(self, name: str) -> Parameter:
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(name)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "Problem":
        """Build from the JSON form; raises ValueError naming the offending field."""
        if not isinstance(d, Mapping):
            raise ValueError(f"problem: expected an object, got {type(d).__name__}")
        _reject_unknown(d, _PROBLEM_KEYS, "problem")
        for key in ("fps", "n_frames", "parameters"):
            if key not in d:
                raise ValueError(f"problem: missing required field '{key}'")
        fps = _number(d["fps"], "fps")
        n_frames = d["n_frames"]
        if isinstance(n_frames, bool) or not isinstance(n_frames, (int, float)) \
                or (isinstance(n_frames, float) and not math.isfinite(n_frames)) or int(n_frames) != n_frames:
            raise ValueError(f"n_frames: expected an integer, got {n_frames!r}")
        raw_params = d["parameters"]
        if not isinstance(raw_params, Sequence) or isinstance(raw_params, (str, bytes)):
            raise ValueError("parameters: expected a list of parameter objects")
        params = tuple(_parameter_from_dict(p, i) for i, p in enumerate(raw_params))
        smoothing = _number(d.get("smoothing", DEFAULT_SMOOTHING), "smoothing")
        return cls(fps=fps, n_frames=int(n_frames), parameters=params, smoothing=smoothing)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"fps": self.fps, "n_frames": self.n_frames}
        if self.smoothing != DEFAULT_SMOOTHING:
            out["smoothing"] = self.smoothing
        out["parameters"] = [_parameter_to_dict(p) for p in self.parameters]
        return out


# ----------------------------------------------------------------------------- parsing


def _reject_unknown(d: Mapping[str, Any], allowed: set[str], where: str) -> None:
    unknown = sorted(set(d) - allowed, key=str)
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {', '.join(map(repr, unknown))}; allowed: {', '.join(sorted(allowed))}")


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ValueError(f"{where}: expected a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{where}: must be finite, got {value!r}")
    return value


def _optional_number(value: Any, where: str) -> float | None:
    return None if value is None else _number(value, where)


def _object(value: Any, where: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ValueError(f"{where}: expected an object, got {type(value).__name__}")
    return value


def _list(value: Any, where: str) -> Sequence[Any]:
    if not isinstance(value, Sequence) or isinstance(value, (str, bytes)):
        raise ValueError(f"{where}: expected a list")
    return value


def _parameter_from_dict(raw: Any, index: int) -> Parameter:
    where = f"parameters[{index}]"
    raw = _object(raw, where)
    if "name" in raw and isinstance(raw["name"], str):
        where = f"parameter '{raw['name']}'"
    _reject_unknown(raw, _PARAMETER_KEYS, where)
    name = raw.get("name")
    if not isinstance(name, str) or not name:
        raise ValueError(f"{where}: 'name' must be a non-empty string")
    targets = tuple(
        _target_from_dict(t, f"{where} targets[{i}]") for i, t in enumerate(_list(raw.get("targets", []), f"{where} targets"))
    )
    velocities = tuple(
        _interval_from_dict(v, f"{where} velocity_constraints[{i}]", _VELOCITY_KEYS, VelocityConstraint)
        for i, v in enumerate(_list(raw.get("velocity_constraints", []), f"{where} velocity_constraints"))
    )
    bounds = tuple(
        _interval_from_dict(v, f"{where} value_bounds[{i}]", _BOUND_KEYS, ValueBound)
        for i, v in enumerate(_list(raw.get("value_bounds", []), f"{where} value_bounds"))
    )
    silences = tuple(
        _silence_from_dict(v, f"{where} silences[{i}]") for i, v in enumerate(_list(raw.get("silences", []), f"{where} silences"))
    )
    opt = {k: _optional_number(raw.get(k), f"{where} {k}") for k in
           ("accel_limit", "rise_limit", "fall_limit", "rest_start", "rest_end", "value_min", "value_max")}
    range_sigmas = _optional_number(raw.get("range_sigmas", DEFAULT_RANGE_SIGMAS), f"{where} range_sigmas")
    return Parameter(name=name, targets=targets, range_sigmas=range_sigmas,
                     velocity_constraints=velocities, value_bounds=bounds, silences=silences, **opt)


def _silence_from_dict(raw: Any, where: str) -> Silence:
    raw = _object(raw, where)
    _reject_unknown(raw, _SILENCE_KEYS, where)
    for key in ("start", "end", "value"):
        if key not in raw:
            raise ValueError(f"{where}: missing required field '{key}'")
    return Silence(start=_number(raw["start"], f"{where} start"), end=_number(raw["end"], f"{where} end"),
                   value=_number(raw["value"], f"{where} value"),
                   weight=_number(raw.get("weight", 1.0), f"{where} weight"),
                   damping=_number(raw.get("damping", 0.0), f"{where} damping"))


def _target_from_dict(raw: Any, where: str) -> Target:
    raw = _object(raw, where)
    _reject_unknown(raw, _TARGET_KEYS, where)
    for key in ("time", "mean"):
        if key not in raw:
            raise ValueError(f"{where}: missing required field '{key}'")
    label = raw.get("label", "")
    if not isinstance(label, str):
        raise ValueError(f"{where} label: expected a string")
    return Target(
        time=_number(raw["time"], f"{where} time"),
        mean=_number(raw["mean"], f"{where} mean"),
        weight=_number(raw.get("weight", 1.0), f"{where} weight"),
        sigma=_optional_number(raw.get("sigma"), f"{where} sigma"),
        label=label,
    )


def _interval_from_dict(raw: Any, where: str, keys: set[str], cls: type) -> Any:
    raw = _object(raw, where)
    _reject_unknown(raw, keys, where)
    if "time" not in raw:
        raise ValueError(f"{where}: missing required field 'time'")
    return cls(time=_number(raw["time"], f"{where} time"),
               min=_optional_number(raw.get("min"), f"{where} min"),
               max=_optional_number(raw.get("max"), f"{where} max"))


def _parameter_to_dict(p: Parameter) -> dict[str, Any]:
    out: dict[str, Any] = {"name": p.name}
    for key in LIMIT_FIELDS:
        value = getattr(p, key)
        if value is not None or key == "range_sigmas":
            out[key] = value
    out["targets"] = [
        {k: v for k, v in (("time", t.time), ("mean", t.mean), ("sigma", t.sigma), ("weight", t.weight),
                           ("label", t.label)) if v is not None and v != ""}
        for t in p.targets
    ]
    if p.velocity_constraints:
        out["velocity_constraints"] = [_interval_to_dict(v) for v in p.velocity_constraints]
    if p.value_bounds:
        out["value_bounds"] = [_interval_to_dict(v) for v in p.value_bounds]
    if p.silences:
        out["silences"] = [{"start": q.start, "end": q.end, "value": q.value, "weight": q.weight, "damping": q.damping}
                           for q in p.silences]
    return out


def _interval_to_dict(v: VelocityConstraint | ValueBound) -> dict[str, float]:
    return {k: val for k, val in (("time", v.time), ("min", v.min), ("max", v.max)) if val is not None}


# ----------------------------------------------------------------------------- validation


def _check_finite(value: float | None, where: str) -> None:
    if value is None:
        return
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ValueError(f"{where}: expected a number, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{where}: must be finite, got {value!r}")
    if abs(value) > MAX_MAGNITUDE:
        raise ValueError(f"{where}: {value:g} is too large (at most {MAX_MAGNITUDE:g} in magnitude)")


def _check_time(t: float, where: str, duration: float) -> None:
    _check_finite(t, f"{where} time")
    if t < 0 or t > duration + 1e-9:
        raise ValueError(f"{where} time: {t:g} s is outside the clip (0 .. {duration:g} s)")


def _check_interval(lo: float | None, hi: float | None, where: str) -> None:
    _check_finite(lo, f"{where} min")
    _check_finite(hi, f"{where} max")
    if lo is None and hi is None:
        raise ValueError(f"{where}: needs 'min', 'max' or both")
    if lo is not None and hi is not None and lo > hi:
        raise ValueError(f"{where}: min {lo:g} is greater than max {hi:g}")


def _validate_problem(p: Problem) -> None:
    _check_finite(p.fps, "fps")
    if not 0 < p.fps <= MAX_FPS:
        raise ValueError(f"fps: must be > 0 and at most {MAX_FPS:g}, got {p.fps!r}")
    if not isinstance(p.n_frames, (int, np.integer)) or isinstance(p.n_frames, bool) or not 3 <= p.n_frames <= MAX_FRAMES:
        raise ValueError(f"n_frames: must be an integer from 3 to {MAX_FRAMES}, got {p.n_frames!r}")
    _check_finite(p.smoothing, "smoothing")
    if not p.smoothing > 0:
        raise ValueError(f"smoothing: must be > 0 (it makes the problem strictly convex), got {p.smoothing!r}")
    if not p.parameters:
        raise ValueError("parameters: at least one parameter is required")
    for i, par in enumerate(p.parameters):
        if not isinstance(par, Parameter):
            raise ValueError(f"parameters[{i}]: expected a solver.Parameter, got {type(par).__name__}")
    seen: set[str] = set()
    duration = (p.n_frames - 1) / p.fps
    for i, par in enumerate(p.parameters):
        where = f"parameter '{par.name}'" if isinstance(par.name, str) and par.name else f"parameters[{i}]"
        if not isinstance(par.name, str) or not par.name:
            raise ValueError(f"{where}: 'name' must be a non-empty string")
        if par.name in seen:
            raise ValueError(f"{where}: duplicate parameter name")
        seen.add(par.name)
        _validate_parameter(par, where, duration)


def _targets_valid_fast(par: Parameter, duration: float) -> bool:
    """Every target of `par` valid, checked on arrays (a 60 s clip has thousands of targets and the
    editor rebuilds the problem on every drag); False when any doubt remains."""
    from .assemble import target_arrays  # the solver reads the same cached arrays

    ts = par.targets
    if not ts:
        return True
    try:
        if not all(type(t) is Target for t in ts):
            return False
        times, means, weights, sigmas = target_arrays(par)
        has_sigma = np.fromiter((t.sigma is not None for t in ts), bool, len(ts))
    except (TypeError, ValueError):
        return False
    s = sigmas[has_sigma]
    with np.errstate(invalid="ignore"):
        return bool(np.isfinite(times).all() and (times >= 0).all() and (times <= duration + 1e-9).all()
                    and np.isfinite(means).all() and (np.abs(means) <= MAX_MAGNITUDE).all()
                    and ((weights >= 0) & (weights <= 1)).all()
                    and np.isfinite(s).all() and (s >= 0).all() and (s <= MAX_MAGNITUDE).all())


def _validate_parameter(par: Parameter, where: str, duration: float) -> None:
    for key in ("accel_limit", "rise_limit", "fall_limit"):
        value = getattr(par, key)
        _check_finite(value, f"{where} {key}")
        if value is not None and value < 0:
            raise ValueError(f"{where} {key}: must be >= 0, got {value:g}")
    for key in ("rest_start", "rest_end", "value_min", "value_max"):
        _check_finite(getattr(par, key), f"{where} {key}")
    if par.value_min is not None and par.value_max is not None and par.value_min >= par.value_max:
        raise ValueError(f"{where} value_min: {par.value_min:g} must be below value_max {par.value_max:g}")
    for key in ("rest_start", "rest_end"):
        rest = getattr(par, key)
        if rest is not None and ((par.value_min is not None and rest < par.value_min)
                                 or (par.value_max is not None and rest > par.value_max)):
            raise ValueError(f"{where} {key}: {rest:g} is outside value_min .. value_max")
    _check_finite(par.range_sigmas, f"{where} range_sigmas")
    if par.range_sigmas is not None and par.range_sigmas < 0:
        raise ValueError(f"{where} range_sigmas: must be >= 0, got {par.range_sigmas:g}")
    if _targets_valid_fast(par, duration):
        targets = ()  # all checked at once; the loop below only runs to name the culprit
    else:
        targets = par.targets
    for i, t in enumerate(targets):
        tw = f"{where} targets[{i}]"
        _check_time(t.time, tw, duration)
        _check_finite(t.mean, f"{tw} mean")
        _check_finite(t.weight, f"{tw} weight")
        if not 0.0 <= t.weight <= 1.0:
            raise ValueError(f"{tw} weight: must be in [0, 1], got {t.weight:g}")
        _check_finite(t.sigma, f"{tw} sigma")
        if t.sigma is not None and t.sigma < 0:
            raise ValueError(f"{tw} sigma: must be >= 0, got {t.sigma:g}")
    for i, v in enumerate(par.velocity_constraints):
        vw = f"{where} velocity_constraints[{i}]"
        _check_time(v.time, vw, duration)
        _check_interval(v.min, v.max, vw)
    for i, b in enumerate(par.value_bounds):
        bw = f"{where} value_bounds[{i}]"
        _check_time(b.time, bw, duration)
        _check_interval(b.min, b.max, bw)
    for i, q in enumerate(par.silences):
        sw = f"{where} silences[{i}]"
        if not isinstance(q, Silence):
            raise ValueError(f"{sw}: expected a solver.problem.Silence, got {type(q).__name__}")
        _check_time(q.start, f"{sw} start", duration)
        _check_time(q.end, f"{sw} end", duration)
        if q.end < q.start:
            raise ValueError(f"{sw}: end {q.end:g} s is before start {q.start:g} s")
        _check_finite(q.value, f"{sw} value")
        for key in ("weight", "damping"):
            value = getattr(q, key)
            _check_finite(value, f"{sw} {key}")
            if value < 0:
                raise ValueError(f"{sw} {key}: must be >= 0, got {value:g}")
