"""Benchmark: sweep runs per wall-clock minute, local pool vs one `navfusion sim` process per run.

The same N runs (``--count`` worlds of each of ``--families`` x 5 methods x 1 seed, generated
into a temporary folder) are run three ways, side by side:

* ``pool``: ``navfusion.sweep.run_sweep`` with ``--jobs`` worker processes (each imports the
  project once);
* ``in-process``: the same, one job, no pool (the per-run cost without start-up or IPC);
* ``sim processes``: one ``navfusion sim MISSION --fusion M --seed S --log F -q`` process per
  run, ``--jobs`` of them at a time (what a shell loop over ``sim`` would cost).

Prints the machine, runs/min of each, and the time 1 800 such runs would take. The runs'
outcomes decide their length (a timeout runs to the mission's timeout: a family where most
methods fail costs more per run), so compare the ways on the same N, not across families.

    python bench/sweep.py [--families corridor,offset,...] [--count 1] [--jobs 2]

``--breakdown`` measures only the in-process way and splits its CPU time per control cycle by
part (planner, safety filter, mock firmware, telemetry writing, metrics, the rest: client,
loop, other controllers), each part's own time (a part called inside another counts for the
inner one).

``--kernels numpy,numba`` runs the same runs through the local pool (``--jobs``) once per
kernel choice (``NAVFUSION_KERNELS``, navfusion/kernels.py: the workers inherit it),
alternating ``--rounds`` times, and prints wall-clock runs/min and the CPU per run (pool
workers included) of each side by side, and whether the rows (every column but ``wall_s``)
are the same. The first round of a choice compiles numba's cache if it is cold.

``--compare DIR`` (another source tree, e.g. the revision before an optimisation unpacked with
``git archive REV | tar -x -C DIR``) measures only the in-process way, on this tree and on DIR in
subprocesses, alternating ``--rounds`` times so that load changes hit both alike, and prints
the CPU time per run of each side by side (the figure to compare on a busy machine), the
1 800-run time it implies on ``--jobs`` idle cores, and whether both trees gave the same rows
(every column but ``wall_s``) in every round.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = str(Path(__file__).resolve().parents[1])
# --root DIR (internal, for --compare): measure the source tree in DIR
sys.path.insert(0, sys.argv[sys.argv.index("--root") + 1] if "--root" in sys.argv else ROOT)

from bench._machine import machine_info  # noqa: E402
from navfusion.sweep import expand, run_sweep  # noqa: E402
from navfusion.sweep.run import default_jobs  # noqa: E402

METHODS = ["dif", "kf", "switching", "priority", "average"]


def _sim_process(spec, tmp: Path) -> float:
    t0 = time.perf_counter()
    log = tmp / f"{abs(hash(spec.run_id))}.jsonl"
    subprocess.run([sys.executable, "-c", "import sys; from cli.main import cli; "
                    "sys.argv[0] = 'navfusion'; cli()", "sim", spec.mission, "--fusion",
                    spec.method, "--seed", str(spec.seed), "--log", str(log), "-q"],
                   capture_output=True, check=False)
    log.unlink(missing_ok=True)
    return time.perf_counter() - t0


def _in_process(fams: list[str], count: int) -> dict:
    """CPU and wall time (s) of the in-process way over the runs, and the runs' outcomes."""
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        specs = expand(fams, methods=METHODS, seeds=1, worlds_dir=tmp / "worlds", count=count)
        t0, c0 = time.perf_counter(), time.process_time()
        run_sweep(specs, tmp / "inproc", jobs=1)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        rows = _rows(tmp / "inproc" / "results.csv")
    digest = hashlib.sha256(json.dumps(rows, sort_keys=True).encode()).hexdigest()
    return {"n": len(specs), "cpu": cpu, "wall": wall, "rows": len(rows), "digest": digest}


PARTS = (
    ("planner", "navfusion.controllers.planner", "PlannerController", "propose"),
    ("safety filter", "navfusion.safety.guard", "SafetyGuard", "filter"),
    ("mock firmware", "firmware_mock.controller", "MockRobot", "advance_to"),
    ("mock firmware", "firmware_mock.controller", "MockRobot", "receive"),
    ("telemetry writing", "navfusion.telemetry", "TelemetryWriter", "write"),
    # the cycle records' way since the record is built as its line reads back
    ("telemetry writing", "navfusion.records", "CycleRecord", "stored_json"),
    ("telemetry writing", "navfusion.telemetry", "TelemetryWriter", "write_read_back"),
    ("metrics", "navfusion.runner", None, "summarize"),
    ("metrics", "navfusion.sweep.worker", None, "row_from_records"),
)
"""(part, module, class or None, function) timed by ``--breakdown``."""


