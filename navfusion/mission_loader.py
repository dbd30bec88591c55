"""Read, merge and validate mission files; every problem is reported as ``file:line: message``.

Nothing here moves a robot: :func:`load_mission` either returns a complete
:class:`~navfusion.mission.Mission` or raises :class:`MissionError` listing every problem found
(unknown keys with the closest known key, wrong types, out-of-range values, unknown controller /
law / method names, missing or invalid world files, YAML 1.1 traps).

Each value is checked once. The mission's own sections (top level, ``robot``, ``start``, goal,
the mission-only ``limits``) by their field tables (:mod:`navfusion.mission`); everything that
ends up in the :class:`~navfusion.config.FusionSpec` (hard limits, method, controllers, gains,
laws and their parameters, priorities...) only by :func:`~navfusion.config.validate_spec`,
whose problems carry the path of the key in the file, mapped here to its line.

Command-line overrides (``--port``, ``--goal``, ``--law``, ``--fusion``, ``--preset``, ``--seed``,
``--log``, ``--capture``) are merged into the document before validation; an error in a value
that came from an option names the option instead of a line.

File format: ``docs/missions.md``.
"""

from __future__ import annotations

import copy
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Any

from navfusion.config import (
    FUSION_FIELDS,
    LIMIT_FIELDS,
    ControllerSpec,
    Field,
    FusionSpec,
    LawSpec,
    LimitsSpec,
    closest,
    describe,
    problem_text,
    validate_spec,
)
from navfusion.mission import (
    DEFAULT_TOLERANCE_M,
    GOAL_FIELDS,
    MISSION_LIMIT_FIELDS,
    ROBOT_FIELDS,
    START_FIELDS,
    TOP_FIELDS,
    Mission,
    MissionLimits,
    RobotSettings,
    StartPose,
    Waypoint,
)
from p2dx.yamlsource import PathKey, YamlDoc, YamlSourceError, load_yaml, load_yaml_text

BUILTIN_MISSIONS: tuple[str, ...] = ("paper", "corridor", "obstacles")
"""Missions shipped as package data (``navfusion/data/missions/<name>.yaml``)."""

_TOP_KEYS = (
    "mission", "robot", "world", "start", "goal", "waypoints", "limits", "fusion", "log",
    "capture", "seed",
    "meta",  # free-form provenance, not used to run (`navfusion worlds`: family, shortest_path_m)
)
_ALL_LIMIT_FIELDS = LIMIT_FIELDS + MISSION_LIMIT_FIELDS
_FUSION_KEYS = ("method", "preset", "prior", "channels", *(f.key for f in FUSION_FIELDS),
                "controllers")
_CONTROLLER_KEYS = ("covariance", "enabled", "priority", "weight", "strength")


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
    """Collects problems, each at ``file:line`` of its path (or the option it came from)."""

    def __init__(self, doc: YamlDoc) -> None:
        self.doc = doc
        self.options: dict[PathKey, str] = {}
        self._found: list[tuple[int, str]] = []  # (sort key: -1 option, else line), text

    def where(self, path: PathKey) -> tuple[int, str]:
        for n in range(len(path), 0, -1):
            opt = self.options.get(tuple(path[:n]))
            if opt is not None:
                return -1, opt
        line = self.doc.line_of(path)
        return (line, f"{self.doc.file}:{line}") if line is not None else (0, self.doc.file)

    def err(self, path: PathKey, message: str, *, named: bool = True) -> None:
        """A problem at ``path``; ``named`` prefixes the message with the dotted path."""
        key, where = self.where(path)
        self._found.append((key, f"{where}: {problem_text(path, message) if named else message}"))

    @property
    def errors(self) -> list[str]:
        """Every problem, options first, then by line (stable)."""
        return [text for _, text in sorted(self._found, key=lambda f: f[0])]


def _mapping(
    src: _Source, path: PathKey, v: Any, what: str, known: Sequence[str] | None = None
) -> dict | None:
    """``v`` as a mapping ({} for null), its unknown keys reported; None if not a mapping."""
    if v is None:
        return {}
    if not isinstance(v, dict):
        src.err(path, f"{what} must be a mapping (key: value), got {describe(v)}", named=False)
        return None
    for k in v if known is not None else ():
        if k not in known:
            src.err((*path, k), f"unknown key {k!r} in {what}{closest(k, known)} "
                    f"(known: {', '.join(known)})", named=False)
    return v


