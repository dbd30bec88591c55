"""docs/mobilesim.md's walk-through without MobileSim (issue 14, "Done when"): the mock's
mobilesim profile on MobileSim's TCP port, driven by hand with `teleop` in a pty, then the
paper mission (to a nearer goal, 4 m ahead) from where the operator left the robot."""

from __future__ import annotations

import json
import re
import signal
import subprocess
import threading

import pytest

from tests.cli.pty_session import NAVFUSION, ROOT, PtySession, env
from tests.helpers import wait_for

pytestmark = [pytest.mark.pty, pytest.mark.tcp, pytest.mark.slow]


def _lines(stream, out: list[str]) -> None:
    for line in stream:
        out.append(line.rstrip("\n"))


@pytest.mark.timeout(300)  # real time: teleop, then the paper mission
def test_teleop_then_the_paper_mission_on_the_mobilesim_profile(tmp_path):
    mock = subprocess.Popen([*NAVFUSION, "mock", "--tcp", "127.0.0.1:0", "--profile",
                             "mobilesim"], cwd=ROOT,
                            env=env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    said: list[str] = []
    reader = threading.Thread(target=_lines, args=(mock.stdout, said), daemon=True)
    reader.start()
    s = None
    try:
        wait_for(lambda: said, 20.0, "the mock's first line")
        first = said[0].split()
        assert first[0] == "tcp", said
        port = f"socket://{first[-1]}"  # as MobileSim's socket://127.0.0.1:8101

        s = PtySession([*NAVFUSION, "teleop", "--port", port])
        s.expect(r"sonar m front")
        assert "MobileSim (p3dx), p3dx parameters" in s.text  # the model from the robot
        for _ in range(100):  # hold 'w' (one more per screen) until it has gone 0.3 m
            mark = len(s.text)
            s.send(b"w")
            m = s.expect(r"pose   x (\S+) m", since=mark)
            if float(m.group(1)) > 0.3:
                break
        else:
            raise AssertionError("teleop never moved the robot:\n" + s.text[-1500:])
        s.send(b"q")
        assert s.wait() == 0, s.text[-1500:]
        assert s.attrs_now() == s.attrs_before

        log = tmp_path / "ms.jsonl"
        # docs/mobilesim.md's run line to a nearer goal (4, 0; ~19 s): the paper
        # mission's full 16 m in real time is the README test's (test_cli_readme_more.py)
        run = subprocess.run([*NAVFUSION, "run", "paper", "--port", port, "--goal", "4,0",
                              "--log", str(log)],
                             cwd=tmp_path, env=env(), capture_output=True, text=True,
                             timeout=300)
        assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
        assert "goal_reached" in run.stdout
        # the mock said where the robot stood when run connected: where teleop left it
        poses = [ln for ln in said if "robot at" in ln]
        assert len(poses) >= 2, said
        x_run = float(re.search(r"robot at x (\S+) m", poses[-1]).group(1))
        assert x_run > 0.3, poses
        recs = [json.loads(ln) for ln in log.read_text().splitlines()]
        head = recs[0]
        assert head["robot"]["name"] == "MobileSim"
        assert recs[-1]["outcome"] == "goal_reached"
        # the run put the robot back at the mission's start first (SIM_SET_POSE) and the
        # log's truth is the simulator's: the first true pose is the start, not teleop's end
        cycles = [r for r in recs if r["type"] == "cycle"]
        assert abs(cycles[0]["true_pose"][0]) < 0.05, cycles[0]["true_pose"]
    finally:
        if s is not None:
            s.close()
        mock.send_signal(signal.SIGTERM)
        try:
            mock.wait(10)
        except subprocess.TimeoutExpired:
            mock.kill()
            mock.wait(5)
