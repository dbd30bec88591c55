"""The log header of a run: what the robot, its model, the fusion and the safety filter are
(docs/design.md "header" record). Pure functions of the mission and the connected robot.

Units: SI (m, m/s, rad, rad/s), as in the log.
"""

from __future__ import annotations

import time
from typing import Any

from navfusion.mission import Mission
from p2dx.footprint import footprint


def params_record(params: Any) -> dict[str, Any]:
    """The model parameters the log needs (SI): radius, size, speed caps, sonar poses."""
    return {
        "model": params.name,
        "robot_radius_m": params.robot_radius_m,
        "robot_width_m": params.robot_width_m,
        "robot_length_m": params.robot_length_m,
        "footprint": footprint(params).to_list(),
        "max_velocity_m_s": params.max_velocity_m_s,
        "max_rot_velocity_rad_s": params.max_rot_velocity_rad_s,
        "sonar_poses": [[p.x_m, p.y_m, p.heading_rad] for p in params.sonar_poses],
    }


def fusion_record(mission: Mission) -> dict[str, Any]:
    """The fusion configuration as the header shows it."""
    f = mission.data.get("fusion") or {}
    return {
        "method": mission.fusion.method,
        "preset": mission.preset,
        "prior": mission.fusion.prior,
        "controllers": f.get("controllers", {}),
    }


SAFETY_OFF_WARNING = (
    "WARNING: the safety filter is switched off (limits.safety: false / --no-safety): "
    "nothing vetoes a command that leads to a collision"
)


def safety_header(mission: Mission) -> dict[str, Any]:
    """The safety filter's state and parameters for the log header (docs/safety.md)."""
    lim = mission.fusion.limits
    if not lim.safety:
        return {"state": "off", "warning": SAFETY_OFF_WARNING}
    return {
        "state": "on", "margin_m": lim.safety_margin_m, "host_latency_s": lim.safety_latency_s,
        "decel_m_s2": lim.safety_decel_m_s2, "rot_decel_rad_s2": lim.safety_rot_decel_rad_s2,
        "silent_s": lim.safety_silent_s, "baud": mission.robot.baud,
    }


def model_warning(mission: Mission, robot: Any) -> str | None:
    """Why the model in use may be wrong for this robot: the mission forces a model other than
    the one the robot's SYNC2 subclass names, or the subclass is unknown (p2dx fallback)."""
    from p2dx.params import known_models

    forced = mission.robot.forced_model
    reported = (robot.identity.subclass or "").strip().lower()
    if forced is not None and reported in known_models() and reported != forced:
        return (f"the mission forces model {forced} but the robot reports subclass {reported}: "
                f"odometry, speeds and sonar ranges are converted with {forced}'s factors "
                f"(give robot.model: auto or --model {reported})")
    return getattr(robot, "model_warning", None)


def header_record(mission: Mission, robot: Any, extra: dict[str, Any] | None = None) -> dict:
    """The header fields (without ``type``) for a run of ``mission`` on ``robot``."""
    from p2dx import __version__

    ident = robot.identity
    rec: dict[str, Any] = {
        "mission": mission.name,
        "source": mission.source,
        "robot": {"name": ident.name, "class": ident.robot_class, "subclass": ident.subclass},
        "port": robot.description,
        "params": params_record(robot.params),
        "fusion": fusion_record(mission),
        "version": __version__,
        "frame": "world: mission start pose composed with odometry",
        "start": {"x": mission.start.x, "y": mission.start.y,
                  "heading_deg": mission.start.heading_deg},
        "waypoints": [{"x": w.x, "y": w.y, "tolerance": w.tolerance_m,
                       **({"name": w.name} if w.name else {})} for w in mission.waypoints],
        "limits": mission.data.get("limits", {}),
        "overrides": list(mission.overrides),
        "mission_data": mission.data,
        "wall_time": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "safety": safety_header(mission),
    }
    warning = model_warning(mission, robot)
    if warning:
        rec["model_warning"] = warning
    if extra:
        rec.update(extra)
    return rec
