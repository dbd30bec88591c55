"""Transports by URL scheme: one registry, filled from package entry points.

A port string names its transport by scheme, the way pyserial finds its URL handlers and
python-can its interfaces: ``mock://?profile=mobilesim`` goes to whatever registered the
``mock`` scheme. A package offers a transport by declaring an entry point in the group
:data:`ENTRY_POINT_GROUP` (``p2dx.transports``), name = scheme, value = a
:data:`TransportFactory`::

    [project.entry-points."p2dx.transports"]
    mock = "firmware_mock.transport:open_mock"

or, at run time, with :func:`register_transport`. Entry points are read (not imported) when a
port string is opened, and only the one whose scheme matches is imported, so opening
``/dev/ttyUSB0`` never loads the mock. A port with no registered scheme (``/dev/ttyUSB0``,
``COM3``, ``socket://``, ``rfc2217://``, ``loop://``) is pyserial's (:mod:`p2dx.transport`).

Short forms: a port ``NAME`` or ``NAME:ARG`` (no ``://``) whose ``NAME`` is a registered
scheme goes to that factory unchanged (``mock``, ``mock:mobilesim``); the factory parses it.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Mapping
from importlib import metadata
from typing import Any

from p2dx.errors import TransportError
from p2dx.transport_base import Transport

log = logging.getLogger("p2dx.transport")

ENTRY_POINT_GROUP = "p2dx.transports"
"""The entry-point group a package declares its transports in (name = URL scheme)."""

TransportFactory = Callable[[str, int, Mapping[str, Any]], Transport]
"""``factory(port, baud, options) -> Transport``: ``port`` is the whole port string as given
(URL or short form), ``baud`` the starting line speed (bits/s), ``options`` the caller's
keyword options for this transport (may be empty). Raises ``TransportError`` (or ``ValueError``
/ ``TypeError`` for bad options, turned into ``TransportError`` by :func:`open_registered`)."""

_lock = threading.Lock()
_factories: dict[str, TransportFactory] = {}


def _norm(scheme: str) -> str:
    s = scheme.strip().lower()
    if not s or not all(c.isalnum() or c in "+-." for c in s) or not s[0].isalpha():
        raise ValueError(f"not a URL scheme: {scheme!r}")
    return s


def register_transport(scheme: str, factory: TransportFactory, *, replace: bool = False) -> None:
    """Register ``factory`` for ports ``SCHEME://...`` (and the short forms ``SCHEME[:ARG]``).

    Raises:
        ValueError: ``scheme`` is not a URL scheme, or is taken and ``replace`` is False.
    """
    s = _norm(scheme)
    with _lock:
        if s in _factories and not replace and _factories[s] is not factory:
            raise ValueError(f"transport scheme {s!r} is already registered")
        _factories[s] = factory


def unregister_transport(scheme: str) -> None:
    """Forget a run-time registration (entry points are found again on the next lookup)."""
    with _lock:
        _factories.pop(_norm(scheme), None)


def _entry_points() -> dict[str, metadata.EntryPoint]:
    try:
        eps = metadata.entry_points(group=ENTRY_POINT_GROUP)
    except Exception:  # pragma: no cover - broken metadata of some installed package
        log.exception("reading entry points of %s", ENTRY_POINT_GROUP)
        return {}
    return {ep.name.lower(): ep for ep in eps}


def transport_schemes() -> list[str]:
    """Every scheme a port can use besides pyserial's: registered ones and entry points."""
    with _lock:
        names = set(_factories)
    return sorted(names | set(_entry_points()))


def find_transport(scheme: str) -> TransportFactory | None:
    """The factory for ``scheme`` (imports its entry point on first use), or None."""
    s = scheme.lower()
    with _lock:
        f = _factories.get(s)
    if f is not None:
        return f
    ep = _entry_points().get(s)
    if ep is None:
        return None
    try:
        f = ep.load()
    except Exception as exc:
        raise TransportError(f"transport {s!r} ({ep.value}) cannot be loaded: {exc}") from exc
    with _lock:
        return _factories.setdefault(s, f)


def scheme_of(port: str) -> str | None:
    """The registered scheme ``port`` names (``mock://x``, ``mock``, ``mock:p``), else None.

    None means the port is pyserial's (a device, ``COM3``, or a pyserial URL).
    """
    if "://" in port:
        head = port.split("://", 1)[0]
    else:
        head = port.split(":", 1)[0]
        if not head or len(head) == 1:  # ``C:\\...``, ``/dev/x``: never a short form
            return None
    try:
        s = _norm(head)
    except ValueError:
        return None
    return s if find_transport(s) is not None else None


def open_registered(
    port: str, baud: int, options: Mapping[str, Any] | None = None
) -> Transport | None:
    """Open ``port`` with its registered transport, or return None if no scheme matches.

    Raises:
        TransportError: the factory failed (the message names the port).
    """
    s = scheme_of(port)
    if s is None:
        return None
    factory = find_transport(s)
    assert factory is not None
    try:
        return factory(port, baud, dict(options or {}))
    except TransportError:
        raise
    except (ValueError, TypeError, OSError) as exc:
        raise TransportError(f"cannot open {port}: {exc}") from exc


__all__ = [
    "ENTRY_POINT_GROUP",
    "TransportFactory",
    "find_transport",
    "open_registered",
    "register_transport",
    "scheme_of",
    "transport_schemes",
    "unregister_transport",
]
