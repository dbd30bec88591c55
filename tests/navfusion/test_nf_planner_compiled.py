"""The compiled carrot and sight line (navfusion/planner_compiled.py) give the planner's own
points and costs bit for bit: on random fields (float32 and float64 costs, goals inside and
beyond the window, closed cells, robots on unreached cells and off the grid) and on every
carrot of real runs of the default preset."""

from __future__ import annotations

import numpy as np
import pytest

from navfusion import pathfield as pf
from navfusion.controllers import planner as pl

pytest.importorskip("numba")

from navfusion import planner_compiled as pc  # noqa: E402

CELL = 0.2


def _plan(seed: int) -> pl.Plan:
    rng = np.random.default_rng(seed)
    n = 64 if seed % 2 else int(rng.integers(8, 40))
    shape = (n, n)
    x0, y0 = rng.uniform(-8.0, 8.0, 2)
    ev = rng.uniform(-2.0, 4.0, shape).astype(np.float32)
    ev[rng.random(shape) < 0.6] = 0.0
    cost = 1.0 + 10.0 * np.clip((ev - 0.5) / 2.0, 0.0, 1.0)  # float32, as the planner's
    cost[ev >= 2.5] += 200.0
    if seed % 3 == 0:
        cost = cost.astype(np.float64)
    closed = rng.random(shape) < (0.0 if seed % 4 == 0 else 0.15)
    goal = (x0 + rng.uniform(-3.0, n * CELL + 3.0), y0 + rng.uniform(-3.0, n * CELL + 3.0))
    d = pf.seeds(shape, CELL, x0, y0, goal, closed)
    closed &= ~(d == 0.0)
    plan = pl.Plan(d, cost, pf.prepare(cost * CELL, closed, d, pf.lines(shape)), CELL, x0, y0)
    plan.step(200 if seed % 5 else 3)  # some fields cut short: unreached cells remain
    return plan


@pytest.mark.parametrize("seed", range(16))
def test_the_carrot_is_the_planners_on_random_fields(seed):
    plan = _plan(seed)
    rng = np.random.default_rng(100 + seed)
    n = plan.d.shape[0]
    found = 0
    for _ in range(300):
        x = plan.x0 + rng.uniform(-0.5, n * CELL + 0.5)
        y = plan.y0 + rng.uniform(-0.5, n * CELL + 0.5)
        la = float(rng.choice([0.4, 1.0, 3.0, rng.uniform(0.3, 6.0)]))
        want = pl.carrot(plan, x, y, la)
        got = pc.carrot(plan, x, y, la)
        assert got == want, (x, y, la)
        found += want is not None
    assert found > 50  # most starts reach a carrot: the comparison is not all None


@pytest.mark.parametrize("seed", range(8))
def test_the_sight_line_cost_is_the_planners(seed):
    plan = _plan(seed)
    rng = np.random.default_rng(200 + seed)
    n = plan.d.shape[0]
    values = set()
    for _ in range(500):
        x0, x1 = plan.x0 + rng.uniform(-1.0, n * CELL + 1.0, 2)
        y0, y1 = plan.y0 + rng.uniform(-1.0, n * CELL + 1.0, 2)
        want = pl.line_cost(plan, x0, y0, x1, y1)
        got = pc.line_cost(plan, x0, y0, x1, y1)
        assert got == want
        assert type(got) is type(want)
        values.add(want)
    assert np.inf in values
    assert len(values) > 3


def test_every_carrot_of_real_runs_is_the_planners(monkeypatch, tmp_path):
    """Door and trap worlds, the default preset: each cycle's carrot and straight-line test
    computed both ways (the run itself follows the compiled answer)."""
    from navfusion.sweep import expand
    from navfusion.sweep.worker import execute

    calls = {"carrot": 0, "line": 0}
    fast_carrot, fast_line_cost = pc.carrot, pc.line_cost

    def carrot(plan, x, y, la):
        got = fast_carrot(plan, x, y, la)
        assert got == pl.carrot(plan, x, y, la)
        calls["carrot"] += 1
        return got

    def line_cost(plan, *seg):
        got = fast_line_cost(plan, *seg)
        assert got == pl.line_cost(plan, *seg)
        calls["line"] += 1
        return got

    monkeypatch.setattr(pc, "carrot", carrot)
    monkeypatch.setattr(pc, "line_cost", line_cost)
    specs = expand(["door", "trap"], methods=["dif"], seeds=1, worlds_dir=tmp_path, count=1)
    for spec in specs:
        row = execute(spec)["row"]
        assert row["outcome"] != "error", row.get("error")
    assert calls["carrot"] > 100
    assert calls["line"] > 100


