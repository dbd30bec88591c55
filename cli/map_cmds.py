"""`navfusion map`: ARIA .map files (docs/maps.md) -- show, check, export a YAML world as one."""

from __future__ import annotations

import math
import sys

import click

from cli.common import EXIT_USAGE, handle_errors


@click.group("map")
def map_group() -> None:
    """ARIA .map files: show or check one, export a world as one (docs/maps.md).

    \b
    Examples:
      navfusion map show office
      navfusion map check my_lab.map
      navfusion map export paper -o paper.map
    """


def _load(path: str):
    from firmware_mock.aria_map import load_map
    from p2dx.yamlsource import YamlSourceError

    try:
        return load_map(path)
    except YamlSourceError as exc:
        for e in exc.errors:
            click.echo(str(e), err=True)
        sys.exit(EXIT_USAGE)


@map_group.command("check")
@click.argument("map_file", metavar="FILE.map")
@handle_errors
def check(map_file: str) -> None:
    """Parse FILE.map (or the built-in office): `file:line: message` per problem and exit 2,
    or one summary line."""
    m = _load(map_file)
    click.echo(f"{m.source}: OK - {m.intro}, {len(m.lines)} lines, {len(m.points)} points, "
               f"{len(m.objects)} objects ({len(m.goal_names())} goals)")


@map_group.command("show")
@click.argument("map_file", metavar="FILE.map")
@handle_errors
def show(map_file: str) -> None:
    """Print what FILE.map holds: bounds, counts, home, every named place (m, deg),
    forbidden zones and box obstacles."""
    m = _load(map_file)
    b = m.bounds_m()
    click.echo(f"map:       {m.source} ({m.intro}, resolution "
               f"{m.resolution_mm if m.resolution_mm is not None else '-'} mm)")
    if b:
        click.echo(f"bounds:    x {b[0]:g} .. {b[2]:g} m, y {b[1]:g} .. {b[3]:g} m")
    click.echo(f"data:      {len(m.lines)} lines, {len(m.points)} points")
    home = m.home_pose()
    click.echo("home:      " + (f"({home[0]:g}, {home[1]:g}, {math.degrees(home[2]):g} deg)"
                                if home else "none (the origin)"))
    for p in m.places().values():
        head = "" if p.theta is None else f", {math.degrees(p.theta):g} deg"
        click.echo(f"place:     {p.name!r} {p.kind} ({p.x:g}, {p.y:g}{head})")
    for s in m.forbidden_lines_m():
        click.echo(f"forbidden: line ({s[0]:g}, {s[1]:g}) - ({s[2]:g}, {s[3]:g})")
    for a in m.forbidden_areas_m():
        click.echo("forbidden: area " + " ".join(f"({x:.2f}, {y:.2f})" for x, y in a))
    for o in m.box_objects():
        click.echo(f"box:       {o.name or o.type} " +
                   " ".join(f"({x:.2f}, {y:.2f})" for x, y in o.corners_m()))


@map_group.command("export")
@click.argument("world", metavar="WORLD")
@click.option("-o", "--out", "out", required=True, type=click.Path(dir_okay=False),
              help="The .map file to write.")
@handle_errors
def export(world: str, out: str) -> None:
    """Write WORLD (a built-in world or a world YAML file) as an ARIA map MobileSim opens:
    walls and box edges as LINES, circles as 16-sided polygons, the start as RobotHome, the
    world's goal as a Goal named `goal`."""
    from firmware_mock.aria_map import world_map, write_map
    from firmware_mock.world import load_world
    from p2dx.yamlsource import YamlSourceError

    try:
        w = load_world(world)
    except YamlSourceError as exc:
        click.echo(f"Error: {exc}", err=True)
        sys.exit(EXIT_USAGE)
    m = world_map(w)
    write_map(m, out)
    click.echo(f"{out}: {len(m.lines)} lines, {len(m.objects)} objects (from {w.source})")
