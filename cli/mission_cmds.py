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
from cli.params import GOAL, LAW, POSE, finite
from cli.progress import progress_line, terminal_width
from navfusion.fusers import FUSION_METHODS
from p2dx.params import known_models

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
    "--preset", type=click.Choice(["default", "seed", "flow", "flow_corridor"]),
    help="Use a fusion preset's controllers and covariance laws instead of the file's: "
    "`default` (tuned) or `seed` (the paper's laws: variance = distance, no prior). "
    "--law still applies on top.",
)
_model_opt = click.option(
    "--model", type=click.Choice(["auto", *known_models()], case_sensitive=False),
    help="Robot model (conversion factors, sonar poses): auto = the subclass the robot reports "
    "(ARIA's rule, the default), or force one. Overrides robot.model; a forced model the robot "
    "contradicts is warned about in the output and the log.",
)
_localise_opt = click.option(
    "--localise", type=click.Choice(["mcl", "odometry"]),
    help="The pose the controllers, the planner and the goal test use: mcl (Monte Carlo "
    "localisation on the mission's map, the default with a map) or odometry (the only choice "
    "without a map). Overrides localise: (docs/localisation.md).",
)
_pose_opt = click.option(
    "--pose", type=POSE, metavar="X,Y,THETA_DEG",
    help="Start pose in m, m, degrees (world frame): where the robot stands (sim: where the mock "
    "puts it) and the localiser's first guess. Replaces start: and the map's home.",
)
_print_opt = click.option(
    "--print-mission", is_flag=True,
    help="Print the merged mission as YAML and exit (nothing runs).",
)
_force_opt = click.option(
    "--force", is_flag=True,
    help="Overwrite an existing log, capture or plot file (never the mission file, a link, "
    "a FIFO or a device).",
)


def _refuse_empty(**given: str | None) -> None:
    """``--log ""`` and the like: a usage error that says so (before anything is loaded)."""
    for opt, value in given.items():
        if value is not None and not value.strip():
            extra = "; --no-log records nothing" if opt == "log" else ""
            fail(f"--{opt}: give a file name (the name is empty){extra}", EXIT_USAGE)


def _checked_outputs(m, mission: str, *, force: bool, log_opt: str | None,
                     capture_opt: str | None = None, plot: str | None = None,
                     default_log: bool = False):
    """The mission with its output files checked (docs/missions.md, "Files a run writes"), and
    with ``run``'s default log under ./runs/ when it has none; exit 2 naming the file if one
    is refused."""
    from dataclasses import replace

    from navfusion.outputs import Output, OutputRefused, check_outputs, default_log_path

    if default_log and not m.log:
        m = replace(m, log=default_log_path(m.name))
        log_src = "the default log"
    else:
        log_src = "--log" if log_opt else "log (in the mission file)"
    outs = []
    if m.log:
        outs.append(Output("log", str(m.log), log_src))
    if m.capture:
        outs.append(Output("capture", str(m.capture),
                           "--capture" if capture_opt else "capture (in the mission file)"))
    if plot:
        outs.append(Output("plot", plot, "--plot"))
    protect = [(Path(mission), "the mission file")] if Path(mission).is_file() else []
    try:
        check_outputs(outs, force=force, protect=protect)
    except OutputRefused as exc:
        fail(str(exc), EXIT_USAGE)
    return m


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


def _lower(model: str | None) -> str | None:
    return model.lower() if model is not None else None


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
        + "".join(f"; {k} {v}" for k, v in (("log", m.log), ("capture", m.capture)) if v)
        + _describe_can(m, sim)
        + (f"; localise {m.localise}" if getattr(m, "map", None) else "")
    )


def _describe_can(m, sim: bool) -> str:
    can = getattr(m, "can", None)
    if can is None:
        return ""
    bus = "simulated board, virtual bus" if sim else f"{can.interface}:{can.channel}"
    return f"; CAN board ({bus}) {len(can.sensors)} sensors [{can.law.name}]"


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

    \b
    Examples:
      navfusion validate missions/paper.yaml
      navfusion validate my_mission.yaml --first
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
        if self.tty:  # one line rewritten in place: it must never wrap (docs/missions.md)
            line = progress_line(p, terminal_width())
            pad = max(0, self._width - len(line))
            sys.stdout.write("\r" + line + " " * pad)
            sys.stdout.flush()
            self._width = len(line)
        elif p["t"] - self._last_t >= 1.0:
            click.echo(progress_line(p))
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


def _finish(result, quiet: bool, signals: Signals | None = None,
            capture: str | None = None) -> None:
    from navfusion.metrics import format_summary

    if result.summary is not None and not quiet:
        click.echo(format_summary(result.summary))
    if result.log_path:
        click.echo(f"log: {result.log_path}")
    if capture:
        click.echo(f"capture: {capture}")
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
              help="Telemetry log (JSON lines), flushed every cycle. Overrides the file's log. "
              "Default: runs/MISSION-YYYYmmdd-HHMMSS.jsonl.")
