"""The main window: menus, shortcuts, docks, status bar, drops. Thin: every action calls the
document, the selection, the playhead, the view state, the track controller or the session; the
window owns no document or view state (its checkable actions mirror the view state)."""

from __future__ import annotations

import os

from PySide6.QtCore import QEvent, QKeyCombination, QObject, Qt, Signal
from PySide6.QtGui import QAction, QKeySequence
from PySide6.QtWidgets import QDockWidget, QLabel, QMainWindow, QScrollArea, QToolBar, QWidget

from viseme_editor.core.errors import InputError
from viseme_editor.model.view_state import ViewState
from viseme_editor.widgets.inspector import Inspector
from viseme_editor.model.word_edits import keys_in_word as word_keys
from viseme_editor.phonetics.arpabet import duration_weight
from viseme_editor.widgets.timecode import frame_of, time_text
from viseme_editor.widgets.timeline import TimelineWidget
from viseme_editor.widgets.track_controller import TrackController

APP_TITLE = "Viseme Editor"
LAYOUT_KEY = "window/layout"
GEOMETRY_KEY = "window/geometry"


def parse_retyped(typed: str, old_text: str) -> tuple[str, list[str]]:
    """(word, phones) from what was typed on a word: "word = PHONES", PHONES alone (upper-case
    ARPAbet: the word keeps its text), or a word (its pronunciation from the dictionary, or
    guessed). Raises InputError when a phoneme is not ARPAbet or nothing is pronounceable."""
    from viseme_editor.phonetics.arpabet import is_valid
    from viseme_editor.phonetics.g2p import pronounce_word

    typed = typed.strip()
    text, pron = (part.strip() for part in typed.split("=", 1)) if "=" in typed else (typed, "")
    tokens = text.split()
    if not pron and tokens and text == text.upper() and all(is_valid(t) for t in tokens):
        text, pron = old_text, text  # only the pronunciation was typed
    if pron:
        phones = pron.upper().split()
        bad = [p for p in phones if not is_valid(p)]
        if bad:
            raise InputError("pronunciation", f"not ARPAbet phonemes: {' '.join(bad)}")
        return text or old_text, phones
    phones = [p for token in tokens for p in pronounce_word(token.lower(), original=token)[0]]
    if not phones:
        raise InputError("word", f"nothing to pronounce in {typed!r}")
    return text, phones


def _menu_actions(menu, prefix: str = ""):
    """(title, action) of a menu's actions, submenus included ("Time Display > Frames")."""
    for a in menu.actions():
        if a.menu() is not None:
            yield from _menu_actions(a.menu(), f"{prefix}{a.text().replace('&', '')} > ")
        elif not a.isSeparator():
            yield f"{prefix}{a.text().replace('&', '')}", a


