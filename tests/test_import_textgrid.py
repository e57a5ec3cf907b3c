"""Praat TextGrid import: long and short formats, encodings, MFA tiers, and bad input."""

from __future__ import annotations

from pathlib import Path

import pytest

from alignment_support import expect_input_error
from viseme_editor.core.errors import InputError
from viseme_editor.io.alignment import read_alignment, read_textgrid

DATA = Path(__file__).parent / "data" / "alignments"

# "my name is not baldy" as in the MFA-style sample files (times in seconds).
EXPECTED = [
    ("sil", 0.0, 0.24, ""), ("M", 0.24, 0.31, "my"), ("AY1", 0.31, 0.45, "my"),
    ("N", 0.45, 0.52, "name"), ("EY1", 0.52, 0.66, "name"), ("M", 0.66, 0.74, "name"),
    ("IH1", 0.74, 0.80, "is"), ("Z", 0.80, 0.88, "is"), ("sil", 0.88, 0.95, ""),
    ("N", 0.95, 1.01, "not"), ("AA1", 1.01, 1.14, "not"), ("T", 1.14, 1.21, "not"),
    ("B", 1.21, 1.28, "baldy"), ("AO1", 1.28, 1.40, "baldy"), ("L", 1.40, 1.47, "baldy"),
    ("D", 1.47, 1.52, "baldy"), ("IY0", 1.52, 1.66, "baldy"), ("sil", 1.66, 1.86, ""),
]
WORDS = [("my", 0.24, 0.45), ("name", 0.45, 0.74), ("is", 0.74, 0.88), ("not", 0.95, 1.21), ("baldy", 1.21, 1.66)]


def _phones(a):
    return [(p.label, round(p.start, 6), round(p.end, 6), p.word) for p in a.phones]


def _write(tmp_path: Path, name: str, content: str | bytes) -> Path:
    path = tmp_path / name
    if isinstance(content, str):
        path.write_text(content, encoding="utf-8")
    else:
        path.write_bytes(content)
    return path


def _grid(phone_items: list[tuple[float, float, str]], name: str = "phones", extra_tiers: str = "",
          n_tiers: int = 1) -> str:
    xmax = max(b for _, b, _ in phone_items) if phone_items else 1
    lines = ['File type = "ooTextFile"', 'Object class = "TextGrid"', "", "xmin = 0", f"xmax = {xmax}",
             "tiers? <exists>", f"size = {n_tiers}", "item []:", "    item [1]:", '        class = "IntervalTier"',
             f'        name = "{name}"', "        xmin = 0", f"        xmax = {xmax}",
             f"        intervals: size = {len(phone_items)}"]
    for i, (a, b, t) in enumerate(phone_items, 1):
        lines += [f"        intervals [{i}]:", f"            xmin = {a}", f"            xmax = {b}",
                  f'            text = "{t}"']
    return "\n".join(lines) + "\n" + extra_tiers


@pytest.mark.parametrize("name", [
    "mfa_my_name_is_not_baldy.TextGrid",        # long format, UTF-8, as MFA 2.x writes it
    "short_my_name_is_not_baldy.TextGrid",      # short format
    "utf8bom_my_name_is_not_baldy.TextGrid",    # UTF-8 with BOM
    "utf16le_my_name_is_not_baldy.TextGrid",    # UTF-16 LE with BOM, CRLF, plus a TextTier
    "utf16be_short.TextGrid",                   # UTF-16 BE with BOM, short format
])
def test_sample_textgrids_give_the_mfa_phones_and_words(name):
    a = read_textgrid(DATA / name)
    assert a.label_set == "arpabet"
    assert _phones(a) == [(lab, pytest.approx(s), pytest.approx(e), w) for lab, s, e, w in EXPECTED]
    assert [(w.text, w.start, w.end) for w in a.words] == [(t, pytest.approx(s), pytest.approx(e)) for t, s, e in WORDS]
    assert a.source == str(DATA / name)
    assert read_alignment(DATA / name) == a