@click.option("--no-log", is_flag=True, help="Record no log (not even the default one).")
@click.option("--capture", type=click.Path(dir_okay=False),
              help="Raw wire capture of every byte both ways (for `navfusion decode`).")
@_force_opt
@click.option("--fusion", type=click.Choice(FUSION_METHODS),
              help="Fusion method (overrides the file).")
@_goal_opt
@_law_opt
@_preset_opt
@_model_opt
@_localise_opt
@_pose_opt
@_print_opt
@_no_safety_opt
@click.option("-q", "--quiet", "quiet_run", is_flag=True, help="No progress line, no summary.")
@handle_errors
def run(
    mission: str, port: str | None, log_path: str | None, no_log: bool, capture: str | None,
    force: bool, fusion: str | None, goals: list, laws: list, preset: str | None,
    model: str | None, localise: str | None, pose: Any,
    print_mission: bool, no_safety: bool, quiet_run: bool,
) -> None:
    """Run MISSION on a robot in real time until the goal, the timeout, an abort or Ctrl-C.

    The port is --port, else the file's robot.port, else the mock (P2DX_PORT is ignored); the
    log header (port_source) and --print-mission say which. The log and capture files are
    checked before connecting. The robot is always stopped and the connection closed at the
    end. Exit 0 when the (last) goal is reached; 5 on timeout / collision / stall / blind /
    link loss / e-stop; 3 if the robot cannot be reached; 130 on Ctrl-C (SIGINT), 143 on
    SIGTERM (the robot stopped first); 2 for an invalid mission or option or an unwritable
    --log / --capture path. The robot is first put at the mission's start pose: moved there on
    a simulator (SIM_SET_POSE; the log's true_pose then comes from its SIMSTAT), odometry reset
    (SETO) on a real robot; the robot model follows the subclass it reports unless --model.

    It logs by default to runs/MISSION-YYYYmmdd-HHMMSS.jsonl (--no-log: nothing) and never
    overwrites a file without --force; the summary says where the log and capture went.

    \b
    Examples:
      navfusion run paper --port /dev/ttyUSB0 --log run.jsonl
      navfusion run paper --port socket://127.0.0.1:8101 --goal 3,1   # MobileSim, AMRISim
      navfusion run my_mission.yaml --port mock --capture run.p2w
    """
    from dataclasses import replace

    from navfusion.mission_loader import mission_yaml

    _refuse_empty(log=log_path, capture=capture)
    if no_log and log_path:
        fail("give --log or --no-log, not both", EXIT_USAGE)
    port_source = _port_source(mission, port)
    m = _load(mission, no_safety, port=port, goals=goals, laws=laws, fusion_method=fusion,
              log=log_path, capture=capture, preset=preset, model=_lower(model),
              localise=localise, pose=pose)
    if print_mission:
        click.echo(f"# robot.port {m.robot.port}: from {port_source}")
        click.echo(mission_yaml(m), nl=False)
        return
    if no_log:
        m = replace(m, log=None)
    m = _checked_outputs(m, mission, force=force, log_opt=log_path, capture_opt=capture,
                         default_log=not no_log)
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
    _finish(result, quiet_run, signals, capture=m.capture)


@click.command()
@click.argument("mission", metavar="MISSION")
@click.option("--fusion", type=click.Choice(FUSION_METHODS),
              help="Fusion method (overrides the file).")
@click.option("--seed", type=click.IntRange(min=0),
              help="Seed of the simulated sonar noise (overrides the file's seed): the same seed "
              "gives the same run.")
@click.option("--log", "log_path", type=click.Path(dir_okay=False),
              help="Telemetry log (JSON lines).")
@click.option("--sonar-noise", type=finite(0.0, 1.0), default=0.01,
              show_default=True,
              help="Std of the simulated sonar range noise (m), seeded by --seed; 0 = ideal.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False),
              help="Also draw the run into this PNG (needs matplotlib: pip install '.[plot]'); "
              "works without --log too.")
@_force_opt
@_goal_opt
@_law_opt
@_preset_opt
@_model_opt
@_localise_opt
@_pose_opt
@click.option("--odometry-error", "odo_error", metavar="KEY=V[,KEY=V]",
              help="Odometry drift of the simulated robot (overrides the world's "
              "odometry_error): distance_scale, rotation_scale (relative), distance_sigma (m "
              "after 1 m), rotation_sigma (rad after 1 rad), e.g. distance_scale=0.03,"
              "rotation_scale=-0.04,distance_sigma=0.02,rotation_sigma=0.04.")
