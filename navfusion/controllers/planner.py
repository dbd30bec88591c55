"""The planning controller: a path on the local sonar map, proposed as (v, omega)
(docs/planner.md).

Every cycle the readings that are new (their time stamp changed) go into a
:class:`~navfusion.localmap.LocalMap` (log-odds, sonar cone model, robot-centred window in the
odometry frame). Every ``replan_s``
a new plan starts from a snapshot of the map:

* cells with log-odds above ``occ_threshold`` are obstacles; grown by the footprint's
  half-width (the model's ``p2dx.footprint``) plus ``clearance`` they are closed (the centre
  of the robot may not go there); unknown cells are free (optimistic);
* cells within ``soft_m`` of an obstacle cost up to ``soft_cost`` times more per metre, so the
  path keeps clear of walls where there is room (the safety filter, docs/safety.md, then has
  nothing to bend);
* the distance-to-goal field over the window is computed by segmented running minima
  (:mod:`navfusion.pathfield`) on a grid of twice the map's cell, at most
  ``rounds_per_cycle`` rounds of sweeps per cycle (a bounded cost per cycle), and replaces the
  previous field once converged. A goal outside the window is reached through the border,
  each border cell costing its straight-line distance to the goal.

The proposal aims at a carrot: the point ``lookahead`` metres toward the goal when the
straight segment to it crosses no evidence at all, else the farthest point in straight sight
of the field's downhill trace over ``lookahead`` metres; bearing error alpha to it:
omega = k_w alpha (clipped to w_max), v = v_max cos(alpha)^2
(0 when abs(alpha) > 90 deg, so the robot turns in place toward the way out). In a tight
passage the carrot first moves onto the middle of the free interval between the echo points
the safety filter judges by (:mod:`navfusion.controllers.passage`; the controller reads the
filter's :class:`~navfusion.safety.echoes.EchoMemory`, or keeps one fed as the filter's is when
the loop has no filter).

Its covariance law (:data:`PLAN_LAW`, registered here) reads the controller's *need* (m): how
far the plan departs from the straight line to the goal, min(rho, 5 m) (1 - cos beta) with beta
the angle between the carrot's and the goal's bearings (a blocked direct bearing makes it
grow), plus ``stall_gain`` x the time (s) without ``stall_m`` of progress toward the goal
beyond ``stall_s``. Information rises from ``floor`` x 1/sigma^2 when the straight way is
clear to 1/sigma^2 at ``need_full``: the plan takes over where the goal controller alone is
trapped, and stays a quiet voice where the goal controller is right.

The map is logged at a low rate: every ``log_every_s`` (s) the proposal's detail carries
``map`` (:meth:`LocalMap.snapshot`), which ``navfusion plot`` draws (docs/planner.md).

About 570 lines: the gains table (~30 documented parameters) and the law are most of it; the
map, the field, the carrot and the passage geometry already live in modules of their own.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from navfusion import pathfield as pf
from navfusion.controllers.base import SILENT, Proposal
from navfusion.controllers.passage import centred_aim, lane
from navfusion.fields import Param
from navfusion.laws import LAWS, VAR_MIN, make_law
from navfusion.localmap import LocalMap, MapConfig
from navfusion.observations import Observations
from navfusion.registry import BuildContext, ControllerInfo, LawFn, LawInfo
from navfusion.safety.echoes import EchoMemory
from navfusion.sonar import SonarRing
from navfusion.spec import ControllerSpec, resolved
from p2dx.conventions import wrap_angle
from p2dx.footprint import footprint
from p2dx.params import ModelParams, SonarPose
from p2dx.state import RobotState

GAINS: tuple[Param, ...] = (
    Param("v_max", 0.5, "m/s", 0.01, 2.2, "speed along a straight stretch of the plan"),
    Param("k_w", 1.0, "1/s", 0.01, 10.0, "heading gain toward the carrot (rad/s per rad)"),
    Param("w_max", 0.8, "rad/s", 0.05, 5.0, "largest omega it proposes"),
    Param("lookahead", 3.0, "m", 0.2, 6.0, "carrot distance along the plan"),
    Param("clearance", 0.1, "m", -0.2, 0.5,
          "the footprint's half-width plus this is the radius the evidence is grown by"),
    Param("soft_m", 0.6, "m", 0.0, 2.0, "cells this near an obstacle cost more"),
    Param("soft_cost", 4.0, "", 0.0, 50.0, "extra cost per metre next to an obstacle"),
    Param("occ_threshold", 0.5, "", 0.0, 4.0, "log-odds above which a cell is an obstacle"),
    Param("hard_threshold", 2.5, "", 0.1, 4.0,
          "log-odds at which the footprint's cells count as a wall (wall_cost)"),
    Param("occ_cost", 10.0, "", 0.0, 100.0,
          "extra cost per metre through evidence just below hard_threshold"),
    Param("wall_cost", 200.0, "", 0.0, 1000.0,
          "extra cost per metre through evidence at or above hard_threshold"),
    Param("replan_s", 0.5, "s", 0.1, 10.0, "a new plan starts this often"),
    Param("rounds_per_cycle", 1.0, "", 1.0, 50.0, "sweep rounds per cycle (cost bound)"),
    Param("stall_s", 4.0, "s", 0.5, 60.0, "time without progress before the stall term"),
    Param("stall_m", 0.3, "m", 0.01, 5.0, "progress toward the goal that resets the stall"),
    Param("stall_gain", 0.5, "m/s", 0.0, 10.0, "need (m) added per second of stall"),
    Param("log_every_s", 5.0, "s", 0.5, 3600.0, "map snapshot period in the log"),
    Param("centre_width", 1.0, "m", 0.0, 3.0,
          "a passage narrower than this between the echo points (grown by their slack) has "
          "the aim moved onto its middle; 0 = never"),
    Param("centre_reach", 1.5, "m", 0.1, 5.0, "how far ahead a passage is looked for"),
    Param("centre_ahead", 0.8, "m", 0.1, 5.0,
          "the centred aim lies at least this far ahead on the passage's middle line"),
    Param("centre_shift", 0.3, "m", 0.0, 2.0, "largest sideways move of the aim"),
    Param("centre_turn", 1.2, "rad", 0.0, 3.1416,
          "centre only while the carrot lies within this of the heading (a robot still "
          "turning toward its plan is not yet in the passage)"),
)


def _plan_law(p: Mapping[str, float]) -> LawFn:
    iv = 1.0 / max(p["sigma_v"] ** 2, VAR_MIN)
    iw = 1.0 / max(p["sigma_w"] ** 2, VAR_MIN)
    full, floor = p["need_full"], p["floor"]

    def law(d, var_v, var_omega):
        if d is None:
            return 0.0, 0.0
        g = d / full if d < full else 1.0
        if g < floor:
            g = floor
        return g * iv, g * iw

    return law


PLAN_LAW = LAWS.register(LawInfo(
    "plan",
    "The planner's law (docs/planner.md): d = the plan's need (m), its sideways departure "
    "from the straight line to the goal plus the stall term; I = g (1/sigma_v^2, 1/sigma_w^2) with "
    "g = clip(need / need_full, floor, 1).",
    (
        Param("sigma_v", 0.05, "m/s", 1e-4, math.inf, "standard deviation on v at full need"),
        Param("sigma_w", 0.1, "rad/s", 1e-4, math.inf,
              "standard deviation on omega at full need"),
        Param("need_full", 1.0, "m", 0.01, 100.0, "need at which the information is full"),
        Param("floor", 0.1, "", 0.0, 1.0, "share of the full information when the way is clear"),
    ),
    factory=_plan_law,
))


class Plan:
    """One distance-to-goal computation in progress (grid of ``cell`` m, origin x0, y0):
    the field ``d`` (m) and the per-cell cost multiplier ``cost`` it is computed over."""

    def __init__(self, d: np.ndarray, cost: np.ndarray, prep: pf.Prepared, cell: float,
                 x0: float, y0: float) -> None:
        self.d, self.cost, self.prep = d, cost, prep
        self.cell, self.x0, self.y0 = cell, x0, y0
        self.done = False
        self.rounds = 0
        self._rows: list[list[float]] | None = None

    def step(self, rounds: int) -> None:
        """Run up to ``rounds`` rounds of sweeps."""
        n, conv = pf.relax(self.d, self.prep, rounds)
        self.rounds += n
        self.done = conv
        self._rows = None

    def rows(self) -> list[list[float]]:
        """The field (m) as nested Python lists (row, column), made once per field: the trace
        reads a hundred cells a cycle, and a numpy scalar read costs several times a list's."""
        if self._rows is None:
            self._rows = self.d.tolist()
        return self._rows

    def value(self, i: int, j: int) -> float:
        """Field value (m) at cell (i, j); inf outside or unreached. From the nested lists
        once the trace has made them, else straight from the array (the compiled trace
        never makes them, and the few cells read here do not pay for 4 096)."""
        n0, n1 = self.d.shape
        if not (0 <= i < n0 and 0 <= j < n1):
            return math.inf
        return self._rows[i][j] if self._rows is not None else self.d.item(i, j)

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        """(row, column) holding (x, y) (m)."""
        c = self.cell
        return int(math.floor((y - self.y0) / c)), int(math.floor((x - self.x0) / c))

    def centre(self, i: int, j: int) -> tuple[float, float]:
        """Centre (m) of cell (i, j)."""
        return self.x0 + (j + 0.5) * self.cell, self.y0 + (i + 0.5) * self.cell


