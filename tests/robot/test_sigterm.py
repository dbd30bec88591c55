# ruff: noqa: PT018
"""SIGTERM to a library user's script stops and closes the robot (issue 4): Robot.connect
installs a handler that turns SIGTERM into SystemExit(143) when SIGTERM has its default
action, so context managers, finally blocks and atexit run. Checked on the mock's own state
(over TCP on 127.0.0.1, the mock served in this process)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from p2dx.exit_guard import SIGTERM_GUARD
from p2dx.robot import SIGTERM_EXIT, Robot
from tests.helpers import wait_for
from tests.robot.conftest import make_sim

ROOT = Path(__file__).resolve().parents[2]

_SCRIPT = """
import sys, time
from p2dx.robot import Robot
url, how = sys.argv[1], sys.argv[2]

def drive(r):
    r.enable_motors()
    for _ in range(100):
        r.set_velocity(0.3, 0.0)
        if r.wait_sip(1.0).v > 0.1:
            break
    print("moving", flush=True)
    while True:                       # a control loop that runs until it is killed
        r.set_velocity(0.3, 0.0)
        r.wait_sip(1.0)

if how == "with":
    with Robot.connect(url) as r:
        drive(r)
elif how == "finally":
    r = Robot.connect(url)
    try:
        drive(r)
    finally:
        r.close()
elif how == "bare":                   # no close at all: atexit must do it
    drive(Robot.connect(url))
elif how == "off":
    drive(Robot.connect(url, handle_sigterm=False))
"""


def _run_until_moving(url: str, how: str) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(
        [sys.executable, "-c", _SCRIPT, url, how], cwd=ROOT, env=env,
        stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    got = threading.Event()

    def watch():
        for line in proc.stdout:
            if "moving" in line:
                got.set()

    threading.Thread(target=watch, daemon=True).start()
    if not got.wait(20.0):
        proc.kill()
        raise AssertionError(f"the script never drove: {proc.communicate(timeout=5)[1]}")
    return proc


@pytest.mark.slow
@pytest.mark.parametrize("how", ["with", "finally", "bare"])
def test_sigterm_to_a_library_script_stops_and_closes_the_robot(tcp_mock, how):
    url, bot = tcp_mock("p2os")  # p2os over a TCP bridge: the robot outlives the connection
    proc = _run_until_moving(url, how)
    try:
        wait_for(lambda: bot.wheel_speeds[0] > 0.1, 5.0, "the mock to drive")
        assert bot.is_open and bot.motors_enabled
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=15) == SIGTERM_EXIT
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(5)
    wait_for(lambda: not bot.is_open, 3.0, "the mock to be closed")
    names = [c.name for c in bot.commands]
    assert names[-4:] == ["VEL", "RVEL", "ENABLE", "CLOSE"], names[-8:]
    assert [c.value for c in list(bot.commands)[-4:]] == [0, 0, 0, 1]
    assert not bot.motors_enabled
    wait_for(lambda: bot.wheel_speeds == (0.0, 0.0), 3.0, "the wheels to stop")


def test_without_the_handler_sigterm_leaves_the_robot_open(tcp_mock):
    """What handle_sigterm=False (and the old driver) does: the process dies, nothing is sent."""
    url, bot = tcp_mock("p2os")
    proc = _run_until_moving(url, "off")
    try:
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=15) == -signal.SIGTERM
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(5)
    assert bot.is_open and "CLOSE" not in [c.name for c in bot.commands][-4:]


@pytest.fixture
def sigterm_default():
    """SIGTERM at SIG_DFL for the test (restored afterwards)."""
    old = signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _robot(**kw):
    clock, bot, link = make_sim("p2os")
    return Robot.connect(link, clock=clock, **kw)


def test_handler_is_installed_over_default_and_restored_by_the_last_close(sigterm_default):
    a = _robot()
    assert signal.getsignal(signal.SIGTERM) == SIGTERM_GUARD.handler
    b = _robot()
    a.close()
    assert signal.getsignal(signal.SIGTERM) == SIGTERM_GUARD.handler  # b still open
    b.close()
    b.close()  # idempotent: released once
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
    assert SIGTERM_GUARD.holders == 0


def test_handler_raises_systemexit_143(sigterm_default):
    # (a second SIGTERM kills the process after a best-effort stop: test_close_safety.py)
    with _robot() as r:
        with pytest.raises(SystemExit) as ei:
            signal.raise_signal(signal.SIGTERM)
        assert ei.value.code == 143
        assert not r.closed  # the exception, not the handler, closes it (context exit)
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL


def test_an_existing_handler_wins_and_is_never_touched(sigterm_default):
    def mine(signum, frame):  # pragma: no cover - never called
        pass

    for existing in (mine, signal.SIG_IGN):
        signal.signal(signal.SIGTERM, existing)
        with _robot():
            assert signal.getsignal(signal.SIGTERM) is existing
        assert signal.getsignal(signal.SIGTERM) is existing


def test_opt_out_and_other_threads_leave_sigterm_alone(sigterm_default):
    with _robot(handle_sigterm=False):
        assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
    seen = []

    def in_thread():
        with _robot():
            seen.append(signal.getsignal(signal.SIGTERM))

    t = threading.Thread(target=in_thread)
    t.start()
    t.join(10)
    assert seen == [signal.SIG_DFL]


def test_failed_connect_releases_the_handler(sigterm_default):
    clock, bot, link = make_sim("p2os", baud=38400)  # nobody answers at 9600
    with pytest.raises(Exception, match="SYNC0"):
        Robot.connect(link, clock=clock, tries=2, sync_timeout_s=0.2)
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL and SIGTERM_GUARD.holders == 0
