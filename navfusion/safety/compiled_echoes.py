"""Compiled kernels for the echo memory (optional: the ``fast`` extra, numba; m, s, rad).

:class:`navfusion.safety.echoes.EchoMemory` with ``compiled=True`` carves, samples the arcs,
inserts, forgets and gathers its points by these loops instead of a few dozen numpy calls
a cycle. They are the numpy path's operations in its order (see
:mod:`navfusion.safety.compiled` for why that makes the same numbers): the arcs' cos and sin
and the transducers' headings' come from the same numpy calls, between two kernels, and the
eviction of the oldest points when the memory is full stays numpy's own ``argpartition`` (its
choice among points of the same age is numpy's). ``tests/safety/test_compiled.py`` checks
the memory's points after every cycle against the numpy path's, filling and evicting.
"""

from __future__ import annotations

import math

import numpy as np

from navfusion.safety.compiled import njit


@njit(cache=True)
def insert_known(wx: np.ndarray, wy: np.ndarray, slack: np.ndarray, sonar: np.ndarray,
                 q: float, keys: np.ndarray, used: np.ndarray, t_mem: np.ndarray,
                 s_mem: np.ndarray, sonar_mem: np.ndarray, slack_mem: np.ndarray, t: float,
                 travel: float):
    """EchoMemory._insert up to the new cells, the same operations: snap to the grid, keep
    per cell the largest slack (the first such point), refresh the cells already remembered;
    returns the new cells (ascending key) with their slack and sonar, and the free slots."""
    n = wx.shape[0]
    key = np.empty(n, dtype=np.int64)
    for i in range(n):
        ix = np.int64(math.floor(wx[i] / q))
        iy = np.int64(math.floor(wy[i] / q))
        key[i] = (ix << 32) + (iy & 0xFFFFFFFF)
    order = np.argsort(key, kind="mergesort")  # stable: equal keys in the points' order
    ukey = np.empty(n, dtype=np.int64)
    uslack = np.empty(n)
    usonar = np.empty(n, dtype=sonar.dtype)
    m = 0
    i = 0
    while i < n:
        kk = key[order[i]]
        best = order[i]
        j = i + 1
        while j < n and key[order[j]] == kk:
            if slack[order[j]] > slack[best]:
                best = order[j]
            j += 1
        ukey[m] = kk
        uslack[m] = slack[best]
        usonar[m] = sonar[best]
        m += 1
        i = j
    n_used = 0
    for s in range(used.shape[0]):
        if used[s]:
            n_used += 1
    slots = np.empty(n_used, dtype=np.int64)
    c = 0
    for s in range(used.shape[0]):
        if used[s]:
            slots[c] = s
            c += 1
    ks = keys[slots]
    o = np.argsort(ks)
    ks = ks[o]
    new = np.ones(m, dtype=np.bool_)
    for u in range(m):
        if n_used == 0:
            break
        pos = min(np.searchsorted(ks, ukey[u]), n_used - 1)
        if ks[pos] == ukey[u]:
            new[u] = False
            sl = slots[o[pos]]
            t_mem[sl] = t
            s_mem[sl] = travel
            sonar_mem[sl] = usonar[u]
            slack_mem[sl] = max(slack_mem[sl], uslack[u])
    return ukey[:m][new[:m]], uslack[:m][new[:m]], usonar[:m][new[:m]], used.shape[0] - n_used


@njit(cache=True)
def insert_new(nk: np.ndarray, slack: np.ndarray, sonar: np.ndarray, q: float,
               keys: np.ndarray, used: np.ndarray, xy: np.ndarray, t_mem: np.ndarray,
               s_mem: np.ndarray, sonar_mem: np.ndarray, slack_mem: np.ndarray, t: float,
               travel: float) -> int:
    """EchoMemory._insert's last step: the new cells into the free slots, lowest first."""
    c = 0
    for s in range(used.shape[0]):
        if c >= nk.shape[0]:
            break
        if used[s]:
            continue
        k = nk[c]
        keys[s] = k
        xy[s, 0] = (float(k >> 32) + 0.5) * q
        xy[s, 1] = (float(((k & 0xFFFFFFFF) ^ 0x80000000) - 0x80000000) + 0.5) * q
        slack_mem[s] = slack[c]
        t_mem[s] = t
        s_mem[s] = travel
        sonar_mem[s] = sonar[c]
        used[s] = True
        c += 1
    return c


