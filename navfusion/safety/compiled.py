"""Compiled kernels for the admissible-command filter (optional: the ``fast`` extra, numba).

The filter's cost per cycle in numpy is a few hundred calls on arrays of tens of elements, so
it is set by the per-call overhead, not by arithmetic (docs/benchmarks.md). :func:`admit_all`
runs :func:`navfusion.safety.admissible.admit` from the capped fused command on as one call:
the reach cull, phase A, the fused command's sweep and test, the candidate order and the
search (the echo memory's kernel is :mod:`navfusion.safety.compiled_echoes`).

**Same verdicts, bit for bit.** Every floating-point operation is the numpy path's, in its
order: the ramps, the trapezoids and their running sums (numpy's ``cumsum`` adds in sequence),
the halfspace distance with the same products left out, the same comparisons; numba compiles
without ``fastmath`` (no reassociation, no fused multiply-add). The only transcendental
functions, cos and sin, are the C library's here as in Python's ``math`` (phase A) and, where
:data:`LIBM_TRIG` holds, in numpy's float64 loops (the sweeps). So the checked poses are the
same numbers and every (candidate, pose, point) test the same comparison of the same numbers;
the culling of far points is exact in both (a culled point is clear by a bound), and the order
in which points and poses are tried decides when a refusal is found, never whether, so they
change the cost, never a verdict. ``tests/safety/test_compiled.py`` checks poses bit for bit
and answers against the numpy path.

What may differ: ``clearance_m`` of an admitted command (each reports the least over the
points it did not cull; whether it keeps the margin is the same) and the committed phase's
clearance when it is >= the margin.

Longer than ~400 lines on purpose: these loops mirror :mod:`navfusion.safety.admissible`'s
one argument (the motion model, the exact cull and point test, the search) step by step, and
the bit-for-bit claim is checked against that module as a whole; the sorts by hand
(:func:`argsort_stable`, :func:`kth_smallest`: numba's own take seconds each to compile) are
shared with the echo memory's kernel.

Import :data:`AVAILABLE` to know whether numba is installed; :mod:`navfusion.kernels` picks
the path (compiled where numba is installed, by default).
"""

from __future__ import annotations

import math

import numpy as np

from navfusion.jit import AVAILABLE, njit  # noqa: F401 (AVAILABLE: for callers)


def _libm_trig() -> bool:
    """numpy's float64 cos and sin are the C library's here (numpy's baseline loops; they
    differ in the last bit where numpy dispatches them to SIMD code, e.g. AVX512_SKX)."""
    x = np.concatenate([np.linspace(-8.0, 8.0, 4001), np.random.default_rng(0).uniform(
        -40.0, 40.0, 4000)])
    return bool(np.array_equal(np.cos(x), [math.cos(v) for v in x]) and np.array_equal(
        np.sin(x), [math.sin(v) for v in x]))


LIBM_TRIG = _libm_trig()
"""The kernels take cos and sin from the C library (as Python's ``math`` and numba do); the
numpy path takes them from numpy's loops. Where those are the C library's (this flag) the two
paths compute the same numbers; ``tests/safety/test_compiled.py`` requires it."""


# Sorting by hand: numba's np.sort, np.argsort and np.partition are generic implementations
# that take seconds each to compile; these few loops compile in a fraction of that.

@njit(cache=True)
def argsort_stable(a: np.ndarray) -> np.ndarray:
    """Indices that sort ``a`` ascending, equal values in their order (a bottom-up merge
    sort: the order of numpy's stable sort, for values without NaN)."""
    n = a.shape[0]
    idx = np.arange(n)
    tmp = np.empty(n, dtype=np.int64)
    width = 1
    while width < n:
        for lo in range(0, n, 2 * width):
            mid = min(lo + width, n)
            hi = min(lo + 2 * width, n)
            i = lo
            j = mid
            k = lo
            while i < mid and j < hi:
                if a[idx[j]] < a[idx[i]]:  # strictly: the left one first among equals
                    tmp[k] = idx[j]
                    j += 1
                else:
                    tmp[k] = idx[i]
                    i += 1
                k += 1
            while i < mid:
                tmp[k] = idx[i]
                i += 1
                k += 1
            while j < hi:
                tmp[k] = idx[j]
                j += 1
                k += 1
        idx, tmp = tmp, idx
        width *= 2
    return idx