def _instrument() -> tuple[dict[str, float], list[str]]:
    """Wrap the functions of :data:`PARTS` so that process CPU time is charged to the
    innermost part running; returns the totals (s) by part and the part stack."""
    import functools
    import importlib

    totals: dict[str, float] = {"rest (client, loop, controllers, fusion)": 0.0}
    stack = ["rest (client, loop, controllers, fusion)"]
    mark = [time.process_time()]

    def wrap(part: str, fn):  # noqa: ANN001, ANN202
        @functools.wraps(fn)
        def timed(*a, **k):  # noqa: ANN002, ANN003, ANN202
            now = time.process_time()
            totals[stack[-1]] += now - mark[0]
            mark[0] = now
            stack.append(part)
            try:
                return fn(*a, **k)
            finally:
                now = time.process_time()
                totals[stack.pop()] += now - mark[0]
                mark[0] = now
        return timed

    for part, mod, cls, name in PARTS:
        totals.setdefault(part, 0.0)
        owner = importlib.import_module(mod)
        owner = getattr(owner, cls) if cls else owner
        setattr(owner, name, wrap(part, getattr(owner, name)))
    return totals, stack


def breakdown(fams: list[str], count: int) -> None:
    """CPU per control cycle by part, in-process, over the runs."""
    import csv

    totals, _ = _instrument()
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        specs = expand(fams, methods=METHODS, seeds=1, worlds_dir=tmp / "worlds", count=count)
        c0 = time.process_time()
        run_sweep(specs, tmp / "inproc", jobs=1)
        cpu = time.process_time() - c0
        with open(tmp / "inproc" / "results.csv", newline="") as f:
            cycles = sum(int(r["cycles"] or 0) for r in csv.DictReader(f))
    print(f"{len(specs)} runs, {cycles} control cycles, in-process: CPU {cpu / len(specs):.3f} "
          f"s/run, {1e3 * cpu / max(cycles, 1):.2f} ms/cycle (sweep set-up and world "
          "generation included in the rest)")
    print(f"{'part':<42} {'ms/cycle':>9} {'share':>6}")
    for part, sec in sorted(totals.items(), key=lambda kv: -kv[1]):
        print(f"{part:<42} {1e3 * sec / max(cycles, 1):9.3f} {100 * sec / cpu:5.1f}%")


def _rows(path: Path) -> list[dict]:
    import csv

    with open(path, newline="") as f:
        return sorted(({k: v for k, v in r.items() if k != "wall_s"} for r in csv.DictReader(f)),
                      key=lambda r: r["run_id"])


def kernels(choices: list[str], fams: list[str], count: int, rounds: int, jobs: int) -> None:
    """The pool way once per kernel choice, alternating, side by side."""
    import resource

    from navfusion.kernels import ENV

    res: dict[str, list[tuple[float, float]]] = {c: [] for c in choices}
    rows: dict[str, list[dict]] = {}
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        specs = expand(fams, methods=METHODS, seeds=1, worlds_dir=tmp / "worlds", count=count)
        n = len(specs)
        before = os.environ.get(ENV)
        try:
            for r in range(rounds):
                for c in choices:
                    os.environ[ENV] = c
                    out = tmp / f"{c}-{r}"
                    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
                    me0 = time.process_time()
                    t0 = time.perf_counter()
                    run_sweep(specs, out, jobs=jobs)
                    wall = time.perf_counter() - t0
                    ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
                    cpu = (ru1.ru_utime + ru1.ru_stime - ru0.ru_utime - ru0.ru_stime
                           + time.process_time() - me0)
                    res[c].append((wall, cpu))
                    rows.setdefault(c, _rows(out / "results.csv"))
                    print(f"  round {r + 1} {c}: {wall:.1f} s wall, load average "
                          f"{os.getloadavg()[0]:.2f}", flush=True)
        finally:
            if before is None:
                os.environ.pop(ENV, None)
            else:
                os.environ[ENV] = before
    print(f"{n} runs ({len(fams)} families x {count} worlds x {len(METHODS)} methods x 1 seed), "
          f"pool of {jobs} jobs, {rounds} alternating rounds; best (median) round")
    print(f"{'kernels':<10} {'wall s':>16} {'runs/min':>9} {'CPU s/run':>16} {'1800 runs':>10}")
    for c in choices:
        wall = sorted(w for w, _ in res[c])
        cpu = sorted(x / n for _, x in res[c])
        print(f"{c:<10} {wall[0]:7.1f} ({statistics.median(wall):6.1f}) "
              f"{60 * n / wall[0]:9.0f} {cpu[0]:7.3f} ({statistics.median(cpu):6.3f}) "
              f"{1800 * wall[0] / n / 60:7.1f} min")
    same = all(rows[c] == rows[choices[0]] for c in choices)
    print(f"rows (every column but wall_s) the same for every choice: {same}")
    oc = {c: sum(r["outcome"] == "goal_reached" for r in rows[c]) for c in choices}
    col = {c: sum(int(r["collisions"] or 0) > 0 for r in rows[c]) for c in choices}
    print("goals reached: " + ", ".join(f"{c} {oc[c]}/{n}" for c in choices)
          + "; runs with a collision: " + ", ".join(f"{c} {col[c]}" for c in choices))


