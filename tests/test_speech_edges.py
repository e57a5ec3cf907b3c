"""Speech realism at the edges, on a few of tests/benchmarks/edges_bench.py's utterances: clips cut
tight on speech (espeak-ng, forced-aligned by pocketsphinx), speech with silence around it, the demo
and a Papagayo file without a trailing rest. Measured with tests/speech_edges_support.py."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np
import pytest
import soundfile as sf

from speech_edges_support import acceleration_excess, boundary_misses, pause_reports, realism
from viseme_editor import pipeline
from viseme_editor.core.alignment import ARPABET, Alignment, Phone
from viseme_editor.io.export._common import ExportData
from viseme_editor.io.export.curves import render_csv
from viseme_editor.phonetics import espeak
from viseme_editor.visemes import BuildSettings, build_problem, load_viseme_set
from viseme_editor.visemes.builder import pause_silences, pauses_between, rest_ends, resolve_track

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "resources" / "demo"
PAPAGAYO = ROOT / "tests" / "data" / "alignments" / "papagayo_my_name_is_not_baldy.pgo"
needs_espeak = pytest.mark.skipif(not espeak.espeak_available(), reason="espeak-ng library not installed")

# (text, voice, rate, seconds of silence before, after)
SPOKEN = [
    ("Five wives viewed the vivid violet vase.", "en-us", 175, 0.0, 0.0),
    ("We were away a year ago.", "en", 140, 0.0, 0.0),
    ("Bob bought a bumpy map, and then he left.", "en-us", 175, 0.0, 0.0),
    ("Would you like a cup of warm milk?", "en-029", 175, 0.4, 0.6),
]


def fresh_decoder() -> None:
    """A new pocketsphinx decoder, without the words earlier alignments in this process added."""
    from viseme_editor.phonetics import forced_align

    with forced_align._lock:
        forced_align._decoder = None
        forced_align._added.clear()


@pytest.fixture(scope="module")
def spoken(tmp_path_factory):
    if not espeak.espeak_available():
        pytest.skip("espeak-ng library not installed")
    fresh_decoder()
    folder = tmp_path_factory.mktemp("edges")
    out = []
    for i, (text, voice, rate, before, after) in enumerate(SPOKEN):
        s = espeak.synthesize(text, voice=voice, rate_wpm=rate)
        sr = s.sample_rate
        x = np.concatenate([np.zeros(int(before * sr), np.float32), s.samples, np.zeros(int(after * sr), np.float32)])
        path = folder / f"u{i}.wav"
        sf.write(path, x, sr, subtype="PCM_16")
        out.append((text, before, pipeline.run(path, text=text)))
    return out


# The takes of SPOKEN aligned and solved in a fresh interpreter, as `viseme-solve` runs them: in
# the test process, state left by earlier tests (not found yet) once moved an alignment by a frame.
FRESH_RUN = r"""
import json, sys
import numpy as np, soundfile as sf
spoken, folder = json.loads(sys.argv[1]), sys.argv[2]
from speech_edges_support import boundary_misses
from viseme_editor import pipeline
from viseme_editor.phonetics import espeak
out = []
for i, (text, voice, rate, before, after) in enumerate(spoken):
    s = espeak.synthesize(text, voice=voice, rate_wpm=rate)
    sr = s.sample_rate
    x = np.concatenate([np.zeros(int(before * sr), np.float32), s.samples, np.zeros(int(after * sr), np.float32)])
    path = f"{folder}/take{i}.wav"
    sf.write(path, x, sr, subtype="PCM_16")
    run = pipeline.run(path, text=text)
    out.append({"text": text, "source": run.alignment.source, "status": run.status,
                "missed": [m.describe() for m in run.missed],
                "at_edges": [m.describe() for m in boundary_misses(run)]})
