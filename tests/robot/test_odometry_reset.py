# ruff: noqa: PT018
"""reset_odometry() (SETO) while SIPs are on the wire: the pose re-origins at the first SIP
that shows the reset and never reads the counters' drop to 0 as a wrap (+27.5 m for good).

The mock's own odometry is the reference: after the reset the client's pose must agree with
it to the counter resolution, on both mock profiles and wherever in the SIP cycle the SETO
lands."""

from __future__ import annotations

import logging

import pytest

from p2dx.robot import Robot
from tests.robot.conftest import make_sim
from tests.robot.helpers import LinkWrapper

SETO = bytes.fromhex("FAFB03070007")
V = 0.5  # m/s


def _drive_to(r, x_m: float) -> None:
    r.enable_motors()
    while True:
        r.set_velocity(V, 0.0)
        if r.wait_sip(1.0).x >= x_m:
            return


def _settle_and_compare(r, bot) -> None:
    r.stop()
    r.spin(2.0)
    st = r.wait_sip(1.0)
    odo = bot.odometry
    unit = r.params.dist_conv_factor / 1000.0
    assert st.x == pytest.approx(odo.x, abs=unit)
    assert st.y == pytest.approx(odo.y, abs=unit)


@pytest.mark.parametrize("profile", ["p2os", "mobilesim"])
@pytest.mark.parametrize("offset_s", [0.0, 0.02, 0.05, 0.07, 0.09])
def test_reset_during_a_sip_cycle_reorigins_without_a_wrap(profile, offset_s, caplog):
    caplog.set_level(logging.WARNING, logger="p2dx.convert")
    clock, bot, link = make_sim(profile)
    with Robot.connect(link, clock=clock) as r:
        _drive_to(r, 6.0)
        r.spin(offset_s)  # the SETO lands anywhere in the 100 ms SIP cycle
        x_before = r.state.x
        r.reset_odometry()
        assert SETO in bytes(link.sent)
        xs, pending = [], []
        for _ in range(15):
            r.set_velocity(V, 0.0)  # still driving: the counters keep moving after the SETO
            xs.append(r.wait_sip(1.0).x)
            pending.append(r.odometry_reset_pending)
        # SIPs sent before the robot saw the SETO keep the old origin (at most two), then the
        # pose follows the reset counters: small, increasing, never near 27.5 / 15.9 m
        stale = [x for x in xs if x > 3.0]
        assert len(stale) <= 2 and xs[: len(stale)] == stale
        assert all(x >= x_before - 0.01 for x in stale)
        fresh = xs[len(stale) :]
        assert all(-0.01 <= x <= 1.0 for x in fresh), xs
        assert fresh == sorted(fresh)
        assert pending[len(stale) :] == [False] * len(fresh)
        assert "no SIP near the origin" not in caplog.text  # the reset was seen, not timed out
        _settle_and_compare(r, bot)


@pytest.mark.parametrize("profile", ["p2os", "mobilesim"])
def test_reset_near_the_origin_and_after_a_counter_wrap(profile):
    """Near the origin old and new counters look alike; after 30 m the counters have wrapped
    (27.5 m p2dx, 15.9 m p3dx) and a wrap must still be told from a reset."""
    clock, bot, link = make_sim(profile)
    with Robot.connect(link, clock=clock) as r:
        _drive_to(r, 0.3)
        r.reset_odometry()
        for _ in range(5):
            r.set_velocity(V, 0.0)
            assert r.wait_sip(1.0).x < 0.6
        _settle_and_compare(r, bot)
        _drive_to(r, 30.0)
        assert r.state.x == pytest.approx(bot.odometry.x, abs=0.06)
        r.spin(0.05)
        r.reset_odometry()
        for _ in range(10):
            r.set_velocity(V, 0.0)
            x = r.wait_sip(1.0).x
            assert x < 1.0 or x > 29.0
        assert r.state.x < 1.0
        _settle_and_compare(r, bot)


class DropSetoLink(LinkWrapper):
    """Wraps a Transport and loses every SETO (a garbled packet the robot discards)."""

    def write(self, data):
        self.inner.write(bytes(data).replace(SETO, b""))


def test_lost_seto_reorigins_at_the_timeout_and_keeps_counting(caplog):
    clock, bot, link = make_sim("p2os")
    with Robot.connect(DropSetoLink(link), clock=clock) as r:
        _drive_to(r, 6.0)
        r.stop()
        r.spin(2.0)
        r.reset_odometry()
        states = [r.wait_sip(1.0) for _ in range(6)]
        assert not r.odometry_reset_pending
        assert caplog.text.count("no SIP near the origin") == 1
        # the robot kept its origin: the client re-origined at 0 where it stood
        assert states[-1].x == pytest.approx(0.0, abs=0.002)
        x0 = bot.odometry.x
        r.move(0.5)
        for _ in range(40):
            r.wait_sip(1.0)
        assert r.state.x == pytest.approx(bot.odometry.x - x0, abs=0.002)