@njit(cache=True)
def carve_all(xy: np.ndarray, used: np.ndarray, t_mem: np.ndarray, t_now: float,
              sx: np.ndarray, sy: np.ndarray, idx: np.ndarray, rng: np.ndarray,
              cos_h: np.ndarray, sin_h: np.ndarray, x: float, y: float, c: float, s: float,
              reach: float, min_range: float, tol: float, cos_core: float, cos_cone: float,
              stale_s: float) -> int:
    """EchoMemory._carve whole, the same operations: the transducers' positions, the test of
    :func:`carve`, the points removed (``used`` cleared in place); returns how many."""
    n_s = idx.shape[0]
    wx = np.empty(n_s)
    wy = np.empty(n_s)
    r_top = -math.inf
    for i in range(n_s):
        wx[i] = x + c * sx[idx[i]] - s * sy[idx[i]]
        wy[i] = y + s * sx[idx[i]] + c * sy[idx[i]]
        r_top = max(r_top, rng[i])
    r_top = r_top - tol
    r_top += reach
    r2 = r_top * r_top
    gone = 0
    for j in range(used.shape[0]):
        if not used[j]:
            continue
        ex = xy[j, 0] - x
        ey = xy[j, 1] - y
        if not ex * ex + ey * ey < r2:
            continue
        stale = (t_now - t_mem[j]) >= stale_s
        for i in range(n_s):
            dx = xy[j, 0] - wx[i]
            dy = xy[j, 1] - wy[i]
            dist = math.sqrt(dx * dx + dy * dy)
            if not (dist >= min_range and dist + tol <= rng[i]):
                continue
            along = dx * cos_h[i] + dy * sin_h[i]
            if along >= dist * cos_core or (along >= dist * cos_cone and stale):
                used[j] = False
                gone += 1
                break
    return gone


@njit(cache=True)
def arc_angles(sh: np.ndarray, idx: np.ndarray, rad: np.ndarray, half: float,
               step: float):
    """EchoMemory.update's arc sampling up to the angles, the same operations: per point its
    row (``rep``) and its angle (rad, robot frame)."""
    n_r = idx.shape[0]
    cnt = np.empty(n_r, dtype=np.int64)
    total = 0
    for r in range(n_r):
        cnt[r] = max(2, np.int64(math.ceil(2.0 * half * rad[r] / step)) + 1)
        total += cnt[r]
    rep = np.empty(total, dtype=np.int64)
    a = np.empty(total)
    k = 0
    for r in range(n_r):
        for i in range(cnt[r]):
            rep[k] = r
            a[k] = sh[idx[r]] + half * (2.0 * i / (cnt[r] - 1) - 1.0)
            k += 1
    return rep, a


@njit(cache=True)
def arc_points(rep: np.ndarray, cos_a: np.ndarray, sin_a: np.ndarray, sx: np.ndarray,
               sy: np.ndarray, idx: np.ndarray, rad: np.ndarray, extra: np.ndarray,
               slack0: float, x: float, y: float, c: float, s: float):
    """The arc points in the odometry frame (m), their slack (m) and sonar, the same
    operations as EchoMemory.update."""
    n = rep.shape[0]
    wx = np.empty(n)
    wy = np.empty(n)
    sl = np.empty(n)
    so = np.empty(n, dtype=np.int64)
    for k in range(n):
        r = rep[k]
        lx = sx[idx[r]] + rad[r] * cos_a[k]
        ly = sy[idx[r]] + rad[r] * sin_a[k]
        wx[k] = x + c * lx - s * ly
        wy[k] = y + s * lx + c * ly
        sl[k] = slack0 + extra[r]
        so[k] = idx[r]
    return wx, wy, sl, so


@njit(cache=True)
def forget(xy: np.ndarray, used: np.ndarray, t_mem: np.ndarray, s_mem: np.ndarray, t: float,
           x: float, y: float, travel: float, keep_m: float, keep_s: float, near_m: float,
           keep_travel_m: float) -> None:
    """EchoMemory._forget, the same test (``used`` cleared in place)."""
    for j in range(used.shape[0]):
        d = np.hypot(xy[j, 0] - x, xy[j, 1] - y)
        if (d > keep_m) or ((t - t_mem[j] > keep_s) and (d > near_m)) or (
                travel - s_mem[j] > keep_travel_m):
            used[j] = False


@njit(cache=True)
def gather(used: np.ndarray, xy: np.ndarray, slack: np.ndarray, t_mem: np.ndarray,
           sonar: np.ndarray):
    """EchoMemory.points: the used slots' points, slack, time and sonar, in slot order."""
    n = 0
    for j in range(used.shape[0]):
        if used[j]:
            n += 1
    pxy = np.empty((n, 2))
    psl = np.empty(n)
    pt = np.empty(n)
    pso = np.empty(n, dtype=sonar.dtype)
    k = 0
    for j in range(used.shape[0]):
        if used[j]:
            pxy[k, 0] = xy[j, 0]
            pxy[k, 1] = xy[j, 1]
            psl[k] = slack[j]
            pt[k] = t_mem[j]
            pso[k] = sonar[j]
            k += 1
    return pxy, psl, pt, pso


@njit(cache=True)
def to_robot(xy: np.ndarray, x: float, y: float, c: float, s: float) -> np.ndarray:
    """Odometry points (N, 2) into the robot frame at (x, y, heading cos c, sin s), the same
    operations as SafetyGuard.filter."""
    n = xy.shape[0]
    out = np.empty((n, 2))
    for j in range(n):
        dx = xy[j, 0] - x
        dy = xy[j, 1] - y
        out[j, 0] = c * dx + s * dy
        out[j, 1] = -s * dx + c * dy
    return out
