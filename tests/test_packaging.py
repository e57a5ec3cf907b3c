"""The wheel carries every package and the resources, so a non-editable install works."""

import pathlib
import subprocess
import sys
import tomllib
import zipfile

ROOT = pathlib.Path(__file__).resolve().parent.parent


def _declared_packages() -> set[str]:
    data = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    return set(data["tool"]["setuptools"]["packages"])


def test_every_package_in_the_tree_is_declared():
    found = {
        ".".join(p.parent.relative_to(ROOT).parts)
        for top in ("solver", "viseme_editor")
        for p in (ROOT / top).rglob("__init__.py")
    }
    missing = found - _declared_packages()
    assert not missing, f"add to [tool.setuptools] packages in pyproject.toml: {sorted(missing)}"


def test_wheel_contains_resources(tmp_path):
    out = subprocess.run([sys.executable, "-m", "pip", "wheel", str(ROOT), "--no-deps",
                          "-q", "-w", str(tmp_path)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    wheel = next(tmp_path.glob("*.whl"))
    names = set(zipfile.ZipFile(wheel).namelist())
    expected = {
        "viseme_editor/resources/visemes/default.json",
        "viseme_editor/resources/visemes/parameters.json",
        "viseme_editor/resources/demo/demo.wav",
        "viseme_editor/resources/problems/demo_problem.json",
        "solver/ipm.py",
    }
    assert expected <= names, sorted(expected - names)


def test_bundled_resources_resolve_in_the_checkout():
    from viseme_editor.core.bundled import resource, resource_path

    assert resource("visemes", "default.json").is_file()
    assert resource_path("demo", "demo.wav").stat().st_size > 1000
