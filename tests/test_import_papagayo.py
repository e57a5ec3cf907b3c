"""Papagayo .pgo and Papagayo-NG .pg2 import."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from alignment_support import expect_input_error
from viseme_editor.core.errors import InputError
from viseme_editor.io.alignment import read_alignment, read_pg2, read_pgo

DATA = Path(__file__).parent / "data" / "alignments"
FPS = 24

# (label, start frame, end frame, word) for the samples at 24 fps
FRAMES_PB = [
    ("rest", 0, 6, ""), ("MBP", 6, 7, "my"), ("AI", 7, 11, "my"),
    ("L", 11, 12, "name"), ("E", 12, 16, "name"), ("MBP", 16, 18, "name"),
    ("AI", 18, 19, "is"), ("etc", 19, 22, "is"), ("rest", 22, 23, ""),
    ("L", 23, 24, "not"), ("AI", 24, 27, "not"), ("etc", 27, 29, "not"),
    ("MBP", 29, 31, "baldy"), ("O", 31, 34, "baldy"), ("L", 34, 35, "baldy"), ("etc", 35, 36, "baldy"),
    ("E", 36, 40, "baldy"),
]
CMU = {"rest": "sil"}
CMU_LABELS = ["sil", "M", "AY1", "N", "EY1", "M", "IH1", "Z", "sil", "N", "AA1", "T", "B", "AO1", "L", "D", "IY0"]
WORD_FRAMES = [("my", 6, 11), ("name", 11, 18), ("is", 18, 22), ("not", 23, 29), ("baldy", 29, 40)]


def _expected(labels=None):
    return [((labels[i] if labels else lab), pytest.approx(s / FPS), pytest.approx(e / FPS), w)
            for i, (lab, s, e, w) in enumerate(FRAMES_PB)]


def _phones(a):
    return [(p.label, p.start, p.end, p.word) for p in a.phones]


def _write(tmp_path: Path, name: str, content: str | bytes) -> Path:
    path = tmp_path / name
    path.write_bytes(content.encode() if isinstance(content, str) else content)
    return path


def test_pgo_sample():
    a = read_pgo(DATA / "papagayo_my_name_is_not_baldy.pgo")
    assert a.label_set == "preston_blair"
    assert _phones(a) == _expected()
    assert [(w.text, w.start, w.end) for w in a.words] == [
        (t, pytest.approx(s / FPS), pytest.approx(e / FPS)) for t, s, e in WORD_FRAMES]
    assert read_alignment(DATA / "papagayo_my_name_is_not_baldy.pgo") == a


def test_pg2_preston_blair_sample():
    a = read_pg2(DATA / "papagayo_ng_my_name_is_not_baldy.pg2")
    assert a.label_set == "preston_blair"
    assert _phones(a) == _expected()
    assert read_alignment(DATA / "papagayo_ng_my_name_is_not_baldy.pg2") == a


def test_pg2_cmu_39_set_gives_arpabet():
    a = read_pg2(DATA / "papagayo_ng_cmu39.pg2")
    assert a.label_set == "arpabet"
    assert _phones(a) == _expected(CMU_LABELS)


def test_pg2_without_phoneme_set_defaults_to_preston_blair(tmp_path):
    data = json.loads((DATA / "papagayo_ng_my_name_is_not_baldy.pg2").read_text())
    del data["phoneme_set"]
    a = read_pg2(_write(tmp_path, "old.pg2", json.dumps(data)))
    assert a.label_set == "preston_blair" and _phones(a) == _expected()


def test_pg2_rhubarb_set_maps_rest_to_x(tmp_path):
    data = json.loads((DATA / "papagayo_ng_my_name_is_not_baldy.pg2").read_text())
    data["phoneme_set"] = "rhubarb"
    for word in data["voices"][0]["phrases"][0]["words"]:
        for ph in word["phonemes"]:
            ph["text"] = "rest" if ph["text"] == "etc" else "B"
    a = read_pg2(_write(tmp_path, "rh.pg2", json.dumps(data)))
    assert a.label_set == "rhubarb" and {p.label for p in a.phones} == {"X", "B"}


def test_fps_converts_frames(tmp_path):
    text = (DATA / "papagayo_my_name_is_not_baldy.pgo").read_text().replace("\n24\n", "\n30\n", 1)
    a = read_pgo(_write(tmp_path, "f30.pgo", text))
    assert a.phones[1].start == pytest.approx(6 / 30)


def test_pgo_cmu_labels_are_recognised(tmp_path):
    text = "lipsync version 1\na.wav\n24\n20\n1\n\tV\n\tmy\n\t1\n\t\tmy\n\t\t2\n\t\t6\n\t\t1\n\t\t\tmy 2 6 2\n" \
           "\t\t\t\t2 M\n\t\t\t\t3 AY1\n"
    a = read_pgo(_write(tmp_path, "cmu.pgo", text))
    assert a.label_set == "arpabet" and [p.label for p in a.phones] == ["sil", "M", "AY1"]


def test_word_ending_on_the_next_words_first_frame(tmp_path):
    # Papagayo-NG lets a word's end frame equal the next word's start frame
    text = ("lipsync version 1\na.wav\n24\n20\n1\n\tV\n\tab\n\t1\n\t\tab\n\t\t0\n\t\t8\n\t\t2\n"
            "\t\t\ta 0 4 1\n\t\t\t\t0 AI\n\t\t\tb 4 8 1\n\t\t\t\t4 MBP\n")
    a = read_pgo(_write(tmp_path, "touch.pgo", text))
    assert _phones(a) == [("AI", 0, pytest.approx(4 / 24), "a"), ("MBP", pytest.approx(4 / 24), pytest.approx(9 / 24), "b")]
    assert a.words[0].end == pytest.approx(4 / 24)


def test_several_voices_read_the_first_with_a_note(tmp_path):
    data = json.loads((DATA / "papagayo_ng_my_name_is_not_baldy.pg2").read_text())
    second = json.loads(json.dumps(data["voices"][0]))
    second["name"] = "Voice 2"
    data["voices"].append(second)
    a = read_pg2(_write(tmp_path, "two.pg2", json.dumps(data)))
    assert any("Voice 2" in n for n in a.notes)


def _err(reader, path: Path, *words: str, line: int | None = None) -> InputError:
    return expect_input_error(reader, path, *words, line=line)


def test_pgo_truncated(tmp_path):
    text = (DATA / "papagayo_my_name_is_not_baldy.pgo").read_text()
    _err(read_pgo, _write(tmp_path, "t.pgo", text[: len(text) // 2]), "ends early", "truncated")


def test_pgo_bad_header(tmp_path):
    _err(read_pgo, _write(tmp_path, "h.pgo", "hello\n"), "lipsync version 1", line=1)


def test_pgo_bad_numbers(tmp_path):
    text = (DATA / "papagayo_my_name_is_not_baldy.pgo").read_text()
    _err(read_pgo, _write(tmp_path, "fps.pgo", text.replace("\n24\n", "\n0\n", 1)), "frame rate", line=3)
    _err(read_pgo, _write(tmp_path, "fpsx.pgo", text.replace("\n24\n", "\nabc\n", 1)), "frame rate", line=3)
    _err(read_pgo, _write(tmp_path, "neg.pgo", text.replace("\t\t\t\t7 AI", "\t\t\t\t-7 AI")), "negative", line=15)
    _err(read_pgo, _write(tmp_path, "word.pgo", text.replace("my 6 10 2", "my 6 10")), "<word>", line=13)


def test_pgo_word_end_before_start(tmp_path):
    text = (DATA / "papagayo_my_name_is_not_baldy.pgo").read_text().replace("name 11 17 3", "name 17 11 3")
    _err(read_pgo, _write(tmp_path, "rev.pgo", text), "'name'", "before it starts", line=16)


def test_pgo_phonemes_out_of_order_or_on_one_frame(tmp_path):
    text = (DATA / "papagayo_my_name_is_not_baldy.pgo").read_text()
    _err(read_pgo, _write(tmp_path, "o.pgo", text.replace("\t\t\t\t12 E", "\t\t\t\t5 E")), "out of order", line=18)
    _err(read_pgo, _write(tmp_path, "s.pgo", text.replace("\t\t\t\t12 E", "\t\t\t\t11 E")), "frame 11", line=18)


def test_pgo_unknown_phoneme(tmp_path):
    text = (DATA / "papagayo_my_name_is_not_baldy.pgo").read_text().replace("\t\t\t\t12 E", "\t\t\t\t12 QQ")
    _err(read_pgo, _write(tmp_path, "u.pgo", text), "'QQ'", "Preston Blair", line=18)


def test_pgo_no_phonemes(tmp_path):
    _err(read_pgo, _write(tmp_path, "none.pgo", "lipsync version 1\na.wav\n24\n20\n0\n"), "no phonemes")


def test_pg2_errors(tmp_path):
    good = json.loads((DATA / "papagayo_ng_my_name_is_not_baldy.pg2").read_text())

    def variant(change):
        data = json.loads(json.dumps(good))
        change(data)
        return json.dumps(data)

    _err(read_pg2, _write(tmp_path, "fd.pg2", variant(lambda d: d.update(phoneme_set="fleming_dobbs"))),
         "fleming_dobbs", "supported")
    _err(read_pg2, _write(tmp_path, "nofps.pg2", variant(lambda d: d.pop("fps"))), "\"fps\"")
    _err(read_pg2, _write(tmp_path, "fps.pg2", variant(lambda d: d.update(fps=-5))), "frame rate")
    word = lambda d: d["voices"][0]["phrases"][0]["words"][1]  # noqa: E731
    _err(read_pg2, _write(tmp_path, "frame.pg2", variant(lambda d: word(d)["phonemes"][0].update(frame="x"))),
         "phoneme 1 of word 2", "should be a number")
    _err(read_pg2, _write(tmp_path, "neg.pg2", variant(lambda d: word(d)["phonemes"][0].update(frame=-3))),
         "negative")
    _err(read_pg2, _write(tmp_path, "frac.pg2", variant(lambda d: word(d)["phonemes"][0].update(frame=11.5))),
         "whole frame")
    _err(read_pg2, _write(tmp_path, "unk.pg2", variant(lambda d: word(d)["phonemes"][0].update(text="AA1"))),
         "'AA1'", "Preston Blair")
    _err(read_pg2, _write(tmp_path, "nowords.pg2", variant(lambda d: d["voices"][0]["phrases"][0].pop("words"))),
         "\"words\"")
    _err(read_pg2, _write(tmp_path, "big.pg2", variant(lambda d: word(d)["phonemes"][0].update(frame=10**12))),
         "absurdly large")
    text = (DATA / "papagayo_ng_my_name_is_not_baldy.pg2").read_text()
    _err(read_pg2, _write(tmp_path, "cut.pg2", text[: len(text) // 2]), "not valid")


def test_missing_empty_binary_encoding(tmp_path):
    for reader in (read_pgo, read_pg2):
        _err(reader, tmp_path / "missing.pgo", "not found")
        _err(reader, _write(tmp_path, "empty.pgo", ""), "empty")
        _err(reader, _write(tmp_path, "bin.pgo", bytes(range(256))), "binary")
    _err(read_pgo, _write(tmp_path, "latin.pgo", b"lipsync version 1\n\xe9.wav\n"), "ends early")
