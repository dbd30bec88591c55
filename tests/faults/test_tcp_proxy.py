"""The fault suite in real time: `run`'s mission runner over socket:// through a loopback TCP
proxy (tests/faults/proxy.py) to the mock's TCP endpoint (p2os: the robot outlives the
connection, as behind a serial-to-TCP bridge). The proxy cuts, stalls or refuses; each case
checks the outcome and its reason, the log to its last line, the robot stopped, the pose
continuous."""

from __future__ import annotations

import math
import threading
import time

import pytest

from firmware_mock import MockRobot, TcpEndpoint
from navfusion.mission_loader import load_mission, parse_goal
from navfusion.runner import RECONNECT_WAIT_S, run_mission
from navfusion.telemetry import read_log
from tests.faults.proxy import TcpProxy
from tests.helpers import wait_for
from tests.robot.conftest import Served

BRAKE_S = 0.5 / 0.3 + 0.5
"""Braking from the top speed (0.5 m/s) at the mock's 0.3 m/s², plus the sampling slack (s)."""


@pytest.fixture
def proxied():
    bot = MockRobot("paper", profile="p2os", paced=False)
    served = Served(TcpEndpoint(bot, "127.0.0.1", 0), bot)
    proxy = TcpProxy(("127.0.0.1", served.endpoint.port))
    try:
        yield bot, proxy
    finally:
        proxy.close()
        served.close()


def _run_in_thread(mission):
    box: dict = {}

    def go():
        try:
            box["result"] = run_mission(mission)
        except BaseException as exc:  # reported by the test
            box["error"] = exc

    th = threading.Thread(target=go, daemon=True)
    th.start()
    return th, box


def _speed_trace(bot, until, box):
    """(monotonic s, |v|) of the mock every 10 ms while ``until()`` is false (bounded)."""
    out = []
    end = time.monotonic() + 40.0
    while not until() and time.monotonic() < end:
        out.append((time.monotonic(), abs(bot.velocity[0])))
        time.sleep(0.01)
    return out


def _stopped_after(trace, t0):
    return next((t - t0 for t, v in trace if t >= t0 and v < 0.01), None)


def _check_log(path, outcome):
    log = read_log(path)
    assert log.records[-1]["type"] == "summary"
    assert log.summary["outcome"] == outcome
    kinds = [e["kind"] for e in log.events]
    assert kinds[-1] == "aborted"
    assert kinds.count("aborted") == 1
    times = [e["t"] for e in log.events]
    assert times == sorted(times)
    poses = [c["pose"] for c in log.cycles]
    steps = [math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(poses, poses[1:],
                                                                    strict=False)]
    assert max(steps) < 0.5  # real time: at most ~1 s of driving between two cycles, no jump
    return log, kinds


@pytest.mark.tcp
def test_a_cut_connection_reconnects_keeps_the_pose_and_never_claims_the_goal(proxied, tmp_path):
    bot, proxy = proxied
    m = load_mission("paper", port=proxy.url, goals=[parse_goal("6,0")],
                     log=str(tmp_path / "cut.jsonl"))
    th, box = _run_in_thread(m)
    wait_for(lambda: bot.velocity[0] > 0.2, 20.0, "the robot to drive")
    x_cut = bot.true_pose.x
    t_cut = time.monotonic()
    proxy.cut()
    trace = _speed_trace(bot, lambda: not th.is_alive(), box)
    th.join(20)
    assert "error" not in box, box.get("error")
    res = box["result"]
    assert res.outcome == "link_lost"
    assert "pose uncertain" in res.reason
    log, kinds = _check_log(tmp_path / "cut.jsonl", "link_lost")
    (lost,) = [e for e in log.events if e["kind"] == "link_lost"]
    assert "closed the connection" in lost["detail"]
    assert "reconnected" in kinds
    assert "pose_reanchored" in kinds
    (re,) = [e for e in log.events if e["kind"] == "pose_reanchored"]
    assert abs(re["pose"][0] - x_cut) < 1.0  # continued from where it was, not from the start
    # the robot: stopped in time (the reconnect's CLOSE, or the firmware watchdog), closed
    t_stop = _stopped_after(trace, t_cut)
    assert t_stop is not None
    assert t_stop < 2.0 + BRAKE_S
    wait_for(lambda: not bot.is_open, 5.0, "the mock to be closed")
    assert proxy.connections >= 2


@pytest.mark.slow
@pytest.mark.tcp
def test_no_reconnection_gives_up_after_ten_seconds_and_says_so(proxied, tmp_path):
    bot, proxy = proxied
    m = load_mission("paper", port=proxy.url, goals=[parse_goal("6,0")],
                     log=str(tmp_path / "gone.jsonl"))
    th, box = _run_in_thread(m)
    wait_for(lambda: bot.velocity[0] > 0.2, 20.0, "the robot to drive")
    proxy.refuse()
    t_cut = time.monotonic()
    proxy.cut()
    trace = _speed_trace(bot, lambda: not th.is_alive(), box)
    th.join(30)
    wall = time.monotonic() - t_cut
    res = box["result"]
    assert res.outcome == "link_lost"
    assert f"not reconnected within {RECONNECT_WAIT_S:g} s" in res.reason
    assert "wait_connected" not in res.reason
    assert RECONNECT_WAIT_S <= wall < RECONNECT_WAIT_S + 8.0
    _check_log(tmp_path / "gone.jsonl", "link_lost")
    # nobody can reach the robot: the firmware watchdog (2 s) stops it
    t_stop = _stopped_after(trace, t_cut)
    assert t_stop is not None
    assert t_stop < 2.0 + BRAKE_S
    assert bot.counters.watchdog_trips >= 1


@pytest.mark.tcp
def test_a_short_stall_is_ridden_through_and_named(proxied, tmp_path):
    bot, proxy = proxied
    m = load_mission("paper", port=proxy.url, goals=[parse_goal("2.5,0")],
                     log=str(tmp_path / "st.jsonl"))
    th, box = _run_in_thread(m)
    wait_for(lambda: bot.velocity[0] > 0.2, 20.0, "the robot to drive")
    proxy.stall(0.3)
    th.join(40)
    assert not th.is_alive()
    res = box["result"]
    assert res.outcome == "goal_reached", res.reason
    log = read_log(tmp_path / "st.jsonl")
    kinds = [e["kind"] for e in log.events]
    assert "link_errors" in kinds or "deadman" in kinds
    assert "aborted" not in kinds
    p = bot.true_pose
    assert math.hypot(p.x - 2.5, p.y) < log.header["waypoints"][-1]["tolerance"] + 0.1
