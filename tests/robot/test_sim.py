# ruff: noqa: PT018, PT012
"""Robot against the in-process mock on a simulated clock (single-threaded pump)."""

from __future__ import annotations

import math

import pytest

from firmware_mock import Faults, MockRobot, SimLink
from p2dx.errors import CommandError, LinkLost, SyncError
from p2dx.robot import Robot
from tests.robot.conftest import RecordingLink, make_sim
from tests.robot.helpers import (
    CLOSE1,
    CONFIG1,
    ENABLE1,
    HOSTBAUD2,
    OPEN1,
    SHUTDOWN,
    SYNC0,
    SYNC1,
    SYNC2,
    H,
)

VEL300 = H("FAFB060B3B2C01373C")  # docs/protocol.md §6.2
PULSE = SYNC0


def pos(buf: bytes, pat: bytes, start: int = 0) -> int:
    i = bytes(buf).find(pat, start)
    assert i >= 0, f"{pat.hex(' ')} not sent after offset {start}"
    return i


@pytest.mark.parametrize("profile", ["p2os", "mobilesim"])
def test_wire_order(profile):
    clock, bot, link = make_sim(profile)
    with Robot.connect(link, clock=clock) as r:
        assert not r.threaded
        r.enable_motors()
        r.set_velocity(0.3, 0.0)
        r.wait_sip(1.0)
    sent = bytes(link.sent)
    assert sent.startswith(b"WMS2\r" + SYNC0 + SYNC1 + SYNC2 + OPEN1 + CONFIG1)
    i = pos(sent, ENABLE1)
    if profile == "mobilesim":  # CONFIG says AUTOBAUD 2: HOSTBAUD 2 then PULSE, before ENABLE
        h = pos(sent, HOSTBAUD2)
        assert h < i and sent[h + len(HOSTBAUD2) :].startswith(PULSE)
        assert r.baud == 38400
    else:
        assert HOSTBAUD2 not in sent and r.baud == 9600
    pos(sent, VEL300, i)
    assert sent.endswith(SHUTDOWN)
    assert bot.state == "wait" and not bot.motors_enabled


@pytest.mark.parametrize(("profile", "model"), [("p2os", "p2dx"), ("mobilesim", "p3dx")])
def test_model_from_subclass_and_si_state(profile, model):
    clock, bot, link = make_sim(profile)
    with Robot.connect(link, clock=clock) as r:
        assert r.params.name == model
        r.enable_motors()
        for _ in range(30):
            r.set_velocity(0.3, math.radians(10))
            st = r.wait_sip(1.0)
        assert st.v == pytest.approx(0.3, abs=0.01)
        assert st.omega == pytest.approx(math.radians(10), abs=0.02)
        assert st.motors_enabled
        s = r.stats()
        assert s.sips >= 30 and s.bytes_out > 0
        # the HOSTBAUD switch may garble one packet in flight; nothing after it
        assert s.checksum_errors <= (1 if r.baud != 9600 else 0)
        assert 0 < s.link_use_in < 1


def test_unknown_subclass_falls_back_to_p2dx():
    clock = __import__("p2dx.clock", fromlist=["SimClock"]).SimClock()
    bot = MockRobot(subclass="zz9")
    with Robot.connect(SimLink(bot, clock), clock=clock) as r:
        assert r.params.name == "p2dx"
        assert "zz9" in r.handshake_result.model_warning


@pytest.mark.parametrize("profile", ["p2os", "mobilesim"])
def test_already_open_robot_is_recovered(profile):
    clock, bot, link = make_sim(profile)
    bot.receive(SYNC0 + SYNC1 + SYNC2 + OPEN1)  # a previous client left it open
    bot.advance_to(0.5)
    bot.read_output()
    assert bot.is_open
    links = [link]

    def reopen():
        # MobileSim: our CLOSE ended the session (and the socket); a new link is a new session
        links.append(RecordingLink(SimLink(bot, clock)))
        return links[-1]

    with Robot.connect(link, clock=clock, reopen=reopen) as r:
        assert r.handshake_result.recovered == 1
        r.wait_sip(1.0)
    sent = b"".join(bytes(lk.sent) for lk in links)
    assert pos(sent, CLOSE1) < pos(sent, SYNC1)
    assert len(links) == (2 if profile == "mobilesim" else 1)


