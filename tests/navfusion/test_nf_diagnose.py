"""The failure classifier (navfusion/diagnose.py, docs/fusion.md §14.1) on synthetic logs with
known answers, and where its answer shows: the summary, its text, the sweep's row."""

from __future__ import annotations

import math
from collections.abc import Callable

import pytest

from navfusion.diagnose import diagnose
from navfusion.metrics import format_summary, summarize
from navfusion.sweep.results import COLUMNS
from p2dx.params import model_params

DT = 0.1
SONAR_POSES = [[p.x_m, p.y_m, p.heading_rad] for p in model_params("p2dx").sonar_poses]


def log(
    pose_at: Callable[[float], tuple[float, float, float]],
    *,
    seconds: float = 60.0,
    goal: tuple[float, float] = (10.0, 0.0),
    omega_at: Callable[[float], float] = lambda t: 0.0,
    changed_at: Callable[[float], bool] = lambda t: False,
    sonar: list[float | None] | None = None,
    world: dict | None = None,
    end: dict | None = None,
) -> list[dict]:
    """A simulated run's records: header, one cycle per 0.1 s at ``pose_at(t)``, the end event
    (default: aborted for a timeout)."""
    header = {"type": "header", "waypoints": [{"x": goal[0], "y": goal[1], "tolerance": 0.2}],
              "params": {"sonar_poses": SONAR_POSES}, "start": {"x": 0, "y": 0}}
    if world is not None:
        header["world_geometry"] = world
    recs: list[dict] = [header]
    for k in range(int(seconds / DT) + 1):
        t = k * DT
        p = list(pose_at(t))
        recs.append({"type": "cycle", "t": t, "pose": p, "true_pose": p, "goal": list(goal),
                     "cmd": [0.1, omega_at(t)], "vel": [0.1, omega_at(t)],
                     "sonar": sonar if sonar is not None else [5.0] * 16,
                     "safety": {"changed": changed_at(t), "admissible": True}})
    recs.append(end or {"type": "event", "kind": "aborted", "t": seconds, "reason": "timeout"})
    return recs


def still(t: float) -> tuple[float, float, float]:
    return (2.0, 0.0, 0.0)


def test_a_reached_goal_has_no_failure():
    d = diagnose(log(still, end={"type": "event", "kind": "goal_reached", "final": True,
                                 "t": 60.0}))
    assert d.reason is None


def test_collision_and_the_runners_own_reasons_are_kept():
    recs = log(still)
    recs.insert(-1, {"type": "event", "kind": "collision", "t": 30.0})
    assert diagnose(recs).reason == "collision"
    assert diagnose(log(still, end={"type": "event", "kind": "aborted", "t": 60.0,
                                    "reason": "stall"})).reason == "stall"


def test_standing_while_the_safety_filter_changes_the_commands_is_a_safety_stop():
    assert diagnose(log(still, changed_at=lambda t: True)).reason == "safety_stop"
    # the same stand without the filter acting is a trap
    assert diagnose(log(still)).reason == "trapped"


def test_held_again_after_an_escape_is_escape_failed_and_the_summary_counts_escapes():
    recs = log(still, changed_at=lambda t: True)
    for r in recs:  # an escape started at t = 40 s (and ended), then held again
        if r.get("type") == "cycle" and abs(r["t"] - 40.0) < 1e-9:
            r["safety"]["recovery_event"] = "recovery"
    d = diagnose(recs)
    assert d.reason == "escape_failed"
    assert "after 1 escape(s)" in d.detail
    s = summarize(recs)
    assert s["safety_recoveries"] == 1
    assert "1 escape(s)" in format_summary(s)
    # an escape before the judged window does not count: the last 30 s are a plain stop
    for r in recs:
        if r.get("type") == "cycle" and r["safety"].get("recovery_event"):
            r["safety"]["recovery_event"] = None
    recs[50]["safety"]["recovery_event"] = "recovery"  # t = 4.9 s
    assert diagnose(recs).reason == "safety_stop"


