"""A loopback TCP proxy for the fault suite: client <-> proxy <-> the mock's TCP endpoint.

Listens on 127.0.0.1 only (port 0: a free one) and forwards each accepted connection to the
upstream ``host:port`` in one thread with a bounded ``select`` loop. Faults, switched from the
test at any time: :meth:`stall` (bytes both ways are held back and thrown away for a while, as
a radio fade loses them), :meth:`cut` (every open connection is closed: the client sees the
socket close), :meth:`refuse` (new connections are accepted and closed at once, as a dead
server), and ``echo`` (what the client sends also comes back to it).
"""

from __future__ import annotations

import contextlib
import select
import socket
import threading
import time


class TcpProxy:
    """See the module docstring. Use as a context manager (``close`` stops the thread)."""

    def __init__(self, upstream: tuple[str, int]) -> None:
        self.upstream = upstream
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(4)
        self.port = self.sock.getsockname()[1]
        self.url = f"socket://127.0.0.1:{self.port}"
        self.echo = False
        self.refusing = False
        self.connections = 0
        self.bytes_up = 0
        self.bytes_down = 0
        self._stall_until = 0.0
        self._cut = threading.Event()
        self._stop = threading.Event()
        self._pairs: list[tuple[socket.socket, socket.socket]] = []
        self._thread = threading.Thread(target=self._run, name="tcp-proxy", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ faults
    def stall(self, seconds: float) -> None:
        """Lose every byte, both ways, for ``seconds`` from now."""
        self._stall_until = time.monotonic() + seconds

    def cut(self) -> None:
        """Close every open connection (the client reads EOF / a reset)."""
        self._cut.set()

    def refuse(self, on: bool = True) -> None:
        """Accept and close new connections at once (``on``), or serve them again."""
        self.refusing = on

    # ------------------------------------------------------------------ loop
    def _run(self) -> None:
        while not self._stop.is_set():
            socks = [self.sock] + [s for pair in self._pairs for s in pair]
            r, _, _ = select.select(socks, [], [], 0.02)
            if self._cut.is_set():
                self._cut.clear()
                for a, b in self._pairs:
                    for s in (a, b):
                        with contextlib.suppress(OSError):
                            s.close()
                self._pairs = []
                continue
            for s in r:
                if s is self.sock:
                    self._accept()
                    continue
                self._forward(s)

    def _accept(self) -> None:
        try:
            client, _ = self.sock.accept()
        except OSError:
            return
        if self.refusing:
            with contextlib.suppress(OSError):
                client.close()
            return
        try:
            up = socket.create_connection(self.upstream, timeout=2.0)
        except OSError:
            with contextlib.suppress(OSError):
                client.close()
            return
        for s in (client, up):
            s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.connections += 1
        self._pairs.append((client, up))

    def _forward(self, s: socket.socket) -> None:
        pair = next((p for p in self._pairs if s in p), None)
        if pair is None:
            return
        client, up = pair
        try:
            data = s.recv(4096)
        except OSError:
            data = b""
        if not data:
            self._drop(pair)
            return
        if time.monotonic() < self._stall_until:
            return  # lost in the fade
        try:
            if s is client:
                up.sendall(data)
                self.bytes_up += len(data)
                if self.echo:
                    client.sendall(data)
            else:
                client.sendall(data)
                self.bytes_down += len(data)
        except OSError:
            self._drop(pair)

    def _drop(self, pair: tuple[socket.socket, socket.socket]) -> None:
        for x in pair:
            with contextlib.suppress(OSError):
                x.close()
        with contextlib.suppress(ValueError):
            self._pairs.remove(pair)

    # ------------------------------------------------------------------ lifetime
    def close(self) -> None:
        """Stop the thread and close every socket."""
        self._stop.set()
        self._thread.join(timeout=5)
        for a, b in self._pairs:
            for s in (a, b):
                with contextlib.suppress(OSError):
                    s.close()
        with contextlib.suppress(OSError):
            self.sock.close()

    def __enter__(self) -> TcpProxy:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
