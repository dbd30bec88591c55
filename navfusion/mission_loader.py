"""Read, merge and validate mission files; every problem is reported as ``file:line: message``.

Nothing here moves a robot: :func:`load_mission` either returns a complete
:class:`~navfusion.mission.Mission` or raises :class:`MissionError` listing every problem found
(unknown keys with the closest known key, wrong types, out-of-range values, unknown controller /
law / method names, missing or invalid world files, YAML 1.1 traps).

Ranges of gains, law parameters and hard limits are not defined here: they come from the fusion
registry (:class:`~navfusion.config.Param` descriptors through
:func:`~navfusion.config.validate_spec`), and its messages are re-located to the line of the key.

Command-line overrides (``--port``, ``--goal``, ``--law``, ``--fusion``, ``--seed``, ``--log``,
``--capture``) are merged into the document before validation; an error in a value that came
from an option names the option instead of a line.

File format: ``docs/missions.md``.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Any

from navfusion.config import (
    FUSION_METHODS,
    ControllerSpec,
    FusionSpec,
    LawSpec,
    LimitsSpec,
    validate_spec,
)
from navfusion.mission import (
    BAUD_RATES,
    MOCK_PORT,
    Mission,
    MissionLimits,
    RobotSettings,
    StartPose,
    Waypoint,
)
from p2dx.yamlsource import PathKey, YamlDoc, YamlSourceError, load_yaml, load_yaml_text

BUILTIN_MISSIONS: tuple[str, ...] = ("paper", "corridor", "obstacles")
"""Missions shipped as package data (``navfusion/data/missions/<name>.yaml``)."""

DEFAULT_TOLERANCE_M = 0.2

_TOP_KEYS = (
    "mission", "robot", "world", "start", "goal", "waypoints", "limits", "fusion", "log",
    "capture", "seed",
)
_ROBOT_KEYS = ("port", "baud", "model")
_START_KEYS = ("x", "y", "heading_deg")
_GOAL_KEYS = ("x", "y", "tolerance")
_LIMIT_KEYS = (
    "max_speed", "max_turn_rate_deg", "timeout_s", "stop_distance", "slow_distance",
    "blind_speed", "allow_reverse", "bumper_stop", "stall_abort_s",
)
_FUSION_KEYS = (
    "method", "preset", "prior", "channels", "accel_v", "accel_w_deg", "stale_sonar_s",
    "controllers",
)
_CONTROLLER_KEYS = ("covariance", "enabled", "priority", "weight", "strength")

# validate_spec location -> (path in the file, unit conversion note for degree keys)
_SPEC_LOCATIONS: dict[str, tuple[PathKey, str | None]] = {
    "limits.max_speed": (("limits", "max_speed"), None),
    "limits.max_turn_rate": (("limits", "max_turn_rate_deg"), "deg/s"),
    "limits.stop_distance": (("limits", "stop_distance"), None),
    "limits.slow_distance": (("limits", "slow_distance"), None),
    "limits.blind_speed": (("limits", "blind_speed"), None),
    "fusion.method": (("fusion", "method"), None),
    "fusion.prior": (("fusion", "prior"), None),
    "fusion.channels": (("fusion", "channels"), None),
    "fusion.accel_v_m_s2": (("fusion", "accel_v"), None),
    "fusion.accel_w_rad_s2": (("fusion", "accel_w_deg"), "deg/s^2"),
    "fusion.stale_sonar_s": (("fusion", "stale_sonar_s"), None),
    "fusion.cycle_s": (("fusion",), None),
    "fusion.overrun_budget_s": (("fusion",), None),
}


class MissionError(ValueError):
    """The mission is invalid. ``errors`` holds one ``where: message`` line per problem."""

    def __init__(self, errors: Sequence[str]) -> None:
        self.errors = list(errors)
        super().__init__("\n".join(self.errors))


# --------------------------------------------------------------------------- CLI value parsing


@dataclass(frozen=True, slots=True)
class GoalOption:
    """A parsed ``--goal X,Y[,TOL]`` (m); ``tolerance_m`` None = the file's tolerance."""

    x: float
    y: float
    tolerance_m: float | None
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


