"""The issue-16 evidence: every named goal of the office map from home, with the mock's odometry
drifting, steered on odometry alone and on Monte Carlo localisation (docs/results.md).

    python bench/localise_goals.py [--seed N] [--goals room1,lab]

Each run is ``navfusion sim office --goal NAME --localise odometry|mcl`` with the odometry error
:data:`DRIFT` in the mock (MobileSim-like: a few percent of the distance, worse in heading) and a
150 s timeout; the table gives, per goal, the true distance to the goal at the end (m), whether
that is within the goal's tolerance, and the localisation error over the route (the pose the loop
used against the true pose, max m and deg). Prints a markdown table, the cost of the
localisation stage per cycle with MCL on (CPU and wall time of
:meth:`navfusion.run_localise.Localisation.locate`, p50 and p99 over every MCL run) and the
machine.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from firmware_mock.aria_map import load_map, map_path  # noqa: E402
from firmware_mock.physics import odometry_error  # noqa: E402
from navfusion.mission_loader import load_mission  # noqa: E402
from navfusion.overrides import parse_goal  # noqa: E402
from navfusion.run_localise import Localisation  # noqa: E402
from navfusion.sim import simulate  # noqa: E402

DRIFT = {"distance_scale": 0.03, "rotation_scale": -0.04, "distance_sigma": 0.02,
         "rotation_sigma": 0.04}
"""The odometry error of the runs (docs/localisation.md's test values)."""

TIMEOUT_S = 150.0

COST: list[tuple[float, float]] = []
"""(CPU s, wall s) of every ``Localisation.locate`` call."""


def _timed(locate):
    def wrapper(self, odom):
        c0, w0 = time.thread_time(), time.perf_counter()
        out = locate(self, odom)
        COST.append((time.thread_time() - c0, time.perf_counter() - w0))
        return out

    return wrapper


def run(goal: str, localise: str, seed: int) -> dict:
    """One simulated run to the named goal; its summary plus the tolerance (m)."""
    m = load_mission("office", goals=[parse_goal(goal)], localise=localise, seed=seed)
    m = replace(m, limits=replace(m.limits, timeout_s=TIMEOUT_S))
    r = simulate(m, mock_options={"odometry_noise": odometry_error(DRIFT)})
    assert r.summary is not None
    return {**r.summary, "tolerance_m": m.goal.tolerance_m}


def cell(s: dict) -> str:
    d, tol = s["final_distance_to_goal_m"], s["tolerance_m"]
    ok = "yes" if s["outcome"] == "goal_reached" and d <= tol else "**no**"
    why = "" if s["outcome"] == "goal_reached" else f" ({s['outcome']})"
    return (f"{d:.2f} m, {ok}{why} | {s['pose_error_max_m']:.2f} m, "
            f"{math.degrees(s['heading_error_max_rad']):.1f} deg")


def main() -> None:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--seed", type=int, default=0,
                    help="the mission seed: sonar noise and drift draws (default 0)")
    ap.add_argument("--goals", help="comma-separated place names (default: every Goal place)")
    a = ap.parse_args()
    places = load_map(map_path("office")).places().values()
    goals = a.goals.split(",") if a.goals else [p.name for p in places
                                                 if p.kind in ("Goal", "GoalWithHeading", "Dock")]
    t0 = time.time()
    Localisation.locate = _timed(Localisation.locate)  # the bench's own stopwatch
    print(f"odometry error {DRIFT}, seed {a.seed}, from home (2, 7)\n")
    print("| goal | tol | odometry: true error, reached | odometry: pose error max | "
          "MCL: true error, reached | MCL: pose error max |")
    print("|------|-----|------|------|------|------|")
    worst = [0.0, 0.0]
    for g in goals:
        odo, mcl = run(g, "odometry", a.seed), run(g, "mcl", a.seed)
        worst = [max(worst[0], mcl["pose_error_max_m"]),
                 max(worst[1], math.degrees(mcl["heading_error_max_rad"]))]
        print(f"| {g} | {odo['tolerance_m']:g} m | {cell(odo)} | {cell(mcl)} |", flush=True)
    print(f"\nMCL pose error over every route: max {worst[0]:.3f} m, {worst[1]:.1f} deg; "
          f"{time.time() - t0:.0f} s wall")
    cpu, wall = (sorted(x) for x in zip(*COST, strict=True))
    q = lambda xs, f: 1e3 * xs[min(len(xs) - 1, int(f * len(xs)))]  # noqa: E731
    print(f"localisation stage per cycle ({len(cpu)} cycles, 500 particles): CPU p50 "
          f"{q(cpu, 0.5):.2f} ms, p99 {q(cpu, 0.99):.2f} ms; wall p50 {q(wall, 0.5):.2f} ms, "
          f"p99 {q(wall, 0.99):.2f} ms (the cycle is 100 ms)")
    from bench._machine import machine_info  # the machine the numbers came from

    print(machine_info())


if __name__ == "__main__":
    main()
