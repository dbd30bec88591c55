"""The fast simulator: the same loop, the same client and the mock robot on one simulated clock.

``simulate(mission)`` builds a :class:`firmware_mock.MockRobot` in the mission's world at its
start pose, links it to the unmodified :class:`p2dx.robot.Robot` client through
:class:`firmware_mock.SimLink` on a :class:`p2dx.clock.SimClock` (so the very bytes a real robot
would exchange flow, at the mission's baud, paced by the emulated UART), and runs
:func:`navfusion.runner.run_loop`. Time moves only when the client waits for bytes, so a run is
as fast as the machine allows. The log adds the true pose to each cycle, the world geometry to
the header, and collision events.

``navfusion run`` with ``port: mock`` needs nothing here: the runner opens the port like any
other, through the ``mock://`` transport firmware_mock registers with p2dx.

This is the only navfusion module that imports :mod:`firmware_mock` (docs/design.md, layers).
"""

from __future__ import annotations

import uuid
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

from firmware_mock.transport import SCHEME, mock_robot
from firmware_mock.world import BUILTIN_WORLDS, load_world, world_geometry
from navfusion.kernels import use_compiled
from navfusion.mission import Mission
from navfusion.runner import (
    EventFn,
    ProgressFn,
    RunResult,
    open_writer,
    run_loop,
    simulation_fields,
    transport_options,
)

SIM_SONAR_NOISE_M = 0.01
"""Default sonar range noise of the simulator (std, m), seeded by the mission's seed. Odometry
noise stays off by default: pass ``mock_options={"odometry_noise": OdometryNoise(...)}``."""

SIM_CAN_NOISE_M = 0.005
"""Range noise of the simulated CAN sensors (std, m): a ToF sensor's few mm."""

SIM_LINK_TIMEOUT_S = 2.0
"""Link-loss timeout of the client in simulation (s), as on a real robot."""


def check_world(name_or_path: str) -> None:
    """Load a world (built-in name or file) to validate it; raises YamlSourceError."""
    load_world(name_or_path)


def make_mock(mission: Mission, **kw: Any) -> Any:
    """A MockRobot in the mission's world, at the mission's start pose (true pose); its sonar
    ring casts and its drive tests collisions with the compiled kernels when
    :func:`navfusion.kernels.use_compiled` says so (the mock does not read the switch itself:
    firmware_mock imports nothing of navfusion)."""
    mock = mock_robot(SCHEME, mission.robot.baud, {**transport_options(mission), **kw})
    mock.sonar.compiled = mock.drive.compiled = use_compiled()
    return mock


def simulate(
    mission: Mission,
    *,
    progress: ProgressFn | None = None,
    on_event: EventFn | None = None,
    mock_options: dict[str, Any] | None = None,
    can_faults: Sequence[Any] = (),
    kept: list[dict[str, Any]] | None = None,
) -> RunResult:
    """Run ``mission`` against the mock on a simulated clock (as fast as possible).

    The mission's port is ignored (the mock is always used); its world, start pose, seed, baud
    and model are used. Sonar readings carry seeded Gaussian noise (:data:`SIM_SONAR_NOISE_M`
    unless ``mock_options`` says otherwise, e.g. ``{"sonar_noise_m": 0.0}``). Returns the
    :class:`~navfusion.runner.RunResult`; the log (if the mission has a path) holds true poses,
    collisions and the summary.

    A mission with a ``can:`` section gets the simulated board (:func:`attach_can_board`) on
    a private ``virtual`` bus, whatever interface the file names; ``can_faults``
    (:class:`firmware_mock.can_board.CanFault`) are injected into it. A mission with a
    ``camera:`` section gets the simulated camera (:func:`attach_camera`).

    ``kept``: a list that receives the run's records as they are written (each as its log
    line reads back), so that a caller still has them when the run raises (the sweep's
    wall-clock cap, raised from ``progress``); :attr:`RunResult.records` is that list.
    """
    from firmware_mock import SimLink
    from p2dx.clock import SimClock
    from p2dx.robot import Robot

    opts = {"sonar_noise_m": SIM_SONAR_NOISE_M, **(mock_options or {})}
    mock = make_mock(mission, **opts)
    board_bus = None
    if mission.can is not None:
        mission, board_bus = attach_can_board(mission, mock, can_faults)
    camera_name = None
    if mission.camera is not None:
        mission, camera_name = attach_camera(mission, mock)
    clock = SimClock(mock.now)
    link = SimLink(mock, clock, baud=mission.robot.baud)
    robot = Robot.connect(
        link, mission.robot.baud, model=mission.robot.forced_model, clock=clock,
        capture=mission.capture, link_timeout_s=SIM_LINK_TIMEOUT_S,
    )
    try:
        writer = open_writer(mission)
    except BaseException:
        robot.close()
        raise
    if kept is not None:
        kept.extend(writer.records)
        writer.records = kept
    truth, extra = simulation_fields(robot)
    try:
        return run_loop(
            mission, robot, clock, writer, header_extra=extra, truth=truth, progress=progress,
            on_event=on_event,
        )
    finally:
        if board_bus is not None:
            board_bus.shutdown()
        if camera_name is not None:
            from navfusion.sources.camera import unregister_sim_feed

            unregister_sim_feed(camera_name)


