"""The mock's common firmware ticks in one tight loop: :meth:`MockRobot._run_tick` and
:meth:`firmware_mock.physics.Drive.step` fused, for the ticks where nothing but the motion runs.

A simulated run spends most of its firmware ticks (10 ms each, ten per SIP) in one state: the
connection open, the motors enabled and driving in a velocity mode (VEL / RVEL, or VEL2),
no fault injected, no packet delayed, no peripheral on the robot, no odometry noise. Each such
tick is three method calls and a dozen attribute look-ups per float of arithmetic;
:func:`run_plain_ticks` runs a stretch of them with the drive's state in local variables.

**The same floats in the same order.** Every expression is the general path's, operand for
operand (``_approach``, the wheel distances, the midpoint integration, the free-travel budget,
``math.remainder``, the encoders and odometry), so the pose, the odometry, the speeds, the
collision tests (at the same ticks, through the same :meth:`Drive._blocked`), the sonar
firing poses recorded and the SIPs sent (by the same :meth:`MockRobot._sip_cycle`) are
bit-for-bit those of the general path. A tick the loop does not cover (the watchdog due, a
position mode, motors off, noise, a fault, a delayed packet, a peripheral) is left to the
general path: :func:`plain` says whether the loop may start, and the loop stops before a tick
it must not run. ``tests/firmware_mock/test_plain_ticks.py`` compares both paths byte for
byte and pose for pose, and checks that the general path runs wherever it must.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from firmware_mock.physics import _approach

if TYPE_CHECKING:
    from firmware_mock.controller import MockRobot

_TAU = math.tau
_PI = math.pi

STOP_AT_N = 0
"""The compiled kernel ran every tick up to ``n`` (or filled its firing buffer: call again)."""
STOP_SIP = 1
"""It ran a SIP tick: the caller runs the SIP cycle, then calls again."""
STOP_PYTHON = 2
"""The next tick is the Python path's (collision test, watchdog, a large turn)."""


def plain(robot: MockRobot) -> bool:
    """True if the robot's next ticks may run in :func:`run_plain_ticks` (see the module
    docstring); the loop itself checks the watchdog tick by tick."""
    if not robot.fast_ticks or robot.state != "open" or robot._delayed or robot.peripherals:
        return False
    if robot.faults.faults or not robot.motors_enabled or robot.estopped:
        return False
    if robot.watchdog_tripped:
        return False
    d = robot.drive
    if d.mode == "move" or d.rot_mode == "head":
        return False
    n = d.noise
    # scale_sigma is already in the encoders' fixed scales (drawn once); the others draw per tick
    return not (n.slip_sigma or n.step_sigma or n.distance_scale or n.distance_sigma
                or n.rotation_scale or n.rotation_sigma)


def run_plain_ticks(robot: MockRobot, n: int, tick_s: float, ticks_per_sonar: int,
                    ticks_per_sip: int) -> None:
    """Run the robot's ticks up to tick ``n`` (or until one needs the general path).

    ``tick_s`` (s) and the sonar / SIP periods (ticks) are the controller's constants. Call
    only when :func:`plain` is True; on return ``robot._tick`` is the last tick run. With
    ``robot.compiled`` the stretches between SIPs run in
    :func:`firmware_mock.ticks_compiled.plain_ticks`, the ticks it leaves (a collision test
    due, the watchdog due) here.
    """
    d = robot.drive
    if not (robot.compiled and -_PI <= d.theta <= _PI and -_PI <= d.odo_th <= _PI):
        _python_ticks(robot, n, tick_s, ticks_per_sonar, ticks_per_sip)
        return
    kernel = _kernel()
    lim = d.limits
    vmax, wmax = float(lim.trans_vel_max), float(lim.rot_vel_max)
    vt = max(-vmax, min(vmax, d.v_set))
    wt = max(-wmax, min(wmax, d.w_set))
    fires = robot.sonar_on and robot._ring_fires and bool(robot._slots)
    slots = robot._slots
    buf = _FIRE_BUF
    while robot._tick < n:
        (tick, d.x, d.y, d.theta, d.v, d.w, d._free, d.odo_x, d.odo_y, d.odo_th, d.enc_left,
         d.enc_right, d.stall_left, d.stall_right, nf, stop) = kernel(
            robot._tick, n, robot._t0, tick_s, robot._last_cmd_t, robot.watchdog_s, d.x, d.y,
            d.theta, d.v, d.w, d._free, d.odo_x, d.odo_y, d.odo_th, d.enc_left, d.enc_right,
            d.stall_left, d.stall_right, vt, wt, lim.trans_accel, lim.trans_decel,
            lim.rot_accel, lim.rot_decel, d.track_mm,
            d.footprint.r_max, d._scale_l, d._scale_r, d.world is not None, fires,
            ticks_per_sonar, ticks_per_sip, buf)
        robot._tick = tick
        if nf:
            fired = robot._fired
            k = robot._slot
            for x, y, th in buf.tolist()[:nf]:
                fired.append((slots[k % len(slots)], x, y, th))
                k += 1
            robot._slot = k
        if stop == STOP_SIP:
            robot._sip_cycle()
        elif stop == STOP_PYTHON:
            _python_ticks(robot, tick + 1, tick_s, ticks_per_sonar, ticks_per_sip)
            if robot._tick == tick:
                return  # the watchdog is due: the general path's tick


