"""The README's "More" commands, in the order written, against one `navfusion mock --pty` (and
the `--tcp ... --profile mobilesim` mock its next line starts): every one exits 0 and the paper
mission still reaches its goal after the drives and the teleop before it (issue 14, "Done when").

Only what a test machine lacks is substituted, and said so in SUBSTITUTIONS: the robot's
/dev/ttyUSB0 is the mock's pty, MobileSim's 8101 a free port, the CAN bus python-can's virtual
one, and the sweep one world and one method (the full line is 600 runs; tests/sweep runs it)."""

from __future__ import annotations

import shlex
import signal
import subprocess
from pathlib import Path

import pytest

from tests.cli.pty_session import NAVFUSION, ROOT, PtySession, env

pytestmark = [pytest.mark.pty, pytest.mark.tcp, pytest.mark.slow]

README = (ROOT / "README.md").read_text(encoding="utf-8")

SUBSTITUTIONS = (
    ("--interface socketcan --channel can0", "--interface virtual --channel readme-test"),
    ("--seeds 3 --out sw", "--seeds 1 --count 1 --methods dif --jobs 1 --out sw"),
)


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


@pytest.mark.timeout(400)  # real time: the paper mission and the mocks, ~2 min alone
def test_the_readme_more_commands_run_in_order_and_the_paper_mission_arrives(tmp_path):
    cmds = more_commands()
    assert cmds[0] == "navfusion mock --pty"
    assert cmds[1].startswith("navfusion mock --tcp 127.0.0.1:8101")
    # the README's relative paths are from the source tree: the same names in a scratch dir
    for name in ("missions", "tests"):
        (tmp_path / name).symlink_to(ROOT / name)
    pty_mock, tty = _start(shlex.split(cmds[0])[1:], tmp_path)
    tcp_mock, hostport = _start(
        [a if a != "127.0.0.1:8101" else "127.0.0.1:0" for a in shlex.split(cmds[1])[1:]],
        tmp_path)
    ran = []
    servers = [pty_mock, tcp_mock]
    try:
        for line in cmds[2:]:
            line = line.replace("/dev/ttyUSB0", tty).replace("127.0.0.1:8101", hostport)
            for a, b in SUBSTITUTIONS:
                line = line.replace(a, b)
            args = shlex.split(line)[1:]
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
            r = subprocess.run([*NAVFUSION, *args], cwd=tmp_path, env=env(),
                               capture_output=True, text=True, timeout=400)
            assert r.returncode == 0, (line, r.stdout[-2000:], r.stderr[-2000:])
            if args[0] == "run":
                assert "goal_reached" in r.stdout, r.stdout[-2000:]
            ran.append(args[0])
        assert (tmp_path / "run.png").stat().st_size > 10_000
        assert ran.count("drive") == 2
        assert {"info", "teleop", "validate", "run", "sim", "laws", "plot", "decode", "worlds",
                "sweep", "can-monitor"} <= set(ran)
    finally:
        for p in servers:
            p.send_signal(signal.SIGTERM)
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(5)