def parse_goal(text: str) -> GoalOption:
    """Parse ``X,Y`` or ``X,Y,TOL`` (metres). Raises ValueError with what is wrong."""
    parts = [p.strip() for p in text.split(",")]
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


# --------------------------------------------------------------------------- locating errors


class _Source:
    """Maps a path in the (merged) document to ``file:line`` or the option it came from."""

    def __init__(self, doc: YamlDoc) -> None:
        self.doc = doc
        self.options: dict[PathKey, str] = {}
        self.errors: list[str] = []

    def where(self, path: PathKey) -> str:
        for n in range(len(path), 0, -1):
            opt = self.options.get(tuple(path[:n]))
            if opt is not None:
                return opt
        line = self.doc.line_of(path)
        return f"{self.doc.file}:{line}" if line is not None else self.doc.file

    def err(self, path: PathKey, message: str) -> None:
        self.errors.append(f"{self.where(path)}: {message}")


def _dotted(path: PathKey) -> str:
    return ".".join(str(p) for p in path)


def _closest(word: str, options: Sequence[str]) -> str:
    w = str(word)
    m = difflib.get_close_matches(w, list(options), n=1, cutoff=0.6)
    if not m and len(w) >= 2:
        m = [o for o in options if o.startswith(w) or w.startswith(o)][:1]
    return f"; did you mean {m[0]!r}?" if m else ""


def _unknown_keys(src: _Source, path: PathKey, d: Mapping, known: Sequence[str], what: str) -> None:
    for k in d:
        if k not in known:
            src.err(
                (*path, k),
                f"unknown key {k!r} in {what}{_closest(k, known)} (known: {', '.join(known)})",
            )


def _mapping(src: _Source, path: PathKey, v: Any, what: str) -> dict | None:
    if v is None:
        return {}
    if not isinstance(v, dict):
        src.err(path, f"{what} must be a mapping (key: value), got {_kind(v)}")
        return None
    return v


def _kind(v: Any) -> str:
    if isinstance(v, bool):
        return f"the boolean {v}"
    if isinstance(v, (list, tuple)):
        return "a list"
    if isinstance(v, dict):
        return "a mapping"
    if isinstance(v, str):
        return f"the text {v!r}"
    return f"{type(v).__name__} {v!r}"


