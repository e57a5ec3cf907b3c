"""Mouth-parameter spaces and viseme sets: JSON data files, validated on load.

A viseme set (schema_version 1) is a JSON object:

    {
      "schema_version": 1,
      "name": "default",
      "parameter_space": "parameters.json",          # optional: file name or inline object
      "stress": {"parameters": [...], "factors": {"0": 0.9, "1": 1.1, "2": 1.05}},   # optional
      "aliases": {"AX": "AH", "SP": "sil", ...},       # optional: extra ARPAbet labels
      "label_maps": {"rhubarb": "rhubarb.json", ...},  # optional: overrides the bundled maps
      "visemes": {
        "AA": {"category": "vowel", "bilabial": false, "notes": "...",
               "parameters": {"jaw_open": {"mean": 0.8, "sigma": 0.1, "dominance": 0.85}, ...}},
        ...
      }
    }

Every viseme must give mean (0..1), sigma (>= 0) and dominance (0..1) for every parameter of the
space. Relative file names are looked up beside the set file first, then among the bundled files
(so a copied default.json works on its own). Every problem raises `InputError` whose message names
the file, the viseme (or parameter, or label) and the field.
"""

from __future__ import annotations

import json
import math
import os
import re
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping

from viseme_editor.core.errors import InputError
from viseme_editor.core.alignment import ARPABET, LABEL_SETS, OCULUS, PRESTON_BLAIR, RHUBARB

SCHEMA_VERSION = 1
SILENCE = "sil"
CATEGORIES = ("vowel", "consonant", "silence")

# The 39 CMU dictionary phonemes (stress digits go on the 15 vowels).
ARPABET_PHONEMES = (
    "AA", "AE", "AH", "AO", "AW", "AY", "B", "CH", "D", "DH", "EH", "ER", "EY", "F", "G", "HH", "IH", "IY",
    "JH", "K", "L", "M", "N", "NG", "OW", "OY", "P", "R", "S", "SH", "T", "TH", "UH", "UW", "V", "W", "Y",
    "Z", "ZH",
)
ARPABET_VOWELS = ("AA", "AE", "AH", "AO", "AW", "AY", "EH", "ER", "EY", "IH", "IY", "OW", "OY", "UH", "UW")

_BUNDLED_MAPS = {RHUBARB: "rhubarb.json", PRESTON_BLAIR: "preston_blair.json", OCULUS: "oculus.json"}
# the maps a label on an ARPAbet track that names no phoneme is looked up in, in this order
MOUTH_SHAPE_ORDER = (PRESTON_BLAIR, OCULUS, RHUBARB)
_STRESS_RE = re.compile(r"^(.*?)([012])$")
_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")

_SET_KEYS = {"schema_version", "name", "description", "notes", "parameter_space", "stress", "aliases",
             "aliases_notes", "label_maps", "visemes"}
_VISEME_KEYS = {"category", "bilabial", "notes", "parameters"}
_ENTRY_KEYS = {"mean", "sigma", "dominance"}
_SPACE_KEYS = {"schema_version", "name", "description", "notes", "parameters"}
_PARAM_KEYS = {"name", "description", "rest", "accel_limit", "rise_limit", "fall_limit", "notes"}
_STRESS_KEYS = {"parameters", "factors", "notes"}
_MAP_KEYS = {"schema_version", "label_set", "description", "notes", "labels"}


# ----------------------------------------------------------------------------- data


@dataclass(frozen=True)
class ParameterSpec:
    """One normalised (0..1) mouth parameter and its physical limits at constraint = 1.0.

    accel_limit is |S''| in units/s^2; rise_limit / fall_limit bound S' > 0 / S' < 0 in units/s
    (None: no limit). `rest` is the value of the relaxed, closed mouth.
    """

    name: str
    description: str
    rest: float
    accel_limit: float | None
    rise_limit: float | None = None
    fall_limit: float | None = None
    notes: str = ""


