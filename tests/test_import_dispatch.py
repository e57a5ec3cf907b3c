"""read_alignment: format detection by content and extension, and the label sets."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from viseme_editor.core.errors import InputError
from viseme_editor.io.alignment import (
    read_mfa_json,
    FORMATS,
    detect_format,
    read_alignment,
    read_csv,
    read_htk,
    read_pg2,
    read_pgo,
    read_pocketsphinx_json,
    read_rhubarb_json,
    read_rhubarb_tsv,
    read_rhubarb_xml,
    read_textgrid,
)
from viseme_editor.io.alignment import labels as L
from viseme_editor.io.alignment._common import decode

DATA = Path(__file__).parent / "data" / "alignments"

SAMPLES = {
    "mfa_my_name_is_not_baldy.TextGrid": ("textgrid", read_textgrid),
    "short_my_name_is_not_baldy.TextGrid": ("textgrid", read_textgrid),
    "utf16le_my_name_is_not_baldy.TextGrid": ("textgrid", read_textgrid),
    "utf16be_short.TextGrid": ("textgrid", read_textgrid),
    "htk_my_name_is_not_baldy.lab": ("htk", read_htk),
    "htk_my_name_is_not_baldy.mlf": ("htk", read_htk),
    "rhubarb_my_name_is_not_baldy.tsv": ("rhubarb_tsv", read_rhubarb_tsv),
    "rhubarb_my_name_is_not_baldy.json": ("rhubarb_json", read_rhubarb_json),
    "rhubarb_my_name_is_not_baldy.xml": ("rhubarb_xml", read_rhubarb_xml),
    "papagayo_my_name_is_not_baldy.pgo": ("pgo", read_pgo),
    "papagayo_ng_my_name_is_not_baldy.pg2": ("pg2", read_pg2),
    "pocketsphinx_my_name_is_not_baldy.json": ("pocketsphinx", read_pocketsphinx_json),
    "simple_my_name_is_not_baldy.csv": ("csv", read_csv),
    "mfa/mfa_my_name_is_not_baldy.csv": ("csv", read_csv),
    "mfa/mfa_my_name_is_not_baldy.json": ("mfa_json", read_mfa_json),
}


@pytest.mark.parametrize("name", sorted(SAMPLES))
def test_every_sample_is_detected_and_read(name):
    kind, reader = SAMPLES[name]
    path = DATA / name
    assert detect_format(path, decode(path, path.read_bytes())) == kind
    assert read_alignment(path) == reader(path)


@pytest.mark.parametrize("name", sorted(SAMPLES))
def test_content_wins_over_a_misleading_extension(tmp_path, name):
    kind, reader = SAMPLES[name]
    wrong = {"textgrid": ".csv", "htk": ".xml", "rhubarb_tsv": ".pgo", "rhubarb_json": ".TextGrid",
             "rhubarb_xml": ".tsv", "pgo": ".lab", "pg2": ".csv", "pocketsphinx": ".pg2", "csv": ".TextGrid",
             "mfa_json": ".lab"}[kind]
    copy = tmp_path / ("renamed" + wrong)
    shutil.copy(DATA / name, copy)
    expected = reader(DATA / name)
    got = read_alignment(copy)
    assert got.phones == expected.phones and got.words == expected.words and got.label_set == expected.label_set


def test_a_txt_that_is_a_textgrid(tmp_path):
    copy = tmp_path / "alignment.txt"
    shutil.copy(DATA / "mfa_my_name_is_not_baldy.TextGrid", copy)
    assert read_alignment(copy).phones == read_textgrid(DATA / "mfa_my_name_is_not_baldy.TextGrid").phones


def test_extension_breaks_a_tie(tmp_path):
    text = "0\t1000000\tsil\n1000000\t2000000\tm\n"  # tab-separated integer times: HTK if it says .lab
    lab = tmp_path / "a.lab"
    lab.write_text(text)
    assert read_alignment(lab).phones[1].end == pytest.approx(0.2)
    csv = tmp_path / "a.csv"
    csv.write_text(text)
    with pytest.raises(InputError, match="24 hours"):
        read_alignment(csv)  # as a CSV, 1000000 is seconds: absurd


def test_unknown_format(tmp_path):
    path = tmp_path / "notes.txt"
    path.write_text("Dear diary, today I animated a mouth.\n")
    with pytest.raises(InputError) as e:
        read_alignment(path)
    assert str(path) in str(e.value) and "not an alignment format" in str(e.value)


def test_json_of_unknown_shape(tmp_path):
    path = tmp_path / "x.json"
    path.write_text('{"hello": "world"}')
    with pytest.raises(InputError, match="not an alignment format"):
        read_alignment(path)


@pytest.mark.parametrize("content, problem", [
    (None, "not found"),
    (b"", "empty"),
    (b" \n\t\n", "empty"),
    (bytes(range(256)) * 8, "binary"),
    (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", "binary"),
    (b"0.00\tX\n0.50\t\xe9\n1.00\tX\n", "'é'"),  # not UTF-8: read as cp1252, then an unknown shape
    (b"\xff\xfe" + b"\x00\xd8", "UTF-16"),  # a lone surrogate: broken UTF-16
    (b"0.00\tX\x01\n", "control character"),
])
@pytest.mark.parametrize("ext", [".TextGrid", ".lab", ".tsv", ".json", ".xml", ".pgo", ".pg2", ".csv", ".txt"])
def test_bad_files_of_every_kind(tmp_path, content, problem, ext):
    path = tmp_path / ("bad" + ext)
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(InputError) as e:
        read_alignment(path)
    assert str(e.value).startswith(str(path)) and problem in str(e.value)


def test_formats_list():
    assert set(FORMATS) == {k for k, _ in SAMPLES.values()}


# ---------------------------------------------------------------- label sets


@pytest.mark.parametrize("label, canon", [
    ("AA1", "AA1"), ("aa1", "AA1"), ("ZH", "ZH"), ("iy0", "IY0"), ("sil", "sil"), ("", "sil"), ("SIL", "sil"),
    ("sp", "sil"), ("spn", "AH0"), ("<sil>", "sil"), ("AX", "AH0"), ("M1", None), ("AA3", None), ("aj", None),
])
def test_arpabet(label, canon):
    assert L.canonical(label, "arpabet") == canon


def test_every_set_is_complete():
    assert len(L.ARPABET_PHONEMES) == 39
    assert all(L.canonical(s, "rhubarb") == s for s in "ABCDEFGHX")
    assert all(L.canonical(s, "preston_blair") == s for s in ("AI", "E", "O", "U", "etc", "FV", "L", "MBP", "WQ", "rest"))
    oculus = ("sil", "PP", "FF", "TH", "DD", "kk", "CH", "SS", "nn", "RR", "aa", "E", "ih", "oh", "ou")
    assert all(L.canonical(s, "oculus") == s for s in oculus)
    assert L.canonical("KK", "oculus") == "kk" and L.canonical("I", "rhubarb") is None
    assert L.canonical("REST", "preston_blair") == "rest"


def test_classify():
    assert L.classify(["M", "AY1"]) == ("arpabet", None)
    assert L.classify(["PP", "kk", "sil"]) == ("oculus", None)
    assert L.classify(["MBP", "etc"]) == ("preston_blair", None)
    assert L.classify(["X", "A", "G"]) == ("rhubarb", None)
    assert L.classify(["M", "bogus"]) == (None, "bogus")
