"""The sweep's local process pool: worker processes with one pipe each, and no threads.

:func:`local_runs` hands one run at a time to each of ``jobs`` spawned workers and yields the
results in completion order.

Why not :class:`concurrent.futures.ProcessPoolExecutor`: its workers share one result pipe,
which a manager thread reads, and the parent keeps that pipe's write end open. A worker
terminated while it writes a result (an interrupt just as a run ends; more likely on a busy
machine, where a write of a few kilobytes is preempted midway) leaves half a message in the
pipe. The manager thread then waits for the rest for ever, and so does the shutdown that joins
it. An interrupted sweep hung instead of exiting (seen once on CI). Here only the worker holds
the other end of its own pipe, so a worker that dies, mid-message or not, gives end-of-file on
that pipe. And the parent knows which run each worker holds, so the run that killed a worker is
known exactly: it comes back as an ``error`` row, and nothing else is lost or run again.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import traceback
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from multiprocessing.connection import Connection, wait
from typing import Any

from navfusion.sweep.spec import RunSpec
from navfusion.sweep.worker import _base as _base_row
from navfusion.sweep.worker import init_worker

POLL_S = 0.2
"""Longest wait for a result (s) before the loop looks at the signal flag again."""

STOP_GRACE_S = 5.0
"""How long (s) a worker asked to stop may take before it is killed."""


class DeferredSignals:
    """While active (main thread only), SIGINT, SIGTERM and SIGHUP only set :attr:`signum`;
    :meth:`deliver` restores the old handlers and raises the signal again, so that the
    command's own handler runs between two steps of the pool, never inside one.
    """

    def __init__(self) -> None:
        self.signum: int | None = None
        self._old: dict[int, Any] = {}

    def __enter__(self) -> DeferredSignals:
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
        """Put back the handlers that were there before :meth:`__enter__`."""
        import signal

        for sig, h in self._old.items():
            signal.signal(sig, h)
        self._old.clear()

    def deliver(self) -> None:
        """Restore the handlers, then raise the noted signal again (if one came)."""
        import signal

        self.restore()
        if self.signum is not None:
            signal.raise_signal(self.signum)  # the restored handler raises here
            raise KeyboardInterrupt(signal.Signals(self.signum).name)  # if it did not

    def __exit__(self, *exc: object) -> None:
        self.restore()


def _serve(conn: Connection, fn: Callable[[RunSpec], dict[str, Any]]) -> None:
    """A worker's life: import the project once, then run each spec that comes until ``None``
    (or the parent's end closes). A result goes back as ``(True, result)``; an exception that
    ``fn`` lets out goes back as ``(False, its traceback)``."""
    init_worker()
    while True:
        try:
            spec = conn.recv()
        except (EOFError, OSError):
            return
        if spec is None:
            return
        try:
            reply: tuple[bool, Any] = (True, fn(spec))
        except Exception:
            reply = (False, traceback.format_exc())
        conn.send(reply)


class _Worker:
    """One worker process, its pipe, and the run it holds (``None``: idle)."""

    def __init__(self, ctx: Any, fn: Callable[[RunSpec], dict[str, Any]]) -> None:
        self.conn, child = ctx.Pipe(duplex=True)
        self.proc = ctx.Process(target=_serve, args=(child, fn), daemon=True,
                                name="navfusion-sweep-worker")
        try:
            self.proc.start()
        except BaseException:
            self.conn.close()
            raise
        finally:
            child.close()  # only the worker holds its end now: its death is end-of-file here
        self.spec: RunSpec | None = None

    def give(self, spec: RunSpec) -> bool:
        """Hand ``spec`` over; False if the worker's end is closed (it died since its last
        reply: the run never reached it). The spec is held either way, so that a worker
        that died is seen (end-of-file) even if the caller does not replace it."""
        self.spec = spec
        try:
            self.conn.send(spec)
        except OSError:  # EPIPE / ECONNRESET: the process is gone
            return False
        return True

    def stop(self, at_once: bool) -> None:
        """End the worker: at once (SIGTERM; its run is discarded) or after its run."""
        if at_once:
            self.proc.terminate()
        else:
            with contextlib.suppress(OSError):
                self.conn.send(None)
        self.proc.join(STOP_GRACE_S)
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join()
        self.conn.close()


def local_runs(specs: Sequence[RunSpec], jobs: int,
               fn: Callable[[RunSpec], dict[str, Any]]) -> Iterator[dict[str, Any]]:
    """``fn`` of each spec on ``jobs`` worker processes, in completion order.

    SIGINT, SIGTERM or SIGHUP stop it between two steps: the workers are terminated (their
    runs are discarded, to run again on resume) and the signal is raised again once they are
    gone. A worker process that dies (a crash of the interpreter, an out-of-memory kill: not
    an exception, which :func:`navfusion.sweep.worker.execute` turns into a row) takes only
    its own run with it, which comes back as an ``error`` row; a new worker takes its place.
    An exception that a custom ``fn`` lets out is raised here as a RuntimeError.
    """
    queue: deque[RunSpec] = deque(specs)
    ctx = mp.get_context("spawn")  # a clean interpreter per worker, as on every OS
    workers: list[_Worker] = []
    at_once = True
    with DeferredSignals() as signals:
        try:
            for _ in range(min(jobs, len(queue))):  # one by one: a failed start stops those up
                workers.append(_Worker(ctx, fn))
            for w in workers:
                if queue:
                    w.give(queue.popleft())
            while signals.signum is None and any(w.spec is not None for w in workers):
                busy = {w.conn: w for w in workers if w.spec is not None}
                for conn in wait(list(busy), timeout=POLL_S):
                    if signals.signum is not None:
                        break
                    w = busy[conn]
                    spec, w.spec = w.spec, None
                    try:
                        ok, res = conn.recv()
                    except (EOFError, OSError):
                        res = _died(w, spec)
                        w.stop(at_once=True)
                        workers[workers.index(w)] = w = _Worker(ctx, fn)
                    else:
                        if not ok:
                            raise RuntimeError(f"run {spec.run_id} raised in its worker:\n{res}")
                    if queue:  # before the row goes out: the worker is not left waiting
                        nxt = queue.popleft()
                        if not w.give(nxt):  # it died after its reply: nxt never reached it
                            w.spec = None
                            w.stop(at_once=True)
                            workers[workers.index(w)] = w = _Worker(ctx, fn)
                            w.give(nxt)  # (if this one is gone too: its end-of-file says so)
                    yield res
            at_once = signals.signum is not None
        except GeneratorExit:  # closed by the consumer (at a ``yield``)
            if signals.signum is not None:  # a signal noted while it held the row: not lost
                for w in workers:
                    w.stop(at_once=True)
                workers = []
                signals.deliver()
            raise
        finally:
            for w in workers:
                w.stop(at_once)
    signals.deliver()


def _died(w: _Worker, spec: RunSpec) -> dict[str, Any]:
    w.proc.join(STOP_GRACE_S)
    code = w.proc.exitcode
    return {"row": {**_base_row(spec), "outcome": "error",
                    "error": f"the worker process died running it (exit code {code})"},
            "trace": None}
