"""The edges of a run: the log and capture files checked before connecting, the simulated
link's truth and header fields, the mock transport's options, and the stop-and-close that ends
every run. No control logic.

Units: m, rad (poses), s.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path
from typing import Any

from navfusion.mission import Mission
from navfusion.start_pose import simstat_truth
from navfusion.telemetry import TelemetryWriter

log = logging.getLogger("navfusion.runner")

TruthFn = Callable[[], dict[str, Any]]


class OutputError(Exception):
    """The log or capture file cannot be written; raised before anything is connected.

    Attributes:
        what: ``"log"`` or ``"capture"``.
        path: the file.
        reason: why (the OS error text).
    """

    def __init__(self, what: str, path: str, reason: str) -> None:
        super().__init__(f"cannot write the {what} file {path}: {reason}")
        self.what = what
        self.path = path
        self.reason = reason


def stop_and_close(robot: Any) -> None:
    """Stop the robot and close the link, whatever state it is in (never raises)."""
    for step in (robot.stop, robot.close):
        try:
            step()
        except KeyboardInterrupt:  # a second Ctrl-C: still close
            try:
                robot.close()
            except Exception:
                pass
            break
        except Exception as exc:  # link already down, robot closed...
            log.info("while stopping: %s", exc)


def open_writer(mission: Mission) -> TelemetryWriter:
    """The telemetry writer of a mission (in memory only if it has no log path).

    Raises:
        OutputError: the log file cannot be created.
    """
    try:
        return TelemetryWriter(Path(mission.log) if mission.log else None)
    except OSError as exc:
        raise OutputError("log", str(mission.log), exc.strerror or str(exc)) from None


def check_capture(path: str | None) -> None:
    """Fail before connecting if the capture file cannot be written (it is created by
    :meth:`p2dx.robot.Robot.connect`; a file this check creates is removed again).

    Raises:
        OutputError: the capture file cannot be created.
    """
    if not path:
        return
    p = Path(path)
    existed = p.exists()
    try:
        with open(p, "ab"):
            pass
    except OSError as exc:
        raise OutputError("capture", str(path), exc.strerror or str(exc)) from None
    if not existed:
        p.unlink(missing_ok=True)


def with_simstat(robot: Any, truth: TruthFn | None) -> TruthFn | None:
    """``truth`` with ``true_pose`` taken from the simulator's SIMSTAT packets when the robot is
    a simulator streaming them (the transport's truth, if any, still gives collisions; without
    streaming, on a slow serial line, the transport's true pose stays)."""
    if getattr(robot, "simulator", None) is None:
        return truth

    def combined() -> dict[str, Any]:
        out = dict(truth() or {}) if truth is not None else {}
        if getattr(robot, "sim_stat_streaming", False):  # then only the simulator's own word
            out.pop("true_pose", None)
            out.update(simstat_truth(robot) or {})
        return out

    return combined


def transport_options(mission: Mission) -> dict[str, Any]:
    """What a simulated transport needs from the mission: world (name or path), seed, start
    pose (x m, y m, theta rad, world frame) and the firmware's baud; real ports ignore them."""
    s = mission.start
    return {"world": mission.world, "seed": mission.seed, "start": (s.x, s.y, s.theta),
            "baud": mission.robot.baud}


def simulation_fields(robot: Any) -> tuple[TruthFn | None, dict[str, Any]]:
    """(truth function, log header fields) if the robot's link is a simulated one, else
    (None, {}). The truth is read from the link in use at each call (a reconnect may swap it)."""
    from p2dx.transport_base import SimulatedTransport

    link = robot.transport
    if not isinstance(link, SimulatedTransport):
        return None, {}
    info = link.simulation_info()

    checked: list[Any] = [link, True]  # the link last checked and whether it is simulated

    def truth() -> dict[str, Any]:
        now = robot.transport
        if now is not checked[0]:  # a runtime-checkable Protocol's isinstance costs ~10 us
            checked[:] = [now, isinstance(now, SimulatedTransport)]
        return now.ground_truth() if checked[1] else {}

    return truth, {
        "simulation": {k: info[k] for k in ("clock", "seed", "profile", "sonar_noise_m")},
        "world_geometry": info["world_geometry"],
    }
