"""Sonar corridor centering (Carelli & Freire, RAS 2003; docs/paper.md §4.3; docs/fusion.md §3.3).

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
    x_t = (D_R - D_L)/2,  th_t = (th_L/var_L + th_R/var_R) / (1/var_L + 1/var_R)

(th_t is the inverse-variance mean of the two sides: the plain mean when they are equally
good, var_side = (s_f^2 + s_r^2) / B_side^2 with B_side the separation of the side's two echo
points, L for simultaneous readings.)

Time skew (motion compensation). The ring fires one transducer of each bank (0-7, 8-15) every
40 ms, in order (firmware_mock/sonar.py; P2OS does the same), so the two readings of a pair are
not simultaneous: 0 fires with 8, 7 with 15, and within the 320 ms ring the pairs (0, 15) and
(7, 8) are 40 ms or 280 ms apart. A reading of age a_i = state.t - state.sonar_time[i] s is
brought to the state's time before the wall lines are fitted: its echo point
P_i = (x_i, +-(|y_s| + r_i)) in the robot frame of its firing is moved by the odometry change
over a_i, extrapolated from the current (v, w) along the arc (dpsi = w a, displacement
(v sin(dpsi)/w, v (1 - cos dpsi)/w) in the old frame): P_i' = R(-dpsi) (P_i - disp). Each side's
wall is then the line through its two compensated points (theta_side from its direction, the
mid point gives D_side as above); to first order this is the correction
dr_i ~ -+ (v sin(th) + w x_i) a_i of the perpendicular range. Uncompensated, a 280 ms skew at
0.5 m/s and 8 deg reads th_L = 3.1 deg, th_R = 12.8 deg, and at 10 deg the 10 deg disagreement
gate silences the controller (in effect a ~9 deg heading gate at cruise speed).
The residual: sonar_time is the time of the SIP that carried the reading, up to one SIP cycle
after the firing (``sigma_t`` = 0.03 s ~ 0.1 s/sqrt(12) per reading); its effect on the echo
point, (n . dP_i/dt) sigma_t with n the wall normal, is added to each reading's variance.
The compensation moves a side's echo points closer along the wall when its front reading is
the older one (B = L - v a: 0.086 m instead of 0.226 m at 0.5 m/s and 280 ms) and apart when
the rear one is: the side's var_th follows 1/B^2, and the disagreement gate widens by
sqrt((var_L + var_R) / (var_L + var_R at B = L)) when that is > 1 (the same gate in cross-wall
metres), so noise on a shortened side does not silence the controller. A side whose points
swap order (the robot moved more than L between them) makes the estimator silent. Readings
older than ``max_age`` are not used (the extrapolation would be too long). Readings without a
time (sonar_time None or missing) count as taken at state.t.

Silent (information 0) when any of the four readings is missing, older than ``max_age`` or beyond
``max_side_range``, abs(th_t) > ``max_heading`` or the two sides disagree by more than
``max_disagree``. Sonar noise sigma_r = sigma_r0 + sigma_r_rel * r (plus the timing term)
propagates to var(th_t), var(x_t) and then to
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

from navfusion.controllers.base import SILENT, Proposal
from navfusion.fields import Param
from navfusion.laws import make_law
from navfusion.observations import Observations
from navfusion.registry import BuildContext, ControllerInfo
from navfusion.sonar import SonarObservation, SonarRing
from navfusion.spec import ControllerSpec, resolved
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
    Param("sigma_t", 0.03, "s", 0.0, 1.0,
          "std of a reading's time-stamp error (a SIP stamps what fired in its 100 ms cycle)"),
    Param("max_age", 0.5, "s", 0.05, 5.0,
          "silent when a side reading is older than this (motion compensation horizon)"),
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
    def from_ring(cls, ring: SonarRing) -> CorridorGeometry:
        """Read the ring's side pairs (on a Pioneer: 0, 15 left and 7, 8 right);
        ValueError if the ring has no two side-looking transducers on each side."""
        if ring.side_pairs is None:
            raise ValueError(
                "the corridor controller needs two side-looking (+-90 deg) sonars on each "
                "side; this robot model's ring has not"
            )
        p = ring.mounts
        lf, lr, rf, rr = (p[i] for i in ring.side_pairs)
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


_MIN_BASE2 = 1e-6
"""Smallest squared separation (m^2) of a side's two compensated echo points in the variance."""


