"""Microseconds per control cycle of FusedLoop.step (all controllers + filters + limits).

Run: python bench/fusion.py [cycles]. Uses a realistic 16-sonar state sequence (a robot in a
corridor with an obstacle ahead, so every controller is active), for each method/channel mode.
The loop includes the safety filter (on by default); ``fusion only`` rows switch it off.

The safety section times :meth:`navfusion.safety.guard.SafetyGuard.filter` alone (echo memory
update + admissible-command filter) in a 1.2 m corridor with a box ahead every 4 m, all 16
sonars reading every cycle and the echo memory full (its capacity), split into cycles where
the fused command was admitted and cycles where the filter replaced it, for three kernels side
by side in one run, each fed every cycle in turn: ``legacy`` (the filter before the refuter
search, kept in tests/safety/legacy_admissible.py), ``numpy`` and ``compiled`` (the ``fast``
extra, numba, the default where it is installed; skipped when it is not). Under the table it
prints the compiled guard's work per cycle (``SafetyGuard.work``: candidates skipped, swept and
fully tested, poses integrated, halfspace distances evaluated), counted, so a busy machine
does not change it.

``python bench/fusion.py --safety-only --compare DIR [--rounds R] [cycles]`` times the safety
section on this tree and on another source tree (e.g. the revision before an optimisation,
unpacked with ``git archive REV | tar -x -C DIR``) in subprocesses, alternating the two R times
so that load changes hit both alike, and prints them side by side (best and median round of
each percentile; the CPU-time rows are what to compare on a busy machine).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = str(Path(__file__).resolve().parent.parent)
# --root DIR (internal, for --compare): measure the source tree in DIR
_TREE = sys.argv[sys.argv.index("--root") + 1] if "--root" in sys.argv else ROOT
sys.path.insert(0, _TREE)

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


def _corridor_states(n: int) -> list[RobotState]:
    """A robot weaving down a 1.2 m corridor (walls y = +-0.6 m) at 0.4 m/s, a 0.4 m box on
    the centre line every 4 m; every transducer's axis is cast against them each cycle."""
    poses = model_params("p2dx").sonar_poses
    out = []
    for k in range(n):
        t = 0.1 * k
        x = 0.04 * k
        y = 0.12 * math.sin(0.05 * k)
        th = 0.25 * math.cos(0.05 * k)
        rs = []
        for p in poses:
            c, s_ = math.cos(th), math.sin(th)
            ox, oy = x + c * p.x_m - s_ * p.y_m, y + s_ * p.x_m + c * p.y_m
            a = th + p.heading_rad
            dx, dy = math.cos(a), math.sin(a)
            best = 5.0
            for wy in (-0.6, 0.6):
                if dy * (wy - oy) > 0:
                    best = min(best, (wy - oy) / dy)
            bx = 4.0 * math.floor(ox / 4.0) + 4.0  # next box face ahead
            for face in (bx - 0.2, bx - 4.0 + 0.2):
                if dx != 0.0:
                    d = (face - ox) / dx
                    if 0.0 < d < best and abs(oy + d * dy) <= 0.2:
                        best = d
            rs.append(max(0.1, min(best, 5.0)))
        out.append(RobotState(
            t=t, seq=k + 1, x=x, y=y, theta=th, v=0.4, omega=-0.0125 * math.sin(0.05 * k),
            left_vel=0.4, right_vel=0.4, battery_v=12.4, sonar_range=tuple(rs),
            sonar_time=(t,) * 16, sonar_new=frozenset(range(16)),
        ))
    return out


def bench_safety(n: int, passes: int = 1, kernels: tuple[str, ...] = ()) -> None:
    """Print the safety filter's cost per cycle on this tree: the legacy filter, the numpy
    path and the compiled kernels side by side, fed the same cycles in turn. With ``passes``
    > 1 the whole sequence runs that many times (fresh guards each time) and each cycle's
    time is the least over the passes: the work itself, without the interference of a
    shared machine (which only ever adds time)."""
    runs = [measure_kernels(n, kernels) for _ in range(max(1, passes))]
    r = runs[0]
    for k, v in r.items():
        if k == "_meta":
            v["passes"] = len(runs)
            continue
        for key in ("cpu", "admit"):
            v[key] = [min(xs) for xs in zip(*(run[k][key] for run in runs), strict=True)]
        # the split by work done is the same every pass (the same inputs, the same answers)
        v["ok"] = [c for c, o in zip(v["cpu"], r[k]["_is_ok"], strict=True) if o]
        v["cut"] = [c for c, o in zip(v["cpu"], r[k]["_is_ok"], strict=True) if not o]
    _print_side_by_side(r)


