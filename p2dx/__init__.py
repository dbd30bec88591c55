"""p2dx: a byte-exact client for the Pioneer 2 DX (P2OS / ARIA / MobileSim) packet protocol.

Layers, bottom up:

* :mod:`p2dx.protocol` -- pure codec: checksum, command encoding, streaming framer, packet
  decoders. No I/O, no clock, raw robot units only.
* :mod:`p2dx.params` -- per-model conversion factors and limits (packaged data file).
* :mod:`p2dx.convert` -- the one place where raw units become SI units.
* transport, handshake, session and :class:`p2dx.robot.Robot` -- the I/O edge.
"""

from __future__ import annotations

import logging

__version__ = "0.1.0"

logging.getLogger(__name__).addHandler(logging.NullHandler())

__all__ = ["Robot", "__version__", "connect"]


def __getattr__(name: str):  # lazy: importing p2dx does not start the I/O layer
    if name in ("Robot", "connect"):
        from p2dx import robot

        return getattr(robot, name)
    raise AttributeError(f"module 'p2dx' has no attribute {name!r}")