class MainWindow(QMainWindow):
    play_toggled = Signal()  # Space: the player (if one is installed) listens
    play_range_requested = Signal(float, float)  # Shift+Space: the selection's span (s)
    loop_toggled = Signal(bool)
    half_speed_toggled = Signal(bool)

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
        # the clip's scroll bar right under the rows, however far they are scrolled up or down
        bar = QToolBar("Time scroll bar", self)
        bar.setObjectName("time_bar")
        bar.setMovable(False)
        bar.setFloatable(False)
        bar.toggleViewAction().setVisible(False)
        bar.addWidget(self.timeline.time_bar)
        self.addToolBar(Qt.ToolBarArea.BottomToolBarArea, bar)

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
        self.selection_label = QLabel("")
        self.time_label = QLabel("0.000 s")
        self.selection_label.setToolTip("The selected visemes and their frames")
        self.time_label.setToolTip("The playhead: its time and frame (View > Time Display: seconds, frames, timecode)")
        self.statusBar().addPermanentWidget(self.solve_label)
        self.statusBar().addPermanentWidget(self.selection_label)
        self.statusBar().addPermanentWidget(self.time_label)
        # stays until a write works again (a passing status message would be gone before it is read)
        self.autosave_label = QLabel("")
        self.autosave_label.setStyleSheet("color: #c0392b;")
        self.autosave_label.setMaximumWidth(700)  # a long folder must not widen the window; the tooltip has all
        self.autosave_label.hide()
        self.statusBar().insertPermanentWidget(0, self.autosave_label)

        self._build_actions()
        self.controller.ask_label = self.ask_insert_label  # a double-click on the track asks for the label
        self.timeline.words.double_clicked.connect(self.retype_word)
        self.restore_layout()
        self.timeline.view.installEventFilter(self)  # type a phoneme on the track to relabel
        document.path_changed.connect(self._update_title)
        document.dirty_changed.connect(self._update_title)
        document.reset.connect(self._update_title)
        solution.status_changed.connect(self.solve_label.setText)
        playhead.time_changed.connect(self._show_time)
        self.view_state.time_format_changed.connect(self._show_time)
        self.view_state.time_format_changed.connect(self._show_selection)
        selection.changed.connect(self._show_selection)
        document.changed.connect(self._show_selection)
        document.changed.connect(self._show_time)
        document.reset.connect(self._show_selection)
        self._show_time()
        session.recent_changed.connect(self._fill_recent)
        self._update_title()

    def _show_time(self, *_) -> None:
        self.time_label.setText(time_text(self.playhead.time, self.document.settings.fps, self.view_state.time_format))

    def _show_selection(self, *_) -> None:
        """The selected visemes' frames (their first and last), e.g. "2 selected: frames 12-20"."""
        keys = [self.document.track[i] for i in self.selection.indices]
        fps, fmt = self.document.settings.fps, self.view_state.time_format
        if not keys:
            self.selection_label.setText("")
        elif len(keys) == 1:
            self.selection_label.setText(f"{keys[0].label} selected: {time_text(keys[0].time, fps, fmt)}")
        else:
            a, b = frame_of(keys[0].time, fps), frame_of(keys[-1].time, fps)
            self.selection_label.setText(f"{len(keys)} selected: frames {a}-{b}")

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
        self._action(m, "Clear Selection", sel.clear, "Escape", "Select nothing", local=True)
        self._action(m, "Step / Nudge &Left", lambda: self.step(-1), "Left",
                     "Move the selected visemes one frame earlier; with nothing selected, the playhead", local=True)
        self._action(m, "Step / Nudge &Right", lambda: self.step(1), "Right",
                     "Move the selected visemes one frame later; with nothing selected, the playhead", local=True)
        self._action(m, "Step / Nudge Left 10 Frames", lambda: self.step(-10), "Shift+Left",
                     "Ten frames earlier (the selection, or the playhead)", local=True)
        self._action(m, "Step / Nudge Right 10 Frames", lambda: self.step(10), "Shift+Right",
                     "Ten frames later (the selection, or the playhead)", local=True)
        m.addSeparator()
        self.snap_action = self._action(m, "&Snap to Frames", view.set_snap_to_frames, None,
                                        "Dragged, nudged and inserted visemes land on frames (saved with the project)",
                                        checkable=True)
        self._mirror(self.snap_action, view.snap_to_frames, view.snap_changed)
        self._action(m, "Snap All &Keys to Frames", doc.snap_all_keys, None,
                     "Move every viseme to its nearest frame (one undo step)")

        m = self.view_menu = self.menuBar().addMenu("&View")
        self._action(m, "Zoom &In", lambda: self.timeline.zoom(2.0), S.ZoomIn, "Zoom in on time (Ctrl+wheel)")
        self._action(m, "Zoom &Out", lambda: self.timeline.zoom(0.5), S.ZoomOut, "Zoom out")
        self._action(m, "Zoom to &Selection", self.timeline.zoom_to_selection, "Ctrl+E",
                     "Show the selected visemes' phones")
        self._action(m, "Zoom to &Fit", self.timeline.fit, "Ctrl+0", "Show the whole utterance")
        spectrogram = self._action(m, "&Spectrogram", view.set_spectrogram, None,
                                   "Show a spectrogram of the recording under the waveform", checkable=True)
        self._mirror(spectrogram, view.spectrogram, view.spectrogram_changed)
        self._choice_menu(m, "&Time Display", {"seconds": "&Seconds", "frames": "&Frames", "timecode": "&Timecode"},
                          view.time_format, view.set_time_format, view.time_format_changed,
                          "Show time on the axis, the status bar and the tooltips as")
        self._choice_menu(m, "Follow &Playhead", {"off": "&Off", "page": "&Page by Page", "continuous": "&Continuously"},
                          view.follow, view.set_follow, view.follow_changed,
                          "During playback, the view follows the playhead")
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
        m.addSeparator()
        self.panels_menu = m.addMenu("Pa&nels")
        for dock in (self.preview_dock, self.inspector_dock):
            self.panels_menu.addAction(dock.toggleViewAction())

        m = self.playback_menu = self.menuBar().addMenu("&Playback")
        self._action(m, "&Play / Pause", self.play_toggled.emit, "Space", "Play the audio with the mouth preview")
        self._action(m, "Play &Selection", self._play_selection, "Shift+Space",
                     "Play the selected visemes' phones (nothing selected: the visible range)")
        self.loop_action = self._action(m, "&Loop", lambda *_: None, "Ctrl+L",
                                        "Play the selection (or the whole clip) over and over", checkable=True)
        self.loop_action.toggled.connect(self.loop_toggled.emit)
        self.half_speed_action = self._action(m, "&Half Speed", lambda *_: None, "Ctrl+H",
                                              "Play at half speed (the sound an octave lower)", checkable=True)
        self.half_speed_action.toggled.connect(self.half_speed_toggled.emit)
        self._action(m, "Go to &Start", lambda: self._playhead_to(0.0), "Home", "Playhead to the start")
        self._action(m, "Go to &End", lambda: self._playhead_to(doc.duration), "End", "Playhead to the end")
        self._action(m, "Previous &Frame", lambda: self.step_playhead(-1), ",", "Playhead one frame earlier",
                     local=True)
        self._action(m, "&Next Frame", lambda: self.step_playhead(1), ".", "Playhead one frame later", local=True)

        m = self.help_menu = self.menuBar().addMenu("&Help")
        self._action(m, "&Keyboard Shortcuts", self.show_shortcuts, "F1", "Every shortcut of the menus")
        self._action(m, "&About", self.show_about, None, "About the Viseme Editor")

    def _choice_menu(self, parent, title: str, choices: dict, current: str, choose, changed, tip: str) -> None:
        """A submenu of exclusive choices that shows a view-state value, whoever sets it."""
        from PySide6.QtGui import QActionGroup

        menu = parent.addMenu(title)
        group = QActionGroup(self)
        actions = {}
        for value, text in choices.items():
            a = QAction(text, self)
            a.setCheckable(True)
            a.setChecked(value == current)
            a.setStatusTip(f"{tip}: {text.replace('&', '').lower()}")
            a.triggered.connect(lambda _=False, v=value: choose(v))
            group.addAction(a)
            menu.addAction(a)
            actions[value] = a
        changed.connect(lambda v: actions[v].setChecked(True))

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

    def insert_at_playhead(self, typed: str = "") -> None:
        """Insert a viseme at the playhead, its label asked for (`typed` starts the answer)."""
        label = self.ask_insert_label(typed)
        if not label:
            return
        try:
            self.controller.insert_and_select(self.playhead.time, label)
        except InputError as e:
            self.prompter.error("Cannot insert", str(e))

    def ask_insert_label(self, typed: str = "") -> str | None:
        """The label of a new viseme: picked or typed (None: cancelled)."""
        from viseme_editor.widgets.track_controller import default_label

        labels = list(self.document.viseme_set.labels(self.document.label_set))
        label = self.prompter.item("Insert viseme", "Phoneme or viseme of the new key:", labels,
                                   typed or default_label(self.document))
        label = label.strip() if label else ""
        if label and not self.document.viseme_set.can_resolve(label, self.document.label_set):
            self.prompter.error("Cannot insert", f"{label!r} is not a label of the viseme set")
            return None
        return label or None

    def retype_word(self, index: int) -> None:
        """Double-click on a word: type the word (its phonemes from the dictionary), its
        pronunciation in ARPAbet, or both as "word = PRONUNCIATION"; the word's phonemes are rebuilt
        over its span, the rest of the track untouched, in one undo step."""
        doc = self.document
        word = doc.words[index]
        phones_now = [doc.track[i].label for i in word_keys(doc.track, word)]
        current = f"{word.text} = {' '.join(phones_now)}" if phones_now else word.text
        typed = self.prompter.text("Retype word", "The word, its pronunciation (e.g. HH AH0 L OW1), or both "
                                   "(hello = HH AH0 L OW1):", current)
        if not typed or not typed.strip():
            return
        try:
            text, phones = parse_retyped(typed, word.text)
            if doc.label_set != "arpabet":
                raise InputError("word", f"retyping a word needs ARPAbet labels; this track uses {doc.label_set}")
            doc.retype_word(index, text, phones, [duration_weight(p) for p in phones])
        except InputError as e:
            self.prompter.error("Cannot retype the word", str(e))

    # ------------------------------------------------------------------ moving around
    def step(self, frames: int) -> None:
        """Left / Right: nudge the selected visemes, or with nothing selected step the playhead."""
        if self.selection.indices:
            self.controller.nudge(frames)
            first = self.document.track[self.selection.indices[0]].time
            self.timeline.ensure_visible(first)
        else:
            self.step_playhead(frames)

    def step_playhead(self, frames: int) -> None:
        """The playhead `frames` frames on, to a frame of the project rate (from between frames, the
        next one in the direction of the step); kept in view."""
        import math

        fps = self.document.settings.fps
        k = self.playhead.time * fps
        here = round(k) if abs(k - round(k)) < 1e-6 else (math.floor(k) if frames > 0 else math.ceil(k))
        self._playhead_to((here + frames) / fps)

    def _playhead_to(self, t: float) -> None:
        self.playhead.set_time(t)
        self.timeline.ensure_visible(self.playhead.time)

    def _play_selection(self) -> None:
        keys = [self.document.track[i] for i in self.selection.indices]
        if keys:
            start = min(k.span[0] if k.span else k.time for k in keys)
            end = max(k.span[1] if k.span else k.time for k in keys)
            if end - start < 0.1:
                start, end = start - 0.05, end + 0.05
        else:
            start, end = self.timeline.visible_range()
        start, end = max(0.0, start), min(self.document.duration, end)
        if end > start:
            self.play_range_requested.emit(start, end)

    # ------------------------------------------------------------------ help
    def shortcut_rows(self) -> list[tuple[str, str, str]]:
        """(menu, action, keys) of every action with a shortcut, read from the menus themselves."""
        rows = []
        for menu_action in self.menuBar().actions():
            menu = menu_action.menu()
            if menu is None:
                continue
            for title, action in _menu_actions(menu):
                keys = ", ".join(k.toString(QKeySequence.SequenceFormat.NativeText) for k in action.shortcuts())
                if keys:
                    rows.append((menu_action.text().replace("&", ""), title, keys))
        return rows

    def shortcuts_html(self) -> str:
        from html import escape

        rows = "".join(f"<tr><td>{escape(m)}</td><td>{escape(a)}</td><td><b>{escape(k)}</b></td></tr>"
                       for m, a, k in self.shortcut_rows())
        more = ("<p>On the tracks: click a viseme to select it, Ctrl+click to add it, Shift+click for a range, "
                "drag on empty track to select with a band; double-click empty track to insert; type a phoneme to "
                "relabel. Words: drag to move with their phonemes, drag "
                "an edge to stretch them, double-click to retype. Drag the playhead to scrub. Ctrl+wheel zooms, "
                "Shift+wheel scrolls time.</p>")
        return f"<table cellspacing='6'><tr><th>Menu</th><th>Action</th><th>Keys</th></tr>{rows}</table>{more}"

    def show_shortcuts(self) -> None:
        self.prompter.info("Keyboard shortcuts", self.shortcuts_html())

    def show_about(self) -> None:
        self.prompter.info(f"About {APP_TITLE}", f"<b>{APP_TITLE}</b><p>Lip-sync curves from speech: a viseme "
                           "track over the audio, solved into mouth-parameter curves (spacetime constraints, "
                           "Cohen-Massaro, splines) and exported to animation tools.</p>")

    def eventFilter(self, watched: QObject, event: QEvent) -> bool:
        if watched is self.timeline.view and event.type() == QEvent.Type.KeyPress:
            if self._playback_key(event) or self._typed_label(event):
                return True
        return super().eventFilter(watched, event)

    def _playback_key(self, event) -> bool:
        """A playback shortcut that reached the track as a plain key press triggers its action.

        Qt delivers shortcuts only in the active window; a key that reaches the focused track
        before the window system has activated the window (right after it is shown, as on Xvfb)
        comes as a key press instead. When the shortcut fires, no key press follows, so an action
        never runs twice."""
        mods = event.modifiers() & ~Qt.KeyboardModifier.KeypadModifier
        pressed = QKeySequence(QKeyCombination(mods, event.keyCombination().key()))
        for action in self.playback_menu.actions():
            if action.isEnabled() and any(k.matches(pressed) == QKeySequence.SequenceMatch.ExactMatch
                                          for k in action.shortcuts()):
                action.trigger()
                return True
        return False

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

    def save_layout(self) -> None:
        """The docks' places and the window's size, for the next run (QSettings)."""
        from PySide6.QtCore import QSettings

        settings = QSettings()
        settings.setValue(LAYOUT_KEY, self.saveState())
        settings.setValue(GEOMETRY_KEY, self.saveGeometry())

    def restore_layout(self) -> bool:
        from PySide6.QtCore import QSettings

        settings = QSettings()
        geometry, state = settings.value(GEOMETRY_KEY), settings.value(LAYOUT_KEY)
        if geometry is not None:
            self.restoreGeometry(geometry)
        return state is not None and self.restoreState(state)

    def closeEvent(self, ev) -> None:  # noqa: N802
        if self.session.confirm_close():
            self.save_layout()
            ev.accept()
        else:
            ev.ignore()
