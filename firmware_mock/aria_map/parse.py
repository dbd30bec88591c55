"""Reading a ``.map`` file: streamed, one line at a time, every problem as ``file:line: message``
(:class:`~p2dx.yamlsource.YamlSourceError`); nothing in the file is executed."""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Iterator
from importlib import resources
from pathlib import Path

import numpy as np

from firmware_mock.aria_map.model import (
    INTROS,
    MAX_ERRORS,
    PLACE_TYPES,
    RECT_TYPES,
    AriaMap,
    MapObject,
)
from p2dx.yamlsource import YamlSourceError, YamlSourceErrors

_COMPUTED = ("MinPos", "MaxPos", "NumPoints", "PointsAreSorted", "LineMinPos", "LineMaxPos",
             "NumLines", "LinesAreSorted", "Resolution")
_TOKEN = re.compile(r'"[^"]*"|[^\s"]+|"')
_KEY = re.compile(r"^([A-Za-z][A-Za-z0-9_.]*):(\s|$)")


def _tokens(text: str) -> list[str] | None:
    """Whitespace-separated tokens, a double-quoted run being one token; None if a quote is
    not closed."""
    toks = _TOKEN.findall(text)
    return None if any(t == '"' for t in toks) else toks


def _unquote(tok: str) -> str:
    return tok[1:-1] if len(tok) >= 2 and tok[0] == tok[-1] == '"' else tok


def _number(tok: str) -> float | None:
    try:
        v = float(tok)
    except ValueError:
        return None
    return v if math.isfinite(v) else None


def _cairn(toks: list[str], line: int) -> MapObject | str:
    """A ``Cairn:`` line's tokens (after the key) -> MapObject, or what is wrong."""
    if len(toks) < 7:
        return (f"a Cairn needs at least 7 fields (Type X Y Theta \"desc\" Icon \"Name\"), "
                f"got {len(toks)}")
    nums = [_number(t) for t in toks[1:4]]
    for what, tok, v in zip(("X (mm)", "Y (mm)", "Theta (deg)"), toks[1:4], nums, strict=True):
        if v is None:
            return f"Cairn {toks[0]}: {what} must be a number, got {tok!r}"
    from_to = None
    rest = toks[7:]
    if len(toks) >= 11:
        ft = [_number(t) for t in toks[7:11]]
        if any(v is None for v in ft):
            return f"Cairn {toks[0]}: from/to corners (mm) must be 4 numbers, got {toks[7:11]}"
        from_to = tuple(ft)  # type: ignore[assignment]
        rest = toks[11:]
    elif toks[0] in RECT_TYPES or toks[0] == "ForbiddenLine":
        return f"Cairn {toks[0]} needs from/to corners FX FY TX TY (mm) after the name"
    x, y, th = nums
    assert x is not None
    assert y is not None
    assert th is not None
    return MapObject(toks[0], x, y, th, _unquote(toks[4]), toks[5], _unquote(toks[6]),
                     from_to, tuple(rest), line)


def iter_map_lines(path: str | Path) -> Iterator[str]:
    """The lines of a map file, read lazily (UTF-8, undecodable bytes replaced)."""
    with open(path, encoding="utf-8", errors="replace", newline="") as f:
        yield from f


