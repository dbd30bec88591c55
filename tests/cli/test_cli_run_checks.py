"""`navfusion run` before anything moves: where the port comes from (P2DX_PORT never beats the
mission file), unwritable --log / --capture paths fail before a byte is sent, and the CLI's
plumbing (strict command imports, `laws` uses the library's description)."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from click.testing import CliRunner

from cli.main import cli
from navfusion.laws import describe_laws

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def listener():
    """A TCP server on 127.0.0.1 that nobody should connect to; yields (socket, url)."""
    srv = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)
    srv.settimeout(0.3)
    try:
        yield srv, f"socket://127.0.0.1:{srv.getsockname()[1]}"
    finally:
        srv.close()


def _nobody_connected(srv: socket.socket) -> bool:
    try:
        conn, _ = srv.accept()
    except TimeoutError:
        return True
    conn.close()
    return False


def _mission(tmp_path: Path, robot: str) -> Path:
    p = tmp_path / "m.yaml"
    p.write_text(f"mission: near\n{robot}goal: {{x: 0.3, y: 0, tolerance: 0.15}}\n"
                 "world: empty\n")
    return p


# ------------------------------------------------------------------ port precedence


@pytest.mark.slow
def test_p2dx_port_does_not_override_the_files_port_mock(tmp_path, listener):
    srv, url = listener
    p = _mission(tmp_path, "robot: {port: mock}\n")
    log = tmp_path / "r.jsonl"
    r = CliRunner().invoke(cli, ["run", str(p), "--log", str(log)], env={"P2DX_PORT": url})
    assert r.exit_code == 0, r.output
    assert _nobody_connected(srv)  # the robot P2DX_PORT points at was never contacted
    header = json.loads(log.read_text().splitlines()[0])
    assert header["port_source"] == "robot.port in the mission file"
    assert header["mission_data"]["robot"]["port"] == "mock"
    assert f"P2DX_PORT={url} is not used" in r.output


def test_print_mission_says_where_the_port_came_from(tmp_path):
    env = {"P2DX_PORT": "/dev/ttyUSB9"}
    with_port = _mission(tmp_path, "robot: {port: mock}\n")
    r = CliRunner().invoke(cli, ["run", str(with_port), "--print-mission"], env=env)
    assert r.exit_code == 0, r.output
    assert yaml.safe_load(r.stdout)["robot"]["port"] == "mock"
    assert "# robot.port mock: from robot.port in the mission file" in r.output
    assert "/dev/ttyUSB9" not in r.output.replace("P2DX_PORT=/dev/ttyUSB9", "")
    # the flag beats the file
    r = CliRunner().invoke(cli, ["run", str(with_port), "--port", "/dev/ttyS7",
                                 "--print-mission"], env=env)
    assert "# robot.port /dev/ttyS7: from --port" in r.output
    # no port in the file: the default (mock), still not the environment
    no_port = tmp_path / "n.yaml"
    no_port.write_text("mission: n\ngoal: {x: 1, y: 0}\n")
    r = CliRunner().invoke(cli, ["run", str(no_port), "--print-mission"], env=env)
    assert "# robot.port mock: from default (the mission file has no robot.port)" in r.output


# ------------------------------------------------------------------ outputs checked first


@pytest.mark.parametrize("opt", ["--log", "--capture"])
def test_an_unwritable_log_or_capture_fails_before_connecting(listener, opt):
    srv, url = listener
    bad = "/proc/nope/x.jsonl"
    r = CliRunner().invoke(cli, ["run", "paper", "--port", url, opt, bad])
    assert r.exit_code == 2, r.output
    assert f"Error: {opt} {bad}: cannot write" in r.output
    assert _nobody_connected(srv)  # not one byte reached the robot


def test_a_failed_connection_leaves_no_empty_log_behind(tmp_path):
    log = tmp_path / "sub" / "never.jsonl"
    r = CliRunner().invoke(cli, ["run", "paper", "--port", str(tmp_path / "no-tty"),
                                 "--log", str(log)])
    assert r.exit_code == 3, r.output
    assert not log.exists()


# ------------------------------------------------------------------ plumbing


def test_laws_prints_the_librarys_description():
    r = CliRunner().invoke(cli, ["laws"])
    assert r.exit_code == 0
    assert r.output.startswith(describe_laws() + "\n")
    assert "avoid      inverse_distance (default), distance" in r.output


def test_a_missing_command_module_is_an_import_error_not_a_missing_command():
    code = ("import sys; sys.modules['cli.mock_cmd'] = None\n"
            "import cli.main")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                       timeout=60)
    assert r.returncode != 0
    assert "ImportError" in r.stderr or "ModuleNotFoundError" in r.stderr
