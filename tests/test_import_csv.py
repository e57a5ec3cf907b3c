"""Simple CSV/TSV table import: start,end,phoneme[,word]."""

from __future__ import annotations

from pathlib import Path

import pytest

from alignment_support import expect_input_error
from viseme_editor.core.errors import InputError
from viseme_editor.io.alignment import read_alignment, read_csv

DATA = Path(__file__).parent / "data" / "alignments"
SAMPLE = DATA / "simple_my_name_is_not_baldy.csv"


def _write(tmp_path: Path, name: str, content: str | bytes) -> Path:
    path = tmp_path / name
    path.write_bytes(content.encode() if isinstance(content, str) else content)
    return path


def test_sample_with_header_and_words():
    a = read_csv(SAMPLE)
    assert a.label_set == "arpabet"
    assert len(a.phones) == 18
    assert (a.phones[2].label, a.phones[2].start, a.phones[2].end, a.phones[2].word) == ("AY1", 0.31, 0.45, "my")
    assert [w.text for w in a.words] == ["my", "name", "is", "not", "baldy"]
    assert (a.words[-1].start, a.words[-1].end) == (1.21, 1.66)
    assert read_alignment(SAMPLE) == a


def test_no_header_three_columns_with_gap(tmp_path):
    a = read_csv(_write(tmp_path, "a.csv", "0.1,0.2,M\n0.3,0.5,AY1\n"))
    assert [(p.start, p.end, p.label, p.word) for p in a.phones] == [(0.1, 0.2, "M", ""), (0.3, 0.5, "AY1", "")]
    assert a.words == ()


def test_tab_separated(tmp_path):
    a = read_csv(_write(tmp_path, "t.txt", "start\tend\tphoneme\n0\t0.2\tsil\n0.2\t0.3\tm\n"))
    assert [p.label for p in a.phones] == ["sil", "M"]
    assert read_alignment(tmp_path / "t.txt") == a


def test_header_in_another_order_and_quoted_cells(tmp_path):
    a = read_csv(_write(tmp_path, "o.csv", 'word,phoneme,end,start\n"hi, there",HH,0.1,0\n"hi, there",AY1,0.3,0.1\n'))
    assert [(p.label, p.word) for p in a.phones] == [("HH", "hi, there"), ("AY1", "hi, there")]
    assert [(w.text, w.start, w.end) for w in a.words] == [("hi, there", 0.0, 0.3)]


@pytest.mark.parametrize("labels, label_set", [
    (["X", "A", "D"], "rhubarb"), (["rest", "MBP", "AI"], "preston_blair"), (["sil", "PP", "aa"], "oculus"),
    (["sil", "M", "AY1"], "arpabet"),
])
def test_label_set_is_found_from_the_labels(tmp_path, labels, label_set):
    rows = "".join(f"{i / 10},{(i + 1) / 10},{lab}\n" for i, lab in enumerate(labels))
    assert read_csv(_write(tmp_path, "l.csv", rows)).label_set == label_set


def _err(path: Path, *words: str, line: int | None = None) -> InputError:
    return expect_input_error(read_csv, path, *words, line=line)


def test_errors_name_the_line(tmp_path):
    _err(_write(tmp_path, "neg.csv", "0,0.1,M\n-0.2,0.3,AY1\n"), "negative", line=2)
    _err(_write(tmp_path, "rev.csv", "0,0.1,M\n0.3,0.2,AY1\n"), "ends before it starts", line=2)
    _err(_write(tmp_path, "ov.csv", "0,0.3,M\n0.2,0.4,AY1\n"), "overlaps", "100 ms", line=2)
    _err(_write(tmp_path, "order.csv", "0.5,0.6,M\n0.1,0.2,AY1\n"), "out of time order", line=2)
    _err(_write(tmp_path, "unk.csv", "0,0.1,M\n0.1,0.2,ZZ9\n"), "'ZZ9'", "ARPAbet", line=2)
    _err(_write(tmp_path, "cols.csv", "0,0.1\n"), "3 or 4 columns", line=1)
    _err(_write(tmp_path, "five.csv", "0,0.1,M,my,extra\n"), "3 or 4 columns", line=1)
    _err(_write(tmp_path, "num.csv", "0,abc,M\n"), "'abc'", "not a number", line=1)
    _err(_write(tmp_path, "inf.csv", "0,inf,M\n"), "not a number", line=1)
    _err(_write(tmp_path, "big.csv", "0,1e400,M\n"), "too large", line=1)
    _err(_write(tmp_path, "day.csv", "0,100000,M\n"), "24 hours", line=1)
    _err(_write(tmp_path, "head.csv", "start,end,phoneme\n"), "no data rows")
    _err(_write(tmp_path, "sep.csv", "hello world\n"), "comma- or tab-separated")


def test_rounding_overlap_is_clipped(tmp_path):
    a = read_csv(_write(tmp_path, "r.csv", "0,0.2005,M\n0.2,0.4,AY1\n"))
    assert a.phones[0].end == 0.2 and any("clipped" in n for n in a.notes)


def test_zero_length_phones_are_dropped_with_a_note(tmp_path):
    a = read_csv(_write(tmp_path, "z.csv", "0,0.1,M\n0.1,0.1,AY1\n0.1,0.2,N\n"))
    assert [p.label for p in a.phones] == ["M", "N"] and any("zero length" in n for n in a.notes)


def test_missing_empty_binary_encoding_truncated(tmp_path):
    _err(tmp_path / "missing.csv", "not found")
    _err(_write(tmp_path, "empty.csv", ""), "empty")
    _err(_write(tmp_path, "bin.csv", bytes(range(256))), "binary")
    latin = read_csv(_write(tmp_path, "latin.csv", b"0,0.1,M,caf\xe9\n"))
    assert latin.words[0].text == "café" and any("Windows-1252" in n for n in latin.notes)
    _err(_write(tmp_path, "cut.csv", "0,0.1,M\n0.1,"), "columns", line=2)
