"""``navfusion info`` and ``navfusion drive``: talk to a robot (or the mock) directly."""

from __future__ import annotations

import json
import math
from typing import Any

import click

from cli.common import exit_interrupted, handle_errors, stop_on_signals
from cli.params import finite
from p2dx.decode_stream import config_si_fields, state_si_fields
from p2dx.errors import CommandError
from p2dx.params import known_models
from p2dx.protocol.sip import packet_fields

_PORT_HELP = (
    "Robot port: /dev/ttyUSB0, COM3, socket://HOST:8101 (MobileSim or a serial-TCP bridge), "
    "rfc2217://HOST:PORT, or the built-in mock robot: `mock`, `mock:mobilesim`, "
    "`mock://?profile=mobilesim&world=corridor&seed=1&x=0&y=0&theta=0` (m, rad)."
)
_BAUDS = ["9600", "19200", "38400", "57600", "115200"]


def _port_options(f: Any) -> Any:
    f = click.option(
        "--force", is_flag=True,
        help="Overwrite an existing --capture file (never a link, a FIFO or a device).",
    )(f)
    f = click.option(
        "--capture",
        type=click.Path(dir_okay=False, writable=True),
        help="Write every byte in both directions to this raw wire capture file.",
    )(f)
    f = click.option(
        "--model",
        default=None,
        type=click.Choice(known_models(), case_sensitive=False),
        help="Conversion factors to use. Default: the subclass the robot reports "
        "(unknown subclasses fall back to p2dx with a warning).",
    )(f)
    f = click.option(
        "--baud",
        type=click.Choice(_BAUDS),
        default="9600",
        show_default=True,
        envvar="P2DX_BAUD",
        show_envvar=True,
        help="Starting line speed in bits/s (ignored for socket://).",
    )(f)
    f = click.option(
        "--port", required=True, envvar="P2DX_PORT", show_envvar=True, help=_PORT_HELP
    )(f)
    return f


def _check_capture(capture: str | None, force: bool) -> None:
    """Refuse a --capture path that would overwrite a file (docs/missions.md, "Files a run
    writes"): a usage error, before anything connects."""
    if capture is None:
        return
    from navfusion.outputs import Output, OutputRefused, check_output

    try:
        check_output(Output("capture", capture, "--capture"), force=force)
    except OutputRefused as exc:
        raise click.UsageError(str(exc)) from None


def _connect(port: str, baud: str, model: str | None, capture: str | None, **kw: Any) -> Any:
    from p2dx.robot import Robot

    return Robot.connect(port, int(baud), model=model, capture=capture, **kw)


@click.command()
@_port_options
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of text.")
@handle_errors
def info(
    port: str, baud: str, model: str | None, capture: str | None, force: bool, as_json: bool
) -> None:
    """Connect, print the robot's identity, its CONFIG packet and one SIP in SI units, close.

    The motors are never enabled. Units: m, m/s, deg, deg/s, V; CONFIG values are the
    robot's raw units (mm/s, deg/s, ms).

    Example: navfusion info --port /dev/ttyUSB0
    """
    _check_capture(capture, force)
    try:
        with stop_on_signals():
            out, ident, cfg = _info(port, baud, model, capture)
    except KeyboardInterrupt as exc:
        exit_interrupted(exc)
        return
    _print_info(out, ident, cfg, as_json)


def _info(port: str, baud: str, model: str | None, capture: str | None) -> tuple[Any, Any, Any]:
    with _connect(port, baud, model, capture) as robot:
        st = robot.wait_sip(2.0)
        # a second SIP fills in the sonar of a P2OS robot (it fires a few per cycle)
        try:
            st = robot.wait_sip(0.5)
        except TimeoutError:
            pass  # keep the first SIP
        ident = robot.identity
        cfg = robot.config
        truth = None
        if robot.simulator is not None:  # ask it where the robot really is (map frame)
            robot.request_sim_stat(1)
            for _ in range(3):
                st = robot.wait_sip(1.0)
                if robot.sim_truth is not None:
                    truth = robot.sim_truth.get("true_pose")
                    break
        out = {
            "port": robot.description,
            "baud": robot.baud,
            "identity": {
                "name": ident.name,
                "class": ident.robot_class,
                "subclass": ident.subclass,
            },
            "model": robot.params.name,
            "model_warning": robot.model_warning,
            "simulator": robot.simulator,
            "true_pose": truth,
            "config": packet_fields(cfg) if cfg is not None else None,
            "config_si": config_si_fields(cfg) if cfg is not None else None,
            "sip": state_si_fields(st),
            "stats": robot.stats().as_dict(),
        }
    return out, ident, cfg


