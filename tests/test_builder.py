"""The builder: track + viseme set + settings -> solver.Problem; then solved on real utterances."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import solver
from solver import Problem
from viseme_editor.core.errors import InputError
from viseme_editor.core.alignment import ARPABET, OCULUS, PRESTON_BLAIR, RHUBARB, Alignment, Phone
from viseme_editor.visemes import load_viseme_set
from viseme_editor.visemes.builder import (
    GAP_LABEL,
    BuildSettings,
    build_problem,
    clip_frames,
    gap_times,
    target_time,
    target_times,
)

BILABIALS = {"P", "B", "M"}

# "my name is not baldy", the seed's Figure 1 utterance: hand-made phone timings (seconds) at a
# conversational rate (~12 phones/s), with leading and trailing silence as an aligner gives them.
BALDY = [
    ("sil", 0.00, 0.12, ""),
    ("M", 0.12, 0.20, "my"), ("AY1", 0.20, 0.36, "my"),
    ("N", 0.36, 0.43, "name"), ("EY1", 0.43, 0.58, "name"), ("M", 0.58, 0.66, "name"),
    ("IH1", 0.66, 0.73, "is"), ("Z", 0.73, 0.81, "is"),
    ("N", 0.81, 0.87, "not"), ("AA1", 0.87, 1.02, "not"), ("T", 1.02, 1.08, "not"),
    ("B", 1.08, 1.15, "baldy"), ("AO1", 1.15, 1.30, "baldy"), ("L", 1.30, 1.37, "baldy"),
    ("D", 1.37, 1.42, "baldy"), ("IY0", 1.42, 1.58, "baldy"),
    ("sil", 1.58, 1.80, ""),
]
# Rounded and spread vowels and labiodentals: "you have a fine boat", "we move people to see food".
BOAT = [
    ("sil", 0.00, 0.10, ""),
    ("Y", 0.10, 0.17, "you"), ("UW1", 0.17, 0.32, "you"),
    ("HH", 0.32, 0.38, "have"), ("AE1", 0.38, 0.52, "have"), ("V", 0.52, 0.60, "have"),
    ("AH0", 0.60, 0.65, "a"),
    ("F", 0.65, 0.74, "fine"), ("AY1", 0.74, 0.90, "fine"), ("N", 0.90, 0.97, "fine"),
    ("B", 0.97, 1.04, "boat"), ("OW1", 1.04, 1.22, "boat"), ("T", 1.22, 1.29, "boat"),
    ("sil", 1.29, 1.50, ""),
]
MOVE = [
    ("sil", 0.00, 0.10, ""),
    ("W", 0.10, 0.17, "we"), ("IY1", 0.17, 0.30, "we"),
    ("M", 0.30, 0.37, "move"), ("UW1", 0.37, 0.52, "move"), ("V", 0.52, 0.60, "move"),
    ("P", 0.60, 0.67, "people"), ("IY1", 0.67, 0.80, "people"), ("P", 0.80, 0.87, "people"),
    ("AH0", 0.87, 0.92, "people"), ("L", 0.92, 0.99, "people"),
    ("T", 0.99, 1.05, "to"), ("UW1", 1.05, 1.18, "to"),
    ("S", 1.18, 1.27, "see"), ("IY1", 1.27, 1.42, "see"),
    ("F", 1.42, 1.51, "food"), ("UW1", 1.51, 1.68, "food"), ("D", 1.68, 1.74, "food"),
    ("sil", 1.74, 1.95, ""),
]


def alignment(rows, label_set=ARPABET, source="hand-made") -> Alignment:
    return Alignment(phones=tuple(Phone(s, e, lab, w) for lab, s, e, w in rows), label_set=label_set,
                     source=source)


@pytest.fixture(scope="module")
def vs():
    return load_viseme_set()


@pytest.fixture(scope="module")
def baldy():
    return alignment(BALDY)


def base(label: str) -> str:
    return label.rstrip("012")


# ----------------------------------------------------------------------------- structure


def test_problem_structure_one_target_per_phone_per_parameter(vs, baldy):
    # without the anticipatory rounding every target is its own viseme's (T B before AO would take
    # the AO's rounding: test_anticipatory_rounding_* below)
    problem = build_problem(baldy, vs, BuildSettings(anticipatory_rounding=False))
    assert isinstance(problem, Problem)
    assert problem.parameter_names == list(vs.parameter_names)
    assert problem.fps == 30.0
    for par in problem.parameters:
        assert len(par.targets) == len(baldy.phones)
        for phone, tg in zip(baldy.phones, par.targets):
            v = vs.viseme_for(phone.label)
            assert tg.time == pytest.approx(phone.centre)
            assert tg.mean == v.mean[par.name]
            assert tg.sigma == v.sigma[par.name]
            assert tg.weight == v.dominance[par.name]
            assert tg.label == phone.label
        assert par.range_sigmas == 3.0
    # a JSON round trip gives the same problem (the dict form the solver CLI reads)
    assert Problem.from_dict(problem.to_dict()) == problem


def test_stress_digits_stay_on_the_track_and_scale_the_mean(vs):
    al = alignment([("AA1", 0.1, 0.3, ""), ("AA0", 0.3, 0.5, ""), ("AA", 0.5, 0.7, "")])
    jaw = build_problem(al, vs, BuildSettings(gap_rest=None)).parameter("jaw_open").targets
    assert [t.label for t in jaw] == ["AA1", "AA0", "AA"]
    assert jaw[0].mean > jaw[2].mean > jaw[1].mean


def test_clip_covers_the_recording_exactly(vs, baldy):
    """floor(duration * fps) + 1 frames: the audio's duration, else the alignment's; no tail unless asked."""
    p = build_problem(baldy, vs, BuildSettings(fps=24))
    assert p.n_frames == clip_frames(baldy, BuildSettings(fps=24)) == math.floor(1.80 * 24) + 1
    assert 1.80 - 1 / 24 < p.duration <= 1.80
    tailed = build_problem(baldy, vs, BuildSettings(fps=24, tail=0.25))
    assert tailed.n_frames == math.floor((1.80 + 0.25) * 24 + 1e-9) + 1
    longer = build_problem(baldy, vs, BuildSettings(fps=24), audio_duration=3.0)
    assert longer.n_frames == 3 * 24 + 1 and longer.duration == pytest.approx(3.0)
    shorter_audio = build_problem(baldy, vs, BuildSettings(fps=24), audio_duration=1.0)
    assert shorter_audio.n_frames == 24 + 1  # the recording sets the clip; later phones sit on its last frame
    for problem in (p, tailed, longer, shorter_audio):
        for par in problem.parameters:
            assert all(0.0 <= t.time <= problem.duration for t in par.targets)
    at_29_97 = build_problem(baldy, vs, BuildSettings(fps=29.97), audio_duration=2.0)
    assert at_29_97.n_frames == math.floor(2.0 * 29.97) + 1


def test_rest_pose_at_both_ends(vs, baldy):
    p = build_problem(baldy, vs)
    for par in p.parameters:
        rest = vs.parameter(par.name).rest
        assert par.rest_start == rest and par.rest_end == rest
    off = build_problem(baldy, vs, BuildSettings(rest_pose=False))
    assert all(par.rest_start is None and par.rest_end is None for par in off.parameters)


def test_bilabial_closure_and_release_constraints(vs, baldy):
    p = build_problem(baldy, vs)
    lip = p.parameter("lip_aperture")
    bilabials = [ph for ph in baldy.phones if ph.label in BILABIALS]
    assert [b.time for b in lip.value_bounds] == pytest.approx([ph.centre for ph in bilabials])
    assert all(b.max == 0.02 and b.min is None for b in lip.value_bounds)
    # every bilabial here is followed at once by a vowel: the lips part at its end
    assert [v.time for v in lip.velocity_constraints] == pytest.approx([ph.end for ph in bilabials])
    assert all(v.min is not None and v.min > 0 and v.max is None for v in lip.velocity_constraints)
    for par in p.parameters:
        if par.name != "lip_aperture":
            assert not par.value_bounds and not par.velocity_constraints
    off = build_problem(baldy, vs, BuildSettings(bilabial_closure=False))
    assert not off.parameter("lip_aperture").value_bounds
    assert not off.parameter("lip_aperture").velocity_constraints


def test_no_release_inside_a_cluster_or_before_silence(vs):
    # "some bob": M then B (a cluster: one release, after B), and a final B before silence (none)
    al = alignment([("S", 0.1, 0.2, ""), ("AH1", 0.2, 0.3, ""), ("M", 0.3, 0.38, ""), ("B", 0.38, 0.45, ""),
                    ("AA1", 0.45, 0.6, ""), ("B", 0.6, 0.7, ""), ("sil", 0.7, 0.9, ""),
                    ("P", 1.2, 1.3, ""), ("AA1", 1.5, 1.6, "")])  # a pause after P: no release either
    lip = build_problem(al, vs).parameter("lip_aperture")
    assert len(lip.value_bounds) == 4
    assert [v.time for v in lip.velocity_constraints] == pytest.approx([0.45])


@pytest.mark.parametrize("constraint", [0.5, 1.0, 2.0, 4.0])
def test_constraint_scales_every_limit(vs, baldy, constraint):
    p = build_problem(baldy, vs, BuildSettings(constraint=constraint))
    for par in p.parameters:
        spec = vs.parameter(par.name)
        assert par.accel_limit == pytest.approx(spec.accel_limit / constraint)
        assert par.rise_limit == pytest.approx(spec.rise_limit / math.sqrt(constraint))
        assert par.fall_limit == pytest.approx(spec.fall_limit / math.sqrt(constraint))


def test_constraint_zero_removes_the_limits(vs, baldy):
    p = build_problem(baldy, vs, BuildSettings(constraint=0))
    assert all(par.accel_limit is None and par.rise_limit is None and par.fall_limit is None
               for par in p.parameters)


def test_sigma_scale_range_sigmas_fps_and_smoothing(vs, baldy):
    p = build_problem(baldy, vs, BuildSettings(sigma_scale=2.0, range_sigmas=None, fps=60, smoothing=1e-6,
                                               anticipatory_rounding=False))
    assert p.fps == 60 and p.smoothing == 1e-6
    for par in p.parameters:
        assert par.range_sigmas is None
        for phone, tg in zip(baldy.phones, par.targets):
            assert tg.sigma == pytest.approx(2.0 * vs.viseme_for(phone.label).sigma[par.name])


def test_onset_target_times(vs, baldy):
    s = BuildSettings(target_time="onset", onset_offset=0.03)
    p = build_problem(baldy, vs, s)
    for phone, tg in zip(baldy.phones, p.parameter("jaw_open").targets):
        assert tg.time == pytest.approx(min(phone.start + 0.03, phone.end))
        assert tg.time == pytest.approx(target_time(phone, s))
    # closure bounds follow the target times
    lip = p.parameter("lip_aperture")
    assert [b.time for b in lip.value_bounds] == pytest.approx(
        [ph.start + 0.03 for ph in baldy.phones if ph.label in BILABIALS])


def test_dominance_overrides_scale_or_set(vs, baldy):
    aa = next(i for i, ph in enumerate(baldy.phones) if ph.label == "AA1")
    m = next(i for i, ph in enumerate(baldy.phones) if ph.label == "M")
    s = BuildSettings(dominance_overrides={aa: 0.5, m: {"jaw_open": 0.9, "lip_width": 0.0}, 2: 10.0})
    p = build_problem(baldy, vs, s)
    ref = build_problem(baldy, vs)
    for par, rpar in zip(p.parameters, ref.parameters):
        assert par.targets[aa].weight == pytest.approx(0.5 * rpar.targets[aa].weight)
        assert par.targets[2].weight == pytest.approx(min(1.0, 10 * rpar.targets[2].weight))
        expect_m = {"jaw_open": 0.9, "lip_width": 0.0}.get(par.name, rpar.targets[m].weight)
        assert par.targets[m].weight == expect_m
        others = [i for i in range(len(baldy.phones)) if i not in (aa, m, 2)]
        assert [par.targets[i].weight for i in others] == [rpar.targets[i].weight for i in others]


@pytest.mark.parametrize("overrides,words", [
    ({99: 0.5}, ["dominance_overrides[99]", "no such track index"]),
    ({1: {"jaw": 0.5}}, ["dominance_overrides[1]", "unknown parameter 'jaw'"]),
])
def test_bad_dominance_overrides_for_this_track(vs, baldy, overrides, words):
    with pytest.raises(InputError) as info:
        build_problem(baldy, vs, BuildSettings(dominance_overrides=overrides))
    for w in words:
        assert w in str(info.value)


@pytest.mark.parametrize("kwargs,field", [
    ({"fps": 0}, "fps"), ({"fps": float("nan")}, "fps"), ({"constraint": -1}, "constraint"),
    ({"sigma_scale": 0}, "sigma_scale"), ({"target_time": "middle"}, "target_time"),
    ({"range_sigmas": -1.0}, "range_sigmas"), ({"release_velocity": 0}, "release_velocity"),
    ({"dominance_overrides": {-1: 0.5}}, "dominance_overrides"),
    ({"dominance_overrides": {0: -0.5}}, "dominance_overrides"),
    ({"dominance_overrides": {0: {"jaw_open": 1.5}}}, "dominance_overrides"),
    ({"tail": -0.1}, "tail"), ({"shape_target_time": "start"}, "shape_target_time"), ({"gap_rest": 0}, "gap_rest"),
    ({"rounding_window": -0.1}, "rounding_window"), ({"anticipatory_rounding": "yes"}, "anticipatory_rounding"),
])
def test_bad_settings(kwargs, field):
    with pytest.raises(InputError) as info:
        BuildSettings(**kwargs)
    assert field in str(info.value)


def test_settings_are_frozen():
    s = BuildSettings(dominance_overrides={1: 0.5})
    with pytest.raises(Exception):
        s.fps = 24  # type: ignore[misc]
    with pytest.raises(TypeError):
        s.dominance_overrides[2] = 0.1  # type: ignore[index]


def test_unknown_label_names_the_label_and_index(vs):
    al = alignment([("M", 0.1, 0.2, ""), ("AY1", 0.2, 0.3, ""), ("QX", 0.3, 0.4, "")], source="take1.csv")
    with pytest.raises(InputError) as info:
        build_problem(al, vs)
    message = str(info.value)
    assert message.startswith("take1.csv: ") and "phone 2" in message and "'QX'" in message


def test_bad_phone_times(vs):
    al = alignment([("M", 0.3, 0.2, "")])
    with pytest.raises(InputError, match="phone 0"):
        build_problem(al, vs)


@pytest.mark.parametrize("label_set,rows,bilabial_labels", [
    (RHUBARB, [("X", 0, .1, ""), ("A", .1, .2, ""), ("D", .2, .4, ""), ("F", .4, .55, ""), ("X", .55, .8, "")], {"A"}),
    (PRESTON_BLAIR, [("rest", 0, .1, ""), ("MBP", .1, .2, ""), ("AI", .2, .4, ""), ("FV", .4, .5, ""),
                     ("rest", .5, .8, "")], {"MBP"}),
    (OCULUS, [("sil", 0, .1, ""), ("PP", .1, .2, ""), ("aa", .2, .4, ""), ("ou", .4, .55, ""),
              ("sil", .55, .8, "")], {"PP"}),
])
def test_other_label_sets_build(vs, label_set, rows, bilabial_labels):
    al = alignment(rows, label_set=label_set)
    p = build_problem(al, vs)
    lip = p.parameter("lip_aperture")
    # mouth-shape sets (Rhubarb, Preston Blair) key a shape at its start; phone sets at the centre
    key = (lambda ph: ph.start) if label_set in (RHUBARB, PRESTON_BLAIR) else (lambda ph: ph.centre)
    assert [t.time for t in p.parameter("jaw_open").targets] == pytest.approx([key(ph) for ph in al.phones])
    assert target_times(al) == pytest.approx([key(ph) for ph in al.phones])
    assert [b.time for b in lip.value_bounds] == pytest.approx([key(ph) for ph in al.phones
                                                                if ph.label in bilabial_labels])
    assert len(lip.velocity_constraints) == 1
    assert p.parameter("jaw_open").targets[2].mean == vs.viseme_for("AA").mean["jaw_open"]


def test_shape_sets_can_be_targeted_at_the_centre(vs):
    al = alignment([("X", 0, .1, ""), ("A", .1, .2, ""), ("D", .2, .4, "")], label_set=RHUBARB)
    p = build_problem(al, vs, BuildSettings(shape_target_time="centre"))
    assert [t.time for t in p.parameter("jaw_open").targets] == pytest.approx([.05, .15, .3])


def test_gaps_without_phones_get_rest_targets_after_the_phone_targets(vs):
    # a CSV/HTK-style track: starts late, has a pause, and the audio runs on after the last phone
    rows = [("M", 0.50, 0.58, ""), ("AA1", 0.58, 0.75, ""), ("P", 1.20, 1.28, ""), ("AA1", 1.28, 1.40, ""),
            ("N", 1.40, 1.45, "")]  # gaps: 0-0.5, 0.75-1.2 (and 1.45-2.0 with the audio); 1.40-1.40 none
    al = alignment(rows)
    assert gap_times(al, BuildSettings()) == pytest.approx([0.25, 0.975])
    assert gap_times(al, BuildSettings(), audio_duration=2.0) == pytest.approx([0.25, 0.975, 1.725])
    p = build_problem(al, vs, audio_duration=2.0)
    sil = vs.viseme_for("sil")
    for par in p.parameters:
        assert len(par.targets) == len(rows) + 3
        assert [t.label for t in par.targets[:len(rows)]] == [r[0] for r in rows]  # phone i is target i
        for t in par.targets[len(rows):]:
            assert t.label == GAP_LABEL and t.mean == sil.mean[par.name] and t.weight == sil.dominance[par.name]
    # no release where a pause follows the bilabial... here P is followed at once by AA1
    assert [v.time for v in p.parameter("lip_aperture").velocity_constraints] == pytest.approx([0.58, 1.28])
    assert all(len(par.targets) == len(rows) for par in build_problem(al, vs, BuildSettings(gap_rest=None)).parameters)
    assert gap_times(al, BuildSettings(gap_rest=0.6)) == []
    # a gap-free track gets none
    assert gap_times(alignment(BALDY), BuildSettings()) == []


def test_empty_track_builds_a_rest_problem(vs):
    p = build_problem(Alignment(phones=()), vs, audio_duration=0.5)
    assert p.duration == pytest.approx(0.5)  # the recording, no tail
    assert all(not par.targets for par in p.parameters)
    r = solver.solve(p)
    # with nothing pulling (no targets) the objective is flat, and the interior point leaves a curve
    # near a value limit up to a few 1e-4 inside it: far below what a viewer sees
    assert r.success and np.allclose(r.trajectory, [list(vs.rest_pose.values())], atol=1e-3)


# ----------------------------------------------------------------------------- solved


def at(result, name: str, t: float) -> float:
    return float(np.interp(t, result.times, result.curve(name)))


def solve_rows(vs, rows, **kw):
    al = alignment(rows)
    problem = build_problem(al, vs, BuildSettings(**kw))
    result = solver.solve(problem)
    assert result.success, (result.status, result.message)
    return al, problem, result


@pytest.mark.parametrize("fps", [24.0, 30.0, 60.0])
def test_baldy_solved(vs, fps):
    al, problem, r = solve_rows(vs, BALDY, fps=fps)
    assert r.status == solver.OPTIMAL, r.message
    times = [t.time for t in problem.parameter("jaw_open").targets]
    for ph, t in zip(al.phones, times):
        if ph.label in BILABIALS:
            assert at(r, "lip_aperture", t) <= 0.05, (ph, t)
    jaw = {base(ph.label): at(r, "jaw_open", t) for ph, t in zip(al.phones, times) if base(ph.label) in ("AA", "IY")}
    assert jaw["AA"] > jaw["IY"] + 0.3
    # the lips part at each release
    lip = r.curve("lip_aperture")
    for v in problem.parameter("lip_aperture").velocity_constraints:
        k = min(int(v.time * fps), problem.n_frames - 2)
        assert (lip[k + 1] - lip[k]) * fps >= v.min - 1e-6
    # rest pose at both ends
    for j, par in enumerate(problem.parameters):
        assert r.trajectory[0, j] == pytest.approx(par.rest_start, abs=1e-6)
        assert r.trajectory[-1, j] == pytest.approx(par.rest_end, abs=1e-6)


@pytest.mark.parametrize("rows", [BOAT, MOVE], ids=["boat", "move"])
def test_rounding_spreading_and_labiodentals_solved(vs, rows):
    al, problem, r = solve_rows(vs, rows)
    times = [t.time for t in problem.parameter("jaw_open").targets]
    prot = {}
    for ph, t in zip(al.phones, times):
        prot.setdefault(base(ph.label), []).append(at(r, "lip_protrusion", t))
        if ph.label in BILABIALS:
            assert at(r, "lip_aperture", t) <= 0.05, ph
        if ph.label in ("F", "V"):
            assert at(r, "lower_lip_tuck", t) >= 0.7, ph
        else:
            assert at(r, "lower_lip_tuck", t) <= 0.35, ph
    rounded = prot.get("UW", []) + prot.get("OW", [])
    assert rounded
    spread = prot.get("IY", []) + prot.get("AY", []) + prot.get("AE", [])
    assert min(rounded) > max(spread) + 0.3
    if "IY" in prot:
        assert min(rounded) > max(prot["IY"]) + 0.3


def test_tighter_constraint_damps_the_jaw(vs):
    peaks = []
    for c in (0.0, 1.0, 3.0):
        al, problem, r = solve_rows(vs, BALDY, constraint=c)
        t = next(t.time for t, ph in zip(problem.parameter("jaw_open").targets, al.phones) if ph.label == "AA1")
        peaks.append(at(r, "jaw_open", t))
    aa_mean = vs.viseme_for("AA1").mean["jaw_open"]
    assert peaks[0] == pytest.approx(aa_mean, abs=1e-3)  # no limits: the target is met
    assert peaks[0] > peaks[1] > peaks[2]


def test_dominance_slider_changes_the_curve_under_a_tight_constraint(vs):
    al = alignment(BALDY)
    aa = next(i for i, ph in enumerate(al.phones) if ph.label == "AA1")
    jaw = []
    for scale in (0.1, 1.0):
        p = build_problem(al, vs, BuildSettings(constraint=3.0, dominance_overrides={aa: scale}))
        r = solver.solve(p)
        assert r.success
        jaw.append(at(r, "jaw_open", p.parameter("jaw_open").targets[aa].time))
    assert jaw[1] > jaw[0] + 0.02


def test_rounding_is_anticipated_during_the_preceding_consonants(vs):
    # "let's go, it's strewn, the school, e twelve": consonant clusters before OW UW UW W
    rows = [("sil", 0.00, 0.10, ""),
            ("L", 0.10, 0.17, ""), ("EH1", 0.17, 0.32, ""), ("T", 0.32, 0.38, ""), ("S", 0.38, 0.47, ""),
            ("G", 0.47, 0.54, ""), ("OW1", 0.54, 0.74, ""),
            ("IH1", 0.74, 0.84, ""), ("T", 0.84, 0.90, ""), ("S", 0.90, 0.98, ""), ("S", 0.98, 1.06, ""),
            ("T", 1.06, 1.12, ""), ("R", 1.12, 1.18, ""), ("UW1", 1.18, 1.36, ""), ("N", 1.36, 1.44, ""),
            ("DH", 1.44, 1.50, ""), ("AH0", 1.50, 1.56, ""), ("S", 1.56, 1.65, ""), ("K", 1.65, 1.72, ""),
            ("UW1", 1.72, 1.90, ""), ("L", 1.90, 1.98, ""),
            ("IY1", 1.98, 2.10, ""), ("T", 2.10, 2.16, ""), ("W", 2.16, 2.23, ""), ("EH1", 2.23, 2.36, ""),
            ("L", 2.36, 2.42, ""), ("V", 2.42, 2.50, ""), ("sil", 2.50, 2.70, "")]
    al, problem, r = solve_rows(vs, rows)
    checked = 0
    for i, ph in enumerate(al.phones):
        if base(ph.label) not in ("UW", "OW", "W") or base(al.phones[i - 1].label) in ("EH", "IH", "AH"):
            continue
        # the last vowel before the cluster
        j = max(k for k in range(i) if vs.viseme_for(al.phones[k].label).category == "vowel"
                or al.phones[k].label == "sil")
        t_prev = problem.parameter("lip_protrusion").targets[j].time
        t_goal = problem.parameter("lip_protrusion").targets[i].time
        low = at(r, "lip_protrusion", t_prev)
        goal = at(r, "lip_protrusion", t_goal)
        reached = at(r, "lip_protrusion", ph.start)
        # by the time the rounded sound starts, at least 40% of the rounding is already there
        assert reached - low >= 0.4 * (goal - low), (ph, low, reached, goal)
        assert goal - low >= 0.4
        checked += 1
    assert checked == 4


# "eat stew, a pool": IY T S T UW, then AH P UW, and "if you": a pause, then F Y UW after a vowel
# more than the window away.
STEW = [
    ("sil", 0.00, 0.10, ""),
    ("IY1", 0.10, 0.25, "eat"), ("T", 0.25, 0.31, "eat"),
    ("S", 0.31, 0.40, "stew"), ("T", 0.40, 0.45, "stew"), ("UW1", 0.45, 0.62, "stew"),
    ("AH0", 0.62, 0.68, "a"), ("P", 0.68, 0.76, "pool"), ("UW1", 0.76, 0.92, "pool"), ("L", 0.92, 1.00, "pool"),
    ("sil", 1.00, 1.30, ""),
    ("M", 1.30, 1.38, "move"), ("UW1", 1.38, 1.55, "move"), ("V", 1.55, 1.62, "move"),
    ("sil", 1.62, 1.90, ""),
]


def test_anticipatory_rounding_gives_the_consonants_the_rounded_vowels_lips(vs):
    al = alignment(STEW)
    on = build_problem(al, vs)  # on by default
    off = build_problem(al, vs, BuildSettings(anticipatory_rounding=False))
    uw = vs.viseme_for("UW1")
    anticipating = {2, 3, 4, 7, 11}  # T S T before stew's UW, P before pool's UW, M before move's UW
    for par_on, par_off in zip(on.parameters, off.parameters):
        for i, (a, b) in enumerate(zip(par_on.targets, par_off.targets)):
            v = vs.viseme_for(al.phones[i].label)
            assert (a.time, a.weight, a.label) == (b.time, b.weight, b.label)  # only means and sigmas change
            assert (b.mean, b.sigma) == (v.mean[par_on.name], v.sigma[par_on.name])  # off: the old targets
            if i in anticipating and par_on.name in ("lip_protrusion", "lip_width"):
                assert a.mean == uw.mean[par_on.name], (i, par_on.name)
                # the range still admits the consonant's own mean: the anticipation never forbids it
                assert abs(a.mean - b.mean) + 3 * b.sigma <= 3 * a.sigma + 1e-12
            else:
                assert (a.mean, a.sigma) == (b.mean, b.sigma), (i, par_on.name)
        assert par_on.value_bounds == par_off.value_bounds  # the bilabials still close
        assert par_on.velocity_constraints == par_off.velocity_constraints
    # L after UW (no rounded sound follows) and V before silence keep their own targets
    assert on.parameter("lip_protrusion").targets[9].mean == vs.viseme_for("L").mean["lip_protrusion"]


def test_anticipatory_rounding_stops_at_vowels_pauses_rounded_consonants_and_the_window(vs):
    rows = [("sil", 0.00, 0.10, ""), ("IY1", 0.10, 0.25, ""), ("T", 0.25, 0.31, ""), ("S", 0.31, 0.40, ""),
            ("T", 0.40, 0.45, ""), ("UW1", 0.45, 0.62, ""),
            ("K", 0.62, 0.68, ""), ("SH", 0.68, 0.76, ""), ("N", 0.76, 0.82, ""), ("W", 0.82, 0.88, ""),
            ("EH1", 0.88, 1.00, ""), ("N", 1.00, 1.06, ""), ("N", 1.20, 1.26, ""), ("OW1", 1.26, 1.40, "")]
    al = alignment(rows)

    def rounded(settings):
        p = build_problem(al, vs, settings).parameter("lip_protrusion")
        return {i for i, t in enumerate(p.targets[:len(rows)])  # after them: the pause's gap rest
                if t.mean != vs.viseme_for(rows[i][0]).mean["lip_protrusion"]}

    # T S T before UW; K before SH (a rounded consonant, itself a trigger); N before W; N before OW
    # (the N at 1.00 is followed by a pause of 0.14 s: it does not anticipate); IY, UW, EH never change
    assert rounded(BuildSettings()) == {2, 3, 4, 6, 8, 12}
    # the window counts from the rounded phone's start back to each consonant's target time:
    # T at 0.28 is 170 ms before the UW starts, S at 0.355 95 ms, T at 0.425 25 ms
    assert rounded(BuildSettings(rounding_window=0.1)) == {3, 4, 6, 8, 12}
    assert rounded(BuildSettings(rounding_window=0.0)) == set()
    assert rounded(BuildSettings(anticipatory_rounding=False)) == set()
    assert BuildSettings().rounding_window is None  # unbounded look-ahead by default


def test_anticipatory_rounding_does_not_depend_on_key_times_without_pauses(vs):
    """With the default (unbounded) look-ahead the anticipated means depend on the labels and the
    pauses only: moving keys of a gap-free track (the editor's) changes target times, never means."""
    al = alignment(STEW[:-4])  # up to "pool", no pause inside
    moved = Alignment(phones=tuple(Phone(0.9 * ph.start + (0.05 if i else 0.0), 0.9 * ph.end + 0.05, ph.label, ph.word)
                                   for i, ph in enumerate(al.phones)), label_set=ARPABET, source="moved")
    a, b = build_problem(al, vs), build_problem(moved, vs)
    for pa, pb in zip(a.parameters, b.parameters):
        assert [(t.mean, t.sigma) for t in pa.targets[:len(al.phones)]] == \
            [(t.mean, t.sigma) for t in pb.targets[:len(al.phones)]], pa.name


def rounding_lead(result, problem, al, i):
    """Seconds from the rounding onset (protrusion velocity above 20% of its peak in the rise to the
    target of phone i, searched back from that peak) to the start of phone i."""
    fps = result.fps
    prot = result.curve("lip_protrusion")
    vel = np.diff(prot) * fps
    goal = int(problem.parameter("lip_protrusion").targets[i].time * fps)
    peak = int(np.argmax(vel[goal - int(0.25 * fps):goal])) + goal - int(0.25 * fps)
    q = peak
    while vel[q - 1] >= 0.2 * vel[peak]:
        q -= 1
    return al.phones[i].start - (q - 0.5) / fps


def test_anticipatory_rounding_starts_the_rounding_earlier_and_keeps_closure_and_tuck(vs):
    al = alignment(STEW)
    leads = {}
    for on in (False, True):
        problem = build_problem(al, vs, BuildSettings(anticipatory_rounding=on))
        r = solver.solve(problem)
        assert r.status == solver.OPTIMAL, r.message
        leads[on] = [rounding_lead(r, problem, al, i) for i in (5, 8, 12)]  # stew, pool, move
        for i, ph in enumerate(al.phones):
            t = problem.parameter("lip_aperture").targets[i].time
            if ph.label in BILABIALS:
                assert at(r, "lip_aperture", t) <= 0.05, (on, ph)
            if ph.label == "V":
                assert at(r, "lower_lip_tuck", t) >= 0.8, (on, ph)
        # the consonants right before pool's and stew's UW are already rounding
        if on:
            assert at(r, "lip_protrusion", problem.parameter("lip_protrusion").targets[7].time) > 0.6
            assert at(r, "lip_protrusion", problem.parameter("lip_protrusion").targets[4].time) > 0.8
    for off_lead, on_lead in zip(leads[False], leads[True]):
        assert on_lead >= off_lead + 0.02, leads
    assert min(leads[True]) >= 0.1, leads


def _read_alignment():
    io = pytest.importorskip("viseme_editor.io.alignment")
    return io.read_alignment


DATA = sorted((Path(__file__).parent / "data" / "alignments").glob("*my_name_is_not_baldy*"))


@pytest.mark.parametrize("path", DATA, ids=[p.name for p in DATA])
def test_imported_alignments_of_baldy_build_and_solve(vs, path):
    al = _read_alignment()(path)
    problem = build_problem(al, vs)
    r = solver.solve(problem)
    assert r.success, (r.status, r.message)
    closures = problem.parameter("lip_aperture").value_bounds
    assert len(closures) == 3  # m(y), (na)me, b(aldy)
    for b in closures:
        assert at(r, "lip_aperture", b.time) <= 0.05
    jaw = r.curve("jaw_open")
    times = [t.time for t in problem.parameter("jaw_open").targets]
    aa = [at(r, "jaw_open", t) for ph, t in zip(al.phones, times) if vs.viseme_for(ph.label, al.label_set).name == "AA"]
    iy = [at(r, "jaw_open", t) for ph, t in zip(al.phones, times) if vs.viseme_for(ph.label, al.label_set).name == "IY"]
    if aa and iy:
        assert min(aa) > max(iy)
    assert np.all(np.isfinite(jaw))


def test_settings_hash_and_builds_are_deterministic(vs, baldy):
    a = BuildSettings(dominance_overrides={1: {"jaw_open": 0.5}, 0: 0.2})
    b = BuildSettings(dominance_overrides={0: 0.2, 1: {"jaw_open": 0.5}})
    assert a == b and hash(a) == hash(b)
    assert build_problem(baldy, vs, a) == build_problem(baldy, vs, b)


# ----------------------------------------------------------------------------- property tests

from hypothesis import HealthCheck, given, settings as hsettings, strategies as st  # noqa: E402

_LABELS = {
    ARPABET: sorted(set(load_viseme_set().labels(ARPABET)) - {""}) + ["AA1", "IY0", "UW2", "QQ"],
    RHUBARB: list("ABCDEFGHX") + ["Z"],
    OCULUS: ["sil", "PP", "FF", "TH", "DD", "kk", "CH", "SS", "nn", "RR", "aa", "E", "ih", "oh", "ou"],
}


@st.composite
def tracks(draw):
    label_set = draw(st.sampled_from(sorted(_LABELS)))
    n = draw(st.integers(0, 25))
    t = draw(st.floats(0.0, 0.5))
    rows = []
    for _ in range(n):
        t += draw(st.sampled_from([0.0, 0.0, 0.0, 0.02, 0.3]))  # mostly contiguous, some gaps
        d = draw(st.floats(0.01, 0.3))
        rows.append((draw(st.sampled_from(_LABELS[label_set])), round(t, 4), round(t + d, 4), ""))
        t += d
    return alignment(rows, label_set=label_set)


@hsettings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(al=tracks(), fps=st.sampled_from([24.0, 30.0, 60.0]), constraint=st.sampled_from([0.0, 0.5, 1.0, 3.0]),
       audio=st.one_of(st.none(), st.floats(0.0, 8.0)))
def test_random_tracks_build_valid_problems_and_solve(al, fps, constraint, audio):
    vs = load_viseme_set()
    try:
        problem = build_problem(al, vs, BuildSettings(fps=fps, constraint=constraint), audio_duration=audio)
    except InputError as e:
        assert "QQ" in str(e) or "'Z'" in str(e)
        return
    assert Problem.from_dict(problem.to_dict()) == problem
    for par in problem.parameters:
        assert len(par.targets) >= len(al.phones)
    r = solver.solve(problem)
    assert r.success, (r.status, r.message)
    assert np.all(np.isfinite(r.trajectory))


def test_built_problems_keep_every_parameter_inside_0_1():
    """Value limits at every frame: an acceleration-limited curve would otherwise overshoot (the
    lips closer than touching before a bilabial, or a spread past full)."""
    import glob

    import solver
    from viseme_editor.io.alignment import read_alignment
    from viseme_editor.visemes import BuildSettings, build_problem, load_viseme_set

    vs = load_viseme_set()
    files = sorted(glob.glob(str(Path(__file__).parent / "data" / "alignments" / "*my_name_is_not_baldy*")))
    assert files
    for path in files:
        problem = build_problem(read_alignment(path), vs, BuildSettings(fps=60))
        assert all(p.value_min == 0.0 and p.value_max == 1.0 for p in problem.parameters)
        result = solver.solve(problem)
        assert result.success, (path, result.message)
        assert result.trajectory.min() >= 0.0 and result.trajectory.max() <= 1.0, path
    free = build_problem(read_alignment(files[0]), vs, BuildSettings(fps=60, value_limits=False))
    assert all(p.value_min is None and p.value_max is None for p in free.parameters)


def test_anticipatory_rounding_in_a_set_restricted_to_some_parameters(vs):
    """Rounded sounds are found from the visemes' own lip_protrusion, so a set restricted to some
    parameters (as the editor's partial rebuilds use) gets the same targets on each of them."""
    from dataclasses import replace

    al = alignment([(label.rstrip("012"), s, e, w) for label, s, e, w in STEW])  # no stress digits
    full = build_problem(al, vs)
    for keep in ("lip_width", "lip_protrusion", "lip_aperture"):
        sub = replace(vs, space=replace(vs.space, parameters=tuple(p for p in vs.space.parameters if p.name == keep)))
        assert build_problem(al, sub).parameter(keep) == full.parameter(keep), keep
