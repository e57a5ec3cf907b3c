"""The composition root: the one place that builds the document, the services and the window and
wires them together. `viseme-editor [FILE]` runs `run_editor()` (its arguments are parsed first, without Qt).

Who owns what
-------------
- `Document` (model/document.py): the truth (track, words, settings, viseme set) and the QUndoStack.
- `Selection`, `Playhead` (model/): view state shared by the views; the playhead is the one time,
  its duration the document's.
- `ViewState` (model/view_state.py): the visible range, the rows shown, the spectrogram, the time
  format, the follow mode (the user's preferences among them kept in QSettings), and snap to
  frames, which mirrors the document's (it is saved with the project).
- `TrackController` (widgets/track_controller.py): the track item's mouse intents and the menu's
  nudge and insert, turned into document edits and selection changes.
- `Solution` (model/solution.py): the targets and the result of the latest applied solve.
- `SolveRunner` (services/solve/runner.py): the one worker thread and the latest-wins logic;
  document changes in, Solution out. The solving itself (`services/solve/engine.py`, no Qt) runs in
  a child process behind that thread, so it never competes with painting for the GIL.
- `Session` (services/session.py): open / save / import / recover / close, with an injected prompter.
- `Autosaver` (services/autosave.py): the recovery file while there are unsaved changes.
- `MainWindow` (widgets/): menus and views; thin.

Plugging in playback and the mouth preview
------------------------------------------
    editor = Editor(...)
    editor.install_player(player)        # player: is_playing, play(), pause(), set_audio(audio)
                                         # [status_message(str), stop(), state_changed(str),
                                         # begin_scrub() / end_scrub(), play_range(start, end),
                                         # set_loop(bool), set_speed(float)]; it drives
                                         # editor.playhead.set_time(t) from its clock while playing
    editor.install_preview(widget)       # widget goes into the "Mouth preview" dock; it follows
                                         # editor.playhead.time_changed and editor.solution.result_changed
                                         # (editor.solution.result.trajectory, .parameter_names, .fps)
Space (MainWindow.play_toggled) plays / pauses; the audio is `editor.document.audio`, re-sent on
`document.audio_changed` and `document.reset`. `build_editor` (what `main` uses) installs the
player and the preview this way, from the hooks their modules provide (`services.playback.create_player(playhead, document)`,
`widgets.mouth_preview.create_preview(playhead, solution, document)`); `Editor` alone (most tests)
has neither.
"""

from __future__ import annotations

import os
import sys

from PySide6.QtCore import QCoreApplication, QStandardPaths
from PySide6.QtGui import QAction
from PySide6.QtWidgets import QApplication

from viseme_editor.cli.editor import EditorArguments
from viseme_editor.services.autosave import Autosaver
from viseme_editor.model.document import Document
from viseme_editor.model.playhead import Playhead
from viseme_editor.model.selection import Selection
from viseme_editor.model.view_state import ViewState
from viseme_editor.services.session import Session
from viseme_editor.model.solution import Solution
from viseme_editor.services.solve.runner import SolveRunner

ORGANISATION = "viseme-editor"
APPLICATION = "viseme-editor"


def default_recovery_dir() -> str:
    base = QStandardPaths.writableLocation(QStandardPaths.StandardLocation.AppDataLocation)
    return os.path.join(base or os.path.expanduser("~/.viseme-editor"), "recovery")