def _fill(
    src: _Source, path: PathKey, m: Mapping, fields: Sequence[Field], check: bool = True
) -> dict[str, Any]:
    """Keyword arguments of a dataclass from the keys of ``m`` that ``fields`` name, converted
    to their attributes' units. With ``check``, a bad value is reported and left out (its
    default stays); without, it goes through as is, for :func:`validate_spec` to report."""
    kw: dict[str, Any] = {}
    for f in fields:
        if f.key in m:
            problem = f.check(m[f.key]) if check else None
            if problem:
                src.err((*path, f.key), problem)
            else:
                kw[f.attr] = f.to_attr(m[f.key])
    return kw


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
    if goals:
        g = data.pop("goal", None)
        tol = g.get("tolerance", DEFAULT_TOLERANCE_M) if isinstance(g, dict) else None
        tol = DEFAULT_TOLERANCE_M if tol is None else tol
        data["waypoints"] = [None] * len(goals)
        for i, o in enumerate(goals):
            wp = {"x": o.x, "y": o.y, "tolerance": tol if o.tolerance_m is None else o.tolerance_m}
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
    for key, value in (("seed", seed), ("log", log), ("capture", capture)):
        if value is not None:
            put(data, (key,), value, f"--{key} {value}")
    return applied


def _preset_or_none(name: Any) -> FusionSpec | None:
    from navfusion.presets import preset

    try:
        return preset(name) if isinstance(name, str) else None
    except ValueError:
        return None


# --------------------------------------------------------------------------- sections


def _keys(fields: Sequence[Field]) -> list[str]:
    return [f.key for f in fields]


def _robot(src: _Source, d: Any) -> RobotSettings:
    from p2dx.params import known_models

    m = _mapping(src, ("robot",), d, "robot", _keys(ROBOT_FIELDS)) or {}
    kw = _fill(src, ("robot",), m, ROBOT_FIELDS)
    if "model" in kw:
        model, models = kw["model"].strip().lower(), known_models()
        if model in models:
            kw["model"] = model
        else:
            src.err(("robot", "model"), f"unknown robot model {kw.pop('model')!r}"
                    f"{closest(model, models)} (known: {', '.join(models)})", named=False)
    return RobotSettings(**kw)


def _waypoint(src: _Source, path: PathKey, d: Any) -> Waypoint | None:
    if isinstance(d, list):
        if len(d) not in (2, 3):
            src.err(path, f"must be [x, y] or [x, y, tolerance] (m), got {d!r}")
            return None
        d = dict(zip(_keys(GOAL_FIELDS), d, strict=False))
    what = ".".join(map(str, path))
    m = _mapping(src, path, d, what, _keys(GOAL_FIELDS))
    if m is None:
        return None
    missing = [k for k in ("x", "y") if k not in m]
    for k in missing:
        src.err(path, f"{what} needs {k!r} (m)", named=False)
    n = len(src.errors)
    kw = _fill(src, path, m, GOAL_FIELDS)
    return Waypoint(**kw) if not missing and len(src.errors) == n else None


def _waypoints(src: _Source, data: dict) -> tuple[Waypoint, ...]:
    has_goal, has_wps = "goal" in data, "waypoints" in data
    if has_goal and has_wps:
        src.err(("waypoints",), "give either goal or waypoints, not both", named=False)
        return ()
    if not has_goal and not has_wps:
        src.err((), "the mission needs a goal {x, y, tolerance} or a list of waypoints")
        return ()
    if has_goal:
        wp = _waypoint(src, ("goal",), data["goal"])
        return (wp,) if wp else ()
    wps = data["waypoints"]
    if not isinstance(wps, list) or not wps:
        src.err(("waypoints",), f"must be a non-empty list, got {describe(wps)}")
        return ()
    return tuple(w for i, x in enumerate(wps) if (w := _waypoint(src, ("waypoints", i), x)))


def _limits(src: _Source, d: Any) -> MissionLimits:
    m = _mapping(src, ("limits",), d, "limits", _keys(_ALL_LIMIT_FIELDS)) or {}
    hard = LimitsSpec(**_fill(src, ("limits",), m, LIMIT_FIELDS, check=False))
    return MissionLimits(hard, **_fill(src, ("limits",), m, MISSION_LIMIT_FIELDS))


def _controller(
    src: _Source, name: Any, d: Any, base: ControllerSpec | None
) -> ControllerSpec | None:
    """One controller entry merged over the preset's spec ``base``: law parameters are merged
    only if the law stays the preset's; keys other than :data:`_CONTROLLER_KEYS` are gains."""
    from navfusion.controllers import CONTROLLERS

    path = ("fusion", "controllers", name)
    m = _mapping(src, path, d, f"controller {name!r}")
    if m is None:
        return None
    if base is None:
        info = CONTROLLERS.get(name)
        base = ControllerSpec(name, LawSpec(info.default_law if info else ""))
    law = base.law
    if "covariance" in m:
        cov = _mapping(src, (*path, "covariance"), m["covariance"], f"{name}.covariance")
        if cov is None:
            return None
        lname = cov.get("law", law.name)
        params = {k: v for k, v in cov.items() if k != "law"}
        law = LawSpec(lname, {**law.params, **params} if lname == law.name else params)
    gains = {**base.gains, **{k: v for k, v in m.items() if k not in _CONTROLLER_KEYS}}
    other = {k: m[k] for k in _CONTROLLER_KEYS[1:] if k in m}
    return replace(base, law=law, gains=gains, **other)


