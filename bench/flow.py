"""Cost of the optical flow and of the simulated camera, and what frame latency does to centring.

    python bench/flow.py [--frames 300] [--worlds 4] [--latencies 0,0.1,0.2,0.4]

1. Per frame pair at 160 x 120 (docs/flow.md): ``navfusion.flow.measure_flow`` (corners,
   pyramidal Lucas-Kanade forward and back, both sides) on frames of a textured corridor
   rendered along a drive, and ``firmware_mock.camera.render`` (one frame): p50 / p99 in ms.
   The goal is p99 < 20 ms: the 100 ms control cycle many times over.
2. Frame latency: the first ``--worlds`` worlds of the ``textured`` family (docs/worlds.md),
   ``navfusion sim`` with preset ``flow`` (flow instead of the sonar corridor controller) at
   each camera latency, beside preset ``default`` (the sonar corridor controller, no camera
   needed): the median over the worlds of the centring offset RMS (m,
   ``navfusion.metrics.centring_offset_rms``) and how many reached the goal.

Prints the numbers and the machine.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from bench._machine import machine_info  # noqa: E402
from firmware_mock.camera import CameraModel, render  # noqa: E402
from firmware_mock.world import load_world_text  # noqa: E402
from navfusion import metrics  # noqa: E402
from navfusion.flow import FlowRegions, measure_flow  # noqa: E402
from navfusion.mission_loader import load_mission  # noqa: E402
from navfusion.sim import simulate  # noqa: E402
from navfusion.telemetry import read_log  # noqa: E402
from navfusion.worldgen.generate import generate  # noqa: E402

WORLD = """texture: {seed: 5, scale_m: 0.12}
walls:
  - [[-5, -1.3], [60, -1.3]]
  - [[-5, 1.3], [60, 1.3]]
"""


def _pct(xs: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(xs) * 1000.0, q))


def costs(frames: int) -> None:
    world = load_world_text(WORLD)
    cam = CameraModel(hfov_rad=math.radians(120.0))
    reg = FlowRegions(math.radians(30.0), math.radians(58.0))
    rng = np.random.default_rng(0)
    imgs, t_render, c_render = [], [], []
    for k in range(frames + 1):
        x, y, th = 0.05 * k, 0.3 * math.sin(0.05 * k), 0.1 * math.cos(0.07 * k)
        t0, c0 = time.perf_counter(), time.thread_time()
        img = render(world, x, y, th, cam)
        t_render.append(time.perf_counter() - t0)
        c_render.append(time.thread_time() - c0)
        imgs.append(np.clip(img + rng.normal(0, 2, img.shape), 0, 255).astype(np.uint8))
    measure_flow(imgs[0], imgs[1], 0.1, 0.0, cam.hfov_rad, reg)  # warm OpenCV up
    t_flow, c_flow = [], []
    for a, b in zip(imgs, imgs[1:], strict=False):
        t0, c0 = time.perf_counter(), time.thread_time()
        measure_flow(a, b, 0.1, 0.0, cam.hfov_rad, reg)
        t_flow.append(time.perf_counter() - t0)
        c_flow.append(time.thread_time() - c0)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"per frame at 160 x 120, {frames} frames (load average {load:.1f} on "
          f"{os.cpu_count()} cores: wall time includes waiting for a core, CPU time does not):")
    for name, wall, cpu in (("flow (both sides, LK fwd+back)", t_flow, c_flow),
                            ("render (simulated camera)     ", t_render[1:], c_render[1:])):
        print(f"  {name}: wall p50 {_pct(wall, 50):.2f} ms, p99 {_pct(wall, 99):.2f} ms; "
              f"CPU p50 {_pct(cpu, 50):.2f} ms, p99 {_pct(cpu, 99):.2f} ms")
    print("  goal: flow p99 < 20 ms")


def _run(mission: Path, preset: str, latency: float | None, log: str) -> tuple[str, float | None]:
    m = load_mission(mission, preset=preset, log=log)
    if latency is not None and m.camera is not None:
        m = replace(m, camera=replace(m.camera, latency_s=latency))
    out = simulate(m).outcome
    return out, metrics.centring_offset_rms(read_log(log).records)


def latency_effect(worlds: int, latencies: list[float]) -> None:
    with tempfile.TemporaryDirectory() as d:
        gen = generate("textured", worlds, 0, d)
        log = str(Path(d) / "run.jsonl")
        rows: list[tuple[str, list[tuple[str, float | None]]]] = []
        rows.append(("default (sonar corridor)", [_run(g.mission_file, "default", None, log)
                                                  for g in gen]))
        for lat in latencies:
            rows.append((f"flow, latency {lat * 1000:.0f} ms",
                         [_run(g.mission_file, "flow", lat, log) for g in gen]))
    print(f"\ncentring in {worlds} textured corridors (navfusion worlds textured --seed 0), "
          "sim seed 0, method dif:")
    print("| controller | reached | centring RMS m, median | max |")
    print("|---|---|---|---|")
    for name, res in rows:
        vals = [r for _, r in res if r is not None]
        ok = sum(o == "goal_reached" for o, _ in res)
        print(f"| {name} | {ok}/{len(res)} | {statistics.median(vals):.3f} | "
              f"{max(vals):.3f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=300,
                    help="frame pairs timed for the per-frame cost (default 300)")
    ap.add_argument("--worlds", type=int, default=4,
                    help="textured corridors for the latency runs (default 4)")
    ap.add_argument("--latencies", default="0,0.1,0.2,0.4",
                    help="camera latencies (s), comma separated (default 0,0.1,0.2,0.4)")
    args = ap.parse_args()
    costs(args.frames)
    latency_effect(args.worlds, [float(x) for x in args.latencies.split(",")])
    print(f"\nmachine: {machine_info()}")


if __name__ == "__main__":
    main()
