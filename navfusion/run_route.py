"""The map route stage of a run: the global planner's path on the mission's map
(:mod:`navfusion.route`, docs/maps.md, docs/planner.md), whose carrot is the loop's goal, and
the waypoint test that goes with it. Units: m.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from navfusion.mission import Mission
from navfusion.route import Route, route_for_map
from p2dx.state import RobotState


def map_route(mission: Mission, params: Any, log_event: Callable[..., None],
              now: Callable[[], float]) -> Route | None:
    """The global planner's route on the mission's map (None without a map); its plan /
    replan / no_path events go to the log with the path (docs/maps.md)."""
    if mission.map is None:
        return None

    def on_event(kind: str, detail: str, fields: dict[str, Any]) -> None:
        log_event(kind, now(), detail, **fields)

    return route_for_map(mission.map, params.robot_width_m / 2.0, on_event=on_event)


def reached(loop: Any, route: Route | None, state: RobotState, w: Any,
            tolerance: Callable[[float], float] | None = None) -> bool:
    """An intermediate waypoint reached: the loop's goal test, or with a route (whose carrot
    is the loop's goal) the robot within the waypoint's tolerance (m) of it; ``tolerance``
    narrows that radius for an uncertain pose (:meth:`navfusion.run_localise.Localisation.
    tolerance`)."""
    if route is None:
        return bool(loop.goal_reached(state))
    tol = tolerance(w.tolerance_m) if tolerance is not None else w.tolerance_m
    return math.hypot(w.x - state.x, w.y - state.y) <= tol