def _fusion(src: _Source, d: Any, limits: LimitsSpec) -> tuple[FusionSpec | None, str]:
    """The fusion spec (values unchecked: :func:`validate_spec` does that) and preset name."""
    from navfusion.presets import PRESETS, preset

    m = _mapping(src, ("fusion",), d, "fusion", _FUSION_KEYS)
    if m is None:
        return None, "default"
    pname = m.get("preset", "default")
    if not isinstance(pname, str) or pname not in PRESETS:
        src.err(("fusion", "preset"), f"unknown fusion preset {pname!r}{closest(pname, PRESETS)}"
                f" (known: {', '.join(PRESETS)})", named=False)
        return None, "default"
    base = preset(pname)
    kw = {k: m[k] for k in ("method", "prior", "channels") if k in m}
    kw.update(_fill(src, ("fusion",), m, FUSION_FIELDS, check=False))
    if m.get("controllers") is not None:
        cm = _mapping(src, ("fusion", "controllers"), m["controllers"], "fusion.controllers")
        if cm is None:
            return None, pname
        by_name = {c.name: c for c in base.controllers}
        ctrls = [_controller(src, k, v, by_name.get(k)) for k, v in cm.items()]
        if None in ctrls:
            return None, pname
        kw["controllers"] = tuple(ctrls)
    return replace(base, limits=limits, **kw), pname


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
    from navfusion.presets import preset as preset_spec

    src = _Source(doc)
    if doc.data is None:
        raise MissionError([f"{doc.file}: the mission file is empty"])
    if not isinstance(doc.data, dict):
        raise MissionError([f"{src.where(())[1]}: a mission must be a mapping of keys, got "
                            f"{describe(doc.data)}"])
    data = copy.deepcopy(doc.data)
    applied = _apply_overrides(
        src, data, port=port, goals=goals, laws=laws, fusion_method=fusion_method, seed=seed,
        log=log, capture=capture, preset=preset,
    )
    _mapping(src, (), data, "the mission", _TOP_KEYS)
    if data.get("meta") is not None and not isinstance(data["meta"], dict):  # provenance only
        src.err(("meta",), f"must be a mapping (provenance), got {describe(data['meta'])}")
    top = _fill(src, (), data, TOP_FIELDS)
    robot = _robot(src, data.get("robot"))
    start_m = _mapping(src, ("start",), data.get("start"), "start", _keys(START_FIELDS)) or {}
    start = StartPose(**_fill(src, ("start",), start_m, START_FIELDS))
    waypoints = _waypoints(src, data)
    limits = _limits(src, data.get("limits"))
    fusion, pname = _fusion(src, data.get("fusion"), limits.hard)
    # a broken fusion section still gets its hard limits checked
    checked = fusion or replace(preset_spec("default"), limits=limits.hard)
    for path, message in validate_spec(checked):
        if fusion is not None or path[0] == "limits":
            src.err(path, message)

    world: str | None = "empty" if robot.is_mock else None
    if data.get("world") is not None:
        w = data["world"]
        if not isinstance(w, str) or not w.strip():
            src.err(("world",), f"must be a built-in world name or a file path, got "
                    f"{describe(w)}")
        else:
            world = _check_world(src, w, base_dir or Path(doc.file).parent)

    if src.errors:
        raise MissionError(src.errors)
    assert fusion is not None
    m = Mission(
        **{"name": Path(doc.file).stem, **top}, robot=robot, world=world, start=start,
        waypoints=waypoints, limits=limits, fusion=fusion, preset=pname, source=doc.file,
        overrides=tuple(applied),
    )
    return replace(m, data=mission_to_data(m))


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
            named=False,
        )
        return None
    try:
        check_world(str(p))
    except YamlSourceError as exc:
        for e in exc.errors:
            src.err(("world",), f"world file is invalid: {e}", named=False)
        return None
    return str(p)


