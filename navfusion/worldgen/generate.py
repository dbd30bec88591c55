"""Generate, check and write world + mission files of a family (``navfusion worlds``).

World ``i`` of family ``F`` with seed ``S`` is drawn from ``numpy.random.default_rng((S, crc32(F),
i))`` and written as ``F-iii.world.yaml`` (the mock's world format, firmware_mock/world.py) and
``F-iii.yaml`` (a mission valid for ``navfusion validate``), both byte-identical on re-run. A
drawn layout that fails the check (:func:`navfusion.worldgen.grid.check_passage`) is redrawn from
the same generator, up to :data:`MAX_ATTEMPTS` times. The mission's ``meta`` holds the family, the
shortest path for the footprint (m) and what was checked.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from navfusion.safety.guard import filter_clearance_m
from navfusion.worldgen.families import FAMILIES, Layout
from navfusion.worldgen.grid import CELL_M, PathCheck, check_passage
from p2dx.params import model_params

MARGIN_M = 0.05
"""Margin (m) added to the footprint's half width (passage) and circumscribed radius (start,
goal) in the check."""

MAX_ATTEMPTS = 200
"""Redraws of a layout before giving up (a family that needs more is a bug in it)."""

MAX_SPEED_M_S = 0.5
TURN_RATE_DEG_S = 100
GOAL_TOLERANCE_M = 0.3
GENERATOR_VERSION = 2
"""Bumped whenever a family's drawing changes, so old and new files are told apart."""


@dataclass(frozen=True)
class Generated:
    """One written world: its name, files, layout and check."""

    name: str
    world_file: Path
    mission_file: Path
    layout: Layout
    check: PathCheck


def radii(model: str = "p2dx") -> tuple[float, float]:
    """(pass radius, turn radius) in m for ``model``: half width + margin, circumscribed
    radius of the footprint's bounding rectangle + margin (the rectangle, not the chamfered
    polygon, so the check stays on the safe side)."""
    p = model_params(model)
    front, rear, hw = p.robot_length_front_m, p.robot_length_rear_m, p.robot_width_m / 2.0
    return hw + MARGIN_M, math.hypot(max(front, rear), hw) + MARGIN_M


def check_layout(lay: Layout, model: str = "p2dx") -> PathCheck:
    """What a drawn layout must pass (docs/worlds.md "What every world passes"): the start and
    goal clear for a pivot, a passage for the footprint (half width + :data:`MARGIN_M`), whose
    A* length is the shortest path, and a passage the safety filter admits (half width +
    :func:`filter_clearance_m`; the length stays the footprint band's, so every world's time
    bound is what it was before this check existed)."""
    pass_r, turn_r = radii(model)
    chk = check_passage(lay.segments(), lay.circle_array(), lay.start[:2], lay.goal,
                        pass_radius=pass_r, turn_radius=turn_r, bounds=lay.bounds)
    if not chk.ok:
        return chk
    filter_r = pass_r - MARGIN_M + filter_clearance_m()
    wide = check_passage(lay.segments(), lay.circle_array(), lay.start[:2], lay.goal,
                         pass_radius=filter_r, turn_radius=turn_r, bounds=lay.bounds)
    if wide.ok:
        return chk
    return PathCheck(False, f"{wide.problem}: none the safety filter admits", None)


def draw(family: str, seed: int, index: int, model: str = "p2dx") -> tuple[Layout, PathCheck]:
    """The checked layout ``index`` of ``family`` for ``seed``.

    Raises:
        ValueError: unknown family, or no passable layout within MAX_ATTEMPTS draws.
    """
    if family not in FAMILIES:
        raise ValueError(f"unknown world family {family!r}; known: {', '.join(FAMILIES)}")
    rng = np.random.default_rng((seed, zlib.crc32(family.encode()), index))
    last = None
    for _ in range(MAX_ATTEMPTS):
        lay = FAMILIES[family](rng)
        chk = check_layout(lay, model)
        if chk.ok:
            return lay, chk
        last = chk.problem
    raise ValueError(f"{family} world {index} (seed {seed}): no passable layout in "
                     f"{MAX_ATTEMPTS} draws (last: {last})")


