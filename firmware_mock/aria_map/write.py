"""Writing a ``.map`` file as ARIA does: whole millimetres, header counts and bounds recomputed,
LINES and DATA sorted (streamed line by line)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from firmware_mock.aria_map.model import BOX_DECLARATION, BOX_TYPE, AriaMap, MapObject
from firmware_mock.aria_map.parse import parse_map_text


def _fmt(v: float) -> str:
    """A coordinate (mm) as ARIA writes it: whole millimetres."""
    return str(int(round(v)))


def _angle(v: float) -> str:
    return f"{v:.6f}"


def _quote(s: str) -> str:
    return f'"{s}"'


def object_line(o: MapObject) -> str:
    """The ``Cairn:`` line of an object."""
    parts = [o.type, _fmt(o.x_mm), _fmt(o.y_mm), _angle(o.theta_deg), _quote(o.description),
             o.icon, _quote(o.name)]
    if o.from_to is not None:
        parts += [_fmt(v) for v in o.from_to]
    return "Cairn: " + " ".join([*parts, *o.extra])


def iter_map_text(m: AriaMap) -> Iterator[str]:
    """The map's lines (without newlines), header counts and bounds recomputed from the data;
    LINES and DATA sorted (as the header then says)."""
    lines = np.rint(m.lines).astype(np.int64) if len(m.lines) else np.zeros((0, 4), np.int64)
    pts = np.rint(m.points).astype(np.int64) if len(m.points) else np.zeros((0, 2), np.int64)
    if len(pts):
        pts = pts[np.lexsort((pts[:, 1], pts[:, 0]))]
    if len(lines):
        lines = lines[np.lexsort((lines[:, 3], lines[:, 2], lines[:, 1], lines[:, 0]))]
    yield m.intro
    if len(pts):
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        yield f"MinPos: {lo[0]} {lo[1]}"
        yield f"MaxPos: {hi[0]} {hi[1]}"
    yield f"NumPoints: {len(pts)}"
    yield "PointsAreSorted: true"
    if len(lines):
        ends = np.concatenate((lines[:, :2], lines[:, 2:]))
        lo, hi = ends.min(axis=0), ends.max(axis=0)
        yield f"LineMinPos: {lo[0]} {lo[1]}"
        yield f"LineMaxPos: {hi[0]} {hi[1]}"
    yield f"NumLines: {len(lines)}"
    yield "LinesAreSorted: true"
    if m.resolution_mm is not None:
        r = m.resolution_mm
        yield f"Resolution: {int(r) if float(r).is_integer() else r}"
    for key, rest in m.metadata:
        yield f"{key}: {rest}".rstrip()
    infos = list(m.map_info)
    if any(o.type == BOX_TYPE for o in m.objects) and BOX_TYPE not in m.declared():
        infos.append(BOX_DECLARATION)
    for toks in infos:
        yield "MapInfo: " + " ".join(toks)
    for o in m.objects:
        yield object_line(o)
    yield "LINES"
    for r in lines:
        yield f"{r[0]} {r[1]} {r[2]} {r[3]}"
    yield "DATA"
    for r in pts:
        yield f"{r[0]} {r[1]}"


def map_text(m: AriaMap) -> str:
    """The whole map file as text (``\\n`` line ends, as ARIA writes on every platform)."""
    return "\n".join(iter_map_text(m)) + "\n"


def write_map(m: AriaMap, path: str | Path) -> None:
    """Write the map file (streamed line by line)."""
    with open(path, "w", encoding="utf-8", newline="\n") as f:
        for line in iter_map_text(m):
            f.write(line + "\n")


def canonical(m: AriaMap) -> AriaMap:
    """The map as :func:`map_text` writes it and :func:`parse_map` reads it back: whole mm,
    sorted data (so ``canonical(m).same_as(parse_map_text(map_text(m)))``)."""
    return parse_map_text(map_text(m), m.source)
