"""A mouth-shape name typed as a key label on a phoneme (ARPAbet) track maps through the viseme set."""

from __future__ import annotations

from pathlib import Path

import pytest

from qt_conftest import *  # noqa: F401,F403 - fixtures
from viseme_editor.core.errors import InputError
from viseme_editor.visemes import load_viseme_set


@pytest.fixture(scope="module")
def vs():
    return load_viseme_set()


@pytest.mark.parametrize("label, shape_set", [
    ("MBP", "preston_blair"), ("mbp", "preston_blair"), ("FV", "preston_blair"), ("etc", "preston_blair"),
    ("WQ", "preston_blair"), ("AI", "preston_blair"), ("rest", "preston_blair"), ("O", "preston_blair"),
    ("PP", "oculus"), ("kk", "oculus"), ("X", "rhubarb"), ("A", "rhubarb"), ("C", "rhubarb"), ("H", "rhubarb"),
])
def test_a_mouth_shape_name_resolves_as_its_shape_set_maps_it(vs, label, shape_set):
    expected = vs.viseme_for(label, shape_set)
    got = vs.viseme_for(label, "arpabet")
    assert got.name == expected.name and got.label == label


@pytest.mark.parametrize("label", ["B", "D", "F", "G", "L", "AA1", "M"])
def test_phoneme_names_keep_their_phoneme(vs, label):
    assert vs.viseme_for(label, "arpabet").name == label.rstrip("012")


def test_a_label_that_is_neither_is_still_refused(vs):
    with pytest.raises(InputError, match="no viseme for label 'QQQ'"):
        vs.viseme_for("QQQ", "arpabet")


def test_relabelling_a_phoneme_key_with_a_shape_name(qapp):
    from viseme_editor.model.document import Document
    from viseme_editor.pipeline.document import load_document

    doc = Document()
    doc.load(load_document(Path(__file__).parent / "data" / "alignments" / "mfa_my_name_is_not_baldy.TextGrid").state)
    assert doc.label_set == "arpabet"
    doc.relabel([1], "MBP")
    assert doc.track[1].label == "MBP" and doc.viseme_set.viseme_for("MBP").name == "M"
    with pytest.raises(InputError):
        doc.relabel([1], "QQQ")
