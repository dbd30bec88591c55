# ruff: noqa: PT018
"""The dead-man covers position commands (MOVE, HEAD, DHEAD) and any motion the SIPs show:
a hung application is stopped deadman_s after its last call, whatever it commanded; an
application that keeps calling (wait_sip, any command, keepalive) lets a move finish."""

from __future__ import annotations

import math
import time

import pytest

from firmware_mock import MockRobot, ThreadLink
from p2dx.robot import Robot
from tests.helpers import wait_for
from tests.robot.conftest import make_sim

DEADMAN_S = 0.5
ACCEL = DECEL = 0.3  # m/s², the mock's default translational acceleration / deceleration
ROT_DECEL = math.radians(100)  # rad/s², generous bound for the mock's rotational braking


def _stop_time(r, bot, clock, limit_s=10.0):
    """Pump (the application is hung: no calls) until the wheels stop; return that time."""
    end = clock.now() + limit_s
    while clock.now() < end:
        r.spin(0.01)
        if bot.wheel_speeds == (0.0, 0.0):
            return clock.now()
    raise AssertionError("the robot never stopped")


@pytest.mark.parametrize("profile", ["p2os", "mobilesim"])
def test_move_with_a_hung_application_stops_within_deadman_plus_braking(profile):
    clock, bot, link = make_sim(profile)
    with Robot.connect(link, clock=clock, deadman_s=DEADMAN_S) as r:
        r.enable_motors()
        r.move(3.0)
        for _ in range(20):  # the application waits 2 s, then hangs mid-move
            st = r.wait_sip(1.0)
        t_last_call = clock.now()
        v = bot.wheel_speeds[0]
        assert v > 0.3 and st.v > 0.3
        t_stop = _stop_time(r, bot, clock)
        # it may speed up until the dead-man fires, then brakes at the deceleration limit
        v_fire = v + ACCEL * DEADMAN_S
        assert t_stop - t_last_call <= DEADMAN_S + v_fire / DECEL + 0.2
        assert bot.odometry.x < 2.0  # nowhere near the 3 m it was sent
        dm = [e for e in r.events if e.kind == "deadman"]
        assert len(dm) == 1 and "MOVE" in dm[0].detail
        assert dm[0].t - t_last_call == pytest.approx(DEADMAN_S, abs=0.06)
        assert r.stats().deadman_stops == 1
        assert bot.is_open and bot.motors_enabled  # stopped, not closed
        r.spin(2.0)
        assert bot.wheel_speeds == (0.0, 0.0)  # and it stays stopped (no MOVE resumed)


@pytest.mark.parametrize("how", ["set_heading", "turn"])
def test_head_and_dhead_with_a_hung_application_stop(how):
    clock, bot, link = make_sim("p2os")
    with Robot.connect(link, clock=clock, deadman_s=DEADMAN_S) as r:
        r.enable_motors()
        st = r.wait_sip(1.0)
        getattr(r, how)(math.radians(179))
        t_cmd = clock.now()
        w_max = 0.0
        while clock.now() - t_cmd < DEADMAN_S + 0.3:
            r.spin(0.01)
            w_max = max(w_max, abs(bot.velocity[1]))
            if w_max and bot.wheel_speeds == (0.0, 0.0):
                break
        _stop_time(r, bot, clock)
        assert [e.kind for e in r.events].count("deadman") == 1
        turned = abs(bot.odometry.theta - st.theta)
        assert 0.0 < turned < math.radians(120)  # stopped well before 179°
        assert w_max > 0.0


@pytest.mark.parametrize("profile", ["p2os", "mobilesim"])
def test_move_completes_while_the_application_calls_wait_sip(profile):
    clock, bot, link = make_sim(profile)
    with Robot.connect(link, clock=clock, deadman_s=DEADMAN_S) as r:
        r.enable_motors()
        r.move(1.0)
        for _ in range(100):  # 10 s: the move needs about 4.5 s on the mock
            r.wait_sip(1.0)
        assert bot.odometry.x == pytest.approx(1.0, abs=0.01)
        assert r.state.x == pytest.approx(1.0, abs=0.01)
        assert "deadman" not in [e.kind for e in r.events]
        assert not r.state.moving and r.state.v == 0.0  # it moved, then stopped: finished
        r.spin(3.0)  # idle after the move finished: nothing to stop, nothing reported
        assert "deadman" not in [e.kind for e in r.events]


def test_keepalive_lets_a_move_go_on_and_renews_a_velocity():
    clock, bot, link = make_sim("p2os")
    with Robot.connect(link, clock=clock, deadman_s=DEADMAN_S) as r:
        r.enable_motors()
        r.move(1.0)
        for _ in range(50):
            r.spin(0.1)  # the pump only ...
            r.keepalive()  # ... and the application saying it is alive
        assert bot.odometry.x == pytest.approx(1.0, abs=0.01)
        r.set_velocity(0.2, 0.0)
        for _ in range(20):
            r.spin(0.1)
            r.keepalive()
        assert bot.wheel_speeds[0] == pytest.approx(0.2, abs=0.01)
        assert "deadman" not in [e.kind for e in r.events]


def test_a_held_velocity_still_needs_set_velocity_not_just_wait_sip():
    """wait_sip proves the loop runs, not that it still decides: a held velocity is renewed
    only by set_velocity (or keepalive), as before."""
    clock, bot, link = make_sim("p2os")
    with Robot.connect(link, clock=clock, deadman_s=DEADMAN_S) as r:
        r.enable_motors()
        r.set_velocity(0.2, 0.0)
        t0 = clock.now()
        for _ in range(30):
            r.wait_sip(1.0)
        dm = [e for e in r.events if e.kind == "deadman"]
        assert len(dm) == 1 and dm[0].t - t0 == pytest.approx(DEADMAN_S, abs=0.06)
        assert bot.wheel_speeds == (0.0, 0.0)


def test_stop_then_idle_while_braking_is_not_a_deadman():
    clock, bot, link = make_sim("p2os")
    with Robot.connect(link, clock=clock, deadman_s=DEADMAN_S) as r:
        r.enable_motors()
        for _ in range(30):
            r.set_velocity(0.5, 0.0)
            r.wait_sip(1.0)
        r.stop()
        r.spin(3.0)  # braking takes 1.7 s: the client itself commanded the stop
        assert bot.wheel_speeds == (0.0, 0.0)
        assert "deadman" not in [e.kind for e in r.events]


@pytest.mark.slow
def test_move_real_time_hung_application_is_stopped():
    bot = MockRobot(profile="mobilesim")  # its watchdog only warns: nothing else would stop it
    with Robot.connect(ThreadLink(bot), deadman_s=0.3) as r:
        r.enable_motors()
        r.move(3.0)
        t_cmd = time.monotonic()  # then no call at all
        wait_for(lambda: bot.wheel_speeds[0] > 0.0, 2.0, "the mock to start the move")
        wait_for(lambda: bot.wheel_speeds == (0.0, 0.0), 3.0, "the dead-man stop")
        assert time.monotonic() - t_cmd <= 0.3 + 0.3 / DECEL + 0.6
        assert r.stats().deadman_stops == 1
        assert bot.odometry.x < 0.5
