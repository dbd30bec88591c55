"""Open a link from one port string: a registered scheme (``mock://``), else pyserial's URL.

Everything pyserial's :func:`serial.serial_for_url` accepts works; errors come back as
:class:`~p2dx.errors.TransportError` / :class:`~p2dx.errors.LinkClosed` with a hint a user can act
on (group membership for ``Permission denied``, another program for ``Access is denied``, the list
of ports for a name that does not exist). Only this module imports pyserial.
"""

from __future__ import annotations

import errno
import logging
import re
import sys
from collections.abc import Mapping
from typing import Any

from p2dx.errors import LinkClosed, TransportError
from p2dx.protocol.commands import PIONEER_BAUDS  # noqa: F401 (importable from here)
from p2dx.transport_base import Transport
from p2dx.transport_registry import open_registered

log = logging.getLogger("p2dx.transport")

WRITE_TIMEOUT_S = 1.0
"""A write that cannot complete within this time (s) raises TransportError."""


def _available_ports() -> str:
    try:
        from serial.tools import list_ports

        ports = [p.device for p in list_ports.comports()]
    except Exception:  # pragma: no cover - list_ports itself failed
        ports = []
    return ", ".join(ports) if ports else "none found"


def _hint(port: str, exc: BaseException) -> str:
    """Turn a pyserial/OS error while opening ``port`` into one actionable sentence."""
    text = str(exc)
    low = text.lower()
    err = getattr(exc, "errno", None)
    if err is None and exc.args and isinstance(exc.args[0], int):
        err = exc.args[0]
    if err == errno.EACCES or "permission denied" in low:
        if port.startswith("/dev/"):
            return (
                f"cannot open {port}: permission denied; add yourself to the dialout group "
                "(Debian/Ubuntu: sudo usermod -aG dialout $USER) or uucp (Arch) and log in again"
            )
        return f"cannot open {port}: permission denied"
    if "access is denied" in low:
        return f"cannot open {port}: access is denied: another program holds the port (close it)"
    if "could not exclusively lock" in low or err == errno.EWOULDBLOCK:
        return f"cannot open {port}: another program has it open (exclusive lock held)"
    if (
        err == errno.ENOENT
        or "no such file" in low
        or "cannot find the file" in low
        or "filenotfound" in low
    ):
        return f"cannot open {port}: no such port; available ports: {_available_ports()}"
    if "connection refused" in low or err == errno.ECONNREFUSED:
        return f"cannot open {port}: connection refused (is the simulator or bridge running?)"
    if "name or service not known" in low or "nodename nor servname" in low or (
        "getaddrinfo failed" in low
    ):
        return f"cannot open {port}: host not found (check the name, or use an IP address)"
    if "timed out" in low:
        return f"cannot open {port}: no answer (timed out): is the host up and the port open?"
    # pyserial prefixes its own "Could not open port PORT: "; the port is already named
    text = re.sub(r"^could not open port [^:]*(:[^:]*)?: ", "", text, flags=re.IGNORECASE)
    return f"cannot open {port}: {text}"


_TCP_SCHEMES = ("socket", "rfc2217")


def check_tcp_url(port: str) -> None:
    """Refuse a ``socket://`` / ``rfc2217://`` URL pyserial would reject with its internals
    (a missing or out-of-range port, no host), in words that say what to write instead.

    Raises:
        TransportError: ``cannot open PORT: ...``.
    """
    from urllib.parse import urlsplit

    scheme = port.split("://", 1)[0].lower()
    if scheme not in _TCP_SCHEMES or "://" not in port:
        return
    form = f"{scheme}://HOST:PORT, e.g. {scheme}://127.0.0.1:8101"
    rest = port.split("://", 1)[1]
    netloc = rest.split("?", 1)[0].split("/", 1)[0]
    host, sep, num = netloc.rpartition(":")
    if not sep:
        raise TransportError(f"cannot open {port}: no TCP port given ({form})")
    if not host:
        raise TransportError(f"cannot open {port}: no host given ({form})")
    try:
        n = int(num)
    except ValueError:
        raise TransportError(
            f"cannot open {port}: TCP port {num!r} is not a number ({form})"
        ) from None
    if not 1 <= n <= 65535:
        raise TransportError(f"cannot open {port}: TCP port {n} is out of range (1 to 65535)")
    try:
        urlsplit(port)
    except ValueError as exc:
        raise TransportError(f"cannot open {port}: {exc} ({form})") from None


def _is_disconnect(exc: BaseException) -> bool:
    low = str(exc).lower()
    return any(
        s in low
        for s in (
            "socket disconnected",
            "device disconnected",
            "returned no data",
            "broken pipe",
            "connection reset",
            "input/output error",
            "bad file descriptor",
            "attempting to use a port that is not open",
        )
    ) or isinstance(exc, (BrokenPipeError, ConnectionResetError, EOFError))


