"""Adversarial worlds for the safety filter: collisions per fusion method, filter on vs off.

Families (seeded, ``--worlds`` each): ``door`` (a door of 0.9-1.4 m in a wall, start and goal
off-centre on either side, any start heading), ``wall_end`` (a wall to round), ``u_trap`` (a U
open toward the robot, the goal behind it), ``corridor`` (1.0-1.5 m wide, the goal off-centre
near a side wall), ``facing_away`` (start 0.26-0.40 m beside a wall, heading away from the
goal: a spin in place swings the rear corners into it). Every world is closed by an arena.

    python bench/safety_worlds.py --worlds 4 --seeds 0,1 --safety on
    python bench/safety_worlds.py --safety off          # same worlds, filter switched off
    python bench/safety_worlds.py --safety absent       # for a checkout without the filter

Prints one line per run (``--verbose``) and a table per method: runs, collisions, goals
reached, mean interventions per run; ``--json FILE`` writes every run.
"""

from __future__ import annotations

import argparse
import json
import math
import random
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _machine import machine_info  # noqa: E402

METHODS = ("dif", "kf", "switching", "priority", "average")
FAMILIES = ("door", "wall_end", "u_trap", "corridor", "facing_away")
ARENA = [[[-5, -5], [7, -5]], [[7, -5], [7, 5]], [[7, 5], [-5, 5]], [[-5, 5], [-5, -5]]]


def _world(family: str, rng: random.Random) -> tuple[dict, dict, dict]:
    """(world, start, goal) for one world of ``family`` (m, deg)."""
    walls = [w for w in ARENA]
    u = rng.uniform
    if family == "door":
        w, c = u(0.9, 1.4), u(-1.0, 1.0)
        walls += [[[0, -5], [0, c - w / 2]], [[0, c + w / 2], [0, 5]]]
        start = {"x": -u(1.2, 3.0), "y": u(-2.0, 2.0), "heading_deg": u(-180, 180)}
        goal = {"x": u(1.2, 3.0), "y": u(-2.0, 2.0)}
    elif family == "wall_end":
        e = u(-0.5, 1.5)
        walls += [[[0, -5], [0, e]]]
        start = {"x": -u(0.8, 2.5), "y": u(-2.5, e - 0.6), "heading_deg": u(-60, 60)}
        goal = {"x": u(0.8, 2.5), "y": u(-2.5, e - 0.6)}
    elif family == "u_trap":
        half, depth, x0 = u(0.7, 1.2), u(0.8, 1.6), u(0.5, 1.5)
        walls += [[[x0, -half], [x0 + depth, -half]], [[x0 + depth, -half], [x0 + depth, half]],
                  [[x0 + depth, half], [x0, half]]]
        start = {"x": -1.5, "y": u(-0.4, 0.4), "heading_deg": u(-20, 20)}
        goal = {"x": x0 + depth + u(1.0, 2.5), "y": u(-0.5, 0.5)}
    elif family == "corridor":
        width = u(1.0, 1.5)
        walls += [[[0, -width / 2], [5, -width / 2]], [[0, width / 2], [5, width / 2]]]
        side = rng.choice((-1.0, 1.0))
        start = {"x": -u(0.5, 1.5), "y": u(-0.5, 0.5), "heading_deg": u(-30, 30)}
        goal = {"x": u(3.5, 4.5), "y": side * (width / 2 - u(0.3, 0.4))}
    elif family == "facing_away":
        gap = u(0.26, 0.40)  # axle centre to the wall; the body's half-width is 0.2125 m
        walls += [[[-3, gap], [3, gap]]]
        start = {"x": 0.0, "y": 0.0, "heading_deg": u(150, 210)}
        goal = {"x": u(2.0, 3.5), "y": -u(0.0, 1.5)}
    else:
        raise ValueError(family)
    return {"world": f"{family}", "walls": walls}, start, goal


def _mission(world_file: str, start: dict, goal: dict, method: str, seed: int, safety: str,
             timeout_s: float) -> str:
    limits: dict = {"timeout_s": timeout_s}
    if safety != "absent":
        limits["safety"] = safety == "on"
    m = {
        "mission": "safety-bench", "robot": {"port": "mock", "baud": 9600, "model": "p2dx"},
        "world": world_file, "start": start,
        "goal": {"x": goal["x"], "y": goal["y"], "tolerance": 0.3},
        "limits": limits, "fusion": {"method": method}, "seed": seed,
    }
    return json.dumps(m)  # JSON is YAML


