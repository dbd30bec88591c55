"""Sonar obstacle avoidance (docs/paper.md §4.2; docs/fusion.md §3.2, §12).

Each front sonar i = 1..6 (ARIA numbering: +50, +30, +10, -10, -30, -50 deg, i.e. sonar 1 is
front-left) proposes

    w_i = w_gain / (i - 3.5)          seed: 70/(i - 3.5) deg/s   -> w_gain = 1.2217 rad/s
    v_i = v_gain * abs(i - 3.5)       seed: 80 abs(i - 3.5) mm/s -> v_gain = 0.08 m/s

With ARIA numbering and CCW-positive w this turns AWAY from the obstacle (sonar 1, on the left,
gives w < 0: turn right). The six proposals are fused by their own information filter (no
prior: an inverse-information weighted mean, seed: "fused through a decentralized information
filter"), with each sonar's information from the covariance law of its measured range (seed:
variance = distance). The controller's output information is the sum of the sonars'.

Tie-break (docs/fusion.md §3.2): an obstacle dead ahead lights sonars 3 and 4 equally and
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

More range sensors (docs/can.md): every observation in the bundle with ``fresh_ranges()`` and a
``law`` (a sensor group such as the CAN board, :mod:`navfusion.sources.can_range`) adds its
forward-facing readings as members of the same filter, each with the group's own covariance
law. A sensor at heading h sits where a seed sonar at that heading would: p = -h / 20 deg in
units of i - 3.5, so v = v_gain abs(p) and w = w_gain / p, with abs(p) >= 0.5 (sonars 3 and
4). A sensor within 10 deg of dead ahead cannot say which way to turn: it engages the
tie-break like sonars 3 and 4 together, and its turn follows the forced sign.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

from navfusion.controllers.base import Proposal
from navfusion.fields import Param
from navfusion.laws import make_law
from navfusion.observations import Observations
from navfusion.registry import BuildContext, ControllerInfo, LawFn
from navfusion.sonar import SonarObservation, SonarRing
from navfusion.spec import ControllerSpec, LawSpec, resolved
from p2dx.state import RobotState

SEED_FRONT = (1, 2, 3, 4, 5, 6)
"""The seed paper's obstacle sonars i = 1..6 on a Pioneer ring (+50 ... -50 deg): the default
``front`` of :func:`avoid_law`; a controller uses its ring's ``front`` (:mod:`navfusion.sonar`)."""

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


SEED_STEP_RAD = math.radians(20.0)
"""Heading between neighbouring seed sonars (rad): one unit of i - 3.5."""


class ExtraRow(NamedTuple):
    """One reading of another sensor group as a member of the filter: its proposal (v m/s,
    w rad/s), its information (Iv, Iw), dead ahead or not, and the range (m)."""

    v: float
    omega: float
    info_v: float
    info_omega: float
    ahead: bool
    range_m: float


def extra_rows(
    readings: Sequence[tuple[float, float, LawFn]], v_gain: float, w_gain: float
) -> tuple[ExtraRow, ...]:
    """Rows for ``(heading rad, range m, law)`` readings (see the module doc); readings
    facing sideways or backwards (abs(heading) >= 90 deg) are left out."""
    rows = []
    for heading, d, law in readings:
        if abs(heading) >= 0.5 * math.pi:
            continue
        p = -heading / SEED_STEP_RAD
        ahead = abs(p) < 0.5
        p = math.copysign(max(abs(p), 0.5), p) if p != 0.0 else 0.5
        iv, iw = law(d, None, None)
        rows.append(ExtraRow(v_gain * abs(p), w_gain / p, iv, iw, ahead, d))
    return tuple(rows)


def sonar_table(v_gain: float, w_gain: float, n: int = 6) -> tuple[tuple[float, float], ...]:
    """The seed's per-sonar (v_i m/s, w_i rad/s) for the ``n`` front sonars, left to right:
    i = 1..n around the centre c = (n + 1)/2, v_i = v_gain abs(i - c), w_i = w_gain/(i - c)
    (the seed's i - 3.5 for n = 6; ``n`` must be even so no sonar sits at the centre)."""
    if n < 2 or n % 2:
        raise ValueError(f"the avoid controller needs an even number of front sonars, got {n}")
    c = 0.5 * (n + 1)
    return tuple((v_gain * abs(i - c), w_gain / (i - c)) for i in range(1, n + 1))


