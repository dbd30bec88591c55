"""click parameter types: ``--goal X,Y[,TOL]`` and ``--law CONTROLLER=LAW[:P=V,...]`` read
into :mod:`navfusion.overrides` values, ``--size WIDTHxHEIGHT`` (pixels), finite numbers
(:func:`finite`); a bad value is a usage error naming the option."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import click

from navfusion.overrides import parse_goal, parse_law, parse_pose


class OverrideType(click.ParamType):
    """A mission override read from its text by ``parse`` (a ValueError is a usage error)."""

    def __init__(self, name: str, parse: Callable[[str], Any]) -> None:
        self.name = name
        self.parse = parse

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None):
        if not isinstance(value, str):
            return value  # already parsed (a default, or a value passed in by a program)
        try:
            return self.parse(value)
        except ValueError as exc:
            self.fail(str(exc), param, ctx)


class SizeType(click.ParamType):
    """``WIDTHxHEIGHT`` in pixels, each in 100..10000 -> (width, height)."""

    name = "WIDTHxHEIGHT"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None):
        if isinstance(value, tuple):
            return value
        try:
            w, h = (int(x) for x in str(value).lower().split("x"))
            if not (100 <= w <= 10000 and 100 <= h <= 10000):
                raise ValueError
        except ValueError:
            self.fail(f"expected WIDTHxHEIGHT in pixels (100..10000), got {value!r}", param, ctx)
        return w, h


class FiniteFloat(click.FloatRange):
    """A float in a range that is also finite: click's own range lets ``nan`` through (every
    comparison with it is false), and ``--for nan`` would drive until Ctrl-C."""

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None):
        rv = super().convert(value, param, ctx)
        if not math.isfinite(rv):
            self.fail(f"{value!r} is not a finite number", param, ctx)
        return rv


def finite(
    min: float | None = None, max: float | None = None, *, min_open: bool = False
) -> FiniteFloat:
    """Every float option's type: finite, in [min, max] (either bound may be None; ``min_open``
    excludes min)."""
    return FiniteFloat(min, max, min_open=min_open)


GOAL = OverrideType("X,Y[,TOL]|NAME", parse_goal)
"""``--goal``: ``X,Y`` or ``X,Y,TOL`` in metres, or a place name of the mission's map
(``NAME[,TOL]``) -> :class:`navfusion.overrides.GoalOption`."""
POSE = OverrideType("X,Y,THETA_DEG", parse_pose)
"""``--pose``: the start pose ``X,Y,THETA_DEG`` (m, m, degrees, world frame) ->
:class:`navfusion.overrides.PoseOption`."""
LAW = OverrideType("CONTROLLER=LAW[:P=V,...]", parse_law)
"""``--law``: ``CONTROLLER=LAW[:PARAM=VALUE,...]`` -> :class:`navfusion.overrides.LawOption`."""
SIZE = SizeType()
