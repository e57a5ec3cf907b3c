"""Playback through a real audio path: a PulseAudio null sink (tests/scripts/with_null_sink.sh).

Qt reads the PulseAudio server once per process, so each scenario runs in a child Python process
(this file run as a script) under the server that a session-scoped fixture started with
with_null_sink.sh; when pytest itself runs under with_null_sink.sh (VISEME_NULL_SINK=1) that server
is used. Without pulseaudio the tests skip and say why. Timeouts are generous: each new stream can
stall 0.7-2 s on the null sink before it starts.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import pytest

HERE = Path(__file__).resolve()
ROOT = HERE.parents[1]
SCRIPT = ROOT / "tests/scripts/with_null_sink.sh"
FPS = 30.0


@pytest.fixture(scope="session")
def null_sink_env():
    if os.environ.get("VISEME_NULL_SINK") == "1" and os.environ.get("XDG_RUNTIME_DIR"):
        yield dict(os.environ)
        return
    if shutil.which("pulseaudio") is None or shutil.which("pactl") is None:
        pytest.skip("pulseaudio/pactl are not installed (apt-get install pulseaudio pulseaudio-utils): "
                    "no real audio path to test on this machine")
    proc = subprocess.Popen(
        [str(SCRIPT), sys.executable, "-c",
         "import os, sys; print(os.environ['XDG_RUNTIME_DIR'], flush=True); sys.stdin.read()"],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line: list[str] = []
    reader = threading.Thread(target=lambda: line.append(proc.stdout.readline()), daemon=True)
    reader.start()
    reader.join(20)
    if not line or not line[0].strip():
        proc.kill()
        err = proc.stderr.read() if proc.poll() is not None else ""
        pytest.skip(f"the PulseAudio null sink did not start: {err.strip() or 'no answer within 20 s'}")
    env = dict(os.environ, XDG_RUNTIME_DIR=line[0].strip(), VISEME_NULL_SINK="1")
    env.pop("PULSE_SERVER", None)
    try:
        yield env
    finally:
        proc.stdin.close()
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            proc.kill()


def run_child(env, scenario, timeout=90):
    env = dict(env, QT_QPA_PLATFORM="offscreen")
    done = subprocess.run([sys.executable, str(HERE), scenario], env=env, capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)
    lines = [ln for ln in done.stdout.splitlines() if ln.startswith("{")]
    assert done.returncode == 0 and lines, f"child failed ({done.returncode}):\n{done.stdout}\n{done.stderr}"
    out = json.loads(lines[-1])
    if "skip" in out:
        pytest.skip(out["skip"])
    return out


def test_audio_null_sink_position_advances_in_sync_with_the_preview(null_sink_env):
    out = run_child(null_sink_env, "sync")
    assert out["messages"] == [] and out["clocks"] == ["audio"], out  # the audio clock ran throughout
    assert out["finished"]
    rows = out["rows"]
    assert len(rows) > 30
    times = [r["playhead"] for r in rows]
    assert all(b >= a for a, b in zip(times, times[1:])), "the playhead went backwards"
    assert times[-1] == pytest.approx(out["duration"], abs=1e-6)
    for r in rows:
        # the preview shows the pose of the playhead's time, exactly the trajectory sampled there
        assert r["pose_time"] == r["playhead"] and r["pose_is_trajectory"]
        # and that time is within one frame of what the device reports as played
        if r["device"] is not None:
            assert abs(r["device"] - r["pose_time"]) <= 1.0 / FPS, r
    # the line took about its length to play once the stream started (generous: the clock is the device's)
    assert out["played_seconds"] == pytest.approx(out["duration"] - out["first_time"], abs=0.25)


def test_audio_null_sink_pause_seek_loop(null_sink_env):
    out = run_child(null_sink_env, "transport")
    assert out["messages"] == [] and out["clocks"] == ["audio"], out
    loop = out["loop"]
    assert min(loop) >= 0.5 - 1e-9 and max(loop) <= 1.0 + 1e-9
    assert out["wraps"] >= 2                            # 2.5 s of a 0.5 s loop
    assert out["paused_drift"] == 0.0                   # the playhead stands still while paused
    assert out["device_paused_drift"] < 0.03            # and so does the device (suspended)
    assert out["resumed_advance"] > 0.1
    after = out["after_seek"]
    assert after[0] == pytest.approx(1.3, abs=1e-6)    # the playhead jumps to the new time at once
    assert all(t >= 1.3 - 1e-9 for t in after)           # holds there until the audio arrives, never earlier
    assert all(b >= a for a, b in zip(after, after[1:]))
    assert after[-1] > 1.4
    assert out["after_stop"] == pytest.approx(0.5)


def test_audio_null_sink_half_speed_runs_on_the_audio_clock(null_sink_env):
    out = run_child(null_sink_env, "half_speed")
    assert out["messages"] == [] and out["clocks"] == ["audio"], out  # the device's clock, not the wall's
    assert out["rate"] == pytest.approx(0.5, abs=0.08), out  # clip seconds per real second
    assert out["stream_frames"] == pytest.approx(2 * out["clip_frames"], abs=2)  # the clip stretched


def test_audio_null_sink_scrub_grains_play(null_sink_env):
    out = run_child(null_sink_env, "scrub")
    assert out["grains"] >= 20
    assert out["grain_stream_ok"], out
    assert out["grain_processed_ms"] > 0


# ----------------------------------------------------------------------------- the child side


def _child(scenario: str) -> dict:
    import time

    import numpy as np
    from PySide6.QtCore import QTimer
    from PySide6.QtMultimedia import QtAudio
    from PySide6.QtWidgets import QApplication

    app = QApplication.instance() or QApplication([])
    import solver
    from viseme_editor.io.alignment import read_csv
    from viseme_editor.io.audio import load_audio
    from viseme_editor.mouth import MouthTrack
    from viseme_editor.services.playback import Player, default_device
    from viseme_editor.visemes import BuildSettings, build_problem, load_viseme_set
    from viseme_editor.widgets.mouth_preview import MouthPreview

    try:
        from viseme_editor.model.playhead import Playhead
    except ImportError:
        sys.path.insert(0, str(HERE.parent))
        from test_playback_wallclock import Playhead

    if default_device() is None:
        return {"skip": "Qt sees no audio output even with the null sink running"}
    audio = load_audio(ROOT / "resources/demo/demo.wav")
    alignment = read_csv(ROOT / "resources/demo/demo_alignment.csv")
    track = MouthTrack.from_result(solver.solve(build_problem(alignment, load_viseme_set(), BuildSettings(fps=FPS))),
                                   alignment.phones)
    playhead = Playhead()
    if hasattr(playhead, "set_duration"):
        playhead.set_duration(audio.duration)
    player = Player(playhead)
    player.set_audio(audio)
    preview = MouthPreview()
    preview.set_track(track)
    preview.follow(playhead)
    messages, clocks = [], []
    player.status_message.connect(messages.append)
    player.clock_changed.connect(clocks.append)

    def spin(seconds, until=None):
        end = time.perf_counter() + seconds
        while time.perf_counter() < end:
            app.processEvents()
            if until is not None and until():
                return True
            time.sleep(0.002)
        return until is None

    out: dict = {"messages": messages, "clocks": clocks, "duration": audio.duration}
    if scenario == "sync":
        rows, finished = [], []
        player.finished.connect(lambda: finished.append(time.perf_counter()))

        def record(_t):
            t = float(playhead.time)
            rows.append({"playhead": t, "pose_time": preview.pose_time, "device": player.device_position(),
                         "pose_is_trajectory": preview.pose == track.pose_at(t), "wall": time.perf_counter()})

        playhead.time_changed.connect(record)
        player.play()
        spin(20, lambda: bool(finished))
        moving = [r for r in rows if r["playhead"] > 0]
        out.update(rows=rows, finished=bool(finished), first_time=moving[0]["playhead"] if moving else 0.0,
                   played_seconds=(finished[0] - moving[0]["wall"]) if finished and moving else 0.0)
    elif scenario == "transport":
        loop = []
        player.play_range(0.5, 1.0, loop=True)
        spin(10, lambda: playhead.time > 0.52)
        playhead.time_changed.connect(loop.append)
        spin(2.5)
        playhead.time_changed.disconnect(loop.append)
        out["loop"] = loop
        out["wraps"] = sum(1 for a, b in zip(loop, loop[1:]) if b < a)
        player.pause()
        p0, d0 = playhead.time, player._sink.processedUSecs() * 1e-6
        spin(0.5)
        out["paused_drift"] = playhead.time - p0
        out["device_paused_drift"] = player._sink.processedUSecs() * 1e-6 - d0
        player.resume()
        spin(5, lambda: playhead.time > p0 + 0.1)
        out["resumed_advance"] = playhead.time - p0
        after = []
        playhead.time_changed.connect(after.append)
        player.seek(1.3)
        spin(5, lambda: playhead.time > 1.45)
        playhead.time_changed.disconnect(after.append)
        out["after_seek"] = after
        player.stop()
        out["after_stop"] = playhead.time
    elif scenario == "half_speed":
        player.set_speed(0.5)
        rows = []
        playhead.time_changed.connect(lambda t: rows.append((float(t), time.perf_counter())))
        player.play()
        spin(10, lambda: playhead.time > 0.05)  # the stream started (the null sink stalls at first)
        spin(1.5)
        moving = [r for r in rows if r[0] > 0.05]
        out["rate"] = (moving[-1][0] - moving[0][0]) / (moving[-1][1] - moving[0][1]) if len(moving) > 1 else 0.0
        out["device_rate"] = player.device_format.sample_rate if player.device_format else 0
        out["stream_frames"] = int(player._output.play_pcm().shape[0]) if player.device_format else 0
        out["clip_frames"] = int(player._output.pcm.shape[0]) if player.device_format else 0
    elif scenario == "scrub":
        player.begin_scrub()
        for t in np.arange(0.3, 1.3, 0.04):
            playhead.set_time(float(t))
            spin(0.03)
        spin(2.5)
        sink = player._grain_sink
        out["grains"] = player.grains
        out["grain_stream_ok"] = bool(sink is not None and sink.error() == QtAudio.Error.NoError
                                      and sink.state() in (QtAudio.State.ActiveState, QtAudio.State.IdleState))
        out["grain_processed_ms"] = sink.processedUSecs() / 1000 if sink is not None else 0
        player.end_scrub()
    player.stop()
    return out


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    print(json.dumps(_child(sys.argv[1])), flush=True)
