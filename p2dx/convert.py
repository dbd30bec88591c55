"""Raw robot units -> SI: the one place where conversion happens (per-model factors).

SIPs go through :class:`SipConverter`; CONFIG fields through :func:`config_value_si` /
:func:`config_si`, a simulator's SIMSTAT through :func:`simstat_si`, command arguments through
:func:`command_si` (the decoder of
``navfusion decode``, the session's limits and the CLI all use these).

:class:`SipConverter` keeps what must persist between SIPs: the 15-bit X/Y counters are
accumulated across their wrap exactly as ARIA does (§4.2), and the last range of every
sonar is kept with its time, since a SIP carries only the readings fired that cycle.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from typing import Any

from p2dx.conventions import FIRMWARE_WATCHDOG_S, SONAR_COUNT
from p2dx.params import ModelParams
from p2dx.protocol.commands import BAUD_BY_CODE, Cmd
from p2dx.protocol.frozen import frozen_builder
from p2dx.protocol.simstat import FLAG_GEO, FLAG_ODOM_ERROR, GEO_SCALE, SimStat
from p2dx.protocol.sip import Config, Sip
from p2dx.state import RobotState

log = logging.getLogger("p2dx.convert")

_WRAP = 0x8000
_HALF = 0x1000
_SIGN15 = 0x4000
_DECIDEG = math.pi / 1800.0
"""rad/s per ROTVEL unit (0.1 deg/s)."""

_PI = math.pi
_TWO_PI = 2.0 * math.pi
_fmod = math.fmod
_NONE_FIRED: frozenset[int] = frozenset()

_build_state = frozen_builder(RobotState)
"""Positional RobotState constructor (hot path; same object as RobotState(...))."""


def signed15(v15: int) -> int:
    """A 15-bit position counter read as a signed value (raw units): ``0x4000..0x7FFF`` are
    negative, as ARIA reads the first SIP (docs/protocol.md §5.1: YPOS 64504 → −1032)."""
    v15 &= 0x7FFF
    return v15 - _WRAP if v15 >= _SIGN15 else v15


RESET_TIMEOUT_SIPS = 5
"""SIPs to wait, after SETO, for one whose counters show the reset (then re-origin anyway)."""

NEAR_ORIGIN_M = 0.5
"""After SETO, a SIP that does not jump towards the origin is still taken as the new origin
when the pose before it was within this distance (m, L1) of the origin: old and new counters
cannot be told apart there, and both are the robot's own counters."""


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

    Position: the first SIP's counters are read as signed 15-bit values (:func:`signed15`,
    like ARIA, which starts from the robot's reported position: 0x7BF8 is −1032 units, not
    +31736); later SIPs add the 15-bit wrapped deltas of :func:`unwrap_delta`, so the pose
    keeps counting past the 27.5 m (p2dx) counter range.

    After SETO (:meth:`reset_odometry`) the SIPs already on the wire still carry the old
    counters, and the robot's counters then drop to about 0, a jump that the wrap rule would
    read as −27.5 m + x (for good). So a reset is *pending*: the pose keeps following the old
    counters until a SIP whose signed counters are both within ±0x1000 of 0 arrives; that
    SIP re-origins the pose at its signed counters (the robot's new odometry), if they jumped
    towards the origin or the robot was already within :data:`NEAR_ORIGIN_M`. If none
    arrives within :data:`RESET_TIMEOUT_SIPS` SIPs (the SETO was lost, or the robot does not
    reset its counters), the pose is re-originated at 0 at the SIP that arrives (logged).
    """

    def __init__(self, params: ModelParams, sonar_count: int = SONAR_COUNT) -> None:
        self.params = params
        self.sonar_count = sonar_count
        self.seq = 0
        self.ignored_sonar = 0
        """Sonar readings with a transducer number >= sonar_count (counted, not used)."""
        self._x15: int | None = None
        self._y15 = 0
        self._reset_left = 0
        """SIPs still to wait for the counters to show a SETO (0: no reset pending)."""
        self._reset_timeout = RESET_TIMEOUT_SIPS
        self._near_units = NEAR_ORIGIN_M * 1000.0 / params.dist_conv_factor
        self.resets_timed_out = 0
        """Resets that re-originated at the timeout (no SIP near the origin arrived)."""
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

    def reset_odometry(self, timeout_sips: int = RESET_TIMEOUT_SIPS) -> None:
        """A SETO was sent: re-origin at the first SIP whose counters show it (class doc).

        Until then (at most ``timeout_sips`` SIPs, >= 1) the pose follows the old counters.
        """
        if self._x15 is None:
            return  # no SIP yet: the first one is read as signed counters anyway
        self._reset_timeout = self._reset_left = max(1, int(timeout_sips))

    @property
    def reset_pending(self) -> bool:
        """True between :meth:`reset_odometry` and the SIP that re-origins the pose."""
        return self._reset_left > 0

    def _shows_reset(self, sx: int, sy: int, dx: int, dy: int) -> bool:
        """Whether signed counters (sx, sy), a change (dx, dy) from the previous SIP, are the
        robot's counters after the SETO rather than an old SIP still on the wire."""
        if not (-_HALF <= sx <= _HALF and -_HALF <= sy <= _HALF):
            return False
        to_origin = abs(sx) + abs(sy)
        if to_origin < abs(dx) + abs(dy):
            return True  # a jump towards the origin: the counters were reset
        # No jump: either an old SIP, or the robot was already near the origin, when old and
        # new counters cannot be told apart (accepting is then right: they are its counters).
        px, py = sx - dx, sy - dy
        return abs(px) + abs(py) <= self._near_units

    def _reorigin(self, x15: int, y15: int) -> None:
        dx = unwrap_delta(self._x15, x15)  # type: ignore[arg-type]
        dy = unwrap_delta(self._y15, y15)
        sx, sy = signed15(x15), signed15(y15)
        if self._shows_reset(sx, sy, dx, dy):
            self._x_units, self._y_units = sx, sy
            self._reset_left = 0
            return
        self._reset_left -= 1
        if self._reset_left:
            self._x_units += dx  # still the old counters
            self._y_units += dy
            return
        self.resets_timed_out += 1
        log.warning(
            "odometry reset: no SIP near the origin within %d SIPs after SETO (counters "
            "x=%d y=%d units); re-origin at this SIP",
            self._reset_timeout, sx, sy,
        )
        self._x_units = self._y_units = 0

    def update(self, sip: Sip, t: float) -> RobotState:
        """Convert ``sip``, decoded at clock time ``t`` (s), into a :class:`RobotState`."""
        x15 = sip.xpos & 0x7FFF
        y15 = sip.ypos & 0x7FFF
        if self._x15 is None:
            self._x_units = x15 - _WRAP if x15 >= _SIGN15 else x15
            self._y_units = y15 - _WRAP if y15 >= _SIGN15 else y15
        elif self._reset_left:
            self._reorigin(x15, y15)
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


# -- CONFIG and command arguments -------------------------------------------------------------
def mm_to_m(v: float) -> float:
    """mm (or mm/s, mm/s²) -> m (m/s, m/s²)."""
    return v / 1000.0


def ms_to_s(v: float) -> float:
    """ms -> s."""
    return v / 1000.0


def decivolt_to_v(v: float) -> float:
    """0.1 V units -> V."""
    return v / 10.0


deg_to_rad: Callable[[float], float] = math.radians
"""deg (deg/s, deg/s²) -> rad (rad/s, rad/s²)."""

CONFIG_SI: dict[str, Callable[[float], float]] = {
    "trans_vel_top": mm_to_m, "trans_acc_top": mm_to_m, "trans_vel_max": mm_to_m,
    "trans_accel": mm_to_m, "trans_decel": mm_to_m, "rot_vel_top": deg_to_rad,
    "rot_acc_top": deg_to_rad, "rot_vel_max": deg_to_rad, "rot_accel": deg_to_rad,
    "rot_decel": deg_to_rad, "watchdog": ms_to_s, "sip_cycle": ms_to_s,
    "low_battery": decivolt_to_v,
}
"""CONFIG field -> conversion from its raw unit (mm/s, mm/s², deg/s, deg/s², ms, dV) to SI."""

SIP_CYCLE_S = 0.1
"""SIP period (s) when CONFIG does not say (or says 0)."""


def config_value_si(c: Config | None, name: str) -> float | None:
    """CONFIG field ``name`` in SI (see :data:`CONFIG_SI`); None if absent or 0 (unset)."""
    v = getattr(c, name) if c is not None else None
    return CONFIG_SI[name](v) if v else None


def config_si(c: Config) -> dict[str, float]:
    """Every SI field of a CONFIG packet (m/s, m/s², rad/s, rad/s², s, V; ``host_baud`` in
    bits/s). Fields the packet does not carry are left out."""
    out: dict[str, float] = {}
    for name, conv in CONFIG_SI.items():
        v = getattr(c, name)
        if v is not None:
            out[name] = conv(v)
    if c.host_baud in BAUD_BY_CODE:
        out["host_baud"] = BAUD_BY_CODE[c.host_baud]
    return out


def sip_cycle_s(c: Config | None) -> float:
    """SIP period (s): CONFIG's, else :data:`SIP_CYCLE_S`."""
    return config_value_si(c, "sip_cycle") or SIP_CYCLE_S


def watchdog_s(c: Config | None) -> float:
    """Firmware watchdog (s): CONFIG's, else :data:`p2dx.conventions.FIRMWARE_WATCHDOG_S`."""
    return config_value_si(c, "watchdog") or FIRMWARE_WATCHDOG_S


def simstat_si(s: SimStat) -> dict[str, Any]:
    """A SIMSTAT packet in SI: ``true_pose`` [x m, y m, theta rad] (the simulator's map frame,
    theta wrapped to (-pi, pi]; absent if the packet is too short), ``z_m``, the loop
    intervals in s, ``geo`` {lat_deg, lon_deg, alt_m, dop} when flagged valid, and
    ``odom_error`` [x, y, th] (x 10**-7, in the simulator's units, unverified) when flagged."""
    out: dict[str, Any] = {}
    if s.has_pose:
        th = math.remainder(math.radians(s.th_deg or 0), _TWO_PI)
        out["true_pose"] = [mm_to_m(s.x_mm or 0), mm_to_m(s.y_mm or 0), th]
    if s.z_mm is not None:
        out["z_m"] = mm_to_m(s.z_mm)
    for name in ("sim_interval_ms", "real_interval_ms", "last_interval_ms"):
        v = getattr(s, name)
        if v is not None:
            out[name[:-3] + "_s"] = ms_to_s(v)
    flags = s.flags or 0
    if flags & FLAG_GEO and s.alt_cm is not None:
        out["geo"] = {"lat_deg": (s.lat_e7 or 0) / GEO_SCALE,
                      "lon_deg": (s.lon_e7 or 0) / GEO_SCALE, "alt_m": s.alt_cm / 100.0,
                      "dop": None if s.gps_dop_x100 is None else s.gps_dop_x100 / 100.0}
    if flags & FLAG_ODOM_ERROR and s.odom_error_th_e7 is not None:
        out["odom_error"] = [(s.odom_error_x_e7 or 0) / GEO_SCALE,
                             (s.odom_error_y_e7 or 0) / GEO_SCALE, s.odom_error_th_e7 / GEO_SCALE]
    return out


COMMAND_SI: dict[int, tuple[str, Callable[[float], float]]] = {
    Cmd.VEL: ("v", mm_to_m), Cmd.SETV: ("v_max", mm_to_m), Cmd.SETA: ("accel", mm_to_m),
    Cmd.MOVE: ("distance", mm_to_m), Cmd.RVEL: ("omega", deg_to_rad),
    Cmd.ROTATE: ("omega", deg_to_rad), Cmd.SETRV: ("omega_max", deg_to_rad),
    Cmd.SETRA: ("rot_accel", deg_to_rad), Cmd.HEAD: ("heading", deg_to_rad),
    Cmd.DHEAD: ("delta_heading", deg_to_rad), Cmd.DCHEAD: ("delta_heading", deg_to_rad),
}
"""Command -> (SI name, conversion from its raw argument: mm, mm/s, mm/s², deg, deg/s)."""


def command_si(
    cmd: int, value: int | None, high_low: tuple[int, int] | None, params: ModelParams
) -> dict[str, float]:
    """The SI form of a command's argument (m, m/s, m/s², rad, rad/s), or {} if it has none.

    VEL2's two wheel speeds (``high_low`` = left, right) are scaled by the model's
    ``vel2_divisor`` (mm/s per unit).
    """
    if value is None:
        return {}
    if cmd in COMMAND_SI:
        key, conv = COMMAND_SI[cmd]
        return {key: conv(value)}
    if cmd == Cmd.VEL2:
        left, right = high_low or (0, 0)
        return {"left_vel": mm_to_m(left * params.vel2_divisor),
                "right_vel": mm_to_m(right * params.vel2_divisor)}
    return {}
