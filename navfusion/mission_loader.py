"""Read, merge and validate mission files; every problem is reported as ``file:line: message``.

Nothing here moves a robot: :func:`load_mission` either returns a complete
:class:`~navfusion.mission.Mission` or raises :class:`MissionError` listing every problem found
(unknown keys with the closest known key, wrong types, out-of-range values, unknown controller /
law / method names, missing or invalid world files, YAML 1.1 traps).

Each value is checked once. The mission's own sections (top level, ``robot``, ``start``, goal,
the mission-only ``limits``) by their field tables (:mod:`navfusion.mission`); everything that
ends up in the :class:`~navfusion.spec.FusionSpec` (hard limits, method, controllers, gains,
laws and their parameters, priorities...) only by :func:`~navfusion.validate.validate_spec`,
whose problems carry the path of the key in the file, mapped here to its line.

Command-line overrides (``--port``, ``--goal``, ``--law``, ``--fusion``, ``--preset``, ``--seed``,
``--log``, ``--capture``) are merged into the document before validation
(:mod:`navfusion.overrides`); an error in a value that came from an option names the option
instead of a line. Locating problems is :mod:`navfusion.mission_errors`, the way back to plain
data :mod:`navfusion.mission_dump`, world files :mod:`navfusion.worlds` (this module re-exports
their public names). Validation never imports the simulator.

File format: ``docs/missions.md``.
"""

from __future__ import annotations

import copy
import math
import re
from collections.abc import Sequence
from dataclasses import replace
from importlib import resources
from pathlib import Path
from typing import Any

