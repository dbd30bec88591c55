"""`navfusion teleop` through a real pty: keys drive the robot, the screen shows it, every way
out (q, Ctrl-C, the dead-man, a lost link) stops the robot and restores the terminal."""

from __future__ import annotations

import re
import signal
import subprocess

import pytest

from tests.cli.pty_session import NAVFUSION, ROOT, PtySession, env

pytestmark = [pytest.mark.pty, pytest.mark.slow]

UP, LEFT = b"\x1b[A", b"\x1b[D"


@pytest.fixture
def session_factory():
    made: list[PtySession] = []

    def make(*args: str) -> PtySession:
        s = PtySession([*NAVFUSION, *args])
        made.append(s)
        return s

    yield make
    for s in made:
        s.close()


def test_arrow_keys_drive_the_mock_and_q_stops_it_and_restores_the_terminal(session_factory):
    s = session_factory("teleop", "--port", "mock:mobilesim")
    s.expect(r"sonar m front")
    assert "p3dx parameters" in s.text  # the MobileSim profile reports a p3dx
    assert "battery" in s.text
    mark = len(s.text)
    s.send(UP + UP + b"w" + LEFT)  # three speed steps (arrow and WASD alike), one turn step
    s.expect(r"sent   v \+0\.150 m/s  turn  \+10\.0 deg/s", since=mark)
    s.send(b"w")  # keep the dead-man happy while it speeds up
    s.expect(r"robot  v \+0\.1\d\d m/s", since=mark)  # the robot really moves
    s.send(b"q")
    assert s.wait() == 0, s.text[-1500:]
    assert "teleop ended: robot stopped" in s.text
    assert s.attrs_now() == s.attrs_before  # echo and line mode back as they were
    assert s.text.rstrip().endswith("(odometry)")
    assert "\x1b[?25h" in s.text  # the cursor shown again


def test_the_dead_man_stops_the_robot_when_no_key_comes(session_factory):
    s = session_factory("teleop", "--port", "mock", "--deadman", "0.5")
    s.expect(r"sonar m front")
    mark = len(s.text)
    s.send(b"ww")
    s.expect(r"sent   v \+0\.100", since=mark)
    m = s.expect(r"dead-man: stopped", since=mark)
    # after the dead-man, the command on the wire is zero while the asked one is still shown
    s.expect(r"asked  v \+0\.100 .*dead-man: stopped \(press a key\)\s+sent   v \+0\.000",
             since=m.start())
    s.send(b" q")
    assert s.wait() == 0


def test_ctrl_c_typed_in_the_terminal_stops_the_robot_and_restores_it(session_factory):
    s = session_factory("teleop", "--port", "mock")
    s.expect(r"sonar m front")
    s.send(b"w")
    s.expect(r"sent   v \+0\.050")
    s.send(b"\x03")  # the line discipline turns it into SIGINT (cbreak keeps ISIG)
    assert s.wait() == 130, s.text[-1500:]
    assert "interrupted: robot stopped" in s.text
    assert s.attrs_now() == s.attrs_before


def test_the_safety_filter_stops_the_robot_before_a_wall_the_operator_drives_at(session_factory):
    # the paper world's room: the east wall (x = 17 m) 1.6 m ahead, nothing else near
    s = session_factory("teleop", "--port", "mock://?world=paper&x=15.4&y=3&theta=0",
                        "--max-speed", "0.4")
    s.expect(r"sonar m front")
    s.send(b"wwwwwwww")  # ask 0.4 m/s straight at the wall
    for _ in range(200):  # the operator holds the key: one more 'w' per screen
        mark = len(s.text)
        s.send(b"w")
        s.expect(r"steps ", since=mark)
        if re.search(r"safety (slowed|braking)", s.text[mark:]):
            break
    else:
        raise AssertionError("the safety filter never acted:\n" + s.text[-1500:])
    for _ in range(100):  # still asking: it must come to a stop short of the wall
        mark = len(s.text)
        s.send(b"w")
        m = s.expect(r"robot  v (\S+) m/s.*\s+pose   x (\S+) m", since=mark)
        if abs(float(m.group(1))) < 0.005:
            break
    else:
        raise AssertionError("the robot never stopped:\n" + s.text[-1500:])
    # odometry starts at 0 where the wall is 1.6 m ahead; the robot's front is ~0.26 m out
    assert float(m.group(2)) < 1.6 - 0.26
    s.send(b"q")
    assert s.wait() == 0
    assert "BUMPER" not in s.text
    assert "STALL" not in s.text


def test_a_lost_link_ends_teleop_with_exit_5_the_terminal_restored(session_factory):
    mock = subprocess.Popen([*NAVFUSION, "mock", "--pty", "--world", "empty"], cwd=ROOT,
                            env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        first = mock.stdout.readline().split()
        assert first, "no first line from the mock"
        assert first[0] == "pty", first
        s = session_factory("teleop", "--port", first[-1])
        s.expect(r"sonar m front")
        mock.send_signal(signal.SIGTERM)
        mock.wait(10)
        assert s.wait(30) == 5, s.text[-1500:]
        assert s.attrs_now() == s.attrs_before
        assert "Error:" in s.text
    finally:
        if mock.poll() is None:
            mock.kill()
            mock.wait(5)


def test_teleop_refuses_without_a_terminal():
    r = subprocess.run([*NAVFUSION, "teleop", "--port", "mock"], cwd=ROOT, env=env(),
                       stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=30)
    assert r.returncode == 2
    assert "stdin is not a tty" in r.stderr
