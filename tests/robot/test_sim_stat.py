"""Robot's simulator commands: refused for a real robot, SIMSTAT in SI, and asked again after a
reconnection (a new simulator session forgets it)."""

from __future__ import annotations

from dataclasses import replace

import pytest

from firmware_mock import Faults, MockRobot, SimLink
from firmware_mock.profiles import P2OS
from firmware_mock.world import Pose
from p2dx.clock import SimClock
from p2dx.errors import CommandError, LinkLost
from p2dx.protocol.commands import Cmd
from p2dx.robot import Robot


def _sim(profile="mobilesim", **kw):
    bot = MockRobot("empty", profile, start=Pose(2.0, -1.0, 0.0), baud=115200, **kw)
    clock = SimClock(bot.now)
    return clock, bot, SimLink(bot, clock, baud=115200)


def _sips(r, n):
    for _ in range(n):
        r.wait_sip(5.0)


def test_a_real_robot_is_never_sent_a_simulator_command():
    clock, bot, link = _sim(replace(P2OS, name="real", sim_commands=False, serial="R-1"))
    with Robot.connect(link, 115200, clock=clock) as r:
        assert r.simulator is None
        for call in (lambda: r.request_sim_stat(2), lambda: r.sim_set_pose(0, 0, 0),
                     r.sim_reset):
            with pytest.raises(CommandError, match="not a simulator"):
                call()
        r.wait_sip()
    assert not {c.cmd for c in bot.commands} & {Cmd.SIM_STAT, Cmd.SIM_SET_POSE, Cmd.SIM_RESET}


def test_sim_truth_is_the_simulators_pose_in_si():
    clock, bot, link = _sim()
    with Robot.connect(link, 115200, clock=clock) as r:
        assert r.simulator == "MobileSim"
        assert r.sim_truth is None
        r.request_sim_stat(2)
        r.wait_sip()
        r.wait_sip()
        assert r.sim_truth["true_pose"] == pytest.approx([2.0, -1.0, 0.0])
        r.sim_set_pose(-0.5, 0.25, 3.0)  # theta travels as whole degrees: 172 deg
        for _ in range(3):
            r.wait_sip()
        x, y, th = r.sim_truth["true_pose"]
        assert (x, y) == pytest.approx((-0.5, 0.25))
        assert th == pytest.approx(3.0, abs=0.5 * 3.14159 / 180)
        assert (r.state.x, r.state.y) == pytest.approx((0.0, 0.0), abs=1e-3)  # odometry kept


def test_simstat_streaming_is_asked_again_after_a_reconnection():
    clock, bot, link = _sim("p2os")  # keeps its state across connections, as a serial bridge
    bot.faults = Faults()
    with Robot.connect(link, 115200, clock=clock, link_timeout_s=1.0, backoff_s=(0.2, 1.0),
                       reopen=lambda: SimLink(bot, clock, baud=115200)) as r:
        r.request_sim_stat(2)
        r.wait_sip()
        r.wait_sip()
        assert r.sim_truth is not None
        cut = clock.now() + 0.2
        bot.faults.add("drop", cut, duration_s=2.0, direction="r2c")
        bot.faults.add("drop", cut, duration_s=2.0, direction="c2r")
        with pytest.raises(LinkLost):
            _sips(r, 100)
        assert r.wait_connected(20.0)
        t_back = clock.now()
        for _ in range(3):
            r.wait_sip()
        assert r.sim_truth is not None
        assert r.sim_truth["t"] > t_back  # SIMSTATs flow again in the new session


def test_model_auto_is_the_subclass_the_robot_reports():
    clock, bot, link = _sim()
    with Robot.connect(link, 115200, model="auto", clock=clock) as r:
        assert r.params.name == "p3dx"
        assert r.model_warning is None
