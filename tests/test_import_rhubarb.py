"""Rhubarb Lip Sync import: TSV, JSON and XML, and safe XML parsing."""

from __future__ import annotations

from pathlib import Path

import pytest

from alignment_support import expect_input_error
from viseme_editor.core.errors import InputError
from viseme_editor.io.alignment import (
    read_alignment,
    read_rhubarb,
    read_rhubarb_json,
    read_rhubarb_tsv,
    read_rhubarb_xml,
)

DATA = Path(__file__).parent / "data" / "alignments"

CUES = [(0.00, "X"), (0.22, "A"), (0.31, "D"), (0.45, "B"), (0.52, "C"), (0.66, "A"), (0.74, "B"), (0.88, "X"),
        (0.95, "B"), (1.01, "D"), (1.14, "B"), (1.21, "A"), (1.28, "E"), (1.40, "H"), (1.47, "B"), (1.66, "X")]
ENDS = [c[0] for c in CUES[1:]] + [1.86]


def _write(tmp_path: Path, name: str, content: str | bytes) -> Path:
    path = tmp_path / name
    path.write_bytes(content.encode() if isinstance(content, str) else content)
    return path


@pytest.mark.parametrize("name, reader", [
    ("rhubarb_my_name_is_not_baldy.tsv", read_rhubarb_tsv),
    ("rhubarb_my_name_is_not_baldy.json", read_rhubarb_json),
    ("rhubarb_my_name_is_not_baldy.xml", read_rhubarb_xml),
])
def test_the_three_outputs_give_the_same_cues(name, reader):
    a = reader(DATA / name)
    assert a.label_set == "rhubarb"
    assert [(p.label, p.start, p.end) for p in a.phones] == [
        (s, pytest.approx(t), pytest.approx(e)) for (t, s), e in zip(CUES, ENDS)]
    assert a.words == ()
    assert read_rhubarb(DATA / name) == a
    assert read_alignment(DATA / name) == a


def test_tsv_last_line_is_the_end_marker(tmp_path):
    # the README's "Hi" example: the final 0.47 X only marks the end of the recording
    a = read_rhubarb_tsv(_write(tmp_path, "hi.txt", "0.00\tX\n0.05\tD\n0.27\tC\n0.31\tB\n0.43\tX\n0.47\tX\n"))
    assert [(p.label, p.start, p.end) for p in a.phones] == [
        ("X", 0.0, 0.05), ("D", 0.05, 0.27), ("C", 0.27, 0.31), ("B", 0.31, 0.43), ("X", 0.43, 0.47)]
    assert read_alignment(tmp_path / "hi.txt") == a


def test_readme_json_example(tmp_path):
    text = ('{\n  "metadata": {\n    "soundFile": "C:\\\\Users\\\\Daniel\\\\Desktop\\\\av\\\\hi\\\\hi.wav",\n'
            '    "duration": 0.47\n  },\n  "mouthCues": [\n    { "start": 0.00, "end": 0.05, "value": "X" },\n'
            '    { "start": 0.05, "end": 0.27, "value": "D" }\n  ]\n}\n')
    a = read_rhubarb_json(_write(tmp_path, "hi.json", text))
    assert [(p.label, p.start, p.end) for p in a.phones] == [("X", 0.0, 0.05), ("D", 0.05, 0.27)]


def _err(reader, path: Path, *words: str, line: int | None = None) -> InputError:
    return expect_input_error(reader, path, *words, line=line)


XXE = ('<?xml version="1.0"?>\n<!DOCTYPE r [<!ENTITY xxe SYSTEM "file:///etc/passwd">]>\n'
       '<rhubarbResult><mouthCues><mouthCue start="0" end="1">&xxe;</mouthCue></mouthCues></rhubarbResult>\n')
LAUGHS = ('<?xml version="1.0"?>\n<!DOCTYPE lolz [\n <!ENTITY lol "lol">\n'
          + "".join(f' <!ENTITY lol{i} "{("&lol%s;" % (i - 1 if i > 1 else "")) * 10}">\n' for i in range(1, 10))
          + ']>\n<rhubarbResult><mouthCues><mouthCue start="0" end="1">&lol9;</mouthCue></mouthCues></rhubarbResult>\n')


def test_xxe_is_rejected(tmp_path):
    _err(read_rhubarb_xml, _write(tmp_path, "xxe.xml", XXE), "DOCTYPE", "refused", line=2)


def test_billion_laughs_is_rejected(tmp_path):
    _err(read_rhubarb_xml, _write(tmp_path, "lol.xml", LAUGHS), "DOCTYPE", "refused")
    _err(read_rhubarb, tmp_path / "lol.xml", "refused")


def test_entity_declaration_alone_is_rejected(tmp_path):
    _err(read_rhubarb_xml, _write(tmp_path, "ent.xml", '<rhubarbResult><!ENTITY a "b"></rhubarbResult>'), "ENTITY")