@pytest.mark.parametrize(("choice", "compiled"), [("numpy", False), ("numba", True)])
def test_the_one_switch_picks_the_carrot(monkeypatch, choice, compiled):
    from tests.navfusion.test_nf_planner import _planner

    monkeypatch.setenv("NAVFUSION_KERNELS", choice)
    p = _planner()
    assert p.lines.compiled is compiled
    assert p._carrot is (pc.carrot if compiled else pl.carrot)
    assert p._line_cost is (pc.line_cost if compiled else pl.line_cost)


def _gained(**gains) -> pl.PlannerController:
    from navfusion.spec import ControllerSpec, LawSpec
    from p2dx.params import model_params
    from tests.navfusion.nf_helpers import P2DX_RING

    return pl.PlannerController(ControllerSpec("planner", LawSpec("plan", {}), gains=gains),
                                P2DX_RING, model_params("p2dx"), (6.0, 0.0), 0.3)


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.dtype == b.dtype == np.float32 and np.array_equal(a.view(np.uint32),
                                                               b.view(np.uint32))


GAIN_SETS = [
    {},  # the defaults: the sweep's
    {"occ_threshold": 0.3, "hard_threshold": 1.7, "clearance": 0.23, "soft_m": 0.9,
     "soft_cost": 7.3, "occ_cost": 13.1, "wall_cost": 77.7},  # constants float32 rounds
    {"soft_m": 0.0},  # no soft rings
    {"soft_cost": 0.0, "clearance": -0.2},
    {"soft_m": 2.0, "clearance": 0.5, "occ_threshold": 0.0, "hard_threshold": 4.0},
]


@pytest.mark.parametrize("gains", GAIN_SETS)
@pytest.mark.parametrize("seed", range(6))
def test_the_compiled_cost_grid_is_the_numpy_one_on_random_maps(gains, seed):
    p = _gained(**gains)
    assert p.lines.compiled
    rng = np.random.default_rng(seed)
    logodds = rng.uniform(-4.0, 4.0, p.map.logodds.shape).astype(np.float32)
    logodds[rng.random(logodds.shape) < rng.uniform(0.3, 0.99)] = 0.0
    lo = np.float32(p.g["occ_threshold"])
    logodds[rng.random(logodds.shape) < 0.01] = lo  # exactly at the threshold
    wall = 2 * int(rng.integers(32, 63))
    logodds[:, wall:wall + 2] = 4.0  # a wall across the window, a coarse cell thick
    logodds[:48, :48] = -1.0  # seen free: cost 1 there
    logodds[0, :3] = 3.9  # at the corner: the discs clipped by the border
    p.map.logodds[:] = logodds
    want, got = p._cost_numpy(), p._cost()
    assert _same_bits(got, want)
    assert (want > 1.0).any()
    assert (want == 1.0).any()


def test_every_cost_grid_of_real_runs_is_the_numpy_one(monkeypatch, tmp_path):
    """Door and trap worlds, the default preset: each plan's cost grid computed both ways
    (the run itself plans on the compiled one)."""
    from navfusion.sweep import expand
    from navfusion.sweep.worker import execute

    fast = pl.PlannerController._cost
    grids = []

    def cost(self):
        got = fast(self)
        assert _same_bits(got, self._cost_numpy())
        grids.append(float(got.max()))
        return got

    monkeypatch.setattr(pl.PlannerController, "_cost", cost)
    specs = expand(["door", "trap"], methods=["dif"], seeds=1, worlds_dir=tmp_path, count=1)
    for spec in specs:
        row = execute(spec)["row"]
        assert row["outcome"] != "error", row.get("error")
    assert len(grids) > 50
    assert max(grids) > 200.0  # walls were planned round


def test_thresholds_out_of_order_take_the_numpy_path():
    p = _gained(occ_threshold=2.0, hard_threshold=1.0)
    p.map.logodds[40:50, 60] = 3.0
    assert _same_bits(p._cost(), p._cost_numpy())


