"""Property-based fuzzing of every alignment reader.

Random bytes, and the valid sample files mutated (byte flips, truncations, insertions, deletions,
numbers swapped for odd ones), go through every reader and through read_alignment. The only
exception allowed out is InputError; whatever is accepted must be a well-formed Alignment. A
deadline catches slow inputs and an alarm catches real hangs.
"""

from __future__ import annotations

import math
import os
import re
import signal
from contextlib import contextmanager
from datetime import timedelta
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from viseme_editor.core.errors import InputError
from viseme_editor.io.alignment import (
    read_alignment,
    read_csv,
    read_htk,
    read_pg2,
    read_pgo,
    read_pocketsphinx_json,
    read_rhubarb,
    read_rhubarb_json,
    read_rhubarb_tsv,
    read_rhubarb_xml,
    read_textgrid,
)
from viseme_editor.io.alignment import labels as L
from viseme_editor.io.alignment._common import MAX_TIME
from viseme_editor.core.alignment import LABEL_SETS, Alignment

DATA = Path(__file__).parent / "data" / "alignments"

READERS = {
    "textgrid": (read_textgrid, ["mfa_my_name_is_not_baldy.TextGrid", "short_my_name_is_not_baldy.TextGrid",
                                 "utf16le_my_name_is_not_baldy.TextGrid", "mfa_two_speakers.TextGrid"]),
    "htk": (read_htk, ["htk_my_name_is_not_baldy.lab", "htk_my_name_is_not_baldy.mlf"]),
    "rhubarb_tsv": (read_rhubarb_tsv, ["rhubarb_my_name_is_not_baldy.tsv"]),
    "rhubarb_json": (read_rhubarb_json, ["rhubarb_my_name_is_not_baldy.json"]),
    "rhubarb_xml": (read_rhubarb_xml, ["rhubarb_my_name_is_not_baldy.xml"]),
    "rhubarb": (read_rhubarb, ["rhubarb_my_name_is_not_baldy.tsv", "rhubarb_my_name_is_not_baldy.json",
                               "rhubarb_my_name_is_not_baldy.xml"]),
    "pgo": (read_pgo, ["papagayo_my_name_is_not_baldy.pgo"]),
    "pg2": (read_pg2, ["papagayo_ng_my_name_is_not_baldy.pg2", "papagayo_ng_cmu39.pg2"]),
    "pocketsphinx": (read_pocketsphinx_json, ["pocketsphinx_my_name_is_not_baldy.json"]),
    "csv": (read_csv, ["simple_my_name_is_not_baldy.csv"]),
}
ALL_SAMPLES = sorted({name for _, names in READERS.values() for name in names})
SAMPLE_BYTES = {name: (DATA / name).read_bytes() for name in ALL_SAMPLES}
EXTENSIONS = [".TextGrid", ".lab", ".mlf", ".tsv", ".txt", ".json", ".xml", ".pgo", ".pg2", ".csv", ""]

HANG_SECONDS = 10
# FUZZ_SCALE=50 runs fifty times as many examples (a longer campaign); the default keeps the file < 60 s.
SCALE = max(1, int(os.environ.get("FUZZ_SCALE", "1")))
FUZZ = settings(
    max_examples=40 * SCALE,
    deadline=timedelta(seconds=2),
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    derandomize=False,
)


@contextmanager
def _no_hang():
    """Fail (instead of hanging the run) if one read takes longer than HANG_SECONDS."""
    def _alarm(signum, frame):  # pragma: no cover - only on a real hang
        raise TimeoutError(f"a reader ran for more than {HANG_SECONDS} s")

    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(HANG_SECONDS)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def _check_alignment(a: Alignment) -> None:
    assert isinstance(a, Alignment)
    assert a.phones, "an accepted file has phones"
    assert a.label_set in LABEL_SETS
    prev_end = 0.0
    for p in a.phones:
        assert math.isfinite(p.start) and math.isfinite(p.end)
        assert 0.0 <= p.start < p.end <= MAX_TIME
        assert p.start >= prev_end - 1e-12, "phones are in order and do not overlap"
        assert L.canonical(p.label, a.label_set) == p.label, "labels are canonical"
        assert isinstance(p.word, str)
        prev_end = p.end
    for w in a.words:
        assert 0.0 <= w.start <= w.end <= MAX_TIME


