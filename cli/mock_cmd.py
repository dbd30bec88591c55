"""`navfusion mock`: serve the firmware mock on a pseudo-terminal or a TCP port."""

from __future__ import annotations

import ipaddress
import math
import signal
import socket
import sys
import threading

import click

from cli.common import EXIT_USAGE, fail

DEFAULT_HOST = "127.0.0.1"


def parse_tcp(spec: str) -> tuple[str, int]:
    """``HOST:PORT``, ``:PORT`` or ``PORT`` -> (host, port); no host means 127.0.0.1.

    Raises ValueError with a one-line reason for anything else (port outside 0-65535).
    """
    host, sep, port = spec.strip().rpartition(":")
    if not sep:
        host, port = "", spec.strip()
    if not port.isdigit() or not 0 <= int(port) <= 65535:
        raise ValueError(f"--tcp wants [HOST:]PORT with PORT 0-65535, got {spec!r}")
    return host or DEFAULT_HOST, int(port)


def is_loopback(host: str) -> bool:
    """True if every IPv4 address ``host`` resolves to is a loopback address.

    Raises ValueError if ``host`` does not resolve to an IPv4 address.
    """
    try:
        infos = socket.getaddrinfo(host, None, socket.AF_INET, socket.SOCK_STREAM)
    except (socket.gaierror, UnicodeError) as exc:
        raise ValueError(f"--tcp: cannot resolve host {host!r} to an IPv4 address: {exc}") from None
    return all(ipaddress.ip_address(info[4][0]).is_loopback for info in infos)


def pose_text(pose) -> str:
    """``x 0.50 m, y -0.30 m, heading 29.0 deg (world frame)`` for a pose in m and rad."""
    return (f"x {pose.x:.2f} m, y {pose.y:.2f} m, heading {math.degrees(pose.theta):.1f} deg "
            "(world frame)")


def parse_odometry_error(spec: str):
    """``distance_scale=0.02,rotation_sigma=0.05`` -> an OdometryNoise (ValueError if bad)."""
    from firmware_mock.physics import odometry_error

    values: dict[str, float] = {}
    for part in filter(None, (p.strip() for p in spec.split(","))):
        key, sep, val = part.partition("=")
        if not sep:
            raise ValueError(f"want KEY=VALUE, got {part!r}")
        try:
            values[key.strip()] = float(val)
        except ValueError:
            raise ValueError(f"{key.strip()}: not a number: {val!r}") from None
    return odometry_error(values)


@click.command("mock")
@click.option("--pty", "use_pty", is_flag=True, help="Serve on a new pseudo-terminal.")
@click.option("--tcp", "tcp", metavar="[HOST:]PORT",
              help="Serve on TCP: 8101, :8101 (both 127.0.0.1) or HOST:8101.")
@click.option("--allow-remote", is_flag=True,
              help="Allow --tcp on a non-loopback address (the robot is then reachable from "
                   "the network, without authentication).")
@click.option("--world", "world", default="paper", show_default=True,
              help="Built-in world (empty, paper, corridor, obstacles) or a world YAML file (m).")
@click.option("--map", "map_file", default=None, metavar="FILE.map",
              help="An ARIA map (or the built-in office) instead of --world: walls from its "
                   "lines, obstacles from its points and boxes, the robot at its RobotHome "
                   "(else Dock, else the origin).")
@click.option("--profile", type=click.Choice(["p2os", "mobilesim"]), default="p2os",
              show_default=True, help="Firmware to emulate.")
@click.option("--seed", type=int, default=None, help="Seed for odometry/sonar noise.")
@click.option("--link", "link", default=None, metavar="PATH",
              help="With --pty: also create this stable symlink to the tty.")
@click.option("--odometry-error", "odo_error", default=None, metavar="KEY=V[,KEY=V]",
              help="Odometry drift (overrides the world's odometry_error): distance_scale, "
                   "rotation_scale (relative), distance_sigma (m after 1 m), rotation_sigma "
                   "(rad after 1 rad), e.g. distance_scale=0.02,rotation_sigma=0.05.")
def mock(use_pty: bool, tcp: str | None, allow_remote: bool, world: str,
         map_file: str | None, profile: str, seed: int | None, link: str | None,
         odo_error: str | None) -> None:
    """Run the mock Pioneer 2 DX. First line: where to connect; then one line per event.

    TCP listens on 127.0.0.1 unless a HOST is given; a non-loopback HOST needs
    --allow-remote. Bad input (world, --tcp) exits 2 with one line.

    \b
    Examples:
      navfusion mock --pty
      navfusion mock --tcp 8101 --profile mobilesim   # as MobileSim (p3dx)
      navfusion mock --pty --world corridor --link /tmp/robot
    """
    from firmware_mock import MockRobot, load_world, serve_pty, serve_tcp
    from p2dx.yamlsource import YamlSourceError

    if use_pty == (tcp is not None):
        raise click.UsageError("give exactly one of --pty or --tcp [HOST:]PORT")
    host, port = DEFAULT_HOST, 0
    if tcp is not None:
        try:
            host, port = parse_tcp(tcp)
            remote = not is_loopback(host)
        except ValueError as exc:
            fail(str(exc), EXIT_USAGE)
        if remote and not allow_remote:
            fail(f"--tcp {tcp}: {host} is not a loopback address; the robot would be "
                 f"reachable from the network (add --allow-remote to mean it)", EXIT_USAGE)
        if remote:
            click.echo(f"warning: the mock robot on {host}:{port} is reachable from the "
                       f"network, without authentication", err=True)
    opt = "--map" if map_file is not None else "--world"
    try:
        if map_file is not None:
            from firmware_mock.aria_map import load_map, map_world

            w = map_world(load_map(map_file))
        else:
            w = load_world(world)
    except YamlSourceError as exc:
        fail(f"{opt}: {exc}", EXIT_USAGE)
    except OSError as exc:
        fail(f"{opt}: {map_file or world}: {exc.strerror or exc}", EXIT_USAGE)
    noise = None
    if odo_error is not None:
        try:
            noise = parse_odometry_error(odo_error)
        except ValueError as exc:
            fail(f"--odometry-error: {exc}", EXIT_USAGE)
    stop = threading.Event()
    robot = MockRobot(w, profile, seed=seed, paced=use_pty or profile == "p2os",
                      odometry_noise=noise)

    def on_event(kind: str, detail: str) -> None:
        line = detail if kind == "listening" else f"{kind} {detail}".rstrip()
        if kind in ("connect", "open"):  # where the robot really is: a run starts from here
            line += f"; robot at {pose_text(robot.true_pose)}"
        click.echo(line)
        sys.stdout.flush()

    old_term = signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        if use_pty:
            serve_pty(robot, link, stop, on_event)
        else:
            try:
                serve_tcp(robot, host, port, stop, on_event)
            except OSError as exc:
                raise click.ClickException(f"cannot listen on {host}:{port}: {exc}") from None
    except KeyboardInterrupt:
        stop.set()
    finally:
        signal.signal(signal.SIGTERM, old_term)