NEED_RANGE_M = 5.0
"""The need's sideways departure is measured over at most this distance to the goal (m)."""

_NEIGH = tuple((di, dj, math.hypot(di, dj)) for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj)


def carrot(plan: Plan, x: float, y: float, lookahead: float) -> tuple[float, float] | None:
    """The carrot (m): follow the field downhill from (x, y) for up to ``lookahead`` metres,
    then take the farthest point of that trace in straight sight, i.e. whose segment from the
    robot crosses no cell dearer than the trace itself (string pulling: the 8-connected trace
    zigzags at 45 deg, the carrot does not). None if the robot's neighbourhood is unreached.
    Starts from the best cell within one cell of the robot's."""
    rows = plan.rows()
    n0, n1 = plan.d.shape
    inf = math.inf

    def value(a: int, b: int) -> float:
        return rows[a][b] if 0 <= a < n0 and 0 <= b < n1 else inf

    i, j = plan.cell_of(x, y)
    best = value(i, j)
    if not math.isfinite(best):
        for di, dj, _ in _NEIGH:
            v = value(i + di, j + dj)
            if v < best:
                best, i, j = v, i + di, j + dj
        if not math.isfinite(best):
            return None
    trace = [(i, j)]
    travelled = 0.0
    for _ in range(int(math.ceil(lookahead / plan.cell)) + 1):
        cur = value(i, j)
        if cur <= 0.0 or travelled >= lookahead:
            break
        nxt = None
        for di, dj, w in _NEIGH:
            v = value(i + di, j + dj)
            if v < cur:
                cur, nxt = v, (i + di, j + dj, w)
        if nxt is None:
            break
        i, j = nxt[0], nxt[1]
        travelled += nxt[2] * plan.cell
        trace.append((i, j))
    if len(trace) == 1:
        return plan.centre(i, j)
    idx = np.array(trace)
    worst = np.maximum.accumulate(plan.cost[idx[:, 0], idx[:, 1]])
    ends = [plan.centre(*cell) for cell in trace[1:]]
    # every trace point's sight line at once; the farthest in sight wins
    seen = np.nonzero(_line_costs(plan, x, y, ends) <= worst[1:] + 1e-9)[0]
    return ends[int(seen[-1])] if seen.size else ends[0]


