"""Viseme sets: the bundled data, label resolution, and validation errors that name file, viseme and field."""

from __future__ import annotations

import copy
import json
import shutil
from pathlib import Path

import pytest

from viseme_editor.core.errors import InputError
from viseme_editor.core.alignment import ARPABET, OCULUS, PRESTON_BLAIR, RHUBARB
from viseme_editor.visemes import (
    ARPABET_PHONEMES,
    ARPABET_VOWELS,
    bundled_path,
    load_parameter_space,
    load_viseme_set,
)

REPO = Path(__file__).resolve().parents[1]
VISEME_DIR = REPO / "resources" / "visemes"
REQUIRED_PARAMETERS = ("jaw_open", "lip_aperture", "lip_width", "lip_protrusion", "lower_lip_tuck", "tongue_tip")
BILABIALS = ("P", "B", "M")
TONGUE_ONLY = ("T", "D", "N", "L", "S", "Z", "K", "G", "NG", "HH", "Y", "R")
ROUNDED = ("UW", "UH", "OW", "AO", "W")
LIPS = ("lip_aperture", "lip_width", "upper_lip_raise")


@pytest.fixture(scope="module")
def vs():
    return load_viseme_set()


@pytest.fixture()
def default_doc():
    return json.loads((VISEME_DIR / "default.json").read_text(encoding="utf-8"))


def write(tmp_path: Path, doc, name: str = "my_set.json") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(doc), encoding="utf-8")
    return path


def load_error(path) -> str:
    with pytest.raises(InputError) as info:
        load_viseme_set(path)
    return str(info.value)


# ----------------------------------------------------------------------------- bundled data


def test_bundled_default_loads_from_the_repo_resources(vs):
    assert vs.name == "default"
    assert Path(str(bundled_path("default.json"))).resolve() == (VISEME_DIR / "default.json").resolve()
    assert set(vs.visemes) == set(ARPABET_PHONEMES) | {"sil"}
    assert len(ARPABET_PHONEMES) == 39


def test_parameter_space_has_required_meaningful_parameters():
    space = load_parameter_space()
    names = space.names
    assert set(REQUIRED_PARAMETERS) <= set(names)
    assert 8 <= len(names) <= 12
    for p in space.parameters:
        assert p.description and p.notes, p.name
        assert 0.0 <= p.rest <= 1.0
        assert p.accel_limit is not None and p.accel_limit > 0
        for lim in (p.rise_limit, p.fall_limit):
            assert lim is None or lim > 0
    by = {p.name: p for p in space.parameters}
    # the jaw is the slowest articulator, the tongue tip the fastest
    assert by["jaw_open"].accel_limit < by["lip_aperture"].accel_limit < by["tongue_tip"].accel_limit
    assert by["lip_aperture"].rest == 0.0  # closed mouth at rest


def test_every_viseme_has_notes_and_complete_distributions(vs):
    for name, v in vs.visemes.items():
        assert v.notes.strip(), name
        assert set(v.mean) == set(v.sigma) == set(v.dominance) == set(vs.parameter_names)
        for p in vs.parameter_names:
            assert 0 <= v.mean[p] <= 1 and v.sigma[p] >= 0 and 0 <= v.dominance[p] <= 1


def test_readme_documents_every_parameter_and_viseme_rule():
    text = (VISEME_DIR / "README.md").read_text(encoding="utf-8")
    for p in load_parameter_space().names:
        assert f"`{p}`" in text, p
    for word in ("Stress", "constraint", "Rhubarb", "Preston Blair", "Oculus", "schema_version"):
        assert word in text


def test_bilabials_close_the_lips_but_leave_the_jaw_free(vs):
    for ph in BILABIALS:
        v = vs.viseme_for(ph)
        assert v.bilabial
        assert v.mean["lip_aperture"] == 0.0
        assert v.sigma["lip_aperture"] <= 0.02
        assert v.dominance["lip_aperture"] >= 0.9
        assert v.dominance["jaw_open"] <= 0.3
    assert not any(v.bilabial for n, v in vs.visemes.items() if n not in BILABIALS)


def test_labiodentals_dominate_the_lower_lip_tuck(vs):
    for ph in ("F", "V"):
        v = vs.viseme_for(ph)
        assert v.mean["lower_lip_tuck"] >= 0.9 and v.dominance["lower_lip_tuck"] >= 0.9
        assert v.sigma["lower_lip_tuck"] <= 0.1
    others = [v.mean["lower_lip_tuck"] for n, v in vs.visemes.items() if n not in ("F", "V")]
    assert max(others) <= 0.1


