"""Microseconds per control cycle of FusedLoop.step (all controllers + filters + limits).

Run: python bench/fusion.py [cycles]. Uses a realistic 16-sonar state sequence (a robot in a
corridor with an obstacle ahead, so every controller is active), for each method/channel mode.
"""

from __future__ import annotations

import dataclasses
import math
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from bench._machine import machine_info  # noqa: E402
from navfusion import build_loop, preset  # noqa: E402
from p2dx.params import model_params  # noqa: E402
from p2dx.state import RobotState  # noqa: E402


def _states(n: int) -> list[RobotState]:
    out = []
    for k in range(n):
        t = 0.1 * k
        wob = 0.05 * math.sin(0.3 * k)
        r = [1.0 + wob, 1.6, 1.1, 0.9 + wob, 0.95, 1.3, 1.7, 1.05 - wob,
             1.0 - wob, 2.0, 3.1, 4.0, 4.2, 3.0, 2.1, 1.02 + wob]
        ts = [t - 0.04 * ((i + k) % 8) for i in range(16)]
        out.append(RobotState(
            t=t, seq=k + 1, x=0.03 * k, y=0.02 * wob, theta=wob, v=0.3, omega=0.1 * wob,
            left_vel=0.3, right_vel=0.3, battery_v=12.4,
            sonar_range=tuple(r), sonar_time=tuple(ts),
            sonar_new=frozenset({k % 8, 8 + k % 8}),
        ))
    return out


def bench(label: str, spec, states) -> None:
    loop = build_loop(spec, model_params("p2dx"), (15.0, 5.0), 0.2)
    for st in states[:500]:
        loop.step(st)
    loop.reset()
    times = []
    clock = time.perf_counter
    for st in states:
        t0 = clock()
        rec = loop.step(st)
        times.append(clock() - t0)

    times.sort()
    n = len(times)
    p50 = times[n // 2] * 1e6
    p99 = times[int(n * 0.99)] * 1e6
    mean = statistics.fmean(times) * 1e6
    rec = loop.step(states[-1])
    active = sum(1 for c in rec.controllers.values() if c.info[0] > 0 or c.info[1] > 0)
    print(f"{label:<34} p50 {p50:7.1f} us   p99 {p99:7.1f} us   mean {mean:7.1f} us   "
          f"({n} cycles, {active} active controllers)")


def bench_json(states) -> None:
    loop = build_loop(preset("default"), model_params("p2dx"), (15.0, 5.0), 0.2)
    recs = [loop.step(st) for st in states]
    import json
    t0 = time.perf_counter()
    for r in recs:
        json.dumps(r.to_json())
    dt = (time.perf_counter() - t0) / len(recs) * 1e6
    print(f"{'to_json + json.dumps (not in step)':<34} mean {dt:7.1f} us")


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 20000
    states = _states(n)
    print(machine_info())
    base = preset("default")
    bench("dif, independent (default)", base, states)
    bench("kf, independent", dataclasses.replace(base, method="kf"), states)
    bench("dif, joint 2x2 (numpy)", dataclasses.replace(base, channels="joint"), states)
    bench("kf, joint 2x2 (numpy)",
          dataclasses.replace(base, method="kf", channels="joint"), states)
    bench("seed preset", preset("seed"), states)
    for m in ("switching", "priority", "average"):
        bench(m, dataclasses.replace(base, method=m), states)
    bench_json(states[:5000])


if __name__ == "__main__":
    main()