def test_utf16_xml_with_declaration(tmp_path):
    text = (DATA / "rhubarb_my_name_is_not_baldy.xml").read_text().replace('encoding="utf-8"', 'encoding="utf-16"')
    a = read_rhubarb_xml(_write(tmp_path, "u16.xml", b"\xff\xfe" + text.encode("utf-16-le")))
    assert len(a.phones) == len(CUES)


def test_malformed_xml(tmp_path):
    text = (DATA / "rhubarb_my_name_is_not_baldy.xml").read_text()
    _err(read_rhubarb_xml, _write(tmp_path, "cut.xml", text[:300]), "well-formed")


def test_other_xml_root(tmp_path):
    _err(read_rhubarb_xml, _write(tmp_path, "svg.xml", "<svg></svg>"), "<svg>", "rhubarbResult")


def test_xml_missing_attribute(tmp_path):
    _err(read_rhubarb_xml, _write(tmp_path, "a.xml", '<rhubarbResult><mouthCues><mouthCue start="0">X</mouthCue>'
                                                  "</mouthCues></rhubarbResult>"), "<mouthCue> 1", "end")


def test_unknown_shape(tmp_path):
    _err(read_rhubarb_tsv, _write(tmp_path, "u.tsv", "0.00\tX\n0.10\tQ\n0.20\tX\n"), "'Q'", "A-H", line=2)
    _err(read_rhubarb_json, _write(tmp_path, "u.json", '{"mouthCues": [{"start": 0, "end": 1, "value": "Z"}]}'),
         "'Z'", "mouth cue 1")


def test_tsv_out_of_order(tmp_path):
    _err(read_rhubarb_tsv, _write(tmp_path, "o.tsv", "0.00\tX\n0.30\tA\n0.20\tB\n0.40\tX\n"), "earlier", line=3)


def test_tsv_negative(tmp_path):
    _err(read_rhubarb_tsv, _write(tmp_path, "n.tsv", "-0.10\tX\n0.30\tA\n0.40\tX\n"), "negative", line=1)


def test_tsv_one_line(tmp_path):
    _err(read_rhubarb_tsv, _write(tmp_path, "one.tsv", "0.00\tX\n"), "only one cue")


def test_tsv_bad_line(tmp_path):
    _err(read_rhubarb_tsv, _write(tmp_path, "b.tsv", "0.00\tX\nhello\n"), "<TAB>", line=2)
    _err(read_rhubarb_tsv, _write(tmp_path, "nan.tsv", "0.00\tX\nnan\tA\n1\tX\n"), "not a number", line=2)


def test_json_overlap_and_reversed(tmp_path):
    ov = '{"mouthCues": [{"start": 0, "end": 0.5, "value": "X"}, {"start": 0.2, "end": 0.6, "value": "A"}]}'
    _err(read_rhubarb_json, _write(tmp_path, "ov.json", ov), "mouth cue 2", "overlaps")
    rev = '{"mouthCues": [{"start": 0.5, "end": 0.2, "value": "X"}]}'
    _err(read_rhubarb_json, _write(tmp_path, "rev.json", rev), "ends before it starts")


def test_json_wrong_types(tmp_path):
    _err(read_rhubarb_json, _write(tmp_path, "t.json", '{"mouthCues": [{"start": "zero", "end": 1, "value": "X"}]}'),
         "should be a number")
    _err(read_rhubarb_json, _write(tmp_path, "b.json", '{"mouthCues": [{"start": true, "end": 1, "value": "X"}]}'),
         "should be a number")
    _err(read_rhubarb_json, _write(tmp_path, "l.json", '{"mouthCues": {}}'), "list")
    _err(read_rhubarb_json, _write(tmp_path, "nan.json", '{"mouthCues": [{"start": NaN, "end": 1, "value": "X"}]}'),
         "NaN")
    _err(read_rhubarb_json, _write(tmp_path, "k.json", '{"mouthCues": [{"start": 0, "value": "X"}]}'), "\"end\"")


def test_json_truncated_and_deep(tmp_path):
    text = (DATA / "rhubarb_my_name_is_not_baldy.json").read_text()
    _err(read_rhubarb_json, _write(tmp_path, "cut.json", text[: len(text) // 2]), "not valid")
    _err(read_rhubarb_json, _write(tmp_path, "deep.json", "[" * 100000 + "]" * 100000), "nested too deeply")
    _err(read_rhubarb_json, _write(tmp_path, "deep2.json", '{"mouthCues": ' + "[" * 100000 + "]" * 100000 + "}"),
         "nested too deeply")


def test_missing_empty_binary_encoding(tmp_path):
    for reader in (read_rhubarb_tsv, read_rhubarb_json, read_rhubarb_xml, read_rhubarb):
        _err(reader, tmp_path / "missing.tsv", "not found")
        _err(reader, _write(tmp_path, "empty.tsv", ""), "empty")
        _err(reader, _write(tmp_path, "bin.tsv", bytes(range(256))), "binary")
    # not UTF-8: read as cp1252, so the bad byte is an unknown shape, not an encoding refusal
    _err(read_rhubarb_tsv, _write(tmp_path, "latin.tsv", b"0.00\tX\n0.10\t\xc4\n0.20\tX\n"), "'Ä'")