_FIRE_BUF = np.empty((4, 3))
"""The compiled kernel's firing poses (x, y, theta per firing; at most 3 between SIPs)."""
_KERNEL: list = []


def _kernel():  # numba's dispatcher
    """:func:`firmware_mock.ticks_compiled.plain_ticks`, imported on first use."""
    if not _KERNEL:
        from firmware_mock.ticks_compiled import plain_ticks

        _KERNEL.append(plain_ticks)
    return _KERNEL[0]


def _python_ticks(robot: MockRobot, n: int, tick_s: float, ticks_per_sonar: int,
                  ticks_per_sip: int) -> None:
    """The plain ticks up to ``n`` in Python (without numba, and the ticks the kernel leaves)."""
    d = robot.drive
    lim = d.limits
    vmax, wmax = float(lim.trans_vel_max), float(lim.rot_vel_max)
    vt = max(-vmax, min(vmax, d.v_set))
    wt = max(-wmax, min(wmax, d.w_set))
    t_acc, t_dec, r_acc, r_dec = lim.trans_accel, lim.trans_decel, lim.rot_accel, lim.rot_decel
    track = d.track_mm
    world = d.world
    r_max = d.footprint.r_max
    scale_l, scale_r = d._scale_l, d._scale_r
    t0, tick = robot._t0, robot._tick
    last_cmd, wd = robot._last_cmd_t, robot.watchdog_s
    fires = robot.sonar_on and robot._ring_fires and bool(robot._slots)
    slots = robot._slots
    fired = robot._fired
    cos, sin, remainder, radians = math.cos, math.sin, math.remainder, math.radians
    x, y, theta, v, w = d.x, d.y, d.theta, d.v, d.w
    free = d._free
    stall_l, stall_r = d.stall_left, d.stall_right
    ox, oy, oth, enc_l, enc_r = d.odo_x, d.odo_y, d.odo_th, d.enc_left, d.enc_right

    def store() -> None:
        d.x, d.y, d.theta, d.v, d.w = x, y, theta, v, w
        d._free = free
        d.stall_left, d.stall_right = stall_l, stall_r
        d.odo_x, d.odo_y, d.odo_th, d.enc_left, d.enc_right = ox, oy, oth, enc_l, enc_r
        robot._tick = tick

    while tick < n:
        t = t0 + (tick + 1) * tick_s
        if t - last_cmd > wd:
            break  # the watchdog is due: the general path trips or warns
        tick += 1
        # Drive.step, velocity modes, motors enabled, not halted
        if v != vt:
            v = _approach(v, vt, t_acc, t_dec, tick_s)
        if w != wt:
            w = _approach(w, wt, r_acc, r_dec, tick_s)
        if v == 0.0 and w == 0.0:
            if vt == 0.0 and wt == 0.0:
                stall_l = stall_r = False
        else:
            half = radians(w) * track / 2.0  # as Drive.wheel_speeds
            dl, dr = (v - half) * tick_s, (v + half) * tick_s
            # Drive._integrate without noise
            ds = (dl + dr) / 2000.0
            dth = (dr - dl) / track
            mid = theta + dth / 2.0
            nx = x + ds * cos(mid)
            ny = y + ds * sin(mid)
            moved = True
            if world is not None:
                free -= abs(ds) + r_max * abs(dth)  # p2dx.footprint.swing_bound
                if free <= 0.0:
                    store()
                    if d._blocked(nx, ny, theta + dth):
                        v = w = 0.0
                        stall_l = stall_r = True
                        d.collisions += 1
                        robot.counters.collisions += 1
                        moved = False
                    free = d._free
            if moved:
                x, y = nx, ny
                theta = remainder(theta + dth, _TAU)
                stall_l = stall_r = False
                el, er = dl * scale_l, dr * scale_r
                enc_l += el
                enc_r += er
                ods = (el + er) / 2.0
                odth = (er - el) / track
                omid = oth + odth / 2.0
                ox += ods * cos(omid)
                oy += ods * sin(omid)
                oth = remainder(oth + odth, _TAU)
        if fires and tick % ticks_per_sonar == 0:
            k = robot._slot
            robot._slot = k + 1
            fired.append((slots[k % len(slots)], x, y, theta))
        if tick % ticks_per_sip == 0:
            store()
            robot._sip_cycle()
            fired = robot._fired  # the SIP cycle took the firings
    store()
