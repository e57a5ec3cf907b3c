"""``textgrid``: the track as a Praat TextGrid (long text format) with the tiers ``words`` and ``phones``.

The structure written (Praat's ooTextFile serialisation, long form, as MFA writes it): the header
``File type = "ooTextFile"`` / ``Object class = "TextGrid"``, the grid's xmin and xmax, ``tiers? <exists>``,
``size = 2`` and per tier ``class = "IntervalTier"``, its name, xmin, xmax and the intervals, each
``xmin``, ``xmax``, ``text``. Interval tiers cover the whole grid without gaps: silences between
phones (and words) are empty intervals. A double quote in a label is doubled.
"""

from __future__ import annotations

from typing import Sequence

from ._common import ExportData, Interval

NAME = "textgrid"
EXTENSION = ".TextGrid"
DESCRIPTION = "Praat TextGrid (long format): words and phones tiers"
EPS = 1e-9


def _quote(text: str) -> str:
    return '"' + text.replace('"', '""') + '"'


def _num(v: float) -> str:
    return repr(round(float(v), 6) + 0.0)


def _filled(items: Sequence[Interval], xmin: float, xmax: float) -> list[Interval]:
    """The intervals clipped to [xmin, xmax], in time order, gaps filled with empty intervals."""
    out: list[Interval] = []
    t = xmin
    for it in sorted(items, key=lambda i: (i.start, i.end)):
        a, b = max(it.start, t), min(it.end, xmax)
        if b - a <= EPS:
            continue
        if a - t > EPS:
            out.append(Interval(t, a, ""))
        out.append(Interval(a, b, it.text))
        t = b
    if xmax - t > EPS or not out:
        out.append(Interval(t, xmax, ""))
    return out


def render(data: ExportData, **_ignored) -> str:
    xmin = 0.0
    xmax = max([data.duration] + [p.end for p in data.phones] + [w.end for w in data.words])
    if xmax <= xmin:
        xmax = xmin + 1.0 / data.fps
    tiers = [("words", _filled(data.words, xmin, xmax)), ("phones", _filled(data.phones, xmin, xmax))]
    lines = ['File type = "ooTextFile"', 'Object class = "TextGrid"', "",
             f"xmin = {_num(xmin)}", f"xmax = {_num(xmax)}", "tiers? <exists>", f"size = {len(tiers)}", "item []:"]
    for n, (name, items) in enumerate(tiers, 1):
        lines += [f"    item [{n}]:", '        class = "IntervalTier"', f"        name = {_quote(name)}",
                  f"        xmin = {_num(xmin)}", f"        xmax = {_num(xmax)}",
                  f"        intervals: size = {len(items)}"]
        for k, it in enumerate(items, 1):
            lines += [f"        intervals [{k}]:", f"            xmin = {_num(it.start)}",
                      f"            xmax = {_num(it.end)}", f"            text = {_quote(it.text)}"]
    return "\n".join(lines) + "\n"
