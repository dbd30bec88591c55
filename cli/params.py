"""click parameter types of the mission commands: ``--goal X,Y[,TOL]`` and ``--law
CONTROLLER=LAW[:P=V,...]`` read into :mod:`navfusion.overrides` values (a bad value is a
usage error naming the option)."""

from __future__ import annotations

from typing import Any

import click


class GoalType(click.ParamType):
    """``X,Y`` or ``X,Y,TOL`` in metres -> :class:`navfusion.overrides.GoalOption`."""

    name = "X,Y[,TOL]"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None):
        from navfusion.overrides import GoalOption, parse_goal

        if isinstance(value, GoalOption):
            return value
        try:
            return parse_goal(str(value))
        except ValueError as exc:
            self.fail(str(exc), param, ctx)


class LawType(click.ParamType):
    """``CONTROLLER=LAW[:PARAM=VALUE,...]`` -> :class:`navfusion.overrides.LawOption`."""

    name = "CONTROLLER=LAW[:P=V,...]"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None):
        from navfusion.overrides import LawOption, parse_law

        if isinstance(value, LawOption):
            return value
        try:
            return parse_law(str(value))
        except ValueError as exc:
            self.fail(str(exc), param, ctx)


GOAL = GoalType()
LAW = LawType()