def test_tongue_only_consonants_leave_the_lips_free(vs):
    for ph in TONGUE_ONLY:
        v = vs.viseme_for(ph)
        for p in LIPS:
            assert v.dominance[p] <= 0.15, (ph, p)
            assert v.sigma[p] >= 0.25, (ph, p)
        # R is the documented exception: English /r/ is produced with some lip rounding
        assert v.dominance["lip_protrusion"] <= (0.4 if ph == "R" else 0.15), ph
        assert v.sigma["lip_protrusion"] >= 0.25, ph


def test_rounded_vowels_and_w_dominate_protrusion(vs):
    spread = vs.viseme_for("IY")
    for ph in ROUNDED:
        v = vs.viseme_for(ph)
        assert v.dominance["lip_protrusion"] >= 0.8, ph
        assert v.mean["lip_protrusion"] >= 0.5 > spread.mean["lip_protrusion"], ph
        assert v.mean["lip_width"] < spread.mean["lip_width"], ph
    for ph in ("UW", "W"):
        assert vs.viseme_for(ph).mean["lip_protrusion"] >= 0.9


def test_aa_has_the_widest_jaw(vs):
    aa = vs.viseme_for("AA").mean["jaw_open"]
    assert aa == max(v.mean["jaw_open"] for v in vs.visemes.values())
    assert aa >= 0.75 and vs.viseme_for("AA").dominance["jaw_open"] >= 0.8
    assert aa > vs.viseme_for("IY").mean["jaw_open"] + 0.4


def test_dentals_show_the_tongue_and_velars_raise_the_back(vs):
    for ph in ("TH", "DH"):
        assert vs.viseme_for(ph).mean["tongue_out"] >= 0.7
    for ph in ("K", "G", "NG"):
        assert vs.viseme_for(ph).dominance["tongue_back"] >= 0.9
    for ph in ("T", "D", "N", "L"):
        assert vs.viseme_for(ph).dominance["tongue_tip"] >= 0.8


# ----------------------------------------------------------------------------- label resolution


@pytest.mark.parametrize("phoneme", ARPABET_PHONEMES)
def test_every_arpabet_phoneme_resolves_with_and_without_stress(vs, phoneme):
    plain = vs.viseme_for(phoneme)
    assert plain.name == phoneme and plain.stress is None and plain.label == phoneme
    assert vs.viseme_for(phoneme.lower()).name == phoneme
    if phoneme in ARPABET_VOWELS:
        for digit in "012":
            v = vs.viseme_for(phoneme + digit)
            assert v.name == phoneme and v.stress == int(digit) and v.label == phoneme + digit
            assert v.category == "vowel"
        assert vs.viseme_for(phoneme.lower() + "1").name == phoneme


def test_stress_scales_jaw_and_aperture_of_vowels_only(vs):
    plain, primary, secondary, unstressed = (vs.viseme_for(x) for x in ("AA", "AA1", "AA2", "AA0"))
    for p in ("jaw_open", "lip_aperture"):
        assert unstressed.mean[p] < plain.mean[p] < secondary.mean[p] < primary.mean[p] <= 1.0
        rest = vs.parameter(p).rest
        assert primary.mean[p] == pytest.approx(rest + (plain.mean[p] - rest) * 1.1)
    for p in set(vs.parameter_names) - {"jaw_open", "lip_aperture"}:
        assert primary.mean[p] == plain.mean[p]
    assert primary.sigma == plain.sigma and primary.dominance == plain.dominance
    # the stored viseme is untouched
    assert vs.visemes["AA"].mean["jaw_open"] == plain.mean["jaw_open"]
    # a digit on a consonant is kept but does not change the shape
    t1 = vs.viseme_for("T1")
    assert t1.name == "T" and t1.stress == 1 and t1.mean == vs.viseme_for("T").mean


@pytest.mark.parametrize("label", ["sil", "SIL", "sp", "spn", "pau", "<sil>", "_", ""])
def test_silence_labels(vs, label):
    assert vs.viseme_for(label).name == "sil"


@pytest.mark.parametrize("label,name", [("AX", "AH"), ("ax0", "AH"), ("AXR", "ER"), ("DX", "D"), ("EM", "M"),
                                        ("EN", "N"), ("EL", "L"), ("IX", "IH"), ("UX", "UW"), ("HV", "HH")])
