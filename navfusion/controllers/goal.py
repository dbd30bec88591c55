"""Point-to-point (position) controller after Secchi / Carelli et al.
(docs/paper.md §4.1; docs/fusion.md §3.1).

rho = distance to the goal (m), alpha = wrap(atan2(yd - y, xd - x) - theta) (rad):

    v = max(0, v_max * tanh(rho / rho0) * cos(alpha))        (m/s; no blind reversing)
    w = k_w * alpha + v * sin(alpha) / rho                    (rad/s)

With V = rho^2/2 + alpha^2/2, dV/dt = -rho v cos(alpha) - k_w alpha^2 <= 0 (v > 0 only when
cos(alpha) > 0), so rho, alpha -> 0. The seed writes tanh(rho) (rho in m); rho0 makes the
slow-down distance explicit. Inside the goal tolerance the proposal is (0, 0).
"""

from __future__ import annotations

import math

from navfusion.controllers.base import Proposal
from navfusion.fields import Param
from navfusion.laws import make_law
from navfusion.observations import Observations
from navfusion.registry import BuildContext, ControllerInfo
from navfusion.spec import ControllerSpec, resolved
from p2dx.conventions import wrap_angle
from p2dx.state import RobotState

GAINS: tuple[Param, ...] = (
    Param("v_max", 0.5, "m/s", 0.01, 2.2, "cruise speed far from the goal"),
    Param("k_w", 1.0, "1/s", 0.01, 10.0, "heading gain (rad/s per rad of bearing error)"),
    Param("rho0", 1.0, "m", 0.05, 50.0, "slow-down distance inside tanh(rho/rho0); seed: 1 m"),
)


def goal_law(
    x: float,
    y: float,
    theta: float,
    gx: float,
    gy: float,
    v_max: float,
    k_w: float,
    rho0: float,
    tolerance: float = 0.0,
) -> tuple[float, float, float, float]:
    """The position law. Pose (m, m, rad), goal (m), gains (m/s, 1/s, m), tolerance (m).

    Returns (v m/s, omega rad/s, rho m, alpha rad); (0, 0) once rho <= tolerance.
    """
    dx = gx - x
    dy = gy - y
    rho = math.hypot(dx, dy)
    alpha = wrap_angle(math.atan2(dy, dx) - theta) if rho > 0.0 else 0.0
    if rho <= tolerance or rho == 0.0:
        return 0.0, 0.0, rho, alpha
    th = math.tanh(rho / rho0)
    ca = math.cos(alpha)
    v = v_max * th * ca
    if v < 0.0:
        v = 0.0
    omega = k_w * alpha + v * math.sin(alpha) / rho
    return v, omega, rho, alpha


class GoalController:
    """The point-to-point controller with its covariance law; ``goal`` is settable (m)."""

    name = "goal"

    def __init__(self, spec: ControllerSpec, goal_xy: tuple[float, float], tolerance_m: float):
        g = resolved(GAINS, spec.gains)
        self.v_max, self.k_w, self.rho0 = g["v_max"], g["k_w"], g["rho0"]
        self.law = make_law(spec.law, self.name)
        self.goal = (float(goal_xy[0]), float(goal_xy[1]))
        self.tolerance = float(tolerance_m)

    def set_goal(self, goal_xy: tuple[float, float], tolerance_m: float) -> None:
        """Steer to ``goal_xy`` (m) and stop inside ``tolerance_m`` (m)."""
        self.goal = (float(goal_xy[0]), float(goal_xy[1]))
        self.tolerance = float(tolerance_m)

    def propose(self, state: RobotState, obs: Observations) -> Proposal:
        v, omega, rho, alpha = goal_law(
            state.x, state.y, state.theta, self.goal[0], self.goal[1],
            self.v_max, self.k_w, self.rho0, self.tolerance,
        )
        info_v, info_omega = self.law(rho, None, None, obs.context)
        return Proposal(v, omega, info_v, info_omega, {"rho": rho, "alpha": alpha})

    def reset(self) -> None:
        """Nothing to forget."""


def _build(spec: ControllerSpec, ctx: BuildContext) -> GoalController:
    return GoalController(spec, ctx.goal_xy, ctx.goal_tolerance_m)


INFO = ControllerInfo(
    "goal",
    "point-to-point position controller (Secchi/Carelli), tanh saturation, no reversing",
    GAINS,
    default_law="constant",
    allowed_laws=("constant", "goal_bearing", "fuzzy"),
    default_priority=1,
    factory=_build,
)
