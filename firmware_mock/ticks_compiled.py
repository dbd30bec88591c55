"""Compiled plain ticks for :func:`firmware_mock.plain_ticks.run_plain_ticks` (optional: numba,
the project's ``fast`` extra).

:func:`plain_ticks` runs a stretch of the mock's common ticks (velocity modes, motors on, no
noise: see :mod:`firmware_mock.plain_ticks`) with the drive's state as scalars, and returns
the new state. It stops where Python has to act: after a SIP tick (the caller runs the SIP
cycle), and *before* a tick it does not cover (the free-travel budget spent, so the full
collision test of :meth:`firmware_mock.physics.Drive._blocked` is due; the watchdog due; a
turn of a radian or more in one tick), which the caller runs in Python. Sonar firings are
written to ``fire_out`` (x, y, theta per firing; at most 3 between two SIPs).

**Bit for bit the Python path's floats.** The same operations in the same order (no
fastmath: no reassociation, no fused multiply-adds); ``math.cos`` / ``math.sin`` are the C
library's, as CPython's; ``math.radians`` multiplies by the same ``pi / 180``.
``math.remainder(x, tau)`` (which numba lacks) is :func:`_rem_tau`: for ``|x| < 3 pi`` the
IEEE remainder is ``x``, ``x - tau`` or ``x + tau``, and by Sterbenz's lemma that difference
is exact in floating point (``tau / 2 <= |x| <= 2 tau``), so it is the very value
``math.remainder`` returns; the caller only enters with ``|theta|, |odo_th| <= pi`` and the
kernel leaves any tick turning 1 rad or more to Python, so ``|x| < pi + 1``.
``tests/firmware_mock/test_plain_ticks.py`` compares the compiled, the Python and the general
path byte for byte and pose for pose.
"""

from __future__ import annotations

import math

import numpy as np

from firmware_mock.plain_ticks import STOP_AT_N, STOP_PYTHON, STOP_SIP
from p2dx.jit import AVAILABLE, njit  # noqa: F401 (AVAILABLE: for callers)

_PI = math.pi
_TAU = math.tau

# every argument's type, so that a pose given in whole numbers (a YAML start of 0, 0, 0) is
# converted instead of compiling another specialisation
_F, _I, _B = "float64", "int64", "boolean"
_SIGNATURE = "(" + ", ".join(
    [_I, _I] + [_F] * 15 + [_B, _B] + [_F] * 10 + [_B, _B, _I, _I, "float64[:, ::1]"]) + ")"


@njit(cache=True)
def _rem_tau(x: float) -> float:
    """``math.remainder(x, math.tau)`` for ``|x| < 3 pi`` (exact: see the module docstring)."""
    if x > _PI:
        return x - _TAU
    if x < -_PI:
        return x + _TAU
    return x


@njit(cache=True)
def _approach(cur: float, target: float, accel: float, decel: float, dt: float) -> float:
    """:func:`firmware_mock.physics._approach`, line for line."""
    if cur == target:
        return cur
    speeding_up = (cur >= 0 and target > cur) or (cur <= 0 and target < cur)
    rate = accel if speeding_up else decel
    step = rate * dt
    if target > cur:
        nxt = cur + step
        if cur < 0 < nxt and not speeding_up:
            return 0.0 if target > 0 else min(nxt, target)
        return min(nxt, target)
    nxt = cur - step
    if cur > 0 > nxt and not speeding_up:
        return 0.0 if target < 0 else max(nxt, target)
    return max(nxt, target)


@njit(_SIGNATURE, cache=True)
def plain_ticks(tick: int, n: int, t0: float, tick_s: float, last_cmd: float, wd: float,
                x: float, y: float, th: float, v: float, w: float, free: float,
                ox: float, oy: float, oth: float, enc_l: float, enc_r: float,
                stall_l: bool, stall_r: bool, vt: float, wt: float, t_acc: float,
                t_dec: float, r_acc: float, r_dec: float, track: float, r_max: float,
                scale_l: float, scale_r: float, has_world: bool, fires: bool,
                per_sonar: int, per_sip: int, fire_out: np.ndarray) -> tuple:
    """Run ticks ``tick + 1 .. n`` (s, mm, mm/s, deg/s, rad as the drive keeps them) until a
    stop (``STOP_*``). Returns (tick, x, y, th, v, w, free, ox, oy, oth, enc_l, enc_r,
    stall_l, stall_r, firings written, stop)."""
    nf = 0
    stop = STOP_AT_N
    while tick < n:
        t = t0 + (tick + 1) * tick_s
        if t - last_cmd > wd:
            stop = STOP_PYTHON
            break
        nv, nw = v, w
        if nv != vt:
            nv = _approach(nv, vt, t_acc, t_dec, tick_s)
        if nw != wt:
            nw = _approach(nw, wt, r_acc, r_dec, tick_s)
        if nv == 0.0 and nw == 0.0:
            if vt == 0.0 and wt == 0.0:
                stall_l = stall_r = False
        else:
            half = math.radians(nw) * track / 2.0
            dl, dr = (nv - half) * tick_s, (nv + half) * tick_s
            ds = (dl + dr) / 2000.0
            dth = (dr - dl) / track
            if not abs(dth) < 1.0:
                stop = STOP_PYTHON
                break
            mid = th + dth / 2.0
            nx = x + ds * math.cos(mid)
            ny = y + ds * math.sin(mid)
            if has_world:
                left = free - (abs(ds) + r_max * abs(dth))
                if left <= 0.0:
                    stop = STOP_PYTHON
                    break
                free = left
            x, y = nx, ny
            th = _rem_tau(th + dth)
            stall_l = stall_r = False
            el, er = dl * scale_l, dr * scale_r
            enc_l += el
            enc_r += er
            ods = (el + er) / 2.0
            odth = (er - el) / track
            omid = oth + odth / 2.0
            ox += ods * math.cos(omid)
            oy += ods * math.sin(omid)
            oth = _rem_tau(oth + odth)
        v, w = nv, nw
        tick += 1
        if fires and tick % per_sonar == 0:
            fire_out[nf, 0] = x
            fire_out[nf, 1] = y
            fire_out[nf, 2] = th
            nf += 1
        if tick % per_sip == 0:
            stop = STOP_SIP
            break
        if nf == fire_out.shape[0]:
            break  # STOP_AT_N before n: the caller takes the firings and calls again
    return (tick, x, y, th, v, w, free, ox, oy, oth, enc_l, enc_r, stall_l, stall_r, nf, stop)
