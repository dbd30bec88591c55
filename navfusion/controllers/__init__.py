"""The controllers whose outputs are fused, and their registry :data:`CONTROLLERS`.

Each controller module declares ``INFO`` (a :class:`~navfusion.registry.ControllerInfo` with
its gains, laws, default priority and factory); adding a controller is one new module plus its
name in :data:`BUILTIN`. docs/architecture.md has a worked example.
"""

from __future__ import annotations

from importlib import import_module

from navfusion.controllers.avoid import AvoidController, avoid_law, sonar_table
from navfusion.controllers.base import SILENT, Controller, Proposal
from navfusion.controllers.corridor import CorridorController, corridor_law, estimate_corridor
from navfusion.controllers.goal import GoalController, goal_law
from navfusion.registry import BuildContext, ControllerInfo, Registry
from navfusion.spec import ControllerSpec

BUILTIN: tuple[str, ...] = ("goal", "avoid", "corridor", "flow", "planner")
"""The modules of :mod:`navfusion.controllers` registered at import, in this order."""

CONTROLLERS: Registry[ControllerInfo] = Registry("controller")
"""Every controller by name."""

for _name in BUILTIN:
    CONTROLLERS.register(import_module(f"navfusion.controllers.{_name}").INFO)


def build_controller(spec: ControllerSpec, ctx: BuildContext) -> Controller:
    """Instantiate the controller named by ``spec`` (ValueError if unknown or unavailable)."""
    info = CONTROLLERS.get(spec.name)
    if info is None:
        raise ValueError(f"unknown controller {spec.name!r}; known: {', '.join(CONTROLLERS)}")
    if info.factory is None or not info.available:
        raise ValueError(f"controller {spec.name!r}: {info.unavailable_reason}")
    return info.factory(spec, ctx)


__all__ = [
    "BUILTIN",
    "CONTROLLERS",
    "SILENT",
    "AvoidController",
    "Controller",
    "CorridorController",
    "GoalController",
    "Proposal",
    "avoid_law",
    "build_controller",
    "corridor_law",
    "estimate_corridor",
    "goal_law",
    "sonar_table",
]
