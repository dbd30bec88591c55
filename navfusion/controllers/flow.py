"""Optical-flow corridor following (docs/paper.md §4.4; docs/fusion.md §3.4; docs/flow.md).

The flow-balance law: a robot in a corridor sees the nearer wall stream past faster, so it
steers away from the side with the larger translational flow. With F_L, F_R the de-rotated
nearness rates v / D of the left and right walls (1/s, :mod:`navfusion.flow`):

    w_of = -k_of * (F_L - F_R) / (F_L + F_R)        (rad/s; omega-only, H = [0 1])

In a corridor of half width W with the robot y off the centre line (+ left), D_L = W - y and
D_R = W + y, so w_of = -k_of y / W: a centring law whose gain does not depend on the speed or
the corridor's width. Its variance, propagated from each side's sigma_F:

    var_w = (2 k_of / S^2)^2 (F_R^2 sigma_L^2 + F_L^2 sigma_R^2),   S = F_L + F_R

plus the de-rotation's share: an error e (rad) in the odometry's rotation between the two
frames moves every bearing rate by e / dt, which adds e / (dt sin^2 b) to F_L and takes it
from F_R: (2 k_of e_F / S)^2 with e_F = ``sigma_dtheta`` / (dt mean sin^2 b). On a Pioneer the
odometry heading's quantum alone is 2 pi / 4096 = 0.0015 rad, which at 10 frames/s is already
the size of the flow signal's differences near the centre line (docs/flow.md). The default
0.0008 rad is that quantum's error on the difference of two headings (2 pi / 4096 / sqrt(6) =
0.0006 rad) plus a little timing; the flow's omega error measured against the law at the true
pose in the ``textured`` corridors (0.03 rad/s RMS) bounds the whole de-rotation error at
~0.0005 rad (docs/results.md), and 0.002 rad made the flow's sigma_w 4 to 5 times its error.
Then the covariance law (``flow_quality`` by default) adds a floor and the frame's age. Silent
when there is no fresh frame pair, the robot moves slower than ``v_min``, S < ``f_min`` or a
side is unmeasured (a blank wall: no trackable points).

The controller reads the ``camera`` observation (:mod:`navfusion.sources.camera`): it keeps the
previous frame and pairs it with each new one (at most ``max_gap_s`` apart); the rotation
between them comes from the odometry at the two capture times. Until the next frame it repeats
its last estimate, older by then: the law lowers its information with the age.
"""

from __future__ import annotations

import math
from typing import Any

from navfusion.controllers.base import SILENT, Proposal
from navfusion.fields import Param
from navfusion.flow import FlowMeasurement, FlowRegions, measure_flow
from navfusion.laws import make_law
from navfusion.observations import Observations
from navfusion.registry import BuildContext, ControllerInfo
from navfusion.spec import ControllerSpec, resolved
from p2dx.state import RobotState

GAINS: tuple[Param, ...] = (
    Param("k_of", 1.0, "rad/s", 0.0, 10.0, "flow-balance gain"),
    Param("f_min", 0.05, "1/s", 0.0, 10.0, "silent below this total nearness rate"),
    Param("v_min", 0.05, "m/s", 0.0, 1.0, "silent below this speed"),
    Param("max_gap_s", 0.5, "s", 0.01, 5.0, "two frames further apart are not paired"),
    Param("b_min_deg", 30.0, "deg", 1.0, 80.0, "flow regions: from this bearing off the axis"),
    Param("b_max_deg", 58.0, "deg", 2.0, 85.0,
          "flow regions: to this bearing (within the camera's half field of view)"),
    Param("sigma_dtheta", 0.0008, "rad", 0.0, 1.0,
          "error of the odometry's rotation between two frames (de-rotation): the heading "
          "quantum's 2 pi / 4096 / sqrt(6) plus timing"),
)


def flow_law(
    f_left: float, f_right: float, sigma_left: float, sigma_right: float, k_of: float = 1.0,
    f_min: float = 0.05, sigma_rot: float = 0.0,
) -> tuple[float, float] | None:
    """(omega rad/s, its variance (rad/s)^2) of the flow-balance law from the two nearness
    rates (1/s) and their independent standard deviations (1/s); ``sigma_rot`` (1/s) is the
    de-rotation's error, common to both sides with opposite signs (it adds to F_L what it
    takes from F_R). None when silent (S < f_min or a side unmeasured)."""
    s = f_left + f_right
    if s < f_min or f_left < 0.0 or f_right < 0.0:
        return None
    if not (math.isfinite(sigma_left) and math.isfinite(sigma_right)):
        return None
    w = -k_of * (f_left - f_right) / s
    g = 2.0 * k_of / (s * s)
    var = g * g * (f_right * f_right * sigma_left ** 2 + f_left * f_left * sigma_right ** 2)
    var += (2.0 * k_of * sigma_rot / s) ** 2  # d(F_L - F_R) = 2 e, dS = 0
    return w, var


class FlowController:
    """Flow-balance corridor following from the camera, with its covariance law."""

    name = "flow"

    def __init__(self, spec: ControllerSpec, ctx: BuildContext | None = None) -> None:
        self.g = g = resolved(GAINS, spec.gains)
        self.law = make_law(spec.law, self.name)
        self.regions = FlowRegions(math.radians(g["b_min_deg"]), math.radians(g["b_max_deg"]))
        self.reset()

    def reset(self) -> None:
        """Forget the previous frame and the last estimate."""
        self._prev: Any = None
        self._est: tuple[float, float, dict[str, Any]] | None = None
        self.last: FlowMeasurement | None = None

    def _pair(self, cam: Any) -> None:
        prev, self._prev = self._prev, cam
        self._est = None
        if prev is None or prev.pose is None or cam.pose is None:
            return
        dt = cam.t - prev.t
        if not 0.0 < dt <= self.g["max_gap_s"]:
            return
        dx, dy = cam.pose[0] - prev.pose[0], cam.pose[1] - prev.pose[1]
        dth = math.remainder(cam.pose[2] - prev.pose[2], math.tau)
        ds = math.hypot(dx, dy)
        if ds / dt < self.g["v_min"]:
            return
        m = measure_flow(prev.image, cam.image, dt, dth, cam.hfov_rad, self.regions,
                         slip=cam.x_m * dth / ds)
        self.last = m
        b = 0.5 * (self.regions.b_min_rad + self.regions.b_max_rad)
        e_f = self.g["sigma_dtheta"] / (dt * math.sin(b) ** 2)
        out = flow_law(m.left.f, m.right.f, m.left.sigma, m.right.sigma, self.g["k_of"],
                       self.g["f_min"], e_f)
        detail = {"f_left": round(m.left.f, 4), "f_right": round(m.right.f, 4),
                  "n_left": m.left.n, "n_right": m.right.n}
        if out is not None:
            self._est = (out[0], out[1], detail)

    def propose(self, state: RobotState, obs: Observations) -> Proposal:
        cam = obs.get("camera")
        if cam is None or cam.stale:
            return SILENT
        if self._prev is None or cam.seq != self._prev.seq:
            self._pair(cam)
        if self._est is None or state.v < self.g["v_min"]:
            return SILENT
        w, var_w, detail = self._est
        info_v, info_omega = self.law(cam.age_s, None, var_w, obs.context)
        return Proposal(state.v, w, info_v, info_omega,
                        {**detail, "age_s": round(cam.age_s, 3)})


def _build(spec: ControllerSpec, ctx: BuildContext) -> FlowController:
    return FlowController(spec, ctx)


INFO = ControllerInfo(
    "flow",
    "optical-flow corridor following (docs/paper.md §4.4): flow balance of the camera's left "
    "and right walls (docs/flow.md)",
    GAINS,
    default_law="flow_quality",
    allowed_laws=("flow_quality", "estimator", "constant"),
    default_priority=2,
    factory=_build,
)