def test_extended_arpabet_aliases(vs, label, name):
    assert vs.viseme_for(label).name == name


RHUBARB_EXPECT = {"A": "M", "B": "S", "C": "EH", "D": "AA", "E": "AO", "F": "UW", "G": "F", "H": "L", "X": "sil"}
PRESTON_EXPECT = {"AI": "AA", "E": "EH", "O": "OW", "U": "UW", "etc": "T", "FV": "F", "L": "L", "MBP": "M",
                  "WQ": "W", "rest": "sil"}
OCULUS_EXPECT = {"sil": "sil", "PP": "P", "FF": "F", "TH": "TH", "DD": "D", "kk": "K", "CH": "CH", "SS": "S",
                 "nn": "N", "RR": "R", "aa": "AA", "E": "EH", "ih": "IH", "oh": "OW", "ou": "UW"}


@pytest.mark.parametrize("label_set,expect", [(RHUBARB, RHUBARB_EXPECT), (PRESTON_BLAIR, PRESTON_EXPECT),
                                              (OCULUS, OCULUS_EXPECT)])
def test_other_label_sets_resolve(vs, label_set, expect):
    assert set(vs.labels(label_set)) == set(expect)
    for label, name in expect.items():
        v = vs.viseme_for(label, label_set)
        assert v.name == name and v.label == label
        assert vs.viseme_for(label.lower(), label_set).name == name
        assert vs.viseme_for(label.upper(), label_set).name == name


def test_shape_sets_carry_the_phonetic_properties(vs):
    assert vs.viseme_for("A", RHUBARB).bilabial
    assert vs.viseme_for("MBP", PRESTON_BLAIR).bilabial
    assert vs.viseme_for("PP", OCULUS).bilabial
    assert vs.viseme_for("G", RHUBARB).mean["lower_lip_tuck"] >= 0.9
    assert vs.viseme_for("viseme_aa", OCULUS).name == "AA"
    assert vs.viseme_for("viseme_PP", OCULUS).name == "P"
    assert vs.viseme_for("X", RHUBARB).is_silence


@pytest.mark.parametrize("label,label_set", [("QQ", ARPABET), ("AA7", ARPABET), ("1", ARPABET), ("Z", RHUBARB),
                                             ("MB", PRESTON_BLAIR), ("xx", OCULUS)])
def test_unknown_labels_raise_input_error_naming_the_label(vs, label, label_set):
    with pytest.raises(InputError) as info:
        vs.viseme_for(label, label_set)
    assert repr(label) in str(info.value) and label_set in str(info.value)


def test_unknown_label_set(vs):
    with pytest.raises(InputError, match="unknown label set 'klingon'"):
        vs.viseme_for("A", "klingon")


# ----------------------------------------------------------------------------- user sets


def test_a_copied_and_edited_set_loads_on_its_own(tmp_path, default_doc):
    default_doc["name"] = "mine"
    default_doc["visemes"]["AA"]["parameters"]["jaw_open"]["mean"] = 0.95
    default_doc["visemes"]["smirk"] = copy.deepcopy(default_doc["visemes"]["EH"])
    path = write(tmp_path, default_doc)  # parameters.json is not beside it: the bundled one is used
    s = load_viseme_set(path)
    assert s.name == "mine" and s.source == str(path)
    assert s.viseme_for("AA").mean["jaw_open"] == 0.95
    assert s.viseme_for("smirk").name == "smirk"
    assert s.viseme_for("D", RHUBARB).mean["jaw_open"] == 0.95  # bundled maps point into the user's set


def test_user_parameter_space_and_label_map_beside_the_set(tmp_path, default_doc):
    space = json.loads((VISEME_DIR / "parameters.json").read_text())
    space["parameters"][0]["accel_limit"] = 55.0
    (tmp_path / "parameters.json").write_text(json.dumps(space))
    (tmp_path / "my_rhubarb.json").write_text(json.dumps(
        {"schema_version": 1, "label_set": "rhubarb", "labels": {"A": "P", "X": {"viseme": "sil"}}}))
    default_doc["label_maps"] = {"rhubarb": "my_rhubarb.json"}
    s = load_viseme_set(write(tmp_path, default_doc))
    assert s.parameter("jaw_open").accel_limit == 55.0
    assert s.viseme_for("A", RHUBARB).name == "P"
    with pytest.raises(InputError):
        s.viseme_for("D", RHUBARB)
    assert s.viseme_for("PP", OCULUS).name == "P"  # the other bundled maps stay


