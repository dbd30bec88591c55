"""The controllers whose outputs are fused, and their registry :data:`CONTROLLERS`."""

from __future__ import annotations

from navfusion.config import ControllerInfo, ControllerSpec
from navfusion.controllers import avoid, corridor, flow, goal
from navfusion.controllers.avoid import AvoidController, avoid_law, sonar_table
from navfusion.controllers.base import SILENT, Controller, Proposal
from navfusion.controllers.corridor import CorridorController, corridor_law, estimate_corridor
from navfusion.controllers.goal import GoalController, goal_law
from p2dx.params import ModelParams

CONTROLLERS: dict[str, ControllerInfo] = {
    "goal": ControllerInfo(
        "goal",
        "point-to-point position controller (Secchi/Carelli), tanh saturation, no reversing",
        goal.GAINS,
        default_law="constant",
        allowed_laws=("constant",),
        default_priority=1,
    ),
    "avoid": ControllerInfo(
        "avoid",
        "sonar obstacle avoidance over sonars 1..6 (seed §4.2), own information filter, "
        "dead-ahead tie-break",
        avoid.GAINS,
        default_law="inverse_distance",
        allowed_laws=("inverse_distance", "distance"),
        default_priority=3,
    ),
    "corridor": ControllerInfo(
        "corridor",
        "sonar corridor centering (Carelli & Freire), side sonars 0/15 and 7/8, Lyapunov law",
        corridor.GAINS,
        default_law="estimator",
        allowed_laws=("estimator", "constant"),
        default_priority=2,
    ),
    "flow": ControllerInfo(
        "flow",
        "optical-flow corridor following (seed §4.4): future work, not runnable",
        flow.GAINS,
        default_law="estimator",
        allowed_laws=("estimator", "constant"),
        default_priority=2,
        available=False,
        unavailable_reason=flow.UNAVAILABLE,
    ),
}


def build_controller(
    spec: ControllerSpec,
    params: ModelParams,
    goal_xy: tuple[float, float],
    goal_tolerance_m: float,
) -> Controller:
    """Instantiate the controller named by ``spec`` (ValueError if unknown or unavailable)."""
    if spec.name == "goal":
        return GoalController(spec, goal_xy, goal_tolerance_m)
    if spec.name == "avoid":
        return AvoidController(spec)
    if spec.name == "corridor":
        return CorridorController(spec, params)
    if spec.name == "flow":
        raise ValueError(f"controller 'flow': {flow.UNAVAILABLE}")
    raise ValueError(f"unknown controller {spec.name!r}; known: {', '.join(CONTROLLERS)}")


__all__ = [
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
