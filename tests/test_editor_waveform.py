"""The waveform's min/max pyramid (pure numpy) and its item."""

from __future__ import annotations

import numpy as np

from qt_conftest import *  # noqa: F401,F403 - fixtures
from viseme_editor.widgets.waveform import BASE_BLOCK, MinMaxPyramid


def test_pyramid_levels_hold_block_extremes():
    rng = np.random.default_rng(3)
    x = rng.standard_normal(100_003).astype(np.float32)
    pyr = MinMaxPyramid(x, 48000)
    block, lo, hi = pyr.levels[0]
    assert block == BASE_BLOCK
    m = len(x) // BASE_BLOCK * BASE_BLOCK
    assert np.array_equal(lo[:m // BASE_BLOCK], x[:m].reshape(-1, BASE_BLOCK).min(axis=1))
    assert np.array_equal(hi[:m // BASE_BLOCK], x[:m].reshape(-1, BASE_BLOCK).max(axis=1))
    assert lo[-1] == x[m:].min() and hi[-1] == x[m:].max()
    for b, l_, h_ in pyr.levels:
        assert l_.min() == x.min() and h_.max() == x.max()


def test_envelope_is_clipped_to_the_view_and_bounded_by_columns():
    rate = 48000
    x = np.zeros(rate * 60, np.float32)
    x[rate * 30] = 0.9  # one spike at 30 s
    pyr = MinMaxPyramid(x, rate)
    t, lo, hi, line = pyr.envelope(29.0, 31.0, 800)
    assert not line and len(t) <= 1600
    assert t.min() >= 28.9 and t.max() <= 31.1
    assert hi.max() == np.float32(0.9)  # the spike survives downsampling
    t, lo, hi, line = pyr.envelope(0.0, 10.0, 800)
    assert hi.max() == 0.0
    t, lo, hi, line = pyr.envelope(30.0, 30.001, 800)  # zoomed in: raw samples
    assert line and len(t) <= 50


def test_spectrogram_row_toggles(qtbot, qapp, isolated_settings, tmp_path):
    from viseme_editor.app import Editor
    from qt_conftest import RecordingPrompter

    ed = Editor(prompter=RecordingPrompter(), recovery_dir=str(tmp_path), show=False)
    qtbot.addWidget(ed.window)
    try:
        with qtbot.waitSignal(ed.runner.applied, timeout=15000):
            ed.open(None)
        tl = ed.window.timeline
        tl.set_spectrogram(True)
        assert tl.spec_plot in tl._rows and tl.spec_image.image is not None
        tl.set_spectrogram(False)
        assert tl.spec_plot not in tl._rows
    finally:
        ed.close()
