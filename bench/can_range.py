"""Cost of the CAN range board per control cycle: decoding, the source, the guard's extra memory.

    python bench/can_range.py [--cycles 300]

One cycle here is what the loop does at each SIP (100 ms) with the board of docs/can.md (five
sensors at 50 frames/s, heartbeat at 10 Hz: 26 frames a cycle) on the in-process virtual bus:
the simulated board's frames for 100 ms, then ``CanRangeSource.observe``; and the safety
guard's ``filter`` with and without the board's echoes, near a low box. Prints microseconds per
cycle (median of the runs) and the machine.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
import can  # noqa: E402

from bench._machine import machine_info  # noqa: E402
from firmware_mock.can_board import SensorMount, SimCanBoard  # noqa: E402
from firmware_mock.world import load_world_text  # noqa: E402
from navfusion.presets import preset  # noqa: E402
from navfusion.safety.guard import SafetyGuard  # noqa: E402
from navfusion.sources.can_config import CanSensor, CanSettings  # noqa: E402
from navfusion.sources.can_range import CanRangeSource  # noqa: E402
from p2dx.can_range import RangeLayout  # noqa: E402
from p2dx.params import model_params  # noqa: E402
from p2dx.state import RobotState  # noqa: E402

SENSORS = (
    CanSensor(0, 0.26, 0.0, 0.0), CanSensor(1, 0.24, 0.12, math.radians(25)),
    CanSensor(2, 0.24, -0.12, math.radians(-25)), CanSensor(3, 0.2, 0.17, math.radians(60)),
    CanSensor(4, 0.2, -0.17, math.radians(-60)),
)
WORLD = "boxes: [{center: [1.2, 0.1], size: [0.3, 0.6], low: true}]\n"


def _state(t: float, x: float) -> RobotState:
    return RobotState(t=t, seq=int(t * 10), x=x, y=0.0, theta=0.0, v=0.2, omega=0.0,
                      left_vel=0.2, right_vel=0.2, battery_v=12.5, sonar_range=(5.0,) * 16,
                      sonar_time=(t,) * 16, sonar_new=frozenset({2, 3, 10, 11}))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=300)
    args = ap.parse_args()
    world = load_world_text(WORLD)
    tx = can.Bus(interface="virtual", channel="bench-can", preserve_timestamps=True)
    board = SimCanBoard(world, tuple(SensorMount(s.id, s.x_m, s.y_m, s.heading_rad)
                                     for s in SENSORS), tx, RangeLayout())
    src = CanRangeSource(CanSettings(interface="virtual", channel="bench-can", bitrate=None,
                                     sensors=SENSORS))
    spec, params = preset("default"), model_params("p2dx")
    g_sonar, g_both = SafetyGuard(spec, params), SafetyGuard(spec, params)
    t_board, t_src, t_g0, t_g1 = [], [], [], []
    tick = 0
    src.observe(_state(0.0, 0.0))  # opens the bus
    for k in range(1, args.cycles + 1):
        x = 0.3 * (k % 10) / 10.0
        t0 = time.perf_counter()
        for _ in range(10):
            tick += 1
            board.tick(tick * 0.01, x, 0.0, 0.0)
        t1 = time.perf_counter()
        st = _state(tick * 0.01, x)
        obs = src.observe(st)
        t2 = time.perf_counter()
        g_sonar.filter(st, (0.3, 0.0), (400.0, 10.0), (0.3, 0.0))
        t3 = time.perf_counter()
        g_both.filter(st, (0.3, 0.0), (400.0, 10.0), (0.3, 0.0), (obs.echoes,))
        t4 = time.perf_counter()
        t_board.append(t1 - t0)
        t_src.append(t2 - t1)
        t_g0.append(t3 - t2)
        t_g1.append(t4 - t3)
    src.close()
    tx.shutdown()
    us = lambda xs: statistics.median(xs) * 1e6  # noqa: E731
    frames = src.counters.frames / args.cycles
    print(f"cycles {args.cycles}, {frames:.1f} frames a cycle, "
          f"{src.counters.frame_errors} frame errors")
    print(f"simulated board (10 ticks: rays + encode + send): {us(t_board):8.0f} us/cycle")
    print(f"CanRangeSource.observe (recv + decode + readings): {us(t_src):8.0f} us/cycle")
    print(f"SafetyGuard.filter, sonar only:                    {us(t_g0):8.0f} us/cycle")
    print(f"SafetyGuard.filter, sonar + CAN group:             {us(t_g1):8.0f} us/cycle")
    print(machine_info())


if __name__ == "__main__":
    main()