def parse_map(lines: Iterable[str], file: str = "<map>") -> AriaMap:
    """Parse a map from an iterable of text lines (streamed: one line at a time).

    Raises:
        YamlSourceError: ``file:line: message`` for every problem (at most
            :data:`MAX_ERRORS`): a missing intro, a metadata line that is not ``Key: ...``,
            a malformed Cairn, a data line with the wrong count of numbers, a repeated place
            name, a section ARIA does not know.
    """
    errors: list[YamlSourceError] = []
    m = AriaMap(source=file)

    def err(n: int | None, msg: str) -> None:
        errors.append(YamlSourceError(file, n, msg))
        if len(errors) >= MAX_ERRORS:
            raise YamlSourceErrors(errors)

    seg: list[list[float]] = []
    pts: list[list[float]] = []
    section: str | None = None  # None (metadata), "LINES" or "DATA"
    seen_intro = False
    named: dict[str, int | None] = {}
    n = 0
    for n, raw in enumerate(lines, start=1):
        text = raw.strip()
        if not text:
            continue  # ARIA ignores blank lines
        if not seen_intro:
            if text not in INTROS:
                err(n, f"not an ARIA map: the first line must be one of {', '.join(INTROS)}, "
                    f"got {text[:40]!r}")
                raise YamlSourceErrors(errors)
            m.intro, seen_intro = text, True
            continue
        if text in ("LINES", "DATA"):
            section = text
            continue
        if section is not None:
            parts = text.split()
            want = 4 if section == "LINES" else 2
            vals = [_number(p) for p in parts]
            if len(parts) != want or any(v is None for v in vals):
                if _KEY.match(text) or re.fullmatch(r"\w+_(LINES|DATA)", text):
                    err(n, f"{text.split()[0]!r} after the {section} section: metadata goes "
                        f"before LINES / DATA (sensor sections of 2D-Map-Ex are not supported)")
                else:
                    err(n, f"{section} line must be {want} numbers (mm), got {text[:60]!r}")
                continue
            (seg if section == "LINES" else pts).append(vals)  # type: ignore[arg-type]
            continue
        km = _KEY.match(text)
        if km is None:
            err(n, f"expected 'Key: value' metadata, LINES or DATA, got {text[:60]!r}")
            continue
        key, rest = km.group(1), text[km.end():].strip()
        if key == "Resolution":
            v = _number(rest)
            if v is None or v <= 0:
                err(n, f"Resolution must be a positive number (mm), got {rest!r}")
            else:
                m.resolution_mm = v
            continue
        if key in _COMPUTED:
            continue  # recomputed from the data (ARIA advises not to rely on them)
        if key in ("Cairn", "MapInfo"):
            toks = _tokens(rest)
            if toks is None:
                err(n, f"{key}: a double quote is not closed")
                continue
            if key == "MapInfo":
                if not toks:
                    err(n, "MapInfo: needs a class (GoalType, SectorType...) and Name=...")
                else:
                    m.map_info.append(tuple(toks))
                continue
            obj = _cairn(toks, n)
            if isinstance(obj, str):
                err(n, obj)
                continue
            if obj.type in PLACE_TYPES and obj.name:
                if obj.name in named:
                    err(n, f"place name {obj.name!r} is already used at line {named[obj.name]}")
                    continue
                named[obj.name] = n
            m.objects.append(obj)
            continue
        m.metadata.append((key, rest))
    if not seen_intro:
        err(n or None, "empty map file (expected a 2D-Map line)")
    if errors:
        raise YamlSourceErrors(errors)
    m.lines = np.array(seg, dtype=float).reshape(-1, 4)
    m.points = np.array(pts, dtype=float).reshape(-1, 2)
    return m


BUILTIN_MAPS = ("office",)
"""Maps shipped with the mock (``firmware_mock/data/maps/<name>.map``)."""


def map_path(name_or_path: str | Path) -> Path:
    """The file of a built-in map name (:data:`BUILTIN_MAPS`) or the path itself."""
    s = str(name_or_path)
    if s in BUILTIN_MAPS and not Path(s).exists():
        return Path(str(resources.files("firmware_mock.data.maps").joinpath(f"{s}.map")))
    return Path(s).expanduser()


def load_map(path: str | Path) -> AriaMap:
    """Parse the map file at ``path`` or the built-in map of that name (streamed).

    Raises:
        YamlSourceError: ``file:line: message`` problems, or a missing file (listing the
            built-in maps).
    """
    p = map_path(path)
    if not p.is_file():
        raise YamlSourceError(str(path), None, f"no such map file (built-in maps: "
                              f"{', '.join(BUILTIN_MAPS)})")
    try:
        return parse_map(iter_map_lines(p), str(p))
    except OSError as exc:
        raise YamlSourceError(str(path), None, f"cannot read the map: {exc}") from None


def parse_map_text(text: str, file: str = "<map>") -> AriaMap:
    """:func:`parse_map` of a string."""
    return parse_map(text.splitlines(), file)
