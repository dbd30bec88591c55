"""Run a sweep's pending runs on a local process pool or a Dask cluster; write each row as
it arrives.

:func:`run_sweep` skips the run ids already in ``results.csv`` (resume), hands the rest to the
backend, appends each row (flushed and synced) and the trace of a failed run
(``failures/<n>.json``) as they come back, and reports progress. On KeyboardInterrupt (SIGINT)
no more runs are started, runs in flight are discarded (they run again on restart) and the
interrupt propagates. Both backends call the same :func:`navfusion.sweep.worker.execute`, so a
run's row does not depend on where it ran (except ``wall_s``).
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from navfusion.sweep.pool import local_runs
from navfusion.sweep.results import ResultsFile
from navfusion.sweep.spec import RunSpec
from navfusion.sweep.worker import execute


def default_jobs() -> int:
    """Worker processes by default: the cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _local(specs: Sequence[RunSpec], jobs: int,
           fn: Callable[[RunSpec], dict[str, Any]] = execute) -> Iterator[dict[str, Any]]:
    """``fn`` of each spec, in completion order: on ``jobs`` worker processes
    (:func:`navfusion.sweep.pool.local_runs`: signals, a worker that dies), or in this
    process for ``jobs`` <= 1 (tests, profiling)."""
    if jobs <= 1:
        for s in specs:
            yield fn(s)
        return
    yield from local_runs(specs, jobs, fn)


def _dask(specs: Sequence[RunSpec], address: str) -> Iterator[dict[str, Any]]:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise RuntimeError("--scheduler needs Dask: pip install 'navfusion[cluster]'") from None
    with Client(address) as client:
        futures = client.map(execute, list(specs), pure=False)
        try:
            for f in as_completed(futures):
                yield f.result()
        finally:
            client.cancel(futures)


@dataclass
class SweepStats:
    """Counts of a sweep: runs in the list, skipped as already done, run now, reached goals
    among those run now, and the wall time (s) of this invocation."""

    total: int = 0
    skipped: int = 0
    ran: int = 0
    reached: int = 0
    wall_s: float = 0.0


class Progress:
    """A progress bar with the running success rate on a terminal, a plain line every
    ``every_s`` seconds (and at the end) otherwise."""

    def __init__(self, total: int, out: TextIO | None = None, every_s: float = 5.0) -> None:
        self.total, self.out = total, out or sys.stderr
        self.tty = self.out.isatty()
        self.every_s = every_s
        self.t0 = time.monotonic()
        self._last = -1e9

    def __call__(self, done: int, reached: int, final: bool = False) -> None:
        now = time.monotonic()
        if not (self.tty or final or now - self._last >= self.every_s):
            return
        self._last = now
        rate = done / max(now - self.t0, 1e-9) * 60
        succ = f"{100 * reached / done:5.1f}%" if done else "   - "
        eta = (self.total - done) / (rate / 60) if rate > 0 else 0
        width = 30
        fill = int(width * done / max(self.total, 1))
        line = (f"[{'#' * fill}{'.' * (width - fill)}] {done}/{self.total}  success {succ}  "
                f"{rate:.0f} runs/min  eta {eta / 60:.1f} min")
        if self.tty:
            self.out.write("\r" + line + ("\n" if final else ""))
        else:
            self.out.write(line + "\n")
        self.out.flush()


def _trace_name(run_id: str) -> str:
    return hashlib.sha1(run_id.encode()).hexdigest()[:16] + ".json"


def run_sweep(
    specs: Sequence[RunSpec],
    out: str | Path,
    *,
    jobs: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[int, int, bool], None] | None = None,
) -> SweepStats:
    """Run the specs not yet in ``out/results.csv`` and append their rows.

    Args:
        specs: the run list (:func:`navfusion.sweep.spec.expand`).
        out: the results folder (created).
        jobs: local worker processes (default :func:`default_jobs`; 1 = in this process).
        scheduler: a Dask scheduler address (``tcp://host:8786``) instead of the local pool.
        progress: called with (done, reached, final) after each row.
    """
    out = Path(out)
    (out / "failures").mkdir(parents=True, exist_ok=True)
    stats = SweepStats(total=len(specs))
    t0 = time.perf_counter()
    with ResultsFile(out / "results.csv") as results:
        done = results.done_ids()
        pending = [s for s in specs if s.run_id not in done]
        stats.skipped = len(specs) - len(pending)
        source = _dask(pending, scheduler) if scheduler else _local(pending, jobs or default_jobs())
        try:
            for res in source:
                row, trace = res["row"], res["trace"]
                if trace is not None:
                    p = out / "failures" / _trace_name(row["run_id"])
                    p.write_text(json.dumps({"row": row, **trace}), encoding="utf-8")
                results.append(row)
                stats.ran += 1
                stats.reached += row["outcome"] == "goal_reached"
                if progress:
                    progress(stats.skipped + stats.ran, stats.reached, False)
        finally:
            close = getattr(source, "close", None)
            if close:
                close()
            stats.wall_s = time.perf_counter() - t0
    if progress:
        progress(stats.skipped + stats.ran, stats.reached, True)
    return stats


def load_traces(out: str | Path) -> list[dict[str, Any]]:
    """The traces of the failed runs in ``out/failures`` (row + path + world), by run id."""
    traces = []
    for p in sorted(Path(out, "failures").glob("*.json")):
        try:
            traces.append(json.loads(p.read_text(encoding="utf-8")))
        except (OSError, ValueError):
            continue  # a trace torn by an interrupt: the contact sheet goes without it
    return sorted(traces, key=lambda t: t["row"]["run_id"])