def _to_now(px: float, py: float, age: float, v: float, omega: float) -> tuple[float, float]:
    """Robot-frame point (m) seen ``age`` s ago, in the robot frame now, for a robot that moved
    at constant v (m/s), omega (rad/s) since (exact arc)."""
    if age <= 0.0:
        return px, py
    dpsi = omega * age
    if abs(dpsi) < 1e-9:
        dx, dy = v * age, 0.5 * v * age * dpsi
    else:
        dx, dy = v * math.sin(dpsi) / omega, v * (1.0 - math.cos(dpsi)) / omega
    qx, qy = px - dx, py - dy
    c, s = math.cos(dpsi), math.sin(dpsi)
    return c * qx + s * qy, -s * qx + c * qy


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
    *,
    ages: Sequence[float] | None = None,
    v: float = 0.0,
    omega: float = 0.0,
    sigma_t: float = 0.0,
) -> CorridorEstimate | None:
    """Offset and heading in a straight corridor from the four side ranges (m), or None when no
    corridor is seen (missing/far reading, heading too large, sides disagree).

    ``ages``: how long before the estimate time each reading (same order: left front, left rear,
    right front, right rear) was taken (s, >= 0); None = all simultaneous. The readings are
    brought to the estimate time with the robot's current ``v`` (m/s) and ``omega`` (rad/s) (see
    the module doc); ``sigma_t`` (s) is the std of each age, added to the variances.
    """
    if r_lf is None or r_lr is None or r_rf is None or r_rr is None:
        return None
    rs = (r_lf, r_lr, r_rf, r_rr)
    if max(rs) > max_side_range:
        return None
    xs = (geom.x_front, geom.x_rear, geom.x_front, geom.x_rear)
    ys = (geom.y_left + r_lf, geom.y_left + r_lr, -(geom.y_right + r_rf), -(geom.y_right + r_rr))
    if ages is None:
        pts = list(zip(xs, ys, strict=True))
    else:
        pts = [_to_now(xs[k], ys[k], ages[k], v, omega) for k in range(4)]
    (lfx, lfy), (lrx, lry), (rfx, rfy), (rrx, rry) = pts
    if lfx <= lrx or rfx <= rrx:
        return None  # the robot moved more than the baseline between a pair's readings
    # heading of each wall line relative to the robot: th = -atan2(dy, dx), front minus rear
    th_l = -math.atan2(lfy - lry, lfx - lrx)
    th_r = -math.atan2(rfy - rry, rfx - rrx)
    s2 = [(sigma_r0 + sigma_r_rel * r) ** 2 for r in rs]
    if sigma_t > 0.0 and (v != 0.0 or omega != 0.0):
        # cross-wall rate of each echo point (m/s): n . dP/dt with dP/dt = (-v + omega y,
        # -omega x)
        # in the robot frame and the wall normal n = (sin th, cos th) (sign irrelevant)
        s0, c0 = math.sin(0.5 * (th_l + th_r)), math.cos(0.5 * (th_l + th_r))
        for k, (px, py) in enumerate(pts):
            rate = s0 * (-v + omega * py) - c0 * omega * px
            s2[k] += (rate * sigma_t) ** 2
    # a side's heading error is its points' cross-wall errors over their separation, which the
    # compensation shortens (front reading older) or lengthens (rear reading older)
    var_l = (s2[0] + s2[1]) / max((lfx - lrx) ** 2 + (lfy - lry) ** 2, _MIN_BASE2)
    var_r = (s2[2] + s2[3]) / max((rfx - rrx) ** 2 + (rfy - rry) ** 2, _MIN_BASE2)
    # the disagreement gate widens as much as the noise of th_L - th_R grows through shortened
    # separations (never narrows): it stays the same gate in cross-wall metres
    base = geom.x_front - geom.x_rear
    widen = math.sqrt((var_l + var_r) * base * base / (s2[0] + s2[1] + s2[2] + s2[3]))
    if abs(th_l - th_r) > max_disagree * (widen if widen > 1.0 else 1.0):
        return None
    # inverse-variance mean of the two sides (the plain mean for equal variances)
    th = (th_l * var_r + th_r * var_l) / (var_l + var_r)
    var_th = var_l * var_r / (var_l + var_r)
    if abs(th) > max_heading:
        return None
    c, s = math.cos(th), math.sin(th)
    # distance from the robot centre to the line of heading -th through each side's mid point
    d_l = c * 0.5 * (lfy + lry) + s * 0.5 * (lfx + lrx)
    d_r = -(c * 0.5 * (rfy + rry) + s * 0.5 * (rfx + rrx))
    x_t = 0.5 * (d_r - d_l)
    var_x = c * c * ((s2[0] + s2[1]) / 4.0 + (s2[2] + s2[3]) / 4.0) / 4.0
    return CorridorEstimate(x_t, th, var_x, var_th, d_l, d_r, th_l, th_r)


GATES: tuple[str, ...] = ("max_age", "max_side_range", "max_heading", "max_disagree",
                          "sigma_r0", "sigma_r_rel", "sigma_t")
