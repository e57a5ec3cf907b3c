"""Labels as real files write them: TIMIT/Buckeye ARPAbet, MFA's spn, IPA, and the order of messages."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from viseme_editor.core.errors import InputError
from viseme_editor.io.alignment import ipa, labels as L, read_alignment

ROOT = Path(__file__).resolve().parents[1]


def _lab(tmp_path: Path, name: str, labels: list[str], step: int = 1_000_000) -> Path:
    lines = [f"{i * step} {(i + 1) * step} {lab}" for i, lab in enumerate(labels)]
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _csv(tmp_path: Path, name: str, labels: list[str]) -> Path:
    rows = ["start,end,phone"] + [f"{i / 10:.1f},{(i + 1) / 10:.1f},{lab}" for i, lab in enumerate(labels)]
    path = tmp_path / name
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return path


# ---------------------------------------------------------------- deterministic messages


def test_the_first_bad_label_in_file_order_is_named_with_its_line_whatever_the_hash_seed(tmp_path):
    labels = ["sil", "M", "AY1", "QQ", "N", "ZZ", "WX", "YY", "sil"]
    path = _lab(tmp_path, "bad.lab", labels)
    script = ("import sys; from viseme_editor.io.alignment import read_alignment\n"
              "try:\n    read_alignment(sys.argv[1])\nexcept Exception as e:\n    print(e)\n")
    messages = set()
    for seed in ("0", "1", "2", "3", "12345"):
        env = dict(os.environ, PYTHONHASHSEED=seed, PYTHONPATH=str(ROOT))
        out = subprocess.run([sys.executable, "-c", script, str(path)], env=env, capture_output=True,
                             text=True, check=True).stdout.strip()
        messages.add(out)
    assert len(messages) == 1, messages
    (message,) = messages
    assert "'QQ'" in message and "line 4" in message


def test_the_first_bad_label_of_a_csv_is_named_with_its_line(tmp_path):
    with pytest.raises(InputError) as e:
        read_alignment(_csv(tmp_path, "bad.csv", ["M", "AY1", "??", "XQ"]))
    assert "'??'" in str(e.value) and e.value.line == 4


# ---------------------------------------------------------------- ARPAbet in the wild


@pytest.mark.parametrize("label, canon", [
    ("ax", "AH0"), ("ix", "IH0"), ("axr", "ER0"), ("ax-h", "AH0"), ("ux", "UW"), ("el", "L"), ("em", "M"),
    ("en", "N"), ("eng", "NG"), ("nx", "N"), ("dx", "D"), ("hv", "HH"), ("q", "HH"), ("bcl", "B"),
    ("dcl", "D"), ("gcl", "G"), ("pcl", "P"), ("tcl", "T"), ("kcl", "K"), ("pau", "sil"), ("h#", "sil"),
    ("epi", "sil"), ("aa1", "AA1"), ("Ax1", "AH1"), ("AXR0", "ER0"), ("spn", "AH0"), ("SPN", "AH0"),
    ("aen", "AE"), ("VOCNOISE", "sil"), ("{B_TRANS}", "sil"), ("bcl1", None), ("el0", None), ("xx", None),
])
def test_timit_and_buckeye_forms_read_as_cmu_phonemes(label, canon):
    assert L.canonical(label, "arpabet") == canon


def test_a_timit_phn_style_lab_file_loads_with_closures_and_reduced_vowels(tmp_path):
    labels = ["h#", "bcl", "b", "ix", "dx", "axr", "pau", "q", "en", "epi", "h#"]
    a = read_alignment(_lab(tmp_path, "timit.lab", labels))
    assert [p.label for p in a.phones] == ["sil", "B", "B", "IH0", "D", "ER0", "sil", "HH", "N", "sil", "sil"]
    assert a.label_set == "arpabet" and a.notes == ()


def test_mfa_spn_is_speech_a_neutral_vowel_not_rest(tmp_path):
    a = read_alignment(_csv(tmp_path, "spn.csv", ["sil", "spn", "sil"]))
    assert [p.label for p in a.phones] == ["sil", "AH0", "sil"]


# ---------------------------------------------------------------- IPA


ENGLISH_MFA = [  # english_mfa phones as the model writes them, and the CMU phoneme each becomes
    ("ɹ", "R"), ("ə", "AH0"), ("tʃ", "CH"), ("dʒ", "JH"), ("ɐ", "AH0"), ("ɾ", "D"), ("ʔ", "HH"),
    ("iː", "IY"), ("uː", "UW"), ("ɑː", "AA"), ("ɔː", "AO"), ("ɜː", "ER"), ("ɚ", "ER0"), ("ɝ", "ER"),
    ("aj", "AY"), ("aw", "AW"), ("ej", "EY"), ("ow", "OW"), ("ɔj", "OY"), ("əw", "OW"),
    ("pʰ", "P"), ("tʰ", "T"), ("kʰ", "K"), ("cʰ", "K"), ("tʲ", "T"), ("kʷ", "K"), ("ɟ", "G"), ("ɡ", "G"),
    ("ɫ", "L"), ("ɫ̩", "L"), ("n̩", "N"), ("m̩", "M"), ("ɾ̃", "N"), ("θ", "TH"), ("ð", "DH"), ("ʃ", "SH"),
    ("ʒ", "ZH"), ("ŋ", "NG"), ("j", "Y"), ("w", "W"), ("ç", "HH"), ("ɲ", "N"), ("ʎ", "L"), ("ɪ", "IH"),
    ("ʊ", "UH"), ("ɛ", "EH"), ("æ", "AE"), ("ʉ", "UW"), ("ɒ", "AA"), ("ʌ", "AH"), ("d̪", "D"), ("t̪", "T"),
    # tie bars and stress marks (praatio's examples and dictionary IPA)
    ("t͡ʃ", "CH"), ("d͜ʒ", "JH"), ("ˈæ", "AE1"), ("ˌɛ", "EH2"), ("ˈaɪ", "AY1"), ("oʊ", "OW"),
]


@pytest.mark.parametrize("label, phoneme", ENGLISH_MFA)
def test_the_english_ipa_table(label, phoneme):
    assert ipa.read_ipa(label) == (phoneme, False)


@pytest.mark.parametrize("label, phoneme", [
    ("x", "K"), ("ʁ", "HH"), ("y", "UW"), ("ɛ̃", "EH"), ("ts", "S"), ("β", "V"), ("ɸ", "F"), ("ʂ", "S"),
    ("ɯ", "IY"), ("ɓ", "B"), ("ʈ", "T"), ("ɻ", "R"), ("ɣ", "G"),
])
def test_other_ipa_is_read_through_its_features(label, phoneme):
    assert ipa.read_ipa(label) == (phoneme, True)


@pytest.mark.parametrize("label", ["A", "AA1", "x7", "kk", "?", "M", "sil"])
def test_what_is_not_one_ipa_phone(label):
    assert ipa.read_ipa(label) is None


def test_an_mfa_ipa_textgrid_loads_as_arpabet_without_a_note(tmp_path):
    a = read_alignment(_csv(tmp_path, "ipa.csv", ["", "m", "aj", "n", "ej", "m", "ɪ", "z", "ɹ", "ɐ", "tʃ", "spn"]))
    assert [p.label for p in a.phones] == ["sil", "M", "AY", "N", "EY", "M", "IH", "Z", "R", "AH0", "CH", "AH0"]
    assert a.label_set == "arpabet" and a.notes == ()


def test_a_foreign_ipa_file_says_what_was_approximated(tmp_path):
    a = read_alignment(_csv(tmp_path, "de.csv", ["", "b", "ʁ", "o", "x", "ə", "n"]))
    assert [p.label for p in a.phones] == ["sil", "B", "HH", "OW", "K", "AH0", "N"]
    assert len(a.notes) == 1 and "'ʁ' as HH" in a.notes[0] and "'x' as K" in a.notes[0]


def test_an_ipa_file_with_one_unknown_label_names_it_as_ipa(tmp_path):
    with pytest.raises(InputError) as e:
        read_alignment(_csv(tmp_path, "bad.csv", ["m", "ə", "ɹ", "Q9", "ɪ"]))
    assert "'Q9'" in str(e.value) and "IPA" in str(e.value) and e.value.line == 5


# ---------------------------------------------------------------- encodings


SPANISH_PGO = ("lipsync version 1\r\nmañana.wav\r\n24\r\n30\r\n1\r\n\tVoz 1\r\n\tmañana\r\n\t1\r\n\t\tmañana\r\n"
               "\t\t2\r\n\t\t20\r\n\t\t1\r\n\t\t\tmañana 2 20 3\r\n\t\t\t\t2 MBP\r\n\t\t\t\t8 AI\r\n"
               "\t\t\t\t14 etc\r\n")


def test_a_papagayo_file_saved_in_latin1_loads_with_a_note(tmp_path):
    path = tmp_path / "mañana.pgo"
    path.write_bytes(SPANISH_PGO.encode("cp1252"))
    a = read_alignment(path)
    assert [w.text for w in a.words] == ["mañana"]
    assert [p.label for p in a.phones] == ["rest", "MBP", "AI", "etc"]
    assert any("Windows-1252" in n for n in a.notes)


def test_cp1252_punctuation_is_read_as_windows_writes_it(tmp_path):
    path = tmp_path / "quotes.csv"
    path.write_bytes("start,end,phone,word\n0,0.1,M,\u201cma\u201d\n".encode("cp1252"))
    assert read_alignment(path).words[0].text == "\u201cma\u201d"


# ---------------------------------------------------------------- type-lenient numbers, MFA CSV/JSON


DATA = ROOT / "tests" / "data" / "alignments"


def test_rhubarb_json_with_times_written_as_strings(tmp_path):
    path = tmp_path / "blender.json"
    path.write_text('{"mouthCues": [{"start": "0.00", "end": "0.25", "value": "X"}, '
                    '{"start": "0.25", "end": " 0.5 ", "value": "B"}]}', encoding="utf-8")
    a = read_alignment(path)
    assert [(p.start, p.end, p.label) for p in a.phones] == [(0.0, 0.25, "X"), (0.25, 0.5, "B")]


def test_a_number_string_that_is_not_a_number_is_still_refused(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text('{"mouthCues": [{"start": "0,5", "end": 1, "value": "X"}]}', encoding="utf-8")
    with pytest.raises(InputError, match="should be a number"):
        read_alignment(path)


def _textgrid_phones():
    from viseme_editor.io.alignment import read_textgrid

    return read_textgrid(DATA / "mfa_my_name_is_not_baldy.TextGrid")


def test_mfa_csv_reads_the_phone_rows_and_keeps_the_words():
    a, tg = read_alignment(DATA / "mfa" / "mfa_my_name_is_not_baldy.csv"), _textgrid_phones()
    speech = [(p.label, p.start, p.end, p.word) for p in tg.phones if p.label != "sil"]
    assert [(p.label, p.start, p.end, p.word) for p in a.phones] == speech
    assert a.words == tg.words and a.speaker == "anna" and a.speakers == ("anna",)


def test_mfa_json_reads_like_the_textgrid_it_was_written_beside():
    a, tg = read_alignment(DATA / "mfa" / "mfa_my_name_is_not_baldy.json"), _textgrid_phones()
    assert [(p.label, p.start, p.end) for p in a.phones] == [(p.label, p.start, p.end) for p in tg.phones
                                                              if p.label != "sil"]
    assert a.words == tg.words and a.notes == ()


# ---------------------------------------------------------------- Praat chronological and binary


CHRONOLOGICAL = '''"Praat chronological TextGrid text file"
0 0.6   ! Time domain.
2   ! Number of tiers.
"IntervalTier" "words" 0 0.6
"IntervalTier" "phones" 0 0.6

! words:
1 0 0.1
""

! phones:
2 0 0.1
""

! words:
1 0.1 0.5
"my"

! phones:
2 0.1 0.25
"M"

! phones:
2 0.25 0.5
"AY1"

! words:
1 0.5 0.6
""

! phones:
2 0.5 0.6
""
'''


def test_a_chronological_textgrid(tmp_path):
    path = tmp_path / "chrono.TextGrid"
    path.write_text(CHRONOLOGICAL, encoding="utf-8")
    a = read_alignment(path)
    assert [(p.label, p.start, p.end, p.word) for p in a.phones] == [
        ("sil", 0, 0.1, ""), ("M", 0.1, 0.25, "my"), ("AY1", 0.25, 0.5, "my"), ("sil", 0.5, 0.6, "")]
    assert [w.text for w in a.words] == ["my"]


def _binary_text(text: str) -> bytes:
    import struct

    if all(ord(c) < 128 for c in text):
        return struct.pack(">h", len(text)) + text.encode("ascii")
    units = text.encode("utf-16-be")
    return struct.pack(">hH", -1, len(units) // 2) + units


def binary_textgrid(tiers: list[tuple[str, list[tuple[float, float, str]]]], xmax: float) -> bytes:
    """A binary TextGrid as Praat lays one out (written here from the published structure)."""
    import struct

    out = b"ooBinaryFile" + bytes([8]) + b"TextGrid" + struct.pack(">dd", 0.0, xmax) + b"\x01"
    out += struct.pack(">i", len(tiers))
    for name, items in tiers:
        out += bytes([12]) + b"IntervalTier" + _binary_text(name) + struct.pack(">ddi", 0.0, xmax, len(items))
        for xmin, xmax_, text in items:
            out += struct.pack(">dd", xmin, xmax_) + _binary_text(text)
    return out


def test_a_binary_textgrid_with_ipa_labels_in_utf16(tmp_path):
    path = tmp_path / "binary.TextGrid"
    path.write_bytes(binary_textgrid([
        ("words", [(0, 0.1, ""), (0.1, 0.5, "my"), (0.5, 0.6, "")]),
        ("phones", [(0, 0.1, ""), (0.1, 0.25, "m"), (0.25, 0.5, "aj"), (0.5, 0.6, "")]),
    ], 0.6))
    a = read_alignment(path)
    assert [(p.label, p.start, p.end, p.word) for p in a.phones] == [
        ("sil", 0, 0.1, ""), ("M", 0.1, 0.25, "my"), ("AY", 0.25, 0.5, "my"), ("sil", 0.5, 0.6, "")]
    path.write_bytes(binary_textgrid([("phones", [(0, 0.1, "ɹ"), (0.1, 0.2, "ə")])], 0.2))
    assert [p.label for p in read_alignment(path).phones] == ["R", "AH0"]


def test_a_truncated_binary_textgrid_is_refused_in_one_line(tmp_path):
    path = tmp_path / "cut.TextGrid"
    path.write_bytes(binary_textgrid([("phones", [(0, 0.1, "M"), (0.1, 0.2, "AA1")])], 0.2)[:-5])
    with pytest.raises(InputError, match="truncated") as e:
        read_alignment(path)
    assert "\n" not in str(e.value) and str(e.value).startswith(str(path))


# ---------------------------------------------------------------- speakers and voices


def test_the_speaker_is_chosen_by_name_or_index():
    default = read_alignment(DATA / "mfa_two_speakers.TextGrid")
    assert default.speakers == ("anna", "ben") and default.dropped_speakers == ("ben",)
    ben = read_alignment(DATA / "mfa_two_speakers.TextGrid", speaker="ben")
    assert ben.speaker == "ben" and ben.dropped_speakers == ("anna",)
    assert read_alignment(DATA / "mfa_two_speakers.TextGrid", speaker="2").phones == ben.phones
    assert read_alignment(DATA / "mfa_two_speakers.TextGrid", speaker="BEN").phones == ben.phones
    csv_ben = read_alignment(DATA / "mfa" / "mfa_two_speakers.csv", speaker="ben")
    assert csv_ben.speaker == "ben" and [w.text for w in csv_ben.words] == ["my", "name"]


@pytest.mark.parametrize("choice, problem", [("carl", "has no speaker 'carl'"), ("3", "has no speaker 3")])
def test_a_speaker_that_is_not_there_lists_the_speakers(choice, problem):
    with pytest.raises(InputError) as e:
        read_alignment(DATA / "mfa_two_speakers.TextGrid", speaker=choice)
    assert problem in str(e.value) and "1: 'anna'" in str(e.value) and "2: 'ben'" in str(e.value)


def test_an_ambiguous_speaker_prefix_lists_the_speakers(tmp_path):
    path = tmp_path / "three.csv"
    path.write_text("Begin,End,Label,Type,Speaker\n0,0.1,M,phones,anna\n0,0.1,B,phones,annabel\n"
                    "0,0.1,P,phones,ben\n", encoding="utf-8")
    with pytest.raises(InputError, match="ambiguous") as e:
        read_alignment(path, speaker="ann")
    assert "'annabel'" in str(e.value)
    assert read_alignment(path, speaker="anna").phones[0].label == "M"
    assert read_alignment(path, speaker="annab").phones[0].label == "B"


def test_a_format_without_speakers_refuses_a_speaker_other_than_the_first():
    read_alignment(DATA / "rhubarb_my_name_is_not_baldy.json", speaker="1")
    with pytest.raises(InputError, match="names no speakers"):
        read_alignment(DATA / "rhubarb_my_name_is_not_baldy.json", speaker="bob")


TWO_VOICES = ("lipsync version 1\nsay.wav\n12\n20\n2\n\tAlice\n\tma\n\t1\n\t\tma\n\t\t0\n\t\t6\n\t\t1\n"
              "\t\t\tma 0 6 2\n\t\t\t\t0 MBP\n\t\t\t\t3 AI\n\tBob\n\tfo\n\t1\n\t\tfo\n\t\t8\n\t\t14\n\t\t1\n"
              "\t\t\tfo 8 14 2\n\t\t\t\t8 FV\n\t\t\t\t11 O\n")


def test_papagayo_voices_frame_rate_and_the_recording_beside_it(tmp_path):
    (tmp_path / "say.wav").write_bytes(b"RIFF")
    path = tmp_path / "two.pgo"
    path.write_text(TWO_VOICES, encoding="utf-8")
    alice = read_alignment(path)
    assert alice.speakers == ("Alice", "Bob") and alice.speaker == "Alice" and alice.fps == 12
    assert alice.audio_path == str(tmp_path / "say.wav")
    bob = read_alignment(path, speaker="Bob")
    assert [p.label for p in bob.phones] == ["rest", "FV", "O"] and bob.phones[1].start == pytest.approx(8 / 12)


def test_the_recording_is_found_beside_a_moved_project_by_its_name(tmp_path):
    (tmp_path / "say.wav").write_bytes(b"RIFF")
    path = tmp_path / "moved.pgo"
    path.write_text(TWO_VOICES.replace("say.wav", "C:\\\\Users\\\\me\\\\Desktop\\\\say.wav"), encoding="utf-8")
    assert read_alignment(path).audio_path == str(tmp_path / "say.wav")
    path.write_text(TWO_VOICES.replace("say.wav", "elsewhere.wav"), encoding="utf-8")
    assert read_alignment(path).audio_path == ""


# ---------------------------------------------------------------- X-SAMPA


@pytest.mark.parametrize("label, phoneme", [
    ("@", "AH0"), ("{", "AE"), ("r\\", "R"), ("tS", "CH"), ("dZ", "JH"), ('"aI', "AY1"), ("e:", "EY"),
    ("p_h", "P"), ("n=", "N"), ("4", "D"), ("@`", "ER0"), ("S", "SH"), ("T", "TH"), ("D", "DH"), ("N", "NG"),
])
def test_the_xsampa_table(label, phoneme):
    from viseme_editor.io.alignment import xsampa

    assert xsampa.read_xsampa(label) == (phoneme, False)


def test_an_xsampa_file_loads_through_ipa(tmp_path):
    a = read_alignment(_csv(tmp_path, "xs.csv", ["sil", "m", "aI", "n", "eI", "m", "I", "z", "r\\", "@", "tS", "D", "x"]))
    assert [p.label for p in a.phones] == ["sil", "M", "AY", "N", "EY", "M", "IH", "Z", "R", "AH0", "CH", "DH", "K"]
    assert len(a.notes) == 1 and "X-SAMPA" in a.notes[0] and "'x' as K" in a.notes[0]


def test_an_arpabet_file_with_a_slip_is_not_read_as_xsampa(tmp_path):
    # S, T, D, N mean other sounds in X-SAMPA: without one of its own marks the file stays ARPAbet
    with pytest.raises(InputError) as e:
        read_alignment(_csv(tmp_path, "slip.csv", ["S", "T", "AA1", "D", "N", "Tx"]))
    assert "'Tx'" in str(e.value) and "ARPAbet" in str(e.value)