_SAMPLES: dict[int, np.ndarray] = {}


def _samples(n: int) -> np.ndarray:
    """``np.linspace(0, 1, n)``, made once per n (read-only)."""
    t = _SAMPLES.get(n)
    if t is None:
        t = _SAMPLES[n] = np.linspace(0.0, 1.0, n)
        t.flags.writeable = False
    return t


def _sample_count(plan: Plan, x0: float, y0: float, x1: float, y1: float) -> int:
    return max(2, int(math.hypot(x1 - x0, y1 - y0) / (0.5 * plan.cell)) + 1)


DIRECT_DESCENT = 0.5
"""The straight carrot toward the goal is taken only where the field falls by at least this
share of the segment's length along it (m per m): a clear stretch of floor inside a pocket
(the way out is behind) is no way to the goal, and taking it there made the robot circle."""


def descends(plan: Plan, x0: float, y0: float, x1: float, y1: float, length: float) -> bool:
    """True if the field falls by at least :data:`DIRECT_DESCENT` x ``length`` (m) from the
    cell of (x0, y0) (the best within one cell if it is unreached) to the cell of (x1, y1)
    (m): the plan agrees with going straight there."""
    i, j = plan.cell_of(x0, y0)
    here = plan.value(i, j)
    if not math.isfinite(here):
        here = min(plan.value(i + di, j + dj) for di, dj, _ in _NEIGH)
    there = plan.value(*plan.cell_of(x1, y1))
    return math.isfinite(here) and there <= here - DIRECT_DESCENT * length