def test_steering_back_and_forth_without_progress_is_oscillating():
    def wiggle(t):
        return (2.0 + 0.05 * math.sin(t), 0.0, 0.3 * math.sin(2.0 * t))

    d = diagnose(log(wiggle, omega_at=lambda t: 0.5 if int(t) % 2 else -0.5))
    assert d.reason == "oscillating"
    assert "reversed 60 times a minute" in d.detail


def test_circling_in_a_pocket_is_trapped():
    def circle(t):
        return (2.0 + 0.6 * math.cos(0.4 * t), 0.6 * math.sin(0.4 * t), 0.4 * t + math.pi / 2)

    d = diagnose(log(circle, omega_at=lambda t: 0.4))
    assert d.reason == "trapped"
    assert "stayed within 0.6" in d.detail  # the 0.6 m circle


def shuttle(t):
    """Back and forth along y = 1 between x = 0 and 4 m (0.2 m/s), the goal beyond y = 2."""
    s = (0.2 * t) % 8.0
    return (s if s <= 4.0 else 8.0 - s, 1.0, 0.0 if s <= 4.0 else math.pi)


WALL = {"segments": [[-5.0, 2.0, 10.0, 2.0]], "circles": []}


def test_shuttling_along_a_wall_between_robot_and_goal_is_a_blocked_door():
    assert diagnose(log(shuttle, goal=(2.0, 5.0), world=WALL)).reason == "blocked_door"
    # the same shuttle with the wall elsewhere: just too slow
    away = {"segments": [[-5.0, -3.0, 10.0, -3.0]], "circles": []}
    assert diagnose(log(shuttle, goal=(2.0, 5.0), world=away)).reason == "timeout"


def test_without_a_world_the_sonar_toward_the_goal_tells_the_wall():
    # the run ends at (4, 1) heading 0: the goal (2, 5) lies at 117 deg, nearest sonar 14
    # (130 deg, rear left)
    near = [5.0] * 16
    near[14] = 0.9
    assert diagnose(log(shuttle, goal=(2.0, 5.0), sonar=near)).reason == "blocked_door"
    assert diagnose(log(shuttle, goal=(2.0, 5.0))).reason == "timeout"


def test_still_progressing_when_the_time_runs_out_is_a_timeout():
    d = diagnose(log(lambda t: (0.05 * t, 0.0, 0.0)))
    assert d.reason == "timeout"
    assert "still progressing" in d.detail


def test_the_summary_says_why_and_the_sweep_has_a_reason_column():
    s = summarize(log(still, changed_at=lambda t: True))
    assert s["outcome"] == "timeout"
    assert s["failure"] == "safety_stop"
    assert "why:              safety_stop: stopped short by the safety filter" in \
        format_summary(s)
    assert "reason" in COLUMNS
    reached = summarize(log(still, end={"type": "event", "kind": "goal_reached", "final": True,
                                        "t": 60.0}))
    assert reached["failure"] is None
    assert "why:" not in format_summary(reached)


@pytest.mark.parametrize("window", [5.0, 10.0])
def test_a_short_run_is_judged_over_what_there_is(window):
    d = diagnose(log(still, seconds=window))
    assert d.reason == "trapped"
    assert f"last {window:.0f} s" in d.detail


def test_the_sweep_row_carries_the_reason():
    from navfusion.sweep.report import reason_counts
    from navfusion.sweep.spec import RunSpec
    from navfusion.sweep.worker import row_from_records

    spec = RunSpec("trap/t0/dif/s0/default/-", "trap", "t0", "t0.yaml", "dif", 0, "default",
                   (), 10.0, 600.0, 120.0)
    recs = log(still, changed_at=lambda t: True)
    row = row_from_records(spec, recs, "timeout", 0.5)
    assert row["reason"] == "safety_stop"
    ok = row_from_records(spec, log(still, end={"type": "event", "kind": "goal_reached",
                                                "final": True, "t": 60.0}), "goal_reached", 0.5)
    assert ok["reason"] is None
    table = reason_counts([row, ok])
    assert table[0] == "| preset | laws | method | family | safety_stop |"
    assert table[2] == "| default | - | dif | trap | 1 |"
