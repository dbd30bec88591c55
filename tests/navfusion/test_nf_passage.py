"""Centring the planner's aim in a tight passage (navfusion/controllers/passage.py,
docs/planner.md "Centring in a tight passage"): the free interval across the robot's line is
read from the echo points grown by their slack, and only a tight one moves the aim."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from navfusion.controllers.passage import Lane, centred_aim, lane

SLACK = 0.07


def _gap(lower: float, upper: float, x0: float = 1.0, x1: float = 1.6) -> np.ndarray:
    """Echo points of a wall at y = ``upper`` and a box face at y = ``lower`` (m), from x0 to
    x1 (m), every 3 cm."""
    xs = np.arange(x0, x1, 0.03)
    return np.concatenate([np.column_stack([xs, np.full_like(xs, upper)]),
                           np.column_stack([xs, np.full_like(xs, lower)])])


def _lane(xy: np.ndarray, aim=(3.0, 0.0), reach=2.0, width=1.0) -> Lane | None:
    return lane(xy, np.full(len(xy), SLACK), 0.0, 0.0, aim, reach, width)


def test_the_lane_is_the_interval_between_the_grown_points_on_either_side():
    ln = _lane(_gap(-0.3, 0.59))
    assert ln is not None
    assert ln.left == pytest.approx(0.59 - SLACK)
    assert ln.right == pytest.approx(-0.3 + SLACK)
    assert ln.width == pytest.approx(0.89 - 2 * SLACK)
    assert ln.middle == pytest.approx(0.145)
    assert 1.0 <= ln.along <= 1.6


def test_points_behind_beyond_reach_or_far_aside_make_no_lane():
    assert _lane(_gap(-0.3, 0.59, -1.0, -0.2)) is None  # behind the robot
    assert _lane(_gap(-0.3, 0.59, 2.5, 3.0), reach=2.0) is None  # beyond the reach
    assert _lane(_gap(-1.3, 1.3), width=1.0) is None  # both sides farther than the width
    wall_only = _gap(-0.3, 0.59)[_gap(-0.3, 0.59)[:, 1] > 0]
    assert _lane(wall_only) is None  # one side only: nothing to centre between


def test_a_tight_lane_moves_the_aim_onto_its_middle_line():
    ln = _lane(_gap(-0.3, 0.59))
    aim = centred_aim(ln, 0.0, 0.0, (3.0, 0.0), width_m=1.0, min_width_m=0.425, min_ahead_m=0.8,
                      max_shift_m=0.3)
    assert aim is not None
    # on the middle line, at the passage's distance ahead (beyond the 0.8 m minimum)
    assert aim[1] == pytest.approx(ln.middle)
    assert aim[0] == pytest.approx(ln.along)
    # rotated: the same in the line's own frame
    th = math.radians(35.0)
    rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    pts = _gap(-0.3, 0.59) @ rot.T + (2.0, -1.0)
    aim3 = tuple(np.array([3.0, 0.0]) @ rot.T + (2.0, -1.0))
    ln2 = lane(pts, np.full(len(pts), SLACK), 2.0, -1.0, aim3, 2.0, 1.0)
    got = centred_aim(ln2, 2.0, -1.0, aim3, width_m=1.0, min_width_m=0.425, min_ahead_m=0.8,
                      max_shift_m=0.3)
    assert got is not None
    back = (np.array(got) - (2.0, -1.0)) @ rot  # into the line's frame again
    assert back[1] == pytest.approx(ln.middle)
    assert 1.0 <= back[0] <= 1.6


def test_in_the_passage_the_aim_stays_ahead_on_the_middle_line():
    ln = _lane(_gap(-0.3, 0.59, 0.0, 0.3))
    aim = centred_aim(ln, 0.0, 0.0, (3.0, 0.0), width_m=1.0, min_width_m=0.425, min_ahead_m=0.8,
                      max_shift_m=0.3)
    assert aim == pytest.approx((0.8, ln.middle))


def test_a_wide_lane_or_a_shift_too_large_keeps_the_aim():
    wide = _lane(_gap(-0.5, 0.6), width=1.2)  # 1.1 m, 0.96 m between the grown points
    assert wide is not None
    assert centred_aim(wide, 0.0, 0.0, (3.0, 0.0), width_m=0.9, min_width_m=0.425, min_ahead_m=0.8,
                       max_shift_m=0.3) is None
    assert centred_aim(wide, 0.0, 0.0, (3.0, 0.0), width_m=1.0, min_width_m=0.425, min_ahead_m=0.8,
                       max_shift_m=0.3) is not None
    off = _lane(_gap(0.1, 0.95))  # middle 0.525 m to the left: not the plan's passage
    assert centred_aim(off, 0.0, 0.0, (3.0, 0.0), width_m=1.0, min_width_m=0.425, min_ahead_m=0.8,
                       max_shift_m=0.3) is None
    assert centred_aim(None, 0.0, 0.0, (3.0, 0.0), width_m=1.0, min_width_m=0.425,
                       min_ahead_m=0.8, max_shift_m=0.3) is None


def test_an_interval_narrower_than_the_body_or_beside_the_line_is_no_passage():
    kw = {"width_m": 1.0, "min_width_m": 0.425, "min_ahead_m": 0.8, "max_shift_m": 0.3}
    # an obstacle ahead on the line: its points either side of the line, "width" below 0
    ahead = np.array([[1.5, y] for y in np.arange(-0.2, 0.21, 0.03)])
    ln = _lane(ahead)
    assert ln is not None
    assert ln.width < 0.0
    assert centred_aim(ln, 0.0, 0.0, (3.0, 0.0), **kw) is None
    # 0.5 m between the points, 0.36 m once grown: the body cannot pass, nothing to centre on
    narrow = _lane(_gap(-0.25, 0.25))
    assert narrow is not None
    assert narrow.width < 0.425
    assert centred_aim(narrow, 0.0, 0.0, (3.0, 0.0), **kw) is None
    # the line runs outside the interval, through the grown points of one side
    beside = _lane(_gap(-0.7, 0.05))
    assert beside is not None
    assert beside.left < 0.0
    assert 0.425 <= beside.width < 1.0
    assert centred_aim(beside, 0.0, 0.0, (3.0, 0.0), **{**kw, "max_shift_m": 1.0}) is None


BOX_BESIDE_WALL = """world: box-beside-wall
walls:
  - [[-1.0, -1.157], [14.496, -1.157]]
  - [[14.496, -1.157], [14.496, 1.157]]
  - [[14.496, 1.157], [-1.0, 1.157]]
  - [[-1.0, 1.157], [-1.0, -1.157]]
