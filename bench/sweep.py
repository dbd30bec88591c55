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
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--families", default="corridor,offset,room,turn,door,trap,paper")
    ap.add_argument("--count", type=int, default=1, help="worlds per family (x 5 methods)")
    ap.add_argument("--jobs", type=int, default=default_jobs())
    a = ap.parse_args()
    print(f"machine: {machine_info()}; load average {os.getloadavg()[0]:.2f}")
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
