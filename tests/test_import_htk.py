"""HTK label file (.lab) and master label file (.mlf) import."""

from __future__ import annotations

from pathlib import Path

import pytest

from alignment_support import expect_input_error
from viseme_editor.core.errors import InputError
from viseme_editor.io.alignment import read_alignment, read_htk

DATA = Path(__file__).parent / "data" / "alignments"

LABELS = ["sil", "M", "AY", "N", "EY", "M", "IH", "Z", "sil", "N", "AA", "T", "B", "AO", "L", "D", "IY", "sil"]
STARTS = [0.0, 0.24, 0.31, 0.45, 0.52, 0.66, 0.74, 0.80, 0.88, 0.95, 1.01, 1.14, 1.21, 1.28, 1.40, 1.47, 1.52, 1.66]


def _write(tmp_path: Path, name: str, content: str | bytes) -> Path:
    path = tmp_path / name
    path.write_bytes(content.encode() if isinstance(content, str) else content)
    return path


@pytest.mark.parametrize("name", ["htk_my_name_is_not_baldy.lab", "htk_my_name_is_not_baldy.mlf"])
def test_hvite_style_output_with_scores_and_words(name):
    a = read_htk(DATA / name)
    assert a.label_set == "arpabet"
    assert [p.label for p in a.phones] == LABELS
    assert [p.start for p in a.phones] == pytest.approx(STARTS)
    assert a.phones[-1].end == pytest.approx(1.86)  # 18600000 x 100 ns
    # the word is the auxiliary name on the first phone of each word; SENT-START/END are not words
    assert [(w.text, round(w.start, 6), round(w.end, 6)) for w in a.words] == [
        ("MY", 0.24, 0.45), ("NAME", 0.45, 0.74), ("IS", 0.74, 0.88), ("NOT", 0.95, 1.21), ("BALDY", 1.21, 1.66)]
    assert [p.word for p in a.phones[:4]] == ["", "MY", "MY", "NAME"]
    assert a.phones[8].word == ""  # sp is silence and ends the word IS
    assert read_alignment(DATA / name) == a


def test_plain_three_columns(tmp_path):
    a = read_htk(_write(tmp_path, "p.lab", "0 1000000 sil\n1000000 2500000 m\n2500000 4000000 ay1\n"))
    assert [(p.label, p.start, p.end) for p in a.phones] == [
        ("sil", 0.0, 0.1), ("M", 0.1, 0.25), ("AY1", 0.25, pytest.approx(0.4))]
    assert a.words == ()


def test_mlf_with_several_entries_reads_the_first(tmp_path):
    text = '#!MLF!#\n"*/a.lab"\n0 1000000 m\n.\n"*/b.lab"\n0 2000000 ay\n.\n'
    a = read_htk(_write(tmp_path, "x.mlf", text))
    assert [p.label for p in a.phones] == ["M"] and any("2 entries" in n for n in a.notes)


def test_alternatives_read_the_first(tmp_path):
    a = read_htk(_write(tmp_path, "alt.lab", "0 1000000 m\n///\n0 1000000 b\n"))
    assert [p.label for p in a.phones] == ["M"] and any("alternative" in n for n in a.notes)


def test_decimal_times_are_read_as_seconds_with_a_note(tmp_path):
    a = read_htk(_write(tmp_path, "s.lab", "0.00 0.10 sil\n0.10 0.25 m\n"))
    assert a.phones[1].end == pytest.approx(0.25) and any("seconds" in n for n in a.notes)


def _err(path: Path, *words: str, line: int | None = None) -> InputError:
    return expect_input_error(read_htk, path, *words, line=line)


def test_two_columns_have_no_times(tmp_path):
    _err(_write(tmp_path, "two.lab", "0 1000000 sil\n1000000 m\n"), "only one time", line=2)


def test_label_only_has_no_times(tmp_path):
    _err(_write(tmp_path, "one.lab", "sil\nm\nay\n"), "no start and end times", line=1)


def test_times_without_label(tmp_path):
    _err(_write(tmp_path, "nolab.lab", "0 1000000\n"), "no label")


def test_missing_and_empty(tmp_path):
    _err(tmp_path / "missing.lab", "not found")
    _err(_write(tmp_path, "empty.lab", ""), "empty")


def test_binary_garbage(tmp_path):
    _err(_write(tmp_path, "bin.lab", b"\x00\x01\x02\xff" * 50), "binary")


def test_a_file_that_is_not_utf8_is_read_as_cp1252_with_a_note(tmp_path):
    a = read_htk(_write(tmp_path, "latin.lab", b"0 1000000 sil\n1000000 2000000 m caf\xe9\n"))
    assert [(p.label, p.word) for p in a.phones] == [("sil", ""), ("M", "café")]
    assert any("Windows-1252" in n for n in a.notes)


def test_negative_time(tmp_path):
    _err(_write(tmp_path, "neg.lab", "-1000000 1000000 sil\n"), "negative", line=1)


def test_end_before_start(tmp_path):
    _err(_write(tmp_path, "rev.lab", "0 1000000 sil\n3000000 2000000 m\n"), "ends before it starts", line=2)


def test_overlap(tmp_path):
    _err(_write(tmp_path, "ov.lab", "0 2000000 sil\n1000000 3000000 m\n"), "overlaps", "100 ms", line=2)


def test_unknown_label(tmp_path):
    _err(_write(tmp_path, "unk.lab", "0 1000000 sil\n1000000 2000000 xx\n"), "unknown", "'xx'", line=2)


def test_truncated_mlf(tmp_path):
    _err(_write(tmp_path, "t.mlf", '#!MLF!#\n"*/a.lab"\n0 1000000 m\n'), "truncated")


def test_mlf_pointing_elsewhere(tmp_path):
    _err(_write(tmp_path, "r.mlf", '#!MLF!#\n"*/a.lab" -> labs\n'), "other files")


def test_absurd_time(tmp_path):
    _err(_write(tmp_path, "far.lab", "0 99999999999999999 sil\n"), "24 hours")