class SerialTransport:
    """A :class:`~p2dx.transport_base.Transport` over a pyserial port object.

    ``read`` returns as soon as any byte has arrived (then takes whatever else is already
    buffered), so a SIP is handed on when its last byte lands, not when a timer fires.
    """

    def __init__(self, ser: Any, description: str, is_serial: bool) -> None:
        self._ser = ser
        self.description = description
        self._is_serial = is_serial
        self._timeout: float | None = None
        self._is_socket = type(ser).__module__.endswith("protocol_socket")
        self._closed = False

    # -- Transport protocol -------------------------------------------------------------------
    def _set_timeout(self, t: float) -> None:
        if t != self._timeout:
            self._ser.timeout = t
            self._timeout = t

    def read(self, max_bytes: int, timeout_s: float) -> bytes:
        """Up to ``max_bytes`` bytes, waiting at most ``timeout_s`` s for the first one."""
        if self._closed:
            raise LinkClosed(f"{self.description}: port is closed")
        try:
            self._set_timeout(max(0.0, timeout_s))
            first = self._ser.read(1)
            if not first or max_bytes <= 1:
                return bytes(first)
            if self._is_socket:
                # in_waiting of socket:// is 0/1 (select); read the rest non-blocking instead.
                self._set_timeout(0.0)
                return bytes(first) + bytes(self._ser.read(max_bytes - 1))
            n = min(self._ser.in_waiting, max_bytes - 1)
            return bytes(first) + (bytes(self._ser.read(n)) if n > 0 else b"")
        except Exception as exc:  # pyserial raises SerialException / OSError / others
            raise self._error("read", exc) from exc

    def write(self, data: bytes) -> None:
        """Send all of ``data``."""
        if self._closed:
            raise LinkClosed(f"{self.description}: port is closed")
        try:
            self._ser.write(data)
        except Exception as exc:
            raise self._error("write", exc) from exc

    def set_baud(self, baud: int) -> None:
        """Change the local line speed (ignored by socket://)."""
        try:
            self._ser.baudrate = baud
        except Exception as exc:
            raise self._error("set baud", exc) from exc

    @property
    def baud(self) -> int:
        """Current line speed (bits/s); 0 for a raw TCP link."""
        return int(self._ser.baudrate) if self._is_serial else 0

    @property
    def is_serial(self) -> bool:
        """True for a tty/pty/COM port or rfc2217 port server."""
        return self._is_serial

    def close(self) -> None:
        """Drain pending output, then close (idempotent)."""
        if self._closed:
            return
        self._closed = True
        try:
            if self._is_serial:
                self._ser.flush()
        except Exception:
            pass
        try:
            self._ser.close()
        except Exception:
            pass

    # -- helpers -------------------------------------------------------------------------------
    def _error(self, op: str, exc: BaseException) -> TransportError:
        if self._is_socket and (_is_disconnect(exc) or self._closed):
            # pyserial's "socket disconnected" and the like: say it in the user's words
            return LinkClosed(f"{self.description}: the other end closed the connection ({op})")
        if self._closed:
            return LinkClosed(f"{self.description}: port closed ({op})")
        if "returned no data" in str(exc).lower():  # pyserial's words for a vanished tty
            return LinkClosed(f"{self.description}: the device disconnected, or another "
                              f"program is reading the port ({op})")
        if _is_disconnect(exc):
            return LinkClosed(f"{self.description}: link closed during {op} ({exc})")
        return TransportError(f"{self.description}: {op} failed: {exc}")

    def __repr__(self) -> str:
        return f"SerialTransport({self.description!r})"


_COM = re.compile(r"^COM\d+$", re.IGNORECASE)


def open_transport(
    port: str,
    baud: int = 9600,
    *,
    exclusive: bool = True,
    options: Mapping[str, Any] | None = None,
) -> Transport:
    """Open ``port`` at ``baud`` bits/s and return a :class:`~p2dx.transport_base.Transport`.

    Args:
        port: a URL whose scheme is registered (:mod:`p2dx.transport_registry`, e.g.
            ``mock://?profile=mobilesim`` from firmware_mock) or its short form (``mock``,
            ``mock:mobilesim``); otherwise ``/dev/ttyUSB0``, ``COM3``, ``socket://host:8101``,
            ``rfc2217://host:port`` or any other pyserial URL.
        baud: line speed (9600 default, the Pioneer HOST port's); ignored by ``socket://``.
        exclusive: lock a real serial device against a second opener (POSIX advisory lock).
        options: keyword options for a registered transport (e.g. the mock's ``world``,
            ``seed``, ``start``); pyserial ports take none and ignore them.

    Raises:
        TransportError: the port cannot be opened; the message says why and what to do.
    """
    registered = open_registered(port, baud, options)
    if registered is not None:
        return registered
    try:
        import serial
    except ImportError as exc:  # pragma: no cover - pyserial is a dependency
        raise TransportError("pyserial is not installed: pip install pyserial") from exc
    is_url = "://" in port
    scheme = port.split("://", 1)[0].lower() if is_url else ""
    check_tcp_url(port)
    is_serial = scheme in ("", "rfc2217", "hwgrep", "spy", "alt")
    name = port
    if not is_url and _COM.match(port) and int(port[3:]) >= 10 and sys.platform == "win32":
        name = "\\\\.\\" + port
    # write_timeout: a write to a wedged adapter fails (TransportError) instead of hanging
    # the program, so close() and the link-loss path always finish.
    kwargs: dict[str, Any] = {
        "baudrate": baud,
        "timeout": 0.05,
        "write_timeout": WRITE_TIMEOUT_S,
        "do_not_open": True,
    }
    try:
        ser = serial.serial_for_url(name, **kwargs)
        if not is_url and exclusive and sys.platform != "win32":
            ser.exclusive = True
        # No DTR/RTS toggling: leave the modem lines alone (they fail with ENOTTY on ptys).
        ser.open()
    except ValueError as exc:
        raise TransportError(f"cannot open {port}: {exc}") from exc
    except Exception as exc:  # SerialException, OSError, BrokenPipeError (rfc2217) ...
        raise TransportError(_hint(port, exc)) from exc
    log.info("opened %s at %d baud", port, baud)
    return SerialTransport(ser, port, is_serial)
