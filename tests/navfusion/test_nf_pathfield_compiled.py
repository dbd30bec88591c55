"""The compiled path-field kernels (navfusion/pathfield_compiled.py) give the numpy path's
fields bit for bit: the sweep constants, every round of sweeps (converged or cut short), the
disc dilations and the block pooling, on random grids and on the planner's own shapes."""

from __future__ import annotations

import numpy as np
import pytest

from navfusion import pathfield as pf

pytest.importorskip("numba")


def _problem(seed: int, shape: tuple[int, int] | None = None):
    rng = np.random.default_rng(seed)
    if shape is None:
        shape = (int(rng.integers(3, 70)), int(rng.integers(3, 70)))
    blocked = rng.random(shape) < rng.uniform(0.0, 0.4)
    cost = 0.2 * (1.0 + 40.0 * rng.random(shape) ** 4)  # m per cell, a few dear cells
    if seed % 3 == 0:  # the planner's costs come from float32 log-odds
        cost = cost.astype(np.float32)
    if seed % 2:
        d0 = pf.seeds(shape, 0.2, 0.0, 0.0, (50.0, -3.0), blocked)  # goal beyond the window
    else:
        d0 = np.full(shape, np.inf)
        i, j = int(rng.integers(shape[0])), int(rng.integers(shape[1]))
        d0[i, j] = 0.0
        blocked[i, j] = False
    return cost, blocked, d0


@pytest.mark.parametrize("seed", range(12))
def test_the_sweep_constants_are_the_same_numbers(seed):
    cost, blocked, d0 = _problem(seed)
    slow = pf.prepare(cost, blocked, d0, pf.lines(cost.shape, compiled=False))
    fast = pf.prepare(cost, blocked, d0, pf.lines(cost.shape, compiled=True))
    assert fast.packed is not None
    assert slow.packed is None
    assert fast.limit == slow.limit
    for a, b in zip(slow.offsets, fast.offsets, strict=True):
        assert np.array_equal(a, b)
    for a, b in zip(slow.blocked_at, fast.blocked_at, strict=True):
        assert np.array_equal(a, b)


@pytest.mark.parametrize("seed", range(12))
def test_every_round_gives_the_same_field(seed):
    cost, blocked, d0 = _problem(seed, (64, 64) if seed < 4 else None)
    slow_p = pf.prepare(cost, blocked, d0, pf.lines(cost.shape, compiled=False))
    fast_p = pf.prepare(cost, blocked, d0, pf.lines(cost.shape, compiled=True))
    slow, fast = d0.copy(), d0.copy()
    for _ in range(40):  # one round at a time, as the planner runs them
        rs = pf.relax(slow, slow_p, 1)
        rf = pf.relax(fast, fast_p, 1)
        assert rs == rf
        assert np.array_equal(slow, fast)
        if rs[1]:
            break
    else:
        pytest.fail("no convergence in 40 rounds")
    # several rounds in one call stop at the same round
    slow, fast = d0.copy(), d0.copy()
    assert pf.relax(slow, slow_p, 50) == pf.relax(fast, fast_p, 50)
    assert np.array_equal(slow, fast)
    assert np.isfinite(fast).sum() > 1


def test_a_field_that_is_not_contiguous_is_refused():
    cost, blocked, d0 = _problem(3, (20, 20))
    prep = pf.prepare(cost, blocked, d0, pf.lines(cost.shape, compiled=True))
    with pytest.raises(ValueError, match="contiguous"):
        pf.relax(np.asfortranarray(d0), prep, 1)


@pytest.mark.parametrize("radius", [0.0, 0.7, 1.0, 1.5, 3.125, 3.7, 6.0])
def test_dilations_and_pooling_are_the_same(radius):
    rng = np.random.default_rng(int(radius * 10))
    logodds = rng.uniform(-4.0, 4.0, (128, 128)).astype(np.float32)
    logodds[rng.random(logodds.shape) < 0.5] = 0.0
    mask = rng.random((64, 64)) < 0.05
    for a, fn in ((logodds, pf.dilate_max), (mask, pf.dilate)):
        slow, fast = fn(a, radius, compiled=False), fn(a, radius, compiled=True)
        assert fast.dtype == slow.dtype
        assert np.array_equal(fast, slow)
    for k in (1, 2, 3):
        odd = logodds[:127, :125]
        assert np.array_equal(pf.pool_min(odd, k, compiled=True),
                              pf.pool_min(odd, k, compiled=False))
        m = rng.random((31, 26)) < 0.7
        fast = pf.pool_all(m, k, compiled=True)
        assert fast.dtype == bool
        assert np.array_equal(fast, pf.pool_all(m, k, compiled=False))