def avoid_law(
    ranges: Sequence[float | None],
    table: Sequence[tuple[float, float]],
    law: LawFn,
    tie_break: bool = True,
    hysteresis: float = 0.3,
    prev_sign: int = 0,
    full_info: tuple[float, float] | None = None,
    tie_break_range: float = 1.5,
    front: Sequence[int] = SEED_FRONT,
    extra: Sequence[ExtraRow] = (),
) -> tuple[Proposal, int]:
    """Pure avoidance law.

    Args:
        ranges: sonar ranges indexed by sonar number (m; None = no usable reading); only
            the ``front`` indices are read.
        table: :func:`sonar_table` output, one row per ``front`` sonar.
        law: bound covariance law (range -> information).
        tie_break, hysteresis, prev_sign: tie-break switch, relative hysteresis and the previous
            forced turn sign (+1 left, -1 right, 0 none).
        full_info: the law's (Iv, Iw) at which the strength is 1 (see the module doc); None
            leaves the proposal's strength unset (1 wherever it has information).
        tie_break_range: sonars 3 and 4 count as "both lit" only nearer than this (m): with an
            always-on law (the seed's ``distance``) information alone would keep the
            tie-break engaged in free space.
        front: the obstacle sonars, left to right (the ring's ``front``); the middle two are
            the dead-ahead pair of the tie-break, the halves its sides.
        extra: other sensors' readings as members (:func:`extra_rows`).

    Returns:
        (proposal, new_sign). The proposal's detail has the per-sonar information ``"iw"``
        and the forced turn sign ``"turn"``.
    """
    n = len(front)
    nr = len(ranges)
    infos_v = [0.0] * n
    infos_omega = [0.0] * n
    for k, i in enumerate(front):
        d = ranges[i] if i < nr else None
        if d is not None:
            infos_v[k], infos_omega[k] = law(d, None, None)
    sign = prev_sign
    h = n // 2
    i3, i4 = front[h - 1], front[h]  # the dead-ahead pair: sonars 3 and 4 on a Pioneer
    d3 = ranges[i3] if i3 < nr else None
    d4 = ranges[i4] if i4 < nr else None
    lit3 = infos_v[h - 1] > 0.0 or infos_omega[h - 1] > 0.0
    lit4 = infos_v[h] > 0.0 or infos_omega[h] > 0.0
    act3 = lit3 and d3 is not None and d3 < tie_break_range
    act4 = lit4 and d4 is not None and d4 < tie_break_range
    forced = 0
    act_x = bool(extra) and any(  # no generator built for the sonar ring alone
        r.ahead and (r.info_v > 0.0 or r.info_omega > 0.0) and r.range_m < tie_break_range
        for r in extra
    )
    if tie_break and ((act3 and act4) or act_x):
        left = right = 0.0  # summed in the seed's order: omega then v, left to right
        for k in range(h):
            left += infos_omega[k]
        for k in range(h):
            left += infos_v[k]
        for k in range(h, n):
            right += infos_omega[k]
        for k in range(h, n):
            right += infos_v[k]
        for r in extra:
            if not r.ahead:
                if r.omega < 0.0:  # turns right: the obstacle is on the left
                    left += r.info_omega + r.info_v
                else:
                    right += r.info_omega + r.info_v
        big = left if left > right else right
        if sign == 0 or abs(left - right) >= hysteresis * big:
            sign = 1 if left <= right else -1
        forced = sign
    elif not act3 and not act4 and not act_x:
        sign = 0
    sum_v = info_v = sum_omega = info_omega = 0.0
    for k in range(n):
        v_k, omega_k = table[k]
        if forced:
            omega_k = forced * abs(omega_k)
        i_v, i_omega = infos_v[k], infos_omega[k]
        sum_v += i_v * v_k
        info_v += i_v
        sum_omega += i_omega * omega_k
        info_omega += i_omega
    for r in extra:
        omega_k = forced * abs(r.omega) if forced else r.omega
        sum_v += r.info_v * r.v
        info_v += r.info_v
        sum_omega += r.info_omega * omega_k
        info_omega += r.info_omega
    v = sum_v / info_v if info_v > 0.0 else 0.0
    omega = sum_omega / info_omega if info_omega > 0.0 else 0.0
    st_v = st_omega = None
    if full_info is not None:
        if extra:
            st_v = _ramp_strength(max([*infos_v, *(r.info_v for r in extra)]), full_info[0])
            st_omega = _ramp_strength(max([*infos_omega, *(r.info_omega for r in extra)]),
                                      full_info[1])
        else:  # the same maxima, without the copies
            st_v = _ramp_strength(max(infos_v), full_info[0])
            st_omega = _ramp_strength(max(infos_omega), full_info[1])
    detail: dict = {"turn": forced, "iw": infos_omega}  # "iw": the log's key, for old logs
    if extra:
        detail["extra_iw"] = [r.info_omega for r in extra]
    return Proposal(v, omega, info_v, info_omega, detail, st_v, st_omega), sign


