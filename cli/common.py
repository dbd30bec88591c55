"""Shared CLI plumbing: exit codes, one-line errors, logging set-up, option types."""

from __future__ import annotations

import contextlib
import functools
import logging
import signal
import sys
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

import click

from p2dx.errors import LinkLost, P2dxError, SyncError, TransportError

EXIT_OK = 0
EXIT_RUNTIME = 1
EXIT_USAGE = 2
"""Usage errors and invalid input files (missions, worlds, --goal/--law values)."""
EXIT_CONNECT = 3
"""The port could not be opened or the handshake failed."""
EXIT_ABORTED = 5
"""A mission ended without reaching its goal (timeout, collision, link loss, e-stop)."""
EXIT_INTERRUPTED = 130
"""Ctrl-C / SIGINT (128 + 2): the robot was stopped and closed first."""
EXIT_SIGTERM = 128 + signal.SIGTERM
"""SIGTERM (143): the robot was stopped and closed first."""

F = TypeVar("F", bound=Callable[..., Any])


HANGUP_SIGNALS: tuple[int, ...] = tuple(
    getattr(signal, n) for n in ("SIGHUP", "SIGQUIT") if hasattr(signal, n)
)
"""The terminal or SSH session closed (SIGHUP), Ctrl-\\ (SIGQUIT): handled like SIGTERM
(exit 129, 131), unless inherited as ignored (``nohup``: the user asked to outlive the
terminal)."""


class Terminated(KeyboardInterrupt):
    """Raised in the main thread by SIGTERM, SIGHUP or SIGQUIT, so it unwinds exactly like
    Ctrl-C; ``args[0]`` is the signal's name, :attr:`signum` its number."""

    def __init__(self, name: str = "SIGTERM", signum: int = int(signal.SIGTERM)) -> None:
        super().__init__(name)
        self.signum = signum

    @property
    def exit_code(self) -> int:
        """128 + the signal number (143 SIGTERM, 129 SIGHUP, 131 SIGQUIT)."""
        return 128 + int(self.signum)


class Signals:
    """What :func:`stop_on_signals` saw: ``signum`` of the first signal, or None."""

    def __init__(self) -> None:
        self.signum: int | None = None

    @property
    def exit_code(self) -> int:
        """130 after SIGINT (or nothing), else 128 + the signal (143 SIGTERM, 129 SIGHUP, 131
        SIGQUIT)."""
        if self.signum is None or self.signum == signal.SIGINT:
            return EXIT_INTERRUPTED
        return 128 + int(self.signum)


@contextlib.contextmanager
def stop_on_signals() -> Iterator[Signals]:
    """SIGINT, SIGTERM, SIGHUP and SIGQUIT all unwind the command, so the code holding the
    robot stops and closes it (a ``with Robot`` block, or the mission runner's ``finally``).

    The first signal raises in the main thread: ``KeyboardInterrupt("SIGINT")`` or
    :class:`Terminated` ``("SIGTERM")`` (``"SIGHUP"``, ``"SIGQUIT"``). Later ones are ignored
    while stopping, so a second Ctrl-C cannot cut the stop-and-close short (it is bounded: the
    port's write timeout and a 2 s reader join). SIGINT is installed even if inherited as
    ignored (a background job): a robot program must stop on it; SIGHUP inherited as ignored
    (``nohup``) is left alone. The old handlers are restored on exit. Yields a
    :class:`Signals` naming the signal that fired (for the exit code).
    """
    seen = Signals()

    def handler(signum: int, frame: Any) -> None:
        if seen.signum is not None:
            return
        seen.signum = signum
        if signum == signal.SIGINT:
            raise KeyboardInterrupt("SIGINT")
        raise Terminated(signal.Signals(signum).name, signum)

    old: dict[int, Any] = {}
    try:
        for sig in (signal.SIGINT, signal.SIGTERM, *HANGUP_SIGNALS):
            if sig in HANGUP_SIGNALS and signal.getsignal(sig) is signal.SIG_IGN:
                continue  # nohup: the user asked the command to outlive the terminal
            old[sig] = signal.signal(sig, handler)
    except ValueError:  # not in the main thread (an embedding application): leave them
        pass
    try:
        yield seen
    finally:
        for sig, h in old.items():
            with contextlib.suppress(ValueError, TypeError):
                signal.signal(sig, h)


def exit_interrupted(exc: BaseException | None = None, signals: Signals | None = None) -> None:
    """Report an interrupt and exit 143 for SIGTERM (129 SIGHUP, 131 SIGQUIT), 130 for SIGINT /
    Ctrl-C (the robot has already been stopped and closed by the code that unwound)."""
    click.echo("interrupted: robot stopped", err=True)
    if isinstance(exc, Terminated):
        sys.exit(exc.exit_code)
    sys.exit(signals.exit_code if signals is not None else EXIT_INTERRUPTED)


def fail(message: str, code: int = EXIT_RUNTIME) -> None:
    """Print ``Error: message`` on stderr and exit with ``code``."""
    click.echo(f"Error: {message}", err=True)
    sys.exit(code)


def handle_errors(f: F) -> F:
    """Turn driver errors into one clear line and an exit code (traceback only with --debug)."""

    @functools.wraps(f)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        ctx = click.get_current_context()
        debug = bool(ctx.find_root().params.get("debug"))
        try:
            return f(*args, **kwargs)
        except (click.exceptions.Exit, click.ClickException, click.Abort):
            raise
        except KeyboardInterrupt as exc:
            exit_interrupted(exc)
        except (SyncError, TransportError) as exc:
            if debug:
                raise
            fail(str(exc), EXIT_CONNECT)
        except LinkLost as exc:
            if debug:
                raise
            fail(str(exc), EXIT_ABORTED)
        except (P2dxError, OSError, ValueError) as exc:
            if debug:
                raise
            fail(str(exc), EXIT_RUNTIME)

    return wrapper  # type: ignore[return-value]


def setup_logging(verbose: int, quiet: bool) -> None:
    """Log to stderr: warnings by default, -v info, -vv debug (wire dumps need -vvv)."""
    level = (
        logging.ERROR if quiet else (logging.WARNING, logging.INFO, logging.DEBUG)[min(verbose, 2)]
    )
    logging.basicConfig(
        level=level, format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr
    )
    logging.getLogger("p2dx.wire").setLevel(logging.DEBUG if verbose >= 3 else logging.WARNING)
