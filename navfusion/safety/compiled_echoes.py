"""The echo memory's compiled kernel (optional: the ``fast`` extra, numba; m, s, rad).

:class:`navfusion.safety.echoes.EchoMemory` with ``compiled=True`` runs a whole
:meth:`~navfusion.safety.echoes.EchoMemory.update` (new readings, carving, arcs, insertion,
eviction, forgetting) and the gathering of the points, in the odometry and in the robot frame,
as one call of :func:`update` over the memory's preallocated arrays, instead of a few dozen
numpy calls a cycle.

It is the numpy path's operations in its order (see :mod:`navfusion.safety.compiled` for why
that makes the same numbers). The arcs' and the transducers' cos and sin are the C library's
(:data:`navfusion.safety.compiled.LIBM_TRIG`). The eviction, when the memory is full, takes the
oldest points, the lowest slot first among equally old ones, in both paths (a stable sort by
age), so the same points go. ``tests/safety/test_compiled.py`` checks the memory's points after
every cycle against the numpy path's, filling and evicting.
"""

from __future__ import annotations

import math

import numpy as np

from navfusion.safety.compiled import argsort_stable, kth_smallest, njit

# the packed configuration (EchoMemory.cfg_array): indices
CONE_HALF, MIN_RANGE, NO_ECHO, KEEP_S, KEEP_M, KEEP_TRAVEL, NEAR, CELL, ARC_STEP, LAG, \
    CARVE_HALF, CARVE_TOL, STALE_S, BASE_SLACK, COS_CORE, COS_CONE = range(16)
# the counters (EchoMemory's int64 array): indices
ADDED, CARVED, EVICTED, N_POINTS = range(4)


@njit(cache=True)
def _carve(xy, used, t_mem, t_now, wx, wy, cos_h, sin_h, rng, x, y, reach, cfg):
    """EchoMemory._carve, the same test (``used`` cleared in place); returns how many.

    Cheap exact pre-tests first (no square root), each skipping only pairs the test itself
    refuses, with margins (1e-9 m, 1e-9 relative) far above the rounding of either: a point
    farther from the robot than the reading's range plus the transducers' reach, behind the
    transducer, or outside the wider of the two cones. Those pre-tests run first for every
    (point, reading) pair as one branch-free pass per reading over the kept points packed
    into contiguous arrays (vectorised); only the points some reading keeps go through the
    test, in slot order as before (a point goes iff some reading sees through it: which one
    first changes nothing)."""
    n_s = wx.shape[0]
    r_top = -math.inf
    for i in range(n_s):
        r_top = max(r_top, rng[i])
    r_top = r_top - cfg[CARVE_TOL]
    r_top += reach
    r2 = r_top * r_top
    tol = cfg[CARVE_TOL]
    min_range = cfg[MIN_RANGE]
    wide = min(cfg[COS_CORE], cfg[COS_CONE])
    pre = wide > 0.0 and min_range > 0.0  # the pre-tests' premises
    cone2 = wide * wide * (1.0 - 1e-9)
    bnd2 = np.empty(n_s)  # per reading, squared: beyond this from the robot it cannot carve
    lim2 = np.empty(n_s)  # and beyond this from the transducer
    for i in range(n_s):
        b = rng[i] - tol + reach + 1e-9
        bnd2[i] = b * b if b > 0.0 else -1.0
        b = rng[i] - tol + 1e-9
        lim2[i] = b * b if b > 0.0 else -1.0
    # the kept points that pass the robot-distance test, packed (a contiguous loop per
    # reading below, which LLVM vectorises)
    cap = used.shape[0]
    slot = np.empty(cap, dtype=np.int64)
    cx = np.empty(cap)
    cy = np.empty(cap)
    cd2 = np.empty(cap)
    m = 0
    for j in range(cap):
        if not used[j]:
            continue
        ex = xy[j, 0] - x
        ey = xy[j, 1] - y
        d2r = ex * ex + ey * ey
        if not d2r < r2:
            continue
        slot[m] = j
        cx[m] = xy[j, 0]
        cy[m] = xy[j, 1]
        cd2[m] = d2r
        m += 1
    # the pre-tests of every pair, reading by reading, branch-free: a point stays a candidate
    # if some reading's pre-tests keep it (exactly the pairs the test below does not skip)
    cand = np.zeros(m, dtype=np.bool_)
    if pre:
        for i in range(n_s):
            b2, l2, wxi, wyi, ci, si = bnd2[i], lim2[i], wx[i], wy[i], cos_h[i], sin_h[i]
            for k in range(m):
                dx = cx[k] - wxi
                dy = cy[k] - wyi
                along = dx * ci + dy * si
                d2 = dx * dx + dy * dy
                skip = ((cd2[k] > b2) | (along <= 0.0) | (d2 > l2)
                        | (along * along < d2 * cone2))
                cand[k] |= not skip
    else:
        cand[:] = True
    gone = 0
    for k in range(m):
        if not cand[k]:
            continue
        j = slot[k]
        d2r = cd2[k]
        stale = (t_now - t_mem[j]) >= cfg[STALE_S]
        for i in range(n_s):
            if pre and d2r > bnd2[i]:
                continue
            dx = xy[j, 0] - wx[i]
            dy = xy[j, 1] - wy[i]
            along = dx * cos_h[i] + dy * sin_h[i]
            d2 = dx * dx + dy * dy
            if pre and (along <= 0.0 or d2 > lim2[i] or along * along < d2 * cone2):
                continue
            dist = math.sqrt(d2)
            if not (dist >= min_range and dist + tol <= rng[i]):
                continue
            if along >= dist * cfg[COS_CORE] or (along >= dist * cfg[COS_CONE] and stale):
                used[j] = False
                gone += 1
                break
    return gone