def test_the_switch_picks_the_kernels(monkeypatch):
    monkeypatch.setenv("NAVFUSION_KERNELS", "numba")
    assert pf.lines((8, 8)).compiled
    monkeypatch.setenv("NAVFUSION_KERNELS", "numpy")
    assert not pf.lines((8, 8)).compiled


def test_costs_of_another_dtype_take_the_numpy_path():
    cost, blocked, d0 = _problem(5, (16, 16))
    icost = np.ceil(cost * 10).astype(np.int64)
    slow = pf.prepare(icost, blocked, d0, pf.lines(cost.shape, compiled=False))
    fast = pf.prepare(icost, blocked, d0, pf.lines(cost.shape, compiled=True))
    assert fast.packed is None
    for a, b in zip(slow.offsets, fast.offsets, strict=True):
        assert np.array_equal(a, b)


@pytest.mark.parametrize("seed", range(8))
def test_a_grid_with_no_closed_cell_takes_the_open_sweep_and_gives_the_same_field(seed):
    """The planner closes no cell: its sweeps skip the closed test (any_closed False); every
    round is still the numpy path's, and the kernel's closed loop gives the same too."""
    from navfusion import pathfield_compiled as nb

    cost, _, d0 = _problem(100 + seed, (64, 64) if seed < 4 else None)
    none = np.zeros(cost.shape, dtype=bool)
    slow_p = pf.prepare(cost, none, d0, pf.lines(cost.shape, compiled=False))
    fast_p = pf.prepare(cost, none, d0, pf.lines(cost.shape, compiled=True))
    assert fast_p.any_closed is False
    some = none.copy()
    some[0, 0] = d0[0, 0] != 0.0
    assert pf.prepare(cost, some, d0, pf.lines(cost.shape, compiled=True)).any_closed is True
    slow, fast, closed_loop = d0.copy(), d0.copy(), d0.copy()
    orders = fast_p.lines.packed[0]
    offs, bc = fast_p.packed
    for _ in range(40):
        rs = pf.relax(slow, slow_p, 1)
        rf = pf.relax(fast, fast_p, 1)
        rc = nb.relax(closed_loop.reshape(-1), orders, offs, bc, fast_p.limit, 1, pf.TOL_M,
                      True)
        assert rs == rf == (int(rc[0]), bool(rc[1]))
        assert np.array_equal(slow.view(np.uint64), fast.view(np.uint64))
        assert np.array_equal(fast.view(np.uint64), closed_loop.view(np.uint64))
        if rs[1]:
            break
    else:
        pytest.fail("no convergence")
    assert np.isfinite(fast).all()


@pytest.mark.parametrize("seed", range(6))
def test_the_sweep_constants_of_a_grid_with_no_closed_cell_are_the_same_numbers(seed):
    cost, _, d0 = _problem(200 + seed, (64, 64) if seed % 2 else None)
    if seed % 3 == 0:
        cost = cost.astype(np.float32)
    none = np.zeros(cost.shape, dtype=bool)
    slow = pf.prepare(cost, none, d0, pf.lines(cost.shape, compiled=False))
    fast = pf.prepare(cost, none, d0, pf.lines(cost.shape, compiled=True))
    assert fast.limit == slow.limit
    for a, b in zip(slow.offsets, fast.offsets, strict=True):
        assert np.array_equal(a.view(np.uint64), b.view(np.uint64))
    for a, b in zip(slow.blocked_at, fast.blocked_at, strict=True):
        assert np.array_equal(a, b)
        assert b.size == 0


@pytest.mark.parametrize("seed", range(8))
def test_the_initial_fields_top_is_the_numpy_one(seed):
    """``prepare``'s largest finite value of the initial field, by the kernel's loop: the
    numpy path's (0.0 when nothing is finite; inf, -inf and NaN left out)."""
    rng = np.random.default_rng(300 + seed)
    a = rng.uniform(-5.0, 50.0, int(rng.integers(1, 300)))
    a[rng.random(a.size) < 0.5] = np.inf
    a[rng.random(a.size) < 0.1] = -np.inf
    a[rng.random(a.size) < 0.1] = np.nan
    if seed == 0:
        a[:] = np.inf
    fin = a[np.isfinite(a)]
    want = float(fin.max()) if fin.size else 0.0
    from navfusion import pathfield_compiled as nb

    assert float(nb.finite_max(a)) == want
