"""Exception tree of the driver. Library code raises these; the CLI turns them into messages."""

from __future__ import annotations


class P2dxError(Exception):
    """Base of every error the driver raises on purpose."""


class TransportError(P2dxError):
    """The port could not be opened, or the link failed while in use."""


class LinkClosed(TransportError):
    """The other end closed the link (TCP peer gone, pty master closed, USB adapter pulled)."""


class SyncError(P2dxError):
    """The connection handshake failed; ``stage`` names the step (e.g. ``SYNC0``, ``OPEN``)."""

    def __init__(self, stage: str, message: str) -> None:
        self.stage = stage
        super().__init__(message)


class LinkLost(P2dxError):
    """No SIP arrived for longer than the link-loss timeout."""


class CommandError(P2dxError, ValueError):
    """A command argument is outside what the robot model accepts."""


class UnknownModel(P2dxError, ValueError):
    """A robot model name that is not in the packaged table; the message lists the known ones."""