def line_cost(plan: Plan, x0: float, y0: float, x1: float, y1: float) -> float:
    """The largest cost multiplier on the segment (x0, y0)-(x1, y1) (m), sampled every half
    cell; inf if it leaves the grid."""
    t = _samples(_sample_count(plan, x0, y0, x1, y1))
    ii = np.floor((y0 + t * (y1 - y0) - plan.y0) / plan.cell).astype(int)
    jj = np.floor((x0 + t * (x1 - x0) - plan.x0) / plan.cell).astype(int)
    n0, n1 = plan.cost.shape
    if ii.min() < 0 or jj.min() < 0 or ii.max() >= n0 or jj.max() >= n1:
        return math.inf
    return float(plan.cost[ii, jj].max())


def _line_costs(plan: Plan, x0: float, y0: float,
                ends: list[tuple[float, float]]) -> np.ndarray:
    """:func:`line_cost` from (x0, y0) to each of ``ends`` (m), in one batch (the same
    samples and the same arithmetic, so the same values)."""
    ns = [_sample_count(plan, x0, y0, x1, y1) for x1, y1 in ends]
    t = np.concatenate([_samples(n) for n in ns])
    e = np.array(ends)
    ii = np.floor((y0 + t * np.repeat(e[:, 1] - y0, ns) - plan.y0) / plan.cell).astype(int)
    jj = np.floor((x0 + t * np.repeat(e[:, 0] - x0, ns) - plan.x0) / plan.cell).astype(int)
    n0, n1 = plan.cost.shape
    outside = (ii < 0) | (jj < 0) | (ii >= n0) | (jj >= n1)
    starts = np.cumsum([0, *ns[:-1]])
    worst = np.maximum.reduceat(
        plan.cost[np.clip(ii, 0, n0 - 1), np.clip(jj, 0, n1 - 1)], starts)
    worst[np.logical_or.reduceat(outside, starts)] = math.inf
    return worst


