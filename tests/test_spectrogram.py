"""The spectrogram row: columns drawn centred on their analysis windows, and a zoomed-in view
recomputed at full resolution (the whole-file overview is coarse for long files)."""

from __future__ import annotations

import numpy as np
import pytest
import soundfile as sf

from qt_conftest import *  # noqa: F401,F403 - fixtures
from viseme_editor.widgets import spectrogram as spec_mod

TONE_HZ = 1500.0


def tone_bursts(rate: int, seconds: float, onsets: list[float], length: float = 0.3) -> np.ndarray:
    """Silence with a 1.5 kHz tone burst starting (sharply) at each onset."""
    t = np.arange(int(rate * seconds)) / rate
    x = np.zeros_like(t)
    for on in onsets:
        x[(t >= on) & (t < on + length)] = 0.5
    return (x * np.sin(2 * np.pi * TONE_HZ * t)).astype(np.float32)


@pytest.fixture
def timeline(qtbot, qapp):
    from viseme_editor.model.document import Document
    from viseme_editor.model.playhead import Playhead
    from viseme_editor.model.selection import Selection
    from viseme_editor.model.solution import Solution
    from viseme_editor.widgets.timeline import TimelineWidget

    doc = Document()
    tl = TimelineWidget(doc, Selection(doc), Solution(), Playhead())
    qtbot.addWidget(tl)
    tl.resize(1200, 500)
    tl.show()
    qtbot.waitExposed(tl)
    return tl


def open_wav(tl, tmp_path, x: np.ndarray, rate: int) -> None:
    """Write a WAV and load it as the app does (load_audio, then Document.load)."""
    from viseme_editor.io.audio import load_audio

    path = tmp_path / "take.wav"
    sf.write(path, x, rate, subtype="PCM_16")
    tl._doc.load(tl._doc.state, audio=load_audio(path), audio_path=str(path))


def drawn_image(tl, t: float):
    """The topmost visible spectrogram image drawn at time t (the detail is stacked over the overview)."""
    import pyqtgraph as pg

    items = [i for i in tl.spec_plot.vb.addedItems if isinstance(i, pg.ImageItem)
             and i.isVisible() and i.image is not None]
    hits = [i for i in items if i.mapRectToView(i.boundingRect()).left() <= t
            <= i.mapRectToView(i.boundingRect()).right()]
    return max(hits, key=lambda i: (i.zValue(), items.index(i)))


def drawn_columns(item) -> tuple[np.ndarray, np.ndarray]:
    """(left, right) edges in seconds on the shared axis of every column of an ImageItem, as drawn."""
    from PySide6.QtCore import QPointF

    n = item.image.shape[0]
    left = np.array([item.mapToView(QPointF(i, 0)).x() for i in range(n)])
    right = np.array([item.mapToView(QPointF(i + 1, 0)).x() for i in range(n)])
    return left, right


def drawn_onset(item, after: float = -np.inf) -> float:
    """Where the drawn columns first reach half the burst's amplitude (-6 dB), interpolated between
    the centres of the two columns around it: a Hann window centred on the onset holds half the burst,
    so this is the onset as the spectrogram shows it (a threshold on whole columns is off by up to a hop)."""
    left, right = drawn_columns(item)
    centre = 0.5 * (left + right)
    level = item.image.max(axis=1)
    level = level - level.max()
    i = int(np.argmax((level >= -6.0) & (left >= after)))
    w = (-6.0 - level[i - 1]) / (level[i] - level[i - 1])
    return float(centre[i - 1] + w * (centre[i] - centre[i - 1]))


@pytest.mark.parametrize("rate,onset", [(22050, 0.25), (22050, 1.6), (48000, 0.25)])
def test_columns_are_drawn_centred_on_their_windows(qtbot, timeline, tmp_path, rate, onset):
    open_wav(timeline, tmp_path, tone_bursts(rate, 2.0, [onset]), rate)
    timeline.set_spectrogram(True)
    timeline.wave_plot.setXRange(0.0, 2.0, padding=0)
    hop = spec_mod.base_hop(rate) / rate
    item = drawn_image(timeline, onset)
    assert abs(drawn_onset(item) - onset) < hop / 2  # it was 12-13 ms early at 0.25 s, late at 1.6 s


