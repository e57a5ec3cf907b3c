"""Document model, undo commands, track edits and project files (no widgets)."""

from __future__ import annotations

import json
import math
import os
from dataclasses import replace

import numpy as np
import pytest

from qt_conftest import *  # noqa: F401,F403 - fixtures
from viseme_editor.core.errors import InputError
from viseme_editor.io import project as project_io
from viseme_editor.io.alignment import read_alignment
from viseme_editor.core import track as tr
from viseme_editor.core.track import DocumentState, VisemeKey

DEMO = os.path.join(os.path.dirname(__file__), "..", "resources", "demo")


@pytest.fixture
def demo_state():
    al = read_alignment(os.path.join(DEMO, "demo_alignment.csv"))
    return DocumentState(track=tr.track_from_alignment(al), words=al.words, transcript="my name is not baldy")


@pytest.fixture
def doc(qapp, demo_state):
    from viseme_editor.model.document import Document

    d = Document()
    d.load(demo_state)
    return d


def test_shift_is_bounded_by_unselected_neighbours():
    track = tuple(VisemeKey(t, "AA") for t in (0.1, 0.2, 0.3, 0.4))
    moved = tr.shifted(track, [1, 2], 1.0, end=2.0)
    assert moved[2].time == pytest.approx(0.4 - tr.MIN_SPACING)
    assert moved[1].time == pytest.approx(0.3 - tr.MIN_SPACING)
    moved = tr.shifted(track, [0], -1.0, end=2.0)
    assert moved[0].time == tr.EDGE
    assert [k.time for k in moved[1:]] == [0.2, 0.3, 0.4]


def test_snap_puts_the_grabbed_key_on_a_frame():
    track = tuple(VisemeKey(t, "AA") for t in (0.1, 0.21, 0.4))
    moved = tr.moved_to(track, track, [1, 2], 0.013, end=2.0, snap_fps=30.0)
    assert moved[1].time * 30 == pytest.approx(round(moved[1].time * 30))
    assert moved[2].time - moved[1].time == pytest.approx(0.19)  # the group keeps its spacing


def test_insert_keeps_order_and_spacing():
    track = tuple(VisemeKey(t, "AA") for t in (0.1, 0.2))
    new, i = tr.inserted(track, VisemeKey(0.2, "M"))
    assert i == 2 and new[2].time > new[1].time
    new, i = tr.inserted(track, VisemeKey(0.15, "M"))
    assert i == 1 and [k.label for k in new] == ["AA", "M", "AA"]


def test_problem_targets_are_the_key_times(doc):
    from viseme_editor.pipeline.problem import build_document_problem

    p = build_document_problem(doc.state, doc.viseme_set, 1.786)
    for par in p.parameters:
        assert [t.time for t in par.targets] == pytest.approx([k.time for k in doc.track])
    doc.set_sigma_scale([3], 2.0)
    doc.set_override([3], "jaw_open", 0.05)
    p2 = build_document_problem(doc.state, doc.viseme_set, 1.786)
    j = p.parameter_names.index("jaw_open")
    assert p2.parameters[j].targets[3].sigma == pytest.approx(2 * p.parameters[j].targets[3].sigma)
    assert p2.parameters[j].targets[3].weight == pytest.approx(0.05)
    assert p2.parameters[j].targets[2] == p.parameters[j].targets[2]


def test_moved_keys_problem_equals_the_full_build(doc):
    """A drag's problem derived from the one before is exactly the builder's, bilabial closures and
    releases, overrides, sigma scales and stressed vowels included; anything else is refused."""
    import random

    from viseme_editor.pipeline.problem import build_document_problem, moved_keys_problem

    vs, dur = doc.viseme_set, 1.786
    doc.set_sigma_scale([3], 2.0)
    doc.set_override([4], "lip_aperture", 0.3)
    doc.set_dominance([5], 0.5)
    state = doc.state
    labels = [k.label for k in state.track]
    assert any(lab.rstrip("012") in ("M", "B", "P") for lab in labels) and any(lab[-1:].isdigit() for lab in labels)
    problem = build_document_problem(state, vs, dur)
    assert any(p.value_bounds or p.velocity_constraints for p in problem.parameters)
    rng = random.Random(3)
    for step in range(25):
        idx = sorted(rng.sample(range(len(state.track)), rng.choice((1, 1, 2))))
        new = replace(state, track=tr.moved_to(state.track, state.track, idx, rng.uniform(-0.05, 0.05), dur))
        full = build_document_problem(new, vs, dur)
        for how in ("map", "rebuild"):
            derived = moved_keys_problem(state, problem, new, vs, dur, constraints=how)
            assert derived is not None
            assert derived[0] == full, f"step {step} ({how}): moving keys {idx} derived another problem than the builder's"
        state, problem = new, derived[0]
    # not only times: refused (the caller builds in full)
    relabelled = replace(state, track=tr.replaced(state.track, [2], label="AA1"))
    assert moved_keys_problem(state, problem, relabelled, vs, dur) is None
    scaled = replace(state, track=tr.replaced(state.track, [2], sigma_scale=3.0))
    assert moved_keys_problem(state, problem, scaled, vs, dur) is None
    assert moved_keys_problem(state, problem, replace(state, settings=replace(state.settings, constraint=2.0)), vs, dur) is None
    last = len(state.track) - 1
    longer = replace(state, track=tr.replaced(state.track, [last], time=dur + 1.0))
    # without audio, moving the last key past the clip's end lengthens the clip: refused
    assert moved_keys_problem(state, build_document_problem(state, vs, None), longer, vs, None) is None
    # with audio the recording sets the clip (a key past its end is targeted at its last frame)
    derived = moved_keys_problem(state, problem, longer, vs, dur)
    assert derived is not None and derived[0] == build_document_problem(longer, vs, dur)


