# ruff: noqa: PT018, PT012
"""Robot against the mock in real time: over a real pty and over TCP on 127.0.0.1.

Synchronised on events with bounded timeouts (no sleep-and-hope).
"""

from __future__ import annotations

import threading

import pytest
from click.testing import CliRunner

from cli.main import cli
from firmware_mock import Faults
from p2dx.errors import LinkLost, SyncError, TransportError
from p2dx.robot import Robot
from p2dx.transport import open_transport
from tests.helpers import wait_for


def _names(bot):
    return [c.name for c in bot.commands]


def _drive(r, bot, v=0.3, n=12):
    r.enable_motors()
    for _ in range(n):
        r.set_velocity(v, 0.0)
        r.wait_sip(1.0)
    assert bot.wheel_speeds[0] > 0.1


def _assert_stopped_and_closed(bot):
    names = _names(bot)
    assert names[-4:] == ["VEL", "RVEL", "ENABLE", "CLOSE"]
    assert not bot.is_open and not bot.motors_enabled


@pytest.mark.slow
@pytest.mark.pty
@pytest.mark.parametrize("profile", ["p2os", "mobilesim"])
def test_pty_session(pty_mock, profile):
    path, bot = pty_mock(profile)
    with Robot.connect(path) as r:
        assert r.threaded
        _drive(r, bot)
        if profile == "mobilesim":
            assert r.baud == 38400  # HOSTBAUD switch verified over the pty's termios speed
        got = threading.Event()
        r.on_sip(lambda st: got.set())
        assert got.wait(1.0)
    _assert_stopped_and_closed(bot)
    names = _names(bot)
    assert names[:5] == ["PULSE", "OPEN", "CLOSE", "OPEN", "CONFIG"]  # SYNC0..2 share numbers


@pytest.mark.pty
def test_pty_wrong_baud(pty_mock):
    path, bot = pty_mock("p2os", baud=38400)
    with pytest.raises(SyncError) as ei:
        Robot.connect(path, 9600, tries=2, sync_timeout_s=0.3)
    assert ei.value.stage == "SYNC0" and "at 9600 baud after 2 tries" in str(ei.value)


@pytest.mark.slow
@pytest.mark.pty
def test_pty_deadman_real_time(pty_mock):
    path, bot = pty_mock("p2os")
    fired = threading.Event()
    with Robot.connect(path, deadman_s=0.3) as r:
        r.on_event(lambda e: fired.set() if e.kind == "deadman" else None)
        _drive(r, bot, 0.2)
        # the application hangs: no more calls at all; the reader thread must stop the robot
        assert fired.wait(2.0)
        for _ in range(40):
            if bot.wheel_speeds == (0.0, 0.0):
                break
            r.wait_sip(1.0)
        assert bot.wheel_speeds == (0.0, 0.0)
        assert bot.is_open and bot.counters.watchdog_trips == 0


@pytest.mark.slow
@pytest.mark.pty
def test_pty_link_cut_reconnects_with_motors_off(pty_mock):
    path, bot = pty_mock("p2os", faults=Faults())
    events = []
    back = threading.Event()
    with Robot.connect(path, link_timeout_s=0.6, backoff_s=(0.1, 0.5), sync_timeout_s=0.3) as r:
        r.on_event(lambda e: (events.append(e.kind), e.kind == "reconnected" and back.set()))
        _drive(r, bot)
        # The cable is cut until the firmware watchdog has tripped, then mended: the test
        # follows the events (link lost, watchdog, reconnected), not a guessed duration.
        cut = [bot.faults.add("drop", bot.now, duration_s=600.0, direction=d)
               for d in ("r2c", "c2r")]
        with pytest.raises(LinkLost):
            for _ in range(50):
                r.set_velocity(0.3, 0.0)
                r.wait_sip(2.0)
        wait_for(lambda: bot.counters.watchdog_trips >= 1, 15.0, "the firmware watchdog")
        for f in cut:
            f.count = 0  # the cable is back: the fault hits nothing more
        assert back.wait(30.0)
        assert not r.motors_enabled and not bot.motors_enabled
        assert bot.wheel_speeds == (0.0, 0.0)
        assert "link_lost" in events
        r.wait_sip(1.0)
    _assert_stopped_and_closed(bot)


@pytest.mark.slow
@pytest.mark.pty
def test_close_from_another_thread(pty_mock):
    path, bot = pty_mock("p2os")
    r = Robot.connect(path)
    _drive(r, bot)
    t = threading.Thread(target=r.close)
    t.start()
    t.join(5.0)
    assert not t.is_alive() and r.closed
    _assert_stopped_and_closed(bot)


@pytest.mark.slow
@pytest.mark.tcp
@pytest.mark.parametrize("profile", ["p2os", "mobilesim"])
def test_tcp_session(tcp_mock, profile):
    url, bot = tcp_mock(profile)
    with Robot.connect(url) as r:
        assert r.baud == 0
        _drive(r, bot)
    names = _names(bot)
    assert names[-4:] == ["VEL", "RVEL", "ENABLE", "CLOSE"]


@pytest.mark.tcp
def test_tcp_already_open_bridge_robot_recovered(tcp_mock):
    url, bot = tcp_mock("p2os")
    t = open_transport(url)  # a previous client opens the robot and vanishes
    t.write(bytes.fromhex("FAFB03000000 FAFB03010001 FAFB03020002 FAFB06013B0100023B"))
    deadline = 50
    while not bot.is_open and deadline:
        t.read(100, 0.1)
        deadline -= 1
    t.close()
    assert bot.is_open
    with Robot.connect(url) as r:
        assert r.handshake_result.recovered >= 1
        r.wait_sip(1.0)


def test_open_errors_have_hints(tmp_path):
    with pytest.raises(TransportError, match="available ports"):
        open_transport(str(tmp_path / "ttyNOPE"))
    import socket

    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    with pytest.raises(TransportError, match="refused"):
        open_transport(f"socket://127.0.0.1:{port}")


@pytest.mark.slow
def test_cli_info_and_drive_on_mock():
    runner = CliRunner()
    res = runner.invoke(cli, ["info", "--port", "mock", "--json"])
    assert res.exit_code == 0, res.output
    import json

    out = json.loads(res.output)
    assert out["identity"]["subclass"] == "p2dx" and out["config"]["watchdog"] == 2000
    assert out["sip"]["motors_enabled"] is False
    res = runner.invoke(
        cli,
        [
            "drive",
            "--port",
            "mock:mobilesim",
            "--speed",
            "0.2",
            "--turn-rate",
            "10",
            "--for",
            "0.5",
        ],
    )
    assert res.exit_code == 0, res.output
    assert "robot stopped" in res.output


def test_cli_errors():
    runner = CliRunner()
    res = runner.invoke(cli, ["drive", "--port", "mock", "--speed", "9", "--for", "1"])
    assert res.exit_code == 2 and "exceeds" in res.output  # bad input: usage error
    res = runner.invoke(cli, ["info", "--port", "/dev/ttyNOPE9"])
    assert res.exit_code == 3 and "no such port" in res.output
    assert "m/s" in runner.invoke(cli, ["drive", "--help"]).output
