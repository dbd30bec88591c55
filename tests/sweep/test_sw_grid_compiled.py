"""The compiled world check (navfusion/worldgen/grid_compiled.py) makes the Python one's
every choice: A* gives the same cells on random grids full of ties (open ones, mazes, with and
without a cost factor), the clearance grid the same numbers, the line-of-sight shortcut the
same corners, and every family's generated files are the same bytes with and without numba."""

from __future__ import annotations

import numpy as np
import pytest

from navfusion.worldgen import FAMILIES, generate, grid

pytest.importorskip("numba")

from navfusion.worldgen.grid_compiled import (  # noqa: E402
    astar_compiled,
    clearance_grid,
    hypot_table,
    shortcut_compiled,
)


@pytest.mark.parametrize("seed", range(4))
def test_the_same_cells_on_random_grids(seed):
    rng = np.random.default_rng(seed)
    found = none = 0
    for trial in range(150):
        ny, nx = int(rng.integers(1, 70)), int(rng.integers(1, 70))
        free = rng.random((ny, nx)) >= rng.choice([0.0, 0.1, 0.3, 0.45])  # 0: open, all ties
        s = (int(rng.integers(ny)), int(rng.integers(nx)))
        g = (int(rng.integers(ny)), int(rng.integers(nx)))
        free[s] = free[g] = True
        cost = None if trial % 3 else 1.0 + rng.random((ny, nx)) * rng.uniform(0.0, 3.0)
        want = grid._astar_python(free, s, g, cost)
        got = astar_compiled(free, s, g, grid._STEPS, cost)
        assert got == want
        assert got is None or all(type(i) is int and type(j) is int for i, j in got)
        found += want is not None
        none += want is None
    assert found > 100
    assert none > 5  # walled-off goals too


@pytest.mark.parametrize("seed", range(3))
def test_the_same_clearance_grid_and_shortcuts(seed, monkeypatch):
    monkeypatch.setenv("NAVFUSION_KERNELS", "numpy")  # grid.shortcut: the Python one
    rng = np.random.default_rng(10 + seed)
    corners = 0
    for _ in range(40):
        n = int(rng.integers(0, 15))
        a = rng.uniform(-2.5, 2.5, (n, 2))
        segs = np.concatenate([a, a + rng.normal(0, 1.0, (n, 2))], axis=1)
        m = int(rng.integers(0, 4))
        circs = np.concatenate([rng.uniform(-2.5, 2.5, (m, 2)), rng.uniform(0, 0.6, (m, 1))],
                               axis=1)
        xs = -3.0 + (np.arange(int(rng.integers(1, 120))) + 0.5) * 0.05
        ys = -3.0 + (np.arange(int(rng.integers(1, 120))) + 0.5) * 0.05
        want = grid.clearance_at(*np.meshgrid(xs, ys), segs, circs)
        got = clearance_grid(xs, ys, segs, circs)
        assert np.array_equal(got, want)
        free = want >= 0.25
        cells = np.argwhere(free)
        if len(cells) < 2:
            continue
        s, g = (tuple(int(v) for v in cells[k]) for k in rng.choice(len(cells), 2))
        path = grid._astar_python(free, s, g, None)
        if path is None:
            continue
        assert shortcut_compiled(free, path) == grid.shortcut(free, path)
        corners += len(grid.shortcut(free, path)) - 2
    assert corners > 10  # obstacles forced corners, not only straight lines


def test_the_heuristic_table_is_cpythons_hypot():
    import math

    t = hypot_table((40, 7), (3, 6))
    assert t.shape == (37, 7)
    for a in range(37):
        for b in range(7):
            assert t[a, b] == math.hypot(a, b)
    big = hypot_table((90, 120), (0, 0))  # grows; the smaller slice still right
    assert big[36, 6] == math.hypot(36, 6)
    assert hypot_table((40, 7), (3, 6))[36, 6] == math.hypot(36, 6)


@pytest.mark.slow
def test_every_familys_files_are_the_same_bytes_with_and_without_numba(tmp_path, monkeypatch):
    for choice in ("numpy", "numba"):
        monkeypatch.setenv("NAVFUSION_KERNELS", choice)
        for fam in FAMILIES:
            generate(fam, 3, 0, tmp_path / choice / fam)
    a = sorted(p.relative_to(tmp_path / "numpy") for p in (tmp_path / "numpy").rglob("*.yaml"))
    b = sorted(p.relative_to(tmp_path / "numba") for p in (tmp_path / "numba").rglob("*.yaml"))
    assert a == b
    assert len(a) == 2 * 3 * len(FAMILIES)
    for f in a:
        assert (tmp_path / "numpy" / f).read_bytes() == (tmp_path / "numba" / f).read_bytes()
