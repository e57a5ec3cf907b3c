"""keys-json is sparse: about one key per phone per parameter or fewer, within the tolerance."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from viseme_editor import pipeline
from viseme_editor.io.export import ExportData, render
from viseme_editor.io.export.keys_json import fit_curve, hermite

SRC = Path(__file__).parent / "data" / "alignments" / "mfa_my_name_is_not_baldy.TextGrid"


@pytest.fixture(scope="module")
def data():
    return ExportData.from_pipeline(pipeline.run(SRC))


def test_at_most_one_key_per_phone_per_parameter(data):
    doc = json.loads(render(data, "keys-json"))
    phones = len(data.phones)
    counts = {name: len(keys) for name, keys in doc["parameters"].items()}
    assert all(c <= phones for c in counts.values()), (phones, counts)
    assert sum(counts.values()) <= 0.7 * phones * len(counts), counts


def test_the_slopes_on_either_side_are_the_handles(data):
    doc = json.loads(render(data, "keys-json", tolerance=0.005))
    for keys in doc["parameters"].values():
        for k in keys:
            third = (k["handle_right"][0] - k["frame"])
            assert k["handle_right"][1] == pytest.approx(k["value"] + k["slope"] / data.fps * third)
            third = (k["frame"] - k["handle_left"][0])
            assert k["handle_left"][1] == pytest.approx(k["value"] - k["slope_left"] / data.fps * third)


def test_a_flat_curve_is_two_keys_and_a_ramp_too():
    frames, _ = fit_curve(np.full(500, 0.3), 0.001)
    assert frames == [0, 499]
    frames, slopes = fit_curve(np.linspace(0, 1, 300), 0.001)
    assert frames == [0, 299] and slopes[0][1] == pytest.approx(1 / 299)


def test_a_smooth_bump_needs_few_keys_and_stays_within_the_tolerance():
    t = np.arange(200)
    y = np.exp(-((t - 100) / 25.0) ** 2)
    frames, slopes = fit_curve(y, 0.002)
    assert len(frames) <= 8
    rebuilt = np.empty_like(y)
    for (a, (_, ma)), (b, (mb, _)) in zip(zip(frames, slopes), zip(frames[1:], slopes[1:])):
        s = np.arange(0, b - a + 1) / (b - a)
        rebuilt[a:b + 1] = hermite(y[a], y[b], ma, mb, b - a, s)
    assert np.abs(rebuilt - y).max() <= 0.002 + 1e-12
