"""solver/ must never pull in Qt or pyqtgraph: it runs in batch jobs and worker processes."""

import subprocess
import sys


def test_importing_solver_loads_no_gui_toolkit():
    code = (
        "import importlib, pkgutil, sys, solver\n"
        "for m in pkgutil.walk_packages(solver.__path__, 'solver.'):\n"
        "    if m.name != 'solver.__main__':\n"
        "        importlib.import_module(m.name)\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in "
        "('PySide6', 'PyQt5', 'PyQt6', 'shiboken6', 'pyqtgraph', 'matplotlib'))\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"solver imported GUI/plotting modules: {out.stdout.strip()}"


def test_solver_sources_do_not_mention_qt():
    import pathlib

    import solver

    root = pathlib.Path(solver.__file__).parent
    for path in root.rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        for name in ("PySide6", "PyQt", "pyqtgraph", "shiboken"):
            assert f"import {name}" not in text and f"from {name}" not in text, f"{path} imports {name}"
