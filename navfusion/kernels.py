"""Which implementation of the hot numeric kernels runs: numba-compiled or numpy.

The compiled kernels (the ``fast`` extra, numba) give the same answers as the numpy ones; they
only run faster. One switch picks them for every module that has them (the safety filter, and
any other module that grows a compiled path): the environment variable ``NAVFUSION_KERNELS``,

- ``numpy``: the numpy path everywhere;
- ``numba``: the compiled path; an error where numba is not installed;
- ``auto`` (the default): the compiled path where numba is installed, numpy otherwise.

The compiled kernels are cached on disk (numba ``cache=True``, in ``__pycache__`` beside the
modules): the first use after an install or a change of their source compiles them (the
safety filter's: see docs/safety.md, "Compiled kernels"), later processes load them.

A module asks :func:`use_compiled` once, when its object is built, so a test can set the
variable with ``monkeypatch.setenv`` before building.
"""

from __future__ import annotations

import importlib.util
import os

ENV = "NAVFUSION_KERNELS"
"""The environment variable that picks the kernels."""

DEFAULT = "auto"
"""The choice when :data:`ENV` is unset."""

CHOICES = ("numpy", "numba", "auto")


def numba_installed() -> bool:
    """True when numba can be imported (without importing it: that takes ~0.3 s)."""
    return importlib.util.find_spec("numba") is not None


def use_compiled(requested: bool | None = None) -> bool:
    """Whether to run the compiled kernels.

    Args:
        requested: an explicit choice from the caller (True: compiled, an error without numba;
            False: numpy); None reads :data:`ENV`.

    Raises:
        RuntimeError: compiled kernels asked for where numba is missing, or :data:`ENV` holds a
            value other than :data:`CHOICES`.
    """
    if requested is None:
        choice = os.environ.get(ENV, DEFAULT).strip().lower() or DEFAULT
        if choice not in CHOICES:
            raise RuntimeError(f"{ENV}={choice!r}: expected one of {', '.join(CHOICES)}")
        if choice == "numpy":
            return False
        if choice == "auto":
            return numba_installed()
        requested = True
    if requested and not numba_installed():
        raise RuntimeError(f"compiled kernels need numba: pip install 'navfusion[fast]' "
                           f"(or set {ENV}=numpy)")
    return bool(requested)
