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
