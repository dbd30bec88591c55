"""Shared CLI plumbing: exit codes, one-line errors, logging set-up, option types."""

from __future__ import annotations

import functools
import logging
import sys
from collections.abc import Callable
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

F = TypeVar("F", bound=Callable[..., Any])


class UsageError(click.UsageError):
    """Bad input named by the user (exit 2, one line)."""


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
        except KeyboardInterrupt:
            click.echo("interrupted: robot stopped", err=True)
            sys.exit(EXIT_INTERRUPTED)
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
