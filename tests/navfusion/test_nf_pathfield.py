"""Distance fields by segmented running minima (navfusion/pathfield.py) equal Dijkstra on the
same 8-connected weighted grid, never cross a closed cell, and reach a goal beyond the window
through its border."""

from __future__ import annotations

import heapq
import math

import numpy as np
import pytest

from navfusion import pathfield as pf


def _dijkstra(cost: np.ndarray, blocked: np.ndarray, d0: np.ndarray) -> np.ndarray:
    n0, n1 = cost.shape
    d = d0.copy()
    heap = [(float(d[i, j]), i, j) for i, j in zip(*np.nonzero(np.isfinite(d0)), strict=True)]
    heapq.heapify(heap)
    while heap:
        c, i, j = heapq.heappop(heap)
        if c > d[i, j]:
            continue
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                a, b = i + di, j + dj
                if (di or dj) and 0 <= a < n0 and 0 <= b < n1 and not blocked[a, b]:
                    nc = c + cost[a, b] * math.hypot(di, dj)
                    if nc < d[a, b]:
                        d[a, b] = nc
                        heapq.heappush(heap, (nc, a, b))
    return d


def _field(cost, blocked, d0, rounds=100):
    d = d0.copy()
    n, converged = pf.relax(d, pf.prepare(cost, blocked, d, pf.lines(cost.shape)), rounds)
    return d, n, converged


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_the_field_equals_dijkstra_on_random_weighted_grids(seed):
    rng = np.random.default_rng(seed)
    shape = (int(rng.integers(5, 40)), int(rng.integers(5, 40)))
    blocked = rng.random(shape) < 0.25
    cost = 1.0 + 3.0 * rng.random(shape)
    d0 = np.full(shape, np.inf)
    for _ in range(int(rng.integers(1, 4))):
        i, j = int(rng.integers(shape[0])), int(rng.integers(shape[1]))
        d0[i, j] = float(rng.random())
        blocked[i, j] = False
    d, _, converged = _field(cost, blocked, d0)
    ref = _dijkstra(cost, blocked, d0)
    assert converged
    fin = np.isfinite(ref)
    assert np.array_equal(np.isfinite(d), fin)
    np.testing.assert_allclose(d[fin], ref[fin], atol=1e-6)


def test_a_wall_is_never_crossed_and_its_gap_is_found():
    blocked = np.zeros((30, 30), dtype=bool)
    blocked[:, 15] = True  # a wall down the middle
    blocked[25, 15] = False  # one gap near the bottom
    d0 = np.full(blocked.shape, np.inf)
    d0[5, 25] = 0.0
    d, _, converged = _field(np.ones(blocked.shape), blocked, d0)
    assert converged
    # from (5, 5), straight across is 20 cells; through the gap at row 25 it is much longer
    assert d[5, 5] > 35.0
    assert np.isinf(d[blocked]).all()
    blocked[25, 15] = True  # no gap: the other side is unreachable
    d, _, _ = _field(np.ones(blocked.shape), blocked, d0)
    assert np.isinf(d[5, 5])


def test_a_goal_beyond_the_window_is_reached_through_the_border():
    shape = (20, 20)
    blocked = np.zeros(shape, dtype=bool)
    d0 = pf.seeds(shape, 0.2, 0.0, 0.0, (10.0, 2.0), blocked)
    assert np.isinf(d0[5:15, 5:15]).all()
    assert d0[10, 19] == pytest.approx(math.hypot(10.0 - 3.9, 2.0 - 2.1))
    d, _, _ = _field(np.full(shape, 0.2), blocked, d0)
    i, j = 10, 2
    assert d[i, j] < d[i, j - 1]  # downhill toward the goal's side
    assert d[i, j] == pytest.approx(math.hypot(10.0 - 0.5, 2.0 - 2.1), rel=0.1)