def attach_can_board(
    mission: Mission, mock: Any, faults: Sequence[Any] = ()
) -> tuple[Mission, Any]:
    """Put the mission's CAN board on ``mock``: a :class:`firmware_mock.can_board.SimCanBoard`
    casting the ``can.sensors`` rays in the mock's world, sending on a fresh in-process
    ``virtual`` channel. Returns the mission re-pointed at that channel, and the board's bus
    (shut it down after the run)."""
    import can

    from firmware_mock.can_board import SensorMount, SimCanBoard
    from p2dx.can_range import RangeLayout

    assert mission.can is not None
    cs = replace(mission.can, interface="virtual", channel=f"navfusion-sim-{uuid.uuid4().hex}",
                 bitrate=None)
    bus = can.Bus(interface="virtual", channel=cs.channel, preserve_timestamps=True)
    mounts = tuple(SensorMount(s.id, s.x_m, s.y_m, s.heading_rad, s.fov_rad, s.min_range_m,
                               s.max_range_m) for s in cs.sensors)
    board = SimCanBoard(mock.world, mounts, bus, RangeLayout(cs.dbc),
                        noise_sigma_m=SIM_CAN_NOISE_M, seed=mission.seed + 2,
                        faults=list(faults))
    mock.peripherals.append(board)
    return replace(mission, can=cs), bus


SIM_CAMERA_SEED_OFFSET = 3
"""The simulated camera's noise seed is the mission's seed plus this (the sonar, the CAN board
and the camera draw independent noise)."""


def attach_camera(mission: Mission, mock: Any) -> tuple[Mission, str]:
    """Put the mission's camera on ``mock``: a :class:`firmware_mock.camera.SimCamera`
    rendering the mock's (textured) world from the true pose at the section's rate, latency
    and noise, its frames handed over in process as the device ``sim://NAME``. Returns the
    mission re-pointed at that device, and NAME (unregister it after the run)."""
    from firmware_mock.camera import CameraModel, SimCamera
    from navfusion.sources.camera import register_sim_feed

    assert mission.camera is not None
    cs = mission.camera
    model = CameraModel(cs.width, cs.height, cs.hfov_rad, cs.x_m)
    cam = SimCamera(mock.world, model, rate_hz=cs.rate_hz, latency_s=cs.latency_s,
                    noise=cs.noise, seed=mission.seed + SIM_CAMERA_SEED_OFFSET)
    mock.peripherals.append(cam)
    name = uuid.uuid4().hex
    register_sim_feed(name, cam)
    return replace(mission, camera=replace(cs, device=f"sim://{name}")), name


__all__ = [
    "BUILTIN_WORLDS",
    "attach_camera",
    "attach_can_board",
    "check_world",
    "make_mock",
    "simulate",
    "world_geometry",
]
