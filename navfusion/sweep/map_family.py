"""A map and a list of goal names as a sweep family (docs/maps.md, docs/sweep.md).

Target syntax: ``MAP[:GOAL,GOAL,...]`` where MAP is a ``.map`` file or a built-in map name
(``office``) and the goals are place names of that map (all its ``Goal`` and
``GoalWithHeading`` places when none are listed), e.g. ``office:room1,lab,kitchen``. Each goal
becomes one mission file in ``worlds_dir/<map name>/``: the built-in ``office`` mission's
robot, limits and fusion (tuned for maps: docs/maps.md), the map, ``goal: {name: GOAL}``,
the start at the map's home, and ``meta`` with the family (the map's name) and the shortest
passage from home (m, the planner without its clearance cost) as ``shortest_path_m``.
"""

from __future__ import annotations

import copy
from pathlib import Path

import yaml

MAP_MISSION = "office"
"""The built-in mission whose settings a map family's missions take."""


def split_target(target: str) -> tuple[str, list[str]] | None:
    """(map, goal names) of a ``MAP[:GOALS]`` target, or None if it names no map."""
    from firmware_mock.aria_map import BUILTIN_MAPS

    ref, sep, goals = target.partition(":") if not Path(target).exists() else (target, "", "")
    if not (ref in BUILTIN_MAPS or ref.lower().endswith(".map")):
        return None
    names = [g.strip() for g in goals.split(",") if g.strip()] if sep else []
    return ref, names


def map_missions(target: str, worlds_dir: Path) -> list[Path]:
    """Write the missions of a map target (see the module docstring); return their paths.

    Raises:
        ValueError: the map cannot be read, a goal name is not a place of the map, or the
            planner finds no path from home to a goal (the message says which).
    """
    from firmware_mock.aria_map import load_map, map_path
    from navfusion.mission_loader import builtin_mission_doc
    from navfusion.planner import GlobalPlanner, geometry_of_map, path_length
    from navfusion.worldgen.generate import radii
    from p2dx.yamlsource import YamlSourceError

    split = split_target(target)
    if split is None:
        raise ValueError(f"{target}: not a map target (MAP.map[:GOAL,...])")
    ref, names = split
    try:
        amap = load_map(ref)
    except YamlSourceError as exc:
        raise ValueError(f"{target}: {exc}") from None
    places = amap.places()
    names = names or amap.goal_names()
    unknown = [n for n in names if n not in places]
    if unknown:
        raise ValueError(f"{target}: unknown place(s) {', '.join(unknown)} (places of the map: "
                         f"{', '.join(places)})")
    if not names:
        raise ValueError(f"{target}: the map has no named goals")
    base = builtin_mission_doc(MAP_MISSION).data
    home = amap.home_pose() or (0.0, 0.0, 0.0)
    # the shortest passage, as the world families measure it (docs/worlds.md): no clearance
    # cost, the footprint's pass radius
    model = str((base.get("robot") or {}).get("model") or "p2dx")
    pass_r, _ = radii("p2dx" if model == "auto" else model)  # auto: the robot says; a P2DX
    planner = GlobalPlanner(geometry_of_map(amap), inflate_m=pass_r, comfort_m=pass_r,
                            weight=0.0)
    family = Path(str(map_path(ref))).stem
    out = worlds_dir / family
    out.mkdir(parents=True, exist_ok=True)
    files = []
    for name in names:
        p = places[name]
        path = planner.plan(home[:2], (p.x, p.y))
        if path is None:
            raise ValueError(f"{target}: no path on the map from home to {name!r}")
        doc = copy.deepcopy(base)
        doc.update(mission=f"{family}-{name}", map=str(Path(str(map_path(ref))).resolve()),
                   goal={"name": name, "tolerance": base.get("goal", {}).get("tolerance", 0.2)},
                   meta={"family": family, "map": str(ref), "goal": name,
                         "shortest_path_m": round(path_length(path), 3)})
        doc.pop("world", None)
        f = out / f"{family}-{_safe(name)}.yaml"
        f.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
        files.append(f)
    return files


def _safe(name: str) -> str:
    """A place name as a file-name part."""
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in name)
