"""pocketsphinx JSON (``pocketsphinx -phone_align yes align ...``) import."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from alignment_support import expect_input_error
from viseme_editor.core.errors import InputError
from viseme_editor.io.alignment import read_alignment, read_pocketsphinx_json

DATA = Path(__file__).parent / "data" / "alignments"
SAMPLE = DATA / "pocketsphinx_my_name_is_not_baldy.json"

LABELS = ["sil", "M", "AY", "N", "EY", "M", "IH", "Z", "sil", "N", "AA", "T", "B", "AO", "L", "D", "IY", "sil"]
STARTS = [0.0, 0.24, 0.31, 0.45, 0.52, 0.66, 0.74, 0.80, 0.88, 0.95, 1.01, 1.14, 1.21, 1.28, 1.40, 1.47, 1.52, 1.66]


def _write(tmp_path: Path, name: str, content: str | bytes) -> Path:
    path = tmp_path / name
    path.write_bytes(content.encode() if isinstance(content, str) else content)
    return path


def _seg(b, d, t, w=None):
    s = {"b": b, "d": d, "p": 1.0, "t": t}
    if w is not None:
        s["w"] = w
    return s


def test_sample():
    a = read_pocketsphinx_json(SAMPLE)
    assert a.label_set == "arpabet"
    assert [p.label for p in a.phones] == LABELS
    assert [p.start for p in a.phones] == pytest.approx(STARTS)
    assert a.phones[-1].end == pytest.approx(1.86)
    assert [(w.text, w.start, w.end) for w in a.words] == [
        ("my", 0.24, pytest.approx(0.45)), ("name", 0.45, pytest.approx(0.74)), ("is", 0.74, pytest.approx(0.88)),
        ("not", 0.95, pytest.approx(1.21)), ("baldy", 1.21, pytest.approx(1.66))]
    assert [p.word for p in a.phones[:3]] == ["", "my", "my"]
    assert a.notes == ()  # b + d float noise is clipped silently
    assert read_alignment(SAMPLE) == a


def test_live_mode_lines_alternates_and_noise(tmp_path):
    one = _seg(0.5, 0.3, "read", [_seg(0.5, 0.1, "read(2)", [_seg(0.5, 0.05, "R"), _seg(0.55, 0.05, "EH")]),
                                  _seg(0.6, 0.2, "[NOISE]", [_seg(0.6, 0.2, "+NSN+")])])
    two = _seg(2.0, 0.2, "go", [_seg(2.0, 0.2, "go", [_seg(2.0, 0.1, "G"), _seg(2.1, 0.1, "OW")])])
    a = read_pocketsphinx_json(_write(tmp_path, "live.json", json.dumps(one) + "\n" + json.dumps(two) + "\n"))
    assert [(p.label, p.word) for p in a.phones] == [("R", "read"), ("EH", "read"), ("sil", ""), ("G", "go"),
                                                     ("OW", "go")]
    assert [w.text for w in a.words] == ["read", "go"]
    assert any("noise" in n for n in a.notes)


def test_pretty_printed_by_jq(tmp_path):
    data = json.loads(SAMPLE.read_text())
    a = read_pocketsphinx_json(_write(tmp_path, "pretty.json", json.dumps(data, indent=2)))
    assert [p.label for p in a.phones] == LABELS


def _err(path: Path, *words: str, line: int | None = None) -> InputError:
    return expect_input_error(read_pocketsphinx_json, path, *words, line=line)


def test_word_alignment_without_phones(tmp_path):
    data = _seg(0, 1, "hi", [_seg(0, 1, "hi")])
    _err(_write(tmp_path, "w.json", json.dumps(data)), "-phone_align yes", line=1)


def test_bad_segments(tmp_path):
    good = _seg(0, 0.2, "my", [_seg(0, 0.2, "my", [_seg(0, 0.1, "M"), _seg(0.1, 0.1, "AY")])])
    bad = json.loads(json.dumps(good))
    bad["w"][0]["w"][1]["d"] = -0.1
    _err(_write(tmp_path, "neg.json", json.dumps(good) + "\n" + json.dumps(bad)), "negative", "phone 2", line=2)
    bad = json.loads(json.dumps(good))
    bad["w"][0]["w"][1]["b"] = 0.05
    _err(_write(tmp_path, "ov.json", json.dumps(bad)), "overlaps", "phone 2 of word 1", line=1)
    bad = json.loads(json.dumps(good))
    bad["w"][0]["w"][1]["t"] = "QX"
    _err(_write(tmp_path, "unk.json", json.dumps(bad)), "'QX'", "ARPAbet")
    bad = json.loads(json.dumps(good))
    del bad["w"][0]["w"][0]["b"]
    _err(_write(tmp_path, "key.json", json.dumps(bad)), "\"b\"")
    bad = json.loads(json.dumps(good))
    bad["w"][0]["w"][0]["b"] = -1
    _err(_write(tmp_path, "nb.json", json.dumps(bad)), "negative")


def test_not_pocketsphinx(tmp_path):
    _err(_write(tmp_path, "o.json", '{"hello": 1}'), "one pocketsphinx result")
    _err(_write(tmp_path, "l.json", "[1, 2]"), "one pocketsphinx result")


def test_truncated(tmp_path):
    text = SAMPLE.read_text()
    _err(_write(tmp_path, "cut.json", text[: len(text) // 2]), "not valid", line=1)


def test_missing_empty_binary_encoding(tmp_path):
    _err(tmp_path / "missing.json", "not found")
    _err(_write(tmp_path, "empty.json", "\n\n"), "empty")
    _err(_write(tmp_path, "bin.json", bytes(range(256))), "binary")
    _err(_write(tmp_path, "latin.json", b'{"b":0,"d":1,"t":"caf\xe9","w":[{"b":0,"d":1,"t":"Q9"}]}'), "'Q9'")
