"""`navfusion run` against a simulator over TCP (the mock's mobilesim profile on 127.0.0.1, as
MobileSim on port 8101): the robot is placed at the mission's start pose with SIM_SET_POSE, the
log's true_pose comes from the simulator's SIMSTAT packets, the model follows the SYNC2
subclass, and a real robot gets SETO and never a simulator command.
"""

from __future__ import annotations

import json
import math
import threading
from dataclasses import replace

import pytest
from click.testing import CliRunner

from cli.main import cli
from firmware_mock import MockRobot, serve_tcp
from firmware_mock.profiles import P2OS, register_profile
from firmware_mock.world import Pose
from p2dx.protocol.commands import Cmd

pytestmark = pytest.mark.tcp

MISSION = """\
mission: short
robot: {port: mock, baud: 9600}
world: empty
start: {x: 1, y: 2, heading_deg: 90}
goal: {x: 1, y: 3, tolerance: 0.3}
limits: {max_speed: 0.5, timeout_s: 30}
"""

REAL = replace(P2OS, name="p2os-real-test", sim_commands=False, serial="REAL-0001")
"""A Pioneer that knows no simulator command (and does not claim to be a simulator)."""


@pytest.fixture
def served():
    """Serve a MockRobot on 127.0.0.1 (a free port); yields (robot, socket:// port)."""
    stop = threading.Event()
    threads = []

    def start(robot: MockRobot) -> str:
        ready, where = threading.Event(), {}

        def on_event(kind: str, detail: str) -> None:
            if kind == "listening":
                where["port"] = int(detail.rsplit(":", 1)[1])
                ready.set()

        th = threading.Thread(target=serve_tcp, args=(robot, "127.0.0.1", 0, stop, on_event),
                              daemon=True)
        th.start()
        threads.append(th)
        assert ready.wait(5.0), "the mock did not start listening"
        return f"socket://127.0.0.1:{where['port']}"

    yield start
    stop.set()
    for th in threads:
        th.join(5.0)


def _run(tmp_path, port: str, *extra: str):
    mission = tmp_path / "m.yaml"
    mission.write_text(MISSION)
    log = tmp_path / "run.jsonl"
    res = CliRunner().invoke(cli, ["run", str(mission), "--port", port, "--log", str(log),
                                   *extra])
    recs = [json.loads(ln) for ln in log.read_text().splitlines()] if log.exists() else []
    return res, recs


def test_run_on_a_simulator_places_the_robot_and_logs_true_pose_from_simstat(tmp_path, served):
    # the robot stands where a previous `drive` left it, not at the mission's start
    robot = MockRobot("empty", "mobilesim", paced=False, start=Pose(0.5, 0.3, 0.5))
    res, recs = _run(tmp_path, served(robot))
    assert res.exit_code == 0, res.output
    head = recs[0]
    assert head["placement"] == "sim_set_pose"
    assert head["simulator"] == "MobileSim"
    assert head["placed"] is True
    assert "SIMSTAT" in head["frame"]
    assert head["params"]["model"] == "p3dx"  # model: auto -> the subclass MobileSim reports
    assert "model_warning" not in head
    cycles = [r for r in recs if r["type"] == "cycle"]
    assert all("true_pose" in c for c in cycles)  # a socket:// port: the truth is SIMSTAT's
    x, y, th = cycles[0]["true_pose"]
    assert (x, y) == pytest.approx((1.0, 2.0), abs=0.005)  # placed at the start, not (0.5, 0.3)
    assert th == pytest.approx(math.pi / 2, abs=math.radians(1))
    end = robot.true_pose  # the simulator's own last word agrees with the log (1 mm, 1 deg)
    assert cycles[-1]["true_pose"][:2] == pytest.approx([end.x, end.y], abs=0.05)
    assert math.hypot(cycles[-1]["true_pose"][0] - 1.0, cycles[-1]["true_pose"][1] - 3.0) < 0.3
    sent = [c.cmd for c in robot.commands]
    assert Cmd.SIM_SET_POSE in sent
    assert sent.index(Cmd.SIM_SET_POSE) < sent.index(Cmd.ENABLE)  # placed before any motion


def test_a_forced_model_the_robot_contradicts_is_warned_in_the_output_and_the_log(
        tmp_path, served):
    robot = MockRobot("empty", "mobilesim", paced=False)
    res, recs = _run(tmp_path, served(robot), "--model", "p2dx")
    assert res.exit_code == 0, res.output
    assert "model_mismatch: the mission forces model p2dx but the robot reports subclass " \
        "p3dx" in res.output
    assert recs[0]["params"]["model"] == "p2dx"
    assert "reports subclass p3dx" in recs[0]["model_warning"]
    assert any(r.get("kind") == "model_mismatch" for r in recs if r["type"] == "event")


