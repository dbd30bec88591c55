"""The ``mock://`` transport: the in-process mock robot in real time, opened by URL.

Registered with p2dx through the ``p2dx.transports`` entry point (pyproject.toml), so
``Robot.connect("mock://?profile=mobilesim&world=corridor")`` works while p2dx itself never
imports this package. Port forms:

* ``mock`` -- the P2OS profile (a real Pioneer 2 DX), empty world;
* ``mock:PROFILE`` -- short for ``mock://?profile=PROFILE``;
* ``mock://?profile=P&world=W&seed=N&x=X&y=Y&theta=T`` -- any of: profile (``p2os``,
  ``mobilesim``), world (built-in name or file path), seed (int), start pose x, y (m) and
  theta (rad) in the world frame.

Caller options (``open_transport(..., options=...)``) give the same settings as keywords
(``world``, ``seed``, ``start`` = (x m, y m, theta rad) or a Pose, ``baud`` = the firmware's
HOST-port speed, plus any other
:class:`~firmware_mock.controller.MockRobot` keyword); a value in the URL wins over an option.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any
from urllib.parse import parse_qs, urlsplit

from firmware_mock.controller import MockRobot
from firmware_mock.simlink import ThreadLink
from firmware_mock.world import Pose

SCHEME = "mock"
_KEYS = {"profile", "world", "seed", "x", "y", "theta"}


def parse_mock_port(port: str) -> dict[str, Any]:
    """``mock``, ``mock:PROFILE`` or a ``mock://?...`` URL -> MockRobot keywords.

    Returns only what the port says: ``profile``, ``world``, ``seed`` (int) and ``start``
    (a :class:`~firmware_mock.world.Pose`, m / rad) when any of x, y, theta is given.

    Raises:
        ValueError: not a mock port, an unknown query key, a repeated key or a bad number (the
            message does not repeat the port: the caller names it).
    """
    if port == SCHEME:
        return {}
    if not port.startswith(SCHEME + ":"):
        raise ValueError(f"not a mock port: {port!r}")
    if not port.startswith(SCHEME + "://"):
        profile = port[len(SCHEME) + 1:]
        if not profile:
            raise ValueError("empty profile after 'mock:'")
        return {"profile": profile}
    parts = urlsplit(port)
    if parts.netloc or parts.path not in ("", "/"):
        raise ValueError("the mock takes only a query (mock://?profile=...&world=...)")
    query = parse_qs(parts.query, keep_blank_values=True, strict_parsing=bool(parts.query))
    unknown = sorted(set(query) - _KEYS)
    if unknown:
        raise ValueError(f"unknown key(s) {', '.join(unknown)} "
                         f"(known: {', '.join(sorted(_KEYS))})")
    out: dict[str, Any] = {}
    vals: dict[str, str] = {}
    for k, v in query.items():
        if len(v) != 1:
            raise ValueError(f"{k} given {len(v)} times")
        vals[k] = v[0]
    if "profile" in vals:
        out["profile"] = vals["profile"]
    if "world" in vals:
        out["world"] = vals["world"]
    try:
        if "seed" in vals:
            out["seed"] = int(vals["seed"])
        if {"x", "y", "theta"} & vals.keys():
            out["start"] = Pose(float(vals.get("x", 0.0)), float(vals.get("y", 0.0)),
                                float(vals.get("theta", 0.0)))
            if not all(map(math.isfinite, (out["start"].x, out["start"].y, out["start"].theta))):
                raise ValueError("x, y and theta must be finite")
    except ValueError as exc:
        raise ValueError(f"bad number in the query: {exc}") from None
    return out


def _start(v: Any) -> Pose | None:
    if v is None or isinstance(v, Pose):
        return v
    x, y, theta = v
    return Pose(float(x), float(y), float(theta))


def mock_robot(port: str, baud: int, options: Mapping[str, Any]) -> MockRobot:
    """The MockRobot a mock port and caller options describe (URL values win)."""
    kw: dict[str, Any] = {k: v for k, v in options.items() if v is not None}
    kw.update(parse_mock_port(port))
    if "start" in kw:
        kw["start"] = _start(kw["start"])
    # ``baud`` is the client's starting speed, not the firmware's: the firmware expects its
    # own (9600, or ``options["baud"]``), as a real robot would.
    return MockRobot(**kw)


def open_mock(port: str, baud: int, options: Mapping[str, Any]) -> ThreadLink:
    """The ``mock`` :data:`p2dx.transport_registry.TransportFactory`: a real-time ThreadLink."""
    return ThreadLink(mock_robot(port, baud, options), baud=baud)


__all__ = ["SCHEME", "mock_robot", "open_mock", "parse_mock_port"]
