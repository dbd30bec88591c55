"""A mission back to plain data: the file format with every default filled in
(:func:`mission_to_data`, re-loadable), its YAML text (``--print-mission``) and the reference
table of docs/missions.md generated from the field tables (:func:`reference_rows`)."""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from typing import Any

from navfusion.controllers import CONTROLLERS
from navfusion.fields import Field
from navfusion.laws import LAWS
from navfusion.mission import (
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
from navfusion.presets import preset
from navfusion.sources.camera_config import camera_to_data
from navfusion.sources.can_config import can_to_data
from navfusion.spec import FUSION_FIELDS, LIMIT_FIELDS, FusionSpec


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
        } | {k: copy.deepcopy(v) for k, v in c.law.data.items()}
        ctrls[c.name] = entry
    out: dict[str, Any] = {"mission": m.name, "robot": _section_data(m.robot, ROBOT_FIELDS)}
    if m.map is not None:
        out["map"] = m.map
    if m.world is not None and m.world != m.map:
        out["world"] = m.world
    out["start"] = _section_data(m.start, START_FIELDS)
    wps = [_section_data(w, GOAL_FIELDS) if w.name is None else
           {"name": w.name, "tolerance": _out(w.tolerance_m)} for w in m.waypoints]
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
    if m.map is not None:  # only a mission with a map has a choice
        out["localise"] = m.localise
    if m.can is not None:
        out["can"] = _out_tree(can_to_data(m.can))
    if m.camera is not None:
        out["camera"] = _out_tree(camera_to_data(m.camera))
    return out


def _out_tree(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _out_tree(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_out_tree(x) for x in v]
    return _out(v)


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
    and range, default, meaning), generated from the tables and the dataclasses' defaults
    (the hard limits: the ``default`` preset's, what a mission gets without ``preset:``)."""
    rows = []
    for prefix, fields, default in (
        ("robot", ROBOT_FIELDS, RobotSettings()), ("start", START_FIELDS, StartPose()),
        ("goal", GOAL_FIELDS, Waypoint(0.0, 0.0)),
        ("limits", LIMIT_FIELDS, preset("default").limits),
        ("limits", MISSION_LIMIT_FIELDS, MissionLimits()), ("fusion", FUSION_FIELDS, FusionSpec()),
    ):
        for f in fields:
            d = _out(f.from_attr(getattr(default, f.attr)))
            if prefix == "goal" and f.key in ("x", "y"):
                d = "required"
            elif d is None:
                d = "null"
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