def load_mission(path: str | Path, **overrides: Any) -> Mission:
    """Load, merge and validate the mission file at ``path`` (or a built-in mission name).

    Keyword arguments are the overrides of :func:`mission_from_doc`.

    Raises:
        MissionError: every problem found (``file:line: message`` each). A missing file, a
            YAML syntax error or every YAML 1.1 trap / duplicate key is reported the same way
            (the file's values are then not checked).
    """
    s = str(path)
    try:
        if s in BUILTIN_MISSIONS and not Path(s).exists():
            doc = builtin_mission_doc(s)
            return mission_from_doc(doc, **overrides)
        doc = load_yaml(path)
    except YamlSourceError as exc:
        raise MissionError([str(e) for e in exc.errors]) from None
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


def _out(v: Any) -> Any:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return v
    f = float(v)
    return int(f) if f.is_integer() and abs(f) < 1e15 else f


def _section_data(obj: Any, fields: Sequence[Field]) -> dict[str, Any]:
    return {f.key: _out(f.from_attr(getattr(obj, f.attr))) for f in fields}


def mission_to_data(m: Mission) -> dict[str, Any]:
    """The mission in the file format, every default filled in (re-loadable: the loader
    accepts its own output). Used by ``--print-mission`` and the log header."""
    from navfusion.controllers import CONTROLLERS
    from navfusion.laws import LAWS

    fs = m.fusion
    ctrls: dict[str, Any] = {}
    for c in fs.controllers:
        entry: dict[str, Any] = {
            g.name: _out(c.gains.get(g.name, g.default)) for g in CONTROLLERS[c.name].gains
        }
        entry["enabled"] = c.enabled
        if c.priority is not None:
            entry["priority"] = c.priority
        entry["weight"] = _out(c.weight)
        entry["strength"] = _out(c.strength)
        entry["covariance"] = {"law": c.law.name} | {
            p.name: _out(c.law.params.get(p.name, p.default)) for p in LAWS[c.law.name].params
        }
        ctrls[c.name] = entry
    out: dict[str, Any] = {"mission": m.name, "robot": _section_data(m.robot, ROBOT_FIELDS)}
    if m.world is not None:
        out["world"] = m.world
    out["start"] = _section_data(m.start, START_FIELDS)
    wps = [_section_data(w, GOAL_FIELDS) for w in m.waypoints]
    if len(wps) == 1:
        out["goal"] = wps[0]
    else:
        out["waypoints"] = wps
    out["limits"] = _section_data(m.limits.hard, LIMIT_FIELDS) | _section_data(
        m.limits, MISSION_LIMIT_FIELDS
    )
    out["fusion"] = {
        "method": fs.method, "preset": m.preset, "prior": fs.prior, "channels": fs.channels,
        **_section_data(fs, FUSION_FIELDS), "controllers": ctrls,
    }
    out |= {f.key: getattr(m, f.attr) for f in TOP_FIELDS[1:]}
    return out


def _type_text(f: Field) -> str:
    if f.choices:
        kind = ", ".join(map(str, f.choices))
    else:
        kind = {"number": "number", "int": "integer", "bool": "true/false"}.get(f.kind, f.kind)
    if f.nullable:
        kind += " or null"
    parts = [kind, f.unit] if f.unit else [kind]
    if f.kind in ("number", "int") and not f.choices and (f.lo, f.hi) != (-math.inf, math.inf):
        lb = "(" if f.lo_open else "["
        parts.append(f"{lb}{f.lo:g}, {f.hi:g}]" if f.hi != math.inf else f">= {f.lo:g}")
    return ", ".join(parts)


def reference_rows() -> list[str]:
    """The reference table rows of docs/missions.md for the field-table keys (key, type, unit
    and range, default, meaning), generated from the tables and the dataclasses' defaults."""
    rows = []
    for prefix, fields, default in (
        ("robot", ROBOT_FIELDS, RobotSettings()), ("start", START_FIELDS, StartPose()),
        ("goal", GOAL_FIELDS, Waypoint(0.0, 0.0)), ("limits", LIMIT_FIELDS, LimitsSpec()),
        ("limits", MISSION_LIMIT_FIELDS, MissionLimits()), ("fusion", FUSION_FIELDS, FusionSpec()),
    ):
        for f in fields:
            d = _out(f.from_attr(getattr(default, f.attr)))
            if prefix == "goal" and f.key in ("x", "y"):
                d = "required"
            elif isinstance(d, (bool, str)):
                d = str(d).lower() if isinstance(d, bool) else f"`{d}`"
            rows.append(f"| `{prefix}.{f.key}` | {_type_text(f)} | {d} | {f.doc} |")
    return rows


def mission_yaml(m: Mission) -> str:
    """The merged mission as YAML text (``--print-mission``)."""
    import yaml

    head = f"# merged mission from {m.source}"
    if m.overrides:
        head += "\n# command-line overrides: " + " ".join(m.overrides)
    return head + "\n" + yaml.safe_dump(m.data, sort_keys=False, default_flow_style=None)