def test_engine_derives_drag_problems_and_solves_them_like_full_builds():
    from viseme_editor.pipeline.problem import build_document_problem
    from viseme_editor.services.solve.engine import FULL, WINDOW, SolveEngine, SolveRequest

    al = read_alignment(os.path.join(DEMO, "demo_alignment.csv"))
    state = DocumentState(track=tr.track_from_alignment(al), words=al.words)
    engines = [SolveEngine(), SolveEngine()]
    outs = [e.run(SolveRequest(1, state, 1.786, "spacetime", FULL), lambda: False) for e in engines]
    base = state
    for rid, dt in enumerate((0.01, 0.02, -0.015), start=2):
        new = replace(state, track=tr.moved_to(state.track, state.track, [6], dt, 1.786))
        req = SolveRequest(rid, new, 1.786, "spacetime", WINDOW, rid - 1, base)
        # engine 1 gets the builder's full problem, engine 0 derives it from the one before
        engines[1]._problems[(new, 1.786)] = build_document_problem(new, engines[1]._viseme_set(None), 1.786)
        outs = [e.run(req, lambda: False) for e in engines]
        assert outs[0].mode == outs[1].mode == WINDOW
        assert np.array_equal(outs[0].result.trajectory, outs[1].result.trajectory)
        for a, b in zip(outs[0].targets.times + outs[0].targets.means + outs[0].targets.ranges,
                        outs[1].targets.times + outs[1].targets.means + outs[1].targets.ranges):
            assert np.array_equal(a, b)
        base = new
    assert engines[0].stats().derived == 3 and engines[1].stats().derived == 0


def test_full_request_checks_a_derived_problem_and_a_mismatch_stops_deriving(monkeypatch):
    """The end of a gesture solves the builder's problem even when a derived one is cached for its
    state; if they ever differ, the engine stops deriving."""
    from viseme_editor.pipeline import problem as model_problem
    from viseme_editor.services.solve.engine import FULL, WINDOW, SolveEngine, SolveRequest

    al = read_alignment(os.path.join(DEMO, "demo_alignment.csv"))
    state = DocumentState(track=tr.track_from_alignment(al), words=al.words)
    engine = SolveEngine()
    engine.run(SolveRequest(1, state, 1.786, "spacetime", FULL), lambda: False)
    moved = replace(state, track=tr.moved_to(state.track, state.track, [6], 0.02, 1.786))
    engine.run(SolveRequest(2, moved, 1.786, "spacetime", WINDOW, 1, state), lambda: False)
    assert engine.stats().derived == 1
    engine.run(SolveRequest(3, moved, 1.786, "spacetime", FULL, 2, moved), lambda: False)
    assert engine.stats().deriving and engine.stats().derive_mismatches == 0
    assert engine.problem(moved, 1.786) == model_problem.build_document_problem(moved, engine._viseme_set(None), 1.786)

    real = model_problem.moved_keys_problem

    def wrong(*args, **kwargs):  # a derivation that misses a change of the builder
        p, times, moved_ = real(*args, **kwargs)
        par = p.parameters[0]
        par = replace(par, targets=(replace(par.targets[0], mean=par.targets[0].mean + 0.1),) + par.targets[1:])
        return replace(p, parameters=(par,) + p.parameters[1:]), times, {}

    monkeypatch.setattr(model_problem, "moved_keys_problem", wrong)
    again = replace(state, track=tr.moved_to(state.track, state.track, [6], -0.02, 1.786))
    engine.run(SolveRequest(4, again, 1.786, "spacetime", WINDOW, 3, moved), lambda: False)
    out = engine.run(SolveRequest(5, again, 1.786, "spacetime", FULL, 4, again), lambda: False)
    assert engine.stats().derive_mismatches == 1 and not engine.stats().deriving
    exact = model_problem.build_document_problem(again, engine._viseme_set(None), 1.786)
    assert engine.problem(again, 1.786) == exact
    assert np.array_equal(out.targets.means[0], [t.mean for t in exact.parameters[0].targets])
    later = replace(state, track=tr.moved_to(state.track, state.track, [6], 0.01, 1.786))
    engine.run(SolveRequest(6, later, 1.786, "spacetime", WINDOW, 5, again), lambda: False)
    assert engine.stats().derived == 2  # no more derivations


