"""The document and the state the views share, as QObjects with signals (Qt's signals and undo stack;
no widgets, no file opening): `document` (the truth: track, words, settings, viseme set, audio, and
the QUndoStack) with its undo `commands`; `selection`, `playhead` and `view_state` (what is selected,
the one time, the view settings); `solution` (the applied solve and what is derived from it)."""
