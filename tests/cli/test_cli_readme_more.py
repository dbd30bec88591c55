"""The README's "More" commands, in the order written, against one `navfusion mock --pty` (and
the `--tcp ... --profile mobilesim` mock its next line starts): every one exits 0 and the paper
mission still reaches its goal after the drives and the teleop before it (issue 14, "Done when").
The lines that touch neither the served mocks nor the run's files (the simulator, the offline
tools) run beside them on one worker, in their order: the wall time is the real-time lines'.

Only what a test machine lacks is substituted, and said so in SUBSTITUTIONS: the robot's
/dev/ttyUSB0 is the mock's pty, MobileSim's 8101 a free port, the CAN bus python-can's virtual
one, the sweep one world and one method (the full line is 600 runs; tests/sweep runs it), and
the video `flow` reads a few rendered frames."""

from __future__ import annotations

import shlex
import signal
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from tests.cli.pty_session import NAVFUSION, ROOT, PtySession, env

pytestmark = [pytest.mark.pty, pytest.mark.tcp, pytest.mark.slow]

README = (ROOT / "README.md").read_text(encoding="utf-8")

SUBSTITUTIONS = (
    ("--interface socketcan --channel can0", "--interface virtual --channel readme-test"),
    ("--seeds 3 --out sw", "--seeds 1 --count 1 --methods dif --jobs 1 --out sw"),
    ("flow drive.mp4", "flow drive.avi"),  # the user's video: 8 rendered frames (_video)
)


def _video(path: Path) -> None:
    """A short corridor drive as the camera sees it (the mock's renderer), for `flow`."""
    import cv2
    import numpy as np

    from firmware_mock.camera import render
    from tests.vision.vision_rig import CAM, corridor

    w = corridor()
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10, (160, 120), False)
    for k in range(8):  # 0.4 m/s
        vw.write(np.clip(render(w, 0.04 * k, 0.4, 0.0, CAM), 0, 255).astype(np.uint8))
    vw.release()


def more_commands() -> list[str]:
    """The command lines of the README's "More" block, comments stripped, in order."""
    block = README.split("## More", 1)[1].split("```", 2)[1]
    return [ln.split("  #", 1)[0].strip() for ln in block.splitlines()
            if ln.startswith("navfusion ")]


def _start(args: list[str], cwd: Path) -> tuple[subprocess.Popen, str]:
    p = subprocess.Popen([*NAVFUSION, *args], cwd=cwd, env=env(), stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    first = p.stdout.readline().split()
    assert first, f"no first line from {args}: {p.stderr.read() if p.poll() is not None else ''}"
    return p, first[-1]


def _run(args: list[str], cwd: Path, line: str) -> str:
    r = subprocess.run([*NAVFUSION, *args], cwd=cwd, env=env(), capture_output=True, text=True,
                       timeout=400)
    assert r.returncode == 0, (line, r.stdout[-2000:], r.stderr[-2000:])
    if args[0] == "run":
        assert "goal_reached" in r.stdout, r.stdout[-2000:]
    return args[0]


RUN_OUTPUTS = ("run.jsonl", "capture.p2w", "run.png")
"""What the README's `run` line writes and later lines read."""


def needs_the_robot(line: str, args: list[str], tty: str, hostport: str) -> bool:
    """True for a line that talks to the served mocks, serves one, or reads what `run` wrote:
    those run one after the other in the README's order (the robot's state carries over);
    the others (the simulator, offline tools, the in-process mock) run beside them, in order."""
    return (args[0] in ("mock", "teleop", "run") or tty in line or hostport in line
            or any(name in line for name in RUN_OUTPUTS))


@pytest.mark.timeout(400)  # real time: the paper mission and the mocks, ~1.5 min alone
def test_the_readme_more_commands_run_in_order_and_the_paper_mission_arrives(tmp_path):
    cmds = more_commands()
    assert cmds[0] == "navfusion mock --pty"
    assert cmds[1].startswith("navfusion mock --tcp 127.0.0.1:8101")
    # the README's relative paths are from the source tree: the same names in a scratch dir
    for name in ("missions", "tests"):
        (tmp_path / name).symlink_to(ROOT / name)
    _video(tmp_path / "drive.avi")
    pty_mock, tty = _start(shlex.split(cmds[0])[1:], tmp_path)
    tcp_mock, hostport = _start(
        [a if a != "127.0.0.1:8101" else "127.0.0.1:0" for a in shlex.split(cmds[1])[1:]],
        tmp_path)
    ran = []
    servers = [pty_mock, tcp_mock]
    # one worker: the offline lines keep their order too, beside the real-time robot lines
    offline = ThreadPoolExecutor(max_workers=1)
    beside = []
    try:
        for line in cmds[2:]:
            line = line.replace("/dev/ttyUSB0", tty).replace("127.0.0.1:8101", hostport)
            for a, b in SUBSTITUTIONS:
                line = line.replace(a, b)
            args = shlex.split(line)[1:]
            if not needs_the_robot(line, args, tty, hostport):
                beside.append(offline.submit(_run, args, tmp_path, line))
                continue
            if args[0] == "mock":  # another mock (on a map): a server, it runs till the end
                servers.append(_start(args, tmp_path)[0])
                ran.append(args[0])
                continue
            if args[0] == "teleop":
                s = PtySession([*NAVFUSION, *args], cwd=tmp_path)
                try:
                    s.expect(r"sonar m front")
                    s.send(b"q")
                    assert s.wait() == 0, s.text[-1500:]
                finally:
                    s.close()
                ran.append(args[0])
                continue
            ran.append(_run(args, tmp_path, line))
        ran += [f.result() for f in beside]  # an offline line's failure is raised here
        assert (tmp_path / "run.png").stat().st_size > 10_000
        assert ran.count("drive") == 2
        assert {"info", "teleop", "validate", "run", "sim", "laws", "plot", "decode", "worlds",
                "sweep", "can-monitor", "map"} <= set(ran)
    finally:
        offline.shutdown(wait=True, cancel_futures=True)
        for p in servers:
            p.send_signal(signal.SIGTERM)
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(5)


def test_the_robot_lines_are_told_from_the_offline_ones():
    tty, hostport = "/dev/pts/9", "127.0.0.1:4242"
    robot, beside = [], []
    for line in more_commands()[2:]:
        line = line.replace("/dev/ttyUSB0", tty).replace("127.0.0.1:8101", hostport)
        args = shlex.split(line)[1:]
        (robot if needs_the_robot(line, args, tty, hostport) else beside).append(args[0])
    assert robot[:4] == ["info", "drive", "teleop", "run"]  # the mission after drive, teleop
    assert {"plot", "mock"} <= set(robot)  # plot reads run.jsonl; the map mock serves
    assert "decode" in robot  # capture.p2w, which run wrote
    assert "decode" in beside  # the shipped capture
    assert {"sim", "sweep", "worlds", "validate", "laws", "can-monitor"} <= set(beside)
