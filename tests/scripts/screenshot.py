"""Run the editor on the bundled demo under Xvfb (a real X server, QT_QPA_PLATFORM=xcb) and save
resources/screenshots/editor.png.

    .venv/bin/python tests/scripts/screenshot.py [--out PATH]

Starts its own Xvfb on a free display (or uses $DISPLAY with --use-display), opens the demo, selects a
viseme, turns on the Cohen-Massaro overlay, shows time in frames zoomed in on "not baldy" (the frame
grid), waits for the solve, and grabs the window.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def start_xvfb() -> tuple[subprocess.Popen, str]:
    if shutil.which("Xvfb") is None:
        sys.exit("Xvfb is not installed (apt-get install xvfb)")
    for n in range(91, 140):
        if not os.path.exists(f"/tmp/.X11-unix/X{n}") and not os.path.exists(f"/tmp/.X{n}-lock"):
            proc = subprocess.Popen(["Xvfb", f":{n}", "-screen", "0", "1600x1000x24", "-nolisten", "tcp"],
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            for _ in range(100):
                if os.path.exists(f"/tmp/.X11-unix/X{n}"):
                    return proc, f":{n}"
                if proc.poll() is not None:
                    break
                time.sleep(0.05)
            proc.terminate()
    sys.exit("could not start Xvfb")


def shoot(out: str) -> None:
    from PySide6.QtCore import QCoreApplication, QSettings
    from PySide6.QtWidgets import QApplication

    tmp = tempfile.mkdtemp(prefix="viseme-shot-")
    QSettings.setDefaultFormat(QSettings.Format.IniFormat)
    QSettings.setPath(QSettings.Format.IniFormat, QSettings.Scope.UserScope, tmp)
    app = QApplication([sys.argv[0]])
    QCoreApplication.setOrganizationName("viseme-editor-screenshot")
    from viseme_editor.app import build_editor

    editor = build_editor(recovery_dir=os.path.join(tmp, "recovery"), show=False)
    editor.window.resize(1500, 1000)
    editor.window.show()
    editor.open(None)
    deadline = time.monotonic() + 10
    while editor.solution.result is None and time.monotonic() < deadline:
        app.processEvents()
        time.sleep(0.01)
    editor.selection.set([11])  # B of "baldy"
    editor.document.set_settings(overlay="cohen_massaro", text="Overlay")
    editor.playhead.set_time(1.05)
    editor.window.timeline.set_spectrogram(True)
    # the animator's view: time in frames, zoomed in on "not baldy" so the frame grid shows
    editor.view_state.set_time_format("frames")
    editor.window.timeline.zoom_to(0.7, 1.45, margin=0.02)
    editor.document.undo_stack.setClean()
    deadline = time.monotonic() + 3
    while time.monotonic() < deadline:
        app.processEvents()
        time.sleep(0.01)
    os.makedirs(os.path.dirname(out), exist_ok=True)
    if not editor.window.grab().save(out):
        sys.exit(f"could not write {out}")
    print(f"saved {out} ({editor.window.width()}x{editor.window.height()}); status: {editor.solution.status}")
    editor.close()
    editor.window.deleteLater()
    shutil.rmtree(tmp, ignore_errors=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=os.path.join(ROOT, "resources", "screenshots", "editor.png"))
    ap.add_argument("--use-display", action="store_true", help="use $DISPLAY instead of starting Xvfb")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        shoot(args.out)
        return
    proc = None
    env = dict(os.environ, QT_QPA_PLATFORM="xcb")
    if not args.use_display:
        proc, display = start_xvfb()
        env["DISPLAY"] = display
    try:
        code = subprocess.call([sys.executable, os.path.abspath(__file__), "--child", "--out", args.out], env=env)
    finally:
        if proc is not None:
            proc.terminate()
            proc.wait(5)
    sys.exit(code)


if __name__ == "__main__":
    main()