KERNELS = ("legacy", "numpy", "compiled")
"""legacy: the filter before the refuter search (tests/safety/legacy_admissible.py, numpy);
numpy: this tree's numpy path; compiled: this tree with the ``fast`` extra (numba), the
default where it is installed (navfusion/kernels.py)."""


def measure_kernels(n: int, only: tuple[str, ...] = ()) -> dict[str, dict]:
    """:func:`measure_safety` for every kernel at once (or those in ``only``): one guard each,
    every cycle fed to each in turn (so that a change of the machine's load hits all alike;
    each also finds the caches as the others left them), process CPU time per cycle of the
    whole ``filter`` (memory update + filter) and of ``admit`` alone."""
    import navfusion.safety.guard as guard_mod
    from navfusion.safety import compiled
    from navfusion.safety.guard import SafetyGuard

    sys.path.insert(0, os.path.join(ROOT, "tests", "safety"))
    import legacy_admissible

    kernels = [k for k in KERNELS if (k != "compiled" or compiled.AVAILABLE) and (
        not only or k in only)]
    spec = preset("default")
    params = model_params("p2dx")
    guards = {k: SafetyGuard(spec, params, compiled=(k == "compiled")) for k in kernels}
    def legacy_admit(fused, info, vel, prev, *a, work=None, **kw):  # it counts no work
        # the guard passes the commands sent as its (k, 2) array; the legacy filter takes pairs
        return legacy_admissible.admit(fused, info, vel, [tuple(u) for u in prev.tolist()],
                                       *a, **kw)

    admits = {k: (legacy_admit if k == "legacy" else guard_mod.admit) for k in kernels}
    new_admit = guard_mod.admit
    spent = [0.0]

    def timed(fn):
        def run(*a, **kw):
            c0 = time.thread_time()
            r = fn(*a, **kw)
            spent[0] += time.thread_time() - c0
            return r
        return run

    states = _corridor_states(n)
    out = {k: {"cpu": [], "admit": [], "ok": [], "cut": [], "_is_ok": [], "work": []}
           for k in kernels}
    try:
        for i, st in enumerate(states):
            k_cyc = i - 200
            fused = (0.4, 0.0) if k_cyc < 0 else (0.4, 0.6 * math.sin(0.3 * k_cyc))
            for k in kernels:
                guard_mod.admit = timed(admits[k])
                spent[0] = 0.0
                w = guards[k].work
                w0 = None if w is None else w.copy()
                c0 = time.thread_time()
                rec = guards[k].filter(st, fused, (50.0, 20.0), (0.4, 0.0))
                dt = time.thread_time() - c0
                if k_cyc < 0:  # filling the memory
                    continue
                r = out[k]
                r["cpu"].append(dt)
                r["admit"].append(spent[0])
                (r["cut"] if rec.evaluated > 1 else r["ok"]).append(dt)
                r["_is_ok"].append(rec.evaluated <= 1)
                if w is not None:
                    r["work"].append((w - w0).tolist())
    finally:
        guard_mod.admit = new_admit
    g = guards[kernels[0]]
    out["_meta"] = {"full": len(g.memory), "cap": g.memory.config.capacity,
                    "cycles": len(states) - 200}
    return out


