"""Issue 13 item 2: SIGHUP (the terminal or SSH session closed) and SIGQUIT (Ctrl-\\) stop the
robot like SIGTERM: the stop sequence on the wire, exit 128 + signal, and for `navfusion run`
the log's `aborted` event and summary. Before, both killed the process with the robot driving
until the firmware watchdog."""

from __future__ import annotations

import json
import signal
import subprocess
import threading

import pytest

from p2dx.robot import Robot
from tests.cli.test_cli_run_realtime import NAVFUSION, _env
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


@pytest.mark.slow
@pytest.mark.parametrize(("sig", "code"), HANGUPS, ids=["sighup", "sigquit"])
def test_a_hangup_during_run_stops_the_mock_and_logs_aborted(tmp_path, sig, code):
    from firmware_mock import MockRobot, serve_pty

    robot = MockRobot("empty")
    stop = threading.Event()
    where: list[str] = []
    listening = threading.Event()

    def on_event(kind: str, detail: str) -> None:
        if kind == "listening":
            where.append(detail.split()[-1])
            listening.set()

    server = threading.Thread(target=serve_pty, args=(robot, None, stop, on_event), daemon=True)
    server.start()
    try:
        assert listening.wait(5)
        proc = subprocess.Popen(
            [*NAVFUSION, "run", "paper", "--port", where[0], "--goal", "20,0",
             "--log", str(tmp_path / "h.jsonl")],
            cwd=tmp_path, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )
        try:
            wait_for(lambda: robot.is_open and robot.motors_enabled
                     and robot.velocity[0] > 0.05, 20, "the robot to drive")
            proc.send_signal(sig)
            out, err = proc.communicate(timeout=20)
        finally:
            if proc.poll() is None:
                proc.kill()
        assert proc.returncode == code, out + err
        wait_for(lambda: not robot.is_open, 5, "CLOSE to reach the mock")
        assert not robot.motors_enabled
        wait_for(lambda: abs(robot.velocity[0]) < 1e-3, 5, "the wheels to stop")
        recs = [json.loads(ln) for ln in (tmp_path / "h.jsonl").read_text().splitlines()]
        assert recs[-1]["type"] == "summary"
        assert recs[-1]["outcome"] == "interrupted"
        (aborted,) = [r for r in recs if r.get("kind") == "aborted"]
        assert aborted["detail"] == signal.Signals(sig).name
    finally:
        stop.set()
        server.join(5)