def test_wrong_baud_names_the_stage():
    clock, bot, link = make_sim("p2os", baud=38400)
    with pytest.raises(SyncError) as ei:
        Robot.connect(link, clock=clock, tries=3, sync_timeout_s=0.3)
    assert ei.value.stage == "SYNC0"
    msg = str(ei.value)
    assert "no answer to SYNC0 at 9600 baud after 3 tries" in msg
    assert "HOST port" in msg


def test_baud_sweep_finds_the_robot():
    clock, bot, link = make_sim("p2os", baud=38400)
    with Robot.connect(link, clock=clock, tries=2, sync_timeout_s=0.3, baud_sweep=True) as r:
        assert r.baud == 38400
        r.wait_sip(1.0)


def test_deadman_stops_a_hung_application():
    clock, bot, link = make_sim("p2os")
    with Robot.connect(link, clock=clock, deadman_s=0.5) as r:
        r.enable_motors()
        for _ in range(20):
            r.set_velocity(0.2, 0.0)
            r.wait_sip(1.0)
        assert bot.wheel_speeds[0] > 0.15
        t_hang = clock.now()
        r.spin(3.0)  # the application stops calling set_velocity; only the pump runs
        assert bot.wheel_speeds == (0.0, 0.0)
        dm = [e for e in r.events if e.kind == "deadman"]
        assert len(dm) == 1 and dm[0].t - t_hang == pytest.approx(0.5, abs=0.11)
        assert bot.counters.watchdog_trips == 0 and bot.is_open  # keep-alive still running


def test_keepalive_keeps_the_watchdog_quiet():
    clock, bot, link = make_sim("p2os")
    with Robot.connect(link, clock=clock, deadman_s=None) as r:
        r.enable_motors()
        r.set_velocity(0.2, 0.0)
        r.spin(10.0)
        assert bot.counters.watchdog_trips == 0
        assert bot.wheel_speeds[0] == pytest.approx(0.2, abs=0.01)  # no dead-man: keeps going
        assert r.connected


def test_link_cut_detected_watchdog_stops_wheels_reconnect_with_motors_off():
    clock, bot, link = make_sim("p2os")
    bot.faults = Faults()
    with Robot.connect(
        link,
        clock=clock,
        link_timeout_s=1.0,
        backoff_s=(0.2, 1.0),
        reopen=lambda: SimLink(bot, clock),
    ) as r:
        r.enable_motors()
        t_cut = clock.now() + 0.5
        bot.faults.add("drop", t_cut, duration_s=3.0, direction="r2c")
        bot.faults.add("drop", t_cut, duration_s=3.0, direction="c2r")
        with pytest.raises(LinkLost):
            for _ in range(100):
                r.set_velocity(0.3, 0.0)
                r.wait_sip(5.0)
        assert clock.now() - t_cut == pytest.approx(1.0, abs=0.15)
        assert any(e.kind == "link_lost" for e in r.events)
        assert r.wait_connected(20.0)
        assert bot.counters.watchdog_trips >= 1  # the firmware stopped the wheels meanwhile
        assert bot.is_open and not bot.motors_enabled and bot.wheel_speeds == (0.0, 0.0)
        assert not r.motors_enabled
        with pytest.raises(CommandError, match="enable_motors"):
            r.set_velocity(0.3, 0.0)
        assert [e.kind for e in r.events].count("reconnected") == 1
        r.enable_motors()
        for _ in range(10):
            r.set_velocity(0.3, 0.0)
            r.wait_sip(1.0)
        assert bot.wheel_speeds[0] > 0.2


