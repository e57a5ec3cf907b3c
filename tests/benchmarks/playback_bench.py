"""Playback benchmarks: audio-clock drift on the PulseAudio null sink, and the mouth preview's paint time.

    .venv/bin/python tests/benchmarks/playback_bench.py            # re-runs itself under with_null_sink.sh
    .venv/bin/python tests/benchmarks/playback_bench.py --seconds 20 --frames 300   # shorter

Prints markdown tables:

1. Drift: a clip of ``--seconds`` (60) plays on the null sink; every GUI tick compares the playhead
   (the player's smoothed clock) with the device's own report (``Player.device_position()``, from
   ``QAudioSink.processedUSecs()``), and the device time with the wall clock since the stream
   started. Once idle, once with a solver re-solving a long clip in a worker thread.
2. Paint: the cost per frame of the pure pose function, of building the QPainterPaths, and of
   ``paintEvent`` (offscreen raster) at two sizes, over the demo line's poses at 60 fps.
3. Sustained rate: a 60 fps timer drives the playhead on the wall clock with the preview following
   it, idle and while the solver runs in another thread; how many frames were painted, the
   intervals between paints and the paint times.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))


def pct(values, q):
    return float(np.percentile(np.asarray(values, dtype=float), q)) if len(values) else float("nan")


# ----------------------------------------------------------------------------- the solver load


def long_problem(repeats: int = 30, fps: float = 60.0):
    from viseme_editor.io.alignment import read_csv
    from viseme_editor.core.alignment import Alignment, Phone
    from viseme_editor.visemes import BuildSettings, build_problem, load_viseme_set

    demo = read_csv(ROOT / "resources/demo/demo_alignment.csv")
    span = demo.duration
    phones = [Phone(p.start + i * span, p.end + i * span, p.label, p.word) for i in range(repeats) for p in demo.phones]
    merged: list = []
    for p in phones:  # adjacent silences of two copies become one phone
        if merged and merged[-1].label == p.label == "sil" and abs(merged[-1].end - p.start) < 1e-9:
            merged[-1] = Phone(merged[-1].start, p.end, "sil", "")
        else:
            merged.append(p)
    return build_problem(Alignment(tuple(merged)), load_viseme_set(), BuildSettings(fps=fps))


class SolverLoad:
    """Re-solves a long clip in a thread until stopped (the editor's worker under a slider drag)."""

    def __init__(self) -> None:
        import solver

        self.problem = long_problem()
        self.solve = solver.solve
        self.solves = 0
        self.seconds: list[float] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.is_set():
            t0 = time.perf_counter()
            self.solve(self.problem)
            self.seconds.append(time.perf_counter() - t0)
            self.solves += 1

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()


# ----------------------------------------------------------------------------- drift


def drift_run(app, seconds: float, load: bool, buffer_seconds: float | None = None) -> dict:
    from viseme_editor.core.audio import Audio
    from viseme_editor.model.playhead import Playhead
    from viseme_editor.services.playback import AUDIO_CLOCK, Player

    rate = 22050
    t = np.arange(int((seconds + 1.0) * rate)) / rate
    audio = Audio((0.1 * np.sin(2 * np.pi * 330 * t)).astype(np.float32), rate)
    playhead = Playhead()
    playhead.set_duration(audio.duration)
    player = Player(playhead) if buffer_seconds is None else Player(playhead, buffer_seconds=buffer_seconds)
    player.set_audio(audio)
    messages: list[str] = []
    player.status_message.connect(messages.append)
    rows: list[tuple[float, float, float]] = []   # wall, playhead, device
    ticks: list[float] = []

    def on_time(_t):
        dev = player.device_position()
        if dev is not None:
            rows.append((time.perf_counter(), float(playhead.time), dev))
        ticks.append(time.perf_counter())

    playhead.time_changed.connect(on_time)
    ctx = SolverLoad() if load else None
    if ctx:
        ctx.__enter__()
    t_start = time.perf_counter()
    player.play()
    try:
        while player.state == "playing" and time.perf_counter() - t_start < seconds + 10:
            app.processEvents()
            time.sleep(0.001)
            moving = [r for r in rows if r[1] > 0.1]
            if moving and moving[-1][1] >= seconds + 0.1:
                break
    finally:
        player.stop(return_to_start=False)
        if ctx:
            ctx.__exit__(None, None, None)
    if not rows or player.clock != AUDIO_CLOCK and messages:
        return {"error": "; ".join(messages) or "no device samples"}
    arr = np.array(rows)
    start = np.argmax(arr[:, 2] > 0.1)
    arr = arr[start:]
    diff_ms = (arr[:, 1] - arr[:, 2]) * 1000.0
    wall = arr[:, 0] - arr[0, 0]
    dev = arr[:, 2] - arr[0, 2]
    windows = []
    for w0 in range(0, int(seconds), 10):
        m = (arr[:, 1] >= w0) & (arr[:, 1] < w0 + 10)
        if m.any():
            windows.append((w0, w0 + 10, float(np.median(diff_ms[m])), float(np.max(np.abs(diff_ms[m])))))
    iv = np.diff(np.array(ticks)) * 1000.0
    return {
        "played": float(arr[-1, 1] - arr[0, 1]),
        "median_ms": float(np.median(diff_ms)), "p99_ms": pct(np.abs(diff_ms), 99),
        "max_ms": float(np.max(np.abs(diff_ms))),
        "end_ms": float(np.median(diff_ms[-30:])),
        "device_vs_wall_ms": float((dev[-1] - wall[-1]) * 1000.0),
        "device_vs_wall_ppm": float((dev[-1] - wall[-1]) / wall[-1] * 1e6) if wall[-1] > 0 else float("nan"),
        "windows": windows, "tick_p50": pct(iv, 50), "tick_p99": pct(iv, 99), "tick_max": float(iv.max()) if len(iv) else 0,
        "solves": ctx.solves if ctx else 0, "solve_s": statistics.median(ctx.seconds) if ctx and ctx.seconds else 0,
    }


# ----------------------------------------------------------------------------- paint


def demo_track(fps: float = 60.0):
    import solver
    from viseme_editor.io.alignment import read_csv
    from viseme_editor.mouth import MouthTrack
    from viseme_editor.visemes import BuildSettings, build_problem, load_viseme_set

    alignment = read_csv(ROOT / "resources/demo/demo_alignment.csv")
    result = solver.solve(build_problem(alignment, load_viseme_set(), BuildSettings(fps=fps)))
    return MouthTrack.from_result(result, alignment.phones)


def paint_costs(app, track, frames: int, size: tuple[int, int]) -> dict:
    from PySide6.QtCore import QRectF
    from PySide6.QtGui import QImage, QPainter
    from viseme_editor.mouth import mouth_pose
    from viseme_editor.mouth.render import MouthPaths, paint_mouth
    from viseme_editor.widgets.mouth_preview import MouthPreview

    image = QImage(size[0], size[1], QImage.Format.Format_ARGB32_Premultiplied)
    raster_t = []

    preview = MouthPreview()
    preview.resize(*size)
    preview.set_track(track)
    preview.show()
    app.processEvents()
    for i in range(20):  # warm up (fonts, first allocations)
        preview.set_time(i / track.fps)
        preview.repaint()
    pose_t, paths_t, paint_t, total_t, set_t = [], [], [], [], []
    for i in range(frames):
        t = (i % track.n_frames) / track.fps + 0.5 / track.fps * (i // track.n_frames % 2)
        params = track.params_at(t)
        a = time.perf_counter()
        pose = mouth_pose(params, track.parameter_names)
        b = time.perf_counter()
        paths = MouthPaths(pose)
        c = time.perf_counter()
        pose_t.append(b - a)
        paths_t.append(c - b)
        c = time.perf_counter()
        qp = QPainter(image)
        paint_mouth(qp, paths, QRectF(0, 0, size[0], size[1]))
        qp.end()
        raster_t.append(time.perf_counter() - c)
        d = time.perf_counter()
        preview.set_time(t)
        e = time.perf_counter()
        preview.repaint()
        set_t.append(e - d)
        total_t.append(time.perf_counter() - d)
        paint_t.append(preview.last_paint_seconds)
    preview.close()
    ms = lambda v: (1000 * statistics.median(v), 1000 * pct(v, 95), 1000 * max(v))  # noqa: E731
    return {"pose": ms(pose_t), "paths": ms(paths_t), "paint": ms(paint_t), "total": ms(total_t), "set": ms(set_t),
            "raster": ms(raster_t),
            "updates": preview.update_requests}


def sustained(app, track, seconds: float, load: bool) -> dict:
    from PySide6.QtCore import QElapsedTimer, Qt, QTimer
    from viseme_editor.model.playhead import Playhead
    from viseme_editor.widgets.mouth_preview import MouthPreview

    playhead = Playhead()
    preview = MouthPreview()
    preview.resize(480, 360)
    preview.set_track(track)
    preview.follow(playhead)
    preview.show()
    app.processEvents()
    paints: list[float] = []
    paint_ms: list[float] = []
    orig = preview.paintEvent

    def paint_event(ev):
        orig(ev)
        paints.append(time.perf_counter())
        paint_ms.append(preview.last_paint_seconds * 1000)

    preview.paintEvent = paint_event
    clock = QElapsedTimer()
    timer = QTimer()
    timer.setTimerType(Qt.TimerType.PreciseTimer)
    timer.setInterval(16)
    # the playhead moves as the player's wall clock would: elapsed time, looped over the line
    timer.timeout.connect(lambda: playhead.set_time((clock.nsecsElapsed() * 1e-9) % track.duration))
    ctx = SolverLoad() if load else None
    if ctx:
        ctx.__enter__()
    clock.start()
    timer.start()
    t0 = time.perf_counter()
    try:
        while time.perf_counter() - t0 < seconds:
            app.processEvents()
            time.sleep(0.0005)
    finally:
        timer.stop()
        if ctx:
            ctx.__exit__(None, None, None)
    preview.close()
    iv = np.diff(np.array(paints)) * 1000.0
    return {"fps": len(paints) / seconds, "iv_p50": pct(iv, 50), "iv_p95": pct(iv, 95), "iv_max": float(iv.max()),
            "late": int(np.sum(iv > 25.0)), "paint_p50": pct(paint_ms, 50), "paint_p95": pct(paint_ms, 95),
            "solves": ctx.solves if ctx else 0, "solve_s": statistics.median(ctx.seconds) if ctx and ctx.seconds else 0}


# ----------------------------------------------------------------------------- main


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=60.0, help="drift run length (default 60)")
    ap.add_argument("--frames", type=int, default=600, help="frames for the paint-cost table")
    ap.add_argument("--sustain", type=float, default=10.0, help="seconds of each sustained-rate run")
    ap.add_argument("--no-drift", action="store_true")
    args = ap.parse_args(argv)
    if not args.no_drift and os.environ.get("VISEME_NULL_SINK") != "1":
        script = ROOT / "tests/scripts/with_null_sink.sh"
        return subprocess.call([str(script), sys.executable, __file__, *(argv if argv is not None else sys.argv[1:])])
    os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
    from PySide6.QtWidgets import QApplication

    app = QApplication.instance() or QApplication([])
    import platform

    load = os.getloadavg()
    print(f"# Playback benchmarks\n\nPython {platform.python_version()}, {os.cpu_count()} cores, "
          f"QT_QPA_PLATFORM={os.environ['QT_QPA_PLATFORM']}, load average at start {load[0]:.2f} / {load[1]:.2f} "
          f"(other processes share the cores: the null sink's own clock slows when pulseaudio is starved)\n")
    if not args.no_drift:
        from viseme_editor.services.playback import default_device

        if default_device() is None:
            print("No audio output (the null sink did not start): drift not measured.\n")
        else:
            print(f"## Drift: playhead vs the device clock over {args.seconds:g} s on the null sink\n")
            runs = [("idle", drift_run(app, args.seconds, False)), ("solver thread busy", drift_run(app, args.seconds, True))]
            print("| run | played (s) | playhead - device median (ms) | p99 abs (ms) | max abs (ms) | at the end (ms) "
                  "| device - wall clock at the end (ms) | (ppm) | GUI tick p50 / p99 / max (ms) | solves (median s) |")
            print("|---|---|---|---|---|---|---|---|---|---|")
            for name, r in runs:
                if "error" in r:
                    print(f"| {name} | {r['error']} |||||||||")
                    continue
                print(f"| {name} | {r['played']:.2f} | {r['median_ms']:+.2f} | {r['p99_ms']:.2f} | {r['max_ms']:.2f} | "
                      f"{r['end_ms']:+.2f} | {r['device_vs_wall_ms']:+.1f} | {r['device_vs_wall_ppm']:+.0f} | "
                      f"{r['tick_p50']:.1f} / {r['tick_p99']:.1f} / {r['tick_max']:.1f} | "
                      f"{r['solves']} ({r['solve_s']:.2f}) |")
            print("\nPer 10 s window (idle run): median / max abs of playhead - device (ms)\n")
            print("| window (s) | median (ms) | max abs (ms) |\n|---|---|---|")
            for w0, w1, med, mx in runs[0][1].get("windows", []):
                print(f"| {w0}-{w1} | {med:+.2f} | {mx:.2f} |")
            print()
    track = demo_track(60.0)
    print(f"## Preview paint cost per frame ({args.frames} frames of the demo at 60 fps, offscreen raster)\n")
    print("Columns: the pure pose function; building its QPainterPaths; painting prepared paths into a QImage "
          "(raster only); the widget's set_time (samples the curves, compares, update()); its paintEvent (builds the "
          "pose and paths of a changed pose, then paints); set_time + a synchronous repaint (the whole frame). "
          "p50 / p95 / max in ms.\n")
    print("| size | pose function | QPainterPaths | paint_mouth on a QImage | preview.set_time | paintEvent "
          "| set_time + repaint |")
    print("|---|---|---|---|---|---|---|")
    for size in ((320, 240), (640, 480)):
        r = paint_costs(app, track, args.frames, size)
        f = lambda v: f"{v[0]:.3f} / {v[1]:.3f} / {v[2]:.3f}"  # noqa: E731
        print(f"| {size[0]}x{size[1]} | {f(r['pose'])} | {f(r['paths'])} | {f(r['raster'])} | {f(r['set'])} "
              f"| {f(r['paint'])} | {f(r['total'])} |")
    print(f"\n## Sustained 60 fps: playhead timer at 16 ms, preview 480x360 following, {args.sustain:g} s per run\n")
    print("| run | paints/s | interval p50 / p95 / max (ms) | intervals > 25 ms | paintEvent p50 / p95 (ms) "
          "| solves in the thread (median s) |")
    print("|---|---|---|---|---|---|")
    for name, load in (("idle", False), ("solver thread busy", True)):
        r = sustained(app, track, args.sustain, load)
        print(f"| {name} | {r['fps']:.1f} | {r['iv_p50']:.1f} / {r['iv_p95']:.1f} / {r['iv_max']:.1f} | {r['late']} | "
              f"{r['paint_p50']:.3f} / {r['paint_p95']:.3f} | {r['solves']} ({r['solve_s']:.2f}) |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
