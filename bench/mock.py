"""Benchmark: simulated seconds per wall second of the mock, `paper` world, 16 sonars.

In-process (SimLink on a SimClock): a client handshakes, enables the motors and drives
(VEL 200 + RVEL 20 re-sent every 0.5 s, like ARIA), reading every byte, for 600 simulated seconds.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _machine import machine_info  # noqa: E402

from firmware_mock import MockRobot, SimLink  # noqa: E402
from p2dx.clock import SimClock  # noqa: E402
from p2dx.protocol.commands import encode_command  # noqa: E402


def run(profile: str, sim_s: float = 600.0) -> tuple[float, int]:
    robot = MockRobot("paper", profile)
    clock = SimClock()
    link = SimLink(robot, clock)
    for k in (0, 1, 2):
        link.write(bytes((0xFA, 0xFB, 3, k, 0, k)))
        link.read(64, 1.0)
    link.write(encode_command(1, 1))
    link.write(encode_command(4, 1))
    n = 0
    t0 = time.perf_counter()
    next_cmd = 0.0
    k = 0
    while clock.now() < sim_s:
        if clock.now() >= next_cmd:
            k += 1
            # a 0.57 m radius circle that stays clear of the corridor walls (no stall)
            link.write(encode_command(11, 200))
            link.write(encode_command(21, 20))
            next_cmd += 0.5
        n += len(link.read(256, 0.1))
    wall = time.perf_counter() - t0
    return sim_s / wall, n


if __name__ == "__main__":
    print(machine_info())
    for prof in ("p2os", "mobilesim"):
        ratio, n = run(prof)
        print(f"mock {prof:9s} paper world, 16 sonars: {ratio:8.0f}x real time ({n} bytes read)")