@njit(cache=True)
def kth_smallest(a: np.ndarray, k: int) -> float:
    """The value that would be at index ``k`` of ``a`` sorted (a quickselect on a copy)."""
    b = a.copy()
    lo = 0
    hi = b.shape[0] - 1
    while lo < hi:
        pivot = b[(lo + hi) // 2]
        i = lo
        j = hi
        while i <= j:
            while b[i] < pivot:
                i += 1
            while b[j] > pivot:
                j -= 1
            if i <= j:
                b[i], b[j] = b[j], b[i]
                i += 1
                j -= 1
        if k <= j:
            hi = j
        elif k >= i:
            lo = i
        else:
            return b[k]
    return b[k]


@njit(cache=True)
def _sign(x: float) -> float:
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return x  # 0.0 (np.sign keeps the zero)


@njit(cache=True)
def _ramp_from(a: float, b: float, t: float, up: float, dn: float) -> float:
    """admissible._ramp_from for one (target, time), the same operations."""
    if a == 0.0:
        return _sign(b) * min(up * t, abs(b))
    d = b - a
    ab = abs(b)
    rate = up if ab > abs(a) else dn
    out = a + _sign(d) * min(rate * t, abs(d))
    if b * a < 0.0:
        t0 = abs(a) / dn
        if t < t0:
            return a - math.copysign(dn, a) * min(t, t0)
        return _sign(b) * min(up * max(t - t0, 0.0), ab)
    return out


@njit(cache=True)
def _row_hold(v1: float, w1: float, cv: float, cw: float, tb: np.ndarray, prm: np.ndarray,
              v: np.ndarray, w: np.ndarray, t: np.ndarray) -> None:
    """Phase B of one candidate (cv m/s, cw rad/s): the ramp nodes' v, w and t while it
    holds (the first ``tb.shape[0]``), written in place (admissible.sweep)."""
    decel_v = prm[DECEL_V]
    decel_w = prm[DECEL_W]
    for k in range(tb.shape[0]):
        v[k] = _ramp_from(v1, cv, tb[k], prm[ACCEL_V], decel_v)
        w[k] = _ramp_from(w1, cw, tb[k], prm[ACCEL_W], decel_w)
        t[k] = tb[k]


@njit(cache=True)
def _row_brake(th1: float, nb: int, uc: np.ndarray, prm: np.ndarray, v: np.ndarray,
               w: np.ndarray, t: np.ndarray, th: np.ndarray) -> None:
    """Phase C after :func:`_row_hold`'s ``nb`` nodes: the braking nodes' v, w, t and every
    node's heading ``th`` (from ``th1``), written in place. A function of phase B's nodes
    alone: candidates whose hold ramps are the same numbers have the same sweep."""
    n = t.shape[0]
    hold_s = prm[HOLD]
    decel_v = prm[DECEL_V]
    decel_w = prm[DECEL_W]
    ev = v[nb - 1]
    ew = w[nb - 1]
    aev = abs(ev)
    aew = abs(ew)
    t_stop = max(aev / decel_v, aew / decel_w)
    sv = _sign(ev)
    sw_ = _sign(ew)
    for k in range(1, uc.shape[0]):
        tc = t_stop * uc[k]
        v[nb + k - 1] = sv * max(aev - decel_v * tc, 0.0)
        w[nb + k - 1] = sw_ * max(aew - decel_w * tc, 0.0)
        t[nb + k - 1] = hold_s + tc
    th[0] = th1
    acc = 0.0
    for k in range(1, n):
        dt = t[k] - t[k - 1]
        acc += (w[k] + w[k - 1]) * 0.5 * dt
        th[k] = th1 + acc


@njit(cache=True)
def _row_nodes(v1: float, w1: float, th1: float, cv: float, cw: float, tb: np.ndarray,
               uc: np.ndarray, prm: np.ndarray, v: np.ndarray, w: np.ndarray, t: np.ndarray,
               th: np.ndarray) -> None:
    """Phase B + C of one candidate (cv m/s, cw rad/s), admissible.sweep's first half: the
    node velocities ``v``, ``w``, times ``t`` and headings ``th`` (n,), written in place."""
    _row_hold(v1, w1, cv, cw, tb, prm, v, w, t)
    _row_brake(th1, tb.shape[0], uc, prm, v, w, t, th)


@njit(cache=True)
def _same(a: float, b: float) -> bool:
    """``a`` and ``b`` are the same double (0.0 and -0.0 told apart: their sines differ, and
    so may a product's sign)."""
    return a == b and (a != 0.0 or math.copysign(1.0, a) == math.copysign(1.0, b))


@njit(cache=True)
def _row_infl(v: np.ndarray, w: np.ndarray, t: np.ndarray, r_max: float, slack: float,
              sub: int) -> float:
    """The inflation (m) of one candidate's sweep: half its largest checked interval's swing
    plus the integration slack (admissible.sweep, _swing_per_interval)."""
    top = -math.inf
    part = 0.0
    j = 0  # the step's place in its checked interval: (k - 1) % sub, without a division
    for k in range(1, t.shape[0]):
        dt = t[k] - t[k - 1]
        ds = (abs(v[k]) + abs(v[k - 1])) * 0.5 * dt
        dth = (abs(w[k]) + abs(w[k - 1])) * 0.5 * dt
        s = ds + r_max * dth
        part = s if j == 0 else part + s
        if j == sub - 1:
            top = max(top, part)
            j = 0
        else:
            j += 1
    return 0.5 * top + slack


@njit(cache=True)
def _row_poses(v: np.ndarray, t: np.ndarray, th: np.ndarray, cos: np.ndarray,
               sin: np.ndarray, x: np.ndarray, y: np.ndarray, acc: np.ndarray, x1: float,
               y1: float, sub: int, k_from: int, k_to: int) -> None:
    """Checked poses ``k_from`` .. ``k_to`` - 1 of one candidate: x, y (m) and the heading's
    cos, sin, integrating the trapezoids on from node ``k_from * sub`` (``acc`` carries the
    running sums: the same additions in the same order however the range is split). A node
    whose heading is the previous node's (w at rest while v still brakes) reuses its cos and
    sin: the same double, the same numbers, without the C library's call."""
    if k_from == 0:
        c0 = math.cos(th[0])
        s0 = math.sin(th[0])
        cos[0] = c0
        sin[0] = s0
        x[0] = x1
        y[0] = y1
        acc[0] = 0.0
        acc[1] = 0.0
        acc[2] = c0  # cos and sin at the last node integrated
        acc[3] = s0
        k_from = 1
    ax = acc[0]
    ay = acc[1]
    c_prev = acc[2]
    s_prev = acc[3]
    for kp in range(k_from, k_to):
        for k in range((kp - 1) * sub + 1, kp * sub + 1):
            dt = t[k] - t[k - 1]
            if _same(th[k], th[k - 1]):
                ck = c_prev
                sk = s_prev
            else:
                ck = math.cos(th[k])
                sk = math.sin(th[k])
            ax += (ck * v[k] + c_prev * v[k - 1]) * 0.5 * dt
            ay += (sk * v[k] + s_prev * v[k - 1]) * 0.5 * dt
            c_prev = ck
            s_prev = sk
        x[kp] = x1 + ax
        y[kp] = y1 + ay
        cos[kp] = c_prev
        sin[kp] = s_prev
    acc[0] = ax
    acc[1] = ay
    acc[2] = c_prev
    acc[3] = s_prev


@njit(cache=True)
def _h(edges: np.ndarray, symmetric: bool, lx: float, ly: float) -> float:
    """admissible._edges for one point, the same operations."""
    if symmetric:
        ly = abs(ly)
    h = -math.inf
    for i in range(edges.shape[0]):
        nx = edges[i, 0]
        ny = edges[i, 1]
        di = edges[i, 2]
        if nx == 0.0 or ny == 0.0:
            if nx == 0.0:
                k = ny
                a = ly
            else:
                k = nx
                a = lx
            e = a - di if k == 1.0 else a * k - di
        else:
            e = (lx * nx + ny * ly) - di
        if i == 0 or e > h:
            h = e
    return h


@njit(cache=True)
def _point(px: float, py: float, need: float, x: np.ndarray, y: np.ndarray, cos: np.ndarray,
           sin: np.ndarray, c: int, edges: np.ndarray, symmetric: bool, skip2: float):
    """(min over poses of h - need, refused, poses tested) of one point against candidate
    row ``c``, skipping the poses farther than ``sqrt(skip2)`` (m) from the point, where h
    exceeds the caller's bound (:func:`_skip2`): both answers are exact whenever the minimum
    is below that bound (a skipped pose 0 is one the point is not within the margin of)."""
    h0 = math.inf
    hmin = math.inf
    n_h = 0
    for k in range(x.shape[1]):
        dx = px - x[c, k]
        dy = py - y[c, k]
        if dx * dx + dy * dy > skip2:
            continue
        n_h += 1
        co = cos[c, k]
        si = sin[c, k]
        h = _h(edges, symmetric, co * dx + si * dy, dy * co - dx * si)
        if k == 0:
            h0 = h
        if h < hmin:
            hmin = h
    m = hmin - need
    refused = m < 0.0 and not (h0 < need and hmin >= h0)
    return m, refused, n_h


@njit(cache=True)
def _skip2(bound: float, r_max: float, h_ratio: float) -> float:
    """The squared distance (m^2) from a pose's axle centre beyond which a point's halfspace
    distance h exceeds ``bound`` (m; inf: none): h >= h_ratio x (Euclidean distance) >=
    h_ratio x (d - r_max) for a point outside the circle of radius r_max (so outside the
    footprint), grown by 1e-9 m, far above the rounding of either."""
    if bound == math.inf:
        return math.inf
    r = r_max + max(bound, 0.0) / h_ratio + 1e-9
    return r * r


@njit(cache=True)
def _near(px: float, py: float, lim_base: float, thr_j: float, infl_c: float, mx: float,
          my: float, h_ratio: float) -> bool:
    """The exact cull of admissible.evaluate (False: the point is clear by a bound)."""
    lim = lim_base + (thr_j + infl_c) / h_ratio
    dx = px - mx
    dy = py - my
    return dx * dx + dy * dy < lim * lim


@njit(cache=True)
def _bound(x: np.ndarray, y: np.ndarray, c: int, r_max: float):
    n_k = x.shape[1]
    mx = 0.0
    my = 0.0
    for k in range(n_k):
        mx += x[c, k]
        my += y[c, k]
    mx /= n_k
    my /= n_k
    rho2 = 0.0
    for k in range(n_k):
        ex = x[c, k] - mx
        ey = y[c, k] - my
        rho2 = max(rho2, ex * ex + ey * ey)
    # the cull radius grown by 1e-9 m: its sum differs from numpy's in the last bits
    return mx, my, math.sqrt(rho2) + r_max + 1e-9


@njit(cache=True)
def test_dense(x: np.ndarray, y: np.ndarray, cos: np.ndarray, sin: np.ndarray,
               infl: np.ndarray, pts: np.ndarray, thr: np.ndarray, order: np.ndarray,
               edges: np.ndarray, symmetric: bool, r_max: float, h_ratio: float,
               work: np.ndarray):
    """Every candidate row against every point it may reach: admissible (C,), clearance (C,;
    inf when no point is near) and the worst point (C,; -1 when none; the lowest index
    among equally near ones). ``work``: as :func:`_search`'s.

    The points are tried in ``order`` (a permutation; nearest the robot first, so the worst
    is met early), and a point's poses only where its halfspace distance may be below
    ``need + clear`` (:func:`_point`, :func:`_skip2`): a point whose every pose is above
    cannot lower the clearance, and while no point has refused and the clearance is >= 0,
    cannot refuse either (above ``need``). With a clearance < 0 from an excused point and
    no refusal yet, nothing is skipped. So ``ok``, ``clear`` and ``worst`` are the numbers a
    test of every pose gives; only the work falls."""
    n_c = x.shape[0]
    ok = np.ones(n_c, dtype=np.bool_)
    clear = np.full(n_c, math.inf)
    worst = np.full(n_c, -1)
    for c in range(n_c):
        mx, my, base = _bound(x, y, c, r_max)
        for i in range(order.shape[0]):
            j = order[i]
            if not _near(pts[j, 0], pts[j, 1], base, thr[j], infl[c], mx, my, h_ratio):
                continue
            need = thr[j] + infl[c]
            bound = need + clear[c] if (not ok[c] or clear[c] >= 0.0) else math.inf
            m, refused, n_h = _point(pts[j, 0], pts[j, 1], need, x, y, cos, sin, c, edges,
                                     symmetric, _skip2(bound, r_max, h_ratio))
            work[W_H] += n_h
            if m < clear[c] or (m == clear[c] and j < worst[c]):
                clear[c] = m
                worst[c] = j
            if refused:
                ok[c] = False
    return ok, clear, worst


@njit(cache=True)
def committed_clearance(x: np.ndarray, y: np.ndarray, cos: np.ndarray, sin: np.ndarray,
                        infl: float, pts: np.ndarray, thr: np.ndarray, order: np.ndarray,
                        edges: np.ndarray, symmetric: bool, r_max: float, h_ratio: float,
                        work: np.ndarray) -> float:
    """Phase A's clearance (m, beyond the margin) over its poses (1, K): test_dense's
    clearance where it is below 0 (the ``committed`` flag; the same number), and where it is
    not, the least over the poses tested, >= 0 (what it is above 0 was never promised:
    docs/safety.md). So a pose is tested only where h may be below ``need + min(clear, 0)``,
    which after the first points tested skips most of them."""
    mx, my, base = _bound(x, y, 0, r_max)
    clear = math.inf
    for i in range(order.shape[0]):
        j = order[i]
        if not _near(pts[j, 0], pts[j, 1], base, thr[j], infl, mx, my, h_ratio):
            continue
        need = thr[j] + infl
        m, _, n_h = _point(pts[j, 0], pts[j, 1], need, x, y, cos, sin, 0, edges, symmetric,
                           _skip2(need + min(clear, 0.0), r_max, h_ratio))
        work[W_H] += n_h
        clear = min(clear, m)
    return clear


N_REFUTERS = 8
"""Points that refused earlier candidates, tried first on each next one (:func:`_search`)."""

WORK_FIELDS = ("same_sweep", "swept", "fully_tested", "poses", "halfspace")
"""What :func:`admit_all`'s ``work`` counts (int64, added to; a load-independent measure of
a cycle's cost, printed by bench/fusion.py): candidates skipped because a refused sweep had
their hold ramps, candidates swept, candidates tested against every point, checked poses
integrated by the search, and halfspace distances (point x pose) evaluated in all."""
W_SAME, W_SWEPT, W_FULL, W_POSES, W_H = range(5)


@njit(cache=True)
def _seen(v: np.ndarray, w: np.ndarray, nb: int, seen_v: np.ndarray, seen_w: np.ndarray,
          n_seen: int) -> bool:
    """The hold ramps ``v[:nb]``, ``w[:nb]`` are, double for double, one of the first
    ``n_seen`` rows (the end values first: they differ soonest)."""
    for r in range(n_seen):
        if not (_same(v[nb - 1], seen_v[r, nb - 1]) and _same(w[nb - 1], seen_w[r, nb - 1])):
            continue
        k = 0
        while k < nb - 1 and _same(v[k], seen_v[r, k]) and _same(w[k], seen_w[r, k]):
            k += 1
        if k == nb - 1:
            return True
    return False


@njit(cache=True)
def _remember(v: np.ndarray, w: np.ndarray, nb: int, seen_v: np.ndarray, seen_w: np.ndarray,
              row: int) -> None:
    for k in range(nb):
        seen_v[row, k] = v[k]
        seen_w[row, k] = w[k]


@njit(cache=True)
def _row_buffers(rows: int, tb: np.ndarray, uc: np.ndarray, sub: int):
    """Scratch for integrating candidate rows: the checked-pose count n_k, the nodes' v, w, t,
    th (one per ramp node), the ramp accumulator (4,) and the poses x, y, cos, sin
    (rows, n_k)."""
    n = tb.shape[0] + uc.shape[0] - 1
    n_k = (n - 1) // sub + 1
    return (n_k, np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(4),
            np.empty((rows, n_k)), np.empty((rows, n_k)), np.empty((rows, n_k)),
            np.empty((rows, n_k)))


@njit(cache=True)
def _search(v1: float, w1: float, th1: float, x1: float, y1: float, cands: np.ndarray,
            f_v: float, f_w: float, tb: np.ndarray, uc: np.ndarray, prm: np.ndarray,
            pts: np.ndarray, thr: np.ndarray, order: np.ndarray, edges: np.ndarray,
            symmetric: bool, r_max: float, h_ratio: float, work: np.ndarray):
    """The first candidate (in row order) no point refuses, and its clearance; (-1, -inf) if
    none. Each candidate is first tested against the (up to :data:`N_REFUTERS`) latest points
    that refused one, its poses integrated only as far as that test needs (refusing is cheap,
    admitting is not: a pose where a point is refused settles it, the poses after it cannot
    excuse it); if it survives, its whole sweep against every point it may reach, in
    ``order`` (nearest first), a refusal ending the test. The same verdicts as a full sweep
    and test of every candidate: the poses are the same numbers (:func:`_row_poses`) and the
    refusal the same test.

    Most candidates are never integrated: a candidate's whole sweep (poses, inflation) is a
    function of its hold ramps (:func:`_row_brake`), and the ramps saturate (in one hold
    the firmware changes v by at most ``accel_v hold_s``, 0.03 m/s, and w by ``accel_w
    hold_s``, 0.08 rad/s, less than the grid's steps), so every target beyond that reach on
    the same side gives the same numbers. A candidate whose hold ramps are, double for
    double, those of one already refused (the fused command ``(f_v, f_w)``, refused before
    the search is called, or an earlier candidate) has that sweep and is refused by the same
    point: it is skipped. ``work`` (:data:`WORK_FIELDS`) counts what was done."""
    n_c = cands.shape[0]
    sub = np.int64(prm[SUB])
    n_k, v, w, t, th, acc, x, y, co, si = _row_buffers(1, tb, uc, sub)
    refs = np.empty(N_REFUTERS, dtype=np.int64)  # the latest refuting points, newest first
    n_refs = 0
    h0 = np.empty(N_REFUTERS)
    hmin = np.empty(N_REFUTERS)
    nb = tb.shape[0]
    seen_v = np.empty((n_c + 1, nb))  # the hold ramps of the refused sweeps, one row each
    seen_w = np.empty((n_c + 1, nb))
    _row_hold(v1, w1, f_v, f_w, tb, prm, v, w, t)
    seen_v[0] = v[:nb]
    seen_w[0] = w[:nb]
    n_seen = 1
    for c in range(n_c):
        _row_hold(v1, w1, cands[c, 0], cands[c, 1], tb, prm, v, w, t)
        if _seen(v, w, nb, seen_v, seen_w, n_seen):
            work[W_SAME] += 1
            continue
        _row_brake(th1, nb, uc, prm, v, w, t, th)
        work[W_SWEPT] += 1
        infl = _row_infl(v, w, t, r_max, prm[INT_SLACK], sub)
        done = 0  # checked poses integrated
        refused = False
        for kp in range(n_k if n_refs else 0):
            _row_poses(v, t, th, co[0], si[0], x[0], y[0], acc, x1, y1, sub, kp, kp + 1)
            done = kp + 1
            work[W_POSES] += 1
            work[W_H] += n_refs
            for r in range(n_refs):
                j = refs[r]
                dx = pts[j, 0] - x[0, kp]
                dy = pts[j, 1] - y[0, kp]
                h = _h(edges, symmetric, co[0, kp] * dx + si[0, kp] * dy,
                       dy * co[0, kp] - dx * si[0, kp])
                if kp == 0:
                    h0[r] = h
                    hmin[r] = h
                elif h < hmin[r]:
                    hmin[r] = h
                need = thr[j] + infl
                # _point's refusal, settled: hmin only falls, so it stays below need, and
                # below h0 (or h0 stays >= need): no later pose excuses it
                if hmin[r] - need < 0.0 and (h0[r] >= need or hmin[r] < h0[r]):
                    refused = True
                    break
            if refused:
                break
        if refused:
            _remember(v, w, nb, seen_v, seen_w, n_seen)
            n_seen += 1
            continue
        if done < n_k:
            _row_poses(v, t, th, co[0], si[0], x[0], y[0], acc, x1, y1, sub, done, n_k)
            work[W_POSES] += n_k - done
        work[W_FULL] += 1
        mx, my, base = _bound(x, y, 0, r_max)
        best = math.inf
        good = True
        for q in range(order.shape[0]):
            j = order[q]
            if not _near(pts[j, 0], pts[j, 1], base, thr[j], infl, mx, my, h_ratio):
                continue
            need = thr[j] + infl
            # as test_dense: the poses where h may be below need + best (no point has
            # refused this candidate yet; with best < 0, from an excused point, all of them)
            m, bad, n_h = _point(pts[j, 0], pts[j, 1], need, x, y, co, si, 0, edges,
                                 symmetric, _skip2(need + best if best >= 0.0 else math.inf,
                                                   r_max, h_ratio))
            work[W_H] += n_h
            if bad:
                good = False
                _remember(v, w, nb, seen_v, seen_w, n_seen)
                n_seen += 1
                # j joins the refuters (the oldest goes when they are full)
                n_refs = min(n_refs + 1, N_REFUTERS)
                for r in range(n_refs - 1, 0, -1):
                    refs[r] = refs[r - 1]
                refs[0] = j
                break
            best = min(best, m)
        if good:
            return c, best
    return -1, -math.inf


@njit(cache=True)
def _ramp1(a: float, b: float, t: float, up: float, dn: float) -> float:
    """admissible.ramp1, the same operations."""
    if a * b < 0.0:
        t0 = abs(a) / dn
        if t < t0:
            return a - math.copysign(dn * t, a)
        return math.copysign(min(up * (t - t0), abs(b)), b)
    rate = up if abs(b) > abs(a) else dn
    d = b - a
    return a + math.copysign(min(rate * t, abs(d)), d) if d else a


@njit(cache=True)
def committed_loop(nodes: np.ndarray, sched_t: np.ndarray, sched_v: np.ndarray,
                   sched_w: np.ndarray, v0: float, w0: float, accel_v: float, decel_v: float,
                   accel_w: float, decel_w: float, r_max: float):
    """admissible.committed's integration loop, the same operations (math.cos and math.sin
    are the C library's in both): poses at the nodes, the largest step swing, end v, w."""
    n = nodes.shape[0]
    xs = np.zeros(n)
    ys = np.zeros(n)
    ths = np.zeros(n)
    x = 0.0
    y = 0.0
    th = 0.0
    v = v0
    w = w0
    sw_max = 0.0
    k_set = 0
    for i in range(n - 1):
        t0 = nodes[i]
        t1 = nodes[i + 1]
        while k_set + 1 < sched_t.shape[0] and sched_t[k_set + 1] <= t0 + 1e-12:
            k_set += 1
        dt = t1 - t0
        v2 = _ramp1(v, sched_v[k_set], dt, accel_v, decel_v)
        w2 = _ramp1(w, sched_w[k_set], dt, accel_w, decel_w)
        th2 = th + 0.5 * (w + w2) * dt
        x += 0.5 * (v * math.cos(th) + v2 * math.cos(th2)) * dt
        y += 0.5 * (v * math.sin(th) + v2 * math.sin(th2)) * dt
        sw_max = max(sw_max, 0.5 * (abs(v) + abs(v2)) * dt + r_max * 0.5 * (abs(w) + abs(w2))
                     * dt)
        th = th2
        v = v2
        w = w2
        xs[i + 1] = x
        ys[i + 1] = y
        ths[i + 1] = th
    return xs, ys, ths, sw_max, v, w


@njit(cache=True)
def ordered_candidates(vf: float, wf: float, v_lo: float, v_cap: float, w_cap: float,
                       unit_v: np.ndarray, unit_w: np.ndarray, scales: np.ndarray,
                       last_v: float, last_w: float, yv: float, yw: float, smooth: float,
                       n_max: int) -> np.ndarray:
    """admissible.candidates without its first row, in the order of replacement_cost (a
    stable sort), the first ``n_max``; the same numbers."""
    n_v = unit_v.shape[0]
    n_w = unit_w.shape[0]
    ns = scales.shape[0]
    out = np.empty((3 * ns + n_v * n_w, 2))
    for i in range(ns):
        out[i, 0] = vf * scales[i]
        out[i, 1] = wf
        out[ns + i, 0] = vf
        out[ns + i, 1] = wf * scales[i]
        out[2 * ns + i, 0] = vf * scales[i]
        out[2 * ns + i, 1] = wf * scales[i]
    r = 3 * ns
    for i in range(n_v):
        gv = v_lo + (v_cap - v_lo) * unit_v[i]
        for j in range(n_w):
            out[r, 0] = gv
            out[r, 1] = w_cap * unit_w[j]
            r += 1
    cost = np.empty(out.shape[0])
    for i in range(out.shape[0]):
        dv = out[i, 0] - vf
        dw = out[i, 1] - wf
        ev = out[i, 0] - last_v
        ew = out[i, 1] - last_w
        cost[i] = yv * (dv * dv + smooth * ev * ev) + yw * (dw * dw + smooth * ew * ew)
    order = argsort_stable(cost)
    return out[order[:n_max]]


# the packed parameters of admit_all (admissible._packed): indices
MARGIN, LATENCY, HOLD, ACCEL_V, DECEL_V, ACCEL_W, DECEL_W, INT_SLACK, SMOOTH, MAX_EVAL, \
    N_LAT, SUB = range(12)


@njit(cache=True)
def _trig(th: np.ndarray):
    """cos and sin of every heading (the C library's, as numpy's float64 loops on
    :data:`LIBM_TRIG` machines)."""
    c = np.empty(th.shape)
    s = np.empty(th.shape)
    for i in range(th.shape[0]):
        for k in range(th.shape[1]):
            c[i, k] = math.cos(th[i, k])
            s[i, k] = math.sin(th[i, k])
    return c, s


@njit(cache=True)
def _sweep(v1: float, w1: float, th1: float, x1: float, y1: float, cands: np.ndarray,
           tb: np.ndarray, uc: np.ndarray, prm: np.ndarray, r_max: float):
    """admissible.sweep: the checked poses x, y, cos, sin (C, K) and the inflation (C,)."""
    n_c = cands.shape[0]
    sub = np.int64(prm[SUB])
    n_k, v, w, t, th, acc, x, y, co, si = _row_buffers(n_c, tb, uc, sub)
    infl = np.empty(n_c)
    for c in range(n_c):
        _row_nodes(v1, w1, th1, cands[c, 0], cands[c, 1], tb, uc, prm, v, w, t, th)
        infl[c] = _row_infl(v, w, t, r_max, prm[INT_SLACK], sub)
        _row_poses(v, t, th, co[c], si[c], x[c], y[c], acc, x1, y1, sub, 0, n_k)
    return x, y, co, si, infl


@njit(cache=True)
def _committed(v0: float, w0: float, prev: np.ndarray, prm: np.ndarray, r_max: float):
    """admissible.schedule and admissible.committed (phase A), the same numbers: the checked
    poses x, y, th, the inflation and the end state (x, y, th, v, w)."""
    lat = prm[LATENCY]
    hold = prm[HOLD]
    n_h = prev.shape[0]
    # the schedule, newest acting last: (time, v, w), ascending time, the start at 0
    st = np.empty(n_h + 1)
    sv = np.empty(n_h + 1)
    sw = np.empty(n_h + 1)
    m = 0
    start_v = 0.0
    start_w = 0.0
    broke = False
    for j in range(1, n_h + 1):
        tj = lat - j * hold
        if tj <= 0.0:
            start_v = prev[j - 1, 0]
            start_w = prev[j - 1, 1]
            broke = True
            break
        st[m] = tj
        sv[m] = prev[j - 1, 0]
        sw[m] = prev[j - 1, 1]
        m += 1
    if not broke and n_h > 0 and lat - n_h * hold > 0.0:
        start_v = prev[n_h - 1, 0]  # history too short: the oldest known
        start_w = prev[n_h - 1, 1]
    sched_t = np.empty(m + 1)
    sched_v = np.empty(m + 1)
    sched_w = np.empty(m + 1)
    sched_t[0] = 0.0
    sched_v[0] = start_v
    sched_w[0] = start_w
    for i in range(m):  # the times fall with j: reversed, they ascend
        sched_t[i + 1] = st[m - 1 - i]
        sched_v[i + 1] = sv[m - 1 - i]
        sched_w[i + 1] = sw[m - 1 - i]
    n = np.int64(prm[N_LAT])
    raw = np.empty(n + 1 + m)
    for k in range(n + 1):
        raw[k] = lat * k / n
    k = n + 1
    for i in range(m):
        if 0.0 < st[i] < lat:
            raw[k] = st[i]
            k += 1
    raw = raw[:k][argsort_stable(raw[:k])]
    nodes = np.empty(k)
    c = 0
    for i in range(k):
        if c == 0 or raw[i] != nodes[c - 1]:
            nodes[c] = raw[i]
            c += 1
    xs, ys, ths, sw_max, v, w = committed_loop(nodes[:c], sched_t, sched_v, sched_w, v0, w0,
                                               prm[ACCEL_V], prm[DECEL_V], prm[ACCEL_W],
                                               prm[DECEL_W], r_max)
    infl = 0.5 * sw_max + prm[INT_SLACK]
    return xs, ys, ths, infl, v, w


N_RINGS = 32
"""Distance rings of the search's point order (:func:`_by_rings`)."""


@njit(cache=True)
def _by_rings(q: np.ndarray, r: float) -> np.ndarray:
    """Indices of the points ``q`` (n, 2), nearer rings of the squared distance first (up to
    ``r`` m: :data:`N_RINGS` rings), the points' order within a ring."""
    n = q.shape[0]
    ring = np.empty(n, dtype=np.int64)
    start = np.zeros(N_RINGS + 1, dtype=np.int64)
    scale = N_RINGS / (r * r) if r > 0.0 else 0.0
    for i in range(n):
        k = min(np.int64((q[i, 0] * q[i, 0] + q[i, 1] * q[i, 1]) * scale), N_RINGS - 1)
        ring[i] = k
        start[k + 1] += 1
    for k in range(N_RINGS):
        start[k + 1] += start[k]
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        order[start[ring[i]]] = i
        start[ring[i]] += 1
    return order


@njit(cache=True)
def admit_all(pts: np.ndarray, slack: np.ndarray, f_v: float, f_w: float, v0: float,
              w0: float, prev: np.ndarray, prm: np.ndarray, v_lo: float, vc: float, wc: float,
              yv: float, yw: float, tb: np.ndarray, uc: np.ndarray, unit_v: np.ndarray,
              unit_w: np.ndarray, scales: np.ndarray, edges: np.ndarray, symmetric: bool,
              r_max: float, h_ratio: float, work: np.ndarray):
    """admissible.admit from the capped fused command (f_v m/s, f_w rad/s) on, whole: the
    reach cull, phase A, the fused command's test, the candidate order and the search, one
    call. Returns (kind, v, w, clearance, binding, binding clearance, committed clearance,
    evaluated): kind 0 no point in reach, 1 the fused command admitted, 2 a replacement,
    3 none admissible; binding -1 = none. ``work`` (int64, :data:`WORK_FIELDS`) is added
    to."""
    margin = prm[MARGIN]
    lat = prm[LATENCY]
    hold = prm[HOLD]
    # the reach cull (admissible.reach, the same numbers)
    t_c = lat + hold
    v_top = max(abs(v0), vc)
    w_top = max(abs(w0), wc)
    for i in range(prev.shape[0]):
        v_top = max(v_top, abs(prev[i, 0]))
        w_top = max(w_top, abs(prev[i, 1]))
    dist = v_top * t_c + v_top * v_top / (2.0 * prm[DECEL_V])
    turn = w_top * t_c + w_top * w_top / (2.0 * prm[DECEL_W])
    r = r_max + dist + 0.5 * (dist + r_max * turn) + prm[INT_SLACK]
    n_all = pts.shape[0]
    idx = np.empty(n_all, dtype=np.int64)
    n = 0
    for j in range(n_all):
        lim = r + (margin + slack[j])
        d2 = pts[j, 0] * pts[j, 0] + pts[j, 1] * pts[j, 1]
        # hypot only where the square cannot decide (a 1e-9 relative margin, far above the
        # rounding of either)
        if d2 < lim * lim * (1.0 - 1e-9) or (d2 <= lim * lim * (1.0 + 1e-9) and
                                              math.hypot(pts[j, 0], pts[j, 1]) <= lim):
            idx[n] = j
            n += 1
    if n == 0:
        return 0, f_v, f_w, math.inf, -1, math.nan, math.inf, 1
    q = np.empty((n, 2))
    thr = np.empty(n)
    for i in range(n):
        q[i, 0] = pts[idx[i], 0]
        q[i, 1] = pts[idx[i], 1]
        thr[i] = margin + slack[idx[i]]
    xs, ys, ths, a_infl, v1, w1 = _committed(v0, w0, prev, prm, r_max)
    k_a = xs.shape[0]
    x1 = xs[k_a - 1]
    y1 = ys[k_a - 1]
    th1 = ths[k_a - 1]
    cands = np.empty((1, 2))
    cands[0, 0] = f_v
    cands[0, 1] = f_w
    x, y, co, si, infl = _sweep(v1, w1, th1, x1, y1, cands, tb, uc, prm, r_max)
    # points nearest the axle first (by rings: a counting sort, no comparison sort): the
    # likeliest to refuse and to bind, so most refusals end early and the dense tests meet
    # their worst point soon (the order changes no answer: see test_dense)
    order = _by_rings(q, r)
    ok, clear, worst = test_dense(x, y, co, si, infl, q, thr, order, edges, symmetric, r_max,
                                  h_ratio, work)
    ax = xs.reshape(1, k_a)
    ay = ys.reshape(1, k_a)
    ac, as_ = _trig(ths.reshape(1, k_a))
    committed_clear = committed_clearance(ax, ay, ac, as_, a_infl, q, thr, order, edges,
                                          symmetric, r_max, h_ratio, work) + margin
    if ok[0]:
        return 1, f_v, f_w, clear[0] + margin, -1, math.nan, committed_clear, 1
    binding = idx[worst[0]]
    b_clear = clear[0] + margin
    last_v = prev[0, 0] if prev.shape[0] else 0.0
    last_w = prev[0, 1] if prev.shape[0] else 0.0
    rest = ordered_candidates(f_v, f_w, v_lo, vc, wc, unit_v, unit_w, scales, last_v, last_w,
                              yv, yw, prm[SMOOTH], max(np.int64(prm[MAX_EVAL]) - 1, 0))
    n_eval = 1 + rest.shape[0]
    if rest.shape[0] == 0:
        return 3, 0.0, 0.0, -math.inf, binding, b_clear, committed_clear, n_eval
    j, c_clear = _search(v1, w1, th1, x1, y1, rest, f_v, f_w, tb, uc, prm, q, thr, order,
                         edges, symmetric, r_max, h_ratio, work)
    if j < 0:
        return 3, 0.0, 0.0, -math.inf, binding, b_clear, committed_clear, n_eval
    return 2, rest[j, 0], rest[j, 1], c_clear + margin, binding, b_clear, committed_clear, n_eval