@pytest.mark.parametrize("seed", range(10))
def test_the_compiled_lane_is_the_passage_modules(seed):
    """Random echo clouds round random lines (ties included: points repeated, slack 0):
    the same interval, or None, as navfusion.controllers.passage.lane."""
    from navfusion.controllers.passage import lane

    rng = np.random.default_rng(300 + seed)
    kinds = set()
    for _ in range(400):
        n = int(rng.integers(0, 60))
        xy = rng.uniform(-2.0, 2.0, (n, 2))
        if n > 4:
            xy[n // 2:n // 2 + 2] = xy[1]  # the same point thrice: the first one wins
        slack = rng.choice([0.0, 0.05, 0.11], n) * rng.random(n)
        x, y = rng.uniform(-0.5, 0.5, 2)
        aim = (x, y) if rng.random() < 0.05 else tuple(rng.uniform(-3.0, 3.0, 2))
        reach, width = float(rng.uniform(0.2, 2.0)), float(rng.uniform(0.2, 1.5))
        want = lane(xy, slack, x, y, aim, reach, width)
        got = pc.lane(xy, slack, x, y, aim, reach, width)
        assert got == want
        assert got is None or all(type(v) is float for v in got)
        kinds.add(want is None)
    assert kinds == {True, False}


def test_every_lane_of_real_runs_is_the_passage_modules(monkeypatch, tmp_path):
    """Door worlds, the default preset (the centring is on): each cycle's lane both ways."""
    from navfusion.controllers.passage import lane
    from navfusion.sweep import expand
    from navfusion.sweep.worker import execute

    fast = pc.lane
    found = []

    def both(*args):
        got = fast(*args)
        assert got == lane(*args)
        found.append(got is not None)
        return got

    monkeypatch.setattr(pc, "lane", both)
    specs = expand(["door", "corridor"], methods=["dif"], seeds=1, worlds_dir=tmp_path, count=1)
    for spec in specs:
        row = execute(spec)["row"]
        assert row["outcome"] != "error", row.get("error")
    assert sum(found) > 50


@pytest.mark.parametrize("seed", [1, 3, 6])
def test_a_cell_value_read_from_the_array_is_the_one_read_from_the_lists(seed):
    """Plan.value reads the array until the (numpy) trace has made the nested lists: every
    cell, inside and out, reached or not, gives the same Python float either way."""
    plan = _plan(seed)
    n0, n1 = plan.d.shape
    cells = [(i, j) for i in range(-2, n0 + 2) for j in range(-2, n1 + 2)]
    before = [plan.value(i, j) for i, j in cells]
    assert plan._rows is None  # no list made by reading
    plan.rows()
    after = [plan.value(i, j) for i, j in cells]
    assert before == after
    assert all(type(v) is float for v in before)
    assert np.isinf(before).any()
    assert np.isfinite(before).any()


def test_a_sample_count_too_close_to_call_is_counted_by_cpythons_hypot(monkeypatch):
    """Robots at cell centres, their traces along rows and columns: the sight lines' lengths
    are whole multiples of the half cell, where numba's hypot and CPython's may round to
    either side of the count. Those are handed to Python, and the carrot is the planner's."""
    handed = []
    counted = pc._counted

    def spy(plan, x, y, cells, counts, n):
        handed.append(int((counts[:n] < 0).sum()))
        counted(plan, x, y, cells, counts, n)

    monkeypatch.setattr(pc, "_counted", spy)
    shape = (64, 64)
    cost = np.ones(shape, dtype=np.float32)
    x0 = y0 = 0.0
    for goal in [(12.7, 6.5), (6.5, 12.7), (0.3, 6.5), (6.5, 0.3)]:
        closed = np.zeros(shape, dtype=bool)
        d = pf.seeds(shape, CELL, x0, y0, goal, closed)
        plan = pl.Plan(d, cost, pf.prepare(cost * CELL, closed, d, pf.lines(shape)), CELL,
                       x0, y0)
        plan.step(200)
        for i in range(20, 44, 3):
            x, y = plan.centre(i, 32)
            for la in (1.0, 2.2, 3.0):
                assert pc.carrot(plan, x, y, la) == pl.carrot(plan, x, y, la)
    assert sum(handed) > 0  # the fallback ran, and gave the planner's carrots