def _print_side_by_side(r: dict[str, dict]) -> None:
    meta = r.pop("_meta")
    names = list(r)
    least = (f", the least of {meta['passes']} passes per cycle"
             if meta.get("passes", 1) > 1 else "")
    print(f"safety filter alone: memory {meta['full']}/{meta['cap']} points, 16 sonars/cycle, "
          f"{meta['cycles']} cycles, each fed to every kernel in turn; thread CPU time{least}, "
          f"us p50 / p99")
    print(f"{'':<34}" + "".join(f"{nm:>20}" for nm in names))
    rows = (("cpu", "  filter (memory + admit)"), ("admit", "  admit alone"),
            ("ok", "  fused admitted"), ("cut", "  replaced (grid search)"))
    for key, label in rows:
        cells = [f"{_q(r[nm][key], .5):7.0f} / {_q(r[nm][key], .99):6.0f}" for nm in names]
        print(f"{label:<34}" + "".join(f"{c:>20}" for c in cells))
    for nm in names:
        work = r[nm].get("work")
        if work:
            from navfusion.safety.compiled import WORK_FIELDS

            cols = list(zip(*work, strict=True))
            print(f"  {nm} work per cycle p50 / p99 (counted, load-independent): " + ", ".join(
                f"{f} {_q(c, .5) / 1e6:.0f} / {_q(c, .99) / 1e6:.0f}"
                for f, c in zip(WORK_FIELDS, cols, strict=True)))
    if names[0] == "legacy" and len(names) > 1:
        base = _q(r[names[0]]["cpu"], .99)
        print("  p99 speed-up over legacy:       " + "".join(
            f"{base / _q(r[nm]['cpu'], .99):19.1f}x" for nm in names))


def measure_safety(n: int) -> dict:
    """Per-cycle times (s) of SafetyGuard.filter: wall and process CPU, all cycles, admitted,
    replaced; and the memory's fill."""
    from navfusion.safety.guard import SafetyGuard

    spec = preset("default")
    g = SafetyGuard(spec, model_params("p2dx"))
    states = _corridor_states(n)
    for st in states[:200]:  # fill the memory
        g.filter(st, (0.4, 0.0), (50.0, 20.0), (0.4, 0.0))
    full = len(g.memory)
    times_ok: list[float] = []
    times_cut: list[float] = []
    clock = time.perf_counter
    cpu = time.process_time  # this process's CPU time: less at the mercy of the machine's load
    cpu_s: list[float] = []
    prev = (0.4, 0.0)
    for k, st in enumerate(states[200:]):
        fused = (0.4, 0.6 * math.sin(0.3 * k))  # a goal controller that swings its turn rate
        c0 = cpu()
        t0 = clock()
        rec = g.filter(st, fused, (50.0, 20.0), prev)
        dt = clock() - t0
        cpu_s.append(cpu() - c0)
        # by the work done: the fused command (perhaps capped) admitted, or a grid search
        (times_cut if rec.evaluated > 1 else times_ok).append(dt)
    return {"all": times_ok + times_cut, "cpu": cpu_s, "ok": times_ok, "cut": times_cut,
            "full": full, "cap": g.memory.config.capacity}


def _q(xs: list[float], f: float) -> float:
    return sorted(xs)[min(len(xs) - 1, int(len(xs) * f))] * 1e6 if xs else math.nan


_ROWS = (("all", "  all cycles"), ("cpu", "  all cycles, process CPU time"),
         ("ok", "  fused admitted"), ("cut", "  replaced (grid search)"))


def _print_safety(r: dict) -> None:
    print(f"safety filter alone: memory {r['full']}/{r['cap']} points, 16 sonars/cycle, "
          f"{len(r['all'])} cycles")
    for key, label in _ROWS:
        xs = r[key]
        extra = f"   ({len(xs)} cycles)" if key in ("ok", "cut") else ""
        print(f"{label:<34} p50 {_q(xs, .5):7.1f} us   p99 {_q(xs, .99):7.1f} us{extra}")


