"""Sonar obstacle avoidance (seed §4.2; navigation-fusion.md §1d, §7).

Each front sonar i = 1..6 (ARIA numbering: +50, +30, +10, -10, -30, -50 deg, i.e. sonar 1 is
front-left) proposes

    w_i = w_gain / (i - 3.5)          seed: 70/(i - 3.5) deg/s   -> w_gain = 1.2217 rad/s
    v_i = v_gain * abs(i - 3.5)       seed: 80 abs(i - 3.5) mm/s -> v_gain = 0.08 m/s

With ARIA numbering and CCW-positive w this turns AWAY from the obstacle (sonar 1, on the left,
gives w < 0: turn right). The six proposals are fused by their own information filter (no
prior: an inverse-information weighted mean, seed: "fused through a decentralized information
filter"), with each sonar's information from the covariance law of its measured range (seed:
variance = distance). The controller's output information is the sum of the sonars'.

Tie-break (navigation-fusion.md §7): an obstacle dead ahead lights sonars 3 and 4 equally and
their +-140 deg/s proposals cancel. When both 3 and 4 carry information and read nearer than
``tie_break_range`` (1.5 m, the default activation distance), every active sonar is
forced to the same turn sign: toward the side with less obstacle information (sum over 1..3 vs
4..6), keeping the previous choice while the sides differ by less than ``hysteresis`` (relative);
the choice is forgotten once sonars 3 and 4 are both inactive (silent or beyond the range).

Strength (``priority`` method only): the activation ramp of the nearest obstacle, normalised
to reach 1 at ``strength_full``: s_c = min(1, max_i I_i,c / I_c(strength_full)), with I_i,c the
information the covariance law gives sonar i and I_c(d) the law's information at range d. With
``inverse_distance`` that is g(d)/g(strength_full) (0 beyond the activation distance); with the
seed's ``distance`` law it is strength_full/d (never 0: far sonars keep a small strength).
"""

from __future__ import annotations

from collections.abc import Sequence

from navfusion.config import ControllerSpec, Param, resolved
from navfusion.controllers.base import Proposal
from navfusion.laws import LawFn, make_law
from p2dx.conventions import FRONT_SONARS
from p2dx.state import RobotState

GAINS: tuple[Param, ...] = (
    Param("v_gain", 0.08, "m/s", 0.0, 2.0, "v_i = v_gain*abs(i-3.5); seed 80 mm/s"),
    Param("w_gain", 1.2217304763960306, "rad/s", 0.0, 10.0,
          "w_i = w_gain/(i-3.5); seed 70 deg/s"),
    Param("tie_break", 1.0, "", 0.0, 1.0, "1 = dead-ahead tie-break on, 0 = off (seed)"),
    Param("hysteresis", 0.3, "", 0.0, 1.0,
          "keep the previous turn side while the sides differ by less than this fraction"),
    Param("tie_break_range", 1.5, "m", 0.1, 10.0,
          "the tie-break engages only when sonars 3 and 4 both read nearer than this"),
    Param("strength_full", 0.5, "m", 0.05, 5.0,
          "priority method: the strength reaches 1 for an obstacle at this sonar range"),
)


def sonar_table(v_gain: float, w_gain: float) -> tuple[tuple[float, float], ...]:
    """The seed's per-sonar (v_i m/s, w_i rad/s) for i = 1..6 (ARIA numbering)."""
    return tuple((v_gain * abs(i - 3.5), w_gain / (i - 3.5)) for i in FRONT_SONARS)


