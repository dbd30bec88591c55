"""Command-line overrides of a mission: the values (``--goal X,Y[,TOL]``, ``--law
CONTROLLER=LAW[:P=V,...]``), their text syntax, and how they merge into the mission document
before it is validated (an error in a value that came from an option names the option).

The click parameter types that read them are :mod:`cli.params`; the syntax lives here so a
program can build the same overrides without click.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from navfusion.mission import DEFAULT_TOLERANCE_M
from navfusion.mission_errors import ProblemLog
from navfusion.presets import preset
from navfusion.spec import FusionSpec
from p2dx.yamlsource import PathKey


@dataclass(frozen=True, slots=True)
class GoalOption:
    """A parsed ``--goal X,Y[,TOL]`` (m) or ``--goal NAME[,TOL]`` (a place of the mission's
    map: ``x``, ``y`` are then NaN); ``tolerance_m`` None = the file's tolerance."""

    x: float
    y: float
    tolerance_m: float | None
    text: str
    name: str | None = None


@dataclass(frozen=True, slots=True)
class PoseOption:
    """A parsed ``--pose X,Y,THETA_DEG``: the start pose (x, y m, heading deg, world frame)."""

    x: float
    y: float
    heading_deg: float
    text: str


@dataclass(frozen=True, slots=True)
class LawOption:
    """A parsed ``--law CONTROLLER=LAW[:PARAM=VALUE,...]``."""

    controller: str
    law: str
    params: dict[str, float]
    text: str


def _parse_float(s: str, what: str) -> float:
    try:
        v = float(s)
    except ValueError:
        raise ValueError(f"{what} must be a number, got {s!r}") from None
    if not math.isfinite(v) and not (what.startswith("parameter") and v == math.inf):
        raise ValueError(f"{what} must be finite, got {s!r}")
    return v


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def parse_goal(text: str) -> GoalOption:
    """Parse ``X,Y`` or ``X,Y,TOL`` (metres), or ``NAME`` / ``NAME,TOL`` (a named place of the
    mission's map, checked when merged). Raises ValueError with what is wrong."""
    parts = [p.strip() for p in text.split(",")]
    if parts[0] and not _is_number(parts[0]) and len(parts) <= 2:
        tol = None
        if len(parts) == 2:
            tol = _parse_float(parts[1], "TOL")
            if tol <= 0:
                raise ValueError(f"TOL must be > 0 m, got {parts[1]!r}")
        return GoalOption(math.nan, math.nan, tol, text, parts[0])
    if len(parts) not in (2, 3) or any(p == "" for p in parts):
        raise ValueError(f"expected X,Y or X,Y,TOL in metres (e.g. 12,4 or 12,4,0.3), got {text!r}")
    x = _parse_float(parts[0], "X")
    y = _parse_float(parts[1], "Y")
    tol = None
    if len(parts) == 3:
        tol = _parse_float(parts[2], "TOL")
        if tol <= 0:
            raise ValueError(f"TOL must be > 0 m, got {parts[2]!r}")
    return GoalOption(x, y, tol, text)


def parse_pose(text: str) -> PoseOption:
    """Parse ``X,Y,THETA_DEG`` (m, m, degrees). Raises ValueError with what is wrong."""
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 3 or any(p == "" for p in parts):
        raise ValueError(f"expected X,Y,THETA_DEG (m, m, degrees; e.g. 2,7,90), got {text!r}")
    x, y, th = (_parse_float(p, w) for p, w in zip(parts, ("X", "Y", "THETA_DEG"), strict=True))
    if not -360.0 <= th <= 360.0:
        raise ValueError(f"THETA_DEG must be in -360..360 degrees, got {parts[2]!r}")
    return PoseOption(x, y, th, text)


_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def parse_law(text: str) -> LawOption:
    """Parse ``CONTROLLER=LAW[:PARAM=VALUE,...]`` (syntax only; names and ranges are checked
    against the registry when the option is merged into a mission)."""
    head, sep, rest = text.partition(":")
    ctrl, eq, law = head.partition("=")
    ctrl, law = ctrl.strip(), law.strip()
    if not eq or not _NAME.match(ctrl) or not _NAME.match(law):
        raise ValueError(
            f"expected CONTROLLER=LAW[:PARAM=VALUE,...] (e.g. avoid=distance or "
            f"goal=constant:sigma_v=0.1), got {text!r}"
        )
    params: dict[str, float] = {}
    if sep:
        if not rest.strip():
            raise ValueError(f"nothing after ':' in {text!r}; expected PARAM=VALUE,...")
        for item in rest.split(","):
            k, eq2, v = item.partition("=")
            k = k.strip()
            if not eq2 or not _NAME.match(k) or not v.strip():
                raise ValueError(f"expected PARAM=VALUE, got {item.strip()!r} in {text!r}")
            if k in params:
                raise ValueError(f"parameter {k!r} given twice in {text!r}")
            params[k] = _parse_float(v.strip(), f"parameter {k}")
    return LawOption(ctrl, law, params, text)


