"""The wheel carries every package and the resources, and works installed, away from the source tree.

How the installed wheel is tested without the source tree
---------------------------------------------------------
The shared virtual environment has the project installed editable: its site-packages holds
``__editable__.viseme_editor-*.pth``, which installs a finder mapping ``viseme_editor`` onto a source
tree, so nothing run with that environment proves the wheel works. Instead:

1. The wheel is built from a clean copy of the sources (pyproject.toml, README.md, solver/,
   viseme_editor/ without symlinks or caches, resources/) in a temporary folder, so nothing in the
   checkout (a stale build/ folder, a ``viseme_editor/resources`` symlink) can slip into it and
   the checkout stays clean; resources/ reaches the wheel only through pyproject's package-dir.
2. A fresh virtual environment (``python -m venv --without-pip``, no system site-packages) gets the
   wheel from the shared environment's pip (``pip --python FRESH install --no-deps --no-index``).
3. The dependencies (numpy, PySide6 ...) come from the shared environment: a ``.pth`` file in the
   fresh site-packages names the shared site-packages. A directory named in a ``.pth`` file is only
   appended to sys.path; the ``.pth`` files inside it are not processed, so the editable finder is
   never installed, and the fresh site-packages comes first on sys.path.
4. Everything runs with the fresh environment's interpreter and console scripts, with no PYTHON*
   variables and a temporary working directory, so no source tree is on sys.path; a probe asserts
   that every module and resource resolves inside the fresh environment.
"""

from __future__ import annotations

import json
import os
import pathlib
import re
import shutil
import site
import stat
import subprocess
import sys
import tomllib
import zipfile
from dataclasses import dataclass

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
SRC = ROOT / "tests" / "data" / "alignments" / "mfa_my_name_is_not_baldy.TextGrid"
# what each output starts with; a format missing here is still run and must be non-empty
FIRST_TEXT = {"json": '{"fps"', "csv": "frame,time,", "arkit-csv": "Timecode,BlendShapeCount,EyeBlinkLeft",
              "moho-dat": "MohoSwitch1", "rhubarb-json": "{", "textgrid": 'File type = "ooTextFile"',
              "keys-json": "{"}


def _declared_packages() -> set[str]:
    data = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    return set(data["tool"]["setuptools"]["packages"])


def _formats() -> tuple[str, ...]:
    from viseme_editor.cli.options import formats

    return formats()


# ----------------------------------------------------------------------------- building and installing


def _clean_source(dest: pathlib.Path) -> pathlib.Path:
    def skip(folder: str, names: list[str]) -> set[str]:
        return {n for n in names if n == "__pycache__" or os.path.islink(os.path.join(folder, n))}

    dest.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, dest / name)
    for name in ("solver", "viseme_editor", "resources"):
        shutil.copytree(ROOT / name, dest / name, ignore=skip)
    return dest


def _can_build_offline() -> bool:
    """The shared environment's setuptools satisfies pyproject's build requirement (else pip builds
    in isolation, fetching it from the configured index)."""
    try:
        import setuptools
    except ImportError:
        return False
    required = re.search(r'"setuptools>=(\d+)', (ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    return int(setuptools.__version__.split(".")[0]) >= int(required.group(1))


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> pathlib.Path:
    work = tmp_path_factory.mktemp("wheel")
    src = _clean_source(work / "src")
    isolation = ["--no-build-isolation"] if _can_build_offline() else []
    out = subprocess.run([sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", *isolation, "-q",
                          "-w", str(work / "dist")], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    return next((work / "dist").glob("viseme_editor-*.whl"))


@dataclass(frozen=True)
class Installed:
    venv: pathlib.Path
    site: pathlib.Path  # the fresh site-packages, where the wheel went
    cwd: pathlib.Path  # an empty folder to run in
    env: dict

    def run(self, program: str, *args: str, timeout: float = 120, env: dict | None = None):
        return subprocess.run([str(self.venv / "bin" / program), *map(str, args)], capture_output=True, text=True,
                              cwd=self.cwd, env=env or self.env, timeout=timeout)


def _clean_env() -> dict:
    return {k: v for k, v in os.environ.items()
            if not k.startswith("PYTHON") and k not in ("VIRTUAL_ENV", "VISEME_SOLVE_DEBUG")}


@pytest.fixture(scope="module")
def installed(wheel, tmp_path_factory) -> Installed:
    work = tmp_path_factory.mktemp("venv")
    venv = work / "fresh"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    python = venv / "bin" / "python"
    fresh_site = pathlib.Path(subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], capture_output=True,
        text=True, check=True, env=_clean_env()).stdout.strip())
    out = subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "--no-index",
                          "--no-cache-dir", "-q", str(wheel)], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    shared = [p for p in site.getsitepackages() if os.path.isdir(p)]
    (fresh_site / "shared-dependencies.pth").write_text("".join(f"{p}\n" for p in shared), encoding="utf-8")
    cwd = work / "run"
    cwd.mkdir()
    return Installed(venv, fresh_site, cwd, _clean_env())


