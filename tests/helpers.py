"""Helpers every test directory shares (imported as ``tests.helpers``)."""

from __future__ import annotations

import time
from collections.abc import Callable


def wait_for(cond: Callable[[], object], timeout_s: float = 5.0, what: str = "condition") -> None:
    """Wait (bounded, ``timeout_s`` s) until ``cond()`` is true; fail the test otherwise.

    For state that changes in another thread or process (a mock robot, a subprocess): the
    condition is the synchronisation, polled every 2 ms; nothing sleeps a fixed time and hopes.
    """
    end = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > end:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(0.002)
