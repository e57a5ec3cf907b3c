"""The layering of the application, read from the source: every import statement (at module level or
inside a function) of every module under viseme_editor/ and solver/.

Layers, bottom first; a package may import its own modules and packages of lower layers only:

    core                      value types (alignment, track, audio samples, errors)
    visemes, mouth            viseme sets and the problem builder; the 2D mouth drawing
    io                        files: audio loading, importers, exporters, project files
    phonetics                 text to phonemes, automatic alignment
    pipeline                  the one path from an input to a solver problem (editor and CLI)
    model                     the document and its undo commands (Qt signals, no widgets)
    services                  sessions, autosave, the solve service, playback
    widgets, cli              the views; the command line
    app                       the composition root
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAYERS = [("core",), ("visemes", "mouth"), ("io",), ("phonetics",), ("pipeline",), ("model",), ("services",),
          ("widgets", "cli"), ("app",)]
RANK = {name: rank for rank, names in enumerate(LAYERS) for name in names}
QT = ("PySide6", "pyqtgraph", "shiboken6")
QT_FREE = ("core", "visemes", "io", "phonetics", "pipeline")


def _modules(top: str):
    for path in sorted((ROOT / top).rglob("*.py")):
        if "resources" in path.relative_to(ROOT).parts:
            continue
        yield path


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in the file; relative imports resolved."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    package = list(path.relative_to(ROOT).with_suffix("").parts)
    if package[-1] == "__init__":
        package = package[:-1]
    else:
        package = package[:-1]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            out.append((node.lineno, module))
            # `from viseme_editor import cli` names a package in its alias
            out += [(node.lineno, f"{module}.{a.name}") for a in node.names if module == "viseme_editor"]
    return out


def _package(path: Path) -> str:
    parts = path.relative_to(ROOT / "viseme_editor").with_suffix("").parts
    return parts[0]


def _app_imports():
    for path in _modules("viseme_editor"):
        yield path, _package(path), _imports(path)


def test_every_module_belongs_to_a_layer():
    unknown = sorted({_package(p) for p, *_ in _app_imports()} - set(RANK) - {"__init__"})
    assert unknown == [], f"put these in a layer of tests/test_architecture.py: {unknown}"


def test_packages_import_only_lower_layers():
    wrong = []
    for path, me, imports in _app_imports():
        if me == "__init__":
            continue
        for line, module in imports:
            parts = module.split(".")
            if parts[0] != "viseme_editor" or len(parts) < 2 or parts[1] == me:
                continue
            other = parts[1]
            if other not in RANK or RANK[other] >= RANK[me]:
                wrong.append(f"{path.relative_to(ROOT)}:{line} ({me}) imports {module}")
    assert wrong == []


def test_no_import_cycle_between_subpackages():
    edges = defaultdict(set)
    for _, me, imports in _app_imports():
        for _, module in imports:
            parts = module.split(".")
            if parts[0] == "viseme_editor" and len(parts) > 1 and parts[1] != me and me != "__init__":
                edges[me].add(parts[1])

    def reaches(start, goal, seen=()):
        return any(n == goal or (n not in seen and reaches(n, goal, (*seen, n))) for n in edges[start])

    assert [p for p in list(edges) if reaches(p, p)] == []


@pytest.mark.parametrize("package", QT_FREE)
def test_lower_layers_import_no_qt(package):
    found = [f"{path.relative_to(ROOT)}:{line} imports {module}"
             for path, me, imports in _app_imports() if me == package
             for line, module in imports if module.split(".")[0] in QT]
    assert found == []


def test_solver_imports_nothing_of_the_application():
    found = [f"{path.relative_to(ROOT)}:{line} imports {module}"
             for path in _modules("solver") for line, module in _imports(path)
             if module.split(".")[0] in ("viseme_editor", *QT)]
    assert found == []


def test_the_walk_sees_lazy_and_relative_imports(tmp_path):
    """The checks above would pass vacuously if the walk missed imports inside functions."""
    imports = dict((m, line) for line, m in _imports(ROOT / "viseme_editor" / "app.py"))
    assert "viseme_editor.widgets.main_window" in imports  # imported inside Editor.__init__
    rel = {m for _, m in _imports(ROOT / "viseme_editor" / "io" / "export" / "__init__.py")}
    assert "viseme_editor.io.export._common" in rel