def apply_overrides(
    src: ProblemLog,
    data: dict,
    *,
    port: str | None,
    goals: Sequence[GoalOption],
    laws: Sequence[LawOption],
    fusion_method: str | None,
    seed: int | None,
    log: str | None,
    capture: str | None,
    preset: str | None = None,
    model: str | None = None,
    localise: str | None = None,
    pose: PoseOption | None = None,
) -> list[str]:
    """Merge command-line values into ``data`` (in place); return the option texts applied.
    A section that is not a mapping is left alone, for the validator to report."""
    applied: list[str] = []

    def section(key: str) -> dict | None:
        if data.get(key) is None:
            data[key] = {}
        return data[key] if isinstance(data[key], dict) else None

    def put(d: dict | list | None, path: PathKey, value: Any, opt: str, listed: bool = True):
        if d is not None:
            d[path[-1]] = value
            src.options[path] = opt
            if listed:
                applied.append(opt)

    if port is not None:
        put(section("robot"), ("robot", "port"), port, f"--port {port}")
    if model is not None:
        put(section("robot"), ("robot", "model"), model, f"--model {model}")
    if goals:
        g = data.pop("goal", None)
        tol = g.get("tolerance", DEFAULT_TOLERANCE_M) if isinstance(g, dict) else None
        tol = DEFAULT_TOLERANCE_M if tol is None else tol
        data["waypoints"] = [None] * len(goals)
        for i, o in enumerate(goals):
            wp = {"x": o.x, "y": o.y} if o.name is None else {"name": o.name}
            wp["tolerance"] = tol if o.tolerance_m is None else o.tolerance_m
            put(data["waypoints"], ("waypoints", i), wp, f"--goal {o.text}")
    fusion = section("fusion") if (preset or fusion_method or laws) else None
    if preset is not None and fusion is not None:
        # a preset from the command line brings its own controllers and laws: the file's
        # controller list is dropped (--law still applies on top of the preset)
        fusion.pop("controllers", None)
        put(fusion, ("fusion", "preset"), preset, f"--preset {preset}")
    if fusion_method is not None:
        put(fusion, ("fusion", "method"), fusion_method, f"--fusion {fusion_method}")
    if laws and fusion is not None and fusion.get("controllers") is None:
        # no list in the file: start from the preset's controllers, then override
        base = _preset_or_none(fusion.get("preset", "default"))
        fusion["controllers"] = {c.name: {} for c in base.controllers} if base else {}
    ctrls = fusion.get("controllers") if laws and fusion is not None else None
    for lo in laws if isinstance(ctrls, dict) else ():
        path, opt = ("fusion", "controllers", lo.controller), f"--law {lo.text}"
        if not isinstance(ctrls.get(lo.controller), dict):
            put(ctrls, path, {}, opt, listed=False)  # a controller the file does not list
        cov = ctrls[lo.controller].get("covariance")
        same = isinstance(cov, dict) and cov.get("law") == lo.law  # same law: merge
        cov = {**cov, **lo.params} if same else {"law": lo.law, **lo.params}
        put(ctrls[lo.controller], (*path, "covariance"), cov, opt)
    if pose is not None:  # the whole start pose: the file's (or the map's home) is replaced
        opt = f"--pose {pose.text}"
        data["start"] = {"x": pose.x, "y": pose.y, "heading_deg": pose.heading_deg}
        for path in (("start",), ("start", "x"), ("start", "y"), ("start", "heading_deg")):
            src.options[path] = opt
        applied.append(opt)
    for key, value in (("seed", seed), ("log", log), ("capture", capture),
                       ("localise", localise)):
        if value is not None:
            put(data, (key,), value, f"--{key} {value}")
    return applied


def _preset_or_none(name: Any) -> FusionSpec | None:
    try:
        return preset(name) if isinstance(name, str) else None
    except ValueError:
        return None