from navfusion.controllers import CONTROLLERS
from navfusion.fields import Field, closest, describe
from navfusion.laws import LAWS
from navfusion.mission import (
    AUTO_MODEL,
    GOAL_FIELDS,
    LOCALISE_CHOICES,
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
from navfusion.mission_dump import mission_to_data, mission_yaml, reference_rows
from navfusion.mission_errors import MissionError, ProblemLog, fill, mapping_of
from navfusion.overrides import (
    GoalOption,
    LawOption,
    PoseOption,
    apply_overrides,
    parse_goal,
    parse_law,
)
from navfusion.presets import PRESETS
from navfusion.presets import preset as preset_spec
from navfusion.sources.camera_config import check_camera, parse_camera
from navfusion.sources.can_config import check_can_law, check_can_layout, parse_can
from navfusion.spec import (
    FUSION_FIELDS,
    LIMIT_FIELDS,
    ControllerSpec,
    FusionSpec,
    LawSpec,
    LimitsSpec,
)
from navfusion.validate import validate_spec
from navfusion.worlds import builtin_worlds, check_world_file
from p2dx.params import known_models
from p2dx.yamlsource import (
    PathKey,
    YamlDoc,
    YamlSourceError,
    load_yaml,
    load_yaml_text,
    name_problem,
    shown_name,
)

__all__ = [  # the names below moved to their own modules and stay importable from here
    "BUILTIN_MISSIONS", "GoalOption", "LawOption", "MissionError", "builtin_mission_doc",
    "load_mission", "mission_from_doc", "mission_to_data", "mission_yaml", "parse_goal",
    "parse_law", "reference_rows",
]

BUILTIN_MISSIONS: tuple[str, ...] = ("paper", "corridor", "obstacles", "office")
"""Missions shipped as package data (``navfusion/data/missions/<name>.yaml``)."""

_TOP_KEYS = (
    "mission", "robot", "world", "map", "start", "goal", "waypoints", "limits", "fusion", "log",
    "capture", "seed", "can", "localise", "camera",
    "meta",  # free-form provenance, not used to run (`navfusion worlds`: family, shortest_path_m)
)
_ALL_LIMIT_FIELDS = LIMIT_FIELDS + MISSION_LIMIT_FIELDS
_FUSION_KEYS = ("method", "preset", "prior", "channels", *(f.key for f in FUSION_FIELDS),
                "controllers")
_CONTROLLER_KEYS = ("covariance", "enabled", "priority", "weight", "strength")


_QUOTED = re.compile(r"'[^']*'|\"[^\"]*\"")


def _keys(fields: Sequence[Field]) -> list[str]:
    return [f.key for f in fields]


def _robot(src: ProblemLog, d: Any) -> RobotSettings:
    m = mapping_of(src, ("robot",), d, "robot", _keys(ROBOT_FIELDS)) or {}
    kw = fill(src, ("robot",), m, ROBOT_FIELDS)
    if "model" in kw:
        model, models = kw["model"].strip().lower(), known_models()
        if model in models or model == AUTO_MODEL:
            kw["model"] = model
        else:
            src.err(("robot", "model"), f"unknown robot model {kw.pop('model')!r}"
                    f"{closest(model, models)} (known: {AUTO_MODEL}, {', '.join(models)})",
                    named=False)
    return RobotSettings(**kw)


Places = dict[str, Any]
"""Named places of the mission's map (:meth:`firmware_mock.aria_map.AriaMap.places`)."""

_UNCHECKED: Places = {}
"""The places of a map that failed to load (its problems are reported once, at ``map:``)."""


def _place(
    src: ProblemLog, path: PathKey, d: Any, places: Places | None
) -> Waypoint | None:
    """A goal by name: ``room1`` or ``{name: room1, tolerance: 0.3}``."""
    m = d if isinstance(d, dict) else {"name": d}
    what = ".".join(map(str, path))
    if mapping_of(src, path, m, what, ["name", "tolerance"]) is None:
        return None
    name = m["name"]
    if places is _UNCHECKED:
        return None
    if not isinstance(name, str) or not name.strip():
        src.err(path, f"{what}: a place name must be text, got {describe(name)}", named=False)
        return None
    if places is None:
        src.err(path, f"{what} names the place {name!r}, but the mission has no map "
                f"(add map: FILE.map)", named=False)
        return None
    if name not in places:
        known = list(places)
        src.err(path, f"unknown place {name!r}{closest(name, known)} (places of the map: "
                f"{', '.join(known) or 'none'})", named=False)
        return None
    n = len(src.errors)
    kw = fill(src, path, {k: v for k, v in m.items() if k == "tolerance"}, GOAL_FIELDS)
    p = places[name]
    return Waypoint(p.x, p.y, name=name, **kw) if len(src.errors) == n else None


def _waypoint(
    src: ProblemLog, path: PathKey, d: Any, places: Places | None = None
) -> Waypoint | None:
    if isinstance(d, str) or (isinstance(d, dict) and "name" in d):
        return _place(src, path, d, places)
    if isinstance(d, list):
        if len(d) not in (2, 3):
            src.err(path, f"must be [x, y] or [x, y, tolerance] (m), got {d!r}")
            return None
        d = dict(zip(_keys(GOAL_FIELDS), d, strict=False))
    what = ".".join(map(str, path))
    m = mapping_of(src, path, d, what, _keys(GOAL_FIELDS))
    if m is None:
        return None
    missing = [k for k in ("x", "y") if k not in m]
    for k in missing:
        src.err(path, f"{what} needs {k!r} (m)", named=False)
    n = len(src.errors)
    kw = fill(src, path, m, GOAL_FIELDS)
    return Waypoint(**kw) if not missing and len(src.errors) == n else None


def _waypoints(src: ProblemLog, data: dict, places: Places | None) -> tuple[Waypoint, ...]:
    has_goal, has_wps = "goal" in data, "waypoints" in data
    if has_goal and has_wps:
        src.err(("waypoints",), "give either goal or waypoints, not both", named=False)
        return ()
    if not has_goal and not has_wps:
        src.err((), "the mission needs a goal {x, y, tolerance} or a list of waypoints")
        return ()
    if has_goal:
        wp = _waypoint(src, ("goal",), data["goal"], places)
        return (wp,) if wp else ()
    wps = data["waypoints"]
    if not isinstance(wps, list) or not wps:
        src.err(("waypoints",), f"must be a non-empty list, got {describe(wps)}")
        return ()
    return tuple(w for i, x in enumerate(wps)
                 if (w := _waypoint(src, ("waypoints", i), x, places)))


def _preset_limits(fusion: Any) -> LimitsSpec:
    """The fusion preset's hard limits: what a mission's ``limits:`` keys override (the
    default preset's for a missing or unknown name; :func:`_fusion` reports the latter)."""
    name = fusion.get("preset", "default") if isinstance(fusion, dict) else "default"
    return preset_spec(name if isinstance(name, str) and name in PRESETS else "default").limits


def _limits(src: ProblemLog, d: Any, base: LimitsSpec) -> MissionLimits:
    m = mapping_of(src, ("limits",), d, "limits", _keys(_ALL_LIMIT_FIELDS)) or {}
    hard = replace(base, **fill(src, ("limits",), m, LIMIT_FIELDS, check=False))
    return MissionLimits(hard, **fill(src, ("limits",), m, MISSION_LIMIT_FIELDS))


def _controller(
    src: ProblemLog, name: Any, d: Any, base: ControllerSpec | None
) -> ControllerSpec | None:
    """One controller entry merged over the preset's spec ``base``: law parameters are merged
    only if the law stays the preset's; keys other than :data:`_CONTROLLER_KEYS` are gains."""
    path = ("fusion", "controllers", name)
    m = mapping_of(src, path, d, f"controller {name!r}")
    if m is None:
        return None
    if base is None:
        info = CONTROLLERS.get(name)
        base = ControllerSpec(name, LawSpec(info.default_law if info else ""))
    law = base.law
    if "covariance" in m:
        cov = mapping_of(src, (*path, "covariance"), m["covariance"], f"{name}.covariance")
        if cov is None:
            return None
        lname = cov.get("law", law.name)
        info = LAWS.get(lname) if isinstance(lname, str) else None
        data_keys = info.data_keys if info is not None else ()
        params = {k: v for k, v in cov.items() if k != "law" and k not in data_keys}
        data = {k: v for k, v in cov.items() if k in data_keys}
        same = lname == law.name
        law = LawSpec(lname, {**law.params, **params} if same else params,
                      {**law.data, **data} if same else data)
    gains = {**base.gains, **{k: v for k, v in m.items() if k not in _CONTROLLER_KEYS}}
    other = {k: m[k] for k in _CONTROLLER_KEYS[1:] if k in m}
    return replace(base, law=law, gains=gains, **other)


def _fusion(src: ProblemLog, d: Any, limits: LimitsSpec) -> tuple[FusionSpec | None, str]:
    """The fusion spec (values unchecked: :func:`validate_spec` does that) and preset name."""
    m = mapping_of(src, ("fusion",), d, "fusion", _FUSION_KEYS)
    if m is None:
        return None, "default"
    pname = m.get("preset", "default")
    if not isinstance(pname, str) or pname not in PRESETS:
        src.err(("fusion", "preset"), f"unknown fusion preset {pname!r}{closest(pname, PRESETS)}"
                f" (known: {', '.join(PRESETS)})", named=False)
        return None, "default"
    base = preset_spec(pname)
    kw = {k: m[k] for k in ("method", "prior", "channels") if k in m}
    kw.update(fill(src, ("fusion",), m, FUSION_FIELDS, check=False))
    if m.get("controllers") is not None:
        cm = mapping_of(src, ("fusion", "controllers"), m["controllers"], "fusion.controllers")
        if cm is None:
            return None, pname
        by_name = {c.name: c for c in base.controllers}
        ctrls = [_controller(src, k, v, by_name.get(k)) for k, v in cm.items()]
        if None in ctrls:
            return None, pname
        kw["controllers"] = tuple(ctrls)
    return replace(base, limits=limits, **kw), pname


def _world(src: ProblemLog, w: str, base_dir: Path) -> str | None:
    """Built-in world name, or the absolute path of an existing, valid world file."""
    builtin = builtin_worlds()
    if w in builtin:
        return w
    bad = name_problem(w)
    if bad:
        src.err(("world",), f"world: {bad}", named=False)
        return None
    p = Path(w).expanduser()
    if not p.is_absolute():
        p = base_dir / p
    try:
        p = p.resolve()
        exists = p.exists()
    except (OSError, RuntimeError) as exc:  # a symlink loop, a name the OS refuses
        src.err(("world",), f"world: cannot use {shown_name(w)!r}: {exc.__class__.__name__}",
                named=False)
        return None
    if not exists:
        src.err(
            ("world",),
            f"no such world file {shown_name(w)!r} (looked for {shown_name(str(p))}; built-in "
            f"worlds: {', '.join(builtin)})",
            named=False,
        )
        return None
    try:
        check_world_file(p)
    except YamlSourceError as exc:
        for e in exc.errors:
            text = str(e)
            if e.trap or e.message.startswith(("YAML", "duplicate key", "control character")):
                # these quote the world file's own text: masked, it is not the mission's
                text = text[: len(text) - len(e.message)] + _QUOTED.sub("'...'", e.message)
            src.err(("world",), f"world file is invalid: {text}", named=False)
        return None
    return str(p)


def _output_path(src: ProblemLog, key: str, value: Any, base_dir: Path | None) -> Any:
    """A ``log:`` / ``capture:`` path of the file, made relative to the mission's folder (a
    command-line ``--log`` stays relative to the current directory)."""
    if not isinstance(value, str) or not value.strip():
        return value  # the field check reports it
    bad = name_problem(value)
    if bad:
        src.err((key,), bad)
        return None
    if base_dir is None or (key,) in src.options:
        return value
    p = Path(value).expanduser()
    return str(p if p.is_absolute() else base_dir / p)


def _map(src: ProblemLog, ref: Any, base_dir: Path) -> tuple[str | None, Any]:
    """The mission's ``map:``: (absolute path, parsed map) or (None, None) after reporting
    why not. A built-in map name (``office``) or a file, relative to the mission file."""
    from firmware_mock.aria_map import BUILTIN_MAPS, load_map, map_path

    if not isinstance(ref, str) or not ref.strip():
        src.err(("map",), f"must be a .map file or a built-in map ({', '.join(BUILTIN_MAPS)}), "
                f"got {describe(ref)}", named=False)
        return None, None
    bad = name_problem(ref)
    if bad:  # a NUL or an over-long name would crash the path calls below
        src.err(("map",), f"map: {bad}", named=False)
        return None, None
    p = map_path(ref)
    try:
        if ref not in BUILTIN_MAPS and not p.is_absolute():
            p = (base_dir / p).resolve()
        amap = load_map(p)
    except (OSError, RuntimeError) as exc:
        src.err(("map",), f"map: cannot use {shown_name(ref)!r}: {exc.__class__.__name__}",
                named=False)
        return None, None
    except YamlSourceError as exc:
        for e in exc.errors:
            text = str(e)
            if e.message.startswith("not an ARIA map"):  # then it quotes another file's text
                text = text[: len(text) - len(e.message)] + _QUOTED.sub("'...'", e.message)
            src.err(("map",), f"map file is invalid: {text}", named=False)
        return None, None
    return str(p), amap


def _localise(src: ProblemLog, value: Any, has_map: bool) -> str:
    """The mission's ``localise:`` checked: ``mcl`` needs a map; default ``mcl`` with a map
    (the pose drifts without it), ``odometry`` without."""
    if value is None:
        return "mcl" if has_map else "odometry"
    if value not in LOCALISE_CHOICES:
        src.err(("localise",), f"must be one of {', '.join(LOCALISE_CHOICES)}, got "
                f"{describe(value)}")
        return "odometry"
    if value == "mcl" and not has_map:
        src.err(("localise",), "mcl needs the mission's map to localise on "
                "(add map: FILE.map, or localise: odometry)")
    return str(value)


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
    model: str | None = None,
    localise: str | None = None,
    pose: PoseOption | None = None,
) -> Mission:
    """Validate a parsed mission document (plus command-line overrides) into a Mission.

    Args:
        doc: the parsed file (:func:`p2dx.yamlsource.load_yaml`).
        base_dir: directory that relative world, ``log:`` and ``capture:`` paths are relative
            to (default: the file's for the world; the current directory for the outputs).
        port, goals, laws, fusion_method, seed, log, capture, preset, model, localise, pose:
            command-line overrides (``preset`` replaces the file's controller list by the
            preset's; ``pose`` the whole ``start:``).

    Raises:
        MissionError: every problem found, each ``file:line: message`` (or ``--option: ...``).
    """
    src = ProblemLog(doc)
    if doc.data is None:
        raise MissionError([f"{doc.file}: the mission file is empty"])
    if not isinstance(doc.data, dict):
        raise MissionError([f"{src.where(())[1]}: a mission must be a mapping of keys, got "
                            f"{describe(doc.data)}"])
    data = copy.deepcopy(doc.data)
    applied = apply_overrides(
        src, data, port=port, goals=goals, laws=laws, fusion_method=fusion_method, seed=seed,
        log=log, capture=capture, preset=preset, model=model, localise=localise, pose=pose,
    )
    mapping_of(src, (), data, "the mission", _TOP_KEYS)
    if data.get("meta") is not None and not isinstance(data["meta"], dict):  # provenance only
        src.err(("meta",), f"must be a mapping (provenance), got {describe(data['meta'])}")
    top = fill(src, (), data, TOP_FIELDS)
    for key in ("log", "capture"):
        if top.get(key) is not None:
            top[key] = _output_path(src, key, top[key], base_dir)
    robot = _robot(src, data.get("robot"))
    map_file, amap = None, None
    if data.get("map") is not None:
        # with a world too, the world is what the mock simulates and the map what the robot
        # knows (names, the planner): a chair the map does not show, for instance
        map_file, amap = _map(src, data["map"], base_dir or Path(doc.file).parent)
    start_m = mapping_of(src, ("start",), data.get("start"), "start", _keys(START_FIELDS)) or {}
    start = StartPose(**fill(src, ("start",), start_m, START_FIELDS))
    if amap is not None and data.get("start") is None and amap.home_pose() is not None:
        hx, hy, hth = amap.home_pose()
        start = StartPose(hx, hy, math.degrees(hth))  # the map's home, as MobileSim does
    places = amap.places() if amap is not None else None
    if data.get("map") is not None and amap is None:
        places = _UNCHECKED  # a broken map: its problem is reported, names are not checked
    waypoints = _waypoints(src, data, places)
    limits = _limits(src, data.get("limits"), _preset_limits(data.get("fusion")))
    fusion, pname = _fusion(src, data.get("fusion"), limits.hard)
    # a broken fusion section still gets its hard limits checked
    checked = fusion or replace(preset_spec("default"), limits=limits.hard)
    for path, message in validate_spec(checked):
        if fusion is not None or path[0] == "limits":
            src.err(path, message)

    world: str | None = "empty" if robot.is_mock else None
    if map_file is not None and data.get("world") is None:
        world = map_file
    elif data.get("world") is not None:
        w = data["world"]
        if not isinstance(w, str) or not w.strip():
            src.err(("world",), f"must be a built-in world name or a file path, got "
                    f"{describe(w)}")
        else:
            world = _world(src, w, base_dir or Path(doc.file).parent.resolve())

    can = parse_can(src, data.get("can"), base_dir or Path(doc.file).parent)
    if can is not None:
        check_can_law(src, can)
        if not src.errors:
            check_can_layout(src, can)

    localise = _localise(src, data.get("localise"), data.get("map") is not None)
    camera = parse_camera(src, data.get("camera"))
    if fusion is not None:
        check_camera(src, camera, any(c.name == "flow" and c.enabled for c in fusion.controllers))

    if src.errors:
        raise MissionError(src.errors)
    assert fusion is not None
    m = Mission(
        **{"name": Path(doc.file).stem, **top}, robot=robot, world=world, start=start,
        waypoints=waypoints, limits=limits, fusion=fusion, preset=pname, source=doc.file,
        overrides=tuple(applied), can=can, map=map_file, localise=localise, camera=camera,
    )
    return replace(m, data=mission_to_data(m))


