"""The solve service: document states in, solver results out, off the GUI thread."""
