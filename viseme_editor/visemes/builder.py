"""From a timed track (Alignment) and a viseme set to a `solver.Problem`.

What the builder produces, per mouth parameter of the set:

* one Target per phone, in track order (so `parameter.targets[i]` belongs to `alignment.phones[i]`
  and the solver's `target_violations[j][i]` marks phone i): time = the phone's target time (see
  `target_time`), mean = the viseme's mean (stress rule applied), sigma = the viseme's sigma *
  sigma_scale, weight = the viseme's dominance (after dominance_overrides);
* after those, one rest target (the set's silence viseme) at the centre of every stretch of at
  least `gap_rest` seconds that no phone covers (before the first phone, between phones, and up
  to the audio end): importers such as HTK and CSV leave gaps where there is silence. So indices
  >= len(alignment.phones) are gap rests (their label is GAP_LABEL), never phones;
* accel_limit = base / constraint and rise/fall limits = base / sqrt(constraint), where base is the
  parameter space's limit. constraint 1.0 = the set's physical limits; 2.0 = half the acceleration
  (tighter: targets are damped more, Figures 3a/4a of the seed); 0.5 = twice; 0 = no limits at all
  (the curve then interpolates the weighted targets). The square root keeps the two kinds of limit
  consistent: slowing every movement down by a time factor k divides accelerations by k^2 and
  velocities by k, so constraint = k^2;
* rest_start / rest_end = the parameter's rest value (the solver holds it with zero velocity at the
  first and last frame), when settings.rest_pose and there is silence to rest in: when a speech
  phone's target lies closer to the clip's start (end) than the parameter's limits need to move
  between rest and its mean, speech is under way at that edge (clips are cut tight) and the
  parameter starts (ends) in motion, free (see `rest_reach_time`);
* speech constraints on lip_aperture, when settings.bilabial_closure: at each phone whose viseme is
  bilabial (P B M, Rhubarb A, Preston Blair MBP, Oculus PP), a ValueBound max = closure_max at its
  target time (lips closed), and where it is followed at once by a non-bilabial speech sound, a
  VelocityConstraint min = release_velocity at its end (the lips moving apart at the release, as the
  seed proposes);
* anticipatory lip rounding, when settings.anticipatory_rounding (on by default): the consonants
  right before a rounded sound (UW OW W ...) take its lip_protrusion and lip_width means on their own
  targets (their own dominance; sigma widened so the range still admits their own mean), so rounding
  spreads back over the consonants to the last unrounded vowel, as it does in speech (Henke's
  look-ahead model; settings.rounding_window can bound it): see `_anticipated_rounding`. The targets
  keep their time, weight and label; only those two parameters' means and sigmas change.

The clip covers the recording, no more: floor(duration * fps) + 1 frames on the grid of settings.fps,
where duration is the audio's (without audio, the alignment's end) plus settings.tail (0 by default;
phones past the audio's end are targeted at the last frame).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping, Sequence

from solver.problem import (DEFAULT_RANGE_SIGMAS, DEFAULT_SMOOTHING, Parameter, Problem, Silence, Target, ValueBound,
                            VelocityConstraint)
from viseme_editor.core.errors import InputError
from viseme_editor.core.alignment import ARPABET, PRESTON_BLAIR, RHUBARB, Alignment, Phone, uncovered

from .viseme_set import SILENCE, Viseme, VisemeSet

CENTRE = "centre"
ONSET = "onset"
TARGET_TIMES = (CENTRE, ONSET)
# Mouth-shape label sets key a shape at the start of its interval (Rhubarb, Papagayo): they use
# settings.shape_target_time; phone label sets (ARPAbet, Oculus) use settings.target_time.
SHAPE_LABEL_SETS = (RHUBARB, PRESTON_BLAIR)
GAP_LABEL = "(gap)"
# Every parameter of a space is normalised to 0..1 (resources/visemes/parameters.json), and the hard
# value limits are exactly that range, so exported curves never leave it. (A hair outside, -0.005 ..
# 1.005, used to keep a rest value of 0 or 1 off the bound; the solver now ends a curve that rests on a
# bound within 1e-5 of it, and the curves used the hair: eight of ten columns reached -0.005 or 1.005.)
PARAMETER_RANGE = (0.0, 1.0)
LIP_APERTURE = "lip_aperture"
# The gap between the bilabial's end and the next phone's start, in seconds, up to which the next
# phone counts as "following at once" (a release); a longer gap is a pause with the lips at rest.
RELEASE_GAP = 0.05
# Anticipatory lip rounding (settings.anticipatory_rounding, see _anticipated_rounding). A sound is
# *rounded* when its viseme asks for lip_protrusion >= ROUNDED_PROTRUSION with dominance >=
# SPECIFIED_DOMINANCE (UW UH OW AO OY, W and SH ZH CH JH in the default set); a parameter of a
# consonant is *unspecified* when the consonant's dominance on it is below SPECIFIED_DOMINANCE.
PROTRUSION = "lip_protrusion"
ROUNDING_PARAMETERS = (PROTRUSION, "lip_width")  # rounding = protruded and narrowed lips
ROUNDED_PROTRUSION = 0.5
SPECIFIED_DOMINANCE = 0.5

# A rest pose at a clip edge needs the fastest move from rest to a speech target's mean times this,
# plus the two frames it holds; closer targets leave that edge free (see rest_ends). 1.5 also freed
# the jaw where speech starts after 0.12 s of silence (the "baldy" track of tests/test_builder.py).
REST_REACH_MARGIN = 1.0

DominanceOverride = float | Mapping[str, float]


@dataclass(frozen=True)
class BuildSettings:
    """How a track becomes a solver problem. All times in seconds.

    fps: frame rate of the solve grid.
    constraint: global scale of the physical limits (see the module docstring); >= 0, 0 = unlimited.
    range_sigmas: |S(t_i) - mean_i| <= range_sigmas * sigma_i (the seed's 3 sigma); None: no range limits.
    sigma_scale: multiplies every sigma (> 0; larger = looser visemes).
    target_time: for phone label sets (ARPAbet, Oculus): "centre" (the phone's centre) or "onset"
        (start + onset_offset, kept inside the phone).
    shape_target_time: the same for mouth-shape label sets (Rhubarb, Preston Blair), whose tools key
        a shape at the start of its interval: "onset" by default.
    dominance_overrides: {track index: scale} multiplies that phone's dominance on every parameter;
        {track index: {parameter: value}} sets that phone's dominance on the named parameters
        (values in [0, 1]). Results are clipped to [0, 1]. For the editor's dominance sliders.
    rest_pose: hold each parameter's rest value (zero velocity) at the first and last frame, where
        there is time to reach it (else that end is free: speech under way at the clip's edge).
    value_limits: keep every parameter inside its normalised range 0..1 at every frame (lips cannot be
        closer than touching); without it an acceleration-limited curve can overshoot the range.
    gap_rest: stretches of at least this many seconds without a phone get a rest target (the
        set's silence viseme) at their centre; None: no gap targets.
    tail: extra seconds of clip after the audio's end (without audio, the last phone's); 0: the
        clip ends with the recording, as an animator's scene does.
    bilabial_closure: lips closed at bilabials and parting at their release.
    closure_max: lip_aperture bound at a bilabial's target time.
    release_velocity: minimum opening speed of lip_aperture at a bilabial's release, units/s (> 0).
    smoothing: the solver's tie-break weight (None: solver.DEFAULT_SMOOTHING).
    pause_min: every stretch of at least this many seconds without a speech phone (silence phones and
        uncovered gaps, before the first and after the last speech phone too) is a pause in which
        each parameter relaxes to rest and stays (solver Silence terms, see `pause_silences`); None:
        no such terms.
    silence_weight, silence_damping: the Silence terms' pull towards rest (1/s) and damping of motion
        (s); sqrt(damping / weight) is the relaxation's time constant.
    anticipatory_rounding: consonants before a rounded sound take its lip rounding (lip_protrusion,
        lip_width; see the module docstring); False: every phone keeps its own viseme's means.
    rounding_window: when set (>= 0), only consonants whose target time lies at most this many
        seconds before the rounded phone's start anticipate it. None (the default) is Henke's
        unbounded look-ahead: the whole consonant stretch back to the last vowel or pause. With None
        the anticipated means depend on the labels and the pauses only, not on the key times, so an
        edit that only moves keys (no pause opened or closed) changes no target mean.
    """

    fps: float = 30.0
    constraint: float = 1.0
    range_sigmas: float | None = DEFAULT_RANGE_SIGMAS
    sigma_scale: float = 1.0
    target_time: str = CENTRE
    shape_target_time: str = ONSET
    onset_offset: float = 0.0
    dominance_overrides: Mapping[int, DominanceOverride] = field(default_factory=dict)
    rest_pose: bool = True
    value_limits: bool = True
    gap_rest: float | None = 0.1
    tail: float = 0.0
    bilabial_closure: bool = True
    closure_max: float = 0.02
    release_velocity: float = 0.5
    smoothing: float | None = None
    pause_min: float | None = 0.15
    silence_weight: float = 20.0
    silence_damping: float = 0.1
    anticipatory_rounding: bool = True
    rounding_window: float | None = None

    def __post_init__(self) -> None:
        def bad(name: str, problem: str) -> InputError:
            return InputError("settings", f"{name}: {problem}")

        def num(name: str, lo: float | None = None, lo_open: bool = False, allow_none: bool = False) -> None:
            value = getattr(self, name)
            if value is None and allow_none:
                return
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise bad(name, f"expected a finite number, got {value!r}")
            if lo is not None and (value <= lo if lo_open else value < lo):
                raise bad(name, f"must be {'>' if lo_open else '>='} {lo:g}, got {value!r}")

        num("fps", 0.0, lo_open=True)
        num("constraint", 0.0)
        num("range_sigmas", 0.0, allow_none=True)
        num("sigma_scale", 0.0, lo_open=True)
        num("onset_offset", 0.0)
        num("tail", 0.0)
        num("gap_rest", 0.0, lo_open=True, allow_none=True)
        num("closure_max", 0.0)
        num("release_velocity", 0.0, lo_open=True)
        num("smoothing", 0.0, lo_open=True, allow_none=True)
        num("pause_min", 0.0, lo_open=True, allow_none=True)
        num("silence_weight", 0.0)
        num("silence_damping", 0.0)
        num("rounding_window", 0.0, allow_none=True)
        if not isinstance(self.anticipatory_rounding, bool):
            raise bad("anticipatory_rounding", f"expected true or false, got {self.anticipatory_rounding!r}")
        for name in ("target_time", "shape_target_time"):
            if getattr(self, name) not in TARGET_TIMES:
                raise bad(name, f"expected one of {', '.join(TARGET_TIMES)}, got {getattr(self, name)!r}")
        if not isinstance(self.dominance_overrides, Mapping):
            raise bad("dominance_overrides", "expected a mapping from track index to a scale or {parameter: value}")
        frozen: dict[int, DominanceOverride] = {}
        for index, value in self.dominance_overrides.items():
            where = f"dominance_overrides[{index!r}]"
            if isinstance(index, bool) or not isinstance(index, int) or index < 0:
                raise bad(where, "track index must be an integer >= 0")
            if isinstance(value, Mapping):
                for p, d in value.items():
                    if not isinstance(p, str):
                        raise bad(where, f"parameter names must be strings, got {p!r}")
                    if isinstance(d, bool) or not isinstance(d, (int, float)) or not 0.0 <= d <= 1.0:
                        raise bad(f"{where}[{p!r}]", f"dominance must be a number in [0, 1], got {d!r}")
                frozen[index] = MappingProxyType(dict(value))
            elif isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise bad(where, f"scale must be a finite number >= 0, got {value!r}")
            else:
                frozen[index] = float(value)
        object.__setattr__(self, "dominance_overrides", MappingProxyType(frozen))

    def __hash__(self) -> int:  # usable in frozen solve requests and caches
        overrides = tuple(sorted(
            (i, tuple(sorted(v.items())) if isinstance(v, Mapping) else v) for i, v in self.dominance_overrides.items()))
        return hash(tuple(overrides if f == "dominance_overrides" else getattr(self, f)
                          for f in self.__dataclass_fields__))


def target_time(phone: Phone, settings: BuildSettings, label_set: str = ARPABET) -> float:
    """The instant the solver targets for a phone of `label_set` (before clipping into the clip):
    the phone's own fixed target when it has one, else by the settings."""
    if phone.target is not None:
        return phone.target
    mode = settings.shape_target_time if label_set in SHAPE_LABEL_SETS else settings.target_time
    if mode == ONSET:
        return min(phone.start + settings.onset_offset, max(phone.start, phone.end))
    return phone.centre


def target_times(alignment: Alignment, settings: BuildSettings | None = None,
                 audio_duration: float | None = None) -> list[float]:
    """The target time of every phone exactly as build_problem uses it (clipped into the clip)."""
    settings = BuildSettings() if settings is None else settings
    duration = (clip_frames(alignment, settings, audio_duration) - 1) / settings.fps
    return [min(max(target_time(ph, settings, alignment.label_set), 0.0), duration) for ph in alignment.phones]


def gap_times(alignment: Alignment, settings: BuildSettings, audio_duration: float | None = None) -> list[float]:
    """Centres of the stretches of >= settings.gap_rest seconds that no phone covers (sorted)."""
    if settings.gap_rest is None:
        return []
    return [0.5 * (a + b) for a, b in uncovered(alignment.phones, settings.gap_rest, audio_duration)]


def check_phone_times(alignment: Alignment) -> None:
    """InputError naming the source and the phone when a phone's times are not finite, >= 0 and in order."""
    source = alignment.source or "alignment"
    for i, ph in enumerate(alignment.phones):
        for key in ("start", "end"):
            t = getattr(ph, key)
            if not isinstance(t, (int, float)) or not math.isfinite(t) or t < 0:
                raise InputError(source, f"phone {i} (label {ph.label!r}): {key} must be a finite time >= 0, got {t!r}")
        if ph.end < ph.start:
            raise InputError(source, f"phone {i} (label {ph.label!r}): ends ({ph.end:g} s) before it starts ({ph.start:g} s)")


def resolve_track(alignment: Alignment, viseme_set: VisemeSet) -> list[Viseme]:
    """The viseme of every phone; InputError naming the label and its index when one cannot be resolved."""
    out: list[Viseme] = []
    source = alignment.source or "alignment"
    for i, phone in enumerate(alignment.phones):
        try:
            out.append(viseme_set.viseme_for(phone.label, alignment.label_set))
        except InputError as e:
            raise InputError(source, f"phone {i} (label {phone.label!r} at {phone.start:.3f} s): "
                                     f"{e.problem} [viseme set {viseme_set.name!r}]") from None
    return out


def clip_frames(alignment: Alignment, settings: BuildSettings, audio_duration: float | None = None) -> int:
    """floor(duration * fps) + 1 frames (at least 3, the solver's minimum): the last frame is the last
    one inside the recording (duration: the audio's, else the alignment's end; plus settings.tail)."""
    duration = audio_duration if audio_duration else max(alignment.duration, 0.0)
    return max(3, int(math.floor((duration + settings.tail) * settings.fps + 1e-9)) + 1)


def build_problem(alignment: Alignment, viseme_set: VisemeSet, settings: BuildSettings | None = None, *,
                  audio_duration: float | None = None) -> Problem:
    """Turn a timed track into the solver problem (see the module docstring for every term)."""
    settings = BuildSettings() if settings is None else settings
    if audio_duration is not None and (not isinstance(audio_duration, (int, float)) or not math.isfinite(audio_duration)
                                       or audio_duration < 0):
        raise InputError("settings", f"audio_duration: must be a finite number >= 0, got {audio_duration!r}")
    phones = alignment.phones
    check_phone_times(alignment)
    visemes = resolve_track(alignment, viseme_set)
    names = viseme_set.parameter_names
    for index, value in settings.dominance_overrides.items():
        if index >= len(phones):
            raise InputError("settings", f"dominance_overrides[{index}]: no such track index (the track has {len(phones)} phones)")
        if isinstance(value, Mapping):
            for p in value:
                if p not in names:
                    raise InputError("settings", f"dominance_overrides[{index}]: unknown parameter {p!r} "
                                                 f"(known: {', '.join(names)})")

    fps = float(settings.fps)
    n_frames = clip_frames(alignment, settings, audio_duration)
    duration = (n_frames - 1) / fps
    times = [min(max(target_time(ph, settings, alignment.label_set), 0.0), duration) for ph in phones]
    gaps = [min(t, duration) for t in gap_times(alignment, settings, audio_duration)]
    rest_viseme = _silence_viseme(viseme_set)

    c = float(settings.constraint)
    accel_scale = None if c == 0 else 1.0 / c
    vel_scale = None if c == 0 else 1.0 / math.sqrt(c)

    closure_bounds, release_velocities = speech_constraints(phones, visemes, times, duration, settings)
    speech_index = [i for i, v in enumerate(visemes) if not v.is_silence]
    pause_spans = pauses_between(phones, visemes, duration, settings.pause_min)

    # (rounded sounds are found from the visemes' own lip_protrusion, so a set restricted to some
    # parameters, e.g. lip_width alone, still anticipates on those)
    anticipated = _anticipated_rounding(phones, visemes, times, names, settings) if settings.anticipatory_rounding else {}

    parameters: list[Parameter] = []
    for spec in viseme_set.parameters:
        p = spec.name
        mean_sigma = [anticipated.get((i, p)) or (v.mean[p], v.sigma[p]) for i, v in enumerate(visemes)]
        accel = None if accel_scale is None or spec.accel_limit is None else spec.accel_limit * accel_scale
        rise = None if vel_scale is None or spec.rise_limit is None else spec.rise_limit * vel_scale
        fall = None if vel_scale is None or spec.fall_limit is None else spec.fall_limit * vel_scale
        speech_means = [mean_sigma[i][0] for i in speech_index]
        speech_times = [times[i] for i in speech_index]
        rest_start, rest_end = rest_ends(list(zip(speech_times, speech_means)), spec.rest, duration, accel, rise, fall,
                                         fps)
        rest_start, rest_end = settings.rest_pose and rest_start, settings.rest_pose and rest_end
        silences = (pause_silences(pause_spans, speech_means, spec.rest, accel, rise, fall, settings)
                    + edge_damping(speech_times, duration, rest_start, rest_end, settings))
        targets = tuple(
            Target(time=times[i], mean=mean_sigma[i][0], sigma=mean_sigma[i][1] * settings.sigma_scale,
                   weight=_dominance(v, p, settings.dominance_overrides.get(i)), label=phones[i].label)
            for i, v in enumerate(visemes)
        ) + tuple(
            Target(time=t, mean=rest_viseme.mean[p], sigma=rest_viseme.sigma[p] * settings.sigma_scale,
                   weight=rest_viseme.dominance[p], label=GAP_LABEL)
            for t in gaps
        )
        bounds: tuple[ValueBound, ...] = ()
        velocities: tuple[VelocityConstraint, ...] = ()
        if p == LIP_APERTURE:
            bounds, velocities = closure_bounds, release_velocities
        parameters.append(Parameter(
            name=p,
            targets=targets,
            accel_limit=accel,
            range_sigmas=settings.range_sigmas,
            rise_limit=rise,
            fall_limit=fall,
            rest_start=spec.rest if rest_start else None,
            rest_end=spec.rest if rest_end else None,
            velocity_constraints=velocities,
            value_bounds=bounds,
            value_min=PARAMETER_RANGE[0] if settings.value_limits else None,
            value_max=PARAMETER_RANGE[1] if settings.value_limits else None,
            silences=silences,
        ))
    return Problem(fps=fps, n_frames=n_frames, parameters=tuple(parameters),
                   smoothing=DEFAULT_SMOOTHING if settings.smoothing is None else settings.smoothing)


def pauses_between(phones: Sequence[Phone], visemes: Sequence[Viseme], duration: float,
                   pause_min: float | None) -> list[tuple[float, float, int | None]]:
    """(start, end, index among the speech phones of the one after it, None after the last) of every
    stretch of at least pause_min seconds of the clip (0..duration) that no speech phone covers."""
    if pause_min is None:
        return []
    speech = [(min(ph.start, duration), min(ph.end, duration)) for ph, v in zip(phones, visemes) if not v.is_silence]
    out: list[tuple[float, float, int | None]] = []
    covered = 0.0
    for k, (a, b) in enumerate(speech):
        if a - covered >= pause_min:
            out.append((covered, a, k))
        covered = max(covered, b)
    if duration - covered >= pause_min:
        out.append((covered, duration, None))
    return out


def pause_silences(pauses: Sequence[tuple[float, float, int | None]], speech_means: Sequence[float], rest: float,
                   accel: float | None, rise: float | None, fall: float | None,
                   settings: BuildSettings) -> tuple[Silence, ...]:
    """The Silence terms of one parameter: in each pause, from its start to the time the parameter
    must leave rest to reach the next speech phone's mean (rest_reach_time; to the clip's end after
    the last phone). A pause too short for that gets none: the mouth does not rest there. After the
    leave time the parameter is free to anticipate the next phone (damping it there too held back
    anticipatory rounding after a pause)."""
    if settings.silence_weight == 0 and settings.silence_damping == 0:
        return ()
    out = []
    for start, end, after in pauses:
        leave = end
        if after is not None:
            mean = speech_means[after]
            leave = end - rest_reach_time(mean - rest, accel, rise if mean > rest else fall)
        if leave > start:
            out.append(Silence(start=start, end=leave, value=rest, weight=settings.silence_weight,
                               damping=settings.silence_damping))
    return tuple(out)


def edge_damping(speech_times: Sequence[float], duration: float, rest_start: bool, rest_end: bool,
                 settings: BuildSettings) -> tuple[Silence, ...]:
    """Damping (no pull) before the first and after the last speech target at a clip edge without a
    rest pose: nothing else acts there, and the tie-break alone carried the last movement on in a
    straight line (the jaw ran to 1.0 in the last 0.17 s of a Papagayo phrase)."""
    if not speech_times or settings.silence_damping == 0 or settings.pause_min is None:
        return ()
    out = []
    first, last = min(speech_times), max(speech_times)
    if not rest_start and first > 0:
        out.append(Silence(start=0.0, end=first, value=0.0, weight=0.0, damping=settings.silence_damping))
    if not rest_end and last < duration:
        out.append(Silence(start=last, end=duration, value=0.0, weight=0.0, damping=settings.silence_damping))
    return tuple(out)


def rest_reach_time(distance: float, accel: float | None, speed: float | None) -> float:
    """Seconds the fastest movement (bang-bang, from rest to rest) over `distance` takes under an
    acceleration bound and a speed bound (None: unbounded)."""
    distance = abs(distance)
    if distance == 0.0 or accel is None:
        return 0.0 if speed is None or distance == 0.0 else distance / speed
    if speed is None or math.sqrt(distance * accel) <= speed:
        return 2.0 * math.sqrt(distance / accel)
    return distance / speed + speed / accel


def rest_ends(speech: Sequence[tuple[float, float]], rest: float, duration: float, accel: float | None,
              rise: float | None, fall: float | None, fps: float) -> tuple[bool, bool]:
    """(hold rest at the first frame, hold it at the last) for a parameter whose speech targets are
    `speech` [(time, mean)]: False at an end that some target lies closer to than the limits need to
    move between rest and its mean (leaving rest towards a higher mean is a rise, returning from it a
    fall, and the other way round), with REST_REACH_MARGIN for the targets on the way and the two
    frames a rest pose holds."""
    start = end = True
    held = 2.0 / fps
    for t, mean in speech:
        up = mean > rest
        if start and t < held + REST_REACH_MARGIN * rest_reach_time(mean - rest, accel, rise if up else fall):
            start = False
        if end and duration - t < held + REST_REACH_MARGIN * rest_reach_time(mean - rest, accel, fall if up else rise):
            end = False
    return start, end


def _silence_viseme(viseme_set: VisemeSet) -> Viseme:
    """The set's silence viseme ("sil", else the first of category silence, else the rest pose with
    the default set's silence distribution: sigma 0.3, dominance 0.3)."""
    if SILENCE in viseme_set.visemes:
        return viseme_set.visemes[SILENCE]
    for v in viseme_set.visemes.values():
        if v.is_silence:
            return v
    rest = viseme_set.rest_pose
    return Viseme(name=SILENCE, category="silence", mean=rest, sigma={p: 0.3 for p in rest},
                  dominance={p: 0.3 for p in rest})


def _dominance(viseme: Viseme, parameter: str, override: DominanceOverride | None) -> float:
    d = viseme.dominance[parameter]
    if override is None:
        return d
    if isinstance(override, Mapping):
        d = override.get(parameter, d)
    else:
        d = d * override
    return min(1.0, max(0.0, float(d)))


def is_rounded(viseme: Viseme) -> bool:
    """Does this viseme ask for lip rounding (see ROUNDED_PROTRUSION, SPECIFIED_DOMINANCE)?"""
    return (not viseme.is_silence and PROTRUSION in viseme.mean and viseme.mean[PROTRUSION] >= ROUNDED_PROTRUSION
            and viseme.dominance[PROTRUSION] >= SPECIFIED_DOMINANCE)


def _anticipated_rounding(phones: Sequence[Phone], visemes: Sequence[Viseme], times: Sequence[float],
                          names: Sequence[str], settings: BuildSettings) -> dict[tuple[int, str], tuple[float, float]]:
    """{(phone index, parameter): (mean, sigma)} for the consonants that anticipate a rounded sound.

    Consonants are unspecified for lip rounding and take it from the rounded vowel ahead (Henke's
    look-ahead model): walking back from every rounded sound i, each consonant k right before it (no
    vowel, silence, pause longer than RELEASE_GAP or rounding-specified consonant in between; and,
    when settings.rounding_window is set, its target time at most that long before phone i starts)
    gets, on every rounding parameter it leaves unspecified, the rounded sound's mean. It keeps
    its own (low) dominance, so it pulls the curve towards the rounding the lips are heading for
    instead of back towards neutral between the vowels, and the accelerations of the rounding
    parameters then start the gesture right after the last unrounded vowel (or, when that vowel is
    closer than the gesture takes, during it: Bell-Berti & Harris). Its sigma is widened by
    |mean shift| / range_sigmas, so its range still admits every value its own mean allowed: the
    anticipation pulls, it never forbids an unrounded pose. Other parameters are untouched, so a
    /p b m/ still closes (lip_aperture) and an /f v/ still tucks (lower_lip_tuck) while rounded.
    """
    out: dict[tuple[int, str], tuple[float, float]] = {}
    params = [p for p in ROUNDING_PARAMETERS if p in names]
    spread = settings.range_sigmas if settings.range_sigmas is not None else DEFAULT_RANGE_SIGMAS
    for i, v in enumerate(visemes):
        if not is_rounded(v):
            continue
        k = i - 1
        while k >= 0:
            c = visemes[k]
            window = settings.rounding_window
            if (c.category != "consonant" or is_rounded(c) or phones[k + 1].start - phones[k].end > RELEASE_GAP
                    or (window is not None and phones[i].start - times[k] > window)):
                break
            for p in params:
                if p in c.dominance and p in v.mean and c.dominance[p] < SPECIFIED_DOMINANCE:
                    out[(k, p)] = (v.mean[p], c.sigma[p] + abs(v.mean[p] - c.mean[p]) / spread)
            k -= 1
    return out


def speech_constraints(phones: Sequence[Phone], visemes: Sequence[Viseme], times: Sequence[float], duration: float,
                       settings: BuildSettings) -> tuple[tuple[ValueBound, ...], tuple[VelocityConstraint, ...]]:
    """lip_aperture's closure bounds and release velocity constraints exactly as build_problem sets
    them (`times`: the phones' target times, clipped into the clip of `duration` seconds)."""
    if not settings.bilabial_closure:
        return (), ()
    closures, releases = _bilabial_events(phones, visemes, times, duration)
    return (tuple(ValueBound(time=t, max=settings.closure_max) for t in closures),
            tuple(VelocityConstraint(time=t, min=settings.release_velocity) for t in releases))


def pauses(phones: Sequence[Phone]) -> tuple[bool, ...]:
    """Per pair of consecutive phones: is there a pause (more than RELEASE_GAP) between them? What
    the release constraints and the anticipatory rounding look at besides labels and times."""
    return tuple(b.start - a.end > RELEASE_GAP for a, b in zip(phones, phones[1:]))


def _bilabial_events(phones: Sequence[Phone], visemes: Sequence[Viseme], times: Sequence[float],
                     duration: float) -> tuple[list[float], list[float]]:
    """Closure instants (the bilabials' target times) and release instants (their ends, when a
    non-bilabial speech sound follows at once)."""
    closures: list[float] = []
    releases: list[float] = []
    for i, v in enumerate(visemes):
        if not v.bilabial:
            continue
        closures.append(times[i])
        if i + 1 < len(phones):
            nxt, nv = phones[i + 1], visemes[i + 1]
            if not nv.bilabial and not nv.is_silence and nxt.start - phones[i].end <= RELEASE_GAP:
                t = min(phones[i].end, duration)
                if t > times[i]:
                    releases.append(t)
    return closures, releases


__all__ = ["BuildSettings", "CENTRE", "edge_damping", "pause_silences", "pauses_between", "rest_ends", "rest_reach_time", "check_phone_times", "GAP_LABEL", "ONSET", "ROUNDING_PARAMETERS", "SHAPE_LABEL_SETS", "build_problem",
           "clip_frames", "gap_times", "is_rounded", "pauses", "resolve_track", "speech_constraints", "target_time",
           "target_times"]
