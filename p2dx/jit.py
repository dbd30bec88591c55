"""numba's ``njit`` where the ``fast`` extra is installed, else a stand-in that leaves the
function as it is (the same source then runs as plain Python: slow, but the same answers).

Every compiled-kernel module imports it from here (p2dx is the bottom layer: p2dx's own
footprint_compiled.py, firmware_mock's sonar_compiled.py and ticks_compiled.py, and
navfusion's, through :mod:`navfusion.jit`); which path runs is the caller's choice
(:mod:`navfusion.kernels` for the navigator and the simulator; p2dx itself never reads the
switch). Importing this module imports numba (~0.3 s) when it is installed.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

try:  # the extra: pip install 'navfusion[fast]'
    from numba import njit

    AVAILABLE = True
except ImportError:  # pragma: no cover - exercised where numba is absent
    AVAILABLE = False

    def njit(*args: Any, **kwargs: Any) -> Any:  # type: ignore[no-redef]
        def wrap(f: Callable[..., Any]) -> Callable[..., Any]:
            return f
        return wrap if not args or not callable(args[0]) else args[0]

__all__ = ["AVAILABLE", "njit"]
