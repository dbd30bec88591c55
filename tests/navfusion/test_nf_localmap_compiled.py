"""The compiled map update (navfusion/localmap_compiled.py) gives the numpy path's grid bit for
bit: a robot wandering among echoes of every kind (near, far, beyond the use range, no echo,
blanked), the window following it, every cycle's grid and answer compared."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navfusion.localmap import LocalMap, MapConfig
from p2dx.params import model_params

pytest.importorskip("numba")

MOUNTS = model_params("p2dx").sonar_poses


def _cycles(seed: int, n: int):
    rng = np.random.default_rng(seed)
    x = y = 0.0
    th = float(rng.uniform(-math.pi, math.pi))
    for _ in range(n):
        x += 0.08 * math.cos(th)
        y += 0.08 * math.sin(th)
        th += float(rng.normal(0.0, 0.2))
        batch = []
        for k in rng.choice(len(MOUNTS), size=int(rng.integers(0, 9)), replace=False):
            kind = rng.random()
            if kind < 0.15:
                r = 5.0  # no echo
            elif kind < 0.2:
                r = float(rng.uniform(0.0, 0.1))  # blanked
            elif kind < 0.3:
                r = float(rng.uniform(3.0, 4.99))  # beyond the use range
            else:
                r = float(rng.uniform(0.1, 3.0))
            pose = (x + float(rng.normal(0, 0.01)), y, th - float(rng.normal(0, 0.02)))
            batch.append((pose, MOUNTS[int(k)], r))
        yield (x, y), batch


@pytest.mark.parametrize("seed", range(4))
def test_every_cycle_gives_the_same_grid(seed):
    slow, fast = LocalMap(compiled=False), LocalMap(compiled=True)
    assert fast.compiled
    assert not slow.compiled
    changed = 0
    for (x, y), batch in _cycles(seed, 300):
        slow.follow(x, y)
        fast.follow(x, y)
        a, b = slow.add_readings(batch), fast.add_readings(batch)
        assert a == b
        changed += a
        assert slow.version == fast.version
        assert np.array_equal(slow.logodds, fast.logodds)
        assert (slow.x0, slow.y0) == (fast.x0, fast.y0)
    assert changed > 200
    assert (fast.logodds > 0.3).any()
    assert (fast.logodds < -1.0).any()


def test_a_small_window_and_other_constants_give_the_same_grid():
    cfg = MapConfig(cell_m=0.07, size=40, cone_half_angle_rad=math.radians(12.0), band_m=0.13,
                    l_occ=1.3, l_free=-0.25, edge_weight=0.45, arc_ref_m=0.3, l_clamp=2.5)
    slow, fast = LocalMap(cfg, compiled=False), LocalMap(cfg, compiled=True)
    for (x, y), batch in _cycles(9, 200):
        slow.follow(x, y)
        fast.follow(x, y)
        assert slow.add_readings(batch) == fast.add_readings(batch)
        assert np.array_equal(slow.logodds, fast.logodds)


def test_the_switch_picks_the_kernel(monkeypatch):
    monkeypatch.setenv("NAVFUSION_KERNELS", "numba")
    assert LocalMap().compiled
    monkeypatch.setenv("NAVFUSION_KERNELS", "numpy")
    assert not LocalMap().compiled
    assert LocalMap(compiled=True).compiled


def test_the_kernels_cos_and_sin_are_cpythons_bit_for_bit():
    """The cone geometry runs in the kernel: its boxes and float32 parameters are the numpy
    path's only if numba's math.cos and math.sin give CPython's bits, on every angle a
    reading makes (heading + mount + a share of the half angle) and far beyond."""
    from navfusion.localmap_compiled import trig

    rng = np.random.default_rng(5)
    half = MapConfig().cone_half_angle_rad
    angles = [*rng.uniform(-8.0 * math.pi, 8.0 * math.pi, 20000),
              *rng.uniform(-1e-3, 1e-3, 2000), 0.0, -0.0, math.pi, -math.pi, 1e6, 1e300]
    for th in rng.uniform(-math.pi, math.pi, 500):
        for m in MOUNTS:
            for k in (-1.0, -0.5, 0.0, 0.5, 1.0):
                angles.append(th + m.heading_rad + k * half)
    for a in angles:
        c, s = trig(float(a))
        assert (c, s) == (math.cos(a), math.sin(a)), a
        assert math.copysign(1.0, s) == math.copysign(1.0, math.sin(a))


def test_readings_of_real_runs_give_the_same_grid(monkeypatch, tmp_path):
    """Door and corridor worlds, the default preset: each cycle's readings folded both ways
    into copies of the planner's map (the run itself follows the compiled map)."""
    from navfusion.sweep import expand
    from navfusion.sweep.worker import execute

    fast = LocalMap.add_readings
    calls = {"n": 0, "changed": 0}

    def add_readings(self, readings):
        slow = LocalMap(self.config, compiled=False)
        slow.logodds[:] = self.logodds
        slow.x0, slow.y0 = self.x0, self.y0
        want = fast(slow, readings)
        got = fast(self, readings)
        assert got == want
        assert np.array_equal(self.logodds.view(np.uint32), slow.logodds.view(np.uint32))
        calls["n"] += 1
        calls["changed"] += got
        return got

    monkeypatch.setattr(LocalMap, "add_readings", add_readings)
    specs = expand(["door", "corridor"], methods=["dif"], seeds=1, worlds_dir=tmp_path,
                   count=1)
    for spec in specs:
        row = execute(spec)["row"]
        assert row["outcome"] != "error", row.get("error")
    assert calls["changed"] > 200


