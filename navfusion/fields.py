"""Typed, unit-aware values of the mission file and of the registries: :class:`Param` (a named
numeric parameter of a law or a controller, SI) and :class:`Field` (a mission-file key and the
dataclass attribute it fills, in the key's own unit), plus the wording helpers every message
uses. Pure and dependency-free: the bottom of navfusion's configuration layer.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any


def describe(value: Any) -> str:
    """``value`` as a message shows it: ``the text 'x'``, ``the boolean True``, ``int 5``..."""
    if isinstance(value, bool):
        return f"the boolean {value}"
    if isinstance(value, (list, tuple)):
        return "a list"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, str):
        return f"the text {value!r}"
    return f"{type(value).__name__} {value!r}"


def closest(word: Any, options: Sequence[str]) -> str:
    """``"; did you mean 'x'?"`` for the option closest to ``word`` (case aside: ``DIF`` ->
    ``dif``), or ``""``."""
    w = str(word).lower()
    by_lower = {str(o).lower(): o for o in options}
    m = difflib.get_close_matches(w, list(by_lower), n=1, cutoff=0.6)
    if not m and len(w) >= 2:
        m = [o for o in by_lower if o.startswith(w) or w.startswith(o)][:1]
    return f"; did you mean {by_lower[m[0]]!r}?" if m else ""


def problem_text(path: Sequence[Any], message: str) -> str:
    """``a.b.c must be ...`` or ``a.b.c: 5 m is outside ...``: a message about the value at
    ``path``, prefixed by its dotted path (nothing for the empty path)."""
    if not path:
        return message
    dotted = ".".join(str(p) for p in path)
    return f"{dotted} {message}" if message.startswith("must ") else f"{dotted}: {message}"


def check_number(
    value: object, unit: str, lo: float, hi: float, *, lo_open: bool = False,
    finite: bool = False, integer: bool = False,
) -> str | None:
    """None if ``value`` is a number in [lo, hi] (``(lo, hi]`` with lo_open), else what is
    wrong, stated in ``unit``."""
    u = f" {unit}" if unit else ""
    kind = "an integer" if integer else "a number"
    if isinstance(value, bool) or not isinstance(value, int if integer else (int, float)):
        return f"must be {kind}{f' ({unit})' if unit else ''}, got {describe(value)}"
    v = float(value)
    if math.isnan(v) or (finite and math.isinf(v)):
        return f"must be a finite number, got {value!r}"
    if v < lo or v > hi or (lo_open and v <= lo):
        if hi == math.inf:
            return f"{v:g}{u} must be {'>' if lo_open else '>='} {lo:g}{u}"
        return (
            f"{v:g}{u} is outside the valid range {'(' if lo_open else '['}{lo:g}, {hi:g}]{u}"
            f"{_milli_hint(v, unit, lo, hi)}"
        )
    return None


def _milli_hint(v: float, unit: str, lo: float, hi: float) -> str:
    """``" (mm/s? the unit is m/s)"`` when ``v`` fits the range once read in thousandths: the
    robot's own units (mm, mm/s) are the usual slip; a value just over the range is not one."""
    if unit in ("m", "m/s", "m/s^2") and v > 10.0 * hi and lo <= v / 1000.0 <= hi:
        return f" (m{unit}? the unit is {unit})"
    return ""


@dataclass(frozen=True, slots=True)
class Param:
    """A named numeric parameter: default, unit, inclusive valid range [min, max] and a doc line.

    ``max`` may be ``math.inf`` (e.g. a standard deviation of ``inf`` means "no opinion").
    """

    name: str
    default: float
    unit: str
    min: float
    max: float
    doc: str

    def check(self, value: object) -> str | None:
        """Return None if ``value`` is valid for this parameter, else what is wrong (no prefix)."""
        return check_number(value, self.unit, self.min, self.max)


@dataclass(frozen=True, slots=True)
class Field:
    """A key of the mission file and the dataclass attribute it fills (one row of a field table).

    Attributes:
        key: the key in the file (``max_turn_rate_deg``).
        attr: the attribute it sets (``max_turn_rate_rad_s``); the default is the dataclass's.
        unit: the key's unit in the file ("" if none); ranges and messages use it.
        lo, hi: valid range in ``unit`` (inclusive; ``lo`` excluded when ``lo_open``).
        doc: one line for the reference table of docs/missions.md.
        kind: ``number`` (finite), ``int``, ``bool`` or ``text`` (non-empty).
        scale: attribute = file value x scale (``math.pi / 180`` for a ``_deg`` key kept in rad).
        choices: the only values accepted (empty = any in range).
        nullable: None (``null`` in the file) is accepted.
    """

    key: str
    attr: str
    unit: str = ""
    lo: float = -math.inf
    hi: float = math.inf
    doc: str = ""
    kind: str = "number"
    scale: float = 1.0
    lo_open: bool = False
    choices: tuple[Any, ...] = ()
    nullable: bool = False

    def check(self, value: Any) -> str | None:
        """None if ``value`` (in the file's unit) is valid, else what is wrong (no prefix)."""
        if value is None and self.nullable:
            return None
        if self.kind == "bool":
            return None if isinstance(value, bool) else (
                f"must be true or false, got {describe(value)}"
            )
        if self.kind == "text":
            return None if isinstance(value, str) and value.strip() else (
                f"must be text, got {describe(value)}"
            )
        if self.choices:
            if isinstance(value, bool) or value not in self.choices:
                return (
                    f"must be one of {', '.join(map(str, self.choices))}"
                    f"{f' ({self.unit})' if self.unit else ''}, got {describe(value)}"
                )
            return None
        return check_number(
            value, self.unit, self.lo, self.hi, lo_open=self.lo_open, finite=True,
            integer=self.kind == "int",
        )

    def to_attr(self, value: Any) -> Any:
        """File value -> attribute value (scaled; anything but a number is kept as is, for
        :meth:`check` to report)."""
        if self.scale == 1.0 or isinstance(value, bool) or not isinstance(value, (int, float)):
            return value
        return value * self.scale

    def from_attr(self, value: Any) -> Any:
        """Attribute value -> file value (rounded to 1e-9 when scaled, so 100 deg stays 100)."""
        if self.scale == 1.0 or isinstance(value, bool) or not isinstance(value, (int, float)):
            return value
        return round(value / self.scale, 9)
