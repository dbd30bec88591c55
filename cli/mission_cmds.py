"""Mission commands: ``validate``, ``run``, ``sim``, ``demo`` (``laws`` and ``plot`` are in
:mod:`cli.report_cmds`).

Only option parsing and printing live here; the work is in :mod:`navfusion.mission_loader`,
:mod:`navfusion.runner`, :mod:`navfusion.sim`, :mod:`navfusion.metrics` and :mod:`navfusion.plot`.
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path
from typing import Any

import click

from cli.common import (
    EXIT_ABORTED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_USAGE,
    Signals,
    fail,
    handle_errors,
    stop_on_signals,
)
from cli.params import GOAL, LAW
from navfusion.fusers import FUSION_METHODS

MISSION_HELP = ("a mission file (YAML), or a built-in mission name: paper, corridor, obstacles, "
                "office")


_goal_opt = click.option(
    "--goal", "goals", multiple=True, type=GOAL, metavar="X,Y[,TOL]|NAME[,TOL]",
    help="Goal position in metres (world frame), or a place name of the mission's map "
    "(room1), optional tolerance in m; repeat for waypoints. Replaces the file's "
    "goal/waypoints.",
)
_law_opt = click.option(
    "--law", "laws", multiple=True, type=LAW,
    metavar="CONTROLLER=LAW[:P=V,...]",
    help="Covariance law of a controller, e.g. avoid=distance or goal=constant:sigma_v=0.1 "
    "(SI units; see `navfusion laws`). Repeatable.",
)
_preset_opt = click.option(
    "--preset", type=click.Choice(["default", "seed"]),
    help="Use a fusion preset's controllers and covariance laws instead of the file's: "
    "`default` (tuned) or `seed` (the paper's laws: variance = distance, no prior). "
    "--law still applies on top.",
)
_print_opt = click.option(
    "--print-mission", is_flag=True,
    help="Print the merged mission as YAML and exit (nothing runs).",
)


def _load(mission: str, no_safety: bool = False, **overrides: Any):
    """Load and validate, or print every problem and exit 2. ``no_safety``: switch the safety
    filter off (``--no-safety``, recorded as an override)."""
    from navfusion.mission_loader import MissionError, load_mission

    try:
        m = load_mission(mission, **overrides)
    except MissionError as exc:
        for line in exc.errors:
            click.echo(line, err=True)
        n = len(exc.errors)
        click.echo(f"Error: mission invalid ({n} problem{'s' if n != 1 else ''})", err=True)
        sys.exit(EXIT_USAGE)
    if no_safety:
        m = _safety_off(m)
    return m


def _safety_off(m):
    """The mission with ``limits.safety`` false (``--no-safety``)."""
    from dataclasses import replace

    hard = replace(m.fusion.limits, safety=False)
    data = dict(m.data)
    data["limits"] = {**(data.get("limits") or {}), "safety": False}
    return replace(m, fusion=replace(m.fusion, limits=hard), limits=replace(m.limits, hard=hard),
                   data=data, overrides=(*m.overrides, "--no-safety"))


def _warn_if_unsafe(m) -> None:
    if not m.fusion.limits.safety:
        from navfusion.runner import SAFETY_OFF_WARNING

        click.echo(SAFETY_OFF_WARNING, err=True)


_no_safety_opt = click.option(
    "--no-safety", is_flag=True,
    help="Switch the safety filter off (docs/safety.md): no collision guarantee; warns.")


def _describe(m, sim: bool = False) -> str:
    wps = ", ".join(f"({w.x:g}, {w.y:g}) ±{w.tolerance_m:g} m" for w in m.waypoints)
    ctrls = ", ".join(
        f"{c.name}:{c.law.name}" for c in m.fusion.controllers if c.enabled
    )
    wname = Path(m.world).name if m.world and "/" in m.world else m.world
    world = f", world {wname}" if m.world and (sim or m.robot.is_mock) else ""
    port = "mock (simulated clock)" if sim else m.robot.port
    return (
        f"mission {m.name!r}: port {port} @ {m.robot.baud} baud ({m.robot.model}){world}; "
        f"start ({m.start.x:g}, {m.start.y:g}, {m.start.heading_deg:g} deg); "
        f"{'goal' if len(m.waypoints) == 1 else 'waypoints'} {wps}; "
        f"fusion {m.fusion.method} [{ctrls}]; max {m.limits.max_speed_m_s:g} m/s, "
        f"{m.limits.max_turn_rate_deg_s:g} deg/s, timeout {m.limits.timeout_s:g} s"
    )


# --------------------------------------------------------------------------- validate


@click.command()
@click.argument("mission", metavar="MISSION")
@click.option("--first", is_flag=True, help="Report only the first problem.")
@handle_errors
def validate(mission: str, first: bool) -> None:
    """Check MISSION (schema, ranges, names, world file) without touching a robot.

    MISSION is a YAML file or a built-in mission name (paper, corridor, obstacles, office). Every
    problem is printed as `file:line: message`; exit 2 if there is any, 0 with a one-line
    summary if the mission is valid.
    """
    from navfusion.mission_loader import MissionError, load_mission

    try:
        m = load_mission(mission)
    except MissionError as exc:
        errs = exc.errors[:1] if first else exc.errors
        for line in errs:
            click.echo(line, err=True)
        n = len(exc.errors)
        click.echo(f"Error: mission invalid ({n} problem{'s' if n != 1 else ''})", err=True)
        sys.exit(EXIT_USAGE)
    click.echo(f"{mission}: OK - {_describe(m)}")


# --------------------------------------------------------------------------- run / sim


class _Progress:
    """A progress line: rewritten in place on a terminal, plain lines every second otherwise."""

    def __init__(self, quiet: bool = False) -> None:
        self.tty = sys.stdout.isatty()
        self.quiet = quiet
        self._last_t = -math.inf
        self._width = 0

    def __call__(self, p: dict[str, Any]) -> None:
        if self.quiet:
            return
        shares = ", ".join(f"{n} {s * 100:.0f}%" for n, s in p["shares"].items() if s >= 0.05)
        line = (
            f"t {p['t']:6.1f} s  goal {p['waypoint'] + 1}/{p['waypoints']}  "
            f"dist {p['distance_m']:6.2f} m  v {p['v']:+.2f} m/s  w {p['omega']:+.2f} rad/s  "
            f"info(w): {shares or 'none'}"
        )
        if self.tty:
            pad = max(0, self._width - len(line))
            sys.stdout.write("\r" + line + " " * pad)
            sys.stdout.flush()
            self._width = len(line)
        elif p["t"] - self._last_t >= 1.0:
            click.echo(line)
            self._last_t = p["t"]

    def event(self, kind: str, t: float, detail: str) -> None:
        if self.quiet and kind not in ("aborted",):
            return
        self.finish()
        click.echo(f"t {t:6.1f} s  {kind}: {detail}" if detail else f"t {t:6.1f} s  {kind}")

    def finish(self) -> None:
        if self.tty and self._width:
            sys.stdout.write("\n")
            sys.stdout.flush()
            self._width = 0


def _exit_for(result, signals: Signals | None = None) -> int:
    """0 at the goal; 130 (143 after SIGTERM) when interrupted; 5 for every other outcome."""
    if result.outcome == "goal_reached":
        return EXIT_OK
    if result.outcome == "interrupted":
        return signals.exit_code if signals is not None else EXIT_INTERRUPTED
    return EXIT_ABORTED


def _finish(result, quiet: bool, signals: Signals | None = None) -> None:
    from navfusion.metrics import format_summary

    if result.summary is not None and not quiet:
        click.echo(format_summary(result.summary))
    if result.log_path:
        click.echo(f"log: {result.log_path}")
    code = _exit_for(result, signals)
    if code != EXIT_OK:
        click.echo(f"Error: mission not completed: {result.outcome}"
                   + (f" ({result.reason})" if result.reason and result.reason != result.outcome
                      else ""), err=True)
    sys.exit(code)


def _file_port(mission: str) -> str | None:
    """The ``robot.port`` written in the mission file (or built-in mission), or None if it has
    none (or cannot be read: loading it again reports that)."""
    from navfusion.mission_loader import BUILTIN_MISSIONS, builtin_mission_doc
    from p2dx.yamlsource import load_yaml

    try:
        if mission in BUILTIN_MISSIONS and not Path(mission).exists():
            data = builtin_mission_doc(mission).data
        else:
            data = load_yaml(mission).data
    except Exception:
        return None
    robot = data.get("robot") if isinstance(data, dict) else None
    port = robot.get("port") if isinstance(robot, dict) else None
    return port if isinstance(port, str) else None


def _port_source(mission: str, port: str | None) -> str:
    """Where the port of `run` comes from: --port, else the file's robot.port, else the
    default (mock). P2DX_PORT is never used by `run`: a mission file that says `port: mock`
    must not drive the robot an environment variable points at."""
    if port is not None:
        return "--port"
    src = "robot.port in the mission file" if _file_port(mission) is not None else (
        "default (the mission file has no robot.port)")
    env = os.environ.get("P2DX_PORT")
    if env:
        click.echo(f"note: P2DX_PORT={env} is not used by `run` (port from {src}; "
                   "give --port to choose another)", err=True)
    return src


@click.command()
@click.argument("mission", metavar="MISSION")
@click.option("--port", help="Robot port: /dev/ttyUSB0, COM3, socket://HOST:PORT, rfc2217://..., "
              "a pty from `navfusion mock --pty`, or `mock` (in-process mock, real time). "
              "Overrides robot.port. (P2DX_PORT is not used here: the file's port counts.)")
@click.option("--log", "log_path", type=click.Path(dir_okay=False),
              help="Telemetry log (JSON lines), flushed every cycle. Overrides the file's log.")
@click.option("--capture", type=click.Path(dir_okay=False),
              help="Raw wire capture of every byte both ways (for `navfusion decode`).")
@click.option("--fusion", type=click.Choice(FUSION_METHODS),
              help="Fusion method (overrides the file).")
@_goal_opt
@_law_opt
@_preset_opt
@_print_opt
@_no_safety_opt
@click.option("-q", "--quiet", "quiet_run", is_flag=True, help="No progress line, no summary.")
@handle_errors
def run(
    mission: str, port: str | None, log_path: str | None, capture: str | None,
    fusion: str | None, goals: list, laws: list, preset: str | None, print_mission: bool,
    no_safety: bool, quiet_run: bool,
) -> None:
    """Run MISSION on a robot in real time until the goal, the timeout, an abort or Ctrl-C.

    The port is --port, else the file's robot.port, else the mock (P2DX_PORT is ignored); the
    log header (port_source) and --print-mission say which. The log and capture files are
    checked before connecting. The robot is always stopped and the connection closed at the
    end. Exit 0 when the (last) goal is reached; 5 on timeout / collision / stall / blind /
    link loss / e-stop; 3 if the robot cannot be reached; 130 on Ctrl-C (SIGINT), 143 on
    SIGTERM (the robot stopped first); 2 for an invalid mission or option or an unwritable
    --log / --capture path.
    """
    from navfusion.mission_loader import mission_yaml

    port_source = _port_source(mission, port)
    m = _load(mission, no_safety, port=port, goals=goals, laws=laws, fusion_method=fusion,
              log=log_path, capture=capture, preset=preset)
    if print_mission:
        click.echo(f"# robot.port {m.robot.port}: from {port_source}")
        click.echo(mission_yaml(m), nl=False)
        return
    from navfusion.runner import OutputError, run_mission

    prog = _Progress(quiet_run)
    _warn_if_unsafe(m)
    if not quiet_run:
        click.echo(f"run: {_describe(m)} (port from {port_source})")
    with stop_on_signals() as signals:
        try:
            result = run_mission(m, progress=prog, on_event=prog.event,
                                 header_extra={"port_source": port_source})
        except OutputError as exc:
            given = log_path if exc.what == "log" else capture
            opt = f"--{exc.what}" if given else f"{exc.what} (in the mission file)"
            fail(f"{opt} {exc.path}: cannot write: {exc.reason}", EXIT_USAGE)
        finally:
            prog.finish()
    _finish(result, quiet_run, signals)


@click.command()
@click.argument("mission", metavar="MISSION")
@click.option("--fusion", type=click.Choice(FUSION_METHODS),
              help="Fusion method (overrides the file).")
@click.option("--seed", type=click.IntRange(min=0), help="Random seed of the simulator.")
@click.option("--log", "log_path", type=click.Path(dir_okay=False),
              help="Telemetry log (JSON lines).")
@click.option("--sonar-noise", type=click.FloatRange(0.0, 1.0), default=0.01,
              show_default=True,
              help="Std of the simulated sonar range noise (m), seeded by --seed; 0 = ideal.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False),
              help="Also draw the run into this PNG (needs matplotlib: pip install '.[plot]').")
@_goal_opt
@_law_opt
@_preset_opt
@_print_opt
@_no_safety_opt
@click.option("-q", "--quiet", "quiet_run", is_flag=True, help="No progress lines, no summary.")
@handle_errors
def sim(
    mission: str, fusion: str | None, seed: int | None, log_path: str | None,
    sonar_noise: float, plot_path: str | None, goals: list, laws: list, preset: str | None,
    print_mission: bool, no_safety: bool, quiet_run: bool,
) -> None:
    """Simulate MISSION: the same loop, client and mock robot on a simulated clock, as fast as
    the machine allows. The log has the true pose, collisions and the summary (outcome, time,
    path length, min clearance, RMS angular acceleration, RMS jerk).

    Exit 0 when the goal is reached, 5 otherwise, 2 for an invalid mission or option.
    """
    from navfusion.mission_loader import mission_yaml

    m = _load(mission, no_safety, goals=goals, laws=laws, fusion_method=fusion, seed=seed,
              log=log_path, preset=preset)
    if print_mission:
        click.echo(mission_yaml(m), nl=False)
        return
    from navfusion.sim import simulate

    prog = _Progress(quiet_run)
    prog.tty = False  # simulated time runs faster than a terminal line is worth redrawing
    _warn_if_unsafe(m)
    if not quiet_run:
        click.echo(f"sim: {_describe(m, sim=True)}")
    with stop_on_signals() as signals:
        result = simulate(m, progress=None, on_event=prog.event,
                          mock_options={"sonar_noise_m": sonar_noise})
    if plot_path and result.log_path:
        _plot_or_hint(result.log_path, plot_path)
    _finish(result, quiet_run, signals)


def _plot_or_hint(log_file: str | Path, png: str | Path) -> bool:
    from navfusion.plot import PlotUnavailable, plot_log

    try:
        plot_log(log_file, png)
    except PlotUnavailable as exc:
        click.echo(f"note: no plot: {exc}", err=True)
        return False
    click.echo(f"plot: {png}")
    return True


# --------------------------------------------------------------------------- demo / plot


@click.command()
@click.option("--fusion", type=click.Choice(FUSION_METHODS), default="dif", show_default=True,
              help="Fusion method.")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default=".",
              show_default=True, help="Directory for demo.jsonl and demo.png.")
@handle_errors
def demo(fusion: str, seed: int, out_dir: str) -> None:
    """The seed paper's experiment on the mock: start (0, 0), goal (15 m, 5 m), a corridor and
    obstacles, in simulated time. Writes demo.jsonl and demo.png and prints the summary."""
    from navfusion.metrics import format_summary
    from navfusion.sim import simulate

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    log_file = out / "demo.jsonl"
    png = out / "demo.png"
    m = _load("paper", fusion_method=fusion, seed=seed, log=str(log_file))
    click.echo(f"demo: {_describe(m, sim=True)}")
    result = simulate(m, progress=None, on_event=None)
    if result.summary is not None:
        click.echo(format_summary(result.summary))
    click.echo(f"log: {log_file}")
    _plot_or_hint(log_file, png)
    sys.exit(_exit_for(result))