def test_inline_parameter_space(tmp_path):
    doc = {
        "schema_version": 1,
        "parameter_space": {"parameters": [{"name": "open", "rest": 0.0, "accel_limit": 100.0}]},
        "visemes": {
            "sil": {"category": "silence", "parameters": {"open": {"mean": 0, "sigma": 0.3, "dominance": 0.3}}},
            "AA": {"category": "vowel", "parameters": {"open": {"mean": 0.9, "sigma": 0.1, "dominance": 0.9}}},
            "UW": {"category": "vowel", "parameters": {"open": {"mean": 0.2, "sigma": 0.1, "dominance": 0.9}}},
            "M": {"category": "consonant", "bilabial": True,
                  "parameters": {"open": {"mean": 0, "sigma": 0.01, "dominance": 1}}},
        },
        "label_maps": {name: {"labels": {}} for name in (RHUBARB, PRESTON_BLAIR, OCULUS)},
    }
    s = load_viseme_set(write(tmp_path, doc))
    assert s.parameter_names == ("open",)
    assert s.viseme_for("aa1").mean["open"] == 0.9  # no stress block: no scaling
    assert s.name == "my_set"


# ----------------------------------------------------------------------------- validation errors


def _edit(doc, viseme, parameter, field, value):
    doc["visemes"][viseme]["parameters"][parameter][field] = value
    return doc


@pytest.mark.parametrize("mutate,words", [
    (lambda d: d["visemes"]["AA"]["parameters"].pop("jaw_open"), ["'AA'", "missing parameter", "'jaw_open'"]),
    (lambda d: _edit(d, "AA", "jaw_open", "sigma", -0.1), ["'AA'", "'jaw_open'", "'sigma'", ">= 0"]),
    (lambda d: _edit(d, "IY", "lip_width", "dominance", 1.5), ["'IY'", "'lip_width'", "'dominance'", "<= 1"]),
    (lambda d: _edit(d, "IY", "lip_width", "dominance", -0.2), ["'IY'", "'lip_width'", "'dominance'", ">= 0"]),
    (lambda d: _edit(d, "T", "tongue_tip", "mean", 1.2), ["'T'", "'tongue_tip'", "'mean'", "<= 1"]),
    (lambda d: d["visemes"]["M"]["parameters"].update({"jaw_opn": {"mean": 0, "sigma": 0, "dominance": 0}}),
     ["'M'", "unknown parameter", "'jaw_opn'", "jaw_open"]),
    (lambda d: _edit(d, "AA", "jaw_open", "mean", "0.8"), ["'AA'", "'jaw_open'", "'mean'", "expected a number",
                                                            "a string"]),
    (lambda d: _edit(d, "AA", "jaw_open", "mean", True), ["'AA'", "'jaw_open'", "'mean'", "expected a number"]),
    (lambda d: _edit(d, "AA", "jaw_open", "dominance", None), ["'AA'", "'jaw_open'", "'dominance'",
                                                                "expected a number"]),
    (lambda d: d["visemes"]["AA"]["parameters"]["jaw_open"].pop("sigma"), ["'AA'", "'jaw_open'",
                                                                           "missing field 'sigma'"]),
    (lambda d: d["visemes"]["AA"]["parameters"]["jaw_open"].update({"sigmaa": 0.1}),
     ["'AA'", "'jaw_open'", "unknown field 'sigmaa'"]),
    (lambda d: d["visemes"]["AA"]["parameters"].update({"jaw_open": [0.8, 0.1, 0.8]}),
     ["'AA'", "'jaw_open'", "expected an object", "a list"]),
    (lambda d: d["visemes"]["AA"].update({"category": "vowl"}), ["'AA'", "'category'", "vowel"]),
    (lambda d: d["visemes"]["AA"].update({"bilabial": "yes"}), ["'AA'", "'bilabial'", "true or false"]),
    (lambda d: d["visemes"]["AA"].update({"colour": "red"}), ["'AA'", "unknown field 'colour'"]),
    (lambda d: d["visemes"]["AA"].pop("parameters"), ["'AA'", "missing field 'parameters'"]),
    (lambda d: d["visemes"].update({"AA": 3}), ["'AA'", "expected an object"]),
    (lambda d: d.update({"schema_version": 2}), ["schema_version", "unknown schema version 2"]),
    (lambda d: d.update({"schema_version": "1"}), ["schema_version", "unknown schema version"]),
    (lambda d: d.pop("schema_version"), ["missing field 'schema_version'"]),
    (lambda d: d.pop("visemes"), ["missing field 'visemes'"]),
    (lambda d: d.update({"visemes": []}), ["'visemes'", "expected an object"]),
    (lambda d: d.update({"vissemes": {}}), ["unknown field 'vissemes'"]),
    (lambda d: d["aliases"].update({"AX": "SCHWA"}), ["alias 'AX'", "'SCHWA'", "not in the set"]),
    (lambda d: d["stress"]["factors"].update({"3": 1.2}), ["stress", "'factors'", "'3'"]),
    (lambda d: d["stress"].update({"parameters": ["jaw"]}), ["stress", "unknown parameter", "jaw"]),
    (lambda d: d.update({"parameter_space": "nowhere.json"}), ["'parameter_space'", "'nowhere.json'", "not found"]),
    (lambda d: d.update({"label_maps": {"rhubarb": {"labels": {"A": "MM"}}}}), ["'rhubarb'", "label 'A'",
                                                                                  "'MM'", "not in the set"]),
])
def test_validation_errors_name_file_viseme_and_field(tmp_path, default_doc, mutate, words):
    mutate(default_doc)
    path = write(tmp_path, default_doc)
    message = load_error(path)
    assert message.startswith(str(path) + ": "), message
    for w in words:
        assert w in message, (w, message)
    assert "\n" not in message


