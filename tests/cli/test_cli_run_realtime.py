"""`navfusion run` in real time: hardware-in-the-loop over a pty, the in-process mock, Ctrl-C."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from cli.main import cli
from tests.helpers import wait_for

ROOT = Path(__file__).resolve().parents[2]
NAVFUSION = [sys.executable, "-c", "from cli.main import cli; cli()"]

pytestmark = pytest.mark.pty


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


@pytest.mark.slow
def test_run_over_a_pty_against_navfusion_mock_reaches_a_near_goal(tmp_path):
    mock = subprocess.Popen(
        [*NAVFUSION, "mock", "--pty", "--world", "empty"], cwd=ROOT, env=_env(),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        first = mock.stdout.readline().split()
        assert first, "no first line from the mock"
        assert first[0] == "pty", first
        tty = first[-1]
        log = tmp_path / "hil.jsonl"
        run = subprocess.run(
            [*NAVFUSION, "run", "paper", "--port", tty, "--goal", "0.5,0,0.15", "--log", str(log)],
            cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=60,
        )
        assert run.returncode == 0, run.stdout + run.stderr
        assert "goal_reached" in run.stdout
        recs = [json.loads(ln) for ln in log.read_text().splitlines()]
        assert recs[0]["type"] == "header"
        assert recs[0]["robot"]["name"] == "navfusion-mock"
        assert recs[-1]["type"] == "summary"
        assert recs[-1]["outcome"] == "goal_reached"
        cycles = [r for r in recs if r["type"] == "cycle"]
        assert "true_pose" not in cycles[0]  # a real port: odometry only
        # real time, one cycle per SIP: consecutive SIP numbers (seq wraps at 2**16 in the
        # worst case, so compare modulo), and the mean period over all cycles near the
        # mock's 100 ms. The band is wide on purpose: a loaded CI machine delays the mock's
        # timer and the client, but never makes the mean period fall far below 100 ms.
        assert len(cycles) >= 5
        steps = {(b["seq"] - a["seq"]) % 65536 for a, b in zip(cycles, cycles[1:], strict=False)}
        assert steps <= {1, 2}, steps  # at most an occasional SIP dropped, never a burst
        mean_dt = (cycles[-1]["clock_t"] - cycles[0]["clock_t"]) / (len(cycles) - 1)
        assert 0.07 < mean_dt < 0.3, mean_dt
    finally:
        mock.send_signal(signal.SIGTERM)
        try:
            mock.wait(5)
        except subprocess.TimeoutExpired:
            mock.kill()


@pytest.mark.slow
def test_run_with_port_mock_uses_the_in_process_mock_in_real_time(tmp_path):
    log = tmp_path / "m.jsonl"
    t0 = time.monotonic()
    r = CliRunner().invoke(cli, ["run", "paper", "--port", "mock", "--goal", "0.5,0.1,0.15",
                                 "--log", str(log)])
    wall = time.monotonic() - t0
    assert r.exit_code == 0, r.output
    recs = [json.loads(ln) for ln in log.read_text().splitlines()]
    assert recs[-1]["outcome"] == "goal_reached"
    assert all("true_pose" in c for c in recs if c["type"] == "cycle")
    assert wall >= recs[-1]["time_s"]  # not faster than real time
    # not a terminal: plain progress lines with distance, speed and information shares
    prog = [ln for ln in r.output.splitlines() if "dist" in ln and "info(w):" in ln]
    assert prog
    assert "goal" in prog[0]


@pytest.mark.slow
def test_run_on_a_mock_url_goes_the_same_way_as_any_port(tmp_path):
    """``mock://`` is opened like any other port; the mission's world and start pose reach
    the mock, and the truth it tells (SimulatedTransport) is in the log."""
    log = tmp_path / "u.jsonl"
    r = CliRunner().invoke(cli, ["run", "paper", "--port", "mock://?profile=mobilesim&seed=3",
                                 "--goal", "0.5,0.1,0.15", "--log", str(log)])
    assert r.exit_code == 0, r.output
    recs = [json.loads(ln) for ln in log.read_text().splitlines()]
    head = recs[0]
    assert head["simulation"]["profile"] == "mobilesim"
    assert head["simulation"]["clock"] == "real time"
    assert head["simulation"]["seed"] == 3  # the URL's seed wins over the mission's
    assert head["world_geometry"]["name"] == "paper"  # the mission's world
    cycles = [c for c in recs if c["type"] == "cycle"]
    assert cycles
    assert all("true_pose" in c for c in cycles)
    assert recs[-1]["outcome"] == "goal_reached"


def test_run_exits_3_when_the_robot_cannot_be_reached(tmp_path):
    r = CliRunner().invoke(cli, ["run", "paper", "--port", str(tmp_path / "no-such-tty")])
    assert r.exit_code == 3
    assert "cannot open" in r.output


def _ignore_sigint() -> None:  # runs in the child before exec: a background job's SIGINT
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@pytest.mark.parametrize(
    ("sig", "preexec", "code", "detail"),
    [
        (signal.SIGINT, None, 130, "SIGINT"),
        (signal.SIGTERM, None, 143, "SIGTERM"),
        # started with SIGINT ignored (`navfusion run ... &` in a non-interactive shell)
        (signal.SIGINT, _ignore_sigint, 130, "SIGINT"),
        # the terminal or SSH session closed, or Ctrl-\ (issue 13 item 2)
        (signal.SIGHUP, None, 129, "SIGHUP"),
        (signal.SIGQUIT, None, 131, "SIGQUIT"),
    ],
    ids=["sigint", "sigterm", "sigint-inherited-ignored", "sighup", "sigquit"],
)
@pytest.mark.slow
def test_a_signal_during_run_leaves_the_mock_stopped_and_closed(tmp_path, sig, preexec, code,
                                                                detail):
    from firmware_mock import MockRobot, serve_pty

    robot = MockRobot("empty")
    stop = threading.Event()
    listening = threading.Event()
    where: list[str] = []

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
             "--log", str(tmp_path / "c.jsonl")],
            cwd=tmp_path, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            preexec_fn=preexec,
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
        wait_for(lambda: abs(robot.velocity[0]) < 1e-3 and abs(robot.velocity[1]) < 1e-3,
                 5, "the wheels to stop")
        recs = [json.loads(ln) for ln in (tmp_path / "c.jsonl").read_text().splitlines()]
        assert recs[-1]["type"] == "summary"
        assert recs[-1]["outcome"] == "interrupted"
        aborted = [r for r in recs if r.get("kind") == "aborted"]
        assert len(aborted) == 1
        assert aborted[0]["reason"] == "interrupted"
        assert aborted[0]["detail"] == detail
        assert "outcome:          interrupted" in out  # the summary was printed too
    finally:
        stop.set()
        server.join(5)
