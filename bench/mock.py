"""Benchmark: simulated seconds per wall second of the mock, `paper` world, 16 sonars.

In-process (SimLink on a SimClock): a client handshakes, enables the motors and drives
(VEL 200 + RVEL 20 re-sent every 0.5 s, like ARIA), reading every byte, for ``--sim-s``
simulated seconds. Cases, printed side by side:

* ``p2os``: the ring fires one transducer per bank every 40 ms (4-6 readings per SIP);
* ``mobilesim``: all 16 sonars fire every SIP cycle;
* ``... stalled``: the same client, but the robot starts 0.25 m from the corridor's north
  wall facing it, so after a few centimetres it is pressed against the wall for the rest of
  the run (every physics step is a blocked step: the collision path, not the free-travel
  cache).

Each case runs with the mock's numpy/Python paths and, where numba is installed, with its
compiled kernels (``MockRobot.compiled``: the sonar cast, the plain ticks, the collision test;
what ``navfusion sim`` and ``navfusion sweep`` run), side by side. Each case runs ``--repeat``
times; the best run is reported (the others measure the machine's
other load, not the mock), with the median next to it. Two ratios: simulated s per wall s,
and per CPU s of this process (``time.process_time``: the one-core figure, less sensitive to
other processes on a shared machine).

    python bench/mock.py [--sim-s 300] [--repeat 3]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _machine import machine_info  # noqa: E402

from firmware_mock import MockRobot, Pose, SimLink  # noqa: E402
from p2dx.clock import SimClock  # noqa: E402
from p2dx.protocol.commands import encode_command  # noqa: E402

CASES = (
    ("p2os", "p2os", None),
    ("mobilesim", "mobilesim", None),
    ("p2os stalled", "p2os", Pose(0.0, 1.0, 1.5707963267948966)),
    ("mobilesim stalled", "mobilesim", Pose(0.0, 1.0, 1.5707963267948966)),
)


def run(profile: str, start: Pose | None, sim_s: float,
        compiled: bool = False) -> tuple[float, float, int, MockRobot]:
    """One run: (simulated s per wall s, per CPU s, bytes read, the robot afterwards)."""
    robot = MockRobot("paper", profile, start=start)
    robot.compiled = compiled
    clock = SimClock()
    link = SimLink(robot, clock)
    for k in (0, 1, 2):
        link.write(bytes((0xFA, 0xFB, 3, k, 0, k)))
        link.read(64, 1.0)
    link.write(encode_command(1, 1))
    link.write(encode_command(4, 1))
    n = 0
    t0 = time.perf_counter()
    c0 = time.process_time()
    next_cmd = 0.0
    while clock.now() < sim_s:
        if clock.now() >= next_cmd:
            # free run: a 0.57 m radius circle that stays clear of the corridor walls
            link.write(encode_command(11, 200))
            link.write(encode_command(21, 20))
            next_cmd += 0.5
        n += len(link.read(256, 0.1))
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    return sim_s / wall, sim_s / cpu, n, robot


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sim-s", type=float, default=300.0, help="simulated seconds per run")
    ap.add_argument("--repeat", type=int, default=3, help="runs per case (best is reported)")
    a = ap.parse_args(argv)
    print(machine_info())
    print(f"paper world, 16 sonars, SimLink, {a.sim_s:g} simulated s per run, "
          f"best of {a.repeat}")
    print(f"{'':28s} {'x real time (wall)':>18s} {'x real time (CPU)':>18s}")
    print(f"{'case':28s} {'best':>8s} {'median':>9s} {'best':>8s} {'median':>9s}  {'bytes':>7s}"
          "  stalled  collisions")
    from firmware_mock.sonar_compiled import AVAILABLE

    kernels = (False, True) if AVAILABLE else (False,)
    for (case, profile, start), compiled in ((c, k) for c in CASES for k in kernels):
        label = f"{case}{', compiled' if compiled else ''}"
        wall, cpu = [], []
        for _ in range(a.repeat):
            w, c, n, robot = run(profile, start, a.sim_s, compiled)
            wall.append(w)
            cpu.append(c)
        print(
            f"{label:28s} {max(wall):7.0f}x {statistics.median(wall):8.0f}x "
            f"{max(cpu):7.0f}x {statistics.median(cpu):8.0f}x  {n:7d}  "
            f"{'yes' if robot.stalled else 'no ':3s}      {robot.counters.collisions}"
        )


if __name__ == "__main__":
    main()