def test_text_tier_is_skipped_with_a_note():
    a = read_textgrid(DATA / "utf16le_my_name_is_not_baldy.TextGrid")
    assert any("events" in n and "TextTier" in n for n in a.notes)


def test_stress_digits_are_kept():
    a = read_textgrid(DATA / "mfa_my_name_is_not_baldy.TextGrid")
    assert {"AY1", "EY1", "IH1", "AA1", "AO1", "IY0"} <= {p.label for p in a.phones}


def test_mfa_speaker_tiers_pick_the_first_speakers_phones_and_words():
    a = read_textgrid(DATA / "mfa_two_speakers.TextGrid")
    # baldy was out of the dictionary: MFA wrote <unk> / spn, spn is speech: a neutral vowel
    assert ("AH0", 1.21, 1.66, "<unk>") in _phones(a)
    assert [w.text for w in a.words] == ["my", "name", "is", "not", "<unk>"]
    assert any("anna - phones" in n and "ben - phones" in n for n in a.notes)


def test_mfa_silence_labels_and_empty_intervals_become_sil_and_spn_a_neutral_vowel(tmp_path):
    path = _write(tmp_path, "sil.TextGrid", _grid([(0, 0.1, ""), (0.1, 0.2, "sil"), (0.2, 0.3, "M"),
                                                   (0.3, 0.4, "spn"), (0.4, 0.5, "sp")]))
    assert [p.label for p in read_textgrid(path).phones] == ["sil", "sil", "M", "AH0", "sil"]


def test_a_single_unnamed_tier_is_read_as_phones(tmp_path):
    path = _write(tmp_path, "one.TextGrid", _grid([(0, 0.1, "M"), (0.1, 0.3, "AY1")], name="Tier 1"))
    a = read_textgrid(path)
    assert [p.label for p in a.phones] == ["M", "AY1"] and a.words == ()


def test_quotes_inside_labels_are_unescaped(tmp_path):
    extra = ('    item [2]:\n        class = "IntervalTier"\n        name = "words"\n        xmin = 0\n'
             '        xmax = 0.3\n        intervals: size = 1\n        intervals [1]:\n            xmin = 0\n'
             '            xmax = 0.3\n            text = "say ""my"""\n')
    path = _write(tmp_path, "q.TextGrid", _grid([(0, 0.1, "M"), (0.1, 0.3, "AY1")], extra_tiers=extra, n_tiers=2))
    a = read_textgrid(path)
    assert a.words[0].text == 'say "my"' and a.phones[0].word == 'say "my"'


def test_several_tiers_without_a_phones_tier_is_an_error(tmp_path):
    extra = ('    item [2]:\n        class = "IntervalTier"\n        name = "other"\n        xmin = 0\n'
             '        xmax = 0.3\n        intervals: size = 1\n        intervals [1]:\n            xmin = 0\n'
             '            xmax = 0.3\n            text = ""\n')
    path = _write(tmp_path, "two.TextGrid", _grid([(0, 0.3, "M")], name="mine", extra_tiers=extra, n_tiers=2))
    with pytest.raises(InputError) as e:
        read_textgrid(path)
    assert str(path) in str(e.value) and "which tier" in str(e.value) and "'mine'" in str(e.value)


def _assert_error(path: Path, *words: str, line: int | None = None) -> InputError:
    return expect_input_error(read_textgrid, path, *words, line=line)


def test_missing_file(tmp_path):
    _assert_error(tmp_path / "nope.TextGrid", "not found")


def test_empty_file(tmp_path):
    _assert_error(_write(tmp_path, "e.TextGrid", ""), "empty")
    _assert_error(_write(tmp_path, "w.TextGrid", "  \n\n\t "), "empty")


def test_binary_garbage(tmp_path):
    _assert_error(_write(tmp_path, "b.TextGrid", bytes(range(256)) * 4), "binary")


