"""numba's ``njit`` or its stand-in for navfusion's compiled kernels: :mod:`p2dx.jit`'s (one
stand-in for the whole project), under the name navfusion's kernel modules import.

The compiled-kernel modules (navfusion/safety/compiled.py, compiled_echoes.py,
pathfield_compiled.py, localmap_compiled.py, planner_compiled.py, worldgen/grid_compiled.py)
import it from here; which path runs is chosen by :mod:`navfusion.kernels`.
"""

from __future__ import annotations

from p2dx.jit import AVAILABLE, njit

__all__ = ["AVAILABLE", "njit"]
