"""Raw robot units -> SI: the one place where conversion happens (per-model factors).

:class:`SipConverter` keeps what must persist between SIPs: the 15-bit X/Y counters are
accumulated across their wrap exactly as ARIA does (§4.2), and the last range of every
sonar is kept with its time, since a SIP carries only the readings fired that cycle.
"""

from __future__ import annotations

import math

from p2dx.conventions import SONAR_COUNT
from p2dx.params import ModelParams
from p2dx.protocol._fast import frozen_builder
from p2dx.protocol.sip import Sip
from p2dx.state import RobotState

_WRAP = 0x8000
_HALF = 0x1000
_DECIDEG = math.pi / 1800.0
"""rad/s per ROTVEL unit (0.1 deg/s)."""

_PI = math.pi
_TWO_PI = 2.0 * math.pi
_fmod = math.fmod
_NONE_FIRED: frozenset[int] = frozenset()

_build_state = frozen_builder(RobotState)
"""Positional RobotState constructor (hot path; same object as RobotState(...))."""


def unwrap_delta(prev15: int, now15: int) -> int:
    """Signed change (raw units) between two 15-bit position counters, ARIA's rule.

    ARIA tolerates at most 4096 units (about 3.4 m on a p2dx) of motion per SIP.
    """
    d = now15 - prev15
    if d > _HALF:
        d -= _WRAP
    elif d < -_HALF:
        d += _WRAP
    return d


class SipConverter:
    """Turns successive raw SIPs into :class:`RobotState` values in SI units.

    Position: the first SIP sets the origin at its raw counters (like ARIA, which starts from
    the robot's reported position); later SIPs add the 15-bit wrapped deltas of
    :func:`unwrap_delta`, so the pose keeps counting past the 27.5 m (p2dx) counter range.
    """

    def __init__(self, params: ModelParams, sonar_count: int = SONAR_COUNT) -> None:
        self.params = params
        self.sonar_count = sonar_count
        self.seq = 0
        self.ignored_sonar = 0
        """Sonar readings with a transducer number >= sonar_count (counted, not used)."""
        self._x15: int | None = None
        self._y15 = 0
        self._x_units = 0
        self._y_units = 0
        self._ranges: list[float | None] = [None] * sonar_count
        self._times: list[float | None] = [None] * sonar_count
        self._fired_sets: dict[tuple[int, ...], frozenset[int]] = {}
        # Factors from raw units to SI, computed once (hot path).
        self._m_per_unit = params.dist_conv_factor / 1000.0
        self._ms_per_unit = params.vel_conv_factor / 1000.0
        self._range_m = params.range_conv_factor / 1000.0
        self._rad_per_unit = params.angle_conv_factor
        self._half_diff = params.diff_conv_factor / 2.0

    def reset_odometry(self) -> None:
        """Forget the accumulated position (after SETO or a reconnect)."""
        self._x15 = None
        self._x_units = self._y_units = 0

    def update(self, sip: Sip, t: float) -> RobotState:
        """Convert ``sip``, decoded at clock time ``t`` (s), into a :class:`RobotState`."""
        x15 = sip.xpos & 0x7FFF
        y15 = sip.ypos & 0x7FFF
        if self._x15 is None:
            self._x_units, self._y_units = x15, y15
        else:
            # unwrap_delta, inlined (hot path)
            dx = x15 - self._x15
            if dx > _HALF:
                dx -= _WRAP
            elif dx < -_HALF:
                dx += _WRAP
            dy = y15 - self._y15
            if dy > _HALF:
                dy -= _WRAP
            elif dy < -_HALF:
                dy += _WRAP
            self._x_units += dx
            self._y_units += dy
        self._x15 = x15
        self._y15 = y15
        vel = self._ms_per_unit
        lv = sip.lvel
        rv = sip.rvel
        left = lv * vel
        right = rv * vel
        rotvel = sip.rotvel
        if rotvel is not None:
            omega = rotvel * _DECIDEG
        else:
            omega = (rv - lv) * self._half_diff
        bx10 = sip.battery_x10
        battery = (bx10 if bx10 is not None else sip.battery) / 10.0
        # wrap_angle, inlined (hot path): heading in (-pi, pi]
        theta = _fmod(sip.thpos * self._rad_per_unit + _PI, _TWO_PI)
        if theta <= 0.0:
            theta += _TWO_PI
        theta -= _PI
        ranges = self._ranges
        times = self._times
        sonar = sip.sonar
        if sonar:
            rng = self._range_m
            limit = self.sonar_count
            new: list[int] = []
            fire = new.append
            for num, raw in sonar:
                if num >= limit:
                    self.ignored_sonar += 1
                    continue
                ranges[num] = raw * rng
                times[num] = t
                fire(num)
            # The same transducers tend to fire cycle after cycle: share their (immutable)
            # set rather than build one per SIP.
            key = tuple(new)
            fired = self._fired_sets.get(key)
            if fired is None:
                if len(self._fired_sets) >= 1024:
                    self._fired_sets.clear()
                fired = self._fired_sets[key] = frozenset(key)
        else:
            fired = _NONE_FIRED
        self.seq += 1
        sb = sip.stall_bumpers
        mm = self._m_per_unit
        return _build_state(
            t,
            self.seq,
            self._x_units * mm,
            self._y_units * mm,
            theta,
            (left + right) / 2.0,
            omega,
            left,
            right,
            battery,
            (sb & 0x0001) != 0,
            (sb & 0x0100) != 0,
            (sb >> 9) & 0x7F,
            (sb >> 1) & 0x7F,
            (sip.flags & 0x0001) != 0,
            sip.type == 0x33,
            tuple(ranges),
            tuple(times),
            fired,
            (sip.flags & 0x0020) != 0,
        )
