"""Raw robot units -> SI: the one place where conversion happens (per-model factors).

:class:`SipConverter` keeps what must persist between SIPs: the 15-bit X/Y counters are
accumulated across their wrap exactly as ARIA does (§4.2), and the last range of every
sonar is kept with its time, since a SIP carries only the readings fired that cycle.
"""

from __future__ import annotations

import math

from p2dx.conventions import SONAR_COUNT, wrap_angle
from p2dx.params import ModelParams
from p2dx.protocol.sip import Sip
from p2dx.state import RobotState

_WRAP = 0x8000
_HALF = 0x1000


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
    """Turns successive raw SIPs into :class:`RobotState` values in SI units."""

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

    def reset_odometry(self) -> None:
        """Forget the accumulated position (after SETO or a reconnect)."""
        self._x15 = None
        self._x_units = self._y_units = 0

    def update(self, sip: Sip, t: float) -> RobotState:
        """Convert ``sip``, decoded at clock time ``t`` (s), into a :class:`RobotState`."""
        p = self.params
        x15 = sip.xpos & 0x7FFF
        y15 = sip.ypos & 0x7FFF
        if self._x15 is None:
            self._x_units, self._y_units = x15, y15
        else:
            self._x_units += unwrap_delta(self._x15, x15)
            self._y_units += unwrap_delta(self._y15, y15)
        self._x15, self._y15 = x15, y15
        mm = p.dist_conv_factor / 1000.0
        vel = p.vel_conv_factor / 1000.0
        left = sip.lvel * vel
        right = sip.rvel * vel
        if sip.rotvel is not None:
            omega = math.radians(sip.rotvel / 10.0)
        else:
            omega = (sip.rvel - sip.lvel) / 2.0 * p.diff_conv_factor
        battery = (sip.battery_x10 if sip.battery_x10 is not None else sip.battery) / 10.0
        new: list[int] = []
        rng = p.range_conv_factor / 1000.0
        for num, raw in sip.sonar:
            if num >= self.sonar_count:
                self.ignored_sonar += 1
                continue
            self._ranges[num] = raw * rng
            self._times[num] = t
            new.append(num)
        self.seq += 1
        sb = sip.stall_bumpers
        return RobotState(
            t=t,
            seq=self.seq,
            x=self._x_units * mm,
            y=self._y_units * mm,
            theta=wrap_angle(sip.thpos * p.angle_conv_factor),
            v=(left + right) / 2.0,
            omega=omega,
            left_vel=left,
            right_vel=right,
            battery_v=battery,
            stall_left=bool(sb & 0x0001),
            stall_right=bool(sb & 0x0100),
            bumpers_rear=(sb >> 1) & 0x7F,
            bumpers_front=(sb >> 9) & 0x7F,
            motors_enabled=bool(sip.flags & 0x0001),
            moving=sip.type == 0x33,
            sonar_range=tuple(self._ranges),
            sonar_time=tuple(self._times),
            sonar_new=frozenset(new),
        )
