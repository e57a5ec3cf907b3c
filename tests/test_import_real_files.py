"""Real files from public projects (tests/data/alignments/real, see SOURCES.md there): each loads with
exactly the phones, words and times of its source, read here by a small parser of the test's own
(not the product's), or is refused in one line that names the file and says why."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from viseme_editor.core.errors import InputError
from viseme_editor.io.alignment import read_alignment

REAL = Path(__file__).parent / "data" / "alignments" / "real"

# What each phone symbol in these files is read as (the documented IPA table and TIMIT forms),
# written out here so that a change of the product's tables shows up as a failure.
EXPECTED_LABEL = {
    # english_mfa IPA
    "m": "M", "ɑ": "AA", "n": "N", "tʲ": "T", "ɹ": "R", "i": "IY", "ɒ": "AA", "ɫ": "L", "f": "F", "s": "S",
    "t": "T", "ə": "AH0", "l": "L", "aj": "AY", "ɚ": "ER0",
    # Spanish IPA (the table, and β x by their features)
    "c": "K", "e": "EY", "ð": "DH", "o": "OW", "d̪": "D", "t̪": "T", "a": "AA", "β": "V", "p": "P", "u": "UW",
    "k": "K", "x": "K", "ɲ": "N", "ɾ": "D", "b": "B", "spn": "AH0",
    # Festival/HTK lower-case ARPAbet
    "pau": "sil", "ao": "AO", "ih": "IH", "z": "Z", "iy": "IY", "w": "W", "er": "ER", "dh": "DH", "ax": "AH0",
    "g": "G", "ah": "AH", "v": "V",
}
SILENT = {"", "sil", "sp", "SIL", "pau"}


def _expected_label(label: str) -> str:
    if label in SILENT:
        return "sil"
    return EXPECTED_LABEL.get(label, label)  # ARPAbet as written (pocketsphinx's upper case)


# ---------------------------------------------------------------- independent readers


_INTERVAL = re.compile(r'intervals \[\d+\]:\s*xmin = (\S+)\s*xmax = (\S+)\s*text = "((?:[^"]|"")*)"')


def long_textgrid_tiers(path: Path) -> dict[str, list[tuple[float, float, str]]]:
    """Tier name -> intervals of a long-format TextGrid, by regular expressions over its text."""
    text = path.read_text(encoding="utf-8")
    tiers = {}
    for block in re.split(r"\n\s*item \[\d+\]:\n", text)[1:]:
        name = re.search(r'name = "([^"]*)"', block).group(1)
        tiers[name] = [(float(a), float(b), t.replace('""', '"')) for a, b, t in _INTERVAL.findall(block)]
    return tiers


def htk_rows(path: Path) -> list[tuple[float, float, str]]:
    rows = []
    for line in path.read_text().splitlines():
        start, end, label = line.split()[:3]
        rows.append((int(start) / 1e7, int(end) / 1e7, label))
    return rows


def pocketsphinx_rows(path: Path) -> tuple[list[tuple[float, float, str]], list[tuple[float, float, str]]]:
    utt = json.loads(path.read_text())
    phones, words = [], []
    for w in utt["w"]:
        if not w["t"].startswith("<"):
            words.append((w["b"], w["b"] + w["d"], re.sub(r"\(\d+\)$", "", w["t"])))
        phones += [(p["b"], p["b"] + p["d"], p["t"]) for p in w["w"]]
    return phones, words


def _loaded(a) -> list[tuple[float, float, str]]:
    return [(p.start, p.end, p.label) for p in a.phones]


def _expected(rows) -> list[tuple[float, float, str]]:
    return [(pytest.approx(s, abs=1e-9), pytest.approx(e, abs=1e-9), _expected_label(lab)) for s, e, lab in rows]


# ---------------------------------------------------------------- files that load


@pytest.mark.parametrize("name", ["mfa_michael.TextGrid", "mfa_spanish_mls_es_8882_10139_000000.TextGrid"])
def test_mfa_ipa_textgrids_load_with_their_phones_words_and_times(name):
    tiers = long_textgrid_tiers(REAL / name)
    a = read_alignment(REAL / name)
    assert _loaded(a) == _expected(tiers["phones"])
    assert [(w.start, w.end, w.text) for w in a.words] == [w for w in tiers["words"] if w[2]]
    assert a.label_set == "arpabet"


def test_the_spanish_file_names_what_its_features_approximated():
    a = read_alignment(REAL / "mfa_spanish_mls_es_8882_10139_000000.TextGrid")
    assert len(a.notes) == 1 and "'β' as V" in a.notes[0] and "'x' as K" in a.notes[0]
    assert [p.word for p in a.phones if p.label == "AH0" and p.end - p.start > 0.5] == ["apoyándose", "abalanzarse"]


def test_the_english_mfa_file_loads_without_a_note():
    assert read_alignment(REAL / "mfa_michael.TextGrid").notes == ()


def test_a_pocketsphinx_phone_alignment_loads_with_its_phones_words_and_times():
    phones, words = pocketsphinx_rows(REAL / "pocketsphinx_sense_and_sensibility_0870.phone.json")
    a = read_alignment(REAL / "pocketsphinx_sense_and_sensibility_0870.phone.json")
    assert _loaded(a) == _expected(phones)
    assert [(w.start, w.end, w.text) for w in a.words] == [
        (pytest.approx(s), pytest.approx(e), t) for s, e, t in words]
    assert a.notes == ()


def test_an_htk_label_from_festival_loads_with_its_phones_and_times():
    rows = htk_rows(REAL / "merlin_testutt_001.lab")
    a = read_alignment(REAL / "merlin_testutt_001.lab")
    assert _loaded(a) == _expected(rows) and a.notes == ()


# ---------------------------------------------------------------- files refused in one line


@pytest.mark.parametrize("name, why", [
    ("mfa_61-70968-0000.TextGrid", "unknown phone label 'HE BEGAN A CONFUSED COMPLAINT AGAINST...'"),
    ("praatio_mary.TextGrid", "unknown phone label 'AH0L' (interval 15 of tier 'phone')"),
    ("praatio_bobby_phones.TextGrid", "unknown phone label 'PT' (interval 8 of tier 'phone')"),
])
def test_files_that_hold_no_readable_phones_are_refused_in_one_line(name, why):
    with pytest.raises(InputError) as e:
        read_alignment(REAL / name)
    message = str(e.value)
    assert message.startswith(str(REAL / name)) and why in message and "\n" not in message


def test_every_file_here_is_listed_in_sources_and_tested():
    listed = set(re.findall(r"^\| ([^ |]+) \|", (REAL / "SOURCES.md").read_text(), re.M)) - {"file", "---"}
    files = {p.name for p in REAL.iterdir() if p.name != "SOURCES.md"}
    assert listed == files
    tested = Path(__file__).read_text()
    assert all(name in tested for name in files)