def _n(v: float) -> str:
    return repr(round(float(v), 3) + 0.0)


def world_yaml(name: str, lay: Layout, origin: str) -> str:
    """The world file text (firmware_mock/world.py format)."""
    out = [f"# {origin}: {lay.notes}", f"world: {name}",
           f"start: {{x: {_n(lay.start[0])}, y: {_n(lay.start[1])}, "
           f"heading_deg: {_n(lay.start[2])}}}",
           f"goal: {{x: {_n(lay.goal[0])}, y: {_n(lay.goal[1])}}}"]
    out.append("walls:" if lay.walls else "walls: []")
    out += [f"  - [[{_n(a)}, {_n(b)}], [{_n(c)}, {_n(d)}]]" for a, b, c, d in lay.walls]
    out.append("boxes:" if lay.boxes else "boxes: []")
    out += [f"  - {{center: [{_n(x)}, {_n(y)}], size: [{_n(ln)}, {_n(w)}], heading_deg: {_n(h)}}}"
            for x, y, ln, w, h in lay.boxes]
    out.append("circles:" if lay.circles else "circles: []")
    out += [f"  - {{center: [{_n(x)}, {_n(y)}], radius: {_n(r)}}}" for x, y, r in lay.circles]
    if lay.texture is not None:
        out.append(f"texture: {{seed: {lay.texture[0]}, scale_m: {_n(lay.texture[1])}}}")
    return "\n".join(out) + "\n"


def mission_yaml(name: str, family: str, seed: int, index: int, lay: Layout,
                 chk: PathCheck, origin: str, model: str = "p2dx") -> str:
    """The mission file text; ``timeout_s`` = 3 x the shortest path at full speed + 30 s,
    rounded up to 10 s."""
    assert chk.length_m is not None
    pass_r, turn_r = radii(model)
    timeout = int(math.ceil((3.0 * chk.length_m / MAX_SPEED_M_S + 30.0) / 10.0) * 10)
    return "\n".join([
        f"# {origin}: {lay.notes}",
        f"mission: {name}",
        f"robot: {{port: mock, baud: 9600, model: {model}}}",
        f"world: {name}.world.yaml",
        f"start: {{x: {_n(lay.start[0])}, y: {_n(lay.start[1])}, "
        f"heading_deg: {_n(lay.start[2])}}}",
        f"goal: {{x: {_n(lay.goal[0])}, y: {_n(lay.goal[1])}, tolerance: {GOAL_TOLERANCE_M}}}",
        f"limits: {{max_speed: {MAX_SPEED_M_S}, max_turn_rate_deg: {TURN_RATE_DEG_S}, "
        f"timeout_s: {timeout}}}",
        "fusion: {preset: default, method: dif}",
        *(["camera: {}"] if lay.texture is not None else []),
        f"seed: {seed}",
        f"meta: {{family: {family}, index: {index}, world_seed: {seed}, "
        f"shortest_path_m: {_n(chk.length_m)}, pass_radius_m: {_n(pass_r)}, "
        f"turn_radius_m: {_n(turn_r)}, cell_m: {CELL_M}, generator: {GENERATOR_VERSION}}}",
    ]) + "\n"


def generate(family: str, count: int, seed: int, out: str | Path,
             model: str = "p2dx") -> list[Generated]:
    """Write ``count`` checked worlds + missions of ``family`` into ``out`` (created)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    done = []
    for i in range(count):
        lay, chk = draw(family, seed, i, model)
        name = f"{family}-{i:03d}"
        origin = f"navfusion worlds {family} --seed {seed}, world {i}"
        wf, mf = out / f"{name}.world.yaml", out / f"{name}.yaml"
        wf.write_text(world_yaml(name, lay, origin), encoding="utf-8")
        mf.write_text(mission_yaml(name, family, seed, i, lay, chk, origin, model),
                      encoding="utf-8")
        done.append(Generated(name, wf, mf, lay, chk))
    return done