@_print_opt
@_no_safety_opt
@click.option("-q", "--quiet", "quiet_run", is_flag=True, help="No progress lines, no summary.")
@handle_errors
def sim(
    mission: str, fusion: str | None, seed: int | None, log_path: str | None,
    sonar_noise: float, plot_path: str | None, force: bool, goals: list, laws: list,
    preset: str | None, model: str | None, localise: str | None, pose: Any,
    odo_error: str | None, print_mission: bool, no_safety: bool, quiet_run: bool,
) -> None:
    """Simulate MISSION: the same loop, client and mock robot on a simulated clock, as fast as
    the machine allows. The log has the true pose, collisions and the summary (outcome, time,
    path length, min clearance, RMS angular acceleration, RMS jerk).

    Exit 0 when the goal is reached, 5 otherwise, 2 for an invalid mission or option or an
    output file that would be overwritten without --force.

    \b
    Examples:
      navfusion sim paper --log sim.jsonl --plot sim.png
      navfusion sim paper --fusion switching --seed 7
      navfusion sim corridor --goal 20,0 --law avoid=distance
    """
    from navfusion.mission_loader import mission_yaml

    _refuse_empty(log=log_path, plot=plot_path)
    mock_opts: dict[str, Any] = {"sonar_noise_m": sonar_noise}
    if odo_error is not None:
        from cli.mock_cmd import parse_odometry_error

        try:
            mock_opts["odometry_noise"] = parse_odometry_error(odo_error)
        except ValueError as exc:
            fail(f"--odometry-error: {exc}", EXIT_USAGE)
    m = _load(mission, no_safety, goals=goals, laws=laws, fusion_method=fusion, seed=seed,
              log=log_path, preset=preset, model=_lower(model), localise=localise, pose=pose)
    if print_mission:
        click.echo(mission_yaml(m), nl=False)
        return
    m = _checked_outputs(m, mission, force=force, log_opt=log_path, plot=plot_path)
    if plot_path and not m.log:
        import tempfile
        from dataclasses import replace

        with tempfile.TemporaryDirectory(prefix="navfusion-") as tmp:  # the plot reads a log
            _sim(replace(m, log=str(Path(tmp) / "sim.jsonl")), mock_opts, plot_path,
                 quiet_run, keep_log=False)
    _sim(m, mock_opts, plot_path, quiet_run)


def _sim(m, mock_opts: dict[str, Any], plot_path: str | None, quiet_run: bool,
         keep_log: bool = True) -> None:
    from dataclasses import replace

    from navfusion.sim import simulate

    prog = _Progress(quiet_run)
    prog.tty = False  # simulated time runs faster than a terminal line is worth redrawing
    _warn_if_unsafe(m)
    if not quiet_run:
        click.echo(f"sim: {_describe(m, sim=True)}")
    with stop_on_signals() as signals:
        result = simulate(m, progress=None, on_event=prog.event, mock_options=mock_opts)
    if plot_path and result.log_path:
        _plot_or_hint(result.log_path, plot_path)
    if not keep_log:
        result = replace(result, log_path=None)  # a temporary log, gone with its folder
    _finish(result, quiet_run, signals)  # exits; the temporary folder is removed on the way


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
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Seed of the simulated sonar noise: the same seed gives the same run.")
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default=".",
              show_default=True, help="Directory for demo.jsonl and demo.png.")
@click.option("--force", is_flag=True,
              help="Overwrite the demo.jsonl of an earlier demo (or any file of that name).")
@handle_errors
def demo(fusion: str, seed: int, out_dir: str, force: bool) -> None:
    """The seed paper's experiment on the mock: start (0, 0), goal (15 m, 5 m), a corridor and
    obstacles, in simulated time. Writes demo.jsonl and demo.png and prints the summary; an
    earlier demo.jsonl is kept unless --force (demo.png is redrawn: it holds no data).

    \b
    Examples:
      navfusion demo
      navfusion demo --fusion kf --seed 3 --out demo-kf
    """
    from navfusion.metrics import format_summary
    from navfusion.outputs import Output, OutputRefused, check_out_dir, check_outputs
    from navfusion.sim import simulate

    try:
        check_out_dir(out_dir)
        log_file = Path(out_dir) / "demo.jsonl"
        png = Path(out_dir) / "demo.png"
        check_outputs([Output("log", str(log_file), "demo's log"),
                       Output("plot", str(png), "demo's plot")], force=force)
    except OutputRefused as exc:
        fail(str(exc), EXIT_USAGE)
    m = _load("paper", fusion_method=fusion, seed=seed, log=str(log_file))
    click.echo(f"demo: {_describe(m, sim=True)}")
    result = simulate(m, progress=None, on_event=None)
    if result.summary is not None:
        click.echo(format_summary(result.summary))
    click.echo(f"log: {log_file}")
    _plot_or_hint(log_file, png)
    sys.exit(_exit_for(result))