def test_overview_grid_and_band():
    rate = 16000
    x = np.sin(2 * np.pi * 1000 * np.arange(rate * 120) / rate).astype(np.float32)  # two minutes
    s = spec_mod.overview(x, rate, max_columns=2000)
    assert s.columns <= 2000 and abs(s.t0) <= s.column_width and abs(s.t1 - 120) <= s.column_width
    assert np.allclose(s.centres, np.arange(s.columns) * s.hop / rate)
    peak = float(np.median(s.db.argmax(axis=1))) * s.df
    assert abs(peak - 1000) < s.df and (s.db.shape[1] - 1) * s.df >= 8000 - s.df


def test_detail_columns_lie_on_the_overview_grid_and_agree():
    rate = 22050
    x = tone_bursts(rate, 20.0, [10.3])
    hop = spec_mod.base_hop(rate)
    full = spec_mod.compute(x, rate, hop)
    part = spec_mod.compute(x, rate, hop, 10.0, 11.0)
    assert part.centres[0] <= 10.0 and part.centres[-1] >= 11.0 and part.columns < full.columns // 10
    assert np.array_equal(part.db, full.db[part.first:part.first + part.columns])  # same windows, same values


LONG_SECONDS = 300.0  # five minutes: the overview's columns are 50 ms wide at 22 kHz
LONG_ONSET = 150.3


@pytest.fixture
def long_take(timeline, tmp_path):
    rate = 22050
    open_wav(timeline, tmp_path, tone_bursts(rate, LONG_SECONDS, [30.0, LONG_ONSET, 270.0]), rate)
    timeline.set_spectrogram(True)
    return timeline


def test_zoomed_in_view_is_recomputed_at_full_resolution(qtbot, long_take):
    tl = long_take
    tl.wave_plot.vb.setXRange(149.5, 151.0, padding=0)  # 1.5 s
    qtbot.waitUntil(lambda: drawn_image(tl, 150.0) is not tl.spec_image, timeout=5000)
    item = drawn_image(tl, 150.0)
    left, right = drawn_columns(item)
    assert (right - left).max() < 0.015  # the overview's were 50 ms (0.1 s for ten minutes)
    assert left[0] <= 149.5 and right[-1] >= 151.0  # the whole view, not a part of it
    hop = spec_mod.base_hop(22050) / 22050
    assert abs(drawn_onset(item, after=149.5) - LONG_ONSET) < hop / 2


def test_zoomed_out_view_uses_the_bounded_overview(qtbot, long_take):
    tl = long_take
    tl.wave_plot.vb.setXRange(149.5, 151.0, padding=0)
    qtbot.waitUntil(lambda: tl.spec_detail.isVisible(), timeout=5000)
    tl.wave_plot.vb.setXRange(0.0, LONG_SECONDS, padding=0)
    qtbot.waitUntil(lambda: not tl.spec_detail.isVisible(), timeout=5000)
    item = drawn_image(tl, 100.0)
    assert item is tl.spec_image and item.image.shape[0] <= 6000
    left, right = drawn_columns(item)
    assert left[0] <= 0.0 and right[-1] >= LONG_SECONDS - (right[-1] - left[-1])


def test_a_zoom_gesture_recomputes_once_when_it_rests(qtbot, long_take, monkeypatch):
    calls = []
    real = spec_mod.compute
    monkeypatch.setattr(spec_mod, "compute", lambda *a, **k: calls.append(a[3:5]) or real(*a, **k))
    vb = long_take.wave_plot.vb
    for span in (40.0, 20.0, 10.0, 5.0, 1.5):  # the frames of one wheel zoom
        vb.setXRange(150.0 - span / 2, 150.0 + span / 2, padding=0)
    assert calls == []  # nothing while the range is still moving
    qtbot.waitUntil(lambda: long_take.spec_detail.isVisible(), timeout=5000)
    assert len(calls) == 1 and calls[0][0] < 149.25 and calls[0][1] > 150.75
    vb.setXRange(149.3, 150.8, padding=0)  # a small pan stays inside the computed margin
    qtbot.waitUntil(lambda: not long_take._spec_timer.isActive(), timeout=5000)
    assert len(calls) == 1


def test_off_costs_nothing(qtbot, timeline, tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(spec_mod, "compute", lambda *a, **k: calls.append(1))
    open_wav(timeline, tmp_path, tone_bursts(22050, 60.0, [1.0]), 22050)
    timeline.wave_plot.vb.setXRange(10.0, 11.5, padding=0)
    assert not timeline._spec_timer.isActive() and calls == [] and timeline.spec_image.image is None