class Editor:
    """Builds and wires everything; `close()` stops the worker and removes the recovery file."""

    def __init__(self, *, prompter=None, recovery_dir: str | None = None, autosave_ms: int = 30_000,
                 show: bool = True) -> None:
        from viseme_editor.widgets.dialogs import QtPrompter
        from viseme_editor.widgets.main_window import MainWindow
        from viseme_editor.widgets.track_controller import TrackController

        self.document = Document()
        self.selection = Selection(self.document)
        self.playhead = Playhead()
        self.playhead.set_duration(self.document.duration)
        self.document.duration_changed.connect(self.playhead.set_duration)
        self.view_state = ViewState().persist()
        self.solution = Solution()
        self.runner = SolveRunner(self.document, self.solution)
        self.track_controller = TrackController(self.document, self.selection, self.playhead, self.view_state)
        self.recovery_dir = recovery_dir or default_recovery_dir()
        self.autosaver = Autosaver(self.document, self.recovery_dir, autosave_ms)
        self.prompter = prompter or QtPrompter()
        self.session = Session(self.document, self.prompter, self.autosaver, self.selection)
        self.window = MainWindow(self.document, self.selection, self.solution, self.playhead, self.session,
                                 self.prompter, view_state=self.view_state, controller=self.track_controller)
        self.runner.set_focus(lambda: self.view_state.visible_range)
        self._link_snap()
        self.autosaver.failed.connect(self.window.show_autosave_problem)
        self.autosaver.resumed.connect(lambda text: (self.window.show_autosave_problem(None),
                                                     self.window.statusBar().showMessage(text, 10_000)))
        if isinstance(self.prompter, QtPrompter):
            self.prompter.parent = self.window
        self.player = None
        self.preview = None
        QApplication.instance().aboutToQuit.connect(self.close)
        if show:
            self.window.show()

    def _link_snap(self) -> None:
        """Snap to frames belongs to the project (the document); the view state mirrors it for the views."""
        doc, view = self.document, self.view_state
        view.set_snap_to_frames(doc.snap_to_frames)
        doc.reset.connect(lambda: view.set_snap_to_frames(doc.snap_to_frames))
        doc.changed.connect(lambda parts: "snap" in parts and view.set_snap_to_frames(doc.snap_to_frames))
        view.snap_changed.connect(lambda on: on != doc.snap_to_frames and doc.set_snap_to_frames(on))

    def install_player(self, player) -> None:
        """player: is_playing, play() (from the playhead), pause(), set_audio(audio); optional
        status_message(str) and stop(). Space toggles it; it drives self.playhead itself."""
        self.player = player
        self.window.play_toggled.connect(self._toggle_play)
        player.set_audio(self.document.audio)
        self.document.audio_changed.connect(lambda: player.set_audio(self.document.audio))
        self.document.reset.connect(lambda: player.set_audio(self.document.audio))
        if hasattr(player, "status_message"):
            player.status_message.connect(lambda text: self.window.statusBar().showMessage(text, 5000))
        timeline, window = self.window.timeline, self.window
        if hasattr(player, "begin_scrub"):  # dragging the playhead plays grains of the audio
            timeline.scrub_started.connect(player.begin_scrub)
            timeline.scrub_finished.connect(player.end_scrub)
        if hasattr(player, "state_changed"):  # the view follows the playhead while it plays
            player.state_changed.connect(lambda state: timeline.set_playing(state == "playing"))
        if hasattr(player, "play_range"):
            window.play_range_requested.connect(player.play_range)
        if hasattr(player, "set_loop"):
            window.loop_toggled.connect(player.set_loop)
        if hasattr(player, "set_speed"):
            window.half_speed_toggled.connect(lambda on: player.set_speed(0.5 if on else 1.0))

    def _toggle_play(self) -> None:
        if self.player is None:
            self.window.statusBar().showMessage("No player installed", 3000)
        elif self.player.is_playing:
            self.player.pause()
        else:
            self.player.play()

    def install_preview(self, widget) -> None:
        self.preview = widget
        self.window.preview_dock.setWidget(widget)

    def open(self, path: str | None) -> bool:
        """Recover first if a previous run crashed; else open `path`, or the demo with no path."""
        if self.session.recover(self.recovery_dir):
            return True
        if path:
            return self.session.open_path(path)
        return self.session.open_demo()

    def close(self) -> None:
        if getattr(self, "_closed", False):
            return
        self._closed = True
        self.autosaver.stop()
        if self.player is not None and hasattr(self.player, "stop"):
            try:
                self.player.stop()
            except RuntimeError:  # its Qt objects are gone already
                pass
        if not self.document.dirty:
            self.autosaver.discard()
        self.session.wait_alignment(5.0)
        self.runner.shutdown()


def _install_playback(editor: Editor) -> None:
    """The player (audio clock -> playhead), the mouth preview and the exports of the File menu."""
    from viseme_editor.services.playback import create_player
    from viseme_editor.widgets.mouth_preview import create_preview

    from viseme_editor.widgets.mouth_drawings import MouthDrawings

    editor.install_player(create_player(editor.playhead, editor.document))
    editor.drawings = MouthDrawings(editor.window)
    problem = editor.drawings.restore()
    if problem:
        editor.window.statusBar().showMessage(problem, 10_000)
    preview = create_preview(editor.playhead, editor.solution, editor.document, editor.drawings)
    editor.install_preview(preview)
    preview.set_time(editor.playhead.time)
    _install_drawings_menu(editor)
    menu = editor.window.file_menu
    quit_action = menu.actions()[-1]
    export = QAction("Export Mouth &PNG Sequence...", editor.window)
    export.setStatusTip("Write the 2D mouth as one PNG per frame at the project frame rate")
    export.triggered.connect(lambda: export_mouth_sequence(editor))
    menu.insertAction(quit_action, export)
    curves = QAction("&Export...", editor.window)
    curves.setStatusTip("Write the curves for an animation tool (ARKit CSV, Moho, Rhubarb, TextGrid, keyframes)")
    curves.triggered.connect(lambda: export_curves(editor))
    menu.insertAction(quit_action, curves)
    menu.insertSeparator(quit_action)