def compare(other: str, fams: list[str], count: int, rounds: int, jobs: int) -> None:
    """The in-process way on this tree and on ``other``, alternating, side by side."""
    trees = {"this tree": ROOT, f"compare {other}": os.path.abspath(other)}
    res: dict[str, list[dict]] = {k: [] for k in trees}
    for _ in range(rounds):
        for name, root in trees.items():
            cmd = [sys.executable, os.path.abspath(__file__), "--root", root, "--json",
                   "--families", ",".join(fams), "--count", str(count)]
            out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
            res[name].append(json.loads(out.splitlines()[-1]))
    n = res["this tree"][0]["n"]
    print(f"{n} runs ({len(fams)} families x {count} worlds x {len(METHODS)} methods x 1 seed), "
          f"in-process, {rounds} alternating rounds; best (median) round")
    idle = f"1800 runs, {jobs} idle cores"
    print(f"{'tree':<34} {'CPU s/run':>18} {'wall s/run':>18} {idle:>26}")
    for name in trees:
        cpu = sorted(r["cpu"] / r["n"] for r in res[name])
        wall = sorted(r["wall"] / r["n"] for r in res[name])
        print(f"{name[:34]:<34} {cpu[0]:8.3f} ({statistics.median(cpu):7.3f}) "
              f"{wall[0]:8.3f} ({statistics.median(wall):7.3f}) "
              f"{1800 * cpu[0] / jobs / 60:19.1f} min")
    b = {nm: min(r["cpu"] / r["n"] for r in res[nm]) for nm in trees}
    names = list(trees)
    print(f"CPU per run, compared / this tree (best rounds): {b[names[1]] / b[names[0]]:.2f}x")
    digests = {r["digest"] for rs in res.values() for r in rs}
    print(f"rows (every column but wall_s) the same in both trees, every round: "
          f"{len(digests) == 1}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--families", default="corridor,offset,room,turn,door,trap,paper")
    ap.add_argument("--count", type=int, default=1, help="worlds per family (x 5 methods)")
    ap.add_argument("--jobs", type=int, default=default_jobs())
    ap.add_argument("--compare", metavar="DIR", help="CPU per run of this tree and of DIR")
    ap.add_argument("--breakdown", action="store_true", help="CPU per cycle by part, in-process")
    ap.add_argument("--rounds", type=int, default=2,
                    help="alternating rounds for --compare and --kernels")
    ap.add_argument("--kernels", metavar="A,B",
                    help="the pool way once per NAVFUSION_KERNELS choice, e.g. numpy,numba")
    ap.add_argument("--root", help=argparse.SUPPRESS)
    ap.add_argument("--json", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.json:
        print(json.dumps(_in_process(a.families.split(","), a.count)))
        return
    print(f"machine: {machine_info()}; load average {os.getloadavg()[0]:.2f}")
    if a.breakdown:
        breakdown(a.families.split(","), a.count)
        return
    if a.kernels:
        kernels(a.kernels.split(","), a.families.split(","), a.count, a.rounds, a.jobs)
        return
    if a.compare:
        compare(a.compare, a.families.split(","), a.count, a.rounds, a.jobs)
        return
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        fams = a.families.split(",")
        specs = expand(fams, methods=METHODS, seeds=1, worlds_dir=tmp / "worlds",
                       count=a.count)
        n = len(specs)
        res = {}
        t0 = time.perf_counter()
        run_sweep(specs, tmp / "pool", jobs=a.jobs)
        res[f"pool ({a.jobs} jobs)"] = time.perf_counter() - t0
        t0, c0 = time.perf_counter(), time.process_time()
        run_sweep(specs, tmp / "inproc", jobs=1)
        res["in-process (1 job)"] = time.perf_counter() - t0
        cpu = time.process_time() - c0
        t0 = time.perf_counter()
        with ThreadPoolExecutor(a.jobs) as ex:
            list(ex.map(lambda s: _sim_process(s, tmp), specs))
        res[f"sim processes ({a.jobs} at a time)"] = time.perf_counter() - t0
    print(f"{n} runs ({len(fams)} families x {a.count} worlds x {len(METHODS)} methods x 1 seed)")
    print(f"{'way':<30} {'wall s':>8} {'runs/min':>9} {'1800 runs':>10}")
    for k, v in res.items():
        print(f"{k:<30} {v:8.1f} {60 * n / v:9.0f} {1800 * v / n / 60:8.1f} min")
    print(f"CPU per run (in-process): {cpu / n:.3f} s -> 1800 runs on {a.jobs} idle cores: "
          f"{1800 * cpu / n / a.jobs / 60:.1f} min (the other processes on a shared machine "
          "slow the wall-clock figures above)")


if __name__ == "__main__":
    main()
