"""Reading and writing files: alignment importers (``viseme_editor.io.alignment``), and in time
audio loading, exporters and project files. No Qt here."""