def test_missing_bundled_map_target_names_the_map_file(tmp_path, default_doc):
    del default_doc["visemes"]["UW"]
    default_doc["aliases"].pop("UX")
    message = load_error(write(tmp_path, default_doc))
    assert "rhubarb.json" in message and "label 'F'" in message and "'UW'" in message


@pytest.mark.parametrize("content,words", [
    (b'{"schema_version": 1, "visemes": {', ["invalid JSON", "line 1"]),
    (b'{"schema_version": 1,\n "visemes": {}\n  "x": 1}', ["invalid JSON", "line 3"]),
    (b"", ["invalid JSON"]),
    (b"\xff\xfe\x00garbage\x00\x01", ["invalid JSON", "not UTF-8"]),
    (b'{"schema_version": 1, "schema_version": 1, "visemes": {}}', ["duplicate key 'schema_version'"]),
    (b'{"schema_version": 1, "visemes": {"AA": {"category": "vowel", "parameters": {"jaw_open": '
     b'{"mean": NaN, "sigma": 0, "dominance": 0}}}}}', ["NaN"]),
    (b"[1, 2, 3]", ["expected an object", "a list"]),
])
def test_invalid_files(tmp_path, content, words):
    path = tmp_path / "broken.json"
    path.write_bytes(content)
    message = load_error(path)
    assert message.startswith(str(path)), message
    for w in words:
        assert w in message, (w, message)


def test_missing_file_and_directory(tmp_path):
    assert "file not found" in load_error(tmp_path / "none.json")
    assert str(tmp_path / "none.json") in load_error(tmp_path / "none.json")
    assert "directory" in load_error(tmp_path)


@pytest.mark.parametrize("mutate,words", [
    (lambda s: s["parameters"][0].update({"accel_limit": -5}), ["parameter 'jaw_open'", "'accel_limit'", "> 0"]),
    (lambda s: s["parameters"][1].update({"rest": 2}), ["parameter 'lip_aperture'", "'rest'", "<= 1"]),
    (lambda s: s["parameters"][1].pop("rest"), ["parameter 'lip_aperture'", "missing field 'rest'"]),
    (lambda s: s["parameters"][2].update({"name": "jaw_open"}), ["parameter 'jaw_open'", "duplicate"]),
    (lambda s: s["parameters"][2].update({"name": "lip width"}), ["parameters[2]", "'name'", "identifier"]),
    (lambda s: s["parameters"][2].update({"fall_limit": "fast"}), ["'lip_width'", "'fall_limit'", "a number"]),
    (lambda s: s.update({"schema_version": 9}), ["schema_version", "unknown schema version 9"]),
])
def test_parameter_space_errors_name_file_parameter_and_field(tmp_path, default_doc, mutate, words):
    space = json.loads((VISEME_DIR / "parameters.json").read_text())
    mutate(space)
    (tmp_path / "parameters.json").write_text(json.dumps(space))
    message = load_error(write(tmp_path, default_doc))
    assert message.startswith(str(tmp_path / "parameters.json") + ": "), message
    for w in words:
        assert w in message, (w, message)


