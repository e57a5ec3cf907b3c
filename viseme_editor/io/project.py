"""Project files: versioned JSON, data only (nothing in a project is ever executed or imported).

    {"format": "viseme-editor-project", "version": 1,
     "audio": "take1.wav" | null,           # relative to the project file (absolute if on another drive)
     "label_set": "arpabet", "transcript": "...",
     "track": [{"time": 0.3, "label": "M", "dominance": 1.0, "overrides": {"jaw_open": 0.2},
                "sigma_scale": 1.0, "word": "my", "span": [0.27, 0.32]}, ...],  # span: optional
     "words": [{"start": 0.27, "end": 0.38, "text": "my"}, ...],
     "settings": {"fps": 30, "constraint": 1.0, "model": "spacetime", "overlay": null},
     "viseme_set": null | {...a custom viseme set object...},
     "snap_to_frames": true}                 # optional (true when missing)

Recovery files are the same document plus "recovery_of" (the project path, or null) and "saved_at".
Saves go through io.atomic.write_atomic (a temporary file beside the project, renamed into place:
a crash never leaves half a project). Every problem reading a file raises InputError naming the file and the field.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass
from typing import Any

from viseme_editor.core.errors import InputError
from viseme_editor.core.alignment import LABEL_SETS, Word
from viseme_editor.core.track import MODELS, DocumentState, SolveSettings, VisemeKey
from viseme_editor.io.atomic import write_atomic

FORMAT = "viseme-editor-project"
VERSION = 1
SUFFIX = ".vproj"
MAX_BYTES = 64 * 1024 * 1024


def is_project_file(path: str | os.PathLike[str]) -> bool:
    """True for the editor's project (and recovery) files: the .vproj suffix, or JSON whose head
    names the project format (a project saved as .json)."""
    p = os.fspath(path)
    if p.lower().endswith(SUFFIX):
        return True
    if not os.path.isfile(p):  # a pipe or a device would block the read below
        return False
    try:
        with open(p, "rb") as f:
            head = f.read(4096)
    except OSError:
        return False
    return head.lstrip()[:1] == b"{" and FORMAT.encode() in head


@dataclass(frozen=True)
class ProjectData:
    state: DocumentState
    audio_path: str | None  # absolute
    path: str
    recovery_of: str | None = None
    saved_at: float | None = None


def to_json(state: DocumentState, project_path: str, audio_path: str | None, *, recovery_of: str | None = None,
            recovery: bool = False) -> dict[str, Any]:
    audio = None
    if audio_path:
        base = os.path.dirname(os.path.abspath(project_path))
        try:
            audio = os.path.relpath(os.path.abspath(audio_path), base)
        except ValueError:  # another drive on Windows
            audio = os.path.abspath(audio_path)
        audio = audio.replace(os.sep, "/")
    s = state.settings
    doc: dict[str, Any] = {
        "format": FORMAT, "version": VERSION, "audio": audio, "label_set": state.label_set,
        "transcript": state.transcript,
        "track": [_key_json(k) for k in state.track],
        "words": [{"start": w.start, "end": w.end, "text": w.text} for w in state.words],
        "settings": {"fps": s.fps, "constraint": s.constraint, "model": s.model, "overlay": s.overlay},
        "viseme_set": None if state.viseme_set_json is None else json.loads(state.viseme_set_json),
        "snap_to_frames": state.snap_to_frames,
    }
    if recovery:
        doc["recovery_of"] = recovery_of
        doc["saved_at"] = time.time()
    return doc


def _key_json(k: VisemeKey) -> dict[str, Any]:
    out = {"time": k.time, "label": k.label, "dominance": k.dominance, "overrides": k.override_map,
           "sigma_scale": k.sigma_scale, "word": k.word}
    if k.span is not None:  # the phone the key came from (where a bilabial releases, where pauses lie)
        out["span"] = list(k.span)
    return out


def save_project(path: str, state: DocumentState, audio_path: str | None) -> None:
    write_atomic(path, json.dumps(to_json(state, path, audio_path), indent=1, allow_nan=False) + "\n")


def save_recovery(path: str, state: DocumentState, audio_path: str | None, recovery_of: str | None) -> None:
    doc = to_json(state, path, audio_path, recovery_of=recovery_of, recovery=True)
    write_atomic(path, json.dumps(doc, allow_nan=False))


# ----------------------------------------------------------------------------- reading


def load_project(path: str) -> ProjectData:
    label = os.fspath(path)
    if not os.path.exists(label):
        raise InputError(label, "project file not found")
    if os.path.isdir(label):
        raise InputError(label, "is a directory, not a project file")
    try:
        size = os.path.getsize(label)
        if size > MAX_BYTES:
            raise InputError(label, f"too large for a project file ({size} bytes)")
        with open(label, "rb") as f:
            raw = f.read()
    except OSError as e:
        raise InputError(label, f"cannot be read ({e.strerror or e})") from None
    if not raw.strip():
        raise InputError(label, "the file is empty")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InputError(label, "not a project file (not UTF-8 text)") from None

    def no_constants(name: str) -> Any:
        raise ValueError(f"{name} is not allowed")

    try:
        doc = json.loads(text, parse_constant=no_constants)
    except (json.JSONDecodeError, ValueError, RecursionError) as e:
        line = getattr(e, "lineno", None)
        raise InputError(label, f"not a valid project file (JSON error: {getattr(e, 'msg', e)})", line=line) from None
    return parse_project(doc, label)


def parse_project(doc: Any, label: str) -> ProjectData:
    def bad(where: str, problem: str) -> InputError:
        return InputError(label, f"{where}: {problem}")

    if not isinstance(doc, dict):
        raise InputError(label, "not a project file (expected a JSON object)")
    if doc.get("format") != FORMAT:
        raise InputError(label, f"not a viseme editor project (field 'format' is {doc.get('format')!r})")
    version = doc.get("version")
    if not isinstance(version, int) or isinstance(version, bool):
        raise bad("version", f"expected an integer, got {version!r}")
    if version > VERSION:
        raise bad("version", f"the project was written by a newer editor (version {version}; this one reads {VERSION})")
    if version < 1:
        raise bad("version", f"unknown version {version}")

    def num(v: Any, where: str, lo: float | None = None, hi: float | None = None) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise bad(where, f"expected a finite number, got {v!r}")
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            raise bad(where, f"must be in [{lo}, {hi}], got {v!r}")
        return float(v)

    def string(v: Any, where: str) -> str:
        if not isinstance(v, str):
            raise bad(where, f"expected a string, got {type(v).__name__}")
        return v

    def lst(v: Any, where: str) -> list:
        if not isinstance(v, list):
            raise bad(where, "expected a list")
        return v

    def span(v: Any, where: str) -> tuple[float, float] | None:
        if v is None:
            return None
        if not isinstance(v, list) or len(v) != 2:
            raise bad(f"{where}.span", "expected [start, end] (seconds)")
        start, end = num(v[0], f"{where}.span[0]", 0.0, 86400.0), num(v[1], f"{where}.span[1]", 0.0, 86400.0)
        if end < start:
            raise bad(f"{where}.span", "ends before it starts")
        return start, end

    label_set = string(doc.get("label_set", "arpabet"), "label_set")
    if label_set not in LABEL_SETS:
        raise bad("label_set", f"expected one of {', '.join(LABEL_SETS)}, got {label_set!r}")
    keys = []
    for i, k in enumerate(lst(doc.get("track", []), "track")):
        where = f"track[{i}]"
        if not isinstance(k, dict):
            raise bad(where, "expected an object")
        unknown = set(k) - {"time", "label", "dominance", "overrides", "sigma_scale", "word", "span"}
        if unknown:
            raise bad(where, f"unknown field(s) {', '.join(sorted(unknown))}")
        if "time" not in k or "label" not in k:
            raise bad(where, "needs 'time' and 'label'")
        overrides = k.get("overrides", {})
        if not isinstance(overrides, dict):
            raise bad(f"{where}.overrides", "expected an object {parameter: dominance}")
        ov = tuple((string(p, f"{where}.overrides"), num(v, f"{where}.overrides[{p!r}]", 0.0, 1.0))
                   for p, v in overrides.items())
        label_ = string(k["label"], f"{where}.label").strip()
        if not label_:
            raise bad(f"{where}.label", "empty label")
        keys.append(VisemeKey(time=num(k["time"], f"{where}.time", 0.0, 86400.0), label=label_,
                              dominance=num(k.get("dominance", 1.0), f"{where}.dominance", 0.0, 100.0),
                              overrides=ov, sigma_scale=num(k.get("sigma_scale", 1.0), f"{where}.sigma_scale", 1e-3, 1e3),
                              word=string(k.get("word", ""), f"{where}.word"), span=span(k.get("span"), where)))
    for i in range(1, len(keys)):
        if keys[i].time <= keys[i - 1].time:
            raise bad(f"track[{i}].time", f"visemes must be in increasing time ({keys[i].time} after {keys[i - 1].time})")
    words = []
    for i, w in enumerate(lst(doc.get("words", []), "words")):
        where = f"words[{i}]"
        if not isinstance(w, dict):
            raise bad(where, "expected an object")
        start, end = num(w.get("start"), f"{where}.start", 0.0), num(w.get("end"), f"{where}.end", 0.0)
        if end < start:
            raise bad(where, "ends before it starts")
        words.append(Word(start=start, end=end, text=string(w.get("text", ""), f"{where}.text")))
    raw_settings = doc.get("settings", {})
    if not isinstance(raw_settings, dict):
        raise bad("settings", "expected an object")
    model = raw_settings.get("model", "spacetime")
    overlay = raw_settings.get("overlay")
    if model not in MODELS:
        raise bad("settings.model", f"expected one of {', '.join(MODELS)}, got {model!r}")
    if overlay is not None and overlay not in MODELS:
        raise bad("settings.overlay", f"expected one of {', '.join(MODELS)} or null, got {overlay!r}")
    settings = SolveSettings(fps=num(raw_settings.get("fps", 30.0), "settings.fps", 1.0, 1000.0),
                             constraint=num(raw_settings.get("constraint", 1.0), "settings.constraint", 0.0, 1e6),
                             model=model, overlay=overlay)
    vs = doc.get("viseme_set")
    vs_json = None
    if vs is not None:
        if not isinstance(vs, dict):
            raise bad("viseme_set", "expected a viseme set object or null")
        from viseme_editor.visemes import parse_viseme_set

        try:
            parse_viseme_set(vs, source=f"{label} (viseme_set)")
        except InputError as e:
            raise InputError(label, f"viseme_set: {e.problem}") from None
        vs_json = json.dumps(vs, sort_keys=True)
    audio = doc.get("audio")
    audio_path = None
    if audio is not None:
        audio = string(audio, "audio")
        audio_path = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(label)), audio))
    recovery_of = doc.get("recovery_of")
    if recovery_of is not None:
        recovery_of = string(recovery_of, "recovery_of")
    saved_at = doc.get("saved_at")
    snap = doc.get("snap_to_frames", True)
    if not isinstance(snap, bool):
        raise bad("snap_to_frames", f"expected true or false, got {snap!r}")
    state = DocumentState(track=tuple(keys), words=tuple(words), label_set=label_set, settings=settings,
                          viseme_set_json=vs_json, transcript=string(doc.get("transcript", ""), "transcript"),
                          snap_to_frames=snap)
    return ProjectData(state=state, audio_path=audio_path, path=label, recovery_of=recovery_of,
                       saved_at=saved_at if isinstance(saved_at, (int, float)) else None)