boxes:
  - {center: [9.699, -0.075], size: [0.496, 0.496], heading_deg: 30.323}
"""
"""corridor-015 of world seed 1: a 2.31 m corridor, a box turned 30 deg whose top corner
leaves 0.89 m to the wall (the 0.74 m below it is narrower than the filter admits)."""


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_the_default_navigator_takes_the_gap_between_a_box_and_a_wall(tmp_path, seed):
    # without the centring both seeds were held at the gap, 0.11 m off its middle toward the
    # box, until the 120 s timeout (docs/results.md)
    from navfusion.mission_loader import load_mission
    from navfusion.sim import simulate

    (tmp_path / "w.world.yaml").write_text(BOX_BESIDE_WALL)
    mission = tmp_path / "m.yaml"
    mission.write_text(
        "mission: box-beside-wall\nrobot: {port: mock, baud: 9600, model: p2dx}\n"
        "world: w.world.yaml\nstart: {x: 0.0, y: 0.0, heading_deg: -10.116}\n"
        "goal: {x: 13.496, y: 0.0, tolerance: 0.3}\nlimits: {timeout_s: 120}\n"
        "fusion: {preset: default, method: dif, controllers: {goal: {}, avoid: {}, "
        f"corridor: {{}}, planner: {{}}}}}}\nseed: {seed}\n")
    log = tmp_path / "m.jsonl"
    r = simulate(load_mission(mission, log=str(log)))
    assert r.outcome == "goal_reached", r.summary
    assert r.summary["collisions"] == 0
    # the centring acted: some cycle's planner moved its carrot onto a passage's middle
    cycles = [json.loads(line) for line in log.read_text().splitlines()]
    assert any((c.get("controllers", {}).get("planner", {}).get("detail") or {}).get("centred")
               for c in cycles if c["type"] == "cycle")


def _planner(loop):
    return next(c for c in loop._ctrls if c.name == "planner")


def test_the_planner_reads_the_filters_own_echo_memories():
    from dataclasses import replace

    from navfusion.loop import build_loop
    from navfusion.presets import preset
    from p2dx.params import model_params

    spec, params = preset("default"), model_params("p2dx")
    loop = build_loop(spec, params, (5.0, 0.0), 0.3)
    assert _planner(loop).echoes is loop.safety.memory
    assert _planner(loop).extra_echoes is loop.safety.extra_memories
    loop.reset()  # the planner's reset empties the filter's memories, never replaces them
    assert _planner(loop).extra_echoes is loop.safety.extra_memories
    # no filter: a memory of its own, fed the same way
    off = build_loop(replace(spec, limits=replace(spec.limits, safety=False)), params,
                     (5.0, 0.0), 0.3)
    assert off.safety is None
    assert _planner(off).echoes.config == loop.safety.memory.config


@pytest.mark.parametrize("case", ["box-beside-wall", "kerb-with-can-board"])
def test_sharing_the_filters_memories_changes_no_command(case, tmp_path, monkeypatch):
    # the planner folds each SIP before the filter does (the CAN board's groups too); a
    # memory of its own, fed the same readings, gives the same points: the runs are the same
    # cycle for cycle
    import dataclasses
    from pathlib import Path

    from navfusion import loop as loop_mod
    from navfusion.mission_loader import load_mission
    from navfusion.sim import simulate

    if case == "box-beside-wall":
        (tmp_path / "w.world.yaml").write_text(BOX_BESIDE_WALL)
        mission = tmp_path / "m.yaml"
        mission.write_text(
            "mission: box-beside-wall\nrobot: {port: mock, baud: 9600, model: p2dx}\n"
            "world: w.world.yaml\nstart: {x: 8.0, y: 0.0, heading_deg: -10.116}\n"
            "goal: {x: 13.496, y: 0.0, tolerance: 0.3}\nlimits: {timeout_s: 12}\n"
            "fusion: {preset: default, method: dif}\nseed: 0\n")
    else:
        mission = Path(__file__).resolve().parents[1] / "data" / "can" / "kerb_can.yaml"

    def commands(name: str) -> list:
        log = tmp_path / f"{name}.jsonl"
        m = load_mission(mission, log=str(log))
        m = dataclasses.replace(m, limits=dataclasses.replace(m.limits, timeout_s=12.0))
        simulate(m)
        cycles = [json.loads(line) for line in log.read_text().splitlines()]
        return [(c["cmd"], (c["controllers"]["planner"].get("detail") or {}).get("lane"),
                 c["safety"]["echoes"], (c["safety"]["binding"] or {}).get("group"))
                for c in cycles if c["type"] == "cycle"]

    shared = commands("shared")
    ctx = loop_mod.BuildContext
    monkeypatch.setattr(loop_mod, "BuildContext", lambda *a: ctx(*a[:4]))
    own = commands("own")
    assert len(shared) > 50
    if case == "box-beside-wall":
        assert any(c[1] is not None for c in shared)  # a passage was in view
    else:
        assert any(c[3] == "can" for c in shared)  # the board's points bound the filter
    assert shared == own
