"""Opening a :class:`~p2dx.robot.Robot`: the port (or a given transport), the optional wire
capture, the handshake, and the clean-up when any of it fails (:meth:`Robot.connect`)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from p2dx.clock import Clock
from p2dx.connect_options import ConnectOptions
from p2dx.errors import TransportError
from p2dx.exit_guard import safe_close
from p2dx.handshake import handshake
from p2dx.linkio import LinkIO
from p2dx.session import shutdown_packets
from p2dx.transport_base import Transport

if TYPE_CHECKING:
    from p2dx.robot import Robot


def open_robot(
    cls: type[Robot],
    port: str | Transport,
    baud: int,
    model: str | None,
    clock: Clock,
    capture: str | Path | Any | None,
    sigterm_held: bool,
    o: ConnectOptions,
) -> Robot:
    """Open ``port``, run the handshake and build ``cls`` on the link (see
    :meth:`Robot.connect`); on any failure nothing is left open (the robot is sent its
    closing packets if the handshake got that far)."""
    if isinstance(port, str):
        port_s = port

        def opener() -> Transport:
            from p2dx.transport import open_transport

            return open_transport(port_s, baud, options=o.transport_options)

        transport = opener()
        reopen_fn: Callable[[], Transport] | None = o.reopen or opener
    else:
        transport = port
        reopen_fn = o.reopen
    own = False
    if capture is not None and not hasattr(capture, "write"):
        capture = open_capture(capture, transport, baud)
        own = True
    io = LinkIO(transport, clock, capture=capture)
    try:
        # On failure (or Ctrl-C) the handshake itself sends CLOSE int 1 if it got that far.
        result = handshake(io, reopen=reopen_fn, **o.handshake_kwargs(model))
    except BaseException:
        safe_close(io.transport)
        if own:
            safe_close(capture)
        raise
    try:
        return cls(io, result, opener=reopen_fn, options=o, model=model, own_capture=own,
                   sigterm_held=sigterm_held)
    except BaseException:  # the robot is open: never leave it so
        try:
            io.write_all(shutdown_packets(), final=True)
        except Exception:
            pass
        safe_close(io.transport)
        if own:
            safe_close(capture)
        raise


def open_capture(path: str | Path, transport: Transport, baud: int) -> Any:
    """A :class:`p2dx.capture.CaptureWriter` on ``path`` with the link's header."""
    try:
        from p2dx.capture import CaptureWriter
    except ImportError as exc:
        raise TransportError("--capture needs p2dx.capture (not available in this build)") from exc
    header = {"port": transport.description, "baud": baud, "source": "p2dx.robot"}
    return CaptureWriter(str(path), header)
