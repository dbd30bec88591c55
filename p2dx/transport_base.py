"""The byte-stream interface every link implements (serial, TCP bridge, pty, in-process mock).

A transport only moves bytes; framing and protocol live above it. Implementations:
``p2dx.transport`` (pyserial ``serial_for_url``) and whatever registers a URL scheme in
:mod:`p2dx.transport_registry` (firmware_mock's ``mock://``).
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable


class Transport(Protocol):
    """A full-duplex byte link."""

    description: str
    """Human-readable name of the port, used in error messages (e.g. ``/dev/ttyUSB0``)."""

    def read(self, max_bytes: int, timeout_s: float) -> bytes:
        """Return up to ``max_bytes`` bytes, waiting at most ``timeout_s`` seconds.

        Returns ``b""`` on timeout. Raises :class:`p2dx.errors.LinkClosed` (or another
        :class:`p2dx.errors.TransportError`) when the link is gone.
        """
        ...

    def write(self, data: bytes) -> None:
        """Send ``data``; raises :class:`p2dx.errors.TransportError` when the link is gone."""
        ...

    def set_baud(self, baud: int) -> None:
        """Change the line speed (bits/s); a no-op for links without one (TCP)."""
        ...

    @property
    def baud(self) -> int:
        """Current line speed (bits/s); 0 if the link has none."""
        ...

    @property
    def is_serial(self) -> bool:
        """True for a serial line (tty, pty, rfc2217), False for raw TCP / in-process links."""
        ...

    def close(self) -> None:
        """Close the link (idempotent)."""
        ...


@runtime_checkable
class SimulatedTransport(Transport, Protocol):
    """A transport to a simulated robot that can also tell the truth about it.

    A simulator's transport (firmware_mock's ``mock://`` links) offers these so that an
    application can log what really happened next to what the robot reported, without
    knowing which simulator it talks to.
    """

    def ground_truth(self) -> dict[str, Any]:
        """Now: ``true_pose`` [x m, y m, theta rad] (world frame), ``collisions`` (count),
        ``stalled`` (bool)."""
        ...

    def simulation_info(self) -> dict[str, Any]:
        """Fixed facts: ``clock`` ("simulated" / "real time"), ``seed``, ``profile``,
        ``sonar_noise_m`` (std, m), ``world_geometry`` (``name``, ``segments`` [[x1, y1, x2,
        y2]] m, ``circles`` [[cx, cy, r]] m)."""
        ...