@pytest.mark.parametrize("shape", [(20, 20), (7, 12), (64, 64)])
def test_the_border_listed_once_gives_the_border_masks_seeds(shape):
    """A grid with no closed cell takes the border cells listed once per shape; a closed cell
    off the border changes no seed, so the mask's path must give the same bits, and a closed
    border cell is left unseeded."""
    rng = np.random.default_rng(sum(shape))
    n0, n1 = shape
    for _ in range(20):
        x0, y0 = rng.uniform(-9.0, 9.0, 2)
        goal = tuple(rng.uniform(-20.0, 20.0, 2))
        open_ = pf.seeds(shape, 0.2, x0, y0, goal, np.zeros(shape, dtype=bool))
        inner = np.zeros(shape, dtype=bool)
        inner[n0 // 2, n1 // 2] = True  # not on the border: the mask's path, the same cells
        assert open_.tobytes() == pf.seeds(shape, 0.2, x0, y0, goal, inner).tobytes()
        edge = np.zeros(shape, dtype=bool)
        edge[0, n1 // 2] = True
        gone = pf.seeds(shape, 0.2, x0, y0, goal, edge)
        if np.isfinite(open_).sum() > 1:  # the goal lies beyond the window
            assert np.isinf(gone[0, n1 // 2])
            assert np.isfinite(open_[0, n1 // 2])
            gone[0, n1 // 2] = open_[0, n1 // 2]
            assert gone.tobytes() == open_.tobytes()
    assert all(not a.flags.writeable for a in pf._border(shape))


def test_a_goal_inside_the_window_is_the_only_seed():
    d0 = pf.seeds((10, 10), 0.5, 0.0, 0.0, (2.2, 1.1), np.zeros((10, 10), dtype=bool))
    assert d0[2, 4] == 0.0
    assert np.isfinite(d0).sum() == 1


def test_dilation_and_pooling():
    m = np.zeros((8, 8), dtype=bool)
    m[4, 4] = True
    grown = pf.dilate(m, 1.5)
    assert grown[3:6, 3:6].all()
    assert not grown[4, 6]
    a = np.zeros((8, 8))
    a[4, 4] = 2.0
    assert pf.dilate_max(a, 1.0)[4, 5] == 2.0
    assert pf.dilate_max(a, 1.0)[5, 5] == 0.0
    assert pf.pool_all(grown, 2).sum() == 1  # only the block wholly inside the disc
    assert pf.pool_min(pf.dilate_max(a, 1.5), 2)[2, 2] == 2.0
    assert pf.pool_mean(a, 2)[2, 2] == 0.5


# -- the fast forms equal the plain ones (same values, bit for bit) ---------------------------

def _dilate_ref(a: np.ndarray, radius: float, op) -> np.ndarray:
    """One shifted op per offset of the disc (the plain form)."""
    r = int(math.floor(radius))
    out = a.copy()
    n0, n1 = a.shape
    for di in range(-r, r + 1):
        for dj in range(-r, r + 1):
            if (di or dj) and di * di + dj * dj <= radius * radius:
                src = a[max(-di, 0):n0 - max(di, 0), max(-dj, 0):n1 - max(dj, 0)]
                dst = out[max(di, 0):n0 - max(-di, 0), max(dj, 0):n1 - max(-dj, 0)]
                op(dst, src, out=dst)
    return out


@pytest.mark.parametrize("radius", [0.0, 1.0, 1.5, 2.9, 3.0, 3.7, 5.2])
def test_disc_dilations_equal_the_offset_by_offset_form(radius):
    rng = np.random.default_rng(int(radius * 10))
    a = (rng.random((40, 33)) * 8 - 4).astype(np.float32)
    m = rng.random((40, 33)) < 0.05
    assert np.array_equal(pf.dilate_max(a, radius), _dilate_ref(a, radius, np.maximum))
    assert np.array_equal(pf.dilate(m, radius), _dilate_ref(m, radius, np.logical_or))
    assert pf.dilate(m, radius).sum() >= m.sum()


@pytest.mark.parametrize("k", [2, 3])
def test_pooling_equals_the_block_reduction(k):
    rng = np.random.default_rng(k)
    a = rng.random((31, 26))
    m = rng.random((31, 26)) < 0.7
    n0, n1 = 31 - 31 % k, 26 - 26 % k
    blocks = a[:n0, :n1].reshape(n0 // k, k, n1 // k, k)
    assert np.array_equal(pf.pool_min(a, k), blocks.min(axis=(1, 3)))
    mb = m[:n0, :n1].reshape(n0 // k, k, n1 // k, k)
    assert np.array_equal(pf.pool_all(m, k), mb.all(axis=(1, 3)))


def test_a_round_equals_eight_single_sweeps():
    rng = np.random.default_rng(5)
    shape = (23, 31)
    cost = 1.0 + 3.0 * rng.random(shape)
    blocked = rng.random(shape) < 0.2
    d0 = np.full(shape, np.inf)
    d0[4, 7] = 0.0
    blocked[4, 7] = False
    ln = pf.lines(shape)
    prep = pf.prepare(cost, blocked, d0, ln)
    fast, plain = d0.copy(), d0.copy().reshape(-1)
    for _ in range(3):
        pf.relax(fast, prep, 1)
        for o, off, b in zip(ln.orders, prep.offsets, prep.blocked_at, strict=True):
            pf.sweep(plain, o, off, b, prep.limit)
        assert np.array_equal(fast.reshape(-1), plain)
    assert np.isfinite(fast).sum() > 1


@pytest.mark.parametrize("compiled", [False, True])
def test_the_sweep_orders_are_made_once_per_shape_and_read_only(compiled):
    """Every planner shares one :class:`Lines` per shape and choice: the same orders as a
    fresh build, and none of its arrays can be written (a write would reach every planner)."""
    if compiled:
        pytest.importorskip("numba")
    ln = pf.lines((64, 64), compiled=compiled)
    assert pf.lines((64, 64), compiled=compiled) is ln
    assert pf.lines((64, 64), compiled=not compiled) is not ln
    fresh = pf._lines.__wrapped__(64, 64, compiled)
    assert fresh is not ln
    assert fresh.layouts == ln.layouts
    assert fresh.steps == ln.steps
    arrays = [*ln.orders, *ln.starts, *(ln.packed or ())]
    for a, b in zip(arrays, [*fresh.orders, *fresh.starts, *(fresh.packed or ())], strict=True):
        assert np.array_equal(a, b)
    assert (ln.packed is not None) == compiled
    for a in arrays:
        assert not a.flags.writeable
