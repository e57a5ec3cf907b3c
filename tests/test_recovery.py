"""Crash recovery with several recovery files, damaged ones, and an autosave that cannot write.

Crashed sessions are simulated as the editor leaves them: real Editor objects edit real projects,
their real Autosaver writes the recovery file, the editor is closed with the changes unsaved (a
crash leaves the file just so) and the file is renamed to the process id of a process that has
exited (find_recovery_files offers a file only when its owner is gone). A new Editor's open() then
offers them through the recording prompter.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from qt_conftest import *  # noqa: F401,F403 - fixtures


def dead_pid() -> int:
    """The id of a process that has exited (not reused within a test)."""
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def as_crashed(path: str, pid: int) -> str:
    """The recovery file renamed as if written by the process `pid`."""
    folder, name = os.path.split(path)
    prefix, _own_pid, rest = name.split("-", 2)
    target = os.path.join(folder, f"{prefix}-{pid}-{rest}")
    os.replace(path, target)
    return target


@pytest.fixture
def editors(qtbot, isolated_settings):
    """make(prompter, recovery_dir, **kw): an Editor, closed at the end of the test."""
    from viseme_editor.app import Editor

    made = []

    def make(prompter, recovery_dir, **kw):
        ed = Editor(prompter=prompter, recovery_dir=recovery_dir, show=False, **kw)
        qtbot.addWidget(ed.window)
        made.append(ed)
        return ed

    yield make
    for ed in made:
        ed.document.undo_stack.setClean()
        ed.close()


def crashed_session(qtbot, make, rec: str, project: str, dominance: float) -> tuple[str, object]:
    """An editor saves the demo as `project`, edits it, autosaves and crashes: (recovery file, edited state)."""
    from qt_conftest import RecordingPrompter

    ed = make(RecordingPrompter(), rec)
    with qtbot.waitSignal(ed.runner.applied, timeout=15000):
        assert ed.open(None)
    assert ed.session.save_as(project)
    ed.document.set_dominance([3], dominance)
    assert ed.autosaver.save_now()
    edited = ed.document.state
    ed.close()  # unsaved: the recovery file stays, as after a crash
    return as_crashed(ed.autosaver.path, dead_pid()), edited


@pytest.fixture
def two_crashes(qtbot, editors, tmp_path):
    """Two crashed sessions on a.vproj and b.vproj (b the newer) and a truncated recovery file."""
    rec = str(tmp_path / "recovery")
    a_file, a_state = crashed_session(qtbot, editors, rec, str(tmp_path / "a.vproj"), 0.25)
    b_file, b_state = crashed_session(qtbot, editors, rec, str(tmp_path / "b.vproj"), 0.5)
    os.utime(a_file, (1_000_000_000, 1_000_000_000))  # a the older
    with open(b_file, encoding="utf-8") as f:
        text = f.read()
    damaged = os.path.join(rec, f"session-{dead_pid()}-1.recovery.vproj")
    with open(damaged, "w", encoding="utf-8") as f:
        f.write(text[: len(text) // 2])  # the newest: a write cut short
    return {"rec": rec, "a": (a_file, a_state), "b": (b_file, b_state), "damaged": damaged, "tmp": tmp_path}


def _offered(prompter, index: int = -1) -> list[str]:
    return [os.path.basename(e.project) for e in prompter.recoveries[index]]


def test_every_crashed_session_is_offered_and_later_keeps_them(qtbot, editors, two_crashes):
    from qt_conftest import RecordingPrompter

    c = two_crashes
    p = RecordingPrompter()  # no answer: Later
    ed = editors(p, c["rec"])
    assert ed.open(None)  # nothing recovered: the demo opens
    assert ed.document.name == "demo" and not ed.document.dirty
    assert _offered(p) == ["b.vproj", "a.vproj"]  # both, newest first; the damaged newest hides neither
    entry = p.recoveries[0][0]
    assert entry.size == os.path.getsize(c["b"][0]) and entry.saved_at > 0 and entry.time_text
    # the damaged one: named in a message, kept aside on disk, not offered
    (title, text), = p.errors
    assert title == "Cannot recover" and os.path.basename(c["damaged"]) in text and "JSON" in text
    assert not os.path.exists(c["damaged"]) and os.path.exists(c["damaged"] + ".damaged")
    assert os.path.exists(c["a"][0]) and os.path.exists(c["b"][0])

    # the next start offers both again and says nothing more about the damaged file
    p2 = RecordingPrompter()
    assert editors(p2, c["rec"]).open(None)
    assert _offered(p2) == ["b.vproj", "a.vproj"] and p2.errors == []


def test_recovering_one_keeps_the_other_for_the_next_start(qtbot, editors, two_crashes):
    from qt_conftest import RecordingPrompter

    c = two_crashes
    p = RecordingPrompter()
    p.answer("choose_recovery", (1, False))  # a.vproj: Recover
    ed = editors(p, c["rec"])
    assert ed.open(None)
    assert ed.document.state == c["a"][1] and ed.document.dirty
    assert ed.document.path == str(c["tmp"] / "a.vproj")
    assert not os.path.exists(c["a"][0])  # its work is in this editor's own recovery file now
    assert os.path.exists(ed.autosaver.path)
    assert os.path.exists(c["b"][0])

    ed.document.undo_stack.setClean()  # as if saved: its own recovery file goes
    ed.close()
    p2 = RecordingPrompter()
    p2.answer("choose_recovery", (0, False))
    ed2 = editors(p2, c["rec"])
    assert ed2.open(None)
    assert _offered(p2) == ["b.vproj"] and ed2.document.state == c["b"][1]


def test_discarding_one_deletes_only_it_and_asks_about_the_rest(qtbot, editors, two_crashes):
    from qt_conftest import RecordingPrompter

    c = two_crashes
    p = RecordingPrompter()
    p.answer("choose_recovery", (0, True), (None, False))  # b: Discard; then a: Later
    assert editors(p, c["rec"]).open(None)
    assert [_offered(p, i) for i in range(2)] == [["b.vproj", "a.vproj"], ["a.vproj"]]
    assert not os.path.exists(c["b"][0]) and os.path.exists(c["a"][0])
    assert os.path.exists(c["damaged"] + ".damaged")


def test_discard_all_deletes_the_offered_files_only(qtbot, editors, two_crashes):
    from qt_conftest import RecordingPrompter

    c = two_crashes
    p = RecordingPrompter()
    p.answer("choose_recovery", (None, True))
    assert editors(p, c["rec"]).open(None)
    assert sorted(os.listdir(c["rec"])) == [os.path.basename(c["damaged"]) + ".damaged"]


def test_a_damaged_file_alone_is_reported_once_and_the_launch_goes_on(qtbot, editors, tmp_path):
    from qt_conftest import RecordingPrompter

    rec = tmp_path / "recovery"
    rec.mkdir()
    damaged = rec / f"session-{dead_pid()}-1.recovery.vproj"
    damaged.write_text('{"format": "viseme-editor-project", "version": 1, "track": [{"time": 0.', encoding="utf-8")
    p = RecordingPrompter()
    assert editors(p, str(rec)).open(None)  # the demo opens
    assert len(p.errors) == 1 and damaged.name in p.errors[0][1] and p.recoveries == []
    p2 = RecordingPrompter()
    assert editors(p2, str(rec)).open(None)
    assert p2.errors == [] and p2.recoveries == []
    assert os.path.exists(str(damaged) + ".damaged")


# ---------------------------------------------------------------------------- autosave cannot write


@pytest.fixture
def small_disk(tmp_path):
    """(folder, mounted): a folder on a 64 KB tmpfs (a real ENOSPC) when this process may mount one,
    else a plain folder (mounted False)."""
    folder = tmp_path / "small"
    folder.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(folder)],
                             capture_output=True).returncode == 0
    yield folder, mounted
    if mounted:
        subprocess.run(["umount", "-l", str(folder)], check=True)


def fill(folder) -> str:
    """Fill the disk of `folder`; the filler file (delete it to free the space)."""
    filler = os.path.join(folder, "filler")
    fd = os.open(filler, os.O_WRONLY | os.O_CREAT)
    try:
        while os.write(fd, b"\0" * 1024):
            pass
    except OSError:  # ENOSPC: full
        pass
    finally:
        os.close(fd)
    return filler


def test_autosave_failure_is_shown_once_retried_and_its_recovery_said(qtbot, editors, tmp_path, small_disk):
    """A full disk (tmpfs) or, where mounting is not allowed, a recovery folder blocked by a file."""
    from qt_conftest import RecordingPrompter

    disk, mounted = small_disk
    if mounted:
        rec = str(disk / "recovery")
        os.mkdir(rec)
        blocker = fill(disk)
        reason = "No space left"
    else:
        rec = str(tmp_path / "recovery")
        blocker = rec
        with open(rec, "w") as f:
            f.write("a file where the folder should be")
        reason = "File exists"
    print("autosave failure made by", "a full tmpfs" if mounted else "a file in the folder's place")
    ed = editors(RecordingPrompter(), rec, autosave_ms=30)
    with qtbot.waitSignal(ed.runner.applied, timeout=15000):
        ed.open(None)
    failures = []
    ed.autosaver.failed.connect(failures.append)
    ed.document.set_dominance([3], 0.25)
    qtbot.waitUntil(lambda: not ed.window.autosave_label.isHidden(), timeout=5000)  # the window is not shown
    qtbot.wait(200)  # several more intervals: still retrying, warned once
    assert len(failures) == 1
    label = ed.window.autosave_label.text()
    assert rec in label and reason in label and "Autosave" in label and "cannot write the output" not in label
    assert ed.autosaver.problem is not None and not os.path.exists(ed.autosaver.path)

    os.remove(blocker)  # space again (or the folder can be made)
    with qtbot.waitSignal(ed.autosaver.resumed, timeout=5000):
        pass
    assert ed.window.autosave_label.isHidden() and "works again" in ed.window.statusBar().currentMessage()
    assert os.path.exists(ed.autosaver.path) and ed.autosaver.problem is None


# ---------------------------------------------------------------------------- saves into a full disk


def test_saving_into_a_full_disk_says_no_space_left(qtbot, editors, tmp_path, small_disk, monkeypatch):
    from qt_conftest import RecordingPrompter
    import errno

    disk, mounted = small_disk
    folder = str(disk)
    if mounted:
        print("full disk: a real 64 KB tmpfs")
        fill(folder)
    else:
        print("full disk: os.fdopen's file object raises ENOSPC (mounting a tmpfs is not allowed here)")
        real_fdopen = os.fdopen

        class FullDisk:
            def __init__(self, f):
                self.f = f

            def write(self, data):
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

            def __getattr__(self, name):
                return getattr(self.f, name)

            def __enter__(self):
                return self

            def __exit__(self, *exc):
                self.f.close()

        monkeypatch.setattr(os, "fdopen", lambda *a, **k: FullDisk(real_fdopen(*a, **k)))
    p = RecordingPrompter()
    ed = editors(p, str(tmp_path / "recovery"))
    with qtbot.waitSignal(ed.runner.applied, timeout=15000):
        ed.open(None)
    target = os.path.join(folder, "take.vproj")
    assert not ed.session.save_as(target)
    (title, text), = p.errors
    assert title == "Cannot save" and f"No space left on the disk of {folder}" in text and target in text
    assert [f for f in os.listdir(folder) if f != "filler"] == []  # no partial project, no temporary file


@pytest.mark.parametrize("code, words", [("EROFS", "is on a read-only disk"), ("EACCES", "No permission to write in"),
                                         ("EDQUOT", "disk quota"), ("ENOSPC", "No space left on the disk of")])
def test_write_errors_are_said_in_plain_words_naming_the_folder(tmp_path, monkeypatch, code, words):
    import errno

    from viseme_editor.core.errors import InputError
    from viseme_editor.io.atomic import write_atomic

    def refuse(*a, **k):
        raise OSError(getattr(errno, code), os.strerror(getattr(errno, code)))

    monkeypatch.setattr("tempfile.mkstemp", refuse)
    with pytest.raises(InputError) as info:
        write_atomic(tmp_path / "out.txt", "x")
    assert words in str(info.value) and str(tmp_path) in str(info.value)


# ---------------------------------------------------------------------------- unknown overrides


def test_an_override_of_a_parameter_the_set_lacks_is_said_ignored_and_kept(qtbot, editors, tmp_path):
    from qt_conftest import RecordingPrompter
    from viseme_editor.io import project as project_io
    from viseme_editor.pipeline.problem import build_document_problem

    p = RecordingPrompter()
    ed = editors(p, str(tmp_path / "recovery"))
    with qtbot.waitSignal(ed.runner.applied, timeout=15000):
        ed.open(None)
    path = str(tmp_path / "nose.vproj")
    assert ed.session.save_as(path)
    with open(path, encoding="utf-8") as f:
        doc = json.load(f)
    doc["track"][2]["overrides"] = {"nose": 0.5, "jaw_open": 0.3}
    with open(path, "w", encoding="utf-8") as f:
        json.dump(doc, f)
    label, t = doc["track"][2]["label"], doc["track"][2]["time"]

    with qtbot.waitSignal(ed.runner.applied, timeout=15000) as solved:
        assert ed.session.open_project(path)
    (title, text), = p.infos
    assert path in text and "key 3" in text and f"{t:.3f} s" in text and repr(label) in text and "'nose'" in text
    assert "jaw_open" not in text
    assert p.errors == [] and solved.args[0].solved, solved.args[0].message  # solves, "nose" ignored
    key = ed.document.track[2]
    assert key.override_map == {"nose": 0.5, "jaw_open": 0.3}  # kept: a set with 'nose' uses it again
    problem = build_document_problem(ed.document.state, ed.document.viseme_set, ed.document.audio_duration)
    assert "nose" not in problem.parameter_names
    ed.document.set_dominance([0], 0.5)
    assert ed.session.save()
    assert project_io.load_project(path).state.track[2].override_map["nose"] == 0.5


def test_a_recovered_file_stays_while_this_editor_cannot_autosave_it(qtbot, editors, tmp_path, small_disk):
    """Recovered work is in a recovery file at all times: the old one goes only when the new
    editor's own file is written (on a full disk it stays until then, as a crash would leave it)."""
    from qt_conftest import RecordingPrompter

    disk, mounted = small_disk
    if not mounted:
        pytest.skip("needs a tmpfs to fill (mount is not allowed here)")
    rec = str(disk / "recovery")
    crashed, edited = crashed_session(qtbot, editors, rec, str(tmp_path / "a.vproj"), 0.25)
    filler = fill(disk)
    p = RecordingPrompter()
    p.answer("choose_recovery", (0, False))
    ed = editors(p, rec)
    assert ed.open(None) and ed.document.state == edited
    assert os.path.exists(crashed) and not ed.window.autosave_label.isHidden()
    os.remove(filler)
    with qtbot.waitSignal(ed.autosaver.saved, timeout=5000):
        ed.autosaver.save_now()  # what the next interval does
    assert os.path.exists(ed.autosaver.path) and not os.path.exists(crashed)
    assert ed.window.autosave_label.isHidden()