def run(args: argparse.Namespace) -> list[dict]:
    from navfusion.mission_loader import load_mission
    from navfusion.sim import simulate

    out = []
    tmp = Path(tempfile.mkdtemp(prefix="safety_worlds_"))
    for fam in args.families:
        rng = random.Random(f"{args.world_seed}-{fam}")
        for k in range(args.worlds):
            world, start, goal = _world(fam, rng)
            wf = tmp / f"{fam}_{k}.yaml"
            wf.write_text(json.dumps(world))
            for method in args.methods:
                for seed in args.seeds:
                    mf = tmp / f"m_{fam}_{k}_{method}_{seed}.yaml"
                    mf.write_text(_mission(wf.name, start, goal, method, seed, args.safety,
                                           args.timeout))
                    log = tmp / (mf.stem + ".jsonl")
                    m = load_mission(mf, log=str(log))
                    t0 = time.perf_counter()
                    r = simulate(m)
                    wall = time.perf_counter() - t0
                    s = r.summary or {}
                    inter = 0
                    with open(log) as f:
                        for line in f:
                            rec = json.loads(line)
                            sf = rec.get("safety") if rec.get("type") == "cycle" else None
                            inter += int(bool(sf and sf.get("changed")))
                    row = {
                        "family": fam, "world": k, "method": method, "seed": seed,
                        "outcome": r.outcome, "collisions": s.get("collisions", 0),
                        "min_clearance_m": s.get("min_clearance_m"),
                        "time_s": s.get("time_s"), "interventions": inter,
                        "wall_s": wall,
                    }
                    out.append(row)
                    if args.verbose:
                        print(json.dumps(row), flush=True)
                    log.unlink(missing_ok=True)
    return out


def table(rows: list[dict]) -> str:
    lines = [f"{'method':<10} {'runs':>5} {'collisions':>10} {'reached':>8} {'interv/run':>10}"
             f" {'min clear m':>11}"]
    for method in dict.fromkeys(r["method"] for r in rows):
        rs = [r for r in rows if r["method"] == method]
        col = sum(1 for r in rs if r["outcome"] == "collision" or r["collisions"])
        ok = sum(1 for r in rs if r["outcome"] == "goal_reached")
        clear = [r["min_clearance_m"] for r in rs if r["min_clearance_m"] is not None]
        lines.append(f"{method:<10} {len(rs):>5} {col:>10} {ok:>8} "
                     f"{sum(r['interventions'] for r in rs) / max(len(rs), 1):>10.1f}"
                     f" {min(clear) if clear else math.nan:>11.3f}")
    lines.append("per family (collisions / reached / runs):")
    for fam in dict.fromkeys(r["family"] for r in rows):
        rs = [r for r in rows if r["family"] == fam]
        col = sum(1 for r in rs if r["outcome"] == "collision" or r["collisions"])
        ok = sum(1 for r in rs if r["outcome"] == "goal_reached")
        lines.append(f"  {fam:<12} {col:>3} / {ok:>3} / {len(rs)}")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", type=int, default=4, help="worlds per family")
    ap.add_argument("--seeds", default="0,1", help="simulator seeds, comma-separated")
    ap.add_argument("--methods", default=",".join(METHODS))
    ap.add_argument("--families", default=",".join(FAMILIES))
    ap.add_argument("--world-seed", default="11", help="seed of the world generator")
    ap.add_argument("--safety", choices=("on", "off", "absent"), default="on")
    ap.add_argument("--timeout", type=float, default=60.0, help="mission timeout (s)")
    ap.add_argument("--json", dest="json_path", help="write every run to this file")
    ap.add_argument("-v", "--verbose", action="store_true")
    a = ap.parse_args()
    a.seeds = [int(s) for s in a.seeds.split(",")]
    a.methods = a.methods.split(",")
    a.families = a.families.split(",")
    print(machine_info())
    print(f"safety {a.safety}; {a.worlds} worlds x {len(a.families)} families x "
          f"{len(a.methods)} methods x {len(a.seeds)} seeds")
    t0 = time.perf_counter()
    rows = run(a)
    print(table(rows))
    print(f"wall time {time.perf_counter() - t0:.0f} s")
    if a.json_path:
        Path(a.json_path).write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