class PlannerController:
    """Local map + distance field + path following; ``goal`` is settable (m)."""

    name = "planner"

    def __init__(self, spec: ControllerSpec, ring: SonarRing, params: ModelParams,
                 goal_xy: tuple[float, float], tolerance_m: float,
                 echoes: EchoMemory | None = None,
                 echo_groups: dict[str, EchoMemory] | None = None) -> None:
        g = resolved(GAINS, spec.gains)
        self.g = g
        self.law = make_law(spec.law)
        self.ring = ring
        self.map = LocalMap(MapConfig())
        # the points a tight passage is centred between are those the safety filter judges
        # the motion by: its own memories when the loop has a filter (``echoes``,
        # ``echo_groups``; each SIP is folded once, by whichever comes first: docs/planner.md
        # "Centring in a tight passage"), else memories of that kind fed as the filter would
        self.echoes = (echoes if echoes is not None
                       else EchoMemory(params.sonar_poses, compiled=self.map.compiled))
        self.extra_echoes: dict[str, EchoMemory] = echo_groups if echo_groups is not None else {}
        fp = footprint(params)
        half_width = float(np.max(np.abs(fp.vertices[:, 1])))
        self.body_width = 2.0 * half_width
        cfg = self.map.config
        self.close_cells = (half_width + g["clearance"]) / cfg.cell_m
        self.coarse_cell = 2.0 * cfg.cell_m
        self.soft_cells = g["soft_m"] / self.coarse_cell
        self.lines = pf.lines((cfg.size // 2, cfg.size // 2))
        self._carrot, self._line_cost, self._lane = carrot, line_cost, lane
        if self.lines.compiled:  # the same points, compiled (navfusion/planner_compiled.py)
            from navfusion import planner_compiled as pc

            self._carrot, self._line_cost, self._lane = pc.carrot, pc.line_cost, pc.lane
            self._plan_cost = pc.plan_cost
        self._cost_args = self._compiled_cost_args()
        self.goal = (float(goal_xy[0]), float(goal_xy[1]))
        self.tolerance = float(tolerance_m)
        self.reset()

    def set_goal(self, goal_xy: tuple[float, float], tolerance_m: float) -> None:
        """Plan to ``goal_xy`` (m) and fall silent inside ``tolerance_m`` (m)."""
        self.goal = (float(goal_xy[0]), float(goal_xy[1]))
        self.tolerance = float(tolerance_m)
        self.field = None
        self.pending = None
        self._progress = None

    def reset(self) -> None:
        """Forget the map, the echoes, the plans and the progress record."""
        self.map.reset()
        self.echoes.reset()
        self.extra_echoes.clear()  # (shared with the filter: the same dict, emptied)
        self.field: Plan | None = None
        self.pending: Plan | None = None
        self._plan_t: float | None = None
        self._log_t: float | None = None
        self._progress: tuple[float, float] | None = None  # (best distance m, its time s)
        # per transducer, the time stamp already mapped (None: none, or unstamped, which
        # counts as new every cycle)
        self._seen: list[float | None] = []

    # -- the map and the plan ----------------------------------------------------------------

    def _observe(self, state: RobotState, obs: Observations) -> None:
        """Fold the readings that are new this cycle (their time stamp changed; an unstamped
        reading counts as new every cycle) into the map, at their capture pose."""
        self.map.follow(state.x, state.y)
        here = (state.x, state.y, state.theta)
        sonar = obs.sonar
        if self.g["centre_width"] > 0.0:
            vel = (state.v, state.omega)
            self.echoes.update(state.t, here, vel, state.sonar_range, state.sonar_time)
            # other range-sensor groups (the CAN board) are judged by the filter too, each in
            # a memory of its own: so are they here
            for o in obs.items.values():
                if o is sonar:  # (a sonar observation has no echo group: no failed look-up)
                    continue
                grp = getattr(o, "echoes", None)
                if grp is None:
                    continue
                gm = self.extra_echoes.get(grp.name)
                if gm is None:
                    gm = self.extra_echoes[grp.name] = EchoMemory(grp.mounts, grp.config,
                                                                  self.map.compiled)
                gm.update(state.t, here, vel, grp.ranges, grp.times)
        batch = []
        # other range sensors (the CAN board, docs/can.md) mark the map too: a kerb only they
        # see must not lie on the plan, or the plan leads into what the safety filter refuses
        for name, o in obs.items.items():
            if name == "sonar":
                continue
            fresh = getattr(o, "fresh_ranges", None)
            if fresh is None:
                continue
            for mount, r in fresh():
                batch.append((here, SonarPose(mount.x_m, mount.y_m, mount.heading_rad), r))
        if sonar is None:
            self.map.add_readings(batch)
            return
        mounts = self.ring.mounts
        seen = self._seen
        fresh, times, poses = sonar.fresh, sonar.times, sonar.capture_poses
        n = len(fresh)
        if len(seen) < n:
            seen.extend([None] * (n - len(seen)))
        if len(times) >= n and len(poses) >= n and len(mounts) >= n:  # the usual reading
            for i, (r, ts) in enumerate(zip(fresh, times, strict=False)):  # (times may be longer)
                if r is None or (ts is not None and seen[i] == ts):
                    continue
                seen[i] = ts
                pose = poses[i]
                batch.append((pose if pose is not None else here, mounts[i], r))
            self.map.add_readings(batch)
            return
        for i, r in enumerate(fresh):
            if r is None or i >= len(mounts):
                continue
            ts = times[i] if i < len(times) else None
            if ts is not None and seen[i] == ts:
                continue
            seen[i] = ts
            pose = poses[i] if i < len(poses) else None
            batch.append((pose if pose is not None else here, mounts[i], r))
        self.map.add_readings(batch)

    def _start_plan(self) -> Plan:
        m = self.map
        cost = self._cost()
        closed = np.zeros(cost.shape, dtype=bool)  # the plan closes no cell (costs instead)
        d = pf.seeds(closed.shape, self.coarse_cell, m.x0, m.y0, self.goal, closed)
        prep = pf.prepare(cost * self.coarse_cell, closed, d, self.lines)
        return Plan(d, cost, prep, self.coarse_cell, m.x0, m.y0)

    def _soft_rings(self) -> int:
        """How many rings of soft cost surround an obstacle (0: none)."""
        if self.g["soft_cost"] > 0.0 and self.soft_cells > 0.0:
            return max(1, int(math.ceil(self.soft_cells)))
        return 0

    def _cost(self) -> np.ndarray:
        """The coarse grid's cost multiplier (float32, >= 1) from the map: the evidence the
        footprint would touch, the walls, and the soft rings round obstacles."""
        args = self._cost_args
        if args is not None:  # one compiled pass, the same numbers
            return self._plan_cost(self.map.logodds, *args)
        return self._cost_numpy()

    def _compiled_cost_args(self) -> tuple | None:
        """The compiled cost pass's constants after the log-odds (float32, as numpy rounds
        the gains), made once: they depend on the gains and the footprint only. None: the
        numpy path (no compiled sweeps, or thresholds out of order)."""
        g = self.g
        lo, hi = g["occ_threshold"], g["hard_threshold"]
        if not (self.lines.compiled and lo < hi):
            return None
        k = self._soft_rings()
        f32 = np.float32
        return (f32(lo), f32(hi), f32(hi - lo), f32(g["occ_cost"]), f32(g["wall_cost"]),
                pf.disc_table(self.close_cells), f32(g["soft_cost"] / k) if k else f32(0.0), k)

    def _cost_numpy(self) -> np.ndarray:
        """:meth:`_cost` by numpy calls (the reference the compiled pass is tested against)."""
        m = self.map
        g = self.g
        occ = m.occupied(g["occ_threshold"])
        # the evidence the footprint would touch at each centre, optimistic over a coarse cell
        ev = pf.pool_min(pf.dilate_max(m.logodds, self.close_cells), 2)
        lo, hi = g["occ_threshold"], g["hard_threshold"]
        cost = 1.0 + g["occ_cost"] * np.clip((ev - lo) / (hi - lo), 0.0, 1.0)
        cost[ev >= hi] += g["wall_cost"]
        k = self._soft_rings()
        if k:
            occ_c = ~pf.pool_all(~occ, 2)  # a coarse cell holding any obstacle cell
            for r in range(1, k + 1):
                cost[pf.dilate(occ_c, float(r))] += g["soft_cost"] / k
        return cost

    def _plan(self, t: float, x: float, y: float) -> None:
        g = self.g
        if self.pending is None and (self._plan_t is None or t - self._plan_t >= g["replan_s"]):
            self.pending = self._start_plan()
            self._plan_t = t
            return  # preparing the grids is this cycle's share of the work
        if self.pending is not None:
            self.pending.step(int(g["rounds_per_cycle"]))
            if self.pending.done:
                done, self.pending = self.pending, None
                self.field = done

    def _stall(self, t: float, dist: float) -> float:
        """Seconds without ``stall_m`` of progress beyond ``stall_s`` (0 if progressing)."""
        if self._progress is None or dist < self._progress[0] - self.g["stall_m"]:
            self._progress = (dist, t)
            return 0.0
        return max(0.0, t - self._progress[1] - self.g["stall_s"])

    # -- the proposal ------------------------------------------------------------------------

    def propose(self, state: RobotState, obs: Observations) -> Proposal:
        g = self.g
        self._observe(state, obs)
        x, y = state.x, state.y
        self._plan(state.t, x, y)
        gx, gy = self.goal
        dist = math.hypot(gx - x, gy - y)
        stall = self._stall(state.t, dist)
        detail: dict[str, object] = {}
        if self._log_t is None or state.t - self._log_t >= g["log_every_s"]:
            self._log_t = state.t
            detail["map"] = self.map.snapshot(g["occ_threshold"])
        field = self.field
        if dist <= self.tolerance or field is None:
            return Proposal(0.0, 0.0, 0.0, 0.0, detail or None) if detail else SILENT
        # stalled (the filter or the others hold the robot): follow the field more closely
        la = max(2.0 * self.coarse_cell, g["lookahead"] / (1.0 + stall))
        ahead = min(la, dist)
        direct = (x + (gx - x) * ahead / dist, y + (gy - y) * ahead / dist)
        if (self._line_cost(field, x, y, *direct) <= 1.0
                and descends(field, x, y, *direct, ahead)):
            c: tuple[float, float] | None = direct  # nothing seen, and the plan goes that way
        else:
            c = self._carrot(field, x, y, la)
        if c is None:
            detail["plan"] = "unreached"
            return Proposal(0.0, 0.0, 0.0, 0.0, detail)
        bearing = math.atan2(c[1] - y, c[0] - x)  # the carrot's (rad)
        if g["centre_width"] > 0.0 and abs(wrap_angle(bearing - state.theta)) <= g["centre_turn"]:
            xy, slack, _, _ = self.echoes.points()
            if self.extra_echoes:
                parts = [(xy, slack), *(m.points()[:2] for m in self.extra_echoes.values())]
                xy = np.concatenate([a for a, _ in parts])
                slack = np.concatenate([b for _, b in parts])
            reach = min(g["centre_reach"], max(math.hypot(c[0] - x, c[1] - y),
                                               g["centre_ahead"]))
            ln = self._lane(xy, slack, x, y, c, reach, g["centre_width"])
            centred = centred_aim(ln, x, y, c, width_m=g["centre_width"],
                                  min_width_m=self.body_width, min_ahead_m=g["centre_ahead"],
                                  max_shift_m=g["centre_shift"])
            if ln is not None:
                detail["lane"] = [round(ln.left, 3), round(ln.right, 3), round(ln.along, 3)]
            if centred is not None:
                c = centred
                bearing = math.atan2(c[1] - y, c[0] - x)
                detail["centred"] = True
        alpha = wrap_angle(bearing - state.theta)
        omega = max(-g["w_max"], min(g["w_max"], g["k_w"] * alpha))
        ca = math.cos(alpha)
        v = g["v_max"] * ca * ca if ca > 0.0 else 0.0
        beta = wrap_angle(bearing - math.atan2(gy - y, gx - x))
        need = min(dist, NEED_RANGE_M) * (1.0 - math.cos(beta)) + g["stall_gain"] * stall
        info_v, info_omega = self.law(need, None, None)
        detail["carrot"] = [round(c[0], 3), round(c[1], 3)]
        detail["need"] = round(need, 3)
        detail["alpha"] = round(alpha, 4)
        return Proposal(v, omega, info_v, info_omega, detail)


def _build(spec: ControllerSpec, ctx: BuildContext) -> PlannerController:
    return PlannerController(spec, ctx.ring, ctx.params, ctx.goal_xy, ctx.goal_tolerance_m,
                             ctx.echoes, ctx.echo_groups)


INFO = ControllerInfo(
    "planner",
    "follows a path planned on the local sonar map (distance-to-goal field, footprint-inflated)",
    GAINS,
    default_law="plan",
    allowed_laws=("plan", "constant"),
    default_priority=1,  # the goal's level: in switching the goal (listed first) keeps it
    factory=_build,
)
