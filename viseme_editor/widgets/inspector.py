"""Inspector: the selection's label, dominance (one value and per-parameter overrides) and sigma scale;
the global solve settings (constraint, frame rate, viseme set, model and overlay).

Sliders are gestures: pressing one begins a document gesture, every value while it is held goes
into that gesture's one undo step (with the merge key the document keeps), releasing ends the gesture (a
full solve follows). Values coming back from the model are set with signals blocked, so nothing
loops; each change of the document or the selection refreshes the panel once.
"""

from __future__ import annotations

import json
import math

from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import (QCheckBox, QComboBox, QFormLayout, QGridLayout, QGroupBox, QHBoxLayout, QLabel,
                               QScrollArea, QSlider, QVBoxLayout, QWidget)

from viseme_editor.core.errors import InputError
from viseme_editor.core.track import FPS_CHOICES, MODEL_TITLES, MODELS
from viseme_editor.widgets.timecode import fps_text, parse_fps

MIXED = "\u2014"  # shown for a value the selected visemes do not share


class GestureSlider(QSlider):
    """A horizontal slider whose drag is one document gesture. `apply(value, merge_key)` does the edit."""

    def __init__(self, document, lo: int, hi: int, apply, tooltip: str) -> None:
        super().__init__(Qt.Orientation.Horizontal)
        self._doc = document
        self._apply = apply
        self._focus_epoch = 0
        self.setRange(lo, hi)
        self.setToolTip(tooltip)
        self.sliderPressed.connect(self._pressed)
        self.sliderReleased.connect(self._released)
        self.valueChanged.connect(self._changed)

    def _pressed(self) -> None:
        self._doc.begin_gesture()

    def _released(self) -> None:
        self._doc.end_gesture()

    def _changed(self, value: int) -> None:
        # keyboard steps (arrows, Page Up/Down) while the slider keeps the focus are one undo step too
        self._apply(value, self._doc.gesture_key if self.isSliderDown() else ("keys", id(self), self._focus_epoch))

    def focusOutEvent(self, event) -> None:  # noqa: N802 - Qt's name
        self._focus_epoch += 1  # the next keyboard steps start a new undo step
        super().focusOutEvent(event)

    def set_quietly(self, value: int) -> None:
        self.blockSignals(True)
        self.setValue(value)
        self.blockSignals(False)


# constraint slider: 0..100 -> 2 ** ((v - 50) / 12.5), 1/16 .. 16 (50 = the set's physical limits)
def constraint_to_slider(c: float) -> int:
    return int(round(50 + 12.5 * math.log2(max(c, 1 / 16)))) if c > 0 else 0


def slider_to_constraint(v: int) -> float:
    return 2.0 ** ((v - 50) / 12.5)


def sigma_to_slider(s: float) -> int:
    return int(round(50 * math.log2(max(s, 0.25))))


def slider_to_sigma(v: int) -> float:
    return 2.0 ** (v / 50)