def test_reconnect_after_transport_closed():
    clock, bot, link = make_sim("p2os")
    bot.faults = Faults()
    links = []

    def reopen():
        bot.link_down = False
        lk = SimLink(bot, clock)
        links.append(lk)
        return lk

    with Robot.connect(link, clock=clock, reopen=reopen, backoff_s=(0.1, 0.5)) as r:
        bot.faults.add("disconnect", clock.now() + 0.3)
        with pytest.raises(LinkLost):
            for _ in range(20):
                r.wait_sip(1.0)
        assert r.wait_connected(10.0)
        r.wait_sip(1.0)
    assert links and bot.state == "wait"


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda r: r.set_velocity(3.0, 0.0), "exceeds 1.500 m/s"),  # CONFIG TRANSVELTOP
        (lambda r: r.set_velocity(0.1, math.radians(600)), "deg/s"),
        (lambda r: r.set_velocity(float("nan"), 0.0), "finite"),
        (lambda r: r.move(40.0), "move distance"),
        (lambda r: r.set_accel(-1.0), "> 0"),
        (lambda r: r.set_max_speed(5.0), "max speed"),
    ],
)
def test_limits_are_refused_not_clipped(call, match):
    clock, bot, link = make_sim("p2os")
    with Robot.connect(link, clock=clock) as r:
        r.enable_motors()
        n = len(link.sent)
        with pytest.raises(CommandError, match=match):
            call(r)
        assert len(link.sent) == n  # nothing was sent


def test_user_max_speed_is_enforced_and_commands_are_si():
    clock, bot, link = make_sim("p2os")
    with Robot.connect(link, clock=clock) as r:
        r.enable_motors()
        r.set_max_speed(0.5, math.radians(90))
        assert H("FAFB06063BF401FA3C") in bytes(link.sent)  # SETV 500
        with pytest.raises(CommandError, match="set_max_speed"):
            r.set_velocity(0.6, 0.0)
        r.set_heading(math.radians(-90))
        assert H("FAFB060C1B5A00661B") in bytes(link.sent)  # HEAD -90
        r.set_decel(0.3)
        assert H("FAFB06051B2C01311C") in bytes(link.sent)  # SETA -300
        r.reset_odometry()
        assert H("FAFB03070007") in bytes(link.sent)
        r.sonar(False)
        assert H("FAFB061C3B00001C3B") in bytes(link.sent)
        r.e_stop()
        assert H("FAFB03370037") in bytes(link.sent)


def test_vel2_mode():
    clock, bot, link = make_sim("p2os")
    with Robot.connect(link, clock=clock, vel2=True, deadman_s=None) as r:
        r.enable_motors()
        r.set_velocity(0.2, 0.0)
        assert H("FAFB06203B0A0A2A45") in bytes(link.sent)  # left +10, right +10
        r.spin(1.0)
        assert bot.wheel_speeds == pytest.approx((0.2, 0.2), abs=0.01)


@pytest.mark.parametrize("how", ["context", "exception", "keyboardinterrupt", "close"])
def test_every_exit_path_stops_and_closes(how):
    clock, bot, link = make_sim("p2os")

    def drive(r):
        r.enable_motors()
        for _ in range(10):
            r.set_velocity(0.3, 0.0)
            r.wait_sip(1.0)
        assert bot.wheel_speeds[0] > 0.2

    if how == "close":
        r = Robot.connect(link, clock=clock)
        drive(r)
        r.close()
        r.close()  # idempotent
    else:
        exc = {"exception": RuntimeError, "keyboardinterrupt": KeyboardInterrupt}.get(how)
        try:
            with Robot.connect(link, clock=clock) as r:
                drive(r)
                if exc:
                    raise exc("boom")
        except (RuntimeError, KeyboardInterrupt):
            pass
    assert bytes(link.sent).endswith(SHUTDOWN)
    bot.advance_to(clock.now() + 2.0)
    assert bot.state == "wait" and not bot.motors_enabled and bot.wheel_speeds == (0.0, 0.0)
    assert r.closed


@pytest.mark.parametrize("profile", ["p2os", "mobilesim"])
def test_e_stop_is_seen_in_the_state_flags(profile):
    clock, bot, link = make_sim(profile)
    with Robot.connect(link, clock=clock) as r:
        assert not r.wait_sip(1.0).estop
        r.enable_motors()
        r.e_stop()
        assert bot.estopped
        # the next SIPs carry FLAGS bit 5 and the client reports it
        assert any(r.wait_sip(1.0).estop for _ in range(3))