def test_bundled_files_are_valid_json_with_schema_version():
    for path in VISEME_DIR.glob("*.json"):
        doc = json.loads(path.read_text(encoding="utf-8"))
        assert doc["schema_version"] == 1, path


def test_copy_of_the_whole_folder_loads(tmp_path):
    for path in VISEME_DIR.glob("*.json"):
        shutil.copy(path, tmp_path / path.name)
    s = load_viseme_set(tmp_path / "default.json")
    assert s.space.source == str(tmp_path / "parameters.json")
    assert s.viseme_for("MBP", PRESTON_BLAIR).name == "M"


def test_sets_and_visemes_are_hashable(vs):
    assert {vs: 1}[vs] == 1
    assert hash(vs.viseme_for("AA1")) == hash(vs.viseme_for("AA1"))
    assert vs.viseme_for("AA1") == vs.viseme_for("aa1".upper())
    with pytest.raises(TypeError):
        vs.visemes["AA"].mean["jaw_open"] = 0.1  # type: ignore[index]


def test_readme_parameter_table_matches_parameters_json():
    text = (VISEME_DIR / "README.md").read_text(encoding="utf-8")
    rows = {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 6 and cells[0].startswith("`") and cells[0].endswith("`"):
            rows[cells[0].strip("`")] = cells
    space = load_parameter_space()
    assert set(rows) == set(space.names)
    for p in space.parameters:
        _, _, _, rest, accel, rise_fall = rows[p.name]
        rise, fall = (float(x) for x in rise_fall.split("/"))
        assert (float(rest), float(accel), rise, fall) == (p.rest, p.accel_limit, p.rise_limit, p.fall_limit), p.name


def test_loading_sets_needs_neither_qt_nor_the_solver():
    import subprocess
    import sys

    code = ("import sys; from viseme_editor.visemes import load_viseme_set; load_viseme_set(); "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('PySide6', 'solver', 'pyqtgraph')))")
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr


def test_rounded_sounds_and_unspecified_consonants_are_as_the_readme_says(vs):
    """The builder's anticipatory rounding keys on the data (resources/visemes/README.md, "Anticipatory
    lip rounding"): which sounds are rounded, and which consonants leave rounding unspecified."""
    from viseme_editor.visemes.builder import ROUNDING_PARAMETERS, SPECIFIED_DOMINANCE, is_rounded

    rounded = {name for name, v in vs.visemes.items() if is_rounded(v)}
    assert rounded == {"UW", "UH", "OW", "AO", "OY", "W", "SH", "ZH", "CH", "JH"}
    specified = {name for name, v in vs.visemes.items() if v.category == "consonant"
                 and any(v.dominance[p] >= SPECIFIED_DOMINANCE for p in ROUNDING_PARAMETERS)}
    assert specified == {"W", "SH", "ZH", "CH", "JH"}
    text = (VISEME_DIR / "README.md").read_text(encoding="utf-8")
    assert "UW UH OW AO OY, W and SH ZH CH JH" in text and "all consonants but SH ZH CH JH W" in text


def test_stress_on_a_set_restricted_to_some_parameters(vs):
    """A set whose space keeps only some parameters (the editor's partial rebuilds) still resolves
    stressed vowels: the stress rule applies to the parameters it has (was a KeyError on jaw_open)."""
    from dataclasses import replace

    assert "jaw_open" in vs.stress_parameters
    lips = replace(vs, space=replace(vs.space, parameters=tuple(p for p in vs.space.parameters
                                                                  if p.name in ("lip_width", "lip_protrusion"))))
    full, part = vs.viseme_for("AA1"), lips.viseme_for("AA1")
    assert part.stress == 1 and part.label == "AA1"
    for name in ("lip_width", "lip_protrusion"):
        assert part.mean[name] == full.mean[name]


@pytest.mark.parametrize("name", ["rhubarb.json", "preston_blair.json"])
def test_a_label_map_loaded_as_a_set_says_what_it_is(name):
    from viseme_editor.visemes.viseme_set import load_viseme_set

    path = Path(__file__).resolve().parent.parent / "resources" / "visemes" / name
    with pytest.raises(InputError) as e:
        load_viseme_set(path)
    assert name in str(e.value) and "label map" in str(e.value) and "not a viseme set" in str(e.value)