def test_gesture_merges_into_one_undo_step_and_undo_restores_exactly(doc):
    before = doc.state
    base = doc.track
    key = doc.begin_gesture()
    for dt in (0.001, 0.004, 0.01, 0.02):
        doc.move_keys([5], base, dt, merge_key=key)
    doc.end_gesture()
    assert doc.undo_stack.count() == 1
    assert doc.track[5].time == pytest.approx(base[5].time + 0.02)
    doc.undo_stack.undo()
    assert doc.state == before
    doc.undo_stack.redo()
    assert doc.track[5].time == pytest.approx(base[5].time + 0.02)


def test_bad_label_changes_nothing(doc):
    before = doc.state
    with pytest.raises(InputError):
        doc.relabel([2], "QQQ")
    assert doc.state == before and doc.undo_stack.count() == 0


def test_project_round_trip_with_relative_audio(tmp_path, doc):
    audio = tmp_path / "media" / "take.wav"
    audio.parent.mkdir()
    audio.write_bytes(b"x")
    doc.set_dominance([1, 2], 0.5)
    doc.set_override([4], "lip_width", 0.9)
    doc.set_settings(fps=60.0, constraint=2.0, overlay="spline")
    path = tmp_path / "p" / "song.vproj"
    path.parent.mkdir()
    project_io.save_project(str(path), doc.state, str(audio))
    raw = json.loads(path.read_text())
    assert raw["version"] == project_io.VERSION and raw["audio"] == "../media/take.wav"
    data = project_io.load_project(str(path))
    assert data.state == doc.state
    assert data.audio_path == os.path.normpath(str(audio))


@pytest.mark.parametrize("content, needle", [
    (b"", "empty"),
    (b"\xff\xfe\x00garbage", "UTF-8"),
    (b"{not json", "JSON"),
    (b"[1, 2]", "JSON object"),
    (b'{"format": "something-else", "version": 1}', "not a viseme editor project"),
    (b'{"format": "viseme-editor-project", "version": 99}', "newer"),
    (b'{"format": "viseme-editor-project", "version": 1, "track": [{"time": "x", "label": "M"}]}', "track[0].time"),
    (b'{"format": "viseme-editor-project", "version": 1, "track": [{"time": NaN, "label": "M"}]}', "NaN"),
    (b'{"format": "viseme-editor-project", "version": 1, "track": [{"time": 0.2, "label": "M"},'
     b' {"time": 0.1, "label": "M"}]}', "increasing"),
    (b'{"format": "viseme-editor-project", "version": 1, "settings": {"model": "__import__(\'os\')"}}', "settings.model"),
])
def test_bad_project_files_name_the_file_and_problem(tmp_path, content, needle):
    path = tmp_path / "bad.vproj"
    path.write_bytes(content)
    with pytest.raises(InputError) as e:
        project_io.load_project(str(path))
    assert "bad.vproj" in str(e.value) and needle in str(e.value)


def test_atomic_save_keeps_old_file_when_writing_fails(tmp_path, doc, monkeypatch):
    path = tmp_path / "a.vproj"
    project_io.save_project(str(path), doc.state, None)
    old = path.read_bytes()
    def fail(*args):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(InputError) as e:
        project_io.save_project(str(path), replace(doc.state, transcript="changed"), None)
    assert "a.vproj" in str(e.value) and "No space left" in str(e.value)
    assert path.read_bytes() == old
    assert [p.name for p in tmp_path.iterdir()] == ["a.vproj"]  # no temporary file left behind


