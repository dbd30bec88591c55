"""A command on a pseudo-terminal, as a user's shell runs it: keys in, the screen out.

The pty is the child's controlling terminal (its own session), so Ctrl-C typed into it is a
SIGINT from the line discipline, as on a real terminal. :meth:`PtySession.expect` synchronises
on what the command printed (bounded); nothing sleeps and hopes.
"""

from __future__ import annotations

import fcntl
import os
import re
import select
import subprocess
import sys
import termios
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
NAVFUSION = [sys.executable, "-c", "from cli.main import cli; cli()"]


def env() -> dict[str, str]:
    """The environment for a child ``navfusion``: this source tree first on the path."""
    e = dict(os.environ)
    e["PYTHONPATH"] = str(ROOT) + os.pathsep + e.get("PYTHONPATH", "")
    e.setdefault("TERM", "xterm")
    return e


def _controlling_tty() -> None:  # runs in the child, after setsid: fd 0 is the pty's slave
    fcntl.ioctl(0, termios.TIOCSCTTY, 0)


class PtySession:
    """``args`` run with stdin, stdout and stderr on a new pty; ``text`` is all it printed."""

    def __init__(self, args: list[str], cwd: Path = ROOT) -> None:
        self.master, self.slave = os.openpty()
        self.attrs_before = termios.tcgetattr(self.slave)
        self.proc = subprocess.Popen(
            args, cwd=cwd, env=env(), stdin=self.slave, stdout=self.slave, stderr=self.slave,
            start_new_session=True, preexec_fn=_controlling_tty,  # noqa: PLW1509
        )
        self.text = ""

    def _pump(self, timeout_s: float) -> bool:
        """Read what is there within ``timeout_s``; False when the child closed the pty."""
        r, _, _ = select.select([self.master], [], [], timeout_s)
        if not r:
            return True
        try:
            data = os.read(self.master, 65536)
        except OSError:  # EIO: every slave fd closed (the child exited)
            return False
        self.text += data.decode("utf-8", "replace")
        return bool(data)

    def expect(self, pattern: str, timeout_s: float = 20.0, since: int = 0) -> re.Match[str]:
        """Wait (bounded) until the output from offset ``since`` matches ``pattern``."""
        end = time.monotonic() + timeout_s
        rx = re.compile(pattern)
        while True:
            m = rx.search(self.text, since)
            if m:
                return m
            if time.monotonic() > end:
                raise AssertionError(f"timed out after {timeout_s} s waiting for {pattern!r}; "
                                     f"output tail:\n{self.text[-1500:]}")
            self._pump(0.05)

    def send(self, data: bytes) -> None:
        """Type ``data`` into the terminal."""
        os.write(self.master, data)

    def wait(self, timeout_s: float = 20.0) -> int:
        """Wait (bounded) for the child to exit, reading its output; its exit code."""
        end = time.monotonic() + timeout_s
        while self.proc.poll() is None:
            if time.monotonic() > end:
                raise AssertionError(f"still running after {timeout_s} s:\n{self.text[-1500:]}")
            self._pump(0.05)
        while self._pump(0.05) and select.select([self.master], [], [], 0)[0]:
            pass  # drain what it wrote last
        return self.proc.returncode

    def attrs_now(self) -> list:
        """The terminal's settings now (compare with :attr:`attrs_before`)."""
        return termios.tcgetattr(self.slave)

    def close(self) -> None:
        """Kill the child if it is still running; close both ends."""
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(5)
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass
