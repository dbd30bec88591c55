"""Sonar corridor centering (Carelli & Freire, RAS 2003; seed §4.3; navigation-fusion.md §1b).

Error states of a straight corridor: x_t = lateral offset of the robot centre from the centre
line (m, + left), th_t = heading relative to the corridor axis (rad, CCW +). Kinematics
dx_t/dt = v sin th_t, dth_t/dt = w. Law (Lyapunov V = k_x x_t^2/2 + th_t^2/2,
dV/dt = -k_th th_t tanh th_t <= 0):

    w = -k_th * tanh(th_t) - k_x * v * x_t * sin(th_t)/th_t          (rad/s)
    v = v_cruise (a weak opinion; the corridor law does not need to set v)

Estimator (front and rear side sonars: 0 and 15 on the left, 7 and 8 on the right; the beam is
taken to travel along the transducer axis, "diffuse" wall model, so range = perpendicular / cos):

    tan th_L = (r15 - r0) / L,   tan th_R = (r7 - r8) / L,   L = x_front - x_rear (0.226 m)
    D_side = cos(th) (r_f + r_r)/2 + |y_s| cos(th) -/+ x_mid sin(th)
    x_t = (D_R - D_L)/2,  th_t = (th_L + th_R)/2

Silent (information 0) when any of the four readings is missing or beyond ``max_side_range``,
abs(th_t) > ``max_heading`` or the two sides disagree by more than ``max_disagree``.
Sonar noise sigma_r = sigma_r0 + sigma_r_rel * r propagates to var(th_t), var(x_t) and then to
var(w) = k_th^2 var(th_t) + (k_x v)^2 var(x_t) (the ``estimator`` law adds a floor).

Strength (``priority`` method only), the estimator's confidence: s_c = I_c / (I_c + 1/sigma_ref_c^2)
with I_c the information of the covariance law and sigma_ref = (``strength_sigma_v``,
``strength_sigma_w``): the share an inverse-variance mean would give the corridor against a
reference opinion of that standard deviation (default: the goal controller's 0.05 m/s, 0.3 rad/s).
A clean corridor gives s_w ~ 0.9 and, with the weak v opinion (sigma 0.2 m/s), s_v ~ 0.06.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from navfusion.config import ControllerSpec, Param, resolved
from navfusion.controllers.base import SILENT, Proposal
from navfusion.laws import make_law
from p2dx.conventions import LEFT_REAR_SONAR, LEFT_SIDE_SONAR, RIGHT_REAR_SONAR, RIGHT_SIDE_SONAR
from p2dx.params import ModelParams
from p2dx.state import RobotState

GAINS: tuple[Param, ...] = (
    Param("k_theta", 1.0, "1/s", 0.01, 10.0, "heading gain"),
    Param("k_x", 2.5, "1/m^2", 0.0, 50.0, "offset gain (w per (m/s * m))"),
    Param("v_cruise", 0.4, "m/s", 0.0, 2.2, "weak v proposal along the corridor"),
    Param("max_side_range", 2.5, "m", 0.2, 5.0, "a side reading beyond this = no wall"),
    Param("max_heading", math.radians(30.0), "rad", 0.01, 1.4,
          "silent when abs(heading error) exceeds this"),
    Param("max_disagree", math.radians(10.0), "rad", 0.001, 1.0,
          "silent when left and right heading estimates differ by more"),
    Param("sigma_r0", 0.01, "m", 0.0, 1.0, "sonar range noise, constant part"),
    Param("sigma_r_rel", 0.01, "", 0.0, 1.0, "sonar range noise, proportional part"),
    Param("strength_sigma_v", 0.05, "m/s", 1e-4, 10.0,
          "priority method: reference std on v, strength = I/(I + 1/sigma^2)"),
    Param("strength_sigma_w", 0.3, "rad/s", 1e-4, 10.0,
          "priority method: reference std on omega, strength = I/(I + 1/sigma^2)"),
)


@dataclass(frozen=True, slots=True)
class CorridorGeometry:
    """Side transducer layout: x of front/rear (m), abs(y) on each side (m)."""

    x_front: float
    x_rear: float
    y_left: float
    y_right: float

    @classmethod
    def from_params(cls, params: ModelParams) -> CorridorGeometry:
        """Read sonars 0, 15 (left) and 7, 8 (right) from the model's sonar poses."""
        p = params.sonar_poses
        lf, lr = p[LEFT_SIDE_SONAR], p[LEFT_REAR_SONAR]
        rf, rr = p[RIGHT_SIDE_SONAR], p[RIGHT_REAR_SONAR]
        return cls(
            x_front=0.5 * (lf.x_m + rf.x_m),
            x_rear=0.5 * (lr.x_m + rr.x_m),
            y_left=0.5 * (abs(lf.y_m) + abs(lr.y_m)),
            y_right=0.5 * (abs(rf.y_m) + abs(rr.y_m)),
        )


P2DX_GEOMETRY = CorridorGeometry(0.069, -0.157, 0.136, 0.136)


@dataclass(frozen=True, slots=True)
class CorridorEstimate:
    """x_t (m, + left of centre), th_t (rad), their variances, and the wall distances (m)."""

    x_t: float
    th_t: float
    var_x: float
    var_th: float
    d_left: float
    d_right: float
    th_left: float
    th_right: float


def estimate_corridor(
    r_lf: float | None,
    r_lr: float | None,
    r_rf: float | None,
    r_rr: float | None,
    geom: CorridorGeometry = P2DX_GEOMETRY,
    max_side_range: float = 2.5,
    max_heading: float = math.radians(30.0),
    max_disagree: float = math.radians(10.0),
    sigma_r0: float = 0.01,
    sigma_r_rel: float = 0.01,
) -> CorridorEstimate | None:
    """Offset and heading in a straight corridor from the four side ranges (m), or None when no
    corridor is seen (missing/far reading, heading too large, sides disagree)."""
    if r_lf is None or r_lr is None or r_rf is None or r_rr is None:
        return None
    rs = (r_lf, r_lr, r_rf, r_rr)
    if max(rs) > max_side_range:
        return None
    base = geom.x_front - geom.x_rear
    th_l = math.atan2(r_lr - r_lf, base)
    th_r = math.atan2(r_rf - r_rr, base)
    if abs(th_l - th_r) > max_disagree:
        return None
    th = 0.5 * (th_l + th_r)
    if abs(th) > max_heading:
        return None
    c, s = math.cos(th), math.sin(th)
    x_mid = 0.5 * (geom.x_front + geom.x_rear)
    d_l = c * 0.5 * (r_lf + r_lr) + geom.y_left * c + x_mid * s
    d_r = c * 0.5 * (r_rf + r_rr) + geom.y_right * c - x_mid * s
    x_t = 0.5 * (d_r - d_l)
    s2 = [(sigma_r0 + sigma_r_rel * r) ** 2 for r in rs]
    var_th = ((s2[0] + s2[1]) + (s2[2] + s2[3])) / (base * base) / 4.0
    var_x = c * c * ((s2[0] + s2[1]) / 4.0 + (s2[2] + s2[3]) / 4.0) / 4.0
    return CorridorEstimate(x_t, th, var_x, var_th, d_l, d_r, th_l, th_r)


def corridor_law(x_t: float, th_t: float, v: float, k_theta: float, k_x: float) -> float:
    """w (rad/s) = -k_theta tanh(th_t) - k_x v x_t sinc(th_t); x_t m, th_t rad, v m/s."""
    sinc = math.sin(th_t) / th_t if abs(th_t) > 1e-9 else 1.0
    return -k_theta * math.tanh(th_t) - k_x * v * x_t * sinc


def confidence(info: float, info_ref: float) -> float:
    """info / (info + info_ref) in [0, 1) (0 without information); both in the same units."""
    if info <= 0.0:
        return 0.0
    return info / (info + info_ref)


class CorridorController:
    """Corridor centering from the side sonars, with its covariance law."""

    name = "corridor"

    def __init__(self, spec: ControllerSpec, params: ModelParams):
        g = resolved(GAINS, spec.gains)
        self.g = g
        self.geom = CorridorGeometry.from_params(params)
        self.law = make_law(spec.law)
        self.i_ref = (1.0 / g["strength_sigma_v"] ** 2, 1.0 / g["strength_sigma_w"] ** 2)

    def propose(self, state: RobotState, ranges: Sequence[float | None]) -> Proposal:
        g = self.g
        if len(ranges) <= LEFT_REAR_SONAR:
            return SILENT
        est = estimate_corridor(
            ranges[LEFT_SIDE_SONAR], ranges[LEFT_REAR_SONAR],
            ranges[RIGHT_SIDE_SONAR], ranges[RIGHT_REAR_SONAR],
            self.geom, g["max_side_range"], g["max_heading"], g["max_disagree"],
            g["sigma_r0"], g["sigma_r_rel"],
        )
        if est is None:
            return SILENT
        v = state.v if state.v > 0.0 else 0.0
        w = corridor_law(est.x_t, est.th_t, v, g["k_theta"], g["k_x"])
        var_w = g["k_theta"] ** 2 * est.var_th + (g["k_x"] * v) ** 2 * est.var_x
        iv, iw = self.law(min(est.d_left, est.d_right), None, var_w)
        return Proposal(
            g["v_cruise"], w, iv, iw, {"x_t": est.x_t, "th_t": est.th_t},
            confidence(iv, self.i_ref[0]), confidence(iw, self.i_ref[1]),
        )

    def reset(self) -> None:
        """Nothing to forget."""