def _number(
    src: _Source,
    path: PathKey,
    v: Any,
    unit: str,
    lo: float = -math.inf,
    hi: float = math.inf,
    lo_open: bool = False,
) -> float | None:
    """A finite number in [lo, hi] (or (lo, hi] when lo_open) for mission-level values."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        src.err(path, f"{_dotted(path)} must be a number ({unit}), got {_kind(v)}")
        return None
    f = float(v)
    if not math.isfinite(f):
        src.err(path, f"{_dotted(path)} must be finite, got {v!r}")
        return None
    if f < lo or f > hi or (lo_open and f <= lo):
        lb = "(" if lo_open else "["
        src.err(
            path, f"{_dotted(path)}: {f:g} {unit} is outside the valid range {lb}{lo:g}, {hi:g}]"
        )
        return None
    return f


def _bool(src: _Source, path: PathKey, v: Any) -> bool | None:
    if not isinstance(v, bool):
        src.err(path, f"{_dotted(path)} must be true or false, got {_kind(v)}")
        return None
    return v


def _text(src: _Source, path: PathKey, v: Any, allow_none: bool = False) -> str | None:
    if v is None and allow_none:
        return None
    if not isinstance(v, str) or not v.strip():
        src.err(path, f"{_dotted(path)} must be text, got {_kind(v)}")
        return None
    return v


# --------------------------------------------------------------------------- merging overrides


def _apply_overrides(
    src: _Source,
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
) -> list[str]:
    """Merge command-line values into ``data`` (in place); return the option texts applied."""
    applied: list[str] = []
    if port is not None:
        robot = data.get("robot")
        if not isinstance(robot, dict):
            robot = {} if robot is None else robot
            data["robot"] = robot
        if isinstance(robot, dict):
            robot["port"] = port
            src.options[("robot", "port")] = f"--port {port}"
            applied.append(f"--port {port}")
    if goals:
        file_tol: Any = DEFAULT_TOLERANCE_M
        g = data.get("goal")
        if isinstance(g, dict) and "tolerance" in g:
            file_tol = g["tolerance"]
        wps = []
        for i, go in enumerate(goals):
            tol = go.tolerance_m if go.tolerance_m is not None else file_tol
            wps.append({"x": go.x, "y": go.y, "tolerance": tol})
            src.options[("waypoints", i)] = f"--goal {go.text}"
            applied.append(f"--goal {go.text}")
        data.pop("goal", None)
        data["waypoints"] = wps
    if preset is not None:
        # A preset from the command line brings its own controllers and laws: the file's
        # controller list is dropped (--law still applies on top of the preset).
        fusion = data.get("fusion")
        if not isinstance(fusion, dict):
            fusion = data["fusion"] = {}
        fusion["preset"] = preset
        fusion.pop("controllers", None)
        src.options[("fusion", "preset")] = f"--preset {preset}"
        applied.append(f"--preset {preset}")
    if fusion_method is not None:
        fusion = data.setdefault("fusion", {})
        if isinstance(fusion, dict):
            fusion["method"] = fusion_method
            src.options[("fusion", "method")] = f"--fusion {fusion_method}"
            applied.append(f"--fusion {fusion_method}")
    if laws:
        fusion = data.get("fusion")
        if fusion is None:
            fusion = data["fusion"] = {}
        if isinstance(fusion, dict):
            ctrls = fusion.get("controllers")
            if ctrls is None:
                # no list in the file: start from the preset's controllers, then override
                base = _preset_or_none(fusion.get("preset", "default"))
                ctrls = {c.name: {} for c in base.controllers} if base else {}
                fusion["controllers"] = ctrls
            if isinstance(ctrls, dict):
                for lo in laws:
                    opt = f"--law {lo.text}"
                    entry = ctrls.get(lo.controller)
                    if not isinstance(entry, dict):
                        entry = {}
                        ctrls[lo.controller] = entry
                        src.options[("fusion", "controllers", lo.controller)] = opt
                    cov = entry.get("covariance")
                    if isinstance(cov, dict) and cov.get("law") == lo.law:
                        entry["covariance"] = {**cov, **lo.params}  # same law: merge
                    else:
                        entry["covariance"] = {"law": lo.law, **lo.params}
                    src.options[("fusion", "controllers", lo.controller, "covariance")] = opt
                    applied.append(opt)
    if seed is not None:
        data["seed"] = seed
        src.options[("seed",)] = f"--seed {seed}"
        applied.append(f"--seed {seed}")
    if log is not None:
        data["log"] = log
        src.options[("log",)] = f"--log {log}"
        applied.append(f"--log {log}")
    if capture is not None:
        data["capture"] = capture
        src.options[("capture",)] = f"--capture {capture}"
        applied.append(f"--capture {capture}")
    return applied


def _preset_or_none(name: Any) -> FusionSpec | None:
    from navfusion.presets import preset

    try:
        return preset(name) if isinstance(name, str) else None
    except ValueError:
        return None


# --------------------------------------------------------------------------- sections


def _robot(src: _Source, d: Any) -> RobotSettings:
    from p2dx.params import known_models

    m = _mapping(src, ("robot",), d, "robot")
    if not m:
        return RobotSettings()
    _unknown_keys(src, ("robot",), m, _ROBOT_KEYS, "robot")
    port = _text(src, ("robot", "port"), m.get("port", MOCK_PORT)) or MOCK_PORT
    baud = m.get("baud", 9600)
    if isinstance(baud, bool) or not isinstance(baud, int) or baud not in BAUD_RATES:
        src.err(
            ("robot", "baud"),
            f"robot.baud must be one of {', '.join(map(str, BAUD_RATES))} (bits/s), got "
            f"{_kind(baud)}",
        )
        baud = 9600
    model = m.get("model", "p2dx")
    models = known_models()
    if not isinstance(model, str) or model.strip().lower() not in models:
        hint = _closest(model, models) if isinstance(model, str) else ""
        src.err(
            ("robot", "model"),
            f"unknown robot model {model!r}{hint} (known: {', '.join(models)})",
        )
        model = "p2dx"
    return RobotSettings(port, baud, model.strip().lower())


def _start(src: _Source, d: Any) -> StartPose:
    m = _mapping(src, ("start",), d, "start")
    if not m:
        return StartPose()
    _unknown_keys(src, ("start",), m, _START_KEYS, "start")
    x = _number(src, ("start", "x"), m.get("x", 0.0), "m")
    y = _number(src, ("start", "y"), m.get("y", 0.0), "m")
    h = _number(src, ("start", "heading_deg"), m.get("heading_deg", 0.0), "deg", -360.0, 360.0)
    return StartPose(x or 0.0, y or 0.0, h or 0.0)


def _waypoint(src: _Source, path: PathKey, d: Any) -> Waypoint | None:
    if isinstance(d, list):
        if len(d) not in (2, 3):
            src.err(path, f"{_dotted(path)} must be [x, y] or [x, y, tolerance] (m), got {d!r}")
            return None
        d = dict(zip(_GOAL_KEYS, d, strict=False))
    elif not isinstance(d, dict):
        src.err(path, f"{_dotted(path)} must be a mapping {{x, y, tolerance}} (m), got {_kind(d)}")
        return None
    _unknown_keys(src, path, d, _GOAL_KEYS, _dotted(path))
    ok = True
    for k in ("x", "y"):
        if k not in d:
            src.err(path, f"{_dotted(path)} needs {k!r} (m)")
            ok = False
    if not ok:
        return None
    x = _number(src, (*path, "x"), d["x"], "m")
    y = _number(src, (*path, "y"), d["y"], "m")
    tol = _number(
        src, (*path, "tolerance"), d.get("tolerance", DEFAULT_TOLERANCE_M), "m", 0.0, 10.0,
        lo_open=True,
    )
    if x is None or y is None or tol is None:
        return None
    return Waypoint(x, y, tol)


def _waypoints(src: _Source, data: dict) -> tuple[Waypoint, ...]:
    has_goal, has_wps = "goal" in data, "waypoints" in data
    if has_goal and has_wps:
        src.err(("waypoints",), "give either goal or waypoints, not both")
        return ()
    if not has_goal and not has_wps:
        src.err((), "the mission needs a goal {x, y, tolerance} or a list of waypoints")
        return ()
    if has_goal:
        wp = _waypoint(src, ("goal",), data["goal"])
        return (wp,) if wp else ()
    wps = data["waypoints"]
    if not isinstance(wps, list) or not wps:
        src.err(("waypoints",), f"waypoints must be a non-empty list, got {_kind(wps)}")
        return ()
    out = []
    for i, w in enumerate(wps):
        wp = _waypoint(src, ("waypoints", i), w)
        if wp:
            out.append(wp)
    return tuple(out)


def _limits(src: _Source, d: Any) -> tuple[MissionLimits, dict[str, Any]]:
    """Mission limits; also the raw values for LimitsSpec (range-checked by validate_spec)."""
    m = _mapping(src, ("limits",), d, "limits")
    base = MissionLimits()
    if not m:
        return base, {}
    _unknown_keys(src, ("limits",), m, _LIMIT_KEYS, "limits")
    raw: dict[str, Any] = {}
    kw: dict[str, Any] = {}
    # ranges of these five come from the fusion registry (validate_spec); only types here
    for key, field_ in (
        ("max_speed", "max_speed_m_s"),
        ("max_turn_rate_deg", "max_turn_rate_deg_s"),
        ("stop_distance", "stop_distance_m"),
        ("slow_distance", "slow_distance_m"),
        ("blind_speed", "blind_speed_m_s"),
    ):
        if key in m:
            v = _number(src, ("limits", key), m[key], "deg/s" if "deg" in key else "m or m/s")
            if v is not None:
                kw[field_] = v
                raw[key] = v
    for key in ("allow_reverse", "bumper_stop"):
        if key in m:
            b = _bool(src, ("limits", key), m[key])
            if b is not None:
                kw[key] = b
    if "timeout_s" in m:
        v = _number(src, ("limits", "timeout_s"), m["timeout_s"], "s", 0.0, 86400.0, lo_open=True)
        if v is not None:
            kw["timeout_s"] = v
    if "stall_abort_s" in m:
        v = _number(src, ("limits", "stall_abort_s"), m["stall_abort_s"], "s", 0.0, 60.0)
        if v is not None:
            kw["stall_abort_s"] = v
    return replace(base, **kw), raw


def _controller(
    src: _Source, name: str, d: Any, base: ControllerSpec | None
) -> ControllerSpec | None:
    """One controller entry, merged over the preset's spec ``base`` (names checked here,
    ranges by validate_spec)."""
    from navfusion.controllers import CONTROLLERS
    from navfusion.laws import LAWS

    path = ("fusion", "controllers", name)
    info = CONTROLLERS.get(name)
    if info is None:
        src.err(
            path,
            f"unknown controller {name!r}{_closest(name, list(CONTROLLERS))} "
            f"(known: {', '.join(CONTROLLERS)})",
        )
        return None
    m = _mapping(src, path, d, f"controller {name!r}")
    if m is None:
        return None
    gain_names = [g.name for g in info.gains]
    known = [*gain_names, *_CONTROLLER_KEYS]
    ok = True
    for k in m:
        if k not in known:
            src.err(
                (*path, k),
                f"unknown key {k!r} in controller {name!r}{_closest(k, known)} (gains: "
                f"{', '.join(gain_names) or '(none)'}; also {', '.join(_CONTROLLER_KEYS)})",
            )
            ok = False
    if base is None:
        base = ControllerSpec(name, LawSpec(info.default_law, {}))
    gains = dict(base.gains)
    gains.update({k: v for k, v in m.items() if k in gain_names})
    law = base.law
    if "covariance" in m:
        cov = _mapping(src, (*path, "covariance"), m["covariance"], f"{name}.covariance")
        if cov is None:
            ok = False
        else:
            lname = cov.get("law", base.law.name)
            params = {k: v for k, v in cov.items() if k != "law"}
            if not isinstance(lname, str):
                src.err((*path, "covariance", "law"), f"law must be a name, got {_kind(lname)}")
                ok = False
            elif lname not in LAWS:
                src.err(
                    (*path, "covariance", "law"),
                    f"unknown covariance law {lname!r}{_closest(lname, list(LAWS))} "
                    f"(known: {', '.join(LAWS)})",
                )
                ok = False
            else:
                pnames = [p.name for p in LAWS[lname].params]
                for k in params:
                    if k not in pnames:
                        src.err(
                            (*path, "covariance", k),
                            f"unknown parameter {k!r} of law {lname!r}{_closest(k, pnames)} "
                            f"(parameters: {', '.join(pnames) or '(none)'})",
                        )
                        ok = False
                merged = dict(base.law.params) if lname == base.law.name else {}
                merged.update(params)
                law = LawSpec(lname, merged)
    enabled = base.enabled
    if "enabled" in m:
        b = _bool(src, (*path, "enabled"), m["enabled"])
        enabled = b if b is not None else enabled
        ok = ok and b is not None
    priority = m.get("priority", base.priority)
    if priority is not None and (isinstance(priority, bool) or not isinstance(priority, int)):
        src.err((*path, "priority"), f"priority must be an integer, got {_kind(priority)}")
        ok = False
    weight = m.get("weight", base.weight)
    strength = m.get("strength", base.strength)
    if not ok:
        return None
    return ControllerSpec(name, law, gains, enabled, priority, weight, strength)


def _fusion(src: _Source, d: Any, limits_spec: LimitsSpec) -> tuple[FusionSpec | None, str]:
    from navfusion.presets import PRESETS, preset

    m = _mapping(src, ("fusion",), d, "fusion")
    if m is None:
        return None, "default"
    _unknown_keys(src, ("fusion",), m, _FUSION_KEYS, "fusion")
    pname = m.get("preset", "default")
    if not isinstance(pname, str) or pname not in PRESETS:
        src.err(
            ("fusion", "preset"),
            f"unknown fusion preset {pname!r}{_closest(str(pname), PRESETS)} "
            f"(known: {', '.join(PRESETS)})",
        )
        return None, "default"
    base = preset(pname)
    method = m.get("method", base.method)
    if not isinstance(method, str) or method not in FUSION_METHODS:
        src.err(
            ("fusion", "method"),
            f"unknown fusion method {method!r}{_closest(str(method), FUSION_METHODS)} "
            f"(known: {', '.join(FUSION_METHODS)})",
        )
        method = base.method
    kw: dict[str, Any] = {"method": method, "limits": limits_spec}
    for key, field_ in (("prior", "prior"), ("channels", "channels")):
        if key in m:
            kw[field_] = m[key]
    if "accel_v" in m:
        v = _number(src, ("fusion", "accel_v"), m["accel_v"], "m/s^2")
        if v is not None:
            kw["accel_v_m_s2"] = v
    if "accel_w_deg" in m:
        v = _number(src, ("fusion", "accel_w_deg"), m["accel_w_deg"], "deg/s^2")
        if v is not None:
            kw["accel_w_rad_s2"] = math.radians(v)
    if "stale_sonar_s" in m:
        v = _number(src, ("fusion", "stale_sonar_s"), m["stale_sonar_s"], "s")
        if v is not None:
            kw["stale_sonar_s"] = v
    by_name = {c.name: c for c in base.controllers}
    if "controllers" in m and m["controllers"] is not None:
        cm = _mapping(src, ("fusion", "controllers"), m["controllers"], "fusion.controllers")
        if cm is None:
            return None, pname
        if not cm:
            src.err(("fusion", "controllers"), "fusion.controllers is empty: name at least one")
            return None, pname
        ctrls = []
        failed = False
        for name, entry in cm.items():
            c = _controller(src, str(name), entry, by_name.get(name))
            if c is None:
                failed = True
            else:
                ctrls.append(c)
        if failed:
            return None, pname
        kw["controllers"] = tuple(ctrls)
    return replace(base, **kw), pname


def _relocate(src: _Source, msg: str, raw_limits: Mapping[str, Any]) -> None:
    """Put a validate_spec message ``dotted.location: text`` at the line of that key."""
    loc, _, text = msg.partition(": ")
    if loc in _SPEC_LOCATIONS:
        path, unit = _SPEC_LOCATIONS[loc]
        if unit == "deg/s" and "max_turn_rate_deg" in raw_limits:
            text = f"{raw_limits['max_turn_rate_deg']:g} deg/s = {text}"
        elif unit is not None:
            text = f"(converted to rad) {text}"
        src.err(path, f"{_dotted(path)}: {text}")
        return
    parts = tuple(loc.split("."))
    if parts[:2] == ("fusion", "controllers"):
        # .weight/.strength/.priority and gains sit in the controller mapping; law params
        # under covariance: the path is the dotted location itself
        src.err(parts, f"{loc}: {text}")
        return
    src.err((), msg)


# --------------------------------------------------------------------------- entry points


def mission_from_doc(
    doc: YamlDoc,
    *,
    base_dir: Path | None = None,
    port: str | None = None,
    goals: Sequence[GoalOption] = (),
    laws: Sequence[LawOption] = (),
    fusion_method: str | None = None,
    seed: int | None = None,
    log: str | None = None,
    capture: str | None = None,
    preset: str | None = None,
) -> Mission:
    """Validate a parsed mission document (plus command-line overrides) into a Mission.

    Args:
        doc: the parsed file (:func:`p2dx.yamlsource.load_yaml`).
        base_dir: directory that relative world paths are relative to (default: the file's).
        port, goals, laws, fusion_method, seed, log, capture, preset: command-line overrides
            (``preset`` replaces the file's controller list by the preset's).

    Raises:
        MissionError: every problem found, each ``file:line: message`` (or ``--option: ...``).
    """
    src = _Source(doc)
    data = doc.data
    if data is None:
        raise MissionError([f"{doc.file}: the mission file is empty"])
    if not isinstance(data, dict):
        raise MissionError(
            [f"{src.where(())}: a mission must be a mapping of keys, got {_kind(data)}"]
        )
    data = _deepcopy(data)
    applied = _apply_overrides(
        src, data, port=port, goals=goals, laws=laws, fusion_method=fusion_method, seed=seed,
        log=log, capture=capture, preset=preset,
    )
    _unknown_keys(src, (), data, _TOP_KEYS, "the mission")

    name = data.get("mission", Path(doc.file).stem)
    if not isinstance(name, str) or not name.strip():
        src.err(("mission",), f"mission name must be text, got {_kind(name)}")
        name = Path(doc.file).stem
    robot = _robot(src, data.get("robot"))
    start = _start(src, data.get("start"))
    waypoints = _waypoints(src, data)
    limits, raw_limits = _limits(src, data.get("limits"))
    limits_spec = LimitsSpec(
        max_speed_m_s=limits.max_speed_m_s,
        max_turn_rate_rad_s=limits.max_turn_rate_rad_s,
        stop_distance_m=limits.stop_distance_m,
        slow_distance_m=limits.slow_distance_m,
        allow_reverse=limits.allow_reverse,
        blind_speed_m_s=limits.blind_speed_m_s,
        bumper_stop=limits.bumper_stop,
    )
    fusion, pname = _fusion(src, data.get("fusion"), limits_spec)
    if fusion is not None:
        for msg in validate_spec(fusion):
            _relocate(src, msg, raw_limits)

    world: str | None = None
    if "world" in data and data["world"] is not None:
        w = data["world"]
        if not isinstance(w, str) or not w.strip():
            src.err(
                ("world",), f"world must be a built-in world name or a file path, got {_kind(w)}"
            )
        else:
            world = _check_world(src, w, base_dir or Path(doc.file).parent)
    elif robot.is_mock:
        world = "empty"

    seed_v = data.get("seed", 0)
    if isinstance(seed_v, bool) or not isinstance(seed_v, int) or seed_v < 0:
        src.err(("seed",), f"seed must be an integer >= 0, got {_kind(seed_v)}")
        seed_v = 0
    log_v = _text(src, ("log",), data.get("log"), allow_none=True)
    cap_v = _text(src, ("capture",), data.get("capture"), allow_none=True)

    if src.errors:
        raise MissionError(sorted(src.errors, key=_line_key))
    assert fusion is not None
    m = Mission(
        name=name, robot=robot, world=world, start=start, waypoints=waypoints, limits=limits,
        fusion=fusion, preset=pname, log=log_v, capture=cap_v, seed=seed_v, source=doc.file,
        overrides=tuple(applied),
    )
    return replace(m, data=mission_to_data(m))


def _line_key(msg: str) -> int:
    """Sort key: option errors first, then by line number."""
    m = re.match(r"^[^:]*:(\d+): ", msg)
    if msg.startswith("--"):
        return -1
    return int(m.group(1)) if m else 0


def _check_world(src: _Source, w: str, base_dir: Path) -> str | None:
    """Built-in world name, or the absolute path of an existing, valid world file."""
    from navfusion.sim import BUILTIN_WORLDS, check_world

    if w in BUILTIN_WORLDS:
        return w
    p = Path(w).expanduser()
    if not p.is_absolute():
        p = (base_dir / p).resolve()
    if not p.is_file():
        src.err(
            ("world",),
            f"no such world file {w!r} (looked for {p}; built-in worlds: "
            f"{', '.join(BUILTIN_WORLDS)})",
        )
        return None
    try:
        check_world(str(p))
    except YamlSourceError as exc:
        src.err(("world",), f"world file is invalid: {exc}")
        return None
    return str(p)


def _deepcopy(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _deepcopy(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_deepcopy(x) for x in v]
    return v


def load_mission(path: str | Path, **overrides: Any) -> Mission:
    """Load, merge and validate the mission file at ``path`` (or a built-in mission name).

    Keyword arguments are the overrides of :func:`mission_from_doc`.

    Raises:
        MissionError: every problem found (``file:line: message`` each). A YAML syntax error,
            YAML 1.1 trap or missing file is reported the same way.
    """
    s = str(path)
    try:
        if s in BUILTIN_MISSIONS and not Path(s).exists():
            doc = builtin_mission_doc(s)
            return mission_from_doc(doc, **overrides)
        doc = load_yaml(path)
    except YamlSourceError as exc:
        raise MissionError([str(exc)]) from None
    return mission_from_doc(doc, base_dir=Path(path).resolve().parent, **overrides)


def builtin_mission_doc(name: str) -> YamlDoc:
    """The packaged mission ``name`` (``paper``, ``corridor``, ``obstacles``), parsed."""
    if name not in BUILTIN_MISSIONS:
        raise YamlSourceError(
            name, None, f"no built-in mission {name!r} (known: {', '.join(BUILTIN_MISSIONS)})"
        )
    ref = resources.files("navfusion.data.missions").joinpath(f"{name}.yaml")
    return load_yaml_text(ref.read_text(encoding="utf-8"), f"<built-in mission {name}>")


# --------------------------------------------------------------------------- back to plain data


def _num_out(v: float) -> float | int:
    f = float(v)
    return int(f) if f.is_integer() and abs(f) < 1e15 else f


def mission_to_data(m: Mission) -> dict[str, Any]:
    """The mission in the file format, every default filled in (re-loadable: the loader
    accepts its own output). Used by ``--print-mission`` and the log header."""
    from navfusion.controllers import CONTROLLERS
    from navfusion.laws import LAWS

    fs = m.fusion
    ctrls: dict[str, Any] = {}
    for c in fs.controllers:
        info = CONTROLLERS[c.name]
        entry: dict[str, Any] = {}
        for g in info.gains:
            entry[g.name] = _num_out(c.gains.get(g.name, g.default))
        entry["enabled"] = c.enabled
        if c.priority is not None:
            entry["priority"] = c.priority
        entry["weight"] = _num_out(c.weight)
        entry["strength"] = _num_out(c.strength)
        law = LAWS[c.law.name]
        cov: dict[str, Any] = {"law": c.law.name}
        for p in law.params:
            cov[p.name] = _num_out(c.law.params.get(p.name, p.default))
        entry["covariance"] = cov
        ctrls[c.name] = entry
    lim = m.limits
    out: dict[str, Any] = {
        "mission": m.name,
        "robot": {"port": m.robot.port, "baud": m.robot.baud, "model": m.robot.model},
    }
    if m.world is not None:
        out["world"] = m.world
    out["start"] = {
        "x": _num_out(m.start.x), "y": _num_out(m.start.y),
        "heading_deg": _num_out(m.start.heading_deg),
    }
    wps = [
        {"x": _num_out(w.x), "y": _num_out(w.y), "tolerance": _num_out(w.tolerance_m)}
        for w in m.waypoints
    ]
    if len(wps) == 1:
        out["goal"] = wps[0]
    else:
        out["waypoints"] = wps
    out["limits"] = {
        "max_speed": _num_out(lim.max_speed_m_s),
        "max_turn_rate_deg": _num_out(lim.max_turn_rate_deg_s),
        "timeout_s": _num_out(lim.timeout_s),
        "stop_distance": _num_out(lim.stop_distance_m),
        "slow_distance": _num_out(lim.slow_distance_m),
        "blind_speed": _num_out(lim.blind_speed_m_s),
        "allow_reverse": lim.allow_reverse,
        "bumper_stop": lim.bumper_stop,
        "stall_abort_s": _num_out(lim.stall_abort_s),
    }
    out["fusion"] = {
        "method": fs.method,
        "preset": m.preset,
        "prior": fs.prior,
        "channels": fs.channels,
        "accel_v": _num_out(fs.accel_v_m_s2),
        "accel_w_deg": _num_out(round(math.degrees(fs.accel_w_rad_s2), 9)),
        "stale_sonar_s": _num_out(fs.stale_sonar_s),
        "controllers": ctrls,
    }
    out["log"] = m.log
    out["capture"] = m.capture
    out["seed"] = m.seed
    return out


def mission_yaml(m: Mission) -> str:
    """The merged mission as YAML text (``--print-mission``)."""
    import yaml

    head = f"# merged mission from {m.source}"
    if m.overrides:
        head += "\n# command-line overrides: " + " ".join(m.overrides)
    return head + "\n" + yaml.safe_dump(m.data, sort_keys=False, default_flow_style=None)