@dataclass(frozen=True)
class ParameterSpace:
    name: str
    parameters: tuple[ParameterSpec, ...]
    source: str = ""
    description: str = ""

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters)


@dataclass(frozen=True)
class Viseme:
    """A viseme as a distribution per parameter (Edge & Maddock): mean, sigma, dominance in [0, 1].

    `label` and `stress` say what a track label resolved to (AA1 -> name "AA", stress 1, with the
    set's stress rule already applied to `mean`).
    """

    name: str
    category: str
    mean: Mapping[str, float]
    sigma: Mapping[str, float]
    dominance: Mapping[str, float]
    bilabial: bool = False
    notes: str = ""
    stress: int | None = None
    label: str = ""

    def __post_init__(self) -> None:
        for key in ("mean", "sigma", "dominance"):
            object.__setattr__(self, key, MappingProxyType(dict(getattr(self, key))))

    def __hash__(self) -> int:  # equal visemes have equal names, labels and stress
        return hash((self.name, self.label, self.stress))

    @property
    def is_silence(self) -> bool:
        return self.category == "silence"


@dataclass(frozen=True, eq=False)
class VisemeSet:
    """A parameter space, its visemes and the label maps that resolve track labels to them.

    Compared and hashed by identity (a loaded set is one object; reload to see edits).
    """

    name: str
    space: ParameterSpace
    visemes: Mapping[str, Viseme]
    aliases: Mapping[str, str] = field(default_factory=dict)
    label_maps: Mapping[str, Mapping[str, str]] = field(default_factory=dict)
    stress_parameters: tuple[str, ...] = ()
    stress_factors: Mapping[str, float] = field(default_factory=dict)
    source: str = ""
    description: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "visemes", MappingProxyType(dict(self.visemes)))
        object.__setattr__(self, "aliases", MappingProxyType({k.upper(): v for k, v in self.aliases.items()}))
        object.__setattr__(self, "label_maps", MappingProxyType(
            {k: MappingProxyType(dict(v)) for k, v in self.label_maps.items()}))
        object.__setattr__(self, "stress_factors", MappingProxyType(dict(self.stress_factors)))
        folded: dict[str, str | None] = {}
        for name in self.visemes:
            folded[name.upper()] = None if name.upper() in folded else name
        object.__setattr__(self, "_folded", folded)
        object.__setattr__(self, "_cache", {})

    # --- parameters

    @property
    def parameters(self) -> tuple[ParameterSpec, ...]:
        return self.space.parameters

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return self.space.names

    def parameter(self, name: str) -> ParameterSpec:
        for p in self.space.parameters:
            if p.name == name:
                return p
        raise KeyError(name)

    @property
    def rest_pose(self) -> dict[str, float]:
        return {p.name: p.rest for p in self.space.parameters}

    # --- labels

    def labels(self, label_set: str = ARPABET) -> tuple[str, ...]:
        """The labels of `label_set` this set resolves directly (ARPAbet: viseme names and aliases)."""
        if label_set == ARPABET:
            return tuple(self.visemes) + tuple(a for a in self.aliases if a)
        return tuple(self.label_maps.get(label_set, {}))

    def viseme_for(self, label: str, label_set: str = ARPABET) -> Viseme:
        """Resolve a track label to a viseme.

        ARPAbet labels match a viseme name or alias, exactly or case-insensitively; a trailing stress
        digit (AA1) is kept on the returned viseme and, on vowels, scales the set's stress parameters
        (see the set's "stress" block). A label that names no phoneme but a mouth shape (MBP, FV,
        etc, WQ, rest, Rhubarb's X ...) goes through that shape set's map (MOUTH_SHAPE_ORDER). Other label sets go through their label map (exact, then
        case-insensitive, ignoring a "viseme_" prefix). Raises InputError naming the label.
        """
        key = (label, label_set)
        cache = self._cache  # type: ignore[attr-defined]
        if key in cache:
            return cache[key]
        if not isinstance(label, str):
            raise InputError(self.source or None, f"label {label!r}: expected a string")
        if label_set == ARPABET:
            viseme = self._resolve_arpabet(label)
        elif label_set in self.label_maps:
            target = self._lookup_map(self.label_maps[label_set], label)
            if target is None:
                known = ", ".join(self.label_maps[label_set])
                raise InputError(self.source or None,
                                 f"no viseme for label {label!r} in label set '{label_set}' (known labels: {known})")
            viseme = replace(self._resolve_arpabet(target), label=label)
        else:
            known = ", ".join(sorted(set((ARPABET,) + tuple(self.label_maps))))
            raise InputError(self.source or None, f"unknown label set {label_set!r} (known: {known})")
        cache[key] = viseme
        return viseme

    def can_resolve(self, label: str, label_set: str = ARPABET) -> bool:
        try:
            self.viseme_for(label, label_set)
        except InputError:
            return False
        return True

    def _named(self, name: str) -> Viseme | None:
        if name in self.visemes:
            return self.visemes[name]
        folded = self._folded.get(name.upper())  # type: ignore[attr-defined]
        if folded is not None:
            return self.visemes[folded]
        alias = self.aliases.get(name.upper())
        if alias is not None and alias in self.visemes:
            return self.visemes[alias]
        return None

    def _resolve_arpabet(self, label: str) -> Viseme:
        text = label.strip()
        viseme = self._named(text)
        stress: int | None = None
        if viseme is None:
            m = _STRESS_RE.match(text)
            if m and m.group(1):
                viseme = self._named(m.group(1))
                stress = int(m.group(2))
        if viseme is None:
            target = self._mouth_shape_target(text)
            if target is not None:
                return replace(self._resolve_arpabet(target), label=label)
        if viseme is None:
            raise InputError(self.source or None,
                             f"no viseme for label {label!r} in label set '{ARPABET}' "
                             f"(the set has no viseme or alias of that name)")
        if stress is not None and viseme.category == "vowel":
            factor = self.stress_factors.get(str(stress), 1.0)
            mean = dict(viseme.mean)
            space = {q.name: q for q in self.space.parameters}
            for p in self.stress_parameters:
                if p not in space or p not in mean:  # a set restricted to some parameters
                    continue
                rest = space[p].rest
                mean[p] = min(1.0, max(0.0, rest + (mean[p] - rest) * factor))
            viseme = replace(viseme, mean=mean)
        return replace(viseme, stress=stress, label=label)

    def _mouth_shape_target(self, label: str) -> str | None:
        """A mouth-shape name typed on a phoneme track (MBP, FV, etc, WQ, rest; Rhubarb's A C E H X;
        Oculus's PP, kk ...) resolves through the set's map of that shape set. Phoneme names win:
        B, D, F, G, L, E (Preston Blair and Oculus agree on E) are never read as Rhubarb shapes."""
        for label_set in MOUTH_SHAPE_ORDER:
            mapping = self.label_maps.get(label_set)
            if mapping:
                target = self._lookup_map(mapping, label)
                if target is not None:
                    return target
        return None

    @staticmethod
    def _lookup_map(mapping: Mapping[str, str], label: str) -> str | None:
        text = label.strip()
        candidates = [text]
        if text.lower().startswith("viseme_"):
            candidates.append(text[len("viseme_"):])
        for c in candidates:
            if c in mapping:
                return mapping[c]
        for c in candidates:
            hits = [v for k, v in mapping.items() if k.lower() == c.lower()]
            if len(set(hits)) == 1:
                return hits[0]
        return None