def _install_drawings_menu(editor: Editor) -> None:
    """View > Mouth Drawings: the parametric mouth, a bundled drawn set, or the animator's folder."""
    from PySide6.QtGui import QActionGroup

    from viseme_editor.widgets.mouth_drawings import BUNDLED_SETS, bundled_folder

    drawings, window = editor.drawings, editor.window
    menu = window.view_menu.addMenu("Mouth &Drawings")
    group = QActionGroup(menu)
    choices: dict[str, QAction] = {}

    def add(title: str, path: str | None, tip: str) -> QAction:
        action = menu.addAction(title)
        action.setCheckable(True)
        action.setStatusTip(tip)
        group.addAction(action)
        action.triggered.connect(lambda: choose(path))
        choices[path or ""] = action
        return action

    def choose(path: str | None) -> None:
        try:
            drawings.choose(path)
        except ValueError as exc:
            editor.prompter.error("Mouth drawings", str(exc))
        drawings.persist()
        show_choice()

    def choose_folder() -> None:
        path = editor.prompter.directory("Folder of mouth drawings (named by shape: AI E O ... MBP FV rest, "
                                         "or A-H X)", start_dir=drawings.path or editor.session.start_dir())
        if path:
            choose(path)
        show_choice()

    def show_choice() -> None:
        current = drawings.path or ""
        for path, action in choices.items():
            action.setChecked(bool(path) == bool(current) and (not path or same_folder(path, current)))

    add("&Parametric Mouth", None, "Draw the mouth from the curves")
    for name, title in BUNDLED_SETS.items():
        add(f"{title} (bundled drawings)", bundled_folder(name), f"Draw the bundled {title} mouth shapes")
    menu.addSeparator()
    editor.drawings_folder_action = menu.addAction("Choose &Folder...")
    editor.drawings_folder_action.setStatusTip("Draw your own mouth shapes: a folder of PNG or SVG images named by shape")
    editor.drawings_folder_action.triggered.connect(choose_folder)
    editor.drawings_actions = choices
    show_choice()


def same_folder(a: str, b: str) -> bool:
    return os.path.realpath(a) == os.path.realpath(b)


def export_mouth_sequence(editor: Editor, folder: str | None = None) -> int:
    """Export the mouth of the full solve of the document as it is now into `folder` (asked for when
    None); the frame count."""
    from viseme_editor.core.errors import InputError
    from viseme_editor.mouth.png_sequence import export_folder_sequence, export_png_sequence
    from viseme_editor.mouth import MouthTrack

    # the full solve of the state now, never a drag preview or an older state's (solved now if need
    # be); taken before the folder dialog: it is modal, so this is the state written
    outcome = editor.runner.full_solve()
    if not outcome.solved:
        editor.prompter.error("Export mouth PNG sequence", f"There are no curves to export: {outcome.message}")
        return 0
    result = outcome.result
    folder = folder or editor.prompter.directory("Export mouth PNG sequence to folder",
                                                 start_dir=editor.session.start_dir())
    if not folder:
        return 0
    from viseme_editor.widgets.mouth_preview import phone_spans

    track = MouthTrack.from_result(result, phones=phone_spans(editor.document))
    drawings = getattr(editor, "drawings", None)
    frames = None if drawings is None else drawings.frames(editor.document, result)
    try:
        if frames is not None:  # the animator's drawings, at their own size, on a transparent background
            paths = export_folder_sequence(frames, folder, frames.folder.natural_size())
        else:
            paths = export_png_sequence(track, folder, fps=editor.document.settings.fps)
    except (OSError, InputError, ValueError) as exc:
        editor.prompter.error("Export mouth PNG sequence", f"{folder}: cannot write the images ({exc})")
        return 0
    editor.window.statusBar().showMessage(f"Exported {len(paths)} mouth frames to {folder}", 5000)
    return len(paths)