def test_a_real_robot_gets_seto_and_never_a_simulator_command(tmp_path, served):
    register_profile(REAL, replace=True)
    robot = MockRobot("empty", REAL, paced=False, start=Pose(0.5, 0.3, 0.5))
    res, recs = _run(tmp_path, served(robot))
    assert res.exit_code == 0, res.output
    head = recs[0]
    assert head["placement"] == "seto"
    assert head["simulator"] is None
    assert "where the robot stood" in head["frame"]
    sent = {c.cmd for c in robot.commands}
    assert Cmd.SETO in sent
    assert not sent & {Cmd.SIM_STAT, Cmd.SIM_SET_POSE, Cmd.SIM_RESET}
    assert robot.counters.unknown_commands == 0
    assert not any("true_pose" in r for r in recs if r["type"] == "cycle")


@pytest.mark.slow
@pytest.mark.pty
def test_after_a_drive_the_next_run_on_the_pty_mock_starts_at_the_mission_start(tmp_path):
    """The README's order: `mock --pty`, `drive` (the robot ends 0.5 m away, turned ~29 deg),
    then `run`: the mock is moved back to the mission's start before the run begins."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    env = {**os.environ, "PYTHONPATH": str(root) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    nav = [sys.executable, "-c", "from cli.main import cli; cli()"]
    mock = subprocess.Popen([*nav, "mock", "--pty", "--world", "empty"], cwd=root, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        tty = mock.stdout.readline().split()[-1]
        drive = subprocess.run([*nav, "drive", "--port", tty, "--speed", "0.2", "--turn-rate",
                                "10", "--for", "3"], env=env, capture_output=True, text=True,
                               timeout=60)
        assert drive.returncode == 0, drive.stdout + drive.stderr
        log = tmp_path / "run.jsonl"
        run = subprocess.run([*nav, "run", "paper", "--port", tty, "--goal", "0.6,0,0.2",
                              "--log", str(log), "-q"], env=env, capture_output=True, text=True,
                             timeout=90)
        assert run.returncode == 0, run.stdout + run.stderr
        head = json.loads(log.read_text().splitlines()[0])
        assert head["placement"] == "sim_set_pose"
        assert head["placed"] is True  # a SIMSTAT showed it at (0, 0, 0) before the motors
        assert head["simstat"].startswith("off: a 9600-baud serial line")
    finally:
        mock.terminate()
        out, _ = mock.communicate(timeout=10)
    opens = [ln for ln in out.splitlines() if ln.startswith("open; robot at")]
    assert opens[-1] != opens[0]  # the run's session saw the robot where the drive left it


def test_info_on_a_simulator_shows_the_true_pose(served):
    robot = MockRobot("empty", "mobilesim", paced=False, start=Pose(1.0, 2.0, math.radians(29)))
    port = served(robot)
    res = CliRunner().invoke(cli, ["info", "--port", port])
    assert res.exit_code == 0, res.output
    assert ("simulator: MobileSim: true pose x=1.000 m  y=2.000 m  heading=29 deg (map frame)"
            in res.output.splitlines())
    res = CliRunner().invoke(cli, ["info", "--port", port, "--json"])  # a second session
    out = json.loads(res.stdout)
    assert out["simulator"] == "MobileSim"
    assert out["true_pose"] == pytest.approx([1.0, 2.0, math.radians(29)])


@pytest.mark.slow
def test_run_to_a_named_goal_on_a_map_over_tcp_ends_at_the_place_by_simstat(tmp_path, served):
    """Issue 15's end to end: the mock's mobilesim profile on the office map over TCP, `run
    office --goal room1`: placed at the map's home, the true pose from SIMSTAT (the map frame)
    ends within the place's tolerance."""
    from firmware_mock.aria_map import load_map, map_path, map_world

    amap = load_map(map_path("office"))
    robot = MockRobot(map_world(amap), "mobilesim", paced=False, start=Pose(5.0, 7.5, 1.0))
    log = tmp_path / "office.jsonl"
    res = CliRunner().invoke(cli, ["run", "office", "--goal", "room1,0.3", "--port",
                                   served(robot), "--log", str(log)])
    assert res.exit_code == 0, res.output
    recs = [json.loads(ln) for ln in log.read_text().splitlines()]
    head = recs[0]
    assert head["placement"] == "sim_set_pose"
    assert head["placed"] is True
    cycles = [r for r in recs if r["type"] == "cycle"]
    assert all("true_pose" in c for c in cycles)
    hx, hy, _ = amap.home_pose()
    assert cycles[0]["true_pose"][:2] == pytest.approx([hx, hy], abs=0.01)  # the map's home
    room = amap.places()["room1"]
    x, y, _ = cycles[-1]["true_pose"]
    assert math.hypot(x - room.x, y - room.y) <= 0.3 + 0.05  # SIMSTAT: mm, whole degrees
    assert robot.counters.collisions == 0