def test_cones_at_every_heading_give_the_same_grid():
    """The kernel scans a cone's rows only between its edges (plus a cell): cones whose
    edges lie exactly on, or a hair off, the grid's axes and diagonals, from sensors
    anywhere in a cell, mark the same cells as the numpy path's full box."""
    rng = np.random.default_rng(11)
    half = MapConfig().cone_half_angle_rad
    ahead = MOUNTS[3]
    special = [k * math.pi / 4 + s * half + e for k in range(8) for s in (-1, 0, 1)
               for e in (0.0, 1e-9, -1e-9, 1e-4)]
    headings = [*special, *rng.uniform(-math.pi, math.pi, 200)]
    for th in headings:
        slow, fast = LocalMap(compiled=False), LocalMap(compiled=True)
        pose = (float(rng.uniform(-0.1, 0.1)), float(rng.uniform(-0.1, 0.1)),
                th - ahead.heading_rad)
        batch = [(pose, ahead, float(rng.choice([0.5, 1.7, 2.95, 5.0])))]
        assert slow.add_readings(batch) == fast.add_readings(batch)
        assert np.array_equal(slow.logodds.view(np.uint32), fast.logodds.view(np.uint32)), th


@pytest.mark.parametrize("seed", range(3))
def test_a_grid_of_any_values_within_the_clamp_gets_the_same_update(seed):
    """The kernel writes back only the cells a cone updated; on a grid holding any values the
    map can hold (within the clamp, some exactly at it, zeros) both paths leave every other
    cell as it was and give the same grid."""
    rng = np.random.default_rng(seed)
    slow, fast = LocalMap(compiled=False), LocalMap(compiled=True)
    grid = rng.uniform(-4.0, 4.0, slow.logodds.shape).astype(np.float32)
    grid[rng.random(grid.shape) < 0.2] = 0.0
    grid[rng.random(grid.shape) < 0.05] = 4.0
    grid[rng.random(grid.shape) < 0.05] = -4.0
    changed = 0
    for _pos, batch in _cycles(seed + 10, 60):
        slow.logodds[:] = grid
        fast.logodds[:] = grid
        a = slow.add_readings(batch)
        assert fast.add_readings(batch) == a
        assert np.array_equal(slow.logodds, fast.logodds)
        changed += int(not np.array_equal(slow.logodds, grid))
        grid = slow.logodds.copy()
    assert changed > 30
