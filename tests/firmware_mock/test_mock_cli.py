# ruff: noqa: PT018
"""`navfusion mock`: --tcp forms, loopback by default, bad input exits 2 with one line."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

import firmware_mock
from cli.main import cli
from cli.mock_cmd import parse_tcp
from tests.firmware_mock.fm_wire import H

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize(
    ("spec", "want"),
    [
        ("8101", ("127.0.0.1", 8101)),
        (":8101", ("127.0.0.1", 8101)),
        ("127.0.0.1:8101", ("127.0.0.1", 8101)),
        ("localhost:0", ("localhost", 0)),
        ("0.0.0.0:8101", ("0.0.0.0", 8101)),
    ],
)
def test_parse_tcp_forms(spec, want):
    assert parse_tcp(spec) == want


@pytest.fixture
def served(monkeypatch):
    """Replace serve_tcp/serve_pty with recorders (nothing listens)."""
    calls = []
    monkeypatch.setattr(firmware_mock, "serve_tcp",
                        lambda robot, host, port, stop, on_event: calls.append((host, port)))
    monkeypatch.setattr(firmware_mock, "serve_pty", lambda *a: calls.append(("pty",)))
    return calls


def _invoke(*args):
    return CliRunner().invoke(cli, ["mock", *args])


@pytest.mark.parametrize("spec", ["8101", ":8101"])
def test_tcp_without_host_listens_on_loopback(served, spec):
    r = _invoke("--tcp", spec, "--world", "empty")
    assert r.exit_code == 0, r.output
    assert served == [("127.0.0.1", 8101)]
    assert r.stderr == ""


def test_non_loopback_host_is_refused_without_allow_remote(served):
    r = _invoke("--tcp", "0.0.0.0:8101")
    assert r.exit_code == 2 and served == []
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "0.0.0.0" in lines[0] and "--allow-remote" in lines[0]


def test_allow_remote_serves_and_warns_that_the_robot_is_reachable(served):
    r = _invoke("--tcp", "0.0.0.0:8101", "--allow-remote")
    assert r.exit_code == 0, r.output
    assert served == [("0.0.0.0", 8101)]
    assert "reachable from the network" in r.stderr


@pytest.mark.parametrize("spec", ["host:", "127.0.0.1:99999", "abc", "1.2.3.4:x"])
def test_bad_tcp_spec_exits_2_with_one_line(served, spec):
    r = _invoke("--tcp", spec)
    assert r.exit_code == 2 and served == []
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_unknown_world_exits_2_with_one_line_naming_it(served):
    r = _invoke("--tcp", "0", "--world", "nope")
    assert r.exit_code == 2 and served == []
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "nope" in lines[0] and "paper" in lines[0]  # the built-in names


def test_bad_world_file_exits_2_with_file_and_line(served, tmp_path):
    p = tmp_path / "w.yaml"
    p.write_text("walls:\n  - [[0, 0], [1, 0]]\n  - [[0, 0], [0, 0]]\n")
    r = _invoke("--pty", "--world", str(p))
    assert r.exit_code == 2 and served == []
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and f"{p}:3:" in lines[0], lines


def test_world_that_is_a_directory_exits_2(served, tmp_path):
    r = _invoke("--pty", "--world", str(tmp_path))
    assert r.exit_code == 2 and served == []
    assert len(r.stderr.strip().splitlines()) == 1


@pytest.mark.slow
@pytest.mark.tcp
def test_mock_tcp_port_only_serves_on_127_0_0_1():
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    p = subprocess.Popen(
        [sys.executable, "-c", "from cli.main import cli; cli()", "mock", "--tcp", "0",
         "--world", "empty"],
        cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        first = p.stdout.readline().split()
        assert first[:1] == ["tcp"], first
        host, port = first[1].rsplit(":", 1)
        assert host == "127.0.0.1"
        with socket.create_connection((host, int(port)), timeout=5) as c:
            c.settimeout(5)
            c.sendall(H("FA FB 03 00 00 00"))
            got = b""
            while len(got) < 6:
                chunk = c.recv(64)
                assert chunk, "mock closed the connection"
                got += chunk
            assert got[:6] == H("FA FB 03 00 00 00")
    finally:
        p.send_signal(signal.SIGTERM)
        try:
            rc = p.wait(10)
        except subprocess.TimeoutExpired:
            p.kill()
            raise
    assert rc == 0


def test_each_new_connection_prints_where_the_robot_is(monkeypatch):
    """After a `drive` the robot is elsewhere: the next client's line says where (world frame)."""
    import math

    from firmware_mock.world import Pose

    def serve(robot, host, port, stop, on_event):
        on_event("listening", f"tcp {host}:{port}")
        on_event("connect", "127.0.0.1:40001")
        robot.drive.place(Pose(0.5, -0.3, math.radians(29)))  # what the first client did
        on_event("disconnect", "127.0.0.1:40001 (client closed)")
        on_event("connect", "127.0.0.1:40002")
        on_event("open", "")  # a new session on the same connection (a pty): said again

    monkeypatch.setattr(firmware_mock, "serve_tcp", serve)
    r = _invoke("--tcp", "8101", "--world", "empty")
    assert r.exit_code == 0, r.output
    lines = r.output.splitlines()
    assert lines[1] == ("connect 127.0.0.1:40001; robot at x 0.00 m, y 0.00 m, heading 0.0 deg "
                        "(world frame)")
    assert lines[3] == ("connect 127.0.0.1:40002; robot at x 0.50 m, y -0.30 m, heading 29.0 deg "
                        "(world frame)")
    assert lines[4] == "open; robot at x 0.50 m, y -0.30 m, heading 29.0 deg (world frame)"
