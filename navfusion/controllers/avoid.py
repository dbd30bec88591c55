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
their +-140 deg/s proposals cancel. When both 3 and 4 carry information, every active sonar is
forced to the same turn sign: toward the side with less obstacle information (sum over 1..3 vs
4..6), keeping the previous choice while the sides differ by less than ``hysteresis`` (relative);
the choice is forgotten once sonars 3 and 4 are both silent.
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
) -> tuple[Proposal, int]:
    """Pure avoidance law.

    Args:
        ranges: sonar ranges indexed by sonar number (m; None = no usable reading); only
            indices 1..6 are read.
        table: :func:`sonar_table` output.
        law: bound covariance law (range -> information).
        tie_break, hysteresis, prev_sign: tie-break switch, relative hysteresis and the previous
            forced turn sign (+1 left, -1 right, 0 none).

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
    act3 = ivs[2] > 0.0 or iws[2] > 0.0
    act4 = ivs[3] > 0.0 or iws[3] > 0.0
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
    return Proposal(v, w, sIv, sIw, {"turn": forced, "iw": iws}), sign


class AvoidController:
    """Obstacle avoidance over sonars 1..6, with the tie-break memory."""

    name = "avoid"

    def __init__(self, spec: ControllerSpec):
        g = resolved(GAINS, spec.gains)
        self.table = sonar_table(g["v_gain"], g["w_gain"])
        self.tie_break = g["tie_break"] >= 0.5
        self.hysteresis = g["hysteresis"]
        self.law = make_law(spec.law)
        self.sign = 0

    def propose(self, state: RobotState, ranges: Sequence[float | None]) -> Proposal:
        p, self.sign = avoid_law(
            ranges, self.table, self.law, self.tie_break, self.hysteresis, self.sign
        )
        return p

    def reset(self) -> None:
        """Forget the tie-break side."""
        self.sign = 0
