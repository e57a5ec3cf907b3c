"""The mouth drawings exported from solved curves keep every closure, never close an open mouth and
show every /f v/ as FV: 24 espeak-ng utterances, both drawing sets, hold 1 and 2, ones and twos."""

from __future__ import annotations

import numpy as np
import pytest

from shape_utterances import CLOSED, SENTENCES, check, solve, utterance
from viseme_editor.io.export import nearest_shapes, render
from viseme_editor.mouth.shapes import AJAR
from viseme_editor.phonetics import espeak

pytestmark = pytest.mark.skipif(not espeak.espeak_available(), reason="espeak-ng library not installed")
CONFIGS = [(s, h, t) for s in ("preston_blair", "rhubarb") for h in (1, 2) for t in (False, True)]


@pytest.fixture(scope="module", params=[24.0, 30.0], ids=["24fps", "30fps"])
def solved(request):
    return [solve(utterance(text), request.param) for text in SENTENCES]


def test_the_utterances_have_what_they_are_for(solved):
    assert len(solved) >= 20
    c = check(solved[0], "preston_blair", 1, False)
    totals = [check(d, "preston_blair", 1, False) for d in solved]
    assert sum(t.closure_frames for t in totals) > 100 and sum(t.fv_phones for t in totals) > 50
    assert c.bilabials >= 4  # maybe, blue, boat, move


@pytest.mark.parametrize("shapes, hold, twos", CONFIGS)
def test_closures_are_kept_open_mouths_stay_open_and_fv_shows(solved, shapes, hold, twos):
    for data in solved:
        c = check(data, shapes, hold, twos)
        where = f"{data.source} ({shapes}, hold {hold}, {'twos' if twos else 'ones'})"
        assert c.closure_drawn == c.closure_frames, where
        assert c.closed_drawn == c.closed_frames, where
        assert c.open_closed == 0, where
        assert c.fv_drawn == c.fv_phones, where
        # stronger than "not above half open": a closed drawing only where the lips are barely apart
        drawn = [cue.shape for cue in nearest_shapes(data, shapes, min_hold=hold, on_twos=twos)
                 for _ in range(cue.frames)]
        closed = np.isin(drawn, CLOSED[shapes])
        assert (data.curve("lip_aperture")[closed] <= AJAR).all(), where


def test_the_review_case_moho_dat_on_move_blue_boat(solved):
    data = solved[0]  # "Maybe the blue boat will move five feet."
    aperture = data.curve("lip_aperture")
    for hold in (1, 2):
        lines = render(data, "moho-dat", shapes="preston_blair", min_hold=hold).splitlines()[1:]
        starts = [int(line.split()[0]) - 1 for line in lines] + [data.n_frames]
        drawn = [s.split()[1] for s, a, b in zip(lines, starts, starts[1:]) for _ in range(b - a)]
        for k in np.flatnonzero(aperture <= 0.0005):
            if data.phones and any(p.start <= k / data.fps < p.end and p.text != "sil" for p in data.phones):
                assert drawn[k] == "MBP", (hold, k)
        assert all(drawn[k] not in ("MBP", "rest") for k in np.flatnonzero(aperture > AJAR)), hold
