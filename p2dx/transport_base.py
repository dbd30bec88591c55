"""The byte-stream interface every link implements (serial, TCP bridge, pty, in-process mock).

A transport only moves bytes; framing and protocol live above it. Implementations:
``p2dx.transport`` (pyserial ``serial_for_url``) and the in-process links of ``firmware_mock``.
"""

from __future__ import annotations

from typing import Protocol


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
