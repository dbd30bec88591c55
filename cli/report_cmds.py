"""Commands that describe rather than move: ``laws`` (the covariance-law registry) and ``plot``
(a run log as a picture)."""

from __future__ import annotations

import math
import sys

import click

from cli.common import EXIT_USAGE, handle_errors
from cli.params import SIZE


@click.command()
@click.option("--json", "as_json", is_flag=True, help="Machine-readable output.")
def laws(as_json: bool) -> None:
    """List every covariance law: parameters, units, defaults, valid ranges, and which
    controllers may use it (from the fusion registry).

    \b
    Examples:
      navfusion laws
    """
    from navfusion.controllers import CONTROLLERS
    from navfusion.laws import LAWS, describe_laws

    def users(name: str) -> list[str]:
        return [
            f"{c.name}{' (default)' if c.default_law == name else ''}"
            for c in CONTROLLERS.values()
            if name in c.allowed_laws
        ]

    if as_json:
        import json

        out = {
            law.name: {
                "doc": law.doc,
                "controllers": users(law.name),
                "context": law.context,
                "data": list(law.data_keys),
                "params": [
                    {"name": p.name, "default": _jnum(p.default), "unit": p.unit,
                     "min": _jnum(p.min), "max": _jnum(p.max), "doc": p.doc}
                    for p in law.params
                ],
            }
            for law in LAWS.values()
        }
        click.echo(json.dumps(out, indent=2))
        return
    click.echo(describe_laws())
    click.echo("")
    click.echo("Controllers and the laws they may use:")
    for c in CONTROLLERS.values():
        allowed = ", ".join(
            f"{n}{' (default)' if n == c.default_law else ''}" for n in c.allowed_laws
        )
        click.echo(f"    {c.name:<10} {allowed}")
    click.echo("")
    click.echo("Use in a mission:  fusion.controllers.<name>.covariance: {law: NAME, PARAM: VALUE}")
    click.echo("or on the command line:  --law avoid=inverse_distance:activation=1.2")
    click.echo("")
    click.echo(_safety_text())


def _safety_text() -> str:
    """The safety filter's parameters (mission ``limits:``), for ``navfusion laws``."""
    from navfusion.config import LIMIT_FIELDS, LimitsSpec
    from navfusion.safety.guard import cycle_latency

    d = LimitsSpec()
    lines = [
        "Safety filter (last stage before the wire, every method; docs/safety.md):",
        "    admits (v, w) only if braking at the deceleration limits after the latency keeps",
        "    the footprint `safety_margin` clear of every remembered echo (plus its slack);",
        "    otherwise sends the admissible command nearest in Yv dv^2 + Yw dw^2.",
        "    latency = SIP + VEL/RVEL wire time at the baud + one firmware cycle (0.1 s)",
        f"              + `safety_latency` (e.g. {cycle_latency(9600, 6, d.safety_latency_s):.3f}"
        " s at 9600 baud, 6 readings)",
    ]
    for f in LIMIT_FIELDS:
        if f.key.startswith("safety"):
            v = f.from_attr(getattr(d, f.attr))
            v = str(v).lower() if isinstance(v, bool) else f"{v:g}"
            unit = f" {f.unit}" if f.unit else ""
            lines.append(f"    limits.{f.key:<22} {v}{unit}: {f.doc}")
    return "\n".join(lines)


def _jnum(v: float) -> float | str:
    return v if math.isfinite(v) else ("inf" if v > 0 else "-inf")


@click.command()
@click.argument("log_file", metavar="LOG", type=click.Path(exists=True, dir_okay=False))
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              help="PNG file to write.")
@click.option("--size", default="1000x1100", show_default=True, type=SIZE,
              help="Picture size WIDTHxHEIGHT in pixels.")
@click.option("--force", is_flag=True, help="Overwrite an existing file that is not a PNG.")
@handle_errors
def plot(log_file: str, output: str, size: tuple[int, int], force: bool) -> None:
    """Draw a run log: world, path (odometry and true pose), start, goals, sonar echoes; commanded
    v and omega over time, and how each command was formed: each controller's share of the
    information and the prior's (dif/kf), the winner (switching), the resolver weights
    (priority). Needs matplotlib: pip install '.[plot]'.

    \b
    Examples:
      navfusion plot run.jsonl -o run.png
    """
    from pathlib import Path

    from navfusion.outputs import Output, OutputRefused, check_output
    from navfusion.plot import PlotUnavailable, plot_log
    from navfusion.telemetry import TelemetryError

    try:  # `plot run.jsonl -o run.jsonl` must not replace the log by its picture
        check_output(Output("plot", output, "-o"), force=force,
                     protect=[(Path(log_file), "the log to draw")])
    except OutputRefused as exc:
        raise click.UsageError(str(exc)) from None
    try:
        plot_log(log_file, output, size_px=size)
    except PlotUnavailable as exc:
        click.echo(f"Error: {exc}", err=True)
        sys.exit(1)
    except TelemetryError as exc:
        click.echo(f"Error: {exc}", err=True)
        sys.exit(EXIT_USAGE)
    click.echo(f"plot: {output}")