def load_mission(path: str | Path, **overrides: Any) -> Mission:
    """Load, merge and validate the mission file at ``path`` (or a built-in mission name).

    Keyword arguments are the overrides of :func:`mission_from_doc`.

    Raises:
        MissionError: every problem found (``file:line: message`` each). A missing file or a
            YAML syntax error is reported alone; YAML 1.1 traps and duplicate keys are reported
            together with every other problem of the file.
    """
    s = str(path)
    try:
        if s in BUILTIN_MISSIONS and not Path(s).exists():
            doc = builtin_mission_doc(s)
            return mission_from_doc(doc, **overrides)
        doc = load_yaml(path, keep_going=True)
    except YamlSourceError as exc:
        errors = [str(e) for e in exc.errors]
        if exc.message == "file not found" and "/" not in s:
            hint = closest(s.removesuffix(".yaml").lower(), BUILTIN_MISSIONS)
            if hint:
                errors[0] += hint.replace("did you mean", "did you mean the built-in mission")
        raise MissionError(errors) from None
    return mission_from_doc(doc, base_dir=Path(path).resolve().parent, **overrides)


def builtin_mission_doc(name: str) -> YamlDoc:
    """The packaged mission ``name`` (``paper``, ``corridor``, ``obstacles``), parsed."""
    if name not in BUILTIN_MISSIONS:
        raise YamlSourceError(
            name, None, f"no built-in mission {name!r} (known: {', '.join(BUILTIN_MISSIONS)})"
        )
    ref = resources.files("navfusion.data.missions").joinpath(f"{name}.yaml")
    return load_yaml_text(ref.read_text(encoding="utf-8"), f"<built-in mission {name}>")
