"""Issue 13 item 2: SIGHUP (the terminal or SSH session closed) and SIGQUIT (Ctrl-\\) stop the
robot like SIGTERM: the stop sequence on the wire, exit 128 + signal, and for `navfusion run`
the log's `aborted` event and summary. Before, both killed the process with the robot driving
until the firmware watchdog."""

from __future__ import annotations

import signal

import pytest

from p2dx.robot import Robot
from tests.helpers import wait_for
from tests.robot.conftest import make_sim
from tests.robot.test_sigterm import _run_until_moving

HANGUPS = [(signal.SIGHUP, 129), (signal.SIGQUIT, 131)]


@pytest.fixture
def default_handlers():
    """SIGTERM, SIGHUP and SIGQUIT at SIG_DFL for the test (restored afterwards)."""
    sigs = (signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT)
    old = {s: signal.signal(s, signal.SIG_DFL) for s in sigs}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


@pytest.mark.parametrize(("sig", "code"), HANGUPS, ids=["sighup", "sigquit"])
def test_the_library_turns_a_hangup_into_systemexit_and_restores_the_default(
    default_handlers, sig, code
):
    clock, bot, link = make_sim("p2os")
    with Robot.connect(link, clock=clock) as r:
        r.enable_motors()
        r.set_velocity(0.3, 0.0)
        # guarded (at SIG_DFL the signal would kill the test run itself)
        assert signal.getsignal(sig) is not signal.SIG_DFL
        with pytest.raises(SystemExit) as ei:
            signal.raise_signal(sig)
        assert ei.value.code == code
    assert bot.commands[-1].name == "CLOSE"
    assert [c.name for c in list(bot.commands)[-4:]] == ["VEL", "RVEL", "ENABLE", "CLOSE"]
    assert signal.getsignal(sig) is signal.SIG_DFL


def test_nohup_ignoring_sighup_is_left_alone(default_handlers):
    signal.signal(signal.SIGHUP, signal.SIG_IGN)
    clock, _bot, link = make_sim("p2os")
    with Robot.connect(link, clock=clock):
        assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
        assert signal.getsignal(signal.SIGQUIT) is not signal.SIG_DFL  # still guarded


@pytest.mark.slow
@pytest.mark.parametrize(("sig", "code"), HANGUPS, ids=["sighup", "sigquit"])
def test_a_hangup_to_a_library_script_stops_and_closes_the_robot(tcp_mock, sig, code):
    url, bot = tcp_mock("p2os")
    proc = _run_until_moving(url, "with")
    try:
        wait_for(lambda: bot.wheel_speeds[0] > 0.1, 5.0, "the mock to drive")
        proc.send_signal(sig)
        assert proc.wait(timeout=15) == code
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(5)
    wait_for(lambda: not bot.is_open, 3.0, "the mock to be closed")
    assert [c.name for c in list(bot.commands)[-4:]] == ["VEL", "RVEL", "ENABLE", "CLOSE"]
    wait_for(lambda: bot.wheel_speeds == (0.0, 0.0), 3.0, "the wheels to stop")


# `navfusion run` on SIGHUP/SIGQUIT: tests/cli/test_cli_run_realtime.py
# (test_a_signal_during_run_leaves_the_mock_stopped_and_closed, ids sighup and sigquit).