def test_wrong_encoding_latin1(tmp_path):
    text = _grid([(0, 0.3, "M")]).replace('name = "phones"', 'name = "phones"').encode("utf-8")
    latin = text.replace(b'"M"', b'"M"') + b'! caf\xe9\n'
    a = read_textgrid(_write(tmp_path, "l.TextGrid", latin))  # not UTF-8: read as cp1252, with a note
    assert [p.label for p in a.phones] == ["M"] and any("Windows-1252" in n for n in a.notes)


def test_utf16_without_bom_is_refused(tmp_path):
    _assert_error(_write(tmp_path, "u.TextGrid", _grid([(0, 0.3, "M")]).encode("utf-16-le")), "NUL")


def test_truncated_file(tmp_path):
    text = (DATA / "mfa_my_name_is_not_baldy.TextGrid").read_text()
    _assert_error(_write(tmp_path, "t.TextGrid", text[: len(text) // 2]), "ends early", "truncated")


def test_truncated_inside_a_string(tmp_path):
    text = (DATA / "mfa_my_name_is_not_baldy.TextGrid").read_text()
    cut = text.index('text = "name"') + len('text = "na')
    _assert_error(_write(tmp_path, "s.TextGrid", text[:cut]), "never closed")


def test_not_a_textgrid(tmp_path):
    _assert_error(_write(tmp_path, "n.TextGrid", 'File type = "ooTextFile"\nObject class = "Pitch 1"\n'), "Pitch")


def test_binary_praat_file(tmp_path):
    _assert_error(_write(tmp_path, "bin.TextGrid", "ooBinaryFile TextGrid"), "binary TextGrid", "truncated")


def test_negative_time(tmp_path):
    _assert_error(_write(tmp_path, "neg.TextGrid", _grid([(-0.5, 0.1, "M"), (0.1, 0.3, "AY1")])),
                  "negative", "interval 1", line=16)


def test_end_before_start(tmp_path):
    _assert_error(_write(tmp_path, "rev.TextGrid", _grid([(0, 0.1, "M"), (0.3, 0.2, "AY1")])),
                  "ends before it starts", "interval 2")


def test_overlap_is_an_error_naming_the_interval(tmp_path):
    _assert_error(_write(tmp_path, "ov.TextGrid", _grid([(0, 0.2, "M"), (0.1, 0.3, "AY1")])),
                  "overlaps", "interval 2", "100 ms")


def test_rounding_overlap_under_1ms_is_clipped(tmp_path):
    a = read_textgrid(_write(tmp_path, "r.TextGrid", _grid([(0, 0.2004, "M"), (0.2, 0.3, "AY1")])))
    assert a.phones[0].end == pytest.approx(0.2) and a.phones[1].start == pytest.approx(0.2)
    assert any("clipped" in n for n in a.notes)


def test_unknown_label(tmp_path):
    _assert_error(_write(tmp_path, "ipa.TextGrid", _grid([(0, 0.1, "m"), (0.1, 0.3, "aj"), (0.3, 0.4, "x7")])),
                  "unknown phone label 'x7'", "IPA phone")
    _assert_error(_write(tmp_path, "arpa.TextGrid", _grid([(0, 0.1, "M"), (0.1, 0.3, "AY1"), (0.3, 0.4, "QX")])),
                  "unknown phone label 'QX'", "ARPAbet")


def test_stress_digit_on_a_consonant_is_unknown(tmp_path):
    _assert_error(_write(tmp_path, "m1.TextGrid", _grid([(0, 0.1, "M1"), (0.1, 0.3, "AY1")])), "'M1'")


def test_absurd_size_count(tmp_path):
    text = _grid([(0, 0.1, "M")]).replace("intervals: size = 1", "intervals: size = 99999999999")
    _assert_error(_write(tmp_path, "big.TextGrid", text), "not a sensible size")


def test_absurd_time(tmp_path):
    _assert_error(_write(tmp_path, "far.TextGrid", _grid([(0, 1e9, "M")])), "24 hours")


def test_huge_file_is_refused_before_reading(tmp_path, monkeypatch):
    from viseme_editor.io.alignment import _common

    monkeypatch.setattr(_common, "MAX_BYTES", 100)
    _assert_error(_write(tmp_path, "huge.TextGrid", _grid([(0, 0.1, "M")] * 3)), "larger than")


def test_no_interval_tier(tmp_path):
    text = ('File type = "ooTextFile"\nObject class = "TextGrid"\n\nxmin = 0\nxmax = 1\ntiers? <exists>\nsize = 1\n'
            'item []:\n    item [1]:\n        class = "TextTier"\n        name = "pts"\n        xmin = 0\n'
            '        xmax = 1\n        points: size = 1\n        points [1]:\n            number = 0.5\n'
            '            mark = "x"\n')
    _assert_error(_write(tmp_path, "pts.TextGrid", text), "no interval tier")


def test_a_folder_is_not_a_file(tmp_path):
    _assert_error(tmp_path, "folder")


def _multi(tiers: list[tuple[str, list[tuple[float, float, str]]]]) -> str:
    lines = ['File type = "ooTextFile"', 'Object class = "TextGrid"', "", "xmin = 0", "xmax = 1",
             "tiers? <exists>", f"size = {len(tiers)}", "item []:"]
    for k, (name, items) in enumerate(tiers, 1):
        lines += [f"    item [{k}]:", '        class = "IntervalTier"', f'        name = "{name}"', "        xmin = 0",
                  "        xmax = 1", f"        intervals: size = {len(items)}"]
        for i, (a, b, t) in enumerate(items, 1):
            lines += [f"        intervals [{i}]:", f"            xmin = {a}", f"            xmax = {b}",
                      f'            text = "{t}"']
    return "\n".join(lines) + "\n"


def test_the_speaker_tier_with_speech_wins_over_an_empty_one(tmp_path):
    text = _multi([("ben - words", [(0, 1, "")]), ("ben - phones", [(0, 1, "")]),
                   ("anna - words", [(0, 0.2, ""), (0.2, 1, "hi")]),
                   ("anna - phones", [(0, 0.2, ""), (0.2, 0.5, "HH"), (0.5, 1, "AY1")])])
    a = read_textgrid(_write(tmp_path, "swap.TextGrid", text))
    assert [(p.label, p.word) for p in a.phones] == [("sil", ""), ("HH", "hi"), ("AY1", "hi")]
    assert [w.text for w in a.words] == ["hi"]
    assert any("read 'anna - phones'" in n and "'ben - phones'" in n for n in a.notes)


@pytest.mark.parametrize("value", ["nan", "NaN", "-inf", "inf", "Infinity"])
def test_a_time_that_is_not_a_finite_number_is_named_with_its_line(tmp_path, value):
    """`xmin = nan` was skipped as a label word: the error then named the next token (the xmax)."""
    text = _grid([(0.0, 0.3, "M"), (0.3, 0.6, "AA1")]).replace("xmin = 0.3", f"xmin = {value}")
    line = text.splitlines().index(f"            xmin = {value}") + 1
    path = _write(tmp_path, "bad.TextGrid", text)
    expect_input_error(read_textgrid, path, "the xmin of interval 2 of tier 1 ('phones')", repr(value),
                       "is not a finite number", line=line)


def test_words_that_start_like_nan_or_inf_are_still_labels(tmp_path):
    """Only a bare nan/inf is a value: long-format labels such as `info` or `nano` stay skipped."""
    text = _grid([(0.0, 0.3, "M"), (0.3, 0.6, "AA1")]).replace("tiers? <exists>", "info nano tiers? <exists>")
    assert [p.label for p in read_textgrid(_write(tmp_path, "ok.TextGrid", text)).phones] == ["M", "AA1"]