def _print_info(out: dict[str, Any], ident: Any, cfg: Any, as_json: bool) -> None:
    if as_json:
        click.echo(json.dumps(out))
        return
    click.echo(
        f"robot:    {ident.name} ({ident.robot_class} / {ident.subclass}), "
        f"{out['model']} parameters"
    )
    if out.get("model_warning"):
        click.echo(f"warning:  {out['model_warning']}")
    click.echo(f"port:     {out['port']}" + (f" at {out['baud']} baud" if out["baud"] else ""))
    if cfg is None:
        click.echo("config:   (the robot sent no CONFIG packet)")
    else:
        keys = (
            "serial_number",
            "version",
            "trans_vel_top",
            "rot_vel_top",
            "trans_acc_top",
            "rot_acc_top",
            "sip_cycle",
            "watchdog",
            "host_baud",
            "autobaud",
        )
        shown = ", ".join(f"{k}={getattr(cfg, k)}" for k in keys if getattr(cfg, k) is not None)
        click.echo(f"config:   {shown}")
    s = out["sip"]
    click.echo(f"pose:     x={s['x']:.3f} m  y={s['y']:.3f} m  heading={s['theta_deg']:.1f} deg")
    tp = out.get("true_pose")
    if out.get("simulator"):
        where = (f": true pose x={tp[0]:.3f} m  y={tp[1]:.3f} m  heading="
                 f"{math.degrees(tp[2]):.0f} deg (map frame)" if tp else "")
        click.echo(f"simulator: {out['simulator']}{where}")
    click.echo(f"velocity: v={s['v']:.3f} m/s  omega={s['omega_deg']:.1f} deg/s")
    click.echo(
        f"battery:  {s['battery']:.1f} V   motors {'on' if s['motors_enabled'] else 'off'}"
        f" (SIP flag)   stall L/R {int(s['stall_left'])}/{int(s['stall_right'])}"
    )
    sonar = " ".join("-" if r is None else f"{r:.2f}" for r in s["sonar"])
    click.echo(f"sonar m:  {sonar}")


@click.command()
@_port_options
@click.option(
    "--speed",
    type=finite(),
    default=0.0,
    show_default=True,
    metavar="M_S",
    help="Forward speed in m/s (negative = backwards).",
)
@click.option(
    "--turn-rate",
    type=finite(),
    default=0.0,
    show_default=True,
    metavar="DEG_S",
    help="Turn rate in deg/s (positive = counter-clockwise / left).",
)
@click.option(
    "--for",
    "duration",
    type=finite(0.0, 86400.0),
    required=True,
    metavar="SECONDS",
    help="How long to drive, in seconds; then the robot stops.",
)
@click.option(
    "--deadman",
    type=finite(0.05, 60.0),
    default=0.5,
    show_default=True,
    metavar="SECONDS",
    help="Host dead-man: stop if this program stalls this long.",
)
@handle_errors
def drive(
    port: str,
    baud: str,
    model: str | None,
    capture: str | None,
    force: bool,
    speed: float,
    turn_rate: float,
    duration: float,
    deadman: float,
) -> None:
    """Enable the motors, drive at --speed and --turn-rate for --for seconds, then stop.

    The command is re-sent every SIP (100 ms). Ctrl-C stops the robot at once (VEL 0,
    RVEL 0, ENABLE 0, CLOSE) and exits 130; SIGTERM does the same and exits 143. Limits are
    checked before anything moves: a speed the robot model cannot do is refused, never
    clipped. A lost link ends the command (exit 5); the firmware watchdog stops the robot.

    Example: navfusion drive --port mock --speed 0.2 --turn-rate 10 --for 3
    """
    _check_capture(capture, force)
    omega = math.radians(turn_rate)
    try:
        with (
            stop_on_signals(),
            _connect(port, baud, model, capture, deadman_s=deadman, reconnect=False) as robot,
        ):
            try:
                robot.check_velocity(speed, omega)  # refuse before enabling anything
            except CommandError as exc:
                raise click.BadParameter(str(exc), param_hint="'--speed' / '--turn-rate'") from None
            robot.enable_motors()
            robot.set_velocity(speed, omega)
            click.echo(
                f"driving {speed:+.3f} m/s, {turn_rate:+.1f} deg/s for {duration:.2f} s "
                "(Ctrl-C stops)",
                err=True,
            )
            t_end = robot.wait_sip(2.0).t + duration
            st = None
            while True:
                st = robot.wait_sip(2.0)
                if st.t >= t_end:
                    break
                robot.set_velocity(speed, omega)
            robot.stop()
            click.echo(
                f"drove {duration:.2f} s: x={st.x:.3f} m y={st.y:.3f} m "
                f"heading={math.degrees(st.theta):.1f} deg; robot stopped"
            )
    except KeyboardInterrupt as exc:
        exit_interrupted(exc)