_HASH_MUL = -7046029254386353131  # 2^64 / golden ratio, as int64 (Fibonacci hashing)


@njit(cache=True)
def _find(tkeys: np.ndarray, tvals: np.ndarray, key: int, bits: int) -> int:
    """The table position of ``key`` (linear probing), or of the empty cell it would take
    (``tvals`` -1 there)."""
    mask = (1 << bits) - 1
    h = ((key * _HASH_MUL) >> (64 - bits)) & mask
    while tvals[h] >= 0 and tkeys[h] != key:
        h = (h + 1) & mask
    return h


@njit(cache=True)
def _insert(wx, wy, slack, sonar, t, travel, cfg, keys, used, xy, t_mem, s_mem, sonar_mem,
            slack_mem, counts):
    """EchoMemory._insert, the same result: snap to the grid, keep per cell the largest slack
    (the first such point), refresh the cells already remembered, evict the oldest if full
    (stable: the lowest slot first among equally old), new cells into the free slots, lowest
    first, in ascending key order. Cells are matched by a hash table of this cycle's cells
    instead of sorts (each key maps to one cell either way), which each remembered slot looks
    its key up in: no table of the remembered cells is built. Returns the number of new cells
    stored."""
    q = cfg[CELL]
    n = wx.shape[0]
    cap = used.shape[0]
    bits = 1
    while (1 << bits) < 2 * n:  # at most half full: short probes
        bits += 1
    tkeys = np.empty(1 << bits, dtype=np.int64)
    tvals = np.full(1 << bits, -1, dtype=np.int64)
    ukey = np.empty(n, dtype=np.int64)
    uslack = np.empty(n)
    usonar = np.empty(n, dtype=np.int64)
    m = 0
    for i in range(n):  # the points' cells, in the points' order
        ix = np.int64(math.floor(wx[i] / q))
        iy = np.int64(math.floor(wy[i] / q))
        key = (ix << 32) + (iy & 0xFFFFFFFF)
        h = _find(tkeys, tvals, key, bits)
        u = tvals[h]
        if u < 0:
            tkeys[h] = key
            tvals[h] = m
            ukey[m] = key
            uslack[m] = slack[i]
            usonar[m] = sonar[i]
            m += 1
        elif slack[i] > uslack[u]:  # strictly: the first of equal slacks stays
            uslack[u] = slack[i]
            usonar[u] = sonar[i]
    # the remembered cells (their keys are distinct, as are the cycle's): each matches at
    # most one of this cycle's cells, so refreshing slot by slot is refreshing cell by cell
    matched = np.zeros(m, dtype=np.bool_)
    n_used = 0
    for s in range(cap):
        if used[s]:
            n_used += 1
            u = tvals[_find(tkeys, tvals, keys[s], bits)]
            if u >= 0:
                matched[u] = True
                t_mem[s] = t
                s_mem[s] = travel
                sonar_mem[s] = usonar[u]
                slack_mem[s] = max(slack_mem[s], uslack[u])
    newk = np.empty(m, dtype=np.int64)
    n_new = 0
    for u in range(m):  # the new cells, in the cycle's order
        if not matched[u]:
            newk[n_new] = u
            n_new += 1
    if n_new == 0:
        return 0
    n_free = cap - n_used
    if n_free < n_new:
        need = min(n_new - n_free, cap)
        age = np.empty(cap)
        for s in range(cap):
            age[s] = t_mem[s] if used[s] else math.inf
        # the first `need` of a stable sort by age, without the sort: every slot younger than
        # the need-th smallest age, then the slots of that age, lowest first
        kth = kth_smallest(age, need - 1)
        taken = 0
        for s in range(cap):
            if age[s] < kth:
                taken += 1
        left = need - taken
        for s in range(cap):
            a = age[s]
            if a < kth or (a == kth and left > 0):
                if a == kth:
                    left -= 1
                if t - t_mem[s] <= cfg[KEEP_S]:
                    counts[EVICTED] += 1
                used[s] = False
    newk = newk[:n_new]
    by_key = np.empty(n_new, dtype=np.int64)
    for i in range(n_new):
        by_key[i] = ukey[newk[i]]
    newk = newk[argsort_stable(by_key)]  # ascending key
    c = 0
    for s in range(cap):
        if c >= n_new:
            break
        if used[s]:
            continue
        u = newk[c]
        k = ukey[u]
        keys[s] = k
        xy[s, 0] = (float(k >> 32) + 0.5) * q
        xy[s, 1] = (float(((k & 0xFFFFFFFF) ^ 0x80000000) - 0x80000000) + 0.5) * q
        slack_mem[s] = uslack[u]
        t_mem[s] = t
        s_mem[s] = travel
        sonar_mem[s] = usonar[u]
        used[s] = True
        c += 1
    return c