def avoid_law(
    ranges: Sequence[float | None],
    table: Sequence[tuple[float, float]],
    law: LawFn,
    tie_break: bool = True,
    hysteresis: float = 0.3,
    prev_sign: int = 0,
    full_info: tuple[float, float] | None = None,
    tie_break_range: float = 1.5,
) -> tuple[Proposal, int]:
    """Pure avoidance law.

    Args:
        ranges: sonar ranges indexed by sonar number (m; None = no usable reading); only
            indices 1..6 are read.
        table: :func:`sonar_table` output.
        law: bound covariance law (range -> information).
        tie_break, hysteresis, prev_sign: tie-break switch, relative hysteresis and the previous
            forced turn sign (+1 left, -1 right, 0 none).
        full_info: the law's (Iv, Iw) at which the strength is 1 (see the module doc); None
            leaves the proposal's strength unset (1 wherever it has information).
        tie_break_range: sonars 3 and 4 count as "both lit" only nearer than this (m): with an
            always-on law (the seed's ``distance``) information alone would keep the
            tie-break engaged in free space.

    Returns:
        (proposal, new_sign). The proposal's detail has the per-sonar information ``"iw"``
        and the forced turn sign ``"turn"``.
    """
    ivs = [0.0] * 6
    iws = [0.0] * 6
    for k in range(6):
        d = ranges[k + 1] if k + 1 < len(ranges) else None
        if d is not None:
            ivs[k], iws[k] = law(d, None, None)
    sign = prev_sign
    d3 = ranges[3] if len(ranges) > 3 else None
    d4 = ranges[4] if len(ranges) > 4 else None
    act3 = (ivs[2] > 0.0 or iws[2] > 0.0) and d3 is not None and d3 < tie_break_range
    act4 = (ivs[3] > 0.0 or iws[3] > 0.0) and d4 is not None and d4 < tie_break_range
    forced = 0
    if tie_break and act3 and act4:
        left = iws[0] + iws[1] + iws[2] + ivs[0] + ivs[1] + ivs[2]
        right = iws[3] + iws[4] + iws[5] + ivs[3] + ivs[4] + ivs[5]
        big = left if left > right else right
        if sign == 0 or abs(left - right) >= hysteresis * big:
            sign = 1 if left <= right else -1
        forced = sign
    elif not act3 and not act4:
        sign = 0
    sv = sIv = sw = sIw = 0.0
    for k in range(6):
        vi, wi = table[k]
        if forced:
            wi = forced * abs(wi)
        iv, iw = ivs[k], iws[k]
        sv += iv * vi
        sIv += iv
        sw += iw * wi
        sIw += iw
    v = sv / sIv if sIv > 0.0 else 0.0
    w = sw / sIw if sIw > 0.0 else 0.0
    st_v = st_w = None
    if full_info is not None:
        st_v = _ramp_strength(max(ivs), full_info[0])
        st_w = _ramp_strength(max(iws), full_info[1])
    return Proposal(v, w, sIv, sIw, {"turn": forced, "iw": iws}, st_v, st_w), sign


def _ramp_strength(i_near: float, i_full: float) -> float:
    """min(1, i_near / i_full); 1 when the law gives no information at the full distance."""
    if i_near <= 0.0:
        return 0.0
    if i_full <= 0.0:
        return 1.0
    r = i_near / i_full
    return r if r < 1.0 else 1.0


class AvoidController:
    """Obstacle avoidance over sonars 1..6, with the tie-break memory."""

    name = "avoid"

    def __init__(self, spec: ControllerSpec):
        g = resolved(GAINS, spec.gains)
        self.table = sonar_table(g["v_gain"], g["w_gain"])
        self.tie_break = g["tie_break"] >= 0.5
        self.hysteresis = g["hysteresis"]
        self.tie_break_range = g["tie_break_range"]
        self.law = make_law(spec.law)
        self.full_info = self.law(g["strength_full"], None, None)
        self.sign = 0

    def propose(self, state: RobotState, ranges: Sequence[float | None]) -> Proposal:
        p, self.sign = avoid_law(
            ranges, self.table, self.law, self.tie_break, self.hysteresis, self.sign,
            self.full_info, self.tie_break_range,
        )
        return p

    def reset(self) -> None:
        """Forget the tie-break side."""
        self.sign = 0
