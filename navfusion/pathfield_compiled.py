"""Compiled kernels for :mod:`navfusion.pathfield` (optional: the ``fast`` extra, numba).

The numpy path field costs a few dozen array calls per round of sweeps, each over 4 096
cells; most of its time is ``np.minimum.accumulate`` on floats and the gathers around it
(docs/benchmarks.md). These kernels run the same sweeps, the same sweep constants and the
same disc dilations and block pooling as loops, selected by the one switch
:func:`navfusion.kernels.use_compiled`.

**Same fields, bit for bit.** Each sweep is the numpy path's arithmetic element by element in
its order: ``x = d - offset`` (inf on a closed cell), the running minimum, ``+ offset``, inf
above the limit, the minimum with the old value; the offsets are the same sequential sums
(numpy's ``cumsum`` adds in sequence) plus the same count times ``big``. The dilations and
poolings take maxima and minima, which are exact in any order. numba compiles without
``fastmath`` (no reassociation, no fused multiply-add). The inputs hold no NaN (log-odds,
costs, distances): a NaN would propagate through numpy's ``maximum`` and not through these
comparisons. ``tests/navfusion/test_nf_pathfield_compiled.py`` checks every kernel against
the numpy path. :func:`finite_max` is ``prepare``'s largest finite value of the initial
field (a maximum: exact in any order).

Import :data:`AVAILABLE` to know whether numba is installed.
"""

from __future__ import annotations

import numpy as np

from navfusion.jit import AVAILABLE, njit  # noqa: F401 (AVAILABLE: for callers)


@njit(cache=True)
def offsets(cf: np.ndarray, bf: np.ndarray, orders: np.ndarray, starts: np.ndarray,
            steps: np.ndarray, big: float, any_closed: bool = True) -> np.ndarray:
    """``Prepared.offsets`` as one (sweeps, cells) float64 array: along sweep k, the running
    sum of the step costs ``cf * steps[k]`` (m; 0 on a closed cell) plus ``big`` times the
    running count of closed cells and line starts. ``cf``, ``bf``: flat cost (m per cell) and
    closed mask; ``steps`` in the dtype of ``cf`` (the numpy path multiplies and sums in that
    dtype, float32 for the planner's costs); ``orders``, ``starts``: (sweeps, cells) as
    :class:`navfusion.pathfield.Lines`. ``any_closed`` False: ``bf`` holds no True (the
    planner's grids), a loop without the closed test, over two sweeps at a time (each sum
    still added in its own order)."""
    ns, n = orders.shape
    out = np.empty((ns, n))
    if not any_closed and ns % 2 == 0:
        # two sweeps side by side: each running sum is a chain of dependent adds, so two
        # chains in one loop take little more time than one (~20 % less for the 8 sweeps)
        for k in range(0, ns, 2):
            s0, s1 = steps[k], steps[k + 1]
            a0, a1 = s0 - s0, s1 - s1  # 0 in the dtype of the costs
            c0 = 0
            c1 = 0
            o0, o1, t0, t1 = orders[k], orders[k + 1], starts[k], starts[k + 1]
            r0, r1 = out[k], out[k + 1]
            for p in range(n):
                a0 += cf[o0[p]] * s0
                a1 += cf[o1[p]] * s1
                c0 += t0[p]
                c1 += t1[p]
                r0[p] = a0 + c0 * big
                r1[p] = a1 + c1 * big
        return out
    for k in range(ns):
        step = steps[k]
        acc = step - step  # 0 in the dtype of the costs
        cnt = 0
        if not any_closed:
            order, start, row = orders[k], starts[k], out[k]
            for p in range(n):
                acc += cf[order[p]] * step
                cnt += start[p]
                row[p] = acc + cnt * big
            continue
        for p in range(n):
            c = orders[k, p]
            if bf[c]:
                cnt += 1  # a closed cell adds 0 to the sum (x + 0 is x)
            else:
                acc += cf[c] * step
                if starts[k, p]:
                    cnt += 1
            out[k, p] = acc + cnt * big
    return out


@njit(cache=True)
def finite_max(a: np.ndarray) -> float:
    """The largest finite value of the 1-D ``a`` (0.0 if it has none): ``prepare``'s top of
    the initial field (m), as its numpy path takes it."""
    top = -np.inf
    found = False
    for i in range(a.size):
        v = a[i]
        if np.isfinite(v) and (not found or v > top):
            top = v
            found = True
    return top if found else 0.0