# ----------------------------------------------------------------------------- files


def _bundled_dir() -> Any:
    """resources/visemes: via importlib.resources from an installed wheel, else from the repo checkout."""
    try:
        return resources.files("viseme_editor.resources").joinpath("visemes")
    except ModuleNotFoundError:
        return Path(__file__).resolve().parents[2] / "resources" / "visemes"


def bundled_path(name: str) -> Any:
    """A bundled file of resources/visemes (a Traversable; str() of it names it in messages)."""
    return _bundled_dir().joinpath(name)


def _read_json(source: Any, label: str) -> Any:
    if isinstance(source, (str, os.PathLike)) and os.path.exists(source) and not os.path.isdir(source) \
            and not os.path.isfile(source):
        raise InputError(label, "is not a regular file (a pipe or a device?)")  # reading it would block
    try:
        data = source.read_bytes()
    except FileNotFoundError:
        raise InputError(label, "file not found") from None
    except IsADirectoryError:
        raise InputError(label, "is a directory, not a JSON file") from None
    except OSError as e:
        raise InputError(label, f"cannot read file: {e.strerror or e}") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise InputError(label, f"invalid JSON: not UTF-8 text (byte {e.start})") from None

    def pairs(items: list[tuple[str, Any]]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k, v in items:
            if k in out:
                raise InputError(label, f"invalid JSON: duplicate key {k!r}")
            out[k] = v
        return out

    def constant(name: str) -> Any:
        raise InputError(label, f"invalid JSON: {name} is not a number JSON allows")

    try:
        return json.loads(text, object_pairs_hook=pairs, parse_constant=constant)
    except json.JSONDecodeError as e:
        raise InputError(label, f"invalid JSON: {e.msg} at line {e.lineno} column {e.colno}") from None
    except RecursionError:
        raise InputError(label, "invalid JSON: nested too deeply") from None


def _resolve_relative(name: str, base_dir: Any, label: str, where: str) -> tuple[Any, str]:
    """A file named in a set: beside the set file first, then among the bundled files."""
    if not isinstance(name, str) or not name:
        raise InputError(label, f"{where}: expected a file name (string)")
    beside = base_dir.joinpath(name) if base_dir is not None else None
    if beside is not None and beside.is_file():
        return beside, str(beside)
    if os.path.isabs(name) and Path(name).is_file():
        return Path(name), name
    bundled = bundled_path(name)
    if bundled.is_file():
        return bundled, str(bundled)
    raise InputError(label, f"{where}: file {name!r} not found beside the set or among the bundled files")


class _Checker:
    """Field checks whose messages name the file and the place."""

    def __init__(self, label: str) -> None:
        self.label = label

    def fail(self, where: str, problem: str) -> InputError:
        return InputError(self.label, f"{where}: {problem}" if where else problem)

    def obj(self, value: Any, where: str) -> Mapping[str, Any]:
        if not isinstance(value, Mapping):
            raise self.fail(where, f"expected an object, got {_type_name(value)}")
        return value

    def keys(self, value: Mapping[str, Any], allowed: set[str], where: str) -> None:
        unknown = sorted(set(value) - allowed)
        if unknown:
            raise self.fail(where, f"unknown field {unknown[0]!r} (allowed: {', '.join(sorted(allowed))})")

    def require(self, value: Mapping[str, Any], key: str, where: str) -> Any:
        if key not in value:
            raise self.fail(where, f"missing field '{key}'")
        return value[key]

    def number(self, value: Any, where: str, lo: float | None = None, hi: float | None = None,
               lo_open: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(where, f"expected a number, got {_type_name(value)} {_short(value)}")
        x = float(value)
        if not math.isfinite(x):
            raise self.fail(where, f"must be finite, got {value!r}")
        if lo is not None and (x <= lo if lo_open else x < lo):
            raise self.fail(where, f"must be {'>' if lo_open else '>='} {lo:g}, got {x:g}")
        if hi is not None and x > hi:
            raise self.fail(where, f"must be <= {hi:g}, got {x:g}")
        return x

    def string(self, value: Any, where: str) -> str:
        if not isinstance(value, str):
            raise self.fail(where, f"expected a string, got {_type_name(value)} {_short(value)}")
        return value

    def schema(self, doc: Mapping[str, Any]) -> None:
        if "schema_version" not in doc:
            raise self.fail("", "missing field 'schema_version'")
        v = doc["schema_version"]
        if isinstance(v, bool) or not isinstance(v, int) or v != SCHEMA_VERSION:
            raise self.fail("schema_version", f"unknown schema version {_short(v)} "
                                              f"(this version of viseme_editor reads {SCHEMA_VERSION})")


def _type_name(value: Any) -> str:
    return {dict: "an object", list: "a list", str: "a string", bool: "a boolean", type(None): "null",
            int: "a number", float: "a number"}.get(type(value), type(value).__name__)


def _short(value: Any) -> str:
    text = json.dumps(value) if isinstance(value, (str, int, float, bool, type(None))) else ""
    return text if len(text) <= 40 else text[:37] + "..."


# ----------------------------------------------------------------------------- parameter space


def load_parameter_space(path: str | os.PathLike[str] | None = None) -> ParameterSpace:
    """Load a parameter-space file (None: the bundled resources/visemes/parameters.json)."""
    source = bundled_path("parameters.json") if path is None else Path(path)
    label = str(source)
    return _parse_space(_read_json(source, label), label)


def _parse_space(doc: Any, label: str, where_prefix: str = "") -> ParameterSpace:
    c = _Checker(label)
    pre = f"{where_prefix} " if where_prefix else ""
    doc = c.obj(doc, where_prefix)
    if not where_prefix or "schema_version" in doc:
        c.schema(doc)
    c.keys(doc, _SPACE_KEYS, where_prefix)
    raw = c.require(doc, "parameters", where_prefix)
    if not isinstance(raw, list) or not raw:
        raise c.fail(f"{pre}field 'parameters'", "expected a non-empty list of parameter objects")
    specs: list[ParameterSpec] = []
    seen: set[str] = set()
    for i, entry in enumerate(raw):
        where = f"{pre}parameters[{i}]"
        entry = c.obj(entry, where)
        name = c.require(entry, "name", where)
        if not isinstance(name, str) or not _NAME_RE.match(name):
            raise c.fail(f"{where} field 'name'", f"expected an identifier (letters, digits, _), got {_short(name)}")
        where = f"{pre}parameter '{name}'"
        if name in seen:
            raise c.fail(where, "duplicate parameter name")
        seen.add(name)
        c.keys(entry, _PARAM_KEYS, where)
        rest = c.number(c.require(entry, "rest", where), f"{where} field 'rest'", 0.0, 1.0)
        limits: dict[str, float | None] = {}
        for key in ("accel_limit", "rise_limit", "fall_limit"):
            value = entry.get(key)
            limits[key] = None if value is None else c.number(value, f"{where} field '{key}'", 0.0, lo_open=True)
        specs.append(ParameterSpec(
            name=name,
            description=c.string(entry.get("description", ""), f"{where} field 'description'"),
            rest=rest,
            notes=c.string(entry.get("notes", ""), f"{where} field 'notes'"),
            **limits,
        ))
    return ParameterSpace(
        name=c.string(doc.get("name", ""), f"{pre}field 'name'"),
        parameters=tuple(specs),
        source=label,
        description=c.string(doc.get("description", ""), f"{pre}field 'description'"),
    )


# ----------------------------------------------------------------------------- viseme set


def load_viseme_set(path: str | os.PathLike[str] | None = None) -> VisemeSet:
    """Load and validate a viseme set; None loads the bundled default (resources/visemes/default.json).

    Raises InputError naming the file, the viseme and the field for every problem.
    """
    if path is None:
        source: Any = bundled_path("default.json")
        base_dir: Any = _bundled_dir()
    else:
        source = Path(path)
        base_dir = source.parent
    label = str(source)
    doc = _read_json(source, label)
    return _parse_set(doc, label, base_dir)


def parse_viseme_set(doc: Mapping[str, Any], source: str = "<viseme set>", base_dir: Any = None) -> VisemeSet:
    """Validate an already-parsed set document (for editors that hold the JSON in memory)."""
    return _parse_set(doc, source, base_dir)


def _parse_set(doc: Any, label: str, base_dir: Any) -> VisemeSet:
    c = _Checker(label)
    doc = c.obj(doc, "")
    if "labels" in doc and "label_set" in doc and "visemes" not in doc:
        # a label map (Rhubarb, Preston Blair ...) sits beside the sets: say what it is
        raise c.fail("", f"this is a label map (label set {doc.get('label_set')!r} to visemes), not a viseme "
                         "set; a viseme set has 'name' and 'visemes' (see resources/visemes/README.md)")
    c.schema(doc)
    c.keys(doc, _SET_KEYS, "")

    # parameter space
    raw_space = doc.get("parameter_space")
    if raw_space is None:
        space = load_parameter_space()
    elif isinstance(raw_space, str):
        src, src_label = _resolve_relative(raw_space, base_dir, label, "field 'parameter_space'")
        space = _parse_space(_read_json(src, src_label), src_label)
    elif isinstance(raw_space, Mapping):
        space = _parse_space(raw_space, label, "parameter_space")
    else:
        raise c.fail("field 'parameter_space'", f"expected a file name or an object, got {_type_name(raw_space)}")
    names = space.names
    known = set(names)

    # visemes
    raw_visemes = c.obj(c.require(doc, "visemes", ""), "field 'visemes'")
    if not raw_visemes:
        raise c.fail("field 'visemes'", "the set has no visemes")
    visemes: dict[str, Viseme] = {}
    for vname, raw in raw_visemes.items():
        visemes[vname] = _parse_viseme(c, vname, raw, names, known)

    # aliases
    aliases: dict[str, str] = {}
    for alias, target in c.obj(doc.get("aliases", {}), "field 'aliases'").items():
        where = f"alias {alias!r}"
        target = c.string(target, where)
        if target not in visemes:
            raise c.fail(where, f"viseme {target!r} is not in the set")
        aliases[alias] = target

    # stress rule
    stress_params: tuple[str, ...] = ()
    factors: dict[str, float] = {}
    if doc.get("stress") is not None:
        raw_stress = c.obj(doc["stress"], "field 'stress'")
        c.keys(raw_stress, _STRESS_KEYS, "field 'stress'")
        plist = raw_stress.get("parameters", [])
        if not isinstance(plist, list):
            raise c.fail("stress field 'parameters'", "expected a list of parameter names")
        for p in plist:
            if p not in known:
                raise c.fail("stress field 'parameters'", f"unknown parameter {_short(p)} (known: {', '.join(names)})")
        stress_params = tuple(plist)
        for digit, value in c.obj(raw_stress.get("factors", {}), "stress field 'factors'").items():
            if digit not in ("0", "1", "2"):
                raise c.fail("stress field 'factors'", f"unknown stress digit {digit!r} (CMU uses 0, 1, 2)")
            factors[digit] = c.number(value, f"stress field 'factors' digit {digit!r}", 0.0, lo_open=True)

    # label maps: bundled ones, overridden by the set's own
    raw_maps = c.obj(doc.get("label_maps", {}), "field 'label_maps'")
    map_sources: dict[str, Any] = dict(_BUNDLED_MAPS)
    for ls, value in raw_maps.items():
        if ls == ARPABET:
            raise c.fail(f"label_maps {ls!r}", "ARPAbet labels resolve through the viseme names and 'aliases'")
        map_sources[ls] = value
    label_maps: dict[str, dict[str, str]] = {}
    for ls, value in map_sources.items():
        if isinstance(value, str):
            if ls in raw_maps:
                src, src_label = _resolve_relative(value, base_dir, label, f"label_maps {ls!r}")
            else:
                src = bundled_path(value)
                src_label = str(src)
            label_maps[ls] = _parse_map(_read_json(src, src_label), src_label, ls, visemes, label, standalone=True)
        elif isinstance(value, Mapping):
            label_maps[ls] = _parse_map(value, label, ls, visemes, label, standalone=False)
        else:
            raise c.fail(f"label_maps {ls!r}", f"expected a file name or an object, got {_type_name(value)}")

    return VisemeSet(
        name=c.string(doc.get("name", ""), "field 'name'") or Path(label).stem,
        space=space,
        visemes=visemes,
        aliases=aliases,
        label_maps=label_maps,
        stress_parameters=stress_params,
        stress_factors=factors,
        source=label,
        description=c.string(doc.get("description", ""), "field 'description'"),
    )


def _parse_viseme(c: _Checker, vname: str, raw: Any, names: tuple[str, ...], known: set[str]) -> Viseme:
    where = f"viseme {vname!r}"
    if not vname.strip():
        raise c.fail(where, "viseme names must not be empty")
    raw = c.obj(raw, where)
    c.keys(raw, _VISEME_KEYS, where)
    category = c.require(raw, "category", where)
    if category not in CATEGORIES:
        raise c.fail(f"{where} field 'category'", f"expected one of {', '.join(CATEGORIES)}, got {_short(category)}")
    bilabial = raw.get("bilabial", False)
    if not isinstance(bilabial, bool):
        raise c.fail(f"{where} field 'bilabial'", f"expected true or false, got {_type_name(bilabial)} {_short(bilabial)}")
    notes = c.string(raw.get("notes", ""), f"{where} field 'notes'")
    params = c.obj(c.require(raw, "parameters", where), f"{where} field 'parameters'")
    for p in params:
        if p not in known:
            raise c.fail(f"{where} parameter {p!r}", f"unknown parameter (known: {', '.join(names)})")
    mean: dict[str, float] = {}
    sigma: dict[str, float] = {}
    dominance: dict[str, float] = {}
    for p in names:
        if p not in params:
            raise c.fail(where, f"missing parameter {p!r}")
        pw = f"{where} parameter {p!r}"
        entry = c.obj(params[p], pw)
        c.keys(entry, _ENTRY_KEYS, pw)
        mean[p] = c.number(c.require(entry, "mean", pw), f"{pw} field 'mean'", 0.0, 1.0)
        sigma[p] = c.number(c.require(entry, "sigma", pw), f"{pw} field 'sigma'", 0.0)
        dominance[p] = c.number(c.require(entry, "dominance", pw), f"{pw} field 'dominance'", 0.0, 1.0)
    return Viseme(name=vname, category=category, mean=mean, sigma=sigma, dominance=dominance,
                  bilabial=bilabial, notes=notes)


def _parse_map(doc: Any, label: str, label_set: str, visemes: Mapping[str, Viseme], set_label: str,
               standalone: bool) -> dict[str, str]:
    c = _Checker(label)
    where = "" if standalone else f"label_maps {label_set!r}"
    pre = f"{where} " if where else ""
    doc = c.obj(doc, where)
    if standalone:
        c.schema(doc)
    elif "schema_version" in doc:
        c.schema(doc)
    c.keys(doc, _MAP_KEYS, where)
    declared = doc.get("label_set", label_set)
    if declared != label_set:
        raise c.fail(f"{pre}field 'label_set'", f"is {_short(declared)} but the map is used for {label_set!r}")
    labels = c.obj(c.require(doc, "labels", where), f"{pre}field 'labels'")
    out: dict[str, str] = {}
    for lab, entry in labels.items():
        lw = f"{pre}label {lab!r}"
        if isinstance(entry, str):
            target = entry
        else:
            entry = c.obj(entry, lw)
            c.keys(entry, {"viseme", "notes"}, lw)
            target = c.string(c.require(entry, "viseme", lw), f"{lw} field 'viseme'")
            c.string(entry.get("notes", ""), f"{lw} field 'notes'")
        if target not in visemes:
            raise c.fail(f"{lw} field 'viseme'", f"viseme {target!r} is not in the set {set_label}")
        out[lab] = target
    return out


__all__ = [
    "ARPABET_PHONEMES", "ARPABET_VOWELS", "CATEGORIES", "LABEL_SETS", "SCHEMA_VERSION", "SILENCE",
    "ParameterSpace", "ParameterSpec", "Viseme", "VisemeSet", "bundled_path", "load_parameter_space",
    "load_viseme_set", "parse_viseme_set",
]
