"""Editor latency benchmark (prints a table; not collected as a test).

    QT_QPA_PLATFORM=offscreen .venv/bin/python tests/benchmarks/editor_bench.py [--steps 40]

1. Drag-to-redrawn-curves: a viseme of a 10 s and of a 60 s utterance (60 fps, 12 parameters, a
   viseme every ~0.1 s) is dragged with real mouse events on the track; each step is timed from the
   mouse-move event to the end of the first paint of the view (by the event loop, as in the app)
   after which every parameter plot on screen shows the latest solve result: its curve holds the
   result's values and its curve item was painted after it got them (probes on pyqtgraph's
   paint / updateData count this; a step where that never happens counts as a failure). The wait
   before the next move lets any leftover paint finish. Median and 95th percentile.
   Goals: <= 16 ms (10 s), <= 50 ms (60 s).
2. Longest GUI-thread stall during a stream of drags (a move every 16 ms for 2 s on the 60 s
   utterance): the largest gap between ticks of a 2 ms QTimer, minus its interval. Goal < 50 ms.
   (The editor here has no mouth preview or player; all 12 parameter plots are shown.)
3. Time to first paint of a 10-minute 48 kHz mono file: from `Session.open_audio` (read, min/max
   pyramid, views) to the first paint of the waveform. Goal <= 1 s.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import sys
import tempfile
import time

import numpy as np

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, ROOT)

LABELS = ["AA", "AE", "AH", "AO", "EH", "IY", "UW", "OW", "M", "B", "P", "F", "V", "T", "D", "S", "Z", "N", "L",
          "K", "G", "R", "W", "SH", "CH", "TH"]


def twelve_parameter_set() -> dict:
    """The bundled default set with two more parameters (copies of jaw_open and lip_width)."""
    res = os.path.join(ROOT, "resources", "visemes")
    with open(os.path.join(res, "default.json"), encoding="utf-8") as f:
        vs = json.load(f)
    with open(os.path.join(res, "parameters.json"), encoding="utf-8") as f:
        space = json.load(f)
    extra = {"jaw_open_b": "jaw_open", "lip_width_b": "lip_width"}
    by_name = {p["name"]: p for p in space["parameters"]}
    for new, old in extra.items():
        spec = dict(by_name[old], name=new)
        space["parameters"].append(spec)
    for v in vs["visemes"].values():
        for new, old in extra.items():
            v["parameters"][new] = dict(v["parameters"][old])
    vs["parameter_space"] = space
    vs["name"] = "default-12"
    assert len(space["parameters"]) == 12
    return vs


def utterance(seconds: float, seed: int = 1):
    from viseme_editor.core.track import VisemeKey

    rng = random.Random(seed)
    keys, t = [VisemeKey(0.15, "sil")], 0.3
    while t < seconds - 0.3:
        keys.append(VisemeKey(round(t, 4), rng.choice(LABELS)))
        t += rng.uniform(0.07, 0.13)
    keys.append(VisemeKey(seconds - 0.15, "sil"))
    return tuple(keys)


def pump(app, until, timeout=30.0) -> bool:
    deadline = time.perf_counter() + timeout
    while not until():
        app.processEvents()
        if time.perf_counter() > deadline:
            return False
        time.sleep(0.0002)
    return True


def make_editor(app, tmp):
    from viseme_editor.app import Editor

    sys.path.insert(0, os.path.join(ROOT, "tests"))
    from qt_conftest import RecordingPrompter

    ed = Editor(prompter=RecordingPrompter(), recovery_dir=os.path.join(tmp, "recovery"), show=False)
    ed.window.resize(1400, 900)
    ed.window.show()
    return ed


def load_utterance(app, ed, seconds: float) -> None:
    from viseme_editor.core.audio import Audio
    from viseme_editor.core.track import DocumentState, SolveSettings

    rate = 22050
    audio = Audio((np.random.default_rng(0).standard_normal((int(seconds * rate), 1)) * 0.1).astype(np.float32), rate)
    state = DocumentState(track=utterance(seconds), settings=SolveSettings(fps=60.0),
                          viseme_set_json=json.dumps(twelve_parameter_set(), sort_keys=True))
    ed.document.load(state, audio=audio, name=f"{seconds:g}s")
    ed.window.timeline.set_visible_parameters(list(ed.document.viseme_set.parameter_names))
    pump(app, lambda: ed.solution.result is not None and not ed.runner.busy, 120)
    # zoom to a few seconds around the edit, as an animator works
    ed.window.timeline.wave_plot.setXRange(seconds / 2 - 2.5, seconds / 2 + 2.5, padding=0)
    pump(app, lambda: False, 0.3)


def track_point(ed, t: float):
    from PySide6.QtCore import QPointF

    tl = ed.window.timeline
    return tl.view.mapFromScene(tl.track_plot.vb.mapViewToScene(QPointF(t, 0.5)))


class PaintProbe:
    """When the view and each curve item last painted, and when each curve item last got data
    (perf_counter), through wrappers on pyqtgraph's paint methods (measurement only). Install it
    before the editor is built: PySide looks Python overrides of Qt virtuals up once per object."""

    def __init__(self) -> None:
        import pyqtgraph as pg

        self.view_end: list[float] = []
        self.curve_paint: dict[int, float] = {}
        self.curve_data: dict[int, float] = {}
        probe = self

        def wrap(cls, name, after):
            f = getattr(cls, name)

            def w(item, *a, **k):
                try:
                    return f(item, *a, **k)
                finally:
                    after(item)
            setattr(cls, name, w)

        wrap(pg.GraphicsView, "paintEvent", lambda v: probe.view_end.append(time.perf_counter()))
        wrap(pg.PlotCurveItem, "paint", lambda c: probe.curve_paint.__setitem__(id(c), time.perf_counter()))
        wrap(pg.PlotCurveItem, "updateData", lambda c: probe.curve_data.__setitem__(id(c), time.perf_counter()))



def shown_plots(ed):
    """The parameter plots whose view box is at least partly inside the visible part of the view."""
    tl = ed.window.timeline
    region = tl.view.viewport().visibleRegion()
    out = []
    for name in tl.visible:
        plot = tl.param_plots[name]
        rect = tl.view.mapFromScene(plot.plot.vb.sceneBoundingRect()).boundingRect()
        if region.intersects(rect):
            out.append(plot)
    return out


def curves_current(ed, probe, plots) -> bool:
    """Every plot in `plots` holds the result's curve and its curve item painted after getting it."""
    r = ed.solution.result
    for plot in plots:
        item = plot.curve.curve
        _, y = plot.curve.getOriginalDataset()
        if y is None or not np.array_equal(y, r.curve(plot.name)):
            return False
        if probe.curve_paint.get(id(item), -1.0) < probe.curve_data.get(id(item), 0.0):
            return False
    return True