"""The gains :func:`observed_corridor` reads (its ``gates``, in this order)."""

_LAST: tuple = (None,) * 6
"""The last :func:`observed_corridor` call: (state, sonar, sides, geom, gates, estimate). One
tuple, replaced whole, so that a thread reads a consistent entry."""


def observed_corridor(
    state: RobotState,
    sonar: SonarObservation,
    sides: tuple[int, int, int, int],
    geom: CorridorGeometry,
    gates: tuple[float, ...],
) -> CorridorEstimate | None:
    """:func:`estimate_corridor` of one cycle's side readings (sonar numbers ``sides``: left
    front, left rear, right front, right rear), each brought to the cycle time with the state's
    (v m/s, omega rad/s); None when a reading is older than ``max_age`` (s) or no corridor is
    seen. ``gates``: the gains named in :data:`GATES`, in that order.

    Both the context tracker and the corridor controller ask this once per cycle, with the same
    state and observation: the second call with the same ``state`` and ``sonar`` objects
    (immutable, and held by the memo so that no other object can take their identity) and
    equal ``sides``, ``geom`` and ``gates`` returns the first's estimate (the same function of
    the same values). Equal gates give the same numbers: each is only compared or squared, so
    not even the sign of a zero matters (a NaN gate matches only the very same float object,
    tuple equality testing identity first: the same NaN, the same result)."""
    last = _LAST
    if (last[0] is state and last[1] is sonar and last[2] == sides and last[3] == geom
            and last[4] == gates):
        return last[5]
    est = _observed_corridor(state, sonar, sides, geom, gates)
    _remember((state, sonar, sides, geom, gates, est))
    return est


def _remember(entry: tuple) -> None:
    global _LAST
    _LAST = entry


def _observed_corridor(
    state: RobotState, sonar: SonarObservation, sides: tuple[int, int, int, int],
    geom: CorridorGeometry, gates: tuple[float, ...],
) -> CorridorEstimate | None:
    max_age, max_side_range, max_heading, max_disagree, sigma_r0, sigma_r_rel, sigma_t = gates
    times = sonar.times
    now = sonar.now
    ages = []
    for i in sides:
        ts = times[i]
        a = 0.0 if ts is None else now - ts
        if a > max_age:
            return None
        ages.append(a if a > 0.0 else 0.0)
    r = sonar.fresh
    return estimate_corridor(
        r[sides[0]], r[sides[1]], r[sides[2]], r[sides[3]], geom, max_side_range,
        max_heading, max_disagree, sigma_r0, sigma_r_rel,
        ages=ages, v=state.v, omega=state.omega, sigma_t=sigma_t,
    )


def corridor_law(x_t: float, th_t: float, v: float, k_theta: float, k_x: float) -> float:
    """omega (rad/s) = -k_theta tanh(th_t) - k_x v x_t sinc(th_t); x_t m, th_t rad, v m/s."""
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
        ring = SonarRing.from_params(params)
        self.geom = CorridorGeometry.from_ring(ring)
        self.sides = ring.side_pairs
        self.gates = tuple(g[k] for k in GATES)
        self.law = make_law(spec.law, self.name)
        self.i_ref = (1.0 / g["strength_sigma_v"] ** 2, 1.0 / g["strength_sigma_w"] ** 2)

    def propose(self, state: RobotState, obs: Observations) -> Proposal:
        g = self.g
        sonar = obs.sonar
        if sonar is None:
            return SILENT
        # the context tracker asked the same this cycle (with default gains): shared
        est = observed_corridor(state, sonar, self.sides, self.geom, self.gates)
        if est is None:
            return SILENT
        v = state.v if state.v > 0.0 else 0.0
        omega = corridor_law(est.x_t, est.th_t, v, g["k_theta"], g["k_x"])
        var_omega = g["k_theta"] ** 2 * est.var_th + (g["k_x"] * v) ** 2 * est.var_x
        info_v, info_omega = self.law(min(est.d_left, est.d_right), None, var_omega, obs.context)
        return Proposal(
            g["v_cruise"], omega, info_v, info_omega, {"x_t": est.x_t, "th_t": est.th_t},
            confidence(info_v, self.i_ref[0]), confidence(info_omega, self.i_ref[1]),
        )

    def reset(self) -> None:
        """Nothing to forget."""


def _build(spec: ControllerSpec, ctx: BuildContext) -> CorridorController:
    return CorridorController(spec, ctx.params)


INFO = ControllerInfo(
    "corridor",
    "sonar corridor centering (Carelli & Freire), side sonars 0/15 and 7/8, Lyapunov law",
    GAINS,
    default_law="estimator",
    allowed_laws=("estimator", "constant", "goal_aware", "fuzzy"),
    default_priority=2,
    factory=_build,
)