def _run(reader, path: Path) -> None:
    with _no_hang():
        try:
            result = reader(path)
        except InputError as exc:
            assert str(exc).startswith(str(path)), str(exc)
            assert exc.problem
            return
    _check_alignment(result)


# ---------------------------------------------------------------- mutations

_ODD_NUMBERS = ["-1", "-0.5", "0", "1e308", "1e999", "nan", "inf", "99999999999999999999", "0.0000001", "",
                "1.5", "-", "1e", "00", "3", "12.", ".5", "9" * 400]


@st.composite
def mutated(draw, data: bytes) -> bytes:
    out = bytearray(data)
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["flip", "truncate", "insert", "delete", "number", "duplicate"]))
        n = len(out)
        if n == 0:
            out += draw(st.binary(min_size=1, max_size=20))
            continue
        i = draw(st.integers(0, n - 1))
        if kind == "flip":
            out[i] ^= draw(st.integers(1, 255))
        elif kind == "truncate":
            del out[i:]
        elif kind == "insert":
            out[i:i] = draw(st.binary(min_size=1, max_size=16) | st.sampled_from(
                [b"\n", b"\t", b'"', b"-", b"<!DOCTYPE x>", b"{", b"]", b"\xff\xfe", b"\x00", b"1e400"]))
        elif kind == "delete":
            del out[i:i + draw(st.integers(1, 40))]
        elif kind == "duplicate":
            j = min(n, i + draw(st.integers(1, 200)))
            out[j:j] = out[i:j]
        else:  # replace one number in the text by an odd one
            numbers = list(re.finditer(rb"-?\d+(?:\.\d+)?", bytes(out)))
            if numbers:
                m = draw(st.sampled_from(numbers))
                out[m.start():m.end()] = draw(st.sampled_from(_ODD_NUMBERS)).encode()
    return bytes(out)


def _write(folder: Path, name: str, data: bytes) -> Path:
    path = folder / name
    path.write_bytes(data)
    return path


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


# ---------------------------------------------------------------- tests


@pytest.mark.parametrize("kind", sorted(READERS))
@FUZZ
@given(data=st.binary(max_size=3000))
def test_random_bytes_through_each_reader(folder, kind, data):
    reader, _ = READERS[kind]
    _run(reader, _write(folder, f"random_{kind}.bin", data))


@pytest.mark.parametrize("kind", sorted(READERS))
@FUZZ
@given(data=st.data())
def test_mutated_samples_through_each_reader(folder, kind, data):
    reader, names = READERS[kind]
    name = data.draw(st.sampled_from(names))
    blob = data.draw(mutated(SAMPLE_BYTES[name]))
    _run(reader, _write(folder, f"mutated_{kind}{Path(name).suffix}", blob))


@settings(FUZZ, max_examples=150 * SCALE)
@given(data=st.data())
def test_mutated_samples_through_read_alignment(folder, data):
    name = data.draw(st.sampled_from(ALL_SAMPLES))
    blob = data.draw(mutated(SAMPLE_BYTES[name]))
    ext = data.draw(st.sampled_from([Path(name).suffix] + EXTENSIONS))
    _run(read_alignment, _write(folder, "mutated_any" + ext, blob))


@settings(FUZZ, max_examples=100 * SCALE)
@given(data=st.binary(max_size=3000), ext=st.sampled_from(EXTENSIONS))
def test_random_bytes_through_read_alignment(folder, data, ext):
    _run(read_alignment, _write(folder, "random_any" + ext, data))


@settings(FUZZ, max_examples=100 * SCALE)
@given(text=st.text(alphabet=st.sampled_from(list('0123456789.-+e \t\n,"<>{}[]:=!#/sil XABMPEtc')), max_size=400),
       ext=st.sampled_from(EXTENSIONS))
def test_structured_looking_text_through_read_alignment(folder, text, ext):
    _run(read_alignment, _write(folder, "text_any" + ext, text.encode()))


@pytest.mark.parametrize("name", ALL_SAMPLES)
def test_every_sample_passes_the_invariants(name):
    _check_alignment(read_alignment(DATA / name))
