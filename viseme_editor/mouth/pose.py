"""The 2D mouth as a pure function of the mouth-parameter vector. numpy only: no Qt here.

    from viseme_editor.mouth import mouth_pose
    pose = mouth_pose({"jaw_open": 0.8, "lip_aperture": 0.8})     # missing parameters take their rest value
    pose.inner          # (n, 2) polygon of the mouth opening (zero area when the lips touch)
    pose.upper_lip, pose.lower_lip, pose.upper_teeth, pose.lower_teeth, pose.tongue, pose.jaw

Coordinates: a frontal view in "mouth units", x to the right, y *down* (as in Qt); the mouth centre
at rest is near (0, 0) and the half-width of a relaxed mouth is about 1. The upper incisors are
fixed to the skull: their cutting edge is the line y = 0. A renderer maps the box returned by
:func:`view_box` onto its widget.

The parameters (resources/visemes/parameters.json, all 0..1, values outside are clipped) drive:

* ``lip_width`` widens and ``lip_protrusion`` narrows the distance between the lip corners;
  protrusion also pulls the inner opening into a small round hole (rounded vowels UW OW W) and
  thickens the lips (they are pushed forward).
* ``lip_aperture`` opens the lips. Below ``CLOSED_APERTURE`` (0.02, the builder's closure bound at
  bilabials) the lips touch exactly: the inner edges coincide and the opening has zero area.
* ``jaw_open`` drops the lower teeth, the chin and part of the lips' meeting line, and lets the
  lips open further.
* ``lower_lip_tuck`` draws the lower lip up under the upper incisors (F V): its inner edge rises
  above the incisal edge, so a renderer that draws the upper teeth over the lower lip (as
  ``viseme_editor.mouth.render`` does) shows the lip under the teeth; the lip also rolls in (thinner).
* ``upper_lip_raise`` lifts the upper lip's inner edge to show the upper teeth.
* ``lip_press`` thins the lips (it only shows when they are closed).
* ``tongue_tip`` raises the tip towards the upper teeth, ``tongue_out`` pushes it between the
  teeth, ``tongue_back`` raises the dorsum (a broad hump that fills the back of the cavity).

Every edge is sampled on one x grid (``pose.xs``), so geometry can be checked column by column:
``pose.lower_inner_y - pose.upper_inner_y`` is the vertical opening at each x (0 = touching).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

__all__ = [
    "PARAMETER_NAMES", "REST", "CLOSED_APERTURE", "MouthPose", "mouth_pose", "polygon_area", "view_box",
    "as_vector",
]

# The parameter space of resources/visemes/parameters.json (tests check these against the file).
PARAMETER_NAMES: tuple[str, ...] = (
    "jaw_open", "lip_aperture", "lip_width", "lip_protrusion", "lower_lip_tuck", "upper_lip_raise",
    "lip_press", "tongue_tip", "tongue_out", "tongue_back",
)
REST: Mapping[str, float] = {
    "jaw_open": 0.08, "lip_aperture": 0.0, "lip_width": 0.5, "lip_protrusion": 0.1, "lower_lip_tuck": 0.0,
    "upper_lip_raise": 0.0, "lip_press": 0.0, "tongue_tip": 0.1, "tongue_out": 0.0, "tongue_back": 0.3,
}
# Lip apertures at or below this are drawn closed: the builder bounds lip_aperture <= 0.02 at a
# bilabial's target time (lips closed), and the solver's curves can undershoot 0 slightly.
CLOSED_APERTURE = 0.02

N_EDGE = 41  # samples per lip edge (odd: one sample at x = 0)

# Teeth (mouth units). The upper incisal edge is y = 0.
UPPER_TEETH_HALF_WIDTH = 0.50
UPPER_TEETH_TOP = -0.40
LOWER_TEETH_HALF_WIDTH = 0.44
TEETH_HEIGHT = 0.36
JAW_DROP = 0.62          # lower teeth displacement at jaw_open = 1
MAX_GAP = 0.95           # lip opening at lip_aperture = 1 (before the jaw cap)


def _lerp(a, b, t):
    return a + (b - a) * t


def as_vector(values: Mapping[str, float] | Sequence[float] | np.ndarray,
              names: Sequence[str] | None = None) -> np.ndarray:
    """The parameter values in PARAMETER_NAMES order, clipped to 0..1 (missing names: their rest value).

    ``values`` is a mapping name -> value, or a sequence aligned with ``names`` (default
    PARAMETER_NAMES). Names this mouth does not draw are ignored; non-finite values are errors.
    """
    if isinstance(values, Mapping):
        lookup = dict(values)
    else:
        arr = np.asarray(values, dtype=float).ravel()
        names = PARAMETER_NAMES if names is None else tuple(names)
        if arr.shape[0] != len(names):
            raise ValueError(f"values has {arr.shape[0]} entries but names has {len(names)}")
        lookup = dict(zip(names, arr.tolist()))
    out = np.empty(len(PARAMETER_NAMES))
    for i, n in enumerate(PARAMETER_NAMES):
        v = float(lookup.get(n, REST[n]))
        if not np.isfinite(v):
            raise ValueError(f"values: parameter {n!r} is not a finite number ({v!r})")
        out[i] = min(1.0, max(0.0, v))
    return out


@dataclass(frozen=True, eq=False)
class MouthPose:
    """Shapes of one mouth pose (see the module docstring for the coordinates). Arrays are read-only.

    Edges (all over ``xs``, from the left corner -half_width to the right corner +half_width):
    ``upper_outer_y`` (top of the upper lip), ``upper_inner_y`` (its inner edge), ``lower_inner_y``
    (inner edge of the lower lip), ``lower_outer_y`` (bottom of the lower lip).
    Polygons ((n, 2), closed implicitly): ``outer`` (both lips), ``inner`` (the opening), ``upper_lip``,
    ``lower_lip``, ``upper_teeth``, ``lower_teeth``, ``tongue``; ``jaw`` is an open polyline (the chin).
    """

    values: np.ndarray
    xs: np.ndarray
    upper_outer_y: np.ndarray
    upper_inner_y: np.ndarray
    lower_inner_y: np.ndarray
    lower_outer_y: np.ndarray
    inner_half_width: float
    upper_teeth: np.ndarray
    lower_teeth: np.ndarray
    tongue: np.ndarray
    jaw: np.ndarray
    key: tuple = field(repr=False, default=())

    # ---- derived shapes

    @property
    def half_width(self) -> float:
        return float(self.xs[-1])

    @property
    def outer(self) -> np.ndarray:
        top = np.column_stack([self.xs, self.upper_outer_y])
        bottom = np.column_stack([self.xs[::-1], self.lower_outer_y[::-1]])
        return np.vstack([top, bottom[1:-1]])

    @property
    def inner(self) -> np.ndarray:
        m = np.abs(self.xs) <= self.inner_half_width + 1e-12
        xs = self.xs[m]
        top = np.column_stack([xs, self.upper_inner_y[m]])
        bottom = np.column_stack([xs[::-1], self.lower_inner_y[m][::-1]])
        return np.vstack([top, bottom[1:-1]])

    @property
    def upper_lip(self) -> np.ndarray:
        return np.vstack([np.column_stack([self.xs, self.upper_outer_y]),
                          np.column_stack([self.xs[::-1], self.upper_inner_y[::-1]])[1:-1]])

    @property
    def lower_lip(self) -> np.ndarray:
        return np.vstack([np.column_stack([self.xs, self.lower_inner_y]),
                          np.column_stack([self.xs[::-1], self.lower_outer_y[::-1]])[1:-1]])

    @property
    def opening(self) -> np.ndarray:
        """Vertical gap between the lips' inner edges at each x of ``xs`` (0 where they touch)."""
        return self.lower_inner_y - self.upper_inner_y

    @property
    def opening_area(self) -> float:
        return float(np.trapezoid(self.opening, self.xs)) if hasattr(np, "trapezoid") else float(
            np.trapz(self.opening, self.xs))

    @property
    def opening_width(self) -> float:
        """Width of the part of the opening where the lips are apart (0 when closed)."""
        apart = self.xs[self.opening > 1e-9]
        return float(apart[-1] - apart[0]) if apart.size else 0.0

    @property
    def opening_height(self) -> float:
        return float(self.opening.max())

    @property
    def incisal_edge(self) -> float:
        """y of the upper teeth's cutting edge (their lowest point)."""
        return float(self.upper_teeth[:, 1].max())

    def at_centre(self, edge: np.ndarray) -> float:
        return float(edge[len(self.xs) // 2])

    def parameter(self, name: str) -> float:
        return float(self.values[PARAMETER_NAMES.index(name)])

    def __eq__(self, other: object) -> bool:
        return isinstance(other, MouthPose) and self.key == other.key

    def __hash__(self) -> int:
        return hash(self.key)


def polygon_area(poly: np.ndarray) -> float:
    """Unsigned area of a simple polygon given as (n, 2) vertices (shoelace formula)."""
    p = np.asarray(poly, dtype=float)
    if p.shape[0] < 3:
        return 0.0
    x, y = p[:, 0], p[:, 1]
    return float(abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2.0)


def view_box() -> tuple[float, float, float, float]:
    """(left, top, width, height) in mouth units that holds every pose, the chin included."""
    return (-1.7, -1.0, 3.4, 2.6)


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=float)
    a.setflags(write=False)
    return a


def _rounded_rect(x0, x1, y0, y1, r_top, r_bottom, n=6) -> np.ndarray:
    """A rectangle (y down) with separate corner radii at the top and the bottom, as a polygon."""
    pts = []

    def arc(cx, cy, r, a0, a1):
        for a in np.linspace(a0, a1, n):
            pts.append((cx + r * np.cos(a), cy + r * np.sin(a)))

    # clockwise on screen (y down): top-left, top-right, bottom-right, bottom-left
    arc(x0 + r_top, y0 + r_top, r_top, np.pi, 1.5 * np.pi)
    arc(x1 - r_top, y0 + r_top, r_top, 1.5 * np.pi, 2 * np.pi)
    arc(x1 - r_bottom, y1 - r_bottom, r_bottom, 0.0, 0.5 * np.pi)
    arc(x0 + r_bottom, y1 - r_bottom, r_bottom, 0.5 * np.pi, np.pi)
    return np.array(pts)


def mouth_pose(values: Mapping[str, float] | Sequence[float] | np.ndarray,
               names: Sequence[str] | None = None) -> MouthPose:
    """The mouth shapes for one parameter vector (a mapping, or a sequence aligned with ``names``)."""
    v = as_vector(values, names)
    jaw, aperture, width, protrusion, tuck, raise_, press, tip, out, back = v

    drop = JAW_DROP * jaw
    # corners: spreading widens, rounding narrows
    w = 0.78 + 0.42 * width - 0.30 * protrusion
    # lip opening: closed at or below CLOSED_APERTURE; the jaw bounds how far the lips can part
    gap = MAX_GAP * max(0.0, aperture - CLOSED_APERTURE) / (1.0 - CLOSED_APERTURE)
    gap = min(gap, 0.25 + 1.2 * drop)
    # the opening narrows to a round hole as the lips protrude
    round_ = protrusion ** 0.7
    w_in = _lerp(w - 0.06, max(0.75 * gap, 0.06), round_)
    w_in = float(min(max(w_in, 0.05), w - 0.04))
    # where the lips meet: follows the jaw part way; spread lips lift the corners (a slight smile)
    y_meet = 0.03 + 0.30 * drop
    smile = 0.10 * (width - 0.5) - 0.05 * protrusion

    xs = np.linspace(-w, w, N_EDGE)
    xs[N_EDGE // 2] = 0.0
    u = xs / w
    y_line = y_meet - smile * u ** 2                     # meeting line of closed lips
    ui = np.clip(xs / w_in, -1.0, 1.0)
    expo = _lerp(0.85, 0.5, round_)                     # 0.5: elliptical (round) opening
    prof = np.where(np.abs(xs) < w_in, (1.0 - ui ** 2).clip(0.0) ** expo, 0.0)

    up_share = 0.32
    lift = 0.40 * raise_ * np.where(np.abs(xs) < w_in, (1.0 - ui ** 2).clip(0.0) ** 0.4, 0.0)
    upper_inner = y_line - up_share * gap * prof - lift * (gap > 0 or tuck > 0.05)
    lower_inner = y_line + (1.0 - up_share) * gap * prof
    # tuck: the lower lip's inner edge rises to above the upper incisal edge (lip under the teeth)
    if tuck > 0.0:
        tuck_target = -0.07 + 0.05 * u ** 2
        blend = tuck * np.where(np.abs(xs) < w, (1.0 - u ** 2).clip(0.0) ** 0.3, 0.0)
        lower_inner = _lerp(lower_inner, tuck_target, blend)
    lower_inner = np.maximum(lower_inner, upper_inner)

    thick_u = 0.20 * (1.0 + 0.6 * protrusion) * (1.0 - 0.45 * press)
    thick_l = 0.27 * (1.0 + 0.5 * protrusion) * (1.0 - 0.40 * press) * (1.0 - 0.35 * tuck)
    taper = (1.0 - u ** 2).clip(0.0)
    # cupid's bow: two peaks either side of a small dip at the centre
    bow = 1.0 + 0.16 * np.exp(-((np.abs(u) - 0.24) / 0.13) ** 2) - 0.10 * np.exp(-(u / 0.09) ** 2)
    upper_outer = upper_inner - thick_u * taper ** 0.55 * bow
    # the corners' outer edges stay on the meeting line, so both lips close at the corners
    lower_outer = lower_inner + thick_l * taper ** 0.5

    # teeth: the upper set is fixed, the lower set moves with the jaw
    y_lt = -0.05 + drop
    upper_teeth = _rounded_rect(-UPPER_TEETH_HALF_WIDTH, UPPER_TEETH_HALF_WIDTH, UPPER_TEETH_TOP, 0.0, 0.02, 0.06)
    lower_teeth = _rounded_rect(-LOWER_TEETH_HALF_WIDTH, LOWER_TEETH_HALF_WIDTH, y_lt, y_lt + TEETH_HEIGHT, 0.06, 0.02)

    # tongue: a tip hump (tongue_tip, tongue_out) and a broad dorsum (tongue_back), filled down to the floor
    floor = max(y_lt + TEETH_HEIGHT, float(lower_outer.max())) + 0.05   # hidden below the lower lip
    tx = np.linspace(-0.75, 0.75, 21)
    tip_top = _lerp(y_lt + 0.14, 0.04, tip)
    tip_top = _lerp(tip_top, 0.5 * (0.0 + y_lt), out) if out > 0 else tip_top
    tip_half = 0.30 + 0.12 * out
    tip_curve = tip_top + 0.35 * (tx / tip_half) ** 2
    dorsum_top = _lerp(lower_inner.max() + 0.05, y_meet - 0.02, back)
    dorsum_curve = dorsum_top + 0.25 * (tx / 0.75) ** 2
    top = np.minimum(tip_curve, dorsum_curve)
    tongue = np.vstack([np.column_stack([tx, top]), [[0.75, floor], [-0.75, floor]]])

    # jaw / chin line, below the lower lip
    jx = np.linspace(-1.55, 1.55, 21)
    chin_y = 1.02 + drop
    jaw_line = np.column_stack([jx, 0.25 + 0.7 * drop + (chin_y - 0.25 - 0.7 * drop) * np.cos(jx / 1.55 * np.pi / 2) ** 0.8])

    key = tuple(np.round(v, 9).tolist())
    return MouthPose(
        values=_readonly(v), xs=_readonly(xs), upper_outer_y=_readonly(upper_outer),
        upper_inner_y=_readonly(upper_inner), lower_inner_y=_readonly(lower_inner),
        lower_outer_y=_readonly(lower_outer), inner_half_width=w_in,
        upper_teeth=_readonly(upper_teeth), lower_teeth=_readonly(lower_teeth), tongue=_readonly(tongue),
        jaw=_readonly(jaw_line), key=key,
    )
