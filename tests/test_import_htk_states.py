"""HTK state-level label files (HVite -f): states and triphones read as one phone each; and the
message for a file whose labels are of no supported phone set."""

from __future__ import annotations

from pathlib import Path

import pytest

from viseme_editor.core.errors import InputError
from viseme_editor.io.alignment import read_alignment, read_htk

# HVite's state alignment in the HTK Book's label structure, start end name [score] {auxname
# [auxscore]}: the state name and its score on every line, the model name and score on a phone's
# first state, then the word on a word's first phone.
STATE_MLF = """#!MLF!#
"*/kit.rec"
0 400000 sil[2] -246.99 sil
400000 800000 sil[3] -200.10
800000 1200000 sil[4] -190.00
1200000 1500000 sil-k+ih[2] -80.50 sil-k+ih -250.10 KIT
1500000 1800000 sil-k+ih[3] -70.20
1800000 2000000 sil-k+ih[4] -60.00
2000000 2600000 k-ih+t[2] -90.00 k-ih+t -240.00
2600000 3000000 k-ih+t[3] -80.00
3000000 3200000 k-ih+t[4] -70.00
3200000 3500000 ih-t+t[2] -50.00 ih-t+t -150.00
3500000 3700000 ih-t+t[3] -50.00
3700000 3900000 ih-t+t[4] -50.00
3900000 4100000 t-t+aa[2] -50.00 t-t+aa -150.00 TOP
4100000 4300000 t-t+aa[3] -50.00
4300000 4500000 t-t+aa[4] -50.00
4500000 5500000 t-aa+p[2] -50.00 t-aa+p -150.00
5500000 5800000 aa-p+sil[2] -50.00 aa-p+sil -150.00
5800000 6000000 aa-p+sil[3] -50.00
6000000 6500000 sil[2] -100.00 sil -300.00
6500000 7000000 sil[3] -100.00
.
"""


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_state_level_mlf_becomes_one_phone_per_model(tmp_path):
    a = read_htk(_write(tmp_path, "kit.mlf", STATE_MLF))
    assert a.label_set == "arpabet"
    # the two t's of "kit top" stay two phones: the second starts where the model name appears
    assert [p.label for p in a.phones] == ["sil", "K", "IH", "T", "T", "AA", "P", "sil"]
    assert [p.start for p in a.phones] == pytest.approx([0.0, 0.12, 0.2, 0.32, 0.39, 0.45, 0.55, 0.6])
    assert a.phones[-1].end == pytest.approx(0.7)
    assert [(w.text, round(w.start, 6), round(w.end, 6)) for w in a.words] == [("KIT", 0.12, 0.39),
                                                                               ("TOP", 0.39, 0.6)]
    assert any("20 HMM states read as 8 phones" in n for n in a.notes)
    assert read_alignment(tmp_path / "kit.mlf") == a


def test_state_level_lab_without_names_splits_where_the_centre_phone_changes(tmp_path):
    lab = "\n".join([
        "0 300000 sil[2]", "300000 600000 sil[3]",
        "600000 900000 m+ay[2]", "900000 1200000 m+ay[3]", "1200000 1500000 m+ay[4]",
        "1500000 2500000 m-ay[2]", "2500000 3000000 m-ay[3]",
        "3000000 3500000 sp[2]",
    ]) + "\n"
    a = read_htk(_write(tmp_path, "my.lab", lab))
    assert [(p.label, round(p.start, 6), round(p.end, 6)) for p in a.phones] == [
        ("sil", 0.0, 0.06), ("M", 0.06, 0.15), ("AY", 0.15, 0.3), ("sil", 0.3, 0.35)]


# ---------------------------------------------------------------- labels of no supported phone set

def _textgrid(phones: list[tuple[float, float, str]]) -> str:
    end = phones[-1][1]
    lines = ['File type = "ooTextFile"', 'Object class = "TextGrid"', "", "xmin = 0", f"xmax = {end}",
             "tiers? <exists>", "size = 1", "item []:", "    item [1]:", '        class = "IntervalTier"',
             '        name = "phones"', "        xmin = 0", f"        xmax = {end}",
             f"        intervals: size = {len(phones)}"]
    for i, (a, b, text) in enumerate(phones, 1):
        lines += [f"        intervals [{i}]:", f"            xmin = {a}", f"            xmax = {b}",
                  f'            text = "{text}"']
    return "\n".join(lines) + "\n"


# "ni hao, xia xue" as a Mandarin MFA pinyin model labels it: initials and finals with tone digits
PINYIN = ["", "n", "i3", "h", "ao3", "", "x", "ia4", "x", "ve3", ""]


def test_a_pinyin_textgrid_is_refused_as_no_supported_phone_set(tmp_path):
    phones = [(round(0.1 * i, 1), round(0.1 * (i + 1), 1), lab) for i, lab in enumerate(PINYIN)]
    path = _write(tmp_path, "mandarin.TextGrid", _textgrid(phones))
    with pytest.raises(InputError) as e:
        read_alignment(path)
    message = str(e.value)
    assert "unknown phone label 'ia4'" in message
    assert ("not a supported phone set (ARPAbet, IPA, X-SAMPA, Rhubarb, Preston Blair, Oculus)"
            in message)
    assert "X-SAMPA phone such as" not in message


def test_one_typo_in_an_arpabet_file_still_names_arpabet(tmp_path):
    phones = [(0.0, 0.1, "sil"), (0.1, 0.2, "M"), (0.2, 0.3, "AY1"), (0.3, 0.4, "N"), (0.4, 0.5, "QX")]
    with pytest.raises(InputError, match=r"unknown phone label 'QX'.*expected an ARPAbet"):
        read_alignment(_write(tmp_path, "typo.TextGrid", _textgrid(phones)))
