"""Closed loop with the in-process mock (issue 5): the real firmware_mock, through the real
p2dx Robot client and the real bytes, on a SimClock (navfusion.sim's set-up), driven by the
fused loop via navfusion.runner.run_loop. The robot reaches goals in the empty world in every
direction (turning in place for a goal behind it, never reversing) and passes obstacles
without touching them: the mock's own collision counter stays 0 and the true footprint keeps
a positive clearance from the world geometry."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

from navfusion.metrics import point_clearance
from navfusion.mission_loader import load_mission
from navfusion.runner import run_loop
from navfusion.sim import SIM_LINK_TIMEOUT_S, SIM_SONAR_NOISE_M, make_mock
from navfusion.telemetry import TelemetryWriter
from p2dx.clock import SimClock
from p2dx.conventions import wrap_angle


@dataclasses.dataclass
class SimRun:
    outcome: str
    summary: dict
    cycles: list[dict]
    collisions: int  # the mock's own counter
    radius: float
    world: object


def _mission(tmp_path: Path, goal: tuple[float, float], world: str = "empty",
             method: str = "dif", timeout_s: float = 60.0, tol: float = 0.2, heading_deg=0.0):
    text = (
        "mission: closed-loop\n"
        "robot: {port: mock, baud: 38400, model: p2dx}\n"
        f"world: {world}\n"
        f"start: {{x: 0, y: 0, heading_deg: {heading_deg}}}\n"
        f"goal: {{x: {goal[0]}, y: {goal[1]}, tolerance: {tol}}}\n"
        f"limits: {{timeout_s: {timeout_s}}}\n"
        f"fusion: {{method: {method}}}\n"
    )
    p = tmp_path / "m.yaml"
    p.write_text(text)
    return load_mission(p)


def _simulate(mission, **mock_kw) -> SimRun:
    """navfusion.sim.simulate, keeping a handle on the mock (its collision counter)."""
    from firmware_mock import SimLink
    from p2dx.robot import Robot

    mock = make_mock(mission, sonar_noise_m=SIM_SONAR_NOISE_M, **mock_kw)
    clock = SimClock(mock.now)
    link = SimLink(mock, clock, baud=mission.robot.baud)
    robot = Robot.connect(link, mission.robot.baud, model=mission.robot.model, clock=clock,
                          link_timeout_s=SIM_LINK_TIMEOUT_S)

    def truth():
        p = mock.true_pose
        return {"true_pose": [p.x, p.y, p.theta], "collisions": mock.counters.collisions,
                "stalled": mock.stalled}

    from navfusion.sim import world_geometry

    writer = TelemetryWriter(None)
    r = run_loop(mission, robot, clock, writer, truth=truth,
                 header_extra={"world_geometry": world_geometry(mock.world)})
    cycles = [rec for rec in writer.records if rec.get("type") == "cycle"]
    return SimRun(r.outcome, r.summary, cycles, mock.counters.collisions,
                  robot.params.robot_radius_m, mock.world)


def _min_clearance(run: SimRun) -> float:
    segs = run.world.segments.tolist()
    circs = run.world.circles.tolist()
    return min(point_clearance(c["true_pose"][0], c["true_pose"][1], segs, circs)
               for c in run.cycles) - run.radius


def _assert_never_reverses(run: SimRun) -> None:
    assert min(c["cmd"][0] for c in run.cycles) >= 0.0
    assert min(c["vel"][0] for c in run.cycles) >= -0.005  # measured (mm/s resolution)


@pytest.mark.parametrize("goal", [(3.0, 0.0), (0.0, 3.0), (2.0, -2.5), (-3.0, 0.0),
                                  (-2.0, -2.0)])
def test_reaches_goals_in_every_direction_in_the_empty_world(tmp_path, goal):
    run = _simulate(_mission(tmp_path, goal))
    assert run.outcome == "goal_reached", run.summary
    assert run.collisions == 0
    tp = run.cycles[-1]["true_pose"]
    assert math.hypot(tp[0] - goal[0], tp[1] - goal[1]) <= 0.2 + 0.02  # true pose, not odometry
    _assert_never_reverses(run)
    rho = math.hypot(*goal)
    assert run.summary["time_to_goal_s"] < rho / 0.5 * 1.5 + 10.0  # cruise 0.5 m/s + turning
    if goal[0] < 0.0:
        # behind the robot: it turns in place (v = 0 while the goal is more than 90 deg off the
        # heading), so it has barely moved when it first faces within 90 deg of the goal
        for c in run.cycles:
            x, y, th = c["true_pose"]
            alpha = wrap_angle(math.atan2(goal[1] - y, goal[0] - x) - th)
            if abs(alpha) < math.pi / 2:
                assert math.hypot(x, y) < 0.05, (x, y)
                break
        else:
            pytest.fail("never turned toward the goal")


def test_start_heading_is_honoured_goal_behind_in_world_frame(tmp_path):
    """Start facing +y (90 deg): a goal at (0, -3) is behind; the odometry is placed in the world
    by the start pose, so the loop turns in place and reaches it."""
    run = _simulate(_mission(tmp_path, (0.0, -3.0), heading_deg=90))
    assert run.outcome == "goal_reached", run.summary
    _assert_never_reverses(run)
    tp = run.cycles[-1]["true_pose"]
    assert math.hypot(tp[0], tp[1] + 3.0) <= 0.22


ARENA = """world: {name}
walls:
  - [[-2, -3], [12, -3]]
  - [[12, -3], [12, 3]]
  - [[12, 3], [-2, 3]]
  - [[-2, 3], [-2, -3]]
circles:
  - {{center: [{cx}, {cy}], radius: {r}}}
"""


def _world(tmp_path: Path, name: str, cx: float, cy: float, r: float) -> str:
    p = tmp_path / f"{name}.yaml"
    p.write_text(ARENA.format(name=name, cx=cx, cy=cy, r=r))
    return str(p)


@pytest.mark.slow
@pytest.mark.parametrize("method", [  # average: the planner now routes it round (issue 12)
    "dif", "kf", "switching", "priority", "average",
])
def test_passes_an_obstacle_on_the_straight_line(tmp_path, method):
    world = _world(tmp_path, "on-the-line", 4.0, 0.05, 0.4)
    run = _simulate(_mission(tmp_path, (8.0, 0.0), world=world, method=method))
    assert run.outcome == "goal_reached", (method, run.summary)
    assert run.collisions == 0
    assert _min_clearance(run) > 0.05
    _assert_never_reverses(run)


@pytest.mark.slow
def test_passes_a_large_obstacle_dead_ahead_default_preset(tmp_path):
    """The seed's failure case (docs/fusion.md §13): a 1 m-radius obstacle head-on; the
    default preset's tie-break turns one way instead of cancelling."""
    world = _world(tmp_path, "head-on", 5.0, 0.0, 1.0)
    run = _simulate(_mission(tmp_path, (10.0, 0.0), world=world))
    assert run.outcome == "goal_reached", run.summary
    assert run.collisions == 0
    assert _min_clearance(run) > 0.05
    _assert_never_reverses(run)


@pytest.mark.slow
def test_obstacle_field_waypoints_default_preset():
    """The shipped ``obstacles`` mission (10 obstacles, two waypoints), default preset (dif)."""
    m = load_mission("obstacles")
    assert m.preset == "default"
    assert m.fusion.method == "dif"
    run = _simulate(m)
    assert run.outcome == "goal_reached", run.summary
    assert run.collisions == 0
    assert _min_clearance(run) > 0.05
    assert [c["waypoint"] for c in run.cycles][-1] == 1
    _assert_never_reverses(run)
