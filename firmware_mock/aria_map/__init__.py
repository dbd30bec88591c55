"""ARIA ``.map`` files (ArMap): a streaming parser, a writer, and the map as a mock world.

The package's names are the format's API (import them from here; navfusion may): the map in
memory (:mod:`.model`), reading (:mod:`.parse`), writing (:mod:`.write`), the map as a world
(:mod:`.as_world`).

The format (docs/maps.md has the full reference): an intro line (``2D-Map``, ``2D-Map-Ex``,
``2D-Map-Ex2`` .. ``2D-Map-Ex4``), then metadata lines ``Key: value ...`` (``MinPos``,
``MaxPos``, ``NumPoints``, ``LineMinPos``, ``LineMaxPos``, ``NumLines``, ``Resolution``,
``MapInfo:`` type declarations, ``Cairn:`` objects, anything else kept as is), then the data
sections ``LINES`` (``x1 y1 x2 y2`` per line) and ``DATA`` (``x y`` per line). Coordinates in
the file are mm; everything this module hands out in metres says so (``_m``).

A ``Cairn:`` line is ``Cairn: Type X Y Theta "description" IconName "Name" [FX FY TX TY]
["more description"]``: X, Y in mm, Theta in degrees. Rectangles (``ForbiddenArea``,
``Sim.BoxObstacle``) have their from/to corners rotated by Theta about the *map origin* (ARIA's
rule), lines (``ForbiddenLine``) use from/to as they are.

The parser reads one line at a time (a map of a building holds 10^5 points) and reports every
problem as ``file:line: message`` (:class:`~p2dx.yamlsource.YamlSourceError`, like every other
input). Nothing in the file is executed. p2dx never imports this module; navfusion may (the map
is a world file format, like :mod:`firmware_mock.world`).
"""

from __future__ import annotations

from firmware_mock.aria_map.as_world import (
    map_circles_m,
    map_record,
    map_segments_m,
    map_world,
    world_map,
)
from firmware_mock.aria_map.model import (
    BOX_DECLARATION,
    BOX_TYPE,
    DEFAULT_POINT_MM,
    INTROS,
    MAX_ERRORS,
    PLACE_TYPES,
    RECT_TYPES,
    AriaMap,
    MapObject,
    Place,
)
from firmware_mock.aria_map.parse import (
    BUILTIN_MAPS,
    iter_map_lines,
    load_map,
    map_path,
    parse_map,
    parse_map_text,
)
from firmware_mock.aria_map.write import canonical, iter_map_text, map_text, object_line, write_map

__all__ = [
    "BOX_DECLARATION", "BOX_TYPE", "BUILTIN_MAPS", "DEFAULT_POINT_MM", "INTROS", "MAX_ERRORS",
    "PLACE_TYPES", "RECT_TYPES", "AriaMap", "MapObject", "Place", "canonical", "iter_map_lines",
    "iter_map_text", "load_map", "map_circles_m", "map_path", "map_record", "map_segments_m",
    "map_text", "map_world", "object_line", "parse_map", "parse_map_text", "world_map",
    "write_map",
]
