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

import contextlib
import hashlib
import json
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from navfusion.sweep.results import ResultsFile
from navfusion.sweep.spec import RunSpec
from navfusion.sweep.worker import _base as _base_row
from navfusion.sweep.worker import execute, init_worker


def default_jobs() -> int:
    """Worker processes by default: the cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


class _DeferredSignals:
    """While active (main thread only), SIGINT, SIGTERM and SIGHUP only set :attr:`signum`;
    :meth:`deliver` restores the old handlers and raises the signal again, so that the
    command's own handler runs at a point where no lock of the pool is half taken.

    An exception raised by a handler in the middle of ``concurrent.futures`` (between the
    acquisitions of two futures' locks in ``wait``) can leave a lock held that the pool's
    manager thread then waits on for ever: the interrupted sweep hung instead of exiting.
    """

    def __init__(self) -> None:
        self.signum: int | None = None
        self._old: dict[int, Any] = {}

    def __enter__(self) -> _DeferredSignals:
        import signal
        import threading

        if threading.current_thread() is not threading.main_thread():
            return self
        for name in ("SIGINT", "SIGTERM", "SIGHUP"):
            sig = getattr(signal, name, None)
            if sig is not None and signal.getsignal(sig) not in (signal.SIG_IGN, None):
                self._old[sig] = signal.signal(sig, self._note)
        return self

    def _note(self, signum: int, frame: Any) -> None:
        if self.signum is None:
            self.signum = signum

    def restore(self) -> None:
        import signal

        for sig, h in self._old.items():
            signal.signal(sig, h)
        self._old.clear()

    def deliver(self) -> None:
        import signal

        self.restore()
        if self.signum is not None:
            signal.raise_signal(self.signum)  # the restored handler raises here
            raise KeyboardInterrupt(signal.Signals(self.signum).name)  # if it did not

    def __exit__(self, *exc: object) -> None:
        self.restore()


def _terminate_workers(ex: Any) -> None:
    """Stop a pool's worker processes now (their runs are discarded and run again on resume)."""
    terminate = getattr(ex, "terminate_workers", None)  # Python 3.14+
    if terminate is not None:
        terminate()
        return
    for p in list((getattr(ex, "_processes", None) or {}).values()):
        with contextlib.suppress(Exception):
            p.terminate()


def _local(specs: Sequence[RunSpec], jobs: int,
           fn: Callable[[RunSpec], dict[str, Any]] = execute) -> Iterator[dict[str, Any]]:
    """``fn`` of each spec on a pool of ``jobs`` processes, in completion order.

    At most 2 x jobs runs are handed out at a time. SIGINT, SIGTERM or SIGHUP stop it between
    two steps: the workers are terminated (their runs are discarded) and the signal is raised
    again once the pool is shut down. A worker process that dies (a crash of the
    interpreter, an out-of-memory kill: not an exception, which ``execute`` turns into a row)
    breaks the pool: the runs that were in flight become suspects and run again one at a time
    on a new pool; a suspect that breaks the pool on its own comes back as an ``error`` row.
    """
    from collections import deque

    if jobs <= 1:  # in-process: no pool to start (tests, profiling)
        for s in specs:
            yield fn(s)
        return
    queue: deque[RunSpec] = deque(specs)
    suspects: deque[RunSpec] = deque()
    with _DeferredSignals() as signals:
        while queue or suspects:
            yield from _pool_round(queue, suspects, jobs, fn, signals)
            if signals.signum is not None:
                break
    signals.deliver()


def _pool_round(queue: Any, suspects: Any, jobs: int, fn: Callable[[RunSpec], dict[str, Any]],
                signals: _DeferredSignals) -> Iterator[dict[str, Any]]:
    """One pool's life: hand out runs until all are done, the pool breaks, or a signal came."""
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    # spawn: a clean interpreter per worker (no fork of a threaded parent), as on every OS
    ex = ProcessPoolExecutor(jobs, mp_context=mp.get_context("spawn"), initializer=init_worker)
    inflight: dict[Any, tuple[RunSpec, bool]] = {}
    broken = False
    try:
        while not broken and (queue or suspects or inflight):
            if signals.signum is not None:
                _terminate_workers(ex)  # the runs in flight are discarded: do not wait
                return
            if suspects and not inflight:
                s = suspects.popleft()
                inflight[ex.submit(fn, s)] = (s, True)
            alone = any(a for _, a in inflight.values())
            while not alone and not suspects and queue and len(inflight) < 2 * jobs:
                s = queue.popleft()
                inflight[ex.submit(fn, s)] = (s, False)
            # a timeout: a signal only sets a flag, which this loop must come round to see
            done, _ = wait(list(inflight), timeout=0.2, return_when=FIRST_COMPLETED)
            for f in done:
                s, alone = inflight.pop(f)
                try:
                    res = f.result()
                except BrokenProcessPool:
                    broken = True
                    if alone:
                        yield {"row": {**_base_row(s), "outcome": "error", "error":
                                       "the worker process died running it alone"},
                               "trace": None}
                    else:
                        suspects.append(s)
                    continue
                yield res
        if broken:
            for s, _ in inflight.values():
                suspects.append(s)
            inflight.clear()
    finally:
        ex.shutdown(wait=True, cancel_futures=True)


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