def _inside(path: str, folder: pathlib.Path) -> bool:
    return pathlib.Path(path).resolve().is_relative_to(folder.resolve())


# ----------------------------------------------------------------------------- the wheel's contents


def test_every_package_in_the_tree_is_declared():
    found = {
        ".".join(p.parent.relative_to(ROOT).parts)
        for top in ("solver", "viseme_editor")
        for p in (ROOT / top).rglob("__init__.py")
        if "resources" not in p.relative_to(ROOT).parts
    }
    missing = found - _declared_packages()
    assert not missing, f"add to [tool.setuptools] packages in pyproject.toml: {sorted(missing)}"


def test_wheel_contains_resources(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    expected = {
        "viseme_editor/resources/visemes/default.json",
        "viseme_editor/resources/visemes/parameters.json",
        "viseme_editor/resources/demo/demo.wav",
        "viseme_editor/resources/problems/demo_problem.json",
        "solver/ipm.py",
    }
    assert expected <= names, sorted(expected - names)


def test_wheel_holds_every_module_and_resource_once_and_no_links(wheel):
    with zipfile.ZipFile(wheel) as z:
        infos = z.infolist()
        entry_points = z.read(next(n for n in z.namelist() if n.endswith(".dist-info/entry_points.txt"))).decode()
    names = [i.filename for i in infos]
    assert len(names) == len(set(names))
    assert not [i.filename for i in infos if stat.S_ISLNK(i.external_attr >> 16)]
    sources = {str(p.relative_to(ROOT)) for top in ("solver", "viseme_editor") for p in (ROOT / top).rglob("*.py")
               if "__pycache__" not in p.parts and "resources" not in p.relative_to(ROOT).parts}
    assert sources <= set(names), sorted(sources - set(names))
    shipped = {f"viseme_editor/resources/{p.relative_to(ROOT / 'resources')}" for p in (ROOT / "resources").rglob("*")
               if p.is_file() and "__pycache__" not in p.parts}
    assert shipped <= set(names), sorted(shipped - set(names))
    assert not [n for n in names if n.startswith("resources/") or "/__pycache__/" in n or ".egg-info" in n]
    assert "viseme-solve = viseme_editor.cli:main" in entry_points
    assert "viseme-editor = viseme_editor:editor_main" in entry_points


def test_bundled_resources_resolve_in_the_checkout():
    from viseme_editor.core.bundled import resource, resource_path

    assert resource("visemes", "default.json").is_file()
    assert resource_path("demo", "demo.wav").stat().st_size > 1000


# ----------------------------------------------------------------------------- the installed wheel

PROBE = """
import importlib.metadata, json, sys
import solver, viseme_editor, viseme_editor.resources
from viseme_editor.core.bundled import resource_path
from viseme_editor.services.session import demo_dir
from viseme_editor.visemes import bundled_path, load_viseme_set
from viseme_editor.io.export.arkit_csv import default_mapping_path
dist = importlib.metadata.distribution("viseme-editor")
print(json.dumps({
    "modules": [viseme_editor.__file__, solver.__file__, *viseme_editor.resources.__path__],
    "resources": [str(resource_path("demo", "demo.wav")), demo_dir(), str(bundled_path("default.json")),
                  str(default_mapping_path())],
    "visemes": len(load_viseme_set().visemes),
    "distribution": str(dist.locate_file("")), "version": dist.version, "__version__": viseme_editor.__version__,
    "finders": [repr(f) for f in sys.meta_path], "path": sys.path}))
"""


def test_the_fresh_venv_imports_only_the_installed_wheel(installed):
    out = installed.run("python", "-c", PROBE)
    assert out.returncode == 0, out.stderr
    probe = json.loads(out.stdout)
    for path in probe["modules"] + probe["resources"] + [probe["distribution"]]:
        assert _inside(path, installed.venv), path
    assert all(os.path.exists(p) for p in probe["resources"])
    assert probe["visemes"] > 10
    assert probe["version"] == probe["__version__"]
    assert not [f for f in probe["finders"] if "editable" in f.lower()]
    importable = [p for p in probe["path"] if p and (pathlib.Path(p) / "viseme_editor").exists()]
    assert [pathlib.Path(p).resolve() for p in importable] == [installed.site.resolve()], importable
    assert str(ROOT) not in probe["path"]


@pytest.mark.parametrize("fmt", _formats())
def test_every_format_of_viseme_solve_from_the_installed_wheel(installed, fmt):
    out_file = installed.cwd / f"line-{fmt}.out"
    r = installed.run("viseme-solve", SRC, "--format", fmt, "-o", out_file)
    assert r.returncode == 0, r.stderr
    text = out_file.read_text(encoding="utf-8")
    assert text.startswith(FIRST_TEXT.get(fmt, "")) and len(text) > 100, text[:200]


def test_batch_and_versions_from_the_installed_wheel(installed):
    out = installed.cwd / "batch"
    r = installed.run("viseme-solve", "batch", SRC, "-o", out, "--format", "arkit-csv", "--jobs", "1")
    assert r.returncode == 0, r.stderr
    assert (out / "mfa_my_name_is_not_baldy.csv").read_text().startswith(FIRST_TEXT["arkit-csv"])
    import viseme_editor

    for args in (["--version"], ["batch", "--version"]):
        r = installed.run("viseme-solve", *args)
        assert (r.returncode, r.stdout.strip()) == (0, f"viseme-solve {viseme_editor.__version__}")


def test_editor_help_and_version_from_the_installed_wheel_without_a_display(installed):
    env = {k: v for k, v in installed.env.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "QT_QPA_PLATFORM")}
    r = installed.run("viseme-editor", "--help", env=env)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("usage: viseme-editor") and "FILE" in r.stdout and "--version" in r.stdout
    import viseme_editor

    r = installed.run("viseme-editor", "--version", env=env)
    assert (r.returncode, r.stdout.strip(), r.stderr) == (0, f"viseme-editor {viseme_editor.__version__}", "")


