"""Distance-to-goal fields on a grid, numpy-vectorised (pure functions; metres, cells).

The planning controller (:mod:`navfusion.controllers.planner`) needs, every few cycles, the
cost of the best path from every cell of the local map to the goal: a field whose downhill
direction is the way to go from anywhere in the window (docs/planner.md). Dijkstra in
Python over 4 096 cells costs tens of ms; this module computes the same kind of field with
*segmented running minima*:

* along one grid line, with per-cell step cost c (m) and cumulative cost C, the relaxation
  ``d[j] = min(d[j], d[j-1] + c[j])`` chained over the whole line is
  ``d[j] = C[j] + min_{k <= j} (d[k] - C[k])``: one ``np.minimum.accumulate``;
* a blocked cell (or the start of a new line) opens a new segment: subtracting
  ``segment * big`` (big > any cost spread on the grid) before the running minimum makes
  every earlier segment's values larger than the current one's, so the minimum never crosses
  a wall;
* a *round* sweeps the 8 directions (rows, columns and both diagonals, each way); rounds repeat
  until nothing changes (the number of rounds is about the number of turns of the path plus
  one, usually 2-5), each round a few dozen array operations.

The result is a shortest-path field for 8-connected moves (axis step one cell, diagonal step
sqrt(2) cells) weighted by a per-cell cost multiplier (>= 1): exactly what Dijkstra gives on
the same graph once converged (a test checks it against a heap Dijkstra).

The sweeps, their constants, the dilations and the pooling have compiled twins
(:mod:`navfusion.pathfield_compiled`, the ``fast`` extra) giving the same fields bit for bit,
picked by the one switch :func:`navfusion.kernels.use_compiled`: when :func:`lines` builds
the sweep orders (they carry the choice to :func:`prepare` and :func:`relax`) and on each
call of the dilations and poolings.

About 440 lines: each compiled kernel's numpy reference stays here beside the call that picks
it (the tests compare the two), and the sweep orders and seeds are made once per shape.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from types import ModuleType

import numpy as np

from navfusion.kernels import use_compiled

TOL_M = 1e-6
"""A round that lowers no cell by more than this (m) has converged (floating-point noise)."""

_DIRS = ((0, 1), (1, 0), (1, 1), (1, -1))
"""Line directions (row step, column step): rows, columns, diagonal, anti-diagonal."""


@dataclass(frozen=True)
class Lines:
    """The 8 sweep orders of an (n_rows, n_cols) grid, precomputed once per shape.

    Attributes:
        orders: flat cell indices, line after line, one array per sweep (4 directions x 2 ways:
            ``orders[2 k + 1]`` is ``orders[2 k]`` reversed).
        starts: bool per position of ``orders[k]``: the first cell of a line.
        steps: the step length (cells) of each sweep: 1 along rows and columns, sqrt(2) along
            diagonals.
        layouts: per direction, how its forward order lies in the flat grid (``rows``: the
            grid itself, ``columns``: its transpose, ``gather``: any other), see :func:`relax`.
        compiled: :func:`prepare` and :func:`relax` run the compiled kernels.
        packed: (orders, starts, steps) as (sweeps, cells) arrays for the kernels (compiled).
    """

    shape: tuple[int, int]
    orders: tuple[np.ndarray, ...]
    starts: tuple[np.ndarray, ...]
    steps: tuple[float, ...]
    layouts: tuple[str, ...] = ()
    compiled: bool = False
    packed: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None


def lines(shape: tuple[int, int], compiled: bool | None = None) -> Lines:
    """The sweep orders of a grid of ``shape`` (rows, columns). ``compiled``: run the
    compiled kernels on them (None: :func:`navfusion.kernels.use_compiled` decides).

    Made once per shape and choice and shared (every planner builds the same; their arrays
    are read-only): ~1 ms of argsorts per run otherwise."""
    return _lines(int(shape[0]), int(shape[1]), use_compiled(compiled))


@functools.lru_cache(maxsize=16)
def _lines(n0: int, n1: int, fast: bool) -> Lines:
    ii, jj = np.mgrid[0:n0, 0:n1]
    flat = (ii * n1 + jj).ravel()
    orders: list[np.ndarray] = []
    starts: list[np.ndarray] = []
    steps: list[float] = []
    for di, dj in _DIRS:
        if (di, dj) == (0, 1):
            key = ii.ravel() * n1 + jj.ravel()
            line = ii.ravel()
        elif (di, dj) == (1, 0):
            key = jj.ravel() * n0 + ii.ravel()
            line = jj.ravel()
        elif (di, dj) == (1, 1):
            line = (jj - ii).ravel()
            key = line * (n0 + n1) + ii.ravel()
        else:
            line = (ii + jj).ravel()
            key = line * (n0 + n1) + ii.ravel()
        order = flat[np.argsort(key, kind="stable")]
        lid = line[np.argsort(key, kind="stable")]
        start = np.ones(order.size, dtype=bool)
        start[1:] = lid[1:] != lid[:-1]
        step = math.sqrt(2.0) if di and dj else 1.0
        for o, s in ((order, start), (order[::-1].copy(), _starts_reversed(start))):
            orders.append(o)
            starts.append(s)
            steps.append(step)
    layouts = tuple(_layout(orders[k], (n0, n1)) for k in range(0, len(orders), 2))
    packed = (np.stack(orders), np.stack(starts), np.array(steps)) if fast else None
    for a in (*orders, *starts, *(packed or ())):
        a.flags.writeable = False
    return Lines((n0, n1), tuple(orders), tuple(starts), tuple(steps), layouts, fast, packed)


def _starts_reversed(start: np.ndarray) -> np.ndarray:
    """Line starts of the reversed order: the cell before each forward start (and the last)."""
    end = np.zeros_like(start)
    end[:-1] = start[1:]
    end[-1] = True
    return end[::-1].copy()


@dataclass(frozen=True)
class Prepared:
    """One plan's per-sweep constants: for sweep k, ``offsets[k]`` = cumulative step cost
    plus the segment offset along its order (m), ``blocked_at[k]`` the positions of closed
    cells in it, and ``limit`` (m): a value above it came across a closed cell; for the
    compiled kernels also ``packed`` = (the offsets as one (sweeps, cells) array, the flat
    closed mask) and ``any_closed`` (False: the mask holds no True, a faster sweep)."""

    lines: Lines
    offsets: tuple[np.ndarray, ...]
    blocked_at: tuple[np.ndarray, ...]
    limit: float
    packed: tuple[np.ndarray, np.ndarray] | None = None
    any_closed: bool = True


_NB = None


def _kernels() -> ModuleType:
    """:mod:`navfusion.pathfield_compiled`, imported on first use (it imports numba) and kept:
    an import statement costs ~0.4 us, in a call made every cycle."""
    global _NB
    if _NB is None:
        from navfusion import pathfield_compiled

        _NB = pathfield_compiled
    return _NB


_STEPS_AS: dict[np.dtype, tuple[np.ndarray, np.ndarray]] = {}


def _steps_as(steps: np.ndarray, dtype: np.dtype) -> np.ndarray:
    """``steps.astype(dtype)``, kept while ``steps`` is the same array (every :class:`Lines`
    has its own; the cast of 8 floats costs more than the look-up)."""
    hit = _STEPS_AS.get(dtype)
    if hit is None or hit[0] is not steps:
        cast = steps.astype(dtype)  # (writable: a read-only array is another numba type)
        hit = _STEPS_AS[dtype] = (steps, cast)
    return hit[1]


_NONE = np.zeros(0, dtype=np.intp)
_NONE.flags.writeable = False


def prepare(cost: np.ndarray, blocked: np.ndarray, d0: np.ndarray, ln: Lines) -> Prepared:
    """The sweep constants for a field of per-cell ``cost`` (m per cell step, >= 0), closed
    cells ``blocked`` and initial field ``d0`` (m)."""
    cf = cost.reshape(-1)
    bf = blocked.reshape(-1)
    if ln.packed is not None:  # the largest finite value by one loop (a maximum is exact)
        top = float(_kernels().finite_max(d0.reshape(-1)))
    else:
        fin = d0[np.isfinite(d0)]
        top = float(fin.max()) if fin.size else 0.0
    none = not bf.any()  # the planner closes no cell: every cell's cost, in the same order
    big = 2.0 * (float((cf if none else cf[~bf]).sum()) * math.sqrt(2.0) + top) + 1.0
    # (big > any spread in a segment)
    if ln.packed is not None and cf.dtype in (np.float32, np.float64):
        nb = _kernels()
        orders, starts, steps = ln.packed
        bc = np.ascontiguousarray(bf)
        cc = np.ascontiguousarray(cf)
        offs = nb.offsets(cc, bc, orders, starts, _steps_as(steps, cc.dtype), big, not none)
        at = ((_NONE,) * len(ln.orders) if none
              else tuple(np.nonzero(bc[o])[0] for o in ln.orders))
        return Prepared(ln, tuple(offs), at, 0.5 * big, (offs, bc), not none)
    offsets: list[np.ndarray] = []
    blocked_at: list[np.ndarray] = []
    for k in range(0, len(ln.orders), 2):
        o = ln.orders[k]
        b = bf[o]
        c = cf[o] * ln.steps[k]
        c[b] = 0.0
        # the backward order is the forward one reversed: its cells' costs are these reversed
        for bb, cc, s in ((b, c, ln.starts[k]), (b[::-1], c[::-1], ln.starts[k + 1])):
            offsets.append(np.cumsum(cc) + np.cumsum(bb | s) * big)
            blocked_at.append(np.nonzero(bb)[0])
    return Prepared(ln, tuple(offsets), tuple(blocked_at), 0.5 * big)


def sweep(d: np.ndarray, order: np.ndarray, offset: np.ndarray, blocked_at: np.ndarray,
          limit: float) -> None:
    """Relax the flat field ``d`` (m) in place along one sweep (see the module doc): every
    cell takes the best of itself and its predecessor on the line plus its step cost. Closed
    cells keep their value and pass nothing on."""
    d[order] = _relaxed(d[order], offset, blocked_at, limit)


def _relaxed(dv: np.ndarray, offset: np.ndarray, blocked_at: np.ndarray,
             limit: float) -> np.ndarray:
    """One sweep on ``dv``, the field already gathered in the sweep's order (m): the relaxed
    values, in that order (``dv`` is left as it was)."""
    x = dv - offset
    x[blocked_at] = np.inf
    np.minimum.accumulate(x, out=x)
    x += offset
    x[x > limit] = np.inf  # carried over from an earlier segment: not reached
    np.minimum(x, dv, out=x)
    return x


def _layout(order: np.ndarray, shape: tuple[int, int]) -> str:
    """``rows`` if ``order`` is the flat grid itself, ``columns`` if it is its transpose (a
    strided copy then replaces the gather and the scatter), else ``gather``."""
    n0, n1 = shape
    flat = np.arange(n0 * n1)
    if np.array_equal(order, flat):
        return "rows"
    if np.array_equal(order, flat.reshape(shape).T.ravel()):
        return "columns"
    return "gather"


def relax(d: np.ndarray, prep: Prepared, max_rounds: int) -> tuple[int, bool]:
    """Up to ``max_rounds`` rounds of 8 sweeps on the (rows, cols) field ``d`` (m), in place.
    Returns (rounds run, converged: the last round lowered no cell by more than TOL_M)."""
    flat = d.reshape(-1)
    ln = prep.lines
    if prep.packed is not None and ln.packed is not None:
        nb = _kernels()
        if not d.flags.c_contiguous:  # reshape would copy: the field would not change
            raise ValueError("relax: the field must be C-contiguous")
        n, conv = nb.relax(flat, ln.packed[0], prep.packed[0], prep.packed[1], prep.limit,
                           int(max_rounds), TOL_M, prep.any_closed)
        return int(n), bool(conv)
    reached = np.count_nonzero(np.isfinite(flat))
    for r in range(max_rounds):
        before = flat.copy()
        # each direction's two ways in turn, as :func:`sweep` would do them one by one; the
        # backward order is the forward one reversed, so the field stays gathered in between
        # (one gather and one scatter per direction instead of two each)
        for k in range(0, len(ln.orders), 2):
            fwd = ln.orders[k]
            kind = ln.layouts[k // 2] if ln.layouts else "gather"
            if kind == "rows":  # the order is the grid's own: no gather
                dv = flat
            elif kind == "columns":
                dv = flat.reshape(ln.shape).T.ravel()
            else:
                dv = flat[fwd]
            x = _relaxed(dv, prep.offsets[k], prep.blocked_at[k], prep.limit)
            x = _relaxed(x[::-1], prep.offsets[k + 1], prep.blocked_at[k + 1], prep.limit)
            if kind == "rows":
                flat[:] = x[::-1]
            elif kind == "columns":
                flat.reshape(ln.shape)[...] = x[::-1].reshape(ln.shape[::-1]).T
            else:
                flat[fwd] = x[::-1]
        # a sweep never raises a cell, so the reached cells are the same set iff as many, and
        # inf - inf (a cell still unreached) is NaN, which is not > TOL_M
        was, reached = reached, np.count_nonzero(np.isfinite(flat))
        with np.errstate(invalid="ignore"):
            if reached == was and not (before - flat > TOL_M).any():
                return r + 1, True
    return max_rounds, False


def seeds(shape: tuple[int, int], cell_m: float, x0: float, y0: float,
          goal: tuple[float, float], blocked: np.ndarray) -> np.ndarray:
    """The initial field (m): 0 at the goal's cell when it lies in the grid, else on the free
    border cells the straight-line distance to the goal (what lies beyond the window is
    unknown, so optimistic); inf elsewhere. Cell (i, j) has its centre at
    (x0 + (j + 0.5) cell, y0 + (i + 0.5) cell)."""
    n0, n1 = shape
    d = np.full(shape, np.inf)
    gi = int(math.floor((goal[1] - y0) / cell_m))
    gj = int(math.floor((goal[0] - x0) / cell_m))
    if 0 <= gi < n0 and 0 <= gj < n1:
        d[gi, gj] = 0.0
        return d
    if blocked.any():
        ii, jj = np.nonzero(_border_mask(shape) & ~blocked)
        hi, hj = ii + 0.5, jj + 0.5
    else:  # every border cell (the planner closes none): the same cells, listed once
        ii, jj, hi, hj = _border(shape)
    cx = x0 + hj * cell_m
    cy = y0 + hi * cell_m
    d[ii, jj] = np.hypot(goal[0] - cx, goal[1] - cy)
    return d


def _border_mask(shape: tuple[int, int]) -> np.ndarray:
    """True on the border cells of a grid of ``shape``."""
    border = np.zeros(shape, dtype=bool)
    border[0, :] = border[-1, :] = border[:, 0] = border[:, -1] = True
    return border


@functools.lru_cache(maxsize=8)
def _border(shape: tuple[int, int]) -> tuple[np.ndarray, ...]:
    """The border cells of a grid of ``shape`` in :func:`numpy.nonzero`'s order: (rows,
    columns, rows + 0.5, columns + 0.5), read-only, made once per shape."""
    ii, jj = np.nonzero(_border_mask(shape))
    out = (ii, jj, ii + 0.5, jj + 0.5)
    for a in out:
        a.flags.writeable = False
    return out


def _disc_rows(radius_cells: float) -> list[tuple[int, int]]:
    """The disc of ``radius_cells`` as rows: (row offset di, half-width w) with the offsets
    (di, dj), abs(dj) <= w, exactly those with di^2 + dj^2 <= radius^2."""
    r = int(math.floor(radius_cells))
    rr = radius_cells * radius_cells
    rows = []
    for di in range(-r, r + 1):
        w = -1
        while w < r and di * di + (w + 1) * (w + 1) <= rr:
            w += 1
        if w >= 0:
            rows.append((di, w))
    return rows


def _disc_reduce(a: np.ndarray, radius_cells: float, op: np.ufunc) -> np.ndarray:
    """Each cell takes ``op`` (maximum or logical_or: order-free, so exact) over the cells of
    ``a`` within ``radius_cells``: running ``op`` along the rows over each half-width the
    disc needs, then one shifted ``op`` per row of the disc (2 r + 1 + 2 r calls instead of
    one per cell of the disc)."""
    rows = _disc_rows(radius_cells)
    n0, n1 = a.shape
    wide = [a]  # wide[w][i, j] = op over a[i, j - w .. j + w]
    for w in range(1, max((w for _, w in rows), default=0) + 1):
        h = wide[-1].copy()
        if w < n1:
            op(h[:, w:], a[:, :n1 - w], out=h[:, w:])
            op(h[:, :n1 - w], a[:, w:], out=h[:, :n1 - w])
        wide.append(h)
    out = a.copy()
    for di, w in rows:
        if abs(di) >= n0:
            continue
        src = wide[w][max(-di, 0):n0 - max(di, 0)]
        dst = out[max(di, 0):n0 - max(-di, 0)]
        op(dst, src, out=dst)
    return out


@functools.lru_cache(maxsize=64)
def disc_table(radius_cells: float) -> np.ndarray:
    """:func:`_disc_rows` as an (rows, 2) int64 array for the compiled kernel (read-only)."""
    t = np.array(_disc_rows(radius_cells), dtype=np.int64).reshape(-1, 2)
    t.flags.writeable = False
    return t


def _compiled_disc_max(a: np.ndarray, radius_cells: float) -> np.ndarray:
    from navfusion import pathfield_compiled as nb

    return nb.disc_max(np.ascontiguousarray(a), disc_table(float(radius_cells)))


def dilate(mask: np.ndarray, radius_cells: float, compiled: bool | None = None) -> np.ndarray:
    """``mask`` grown by a disc of ``radius_cells`` (cells, centre to centre). ``compiled``:
    the compiled kernel (None: :func:`navfusion.kernels.use_compiled` decides)."""
    if use_compiled(compiled):
        u8 = np.ascontiguousarray(mask, dtype=bool).view(np.uint8)
        return _compiled_disc_max(u8, radius_cells).view(bool)
    return _disc_reduce(mask, radius_cells, np.logical_or)


def dilate_max(a: np.ndarray, radius_cells: float, compiled: bool | None = None) -> np.ndarray:
    """Grey dilation: each cell takes the largest value of ``a`` within ``radius_cells``
    (``compiled`` as for :func:`dilate`)."""
    if use_compiled(compiled):
        return _compiled_disc_max(a, radius_cells)
    return _disc_reduce(a, radius_cells, np.maximum)


def _pool(a: np.ndarray, k: int, op: np.ufunc) -> np.ndarray:
    """Blocks of k x k cells -> ``op`` (order-free: minimum, logical_and) over each block,
    as k^2 - 1 operations on strided views (a reduction over two axes of a reshaped array
    costs ~25x more here)."""
    n0, n1 = a.shape
    v = a[: n0 - n0 % k, : n1 - n1 % k]
    out = v[0::k, 0::k].copy()
    for di in range(k):
        for dj in range(k):
            if di or dj:
                op(out, v[di::k, dj::k], out=out)
    return out


def pool_min(a: np.ndarray, k: int, compiled: bool | None = None) -> np.ndarray:
    """Blocks of k x k cells -> their smallest value (optimistic, as :func:`pool_all`;
    ``compiled`` as for :func:`dilate`)."""
    if use_compiled(compiled):
        from navfusion import pathfield_compiled as nb

        return nb.block_min(np.ascontiguousarray(a), int(k))
    return _pool(a, k, np.minimum)


def pool_all(mask: np.ndarray, k: int, compiled: bool | None = None) -> np.ndarray:
    """Blocks of k x k cells -> one cell, True only where the whole block is (a coarse cell
    is passable if any of its fine cells is: optimistic, so a narrow door stays open;
    ``compiled`` as for :func:`dilate`)."""
    if use_compiled(compiled):
        from navfusion import pathfield_compiled as nb

        u8 = np.ascontiguousarray(mask, dtype=bool).view(np.uint8)
        return nb.block_min(u8, int(k)).view(bool)
    return _pool(mask, k, np.logical_and)


def pool_mean(a: np.ndarray, k: int) -> np.ndarray:
    """Blocks of k x k cells -> their mean."""
    n0, n1 = a.shape
    return a[: n0 - n0 % k, : n1 - n1 % k].reshape(n0 // k, k, n1 // k, k).mean(axis=(1, 3))