def compare_safety(other: str, n: int, rounds: int) -> None:
    """The safety section on this tree and on ``other``, alternating, side by side."""
    trees = {"this tree": ROOT, f"compare {other}": os.path.abspath(other)}
    res: dict[str, list[dict]] = {k: [] for k in trees}
    for _ in range(rounds):
        for name, root in trees.items():
            cmd = [sys.executable, os.path.abspath(__file__), "--root", root, "--json-safety",
                   str(n)]
            out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
            res[name].append(json.loads(out))
    r0 = res["this tree"][0]
    print(f"safety filter alone: memory {r0['full']}/{r0['cap']} points, 16 sonars/cycle, "
          f"{len(r0['all'])} cycles, {rounds} alternating rounds; best (median) round, us")
    names = list(trees)
    print(f"{'':<34}" + "".join(f"{nm[:26]:>28}" for nm in names))
    for key, label in _ROWS:
        for f, fl in ((.5, "p50"), (.99, "p99")):
            cells = []
            for nm in names:
                vals = sorted(_q(r[key], f) for r in res[nm])
                cells.append(f"{vals[0]:9.1f} ({statistics.median(vals):9.1f})")
            print(f"{label + ' ' + fl:<34}" + "".join(f"{c:>28}" for c in cells))
    best = {nm: min(_q(r["cpu"], .99) for r in res[nm]) for nm in names}
    print(f"p99 process CPU, compared / this tree (best rounds): "
          f"{best[names[1]] / best[names[0]]:.2f}x")


def bench_planner(states) -> None:
    """The planning controller alone (map update + a round of the plan + carrot), wall and
    process CPU time per cycle: its share of the loop's budget (docs/planner.md)."""
    from navfusion.controllers.planner import PlannerController
    from navfusion.observations import collect
    from navfusion.sonar import SonarRing, SonarSource
    from navfusion.spec import ControllerSpec, LawSpec

    params = model_params("p2dx")
    ring = SonarRing.from_params(params)
    src = SonarSource(ring, 1.0)
    ctrl = PlannerController(ControllerSpec("planner", LawSpec("plan", {})), ring, params,
                             (15.0, 5.0), 0.2)
    wall, cpu = [], []
    for st in states:
        obs = collect((src,), st)
        t0, c0 = time.perf_counter(), time.process_time()
        ctrl.propose(st, obs)
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    for label, xs in (("planner alone", wall), ("planner alone, process CPU time", cpu)):
        xs.sort()
        n = len(xs)
        print(f"{label:<34} p50 {xs[n // 2] * 1e6:7.1f} us   p99 {xs[int(n * 0.99)] * 1e6:7.1f} us"
              f"   ({n} cycles)")


def main() -> None:
    import argparse

    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("cycles", nargs="?", type=int, default=20000)
    ap.add_argument("--safety-only", action="store_true", help="only the safety section")
    ap.add_argument("--compare", metavar="DIR", help="also time the safety filter of DIR")
    ap.add_argument("--rounds", type=int, default=3, help="alternating rounds for --compare")
    ap.add_argument("--passes", type=int, default=1,
                    help="safety section: run it N times, each cycle's least time")
    ap.add_argument("--kernels", default="",
                    help="safety section: only these, comma separated (legacy,numpy,compiled)")
    ap.add_argument("--root", help=argparse.SUPPRESS)
    ap.add_argument("--json-safety", type=int, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.json_safety:
        print(json.dumps(measure_safety(a.json_safety)))
        return
    n = a.cycles
    print(f"{machine_info()}; load average {os.getloadavg()[0]:.2f}")
    if a.compare:
        compare_safety(a.compare, min(n, 3000), a.rounds)
        if a.safety_only:
            return
    elif a.safety_only:
        bench_safety(min(n, 3000), a.passes, tuple(filter(None, a.kernels.split(","))))
        return
    states = _states(n)
    base = preset("default")
    nosafe = dataclasses.replace(base, limits=dataclasses.replace(base.limits, safety=False))
    bench("fusion only, dif (safety off)", nosafe, states)
    bench("dif, independent (default)", base, states)
    bench("kf, independent", dataclasses.replace(base, method="kf"), states)
    bench("dif, joint 2x2 (numpy)", dataclasses.replace(base, channels="joint"), states)
    bench("kf, joint 2x2 (numpy)",
          dataclasses.replace(base, method="kf", channels="joint"), states)
    bench("seed preset", preset("seed"), states)
    for m in ("switching", "priority", "average"):
        bench(m, dataclasses.replace(base, method=m), states)
    bench_json(states[:5000])
    bench_planner(states[:3000])
    if not a.compare:
        bench_safety(min(n, 3000), a.passes, tuple(filter(None, a.kernels.split(","))))


if __name__ == "__main__":
    main()
