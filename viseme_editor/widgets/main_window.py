"""The main window: menus, shortcuts, docks, status bar, drops. Thin: every action calls the
document, the selection, the playhead, the view state, the track controller or the session; the
window owns no document or view state (its checkable actions mirror the view state)."""

from __future__ import annotations

import os

from PySide6.QtCore import QEvent, QObject, Qt, Signal
from PySide6.QtGui import QAction, QKeySequence
from PySide6.QtWidgets import QDockWidget, QLabel, QMainWindow, QScrollArea, QWidget

from viseme_editor.core.errors import InputError
from viseme_editor.model.view_state import ViewState
from viseme_editor.widgets.inspector import Inspector
from viseme_editor.widgets.timeline import TimelineWidget
from viseme_editor.widgets.track_controller import TrackController

APP_TITLE = "Viseme Editor"


class MainWindow(QMainWindow):
    play_toggled = Signal()  # Space: the player (if one is installed) listens

    def __init__(self, document, selection, solution, playhead, session, prompter, parent: QWidget | None = None,
                 *, view_state: ViewState | None = None, controller: TrackController | None = None):
        super().__init__(parent)
        self.document, self.selection, self.solution = document, selection, solution
        self.playhead, self.session, self.prompter = playhead, session, prompter
        self.setAcceptDrops(True)
        self.resize(1400, 900)

        self.timeline = TimelineWidget(document, selection, solution, playhead, view_state, controller)
        self.view_state, self.controller = self.timeline.view_state, self.timeline.controller
        scroll = QScrollArea()
        scroll.setWidgetResizable(True)
        scroll.setWidget(self.timeline)
        self.setCentralWidget(scroll)

        self.inspector = Inspector(document, selection, prompter, start_dir=session.start_dir)
        dock = QDockWidget("Inspector", self)
        dock.setObjectName("inspector")
        dock.setWidget(self.inspector)
        self.addDockWidget(Qt.DockWidgetArea.RightDockWidgetArea, dock)
        self.inspector_dock = dock

        self.preview_dock = QDockWidget("Mouth preview", self)
        self.preview_dock.setObjectName("preview")
        placeholder = QLabel("The mouth preview plugs in here\n(viseme_editor.app.Editor.install_preview)")
        placeholder.setAlignment(Qt.AlignmentFlag.AlignCenter)
        placeholder.setMinimumSize(200, 160)
        self.preview_dock.setWidget(placeholder)
        self.addDockWidget(Qt.DockWidgetArea.RightDockWidgetArea, self.preview_dock)
        self.splitDockWidget(self.preview_dock, self.inspector_dock, Qt.Orientation.Vertical)

        self.solve_label = QLabel("")
        self.time_label = QLabel("0.000 s")
        self.statusBar().addPermanentWidget(self.solve_label)
        self.statusBar().addPermanentWidget(self.time_label)
        # stays until a write works again (a passing status message would be gone before it is read)
        self.autosave_label = QLabel("")
        self.autosave_label.setStyleSheet("color: #c0392b;")
        self.autosave_label.setMaximumWidth(700)  # a long folder must not widen the window; the tooltip has all
        self.autosave_label.hide()
        self.statusBar().insertPermanentWidget(0, self.autosave_label)

        self._build_actions()
        self.timeline.view.installEventFilter(self)  # type a phoneme on the track to relabel
        document.path_changed.connect(self._update_title)
        document.dirty_changed.connect(self._update_title)
        document.reset.connect(self._update_title)
        solution.status_changed.connect(self.solve_label.setText)
        playhead.time_changed.connect(lambda t: self.time_label.setText(f"{t:.3f} s"))
        session.recent_changed.connect(self._fill_recent)
        self._update_title()

    def show_autosave_problem(self, text: str | None) -> None:
        """The autosave warning in the status bar until `text` is None (writes work again)."""
        self.autosave_label.setText(text or "")
        self.autosave_label.setToolTip(text or "")
        self.autosave_label.setVisible(bool(text))

    # ------------------------------------------------------------------ actions
    def _action(self, menu, text: str, slot, shortcut=None, tip: str = "", checkable: bool = False,
                local: bool = False) -> QAction:
        a = QAction(text, self)
        if shortcut is not None:
            a.setShortcuts(shortcut if isinstance(shortcut, list) else [QKeySequence(shortcut)])
        a.setStatusTip(tip or text)
        a.setToolTip(tip or text)
        a.setCheckable(checkable)
        a.triggered.connect(slot)
        if local:  # keys that text fields and sliders also use: only when the timeline has focus
            a.setShortcutContext(Qt.ShortcutContext.WidgetWithChildrenShortcut)
            self.timeline.addAction(a)
        else:
            self.addAction(a)
        menu.addAction(a)
        return a

    def _build_actions(self) -> None:
        S = QKeySequence.StandardKey
        doc, sel, ses, view = self.document, self.selection, self.session, self.view_state
        m = self.file_menu = self.menuBar().addMenu("&File")
        self._action(m, "&Open...", self.open_dialog, S.Open, "Open a project, a recording or an alignment file")
        self.recent_menu = m.addMenu("Open &Recent")
        self.recent_menu.setToolTipsVisible(True)  # each entry's tooltip is its full path
        self._fill_recent()
        self._action(m, "Open &Demo", lambda: ses.confirm_close() and ses.open_demo(), None,
                     "Open the bundled demo utterance")
        m.addSeparator()
        self._action(m, "&Save", ses.save, S.Save, "Save the project (audio path stored relative to it)")
        self._action(m, "Save &As...", lambda: ses.save_as(), S.SaveAs, "Save the project under a new name")
        m.addSeparator()
        self._action(m, "Set Au&dio...", lambda: ses.set_audio(), None,
                     "Attach or relink the recording of this document (the track stays); one undo step")
        self._action(m, "&Automatic Alignment...", lambda: ses.auto_align(), None,
                     "Time a transcript on the audio (the selection only, if any); one undo step")
        m.addSeparator()
        self._action(m, "&Quit", self.close, S.Quit, "Close the editor (asks about unsaved changes)")

        m = self.menuBar().addMenu("&Edit")
        undo = doc.undo_stack.createUndoAction(self, "&Undo")
        undo.setShortcuts(S.Undo)
        redo = doc.undo_stack.createRedoAction(self, "&Redo")
        redo.setShortcuts([QKeySequence("Ctrl+Shift+Z"), QKeySequence("Ctrl+Y")])
        for a in (undo, redo):
            m.addAction(a)
            self.addAction(a)
        m.addSeparator()
        self._action(m, "&Insert Viseme at Playhead", self.insert_at_playhead, "Insert",
                     "Insert a viseme at the playhead (double-click on the track does the same)")
        self._action(m, "&Delete Viseme", lambda: doc.delete_keys(sel.indices), [QKeySequence("Delete"),
                     QKeySequence("Backspace")], "Delete the selected visemes", local=True)
        self._action(m, "Re&label...", lambda: self.relabel_dialog(), "F2",
                     "Relabel the selected visemes (or just type the phoneme on the track)")
        self._action(m, "Select &All", lambda: sel.set(range(len(doc.track))), S.SelectAll, "Select every viseme",
                     local=True)
        self._action(m, "Nudge &Left", lambda: self.controller.nudge(-1), "Left",
                     "Move the selected visemes one frame earlier", local=True)
        self._action(m, "Nudge &Right", lambda: self.controller.nudge(1), "Right",
                     "Move the selected visemes one frame later", local=True)
        self.snap_action = self._action(m, "&Snap to Frames", view.set_snap_to_frames, None,
                                        "Dragged, nudged and inserted visemes land on frames", checkable=True)
        self._mirror(self.snap_action, view.snap_to_frames, view.snap_changed)

        m = self.menuBar().addMenu("&View")
        self._action(m, "Zoom &In", lambda: self.timeline.zoom(2.0), S.ZoomIn, "Zoom in on time (Ctrl+wheel)")
        self._action(m, "Zoom &Out", lambda: self.timeline.zoom(0.5), S.ZoomOut, "Zoom out")
        self._action(m, "&Fit", self.timeline.fit, "Ctrl+0", "Show the whole utterance")
        spectrogram = self._action(m, "&Spectrogram", view.set_spectrogram, None,
                                   "Show a spectrogram of the recording under the waveform", checkable=True)
        self._mirror(spectrogram, view.spectrogram, view.spectrogram_changed)
        pm = m.addMenu("&Parameters")
        self.parameter_actions = {}
        for name in doc.viseme_set.parameter_names:
            a = QAction(name.replace("_", " "), self)
            a.setCheckable(True)
            a.setChecked(name in view.parameters)
            a.setToolTip(f"Show the {name} curve")
            a.toggled.connect(self._parameters_from_menu)
            pm.addAction(a)
            self.parameter_actions[name] = a
        view.parameters_changed.connect(self._parameters_to_menu)

        m = self.menuBar().addMenu("&Playback")
        self._action(m, "&Play / Pause", self.play_toggled.emit, "Space", "Play the audio with the mouth preview")
        self._action(m, "Go to &Start", lambda: self.playhead.set_time(0.0), "Home", "Playhead to the start")
        self._action(m, "Go to &End", lambda: self.playhead.set_time(doc.duration), "End", "Playhead to the end")

    @staticmethod
    def _mirror(action: QAction, value: bool, changed) -> None:
        """A checkable action that shows a view-state flag, whoever sets it."""
        action.setChecked(value)
        changed.connect(lambda on: action.isChecked() != on and action.setChecked(on))

    def _parameters_from_menu(self) -> None:
        names = [n for n, a in self.parameter_actions.items() if a.isChecked()]
        self.timeline.set_visible_parameters(names)

    def _parameters_to_menu(self, names) -> None:
        for n, a in self.parameter_actions.items():
            a.blockSignals(True)
            a.setChecked(n in names)
            a.blockSignals(False)

    def _fill_recent(self) -> None:
        self.recent_menu.clear()
        files = self.session.recent_files()
        names = [os.path.basename(f) for f in files]
        for f, name in zip(files, names):
            # the folder too when two recent files share a name (menu tooltips are off on most styles)
            shown = f"{name}  ({os.path.dirname(f)})" if names.count(name) > 1 else name
            a = self.recent_menu.addAction(shown)
            a.setToolTip(f)
            a.setStatusTip(f)
            a.triggered.connect(lambda _=False, p=f: self.session.open_with_prompt(p))
        if not files:
            self.recent_menu.addAction("(none)").setEnabled(False)
        else:
            self.recent_menu.addSeparator()
            self.recent_menu.addAction("Clear", self.session.clear_recent)

    # ------------------------------------------------------------------ slots
    def open_dialog(self) -> None:
        from viseme_editor.services.session import OPEN_FILTER

        path = self.prompter.open_path("Open", OPEN_FILTER, start_dir=self.session.start_dir())
        if path:
            self.session.open_with_prompt(path)

    def insert_at_playhead(self) -> None:
        try:
            self.controller.insert_and_select(self.playhead.time)
        except InputError as e:
            self.prompter.error("Cannot insert", str(e))

    def eventFilter(self, watched: QObject, event: QEvent) -> bool:
        if watched is self.timeline.view and event.type() == QEvent.Type.KeyPress and self._typed_label(event):
            return True
        return super().eventFilter(watched, event)

    def _typed_label(self, event) -> bool:
        """A letter typed on the track with visemes selected opens Relabel with it."""
        text = event.text()
        extra = event.modifiers() & ~Qt.KeyboardModifier.ShiftModifier
        if len(text) != 1 or not text.isalpha() or extra != Qt.KeyboardModifier.NoModifier:
            return False
        if not self.selection.indices:
            return False
        self.relabel_dialog(text.upper())
        return True

    def relabel_dialog(self, typed: str = "") -> None:
        """Relabel the selection from a list or by typing; `typed` starts the text (a letter typed on
        the track opens this dialog with it)."""
        sel = self.selection.indices
        if not sel:
            return
        labels = list(self.document.viseme_set.labels(self.document.label_set))
        label = self.prompter.item("Relabel", "Phoneme or viseme:", labels, typed or self.document.track[sel[0]].label)
        if label:
            try:
                self.document.relabel(sel, label.strip())
            except InputError as e:
                self.prompter.error("Cannot relabel", str(e))

    def _update_title(self, *_) -> None:
        self.setWindowTitle(f"{self.document.name}{' *' if self.document.dirty else ''} - {APP_TITLE}")

    # ------------------------------------------------------------------ drops and close
    def dragEnterEvent(self, ev) -> None:  # noqa: N802
        if ev.mimeData().hasUrls():
            ev.acceptProposedAction()

    def dropEvent(self, ev) -> None:  # noqa: N802
        paths = [u.toLocalFile() for u in ev.mimeData().urls() if u.isLocalFile()]
        if paths:
            ev.acceptProposedAction()
            self.session.open_with_prompt(paths[0])

    def closeEvent(self, ev) -> None:  # noqa: N802
        if self.session.confirm_close():
            ev.accept()
        else:
            ev.ignore()
