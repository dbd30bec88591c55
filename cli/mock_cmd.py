"""`navfusion mock`: serve the firmware mock on a pseudo-terminal or a TCP port."""

from __future__ import annotations

import signal
import sys
import threading

import click


@click.command("mock")
@click.option("--pty", "use_pty", is_flag=True, help="Serve on a new pseudo-terminal.")
@click.option("--tcp", "tcp", metavar="HOST:PORT", help="Serve on TCP (e.g. 127.0.0.1:8101).")
@click.option("--world", "world", default="paper", show_default=True,
              help="Built-in world (empty, paper, corridor, obstacles) or a world YAML file (m).")
@click.option("--profile", type=click.Choice(["p2os", "mobilesim"]), default="p2os",
              show_default=True, help="Firmware to emulate.")
@click.option("--seed", type=int, default=None, help="Seed for odometry/sonar noise.")
@click.option("--link", "link", default=None, metavar="PATH",
              help="With --pty: also create this stable symlink to the tty.")
def mock(use_pty: bool, tcp: str | None, world: str, profile: str, seed: int | None,
         link: str | None) -> None:
    """Run the mock Pioneer 2 DX. First line: where to connect; then one line per event."""
    from firmware_mock import MockRobot, load_world, serve_pty, serve_tcp
    from p2dx.yamlsource import YamlSourceError

    if use_pty == bool(tcp):
        raise click.UsageError("give exactly one of --pty or --tcp HOST:PORT")
    try:
        w = load_world(world)
    except YamlSourceError as exc:
        raise click.ClickException(str(exc)) from None
    stop = threading.Event()

    def on_event(kind: str, detail: str) -> None:
        click.echo(detail if kind == "listening" else f"{kind} {detail}".rstrip())
        sys.stdout.flush()

    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        if use_pty:
            serve_pty(MockRobot(w, profile, seed=seed), link, stop, on_event)
        else:
            host, _, port = tcp.rpartition(":")
            if not host or not port.isdigit():
                raise click.UsageError(f"--tcp wants HOST:PORT, got {tcp!r}")
            robot = MockRobot(w, profile, seed=seed, paced=profile == "p2os")
            try:
                serve_tcp(robot, host, int(port), stop, on_event)
            except OSError as exc:
                raise click.ClickException(f"cannot listen on {tcp}: {exc}") from None
    except KeyboardInterrupt:
        stop.set()