@njit(cache=True)
def update(xy, slack_mem, t_mem, sonar_mem, used, keys, s_mem, last_time, sx, sy, sh, ranges,
           times, cfg, t, x, y, th, v, w, travel, reach, out_xy, out_local, out_slack, out_t,
           out_sonar, counts) -> float:
    """EchoMemory.update whole, then EchoMemory.points, in the odometry frame (``out_xy``) and
    in the robot frame at this pose (``out_local``), into the ``out_*`` buffers.

    ``ranges``, ``times``: per transducer (m, s), NaN = None; ``last_time``: each transducer's
    last reading time (s, NaN = never), advanced in place. ``counts``: added this cycle,
    carved and evicted (running), points gathered. Returns the oldest ``last_time`` as
    ``np.min`` gives it (NaN if a transducer never read, inf if there is none):
    :meth:`~navfusion.safety.echoes.EchoMemory.silent`'s quick test."""
    n_s = sx.shape[0]
    c = math.cos(th)
    s = math.sin(th)
    lag_turn = abs(w) * cfg[LAG]
    slack0 = cfg[BASE_SLACK] + abs(v) * cfg[LAG]
    seen = np.empty(n_s, dtype=np.int64)
    seen_r = np.empty(n_s)
    rows = np.empty(n_s, dtype=np.int64)
    rad = np.empty(n_s)
    extra = np.empty(n_s)
    n_seen = 0
    n_rows = 0
    for i in range(n_s):
        r = ranges[i]
        ts = times[i]
        if math.isnan(r) or math.isnan(ts) or ts == last_time[i]:
            continue
        last_time[i] = ts
        seen[n_seen] = i
        seen_r[n_seen] = r
        n_seen += 1
        if r >= cfg[NO_ECHO] or r > cfg[KEEP_M]:
            continue  # no echo, or too far to matter before the next reading
        rows[n_rows] = i
        if r <= cfg[MIN_RANGE]:
            rad[n_rows] = 0.5 * cfg[MIN_RANGE]
            extra[n_rows] = 0.5 * cfg[MIN_RANGE]
        else:
            rad[n_rows] = r
            extra[n_rows] = 0.0
        n_rows += 1
    any_used = False
    for j in range(used.shape[0]):
        if used[j]:
            any_used = True
            break
    if n_seen and cfg[CARVE_HALF] > 0.0 and any_used:
        wx = np.empty(n_seen)
        wy = np.empty(n_seen)
        ch = np.empty(n_seen)
        shh = np.empty(n_seen)
        for k in range(n_seen):
            i = seen[k]
            wx[k] = x + c * sx[i] - s * sy[i]
            wy[k] = y + s * sx[i] + c * sy[i]
            wh = th + sh[i]
            ch[k] = math.cos(wh)
            shh[k] = math.sin(wh)
        counts[CARVED] += _carve(xy, used, t_mem, t, wx, wy, ch, shh, seen_r[:n_seen], x, y,
                                 reach, cfg)
    counts[ADDED] = 0
    if n_rows:
        half = cfg[CONE_HALF] + lag_turn
        cnt = np.empty(n_rows, dtype=np.int64)
        total = 0
        for r in range(n_rows):
            cnt[r] = max(2, np.int64(math.ceil(2.0 * half * rad[r] / cfg[ARC_STEP])) + 1)
            total += cnt[r]
        px = np.empty(total)
        py = np.empty(total)
        psl = np.empty(total)
        pso = np.empty(total, dtype=np.int64)
        k = 0
        for r in range(n_rows):
            i = rows[r]
            for m in range(cnt[r]):
                a = sh[i] + half * (2.0 * m / (cnt[r] - 1) - 1.0)
                lx = sx[i] + rad[r] * math.cos(a)
                ly = sy[i] + rad[r] * math.sin(a)
                px[k] = x + c * lx - s * ly
                py[k] = y + s * lx + c * ly
                psl[k] = slack0 + extra[r]
                pso[k] = i
                k += 1
        counts[ADDED] = _insert(px, py, psl, pso, t, travel, cfg, keys, used, xy, t_mem, s_mem,
                                sonar_mem, slack_mem, counts)
    n = 0
    keep2 = cfg[KEEP_M] * cfg[KEEP_M]
    near2 = cfg[NEAR] * cfg[NEAR]
    for j in range(used.shape[0]):
        if not used[j]:
            continue
        ex = xy[j, 0] - x
        ey = xy[j, 1] - y
        # the distance's comparisons decided by its square where that is exact (a margin of
        # 1e-9 relative, far above the rounding of either), hypot only near a bound
        d2 = ex * ex + ey * ey
        if d2 > keep2 * (1.0 + 1e-9):
            far = True
        elif near2 * (1.0 + 1e-9) < d2 < keep2 * (1.0 - 1e-9):
            far = t - t_mem[j] > cfg[KEEP_S]
        elif d2 < near2 * (1.0 - 1e-9) and d2 < keep2 * (1.0 - 1e-9):
            far = False
        else:
            d = np.hypot(ex, ey)
            far = (d > cfg[KEEP_M]) or ((t - t_mem[j] > cfg[KEEP_S]) and (d > cfg[NEAR]))
        if far or travel - s_mem[j] > cfg[KEEP_TRAVEL]:
            used[j] = False
        if used[j]:
            out_xy[n, 0] = xy[j, 0]
            out_xy[n, 1] = xy[j, 1]
            dx = xy[j, 0] - x
            dy = xy[j, 1] - y
            out_local[n, 0] = c * dx + s * dy
            out_local[n, 1] = -s * dx + c * dy
            out_slack[n] = slack_mem[j]
            out_t[n] = t_mem[j]
            out_sonar[n] = sonar_mem[j]
            n += 1
    counts[N_POINTS] = n
    oldest = math.inf
    for i in range(n_s):
        ts = last_time[i]
        if math.isnan(ts):
            return ts
        if ts < oldest:
            oldest = ts
    return oldest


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
