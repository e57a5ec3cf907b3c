"""Exports of solved curves to the tools animators use, by ``--format`` name.

    from viseme_editor.io.export import EXPORTERS, ExportData, export
    data = ExportData.from_pipeline(run)                  # or ExportData.from_document(doc, result)
    export(data, "moho-dat", "line.dat", shapes="rhubarb", min_hold=2, on_twos=True)

| name | module | what |
|---|---|---|
| ``arkit-csv`` | :mod:`.arkit_csv` | ARKit weights, Live Link Face CSV columns (option ``arkit_mapping``) |
| ``moho-dat`` | :mod:`.moho` | MohoSwitch1, the drawing per frame (:mod:`.shapes`) (``shapes``, ``min_hold``, ``on_twos``) |
| ``rhubarb-json`` | :mod:`.rhubarb_json` | Rhubarb mouthCues, nearest drawing (same options) |
| ``textgrid`` | :mod:`.textgrid` | Praat TextGrid (long format), words and phones tiers |
| ``keys-json`` | :mod:`.keys_json` | sparse keys per parameter within ``tolerance`` |
| ``pgo`` | :mod:`.pgo` | Papagayo project: words and Preston Blair phonemes (Papagayo-NG opens it) |

Every export is written atomically (:func:`write_atomic`); a path that cannot be written is an
InputError naming it. Exporters ignore options they do not use.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, Callable

from . import arkit_csv, curves, keys_json, moho, pgo, rhubarb_json, textgrid
from viseme_editor.io.atomic import write_atomic

from ._common import ExportData, Interval
from .shapes import SHAPE_SETS, nearest_shapes


@dataclass(frozen=True)
class Exporter:
    name: str
    extension: str
    description: str
    render: Callable[..., str]


EXPORTERS: dict[str, Exporter] = {
    m.NAME: Exporter(m.NAME, m.EXTENSION, m.DESCRIPTION, m.render)
    for m in (curves.CSV, curves.JSON, arkit_csv, moho, rhubarb_json, textgrid, keys_json, pgo)
}


def get_exporter(name: str) -> Exporter:
    try:
        return EXPORTERS[name]
    except KeyError:
        raise ValueError(f"format: expected one of {', '.join(EXPORTERS)}, got {name!r}") from None


def render(data: ExportData, fmt: str, **options: Any) -> str:
    return get_exporter(fmt).render(data, **options)


def export(data: ExportData, fmt: str, path: str | os.PathLike[str], **options: Any) -> str:
    """Render ``data`` in ``fmt`` and write it atomically to ``path``; returns the path."""
    text = render(data, fmt, output=path, **options)  # pgo writes the sound path relative to it
    write_atomic(path, text)
    return os.fspath(path)


__all__ = ["EXPORTERS", "ExportData", "Exporter", "Interval", "SHAPE_SETS", "export", "get_exporter",
           "nearest_shapes", "render", "write_atomic"]