class Inspector(QWidget):
    refreshed = Signal()  # the panel shows the document and selection as they are now

    def __init__(self, document, selection, prompter, parent: QWidget | None = None, *, start_dir=None) -> None:
        """start_dir() -> the folder file dialogs start in (the session's rule), or None for none."""
        super().__init__(parent)
        self._doc, self._sel, self._prompter = document, selection, prompter
        self._start_dir = start_dir or (lambda: "")
        outer = QVBoxLayout(self)
        outer.setContentsMargins(4, 4, 4, 4)

        # --- selection
        box = QGroupBox("Selected visemes")
        form = QFormLayout(box)
        self.summary = QLabel("Nothing selected")
        self.summary.setWordWrap(True)
        form.addRow(self.summary)
        self.label_combo = QComboBox()
        self.label_combo.setEditable(True)
        self.label_combo.setInsertPolicy(QComboBox.InsertPolicy.NoInsert)
        self.label_combo.setToolTip("Relabel the selected visemes: type a phoneme or pick one from the list")
        self.label_combo.activated.connect(lambda _i: self._relabel(self.label_combo.currentText()))
        self.label_combo.lineEdit().returnPressed.connect(lambda: self._relabel(self.label_combo.currentText()))
        form.addRow("Label", self.label_combo)
        self.dominance = GestureSlider(document, 0, 200, self._set_dominance,
                                       "Scale the selected visemes' dominance on every parameter (100% = the set's values)")
        self.dominance_value = QLabel("100%")
        row = QHBoxLayout()
        row.addWidget(self.dominance, 1)
        row.addWidget(self.dominance_value)
        form.addRow("Dominance", row)
        self.sigma = GestureSlider(document, -100, 100, self._set_sigma,
                                   "Scale the selected visemes' allowed range (sigma): right = looser, left = tighter")
        self.sigma_value = QLabel("x1.00")
        row = QHBoxLayout()
        row.addWidget(self.sigma, 1)
        row.addWidget(self.sigma_value)
        form.addRow("Sigma scale", row)
        outer.addWidget(box)

        self.override_box = QGroupBox("Dominance per parameter (override)")
        self.override_grid = QGridLayout(self.override_box)
        self.override_rows: dict[str, tuple[QCheckBox, GestureSlider, QLabel]] = {}
        scroll = QScrollArea()
        scroll.setWidgetResizable(True)
        scroll.setWidget(self.override_box)
        scroll.setMinimumHeight(120)
        outer.addWidget(scroll, 1)

        # --- global
        g = QGroupBox("Solve")
        gf = QFormLayout(g)
        self.constraint = GestureSlider(document, 0, 100, self._set_constraint,
                                        "Global acceleration constraint: right = tighter (targets damped more), "
                                        "middle = the viseme set's physical limits, far left = no limits")
        self.constraint_value = QLabel("x1.00")
        row = QHBoxLayout()
        row.addWidget(self.constraint, 1)
        row.addWidget(self.constraint_value)
        gf.addRow("Constraint", row)
        self.fps = QComboBox()
        for f in FPS_CHOICES:
            self.fps.addItem(f"{fps_text(f)} fps", f)
        self.fps.addItem("Custom...", "custom")
        self.fps.setToolTip("Frame rate of the solved curves, the frame grid and the exports "
                            "(23.976 and 29.97 are the exact NTSC rates 24000/1001 and 30000/1001)")
        self.fps.activated.connect(self._fps_chosen)
        gf.addRow("Frame rate", self.fps)
        self.viseme_set = QComboBox()
        self.viseme_set.addItem("default (bundled)", None)
        self.viseme_set.addItem("Load custom set...", "load")
        self.viseme_set.setToolTip("The viseme set: each viseme's pose, range and dominance per parameter")
        self.viseme_set.activated.connect(self._viseme_set_chosen)
        gf.addRow("Viseme set", self.viseme_set)
        self.model = QComboBox()
        for m in MODELS:
            self.model.addItem(MODEL_TITLES[m], m)
        self.model.setToolTip("Which model computes the curves")
        self.model.activated.connect(lambda i: self._doc.set_settings(model=self.model.itemData(i), text="Model"))
        gf.addRow("Model", self.model)
        self.overlay = QComboBox()
        self.overlay.addItem("none", None)
        for m in MODELS:
            self.overlay.addItem(MODEL_TITLES[m], m)
        self.overlay.setToolTip("Draw another model's curve (dashed) for comparison")
        self.overlay.activated.connect(lambda i: self._doc.set_settings(overlay=self.overlay.itemData(i), text="Overlay"))
        gf.addRow("Compare with", self.overlay)
        outer.addWidget(g)

        document.reset.connect(self._rebuild)
        document.changed.connect(self._document_changed)
        selection.changed.connect(self.refresh)
        self._rebuild()

    # ------------------------------------------------------------------ view -> model
    def _relabel(self, label: str) -> None:
        label = label.strip()
        if not label or not self._sel.indices:
            return
        if all(self._doc.track[i].label == label for i in self._sel.indices):
            return
        try:
            self._doc.relabel(self._sel.indices, label)
        except InputError as e:
            self._prompter.error("Cannot relabel", str(e))
            self.refresh()

    def _fps_chosen(self, i: int) -> None:
        fps = self.fps.itemData(i)
        if fps == "custom":
            text = self._prompter.text("Frame rate", "Frames per second (e.g. 20, 23.976 or 30000/1001):",
                                       fps_text(self._doc.settings.fps))
            if text is None:
                self.refresh()
                return
            try:
                fps = parse_fps(text)
            except ValueError as e:
                self._prompter.error("Cannot use frame rate", str(e))
                self.refresh()
                return
        if fps != self._doc.settings.fps:
            self._doc.set_settings(fps=fps, text="Frame rate")
        else:
            self.refresh()

    def _set_dominance(self, v: int, key) -> None:
        if self._sel.indices:
            self._doc.set_dominance(self._sel.indices, v / 100.0, key)

    def _set_sigma(self, v: int, key) -> None:
        if self._sel.indices:
            self._doc.set_sigma_scale(self._sel.indices, slider_to_sigma(v), key)

    def _set_constraint(self, v: int, key) -> None:
        self._doc.set_settings(merge_key=key, text="Constraint", constraint=0.0 if v == 0 else slider_to_constraint(v))

    def _set_override(self, name: str, v: int | None, key) -> None:
        if self._sel.indices:
            self._doc.set_override(self._sel.indices, name, None if v is None else v / 100.0, key)

    def _viseme_set_chosen(self, i: int) -> None:
        data = self.viseme_set.itemData(i)
        try:
            if data == "load":
                path = self._prompter.open_path("Load a viseme set", "Viseme sets (*.json);;All files (*)",
                                                start_dir=self._start_dir())
                if not path:
                    self.refresh()  # back to the set in use
                    return
                from viseme_editor.visemes import load_viseme_set

                load_viseme_set(path)  # validates, names the file in its error
                with open(path, encoding="utf-8") as f:
                    self._doc.set_viseme_set_json(json.load(f), "Load viseme set")
            else:
                self._doc.set_viseme_set_json(None, "Default viseme set")
        except (InputError, OSError, ValueError) as e:
            self._prompter.error("Cannot use viseme set", str(e))
            self.refresh()  # back to the set in use
        # a new set comes back through the document's change (one refresh)

    # ------------------------------------------------------------------ model -> view
    def _document_changed(self, parts) -> None:
        if parts & {"viseme_set", "label_set"}:
            self._rebuild()
        elif parts & {"track", "settings"}:
            self.refresh()

    def _rebuild(self) -> None:
        """The label list and the override rows for the viseme set and label set, then one refresh."""
        self.label_combo.blockSignals(True)
        self.label_combo.clear()
        self.label_combo.addItems(list(self._doc.viseme_set.labels(self._doc.label_set)))
        self.label_combo.blockSignals(False)
        if list(self.override_rows) != list(self._doc.viseme_set.parameter_names):
            self._rebuild_overrides()
        self.refresh()

    def _rebuild_overrides(self) -> None:
        names = self._doc.viseme_set.parameter_names
        for cb, sl, lab in self.override_rows.values():
            for w in (cb, sl, lab):
                w.deleteLater()
        self.override_rows = {}
        for r, name in enumerate(names):
            cb = QCheckBox(name.replace("_", " "))
            cb.setToolTip(f"Override the selected visemes' dominance on {name}")
            sl = GestureSlider(self._doc, 0, 100, lambda v, key, n=name: self._set_override(n, v, key),
                               f"Dominance of the selected visemes on {name} (0..1)")
            lab = QLabel("")
            lab.setMinimumWidth(32)
            cb.toggled.connect(lambda on, n=name, s=sl: self._set_override(n, s.value() if on else None, None))
            self.override_grid.addWidget(cb, r, 0)
            self.override_grid.addWidget(sl, r, 1)
            self.override_grid.addWidget(lab, r, 2)
            self.override_rows[name] = (cb, sl, lab)

    def _dominance_on(self, key, name: str) -> float:
        return _effective_dominance(self._doc, key, name)

    def refresh(self) -> None:
        self._show()
        self.refreshed.emit()

    def _show(self) -> None:
        doc, sel = self._doc, self._sel.indices
        s = doc.settings
        self.constraint.set_quietly(constraint_to_slider(s.constraint))
        self.constraint_value.setText("none" if s.constraint == 0 else f"x{s.constraint:.2f}")
        if self.fps.findData(s.fps) < 0:  # a custom rate: listed before "Custom..."
            self.fps.insertItem(self.fps.count() - 1, f"{fps_text(s.fps)} fps", s.fps)
        _set_combo(self.fps, s.fps)
        _set_combo(self.model, s.model)
        _set_combo(self.overlay, s.overlay)
        _set_combo(self.viseme_set, None if s is None or doc.state.viseme_set_json is None else "load")
        if doc.state.viseme_set_json is not None:
            self.viseme_set.setItemText(1, f"custom: {doc.viseme_set.name}")
        else:
            self.viseme_set.setItemText(1, "Load custom set...")
        enabled = bool(sel)
        for w in (self.label_combo, self.dominance, self.sigma, self.override_box):
            w.setEnabled(enabled)
        if not enabled:
            self.label_combo.lineEdit().setPlaceholderText("")
            self.dominance.set_quietly(100)
            self.sigma.set_quietly(0)
            self.label_combo.blockSignals(True)
            self.label_combo.setCurrentIndex(-1)  # no label shown for nothing
            self.label_combo.setEditText("")
            self.label_combo.blockSignals(False)
            self.summary.setText("Nothing selected: click a viseme on the track (Ctrl+click for several)")
            return
        keys = [doc.track[i] for i in sel]
        k = keys[0]
        if len(keys) == 1:
            self.summary.setText(f"{k.label} at {k.time:.3f} s" + (f" (word '{k.word}')" if k.word else ""))
        else:
            self.summary.setText(f"{len(keys)} visemes, {keys[0].time:.3f}-{keys[-1].time:.3f} s")
        self.label_combo.blockSignals(True)
        same_label = all(x.label == k.label for x in keys)
        self.label_combo.setCurrentText(k.label if same_label else "")
        self.label_combo.lineEdit().setPlaceholderText("" if same_label else MIXED)
        self.label_combo.blockSignals(False)
        self.dominance.set_quietly(int(round(k.dominance * 100)))
        self.dominance_value.setText(_shown(keys, lambda x: x.dominance, lambda v: f"{v * 100:.0f}%"))
        self.sigma.set_quietly(sigma_to_slider(k.sigma_scale))
        self.sigma_value.setText(_shown(keys, lambda x: x.sigma_scale, lambda v: f"x{v:.2f}"))
        try:
            base = doc.viseme_set.viseme_for(k.label, doc.label_set).dominance
        except InputError:
            base = {}
        overrides = k.override_map
        for name, (cb, sl, lab) in self.override_rows.items():
            has = name in overrides
            value = overrides[name] if has else min(1.0, base.get(name, 0.0) * k.dominance)
            cb.blockSignals(True)
            cb.setChecked(has)
            cb.blockSignals(False)
            sl.set_quietly(int(round(value * 100)))
            sl.setEnabled(has)
            lab.setText(_shown(keys, lambda x, n=name: round(self._dominance_on(x, n), 2), lambda v: f"{value:.2f}"))


def _effective_dominance(doc, key, name: str) -> float:
    """The dominance a key has on one parameter: its override, else the set's value times its scale."""
    if name in key.override_map:
        return key.override_map[name]
    try:
        base = doc.viseme_set.viseme_for(key.label, doc.label_set).dominance
    except InputError:
        base = {}
    return min(1.0, base.get(name, 0.0) * key.dominance)


def _shown(keys, value_of, text) -> str:
    """The selection's value as text, or MIXED when the selected keys differ."""
    values = {value_of(k) for k in keys}
    return text(value_of(keys[0])) if len(values) == 1 else MIXED


def _set_combo(combo: QComboBox, data) -> None:
    i = combo.findData(data)
    if i >= 0 and combo.currentIndex() != i:
        combo.blockSignals(True)
        combo.setCurrentIndex(i)
        combo.blockSignals(False)