def _ramp_strength(i_near: float, i_full: float) -> float:
    """min(1, i_near / i_full); 1 when the law gives no information at the full distance."""
    if i_near <= 0.0:
        return 0.0
    if i_full <= 0.0:
        return 1.0
    r = i_near / i_full
    return r if r < 1.0 else 1.0


class AvoidController:
    """Obstacle avoidance over the ring's front sonars, with the tie-break memory."""

    name = "avoid"

    def __init__(self, spec: ControllerSpec, ring: SonarRing):
        g = resolved(GAINS, spec.gains)
        self.front = ring.front
        self.table = sonar_table(g["v_gain"], g["w_gain"], len(ring.front))
        self.tie_break = g["tie_break"] >= 0.5
        self.hysteresis = g["hysteresis"]
        self.tie_break_range = g["tie_break_range"]
        self.law = make_law(spec.law)
        self.full_info = self.law(g["strength_full"], None, None)
        self.v_gain, self.w_gain = g["v_gain"], g["w_gain"]
        self._group_laws: dict[tuple, LawFn] = {}  # by (law name, params)
        self.sign = 0

    def propose(self, state: RobotState, obs: Observations) -> Proposal:
        sonar = obs.sonar
        ranges = sonar.fresh if sonar is not None else ()
        extra: tuple[ExtraRow, ...] = ()
        # the sonar ring's own observation is not one (a named tuple without the method:
        # skipped by type, as a failed hasattr costs an exception each cycle)
        groups = [o for o in obs.items.values()
                  if type(o) is not SonarObservation and hasattr(o, "fresh_ranges")]
        if groups:
            readings = []
            for o in groups:
                spec: LawSpec = o.law  # type: ignore[attr-defined]
                key = (spec.name, tuple(sorted(spec.params.items())))
                law = self._group_laws.get(key)
                if law is None:
                    law = self._group_laws[key] = make_law(spec)
                readings += [(m.heading_rad, r, law)
                             for m, r in o.fresh_ranges()]  # type: ignore[attr-defined]
            extra = extra_rows(readings, self.v_gain, self.w_gain)
        p, self.sign = avoid_law(
            ranges, self.table, self.law, self.tie_break, self.hysteresis, self.sign,
            self.full_info, self.tie_break_range, self.front, extra,
        )
        return p

    def reset(self) -> None:
        """Forget the tie-break side."""
        self.sign = 0


def _build(spec: ControllerSpec, ctx: BuildContext) -> AvoidController:
    return AvoidController(spec, ctx.ring)


INFO = ControllerInfo(
    "avoid",
    "sonar obstacle avoidance over sonars 1..6 (docs/paper.md §4.2), own information filter, "
    "dead-ahead tie-break",
    GAINS,
    default_law="inverse_distance",
    allowed_laws=("inverse_distance", "distance"),
    default_priority=3,
    factory=_build,
)