def test_engine_and_track_logic_import_no_qt():
    import subprocess
    import sys

    code = ("import sys; import viseme_editor.core.track, viseme_editor.pipeline.problem, "
            "viseme_editor.services.solve.engine; "
            "print([m for m in sys.modules if m.startswith('PySide6')])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "[]"


def test_engine_solves_a_window_then_full_without_qt(tmp_path):
    from viseme_editor.pipeline.problem import build_document_problem
    from viseme_editor.services.solve.engine import FULL, WINDOW, SolveEngine, SolveRequest, Status

    al = read_alignment(os.path.join(DEMO, "demo_alignment.csv"))
    state = DocumentState(track=tr.track_from_alignment(al), words=al.words)
    engine = SolveEngine()
    first = engine.run(SolveRequest(1, state, 1.786, "spacetime", FULL), lambda: False)
    assert first.result.status == "optimal" and first.mode == FULL
    moved = replace(state, track=tr.shifted(state.track, [8], 0.02, 2.0))
    win = engine.run(SolveRequest(2, moved, 1.786, "spacetime", WINDOW, 1, state), lambda: False)
    assert win.mode == WINDOW and win.result.window is not None
    full = engine.run(SolveRequest(3, moved, 1.786, "spacetime", FULL, 2, moved), lambda: False)
    assert full.mode == FULL
    import numpy as np

    assert np.abs(full.result.trajectory - win.result.trajectory).max() < 0.02
    cancelled = engine.run(SolveRequest(4, state, 1.786, "spacetime", FULL), lambda: True)
    assert cancelled.status is Status.CANCELLED


def test_a_gesture_is_one_undo_step_and_one_that_returns_to_its_start_leaves_none(doc):
    start = doc.state
    key = doc.begin_gesture()
    base = doc.track
    doc.move_keys([5], base, 0.01, merge_key=key)
    doc.move_keys([5], base, 0.03, merge_key=key)
    assert doc.undo_stack.count() == 1 and doc.dirty  # on the stack at once: dirty, autosaved
    doc.end_gesture()
    assert doc.undo_stack.count() == 1 and doc.undo_stack.undoText() == "Move viseme"
    moved = doc.state
    doc.undo_stack.undo()
    assert doc.state == start
    doc.undo_stack.redo()
    assert doc.state == moved
    # a drag back to where it began leaves no step behind
    key = doc.begin_gesture()
    base = doc.track
    doc.move_keys([5], base, 0.02, merge_key=key)
    doc.move_keys([5], base, 0.0, merge_key=key)
    doc.end_gesture()
    assert doc.state == moved and doc.undo_stack.count() == 1


def test_undo_in_the_middle_of_a_gesture_undoes_the_gesture_so_far(doc):
    doc.set_sigma_scale([2], 2.0)
    after_sigma = doc.state
    key = doc.begin_gesture()
    doc.move_keys([5], doc.track, 0.02, merge_key=key)
    doc.undo_stack.undo()  # Ctrl+Z while the mouse is still down
    assert doc.state == after_sigma
    doc.end_gesture()
    assert doc.state == after_sigma and doc.undo_stack.undoText() == "Sigma scale"


def test_snap_applies_to_inserts_and_nudges_too(doc):
    fps = doc.settings.fps
    index = doc.insert_key(1.75 + 0.37 / fps, "M", snap=True)
    assert doc.track[index].time * fps == pytest.approx(round(doc.track[index].time * fps), abs=1e-9)
    assert doc.track[0].time < 0.17 and doc.track[1].time > 0.25  # an empty stretch for the nudges
    off = doc.insert_key(6.8 / fps, "B")  # no snap: between frames
    t = doc.track[off].time
    assert abs(t * fps - round(t * fps)) > 0.1
    doc.nudge([off], 1, snap=True)  # from between frames: the next frame to the right
    assert doc.track[off].time * fps == pytest.approx(math.floor(t * fps) + 1, abs=1e-9)
    doc.nudge([off], -1, snap=True)
    assert doc.track[off].time * fps == pytest.approx(math.floor(t * fps), abs=1e-9)
    doc.nudge([off], -1)  # without snap: exactly one frame
    assert doc.track[off].time * fps == pytest.approx(math.floor(t * fps) - 1, abs=1e-9)


def test_selection_never_lands_on_a_kept_key_after_an_edit_that_keeps_the_length(qapp):
    """A re-align that drops one key and adds another keeps the track's length: the selection must
    not fall back to the old positions, where a kept neighbour now sits (found by review)."""
    from viseme_editor.model.document import Document
    from viseme_editor.model.selection import Selection

    def key(t, label):
        return VisemeKey(time=t, label=label)

    d = Document()
    d.load(DocumentState(track=(key(0.1, "AA"), key(0.2, "B"), key(0.3, "IY"), key(0.4, "M"), key(0.5, "OW"),
                                key(0.6, "S"))))
    sel = Selection(d)
    sel.set([1, 3, 4])  # B, M, OW
    kept = d.track
    new = (kept[0], key(0.17, "P"), key(0.24, "EH"), kept[2], key(0.45, "N"), kept[5])
    d.set_track(new, "Automatic alignment")
    assert "IY" not in [d.track[i].label for i in sel.indices]
    # a key replaced in place (same length, a new object there) keeps its selection
    sel.set([3])
    d.relabel([3], "AA")
    assert sel.indices == (3,)