EDITOR_EXPORTS = """
import json, os, sys
from PySide6.QtCore import QCoreApplication, QEventLoop, QSettings, QTimer
from PySide6.QtWidgets import QApplication

folder = sys.argv[1]
app = QApplication(["viseme-editor"])
QSettings.setDefaultFormat(QSettings.Format.IniFormat)
QSettings.setPath(QSettings.Format.IniFormat, QSettings.Scope.UserScope, os.path.join(folder, "settings"))
QCoreApplication.setOrganizationName("viseme-editor-wheel-test")

from viseme_editor.app import build_editor, export_curves
from viseme_editor.io.export import EXPORTERS


class RecordingPrompter:
    \"\"\"Takes every default the dialogs offer; records the questions and the messages.\"\"\"

    def __init__(self):
        self.asked, self.errors = [], []

    def error(self, title, text): self.errors.append(f"{title}: {text}")
    def info(self, title, text): self.asked.append(("info", title))
    def ask_yes_no(self, title, text): self.asked.append(("yes_no", title)); return False
    def ask_save_discard_cancel(self, title, text): return "discard"
    def open_path(self, title, filters, *, start_dir=""): return None
    def save_path(self, title, filters, suggested=""): return None
    def directory(self, title, *, start_dir=""): return None
    def text(self, title, label, default=""): self.asked.append(("text", label)); return default
    def item(self, title, label, items, current=""): self.asked.append(("item", label)); return current or items[0]


prompter = RecordingPrompter()
editor = build_editor(prompter=prompter, recovery_dir=os.path.join(folder, "recovery"), show=False)
loop = QEventLoop()
editor.runner.applied.connect(loop.quit)
QTimer.singleShot(60000, loop.quit)
editor.open(None)
if editor.solution.result is None:
    loop.exec()
written = {}
for name, exporter in EXPORTERS.items():
    path = export_curves(editor, name, os.path.join(folder, f"editor-{name}{exporter.extension}"))
    written[name] = open(path, encoding="utf-8").read(200) if path else None
editor.close()
print(json.dumps({"solved": editor.solution.result is not None, "written": written, "errors": prompter.errors,
                  "asked": prompter.asked, "editor": sys.modules["viseme_editor.app"].__file__}))
"""


def test_editor_exports_every_format_from_the_installed_wheel(installed):
    env = dict(installed.env, QT_QPA_PLATFORM="offscreen")
    script = installed.cwd / "editor_exports.py"
    script.write_text(EDITOR_EXPORTS, encoding="utf-8")
    folder = installed.cwd / "editor"
    folder.mkdir()
    r = installed.run("python", script, folder, env=env, timeout=180)
    assert r.returncode == 0, r.stderr[-3000:]
    report = json.loads(r.stdout.splitlines()[-1])
    assert _inside(report["editor"], installed.venv)
    assert report["solved"] and report["errors"] == []
    assert set(report["written"]) == set(_formats())
    for fmt, head in report["written"].items():
        assert head and head.startswith(FIRST_TEXT.get(fmt, "")), (fmt, head)
    assert ["item", "Mouth drawings"] in report["asked"]  # the drawing exports asked, and took the defaults