def drag_latency(app, ed, probe, seconds: float, steps: int) -> tuple[list[float], list[float], int]:
    from PySide6.QtCore import QPoint, Qt
    from PySide6.QtTest import QTest

    load_utterance(app, ed, seconds)
    doc, runner = ed.document, ed.runner
    i = min(range(len(doc.track)), key=lambda j: abs(doc.track[j].time - seconds / 2))
    vp = ed.window.timeline.view.viewport()
    p0 = track_point(ed, doc.track[i].time)
    QTest.mousePress(vp, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, p0)
    pump(app, lambda: False, 0.02)
    QTest.mouseMove(vp, p0 + QPoint(8, 0))  # starts the drag
    pump(app, lambda: not runner.busy, 30)
    plots = shown_plots(ed)
    assert plots, "no parameter plot on screen"
    out, engine, failed = [], [], 0
    runner.applied.connect(lambda o: engine.append(o.elapsed))
    last_move = time.perf_counter()
    for s in range(steps):
        dx = 8 + (s % 10) * 2 - 9  # wiggle within the neighbours
        while time.perf_counter() - last_move < 0.011:  # pyqtgraph ignores moves closer than 10 ms
            app.processEvents()
        pump(app, lambda: False, 0.005)  # leftover paints of the step before
        t0 = time.perf_counter()
        last_move = t0
        before = runner.latest_id
        QTest.mouseMove(vp, p0 + QPoint(dx, 0))
        latest = lambda: runner.latest_id > before and not runner.busy  # noqa: E731
        ok = pump(app, lambda: latest() and probe.view_end and probe.view_end[-1] > t0
                  and curves_current(ed, probe, plots), 10)
        if ok:
            out.append(probe.view_end[-1] - t0)
        else:
            failed += 1
    QTest.mouseRelease(vp, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, p0)
    pump(app, lambda: not runner.busy, 60)
    runner.applied.disconnect()
    return out, engine[:-1], failed