print(json.dumps(out))
"""


@needs_espeak
def test_tight_clips_solve_optimal_and_miss_nothing_at_their_edges(tmp_path):
    import json
    import os
    import subprocess
    import sys

    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), str(ROOT / "tests"), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.run([sys.executable, "-c", FRESH_RUN, json.dumps(SPOKEN), str(tmp_path)], env=env,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    for take in json.loads(proc.stdout.strip().splitlines()[-1]):
        assert take["source"] == "pocketsphinx", take
        assert take["status"] == "optimal", take
        assert not take["at_edges"], take


@needs_espeak
def test_a_clip_that_starts_on_speech_starts_in_motion(spoken):
    text, _before, run = spoken[0]  # "Five ...": the F starts a few ms into the clip
    first = run.track[0]
    assert first.phoneme == "F" and first.start < 0.05
    tuck = run.problem.parameter("lower_lip_tuck")
    assert tuck.rest_start is None  # the lip cannot get from rest onto the teeth in time
    assert float(np.interp(first.time, run.result.times, run.result.curve("lower_lip_tuck"))) >= 0.95 - 3 * 0.05 - 1e-3


@needs_espeak
def test_silence_around_speech_keeps_the_rest_pose_and_the_mouth_rests_in_it(spoken):
    text, before, run = spoken[3]
    assert run.track[0].viseme == "sil" and run.track[-1].viseme == "sil"
    for par in run.problem.parameters:
        assert par.rest_start is not None and par.rest_end is not None, par.name
    final = [p for p in pause_reports(run) if p.final]
    assert len(final) == len(run.problem.parameters)
    assert all(p.ok for p in final), [p for p in final if not p.ok]


@needs_espeak
def test_the_clip_is_the_recording_and_the_realism_checks_hold(spoken):
    for text, before, run in spoken:
        assert run.problem.n_frames == math.floor(run.audio_duration * run.problem.fps + 1e-9) + 1
        assert acceleration_excess(run)[0] == 0
        failures = realism(run)
        assert not failures["bilabial"] and not failures["labiodental"], (text, failures)


def test_demo_exports_stay_in_0_1_and_rest_after_the_last_phone():
    run = pipeline.run(DEMO / "demo_alignment.csv", audio=DEMO / "demo.wav")
    assert run.status == "optimal"
    rows = list(csv.reader(io.StringIO(render_csv(ExportData.from_pipeline(run)))))
    values = np.array([[float(v) for v in row[2:]] for row in rows[1:]])
    assert len(values) == math.floor(run.audio_duration * 30 + 1e-9) + 1
    assert values.min() >= 0.0 and values.max() <= 1.0
    # lip_width used to spread past IY to the top of its range and swing to 0.30 in the final silence
    width = [p for p in pause_reports(run) if p.final and p.parameter == "lip_width"]
    assert width and width[0].extrema <= 1 and width[0].overshoot <= 0.03 and width[0].ok


def test_papagayo_without_a_trailing_rest_settles_after_the_last_key():
    """The phrase ends 0.17 s after its last key (E): no pause to rest in, a free end. The curves
    settle there instead of running on (the jaw ran to 1.0 by the last frame)."""
    run = pipeline.run(PAPAGAYO)
    r = run.result
    last = run.track[-1]
    after = r.times >= last.time
    for name in ("jaw_open", "lip_aperture", "lip_width", "lip_protrusion", "upper_lip_raise"):
        # (the tongue tip, pinned to rest at the end, still dips 0.1 below it after the T -> E release)
        j = r.parameter_names.index(name)
        x = r.trajectory[after, j]
        reached = float(np.interp(last.time, r.times, r.trajectory[:, j]))
        hull = [reached, run.problem.parameter(name).targets[len(run.track) - 1].mean,
                run.viseme_set.parameter(name).rest]
        assert min(hull) - 0.05 <= x.min() and x.max() <= max(hull) + 0.05, (name, hull, x)


# ----------------------------------------------------------------------------- builder rules


@pytest.fixture(scope="module")
def vs():
    return load_viseme_set()


def track(rows):
    return Alignment(phones=tuple(Phone(s, e, label, w) for label, s, e, w in rows), label_set=ARPABET, source="test")


FIVE = [("F", 0.02, 0.08, "five"), ("AY1", 0.08, 0.25, "five"), ("V", 0.25, 0.32, "five")]


def test_rest_is_held_only_where_the_limits_reach_it(vs):
    tight = build_problem(track(FIVE), vs)
    tuck = tight.parameter("lower_lip_tuck")
    assert tuck.rest_start is None and tuck.rest_end is None  # F at the start, V at the end
    padded = build_problem(track([("sil", 0.0, 0.5, "")] + [(l, s + 0.5, e + 0.5, w) for l, s, e, w in FIVE]
                                 + [("sil", 0.82, 1.4, "")]), vs)
    assert all(p.rest_start is not None and p.rest_end is not None for p in padded.parameters)
    off = build_problem(track(FIVE), vs, BuildSettings(rest_pose=False))
    assert all(p.rest_start is None and p.rest_end is None for p in off.parameters)


def test_rest_ends_follow_the_reach_time():
    # a move of 0.5 under 100 /s^2 and 10 /s takes 2 sqrt(0.5 / 100) = 0.141 s, plus two frames at 30 fps
    assert rest_ends([(0.25, 0.5)], 0.0, 2.0, 100.0, 10.0, 10.0, 30.0) == (True, True)
    assert rest_ends([(0.22, 0.5)], 0.0, 2.0, 100.0, 10.0, 10.0, 30.0) == (True, True)
    assert rest_ends([(0.19, 0.5)], 0.0, 2.0, 100.0, 10.0, 10.0, 30.0) == (False, True)
    assert rest_ends([(0.19, 0.5)], 0.0, 2.0, 100.0, 3.0, 3.0, 30.0) == (False, True)  # 0.5 / 3 + 3 / 100 s
    assert rest_ends([(1.9, 0.5)], 0.0, 2.0, 100.0, 10.0, 10.0, 30.0) == (True, False)


def test_pauses_get_silence_terms_up_to_when_the_next_phone_needs_the_mouth(vs):
    rows = [("M", 0.0, 0.1, "my"), ("AY1", 0.1, 0.3, "my"), ("sil", 0.3, 0.9, ""),
            ("N", 0.9, 0.95, "name"), ("EY1", 0.95, 1.1, "name"), ("sil", 1.1, 1.2, ""), ("M", 1.2, 1.3, "me"),
            ("IY1", 1.3, 1.5, "me")]
    al = track(rows)
    problem = build_problem(al, vs, audio_duration=2.0)
    spans = pauses_between(al.phones, resolve_track(al, vs), problem.duration, 0.15)
    assert spans == [(0.3, 0.9, 2), (1.5, 2.0, None)]  # the 0.1 s pause is too short to rest in
    jaw = problem.parameter("jaw_open")
    pulls = [q for q in jaw.silences if q.weight > 0]
    assert [round(q.start, 3) for q in pulls] == [0.3, 1.5]
    assert pulls[0].end < 0.9 and pulls[1].end == pytest.approx(2.0)
    assert all(q.value == vs.parameter("jaw_open").rest for q in pulls)
    # the clip starts on the M: the jaw is free there, and damped up to its first target
    assert jaw.rest_start is None and [(q.start, q.weight) for q in jaw.silences if q.weight == 0] == [(0.0, 0.0)]
    assert not build_problem(al, vs, BuildSettings(pause_min=None), audio_duration=2.0).parameter("jaw_open").silences
    assert pause_silences(spans, [0.5] * 6, 0.1, None, None, None, BuildSettings(silence_weight=0, silence_damping=0)) == ()
