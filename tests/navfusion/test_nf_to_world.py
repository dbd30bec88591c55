"""runner.to_world copies a RobotState by its slots: every field as dataclasses.replace
would give it, the pose carried into the world frame, the state still frozen."""

from __future__ import annotations

import dataclasses
import math

import pytest

from navfusion.runner import to_world
from p2dx.conventions import wrap_angle
from p2dx.state import RobotState

STATE = RobotState(
    t=12.5, seq=125, x=1.25, y=-0.5, theta=2.9, v=0.31, omega=-0.2, left_vel=0.33,
    right_vel=0.29, battery_v=12.6, stall_left=True, stall_right=False, bumpers_front=3,
    bumpers_rear=1, motors_enabled=True, moving=True, sonar_range=(1.0, None, 2.5),
    sonar_time=(12.4, None, 12.5), sonar_new=frozenset({0, 2}), estop=True)


@pytest.mark.parametrize(("x0", "y0", "th0"), [(0.0, 0.0, 0.0), (3.0, -2.0, 1.2),
                                                (-7.5, 4.25, -3.1)])
def test_every_field_is_replaces(x0, y0, th0):
    c, s = math.cos(th0), math.sin(th0)
    want = dataclasses.replace(STATE, x=x0 + c * STATE.x - s * STATE.y,
                               y=y0 + s * STATE.x + c * STATE.y,
                               theta=wrap_angle(th0 + STATE.theta))
    got = to_world(STATE, x0, y0, th0)
    assert type(got) is RobotState
    for f in dataclasses.fields(RobotState):
        assert getattr(got, f.name) == getattr(want, f.name), f.name
    assert got == want
    assert STATE.x == 1.25  # the input is untouched
    assert STATE.theta == 2.9
    with pytest.raises(dataclasses.FrozenInstanceError):
        got.x = 0.0  # type: ignore[misc]


def test_robot_state_has_nothing_the_slot_copy_would_skip():
    assert not hasattr(RobotState, "__post_init__")
    assert RobotState.__slots__ == tuple(f.name for f in dataclasses.fields(RobotState))
