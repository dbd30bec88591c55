"""Per-model robot parameters (conversion factors, limits, sonar layout).

Values come from the packaged ``p2dx/data/models.json`` (ARIA's ``params/<model>.p``). Raw
factors keep ARIA's names and raw units; everything else is exposed in SI.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import cache
from importlib import resources

from p2dx.errors import UnknownModel


@dataclass(frozen=True, slots=True)
class SonarPose:
    """A transducer's pose in the robot frame: x, y in m, heading in rad (CCW from forward)."""

    x_m: float
    y_m: float
    heading_rad: float


@dataclass(frozen=True, slots=True)
class ModelParams:
    """Conversion factors (raw robot units) and physical limits (SI) of one robot model."""

    name: str
    dist_conv_factor: float
    """mm per XPOS/YPOS unit."""
    angle_conv_factor: float
    """rad per THPOS unit."""
    vel_conv_factor: float
    """mm/s per LVEL/RVEL unit."""
    range_conv_factor: float
    """mm per sonar range unit."""
    diff_conv_factor: float
    """rad/s per (RVEL - LVEL)/2 unit, used when the SIP has no ROTVEL field."""
    vel2_divisor: float
    """mm/s per VEL2 wheel unit."""
    max_velocity_m_s: float
    max_rot_velocity_rad_s: float
    robot_radius_m: float
    robot_width_m: float
    robot_length_m: float
    robot_length_front_m: float
    robot_length_rear_m: float
    switch_to_baud: int
    sonar_poses: tuple[SonarPose, ...]
    robot_diagonal_m: float = 0.12
    """ARIA's RobotDiagonal: half-width (m) where the octagon's front/rear faces end."""


@cache
def _table() -> dict[str, dict]:
    text = resources.files("p2dx.data").joinpath("models.json").read_text(encoding="utf-8")
    return {k: v for k, v in json.loads(text).items() if not k.startswith("_")}


def known_models() -> tuple[str, ...]:
    """Names of every model in the packaged table."""
    return tuple(sorted(_table()))


@cache
def model_params(name: str) -> ModelParams:
    """Return the parameters of model ``name`` (case-insensitive, e.g. ``p2dx``, ``P3DX``).

    Raises:
        UnknownModel: (a :class:`~p2dx.errors.P2dxError` and a ValueError) the model is
            unknown or not a string; the message lists the known ones.
    """
    key = name.strip().lower() if isinstance(name, str) else None
    table = _table()
    if key not in table:
        raise UnknownModel(f"unknown robot model {name!r}; known: {', '.join(known_models())}")
    d = table[key]
    poses = tuple(
        SonarPose(x / 1000.0, y / 1000.0, math.radians(h)) for x, y, h in d["sonar_poses_mm_deg"]
    )
    return ModelParams(
        name=key,
        dist_conv_factor=d["dist_conv_factor"],
        angle_conv_factor=d["angle_conv_factor"],
        vel_conv_factor=d["vel_conv_factor"],
        range_conv_factor=d["range_conv_factor"],
        diff_conv_factor=d["diff_conv_factor"],
        vel2_divisor=d["vel2_divisor"],
        max_velocity_m_s=d["max_velocity_mm_s"] / 1000.0,
        max_rot_velocity_rad_s=math.radians(d["max_rot_velocity_deg_s"]),
        robot_radius_m=d["robot_radius_mm"] / 1000.0,
        robot_width_m=d["robot_width_mm"] / 1000.0,
        robot_length_m=d["robot_length_mm"] / 1000.0,
        robot_length_front_m=d["robot_length_front_mm"] / 1000.0,
        robot_length_rear_m=d["robot_length_rear_mm"] / 1000.0,
        switch_to_baud=int(d["switch_to_baud"]),
        sonar_poses=poses,
        robot_diagonal_m=d.get("robot_diagonal_mm", 120) / 1000.0,
    )


def params_for_subclass(subclass: str | None, default: str = "p2dx") -> ModelParams:
    """Parameters for a SYNC2 subclass string, falling back to ``default`` when unknown
    (silently: the Robot's handshake reports a fallback, see ``Robot.model_warning``)."""
    if subclass:
        try:
            return model_params(subclass)
        except UnknownModel:
            pass
    return model_params(default)