@njit(cache=True)
def relax(flat: np.ndarray, orders: np.ndarray, offs: np.ndarray, bf: np.ndarray,
          limit: float, max_rounds: int, tol: float, any_closed: bool = True
          ) -> tuple[int, bool]:
    """:func:`navfusion.pathfield.relax` on the flat field ``flat`` (m), in place: up to
    ``max_rounds`` rounds of the sweeps of ``orders`` with offsets ``offs`` (each (sweeps,
    cells)), closed cells ``bf`` (flat). Returns (rounds run, converged). ``any_closed``
    False (``bf`` holds no True, as in the planner's grids) runs a sweep without the
    closed test (~15 % less time a round, the same arithmetic)."""
    ns, n = orders.shape
    inf = np.inf
    before = np.empty(n)
    for r in range(max_rounds):
        before[:] = flat
        for k in range(ns):
            m = inf
            if any_closed:
                for p in range(n):
                    c = orders[k, p]
                    dv = flat[c]
                    off = offs[k, p]
                    x = inf if bf[c] else dv - off
                    if p == 0 or x < m:
                        m = x
                    y = m + off
                    if y > limit:
                        y = inf
                    if dv < y:
                        y = dv
                    flat[c] = y
            else:
                # the running minimum starts at inf, where the first x would set it or
                # leave it: the same minimum as above
                order, offk = orders[k], offs[k]
                for p in range(n):
                    c = order[p]
                    dv = flat[c]
                    off = offk[p]
                    x = dv - off
                    if x < m:
                        m = x
                    y = m + off
                    if y > limit:
                        y = inf
                    if dv < y:
                        y = dv
                    flat[c] = y
        # the numpy path's test is "as many reached cells and none lowered by more than
        # tol"; a sweep never raises a cell, so a cell newly reached went from inf to a
        # finite value, a lowering of inf: "none lowered" alone decides, and the first
        # cell lowered ends the scan
        lowered = False
        for i in range(n):
            if before[i] - flat[i] > tol:
                lowered = True
                break
        if not lowered:
            return r + 1, True
    return max_rounds, False


@njit(cache=True)
def disc_max(a: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Each cell of the 2-D ``a`` takes the largest value within the disc given as ``rows``
    ((row offset, half-width) pairs, :func:`navfusion.pathfield._disc_rows`): the row maxima
    over each half-width first, then one maximum per row of the disc, as the numpy path."""
    n0, n1 = a.shape
    wmax = 0
    for q in range(rows.shape[0]):
        wmax = max(wmax, rows[q, 1])
    wide = np.empty((wmax + 1, n0, n1), dtype=a.dtype)  # wide[w][i, j]: a[i, j-w .. j+w]
    wide[0] = a
    for w in range(1, wmax + 1):
        for i in range(n0):
            prev, cur, row = wide[w - 1, i], wide[w, i], a[i]
            for j in range(n1):
                cur[j] = prev[j]
            for j in range(w, n1):
                v = row[j - w]
                cur[j] = v if v > cur[j] else cur[j]
            for j in range(n1 - w):
                v = row[j + w]
                cur[j] = v if v > cur[j] else cur[j]
    out = a.copy()
    for q in range(rows.shape[0]):
        di, w = rows[q, 0], rows[q, 1]
        for i in range(max(di, 0), n0 - max(-di, 0)):
            src, dst = wide[w, i - di], out[i]
            for j in range(n1):
                v = src[j]
                dst[j] = v if v > dst[j] else dst[j]
    return out


@njit(cache=True)
def block_min(a: np.ndarray, k: int) -> np.ndarray:
    """Blocks of k x k cells of the 2-D ``a`` -> their smallest value (a trailing partial
    block is dropped, as :func:`navfusion.pathfield._pool` does)."""
    n0, n1 = a.shape[0] // k, a.shape[1] // k
    out = np.empty((n0, n1), dtype=a.dtype)
    for i in range(n0):
        for j in range(n1):
            m = a[i * k, j * k]
            for di in range(k):
                for dj in range(k):
                    v = a[i * k + di, j * k + dj]
                    if v < m:
                        m = v
            out[i, j] = m
    return out