def export_curves(editor: Editor, fmt: str | None = None, path: str | None = None, **options) -> str | None:
    """File > Export...: the full solve of the document as it is now in a format of
    viseme_editor.io.export (asked for when None), written atomically to `path` (asked for when
    None). The path written, or None."""
    from viseme_editor.core.errors import InputError
    from viseme_editor.io.export import EXPORTERS, SHAPE_SETS, ExportData, export

    title = "Export"
    # the full solve of the state now, never a drag preview or an older state's (solved now if need
    # be); taken before the dialogs: they are modal, so this is the state written
    outcome = editor.runner.full_solve()
    if not outcome.solved:
        editor.prompter.error(title, f"There are no curves to export: {outcome.message}")
        return None
    result = outcome.result
    if fmt is None:
        labels = {f"{e.name}: {e.description}": e.name for e in EXPORTERS.values()}
        choice = editor.prompter.item(title, "Format", list(labels))
        if not choice:
            return None
        fmt = labels.get(choice, choice.split(":", 1)[0].strip())
    if fmt not in EXPORTERS:
        editor.prompter.error(title, f"Unknown export format {fmt!r}")
        return None
    exporter = EXPORTERS[fmt]
    if fmt in ("moho-dat", "rhubarb-json") and "shapes" not in options:
        default = "rhubarb" if fmt == "rhubarb-json" else "preston_blair"
        shapes = editor.prompter.item(title, "Mouth drawings", list(SHAPE_SETS), default)
        if not shapes:
            return None
        options["shapes"] = shapes
    if not _ask_export_options(editor, title, fmt, options):
        return None
    if path is None:
        suggested = os.path.join(editor.session.start_dir(), (editor.document.name or "export") + exporter.extension)
        path = editor.prompter.save_path(title, f"{exporter.description} (*{exporter.extension})", suggested)
        if not path:
            return None
    try:
        export(ExportData.from_document(editor.document, result), fmt, path, **options)
    except (OSError, InputError, ValueError) as exc:
        editor.prompter.error(title, f"{path}: cannot export ({exc})")
        return None
    editor.window.statusBar().showMessage(f"Exported {fmt} to {path}", 5000)
    return path


def _ask_export_options(editor: Editor, title: str, fmt: str, options: dict) -> bool:
    """The drawing exports' minimum hold and "on twos", and the keyframe tolerance, through the
    prompter unless given; False when the user cancels or gives something unusable (said)."""
    from viseme_editor.io.export.keys_json import DEFAULT_TOLERANCE

    asks = []
    if fmt in ("moho-dat", "rhubarb-json") and "min_hold" not in options:
        asks.append(("min_hold", "Minimum hold (frames, 1 or more)", "1", int, lambda v: v >= 1))
    if fmt == "keys-json" and "tolerance" not in options:
        asks.append(("tolerance", "Tolerance (largest distance from the curve, in parameter units)",
                     f"{DEFAULT_TOLERANCE:g}", float, lambda v: 0 < v < 1))
    for key, label, default, kind, ok in asks:
        text = editor.prompter.text(title, label, default)
        if text is None:
            return False
        try:
            value = kind(text.strip())
        except ValueError:
            value = None
        if value is None or not ok(value):
            editor.prompter.error(title, f"{label}: {text!r} is not a valid value")
            return False
        options[key] = value
    if fmt in ("moho-dat", "rhubarb-json") and "on_twos" not in options:
        options["on_twos"] = editor.prompter.ask_yes_no(title, "Animate on twos (change drawings on every other frame)?")
    return True


def build_editor(**kwargs) -> Editor:
    editor = Editor(**kwargs)
    _install_playback(editor)
    return editor


def main(argv: list[str] | None = None) -> int:
    """`python -m viseme_editor.app [FILE]`, the same as `viseme-editor` (viseme_editor.editor_main, which
    parses before importing this module); `argv` as sys.argv (the program name first)."""
    from viseme_editor.cli.editor import parse_editor_arguments

    try:
        arguments = parse_editor_arguments(sys.argv if argv is None else argv)
    except SystemExit as e:  # --help, --version, bad usage
        return int(e.code or 0)
    return run_editor(arguments)


def run_editor(arguments: EditorArguments) -> int:
    """The editor on parsed arguments until its window closes; the exit status."""
    app = QApplication.instance() or QApplication(arguments.qt_argv)
    QCoreApplication.setOrganizationName(ORGANISATION)
    QCoreApplication.setApplicationName(APPLICATION)
    app.setApplicationDisplayName("Viseme Editor")
    editor = build_editor()
    editor.open(arguments.file)
    code = app.exec()
    editor.close()
    return code


if __name__ == "__main__":
    sys.exit(main())
