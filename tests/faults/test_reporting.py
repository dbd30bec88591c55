"""Issue 13 items 1 and 9: pose continuity arithmetic, and reports in the user's words (a
closed socket named as such, no library advice in a user's error, no pyserial internals, the
run's give-up time stated, aborted never before another event)."""

from __future__ import annotations

import math
import socket

import pytest

from navfusion.continuity import gap_motion_s, gap_uncertainty, position_bound_at, reanchor
from navfusion.runner import RECONNECT_WAIT_S, to_world
from p2dx.errors import LinkLost, TransportError
from p2dx.robot import Robot
from p2dx.state import RobotState
from p2dx.transport import open_transport


def _state(x, y, th):
    return RobotState(t=0, seq=1, x=x, y=y, theta=th, v=0, omega=0, left_vel=0, right_vel=0,
                      battery_v=12)


@pytest.mark.parametrize("raw", [(0.0, 0.0, 0.0), (0.3, -0.2, 1.0), (-2.0, 5.0, -3.0)])
def test_reanchor_puts_the_new_odometry_at_the_last_pose(raw):
    last = (7.5, -1.25, 2.5)
    x0, y0, th0 = reanchor(last, raw)
    w = to_world(_state(*raw), x0, y0, th0)
    assert (w.x, w.y) == pytest.approx(last[:2])
    assert math.remainder(w.theta - last[2], math.tau) == pytest.approx(0.0, abs=1e-12)
    # and later odometry moves on from there: 1 m forward in the new frame
    ahead = to_world(_state(raw[0] + math.cos(raw[2]), raw[1] + math.sin(raw[2]), raw[2]),
                     x0, y0, th0)
    assert math.hypot(ahead.x - last[0], ahead.y - last[1]) == pytest.approx(1.0)


def test_the_gap_bound_covers_the_dead_man_the_watchdog_and_braking():
    assert gap_motion_s(0.5, 2.0, 2.0, 0.1) == pytest.approx(2.6)
    assert gap_motion_s(None, 2.0, 2.0, 0.1) == pytest.approx(4.1)  # dead-man off
    pos, ang = gap_uncertainty(0.4, -0.2, 2.6, 0.3, 1.0)
    assert pos == pytest.approx(0.4 * 2.6 + 0.16 / 0.6)
    assert ang == pytest.approx(0.2 * 2.6 + 0.02)
    assert gap_uncertainty(0.0, 0.0, 2.6, 0.3, 1.0) == (0.0, 0.0)
    assert position_bound_at(0.1, 0.0, 10.0) == pytest.approx(0.1)
    assert position_bound_at(0.0, math.radians(10), 10.0) == pytest.approx(
        20 * math.sin(math.radians(5)))


@pytest.mark.parametrize(
    ("port", "words"),
    [("socket://localhost", "no TCP port given"),
     ("socket://localhost:99999", "TCP port 99999 is out of range"),
     ("socket://localhost:abc", "is not a number"),
     ("rfc2217://localhost", "no TCP port given"),
     ("socket://:8101", "no host given")],
)
def test_bad_tcp_urls_are_refused_in_plain_words(port, words):
    with pytest.raises(TransportError) as ei:
        open_transport(port)
    msg = str(ei.value)
    assert words in msg
    assert msg.startswith(f"cannot open {port}: ")
    for internal in ("NoneType", "debug|info|warning|error", "Could not open port"):
        assert internal not in msg


def test_a_closed_socket_is_reported_as_closed_without_library_advice():
    """The peer closes the TCP connection mid-session: LinkLost says so, in the user's words
    (not "no SIP for more than 2.0 s ... call wait_connected()")."""
    from firmware_mock import MockRobot, TcpEndpoint
    from tests.robot.conftest import Served

    bot = MockRobot(profile="p2os", paced=False)
    served = Served(TcpEndpoint(bot, "127.0.0.1", 0), bot)
    url = f"socket://127.0.0.1:{served.endpoint.port}"
    try:
        with Robot.connect(url, handle_sigterm=False, reconnect_attempts=1) as r:
            r.wait_sip(2.0)
            served.close()  # the server goes away: its socket closes
            msg = ""
            for _ in range(50):  # bounded: the loss is seen within the link timeout
                try:
                    r.wait_sip(1.0)
                except LinkLost as exc:
                    msg = str(exc)
                    break
            assert msg, "the closed socket was never reported"
            assert "closed the connection" in msg
            assert "wait_connected" not in msg
            assert "no SIP for more than" not in msg
    finally:
        served.close()


def test_run_gives_up_ten_seconds_after_a_link_loss_and_the_docs_say_so():
    from pathlib import Path

    assert RECONNECT_WAIT_S == 10.0
    docs = (Path(__file__).resolve().parents[2] / "docs" / "missions.md").read_text()
    assert "gives up 10 s after" in docs


def test_a_refused_connection_names_the_likely_cause():
    # a refused connection names the likely cause, not pyserial's errno text
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(TransportError) as ei:
        open_transport(f"socket://127.0.0.1:{port}")
    assert "connection refused" in str(ei.value)