def stall_during_drags(app, ed, seconds: float = 60.0, duration: float = 2.0) -> tuple[float, int, int]:
    from PySide6.QtCore import QElapsedTimer, QPoint, Qt, QTimer
    from PySide6.QtTest import QTest

    load_utterance(app, ed, seconds)
    doc, runner = ed.document, ed.runner
    i = min(range(len(doc.track)), key=lambda j: abs(doc.track[j].time - seconds / 2))
    vp = ed.window.timeline.view.viewport()
    p0 = track_point(ed, doc.track[i].time)
    gaps = []
    clock = QElapsedTimer()
    clock.start()
    last = [clock.nsecsElapsed()]

    def tick():
        now = clock.nsecsElapsed()
        gaps.append((now - last[0]) / 1e6)
        last[0] = now

    ticker = QTimer()
    ticker.setInterval(2)
    ticker.timeout.connect(tick)
    moves = [0]

    def move():
        moves[0] += 1
        QTest.mouseMove(vp, p0 + QPoint(8 + (moves[0] % 12) * 2 - 12, 0))

    mover = QTimer()
    mover.setInterval(16)
    mover.timeout.connect(move)
    applied = [0]
    runner.applied.connect(lambda o: applied.__setitem__(0, applied[0] + 1))
    QTest.mousePress(vp, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, p0)
    ticker.start()
    mover.start()
    end = time.perf_counter() + duration
    while time.perf_counter() < end:
        app.processEvents()
        time.sleep(0.0005)
    mover.stop()
    QTest.mouseRelease(vp, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, p0)
    pump(app, lambda: not runner.busy, 60)
    ticker.stop()
    return max(gaps[5:]) - 2.0, moves[0], applied[0]


def first_paint(app, ed, tmp) -> tuple[float, float]:
    import soundfile as sf

    path = os.path.join(tmp, "ten_minutes.wav")
    rate, n = 48000, 48000 * 600
    t = np.arange(n, dtype=np.float32) / rate
    y = (0.3 * np.sin(2 * np.pi * 180 * t) * (0.5 + 0.5 * np.sin(2 * np.pi * 0.7 * t))).astype(np.float32)
    sf.write(path, y, rate, subtype="PCM_16")
    del t, y
    wave = ed.window.timeline.waveform
    painted = wave.painted
    t0 = time.perf_counter()
    ed.session.open_audio(path, transcript="", ask=False)
    t_open = time.perf_counter() - t0
    pump(app, lambda: wave.painted > painted and wave.pyramid is not None, 30)
    t1 = time.perf_counter() - t0
    pump(app, lambda: not ed.runner.busy, 120)
    return t1, t_open


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=40)
    args = ap.parse_args()
    from PySide6.QtWidgets import QApplication

    app = QApplication.instance() or QApplication([])
    try:
        with open("/proc/loadavg") as f:
            load_before = " ".join(f.read().split()[:3])
    except OSError:
        load_before = "?"
    tmp = tempfile.mkdtemp(prefix="viseme-bench-")
    probe = PaintProbe()
    ed = make_editor(app, tmp)
    rows = []
    for seconds, goal in ((10.0, 16.0), (60.0, 50.0)):
        lat, engine, failed = drag_latency(app, ed, probe, seconds, args.steps)
        lat, engine = np.array(lat) * 1000, np.array(engine) * 1000
        n_frames = ed.solution.result.trajectory.shape[0]
        rows.append((f"drag -> redrawn curves, {seconds:g} s ({n_frames} frames x 12, {len(ed.document.track)} visemes)",
                     f"median {np.median(lat):6.1f} ms, p95 {np.percentile(lat, 95):6.1f} ms (n={len(lat)}"
                     f"{f', {failed} never shown' if failed else ''}); "
                     f"build+window solve in the solver process: median {np.median(engine):.1f} ms",
                     f"<= {goal:g} ms", "yes" if not failed and np.percentile(lat, 95) <= goal else "no"))
    stall, moves, applied = stall_during_drags(app, ed)
    rows.append((f"longest GUI stall, stream of drags on 60 s ({moves} moves, {applied} results applied)",
                 f"{stall:6.1f} ms", "< 50 ms", "yes" if stall < 50 else "no"))
    fp, t_open = first_paint(app, ed, tmp)
    rows.append(("first paint, 10-minute 48 kHz file", f"{fp * 1000:6.0f} ms (open {t_open * 1000:.0f} ms)", "<= 1000 ms",
                 "yes" if fp <= 1.0 else "no"))
    ed.document.undo_stack.setClean()
    ed.close()
    w = max(len(r[0]) for r in rows)
    print(f"| {'measure':<{w}} | {'result':<100} | goal       | met |")
    print(f"|{'-' * (w + 2)}|{'-' * 102}|------------|-----|")
    for r in rows:
        print(f"| {r[0]:<{w}} | {r[1]:<100} | {r[2]:<10} | {r[3]:<3} |")
    try:
        with open("/proc/loadavg") as f:
            print(f"load average before/after: {load_before} / {' '.join(f.read().split()[:3])} on {os.cpu_count()} cores")
    except OSError:
        pass
    import shutil

    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
