# ruff: noqa: PT018, PT012
"""Every way a program ends leaves the mock stopped and closed (the mock's state, not the
client's belief): SIGTERM / SIGINT to `navfusion drive`, interpreter exit, link loss."""

from __future__ import annotations

import os
import queue
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from firmware_mock import Faults
from p2dx.errors import LinkLost
from p2dx.robot import Robot
from tests.helpers import wait_for
from tests.robot.conftest import make_sim
from tests.robot.helpers import SHUTDOWN

ROOT = Path(__file__).resolve().parents[2]


def _spawn(args):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen(
        [sys.executable, *args], cwd=ROOT, env=env, stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )


def _lines(stream):
    q: queue.Queue[str] = queue.Queue()

    def pump():
        for line in stream:
            q.put(line)
        q.put("")

    threading.Thread(target=pump, daemon=True).start()
    return q


def _wait_line(q, word, timeout_s=20.0):
    seen = []
    while True:
        line = q.get(timeout=timeout_s)  # bounded: raises queue.Empty
        seen.append(line)
        if word in line:
            return seen
        if line == "":
            raise AssertionError(f"process ended before {word!r}: {''.join(seen)}")


def _assert_mock_stopped_and_closed(bot):
    wait_for(lambda: bot.wheel_speeds == (0.0, 0.0), 3.0, "the wheels to stop")
    names = [c.name for c in bot.commands]
    assert names[-4:] == ["VEL", "RVEL", "ENABLE", "CLOSE"], names[-8:]
    assert [c.value for c in list(bot.commands)[-4:]] == [0, 0, 0, 1]
    assert not bot.is_open and not bot.motors_enabled


@pytest.mark.slow
@pytest.mark.pty
@pytest.mark.parametrize(("sig", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_drive_subprocess_stops_robot_on_signal(pty_mock, sig, code):
    path, bot = pty_mock("p2os")
    proc = _spawn(["-c", "from cli.main import cli; cli()", "drive", "--port", path,
                   "--speed", "0.3", "--for", "60"])
    try:
        err = _lines(proc.stderr)
        _wait_line(err, "driving")
        wait_for(lambda: bot.wheel_speeds[0] > 0.1, 10.0, "the mock to drive")
        assert bot.is_open and bot.motors_enabled
        proc.send_signal(sig)
        assert proc.wait(timeout=15) == code
        rest = []
        while (line := err.get(timeout=5)) != "":
            rest.append(line)
        assert "interrupted: robot stopped" in "".join(rest)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(5)
    _assert_mock_stopped_and_closed(bot)


_SCRIPT = """
import sys
from p2dx.errors import LinkLost
from p2dx.robot import Robot
r = Robot.connect(sys.argv[1])
r.enable_motors()
for _ in range(50):
    r.set_velocity(0.3, 0.0)
    if r.wait_sip(1.0).v > 0.1:
        break
print("moving", flush=True)
if sys.argv[2] == "exit":
    sys.exit(0)             # no close(), no context manager: atexit must do it
raise RuntimeError("bug in user code")
"""


@pytest.mark.slow
@pytest.mark.pty
@pytest.mark.parametrize("how", ["exit", "exception"])
def test_interpreter_exit_stops_and_closes(pty_mock, how):
    path, bot = pty_mock("p2os")
    proc = _spawn(["-c", _SCRIPT, path, how])
    out, err = proc.communicate(timeout=30)
    assert "moving" in out, err
    assert proc.returncode == (0 if how == "exit" else 1)
    _assert_mock_stopped_and_closed(bot)


@pytest.mark.parametrize("profile", ["p2os", "mobilesim"])
def test_link_loss_with_working_commands_stops_robot_at_once(profile):
    """SIPs stop but commands still get through: stop and close now, not at the watchdog
    (MobileSim's watchdog only warns, so its robot would drive on forever)."""
    clock, bot, link = make_sim(profile)
    bot.faults = Faults()
    with Robot.connect(link, clock=clock, link_timeout_s=0.5, reconnect=False) as r:
        r.enable_motors()
        for _ in range(10):
            r.set_velocity(0.3, 0.0)
            r.wait_sip(1.0)
        assert bot.wheel_speeds[0] > 0.2
        bot.faults.add("drop", clock.now(), duration_s=60.0, direction="r2c")
        n = len(link.sent)
        t0 = clock.now()
        with pytest.raises(LinkLost):
            for _ in range(20):
                r.set_velocity(0.3, 0.0)
                r.wait_sip(2.0)
        assert bytes(link.sent[n:]).endswith(SHUTDOWN)
        assert clock.now() - t0 < 1.0
        assert not bot.is_open and not bot.motors_enabled
        assert bot.counters.watchdog_trips == 0  # stopped by us, not by the firmware
    bot.advance_to(clock.now() + 1.0)
    assert bot.wheel_speeds == (0.0, 0.0)
