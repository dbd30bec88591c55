"""Sweep commands: ``worlds`` (generate world families) and ``sweep`` (many runs, one table).

Only option parsing and printing live here; the work is in :mod:`navfusion.worldgen` and
:mod:`navfusion.sweep`.
"""

from __future__ import annotations

import shlex
import sys
from pathlib import Path

import click

from cli.common import EXIT_INTERRUPTED, EXIT_USAGE, fail, handle_errors, stop_on_signals
from cli.params import finite
from navfusion.config import FUSION_METHODS

FAMILY_NAMES = ("corridor", "offset", "room", "turn", "door", "trap", "paper", "textured")
"""The world families (navfusion.worldgen.FAMILIES; listed here so --help needs no import)."""


def _out_dir(out_dir: str) -> Path:
    """``--out`` checked and made (navfusion.outputs.check_out_dir), or exit 2 saying why."""
    from navfusion.outputs import OutputRefused, check_out_dir

    try:
        return check_out_dir(out_dir)
    except OutputRefused as exc:
        fail(str(exc), EXIT_USAGE)
        raise  # unreachable: fail exits


@click.command()
@click.argument("family", type=click.Choice([*FAMILY_NAMES, "all"]))
@click.option("--count", type=click.IntRange(1, 10000), default=20, show_default=True,
              help="Worlds per family.")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Generator seed (same seed, same bytes).")
@click.option("--out", "out_dir", type=click.Path(file_okay=False), required=True,
              help="Folder for FAMILY-NNN.world.yaml + FAMILY-NNN.yaml (`all`: one sub-folder "
              "per family).")
@click.option("--picture", type=click.Path(dir_okay=False),
              help="Also draw the first world of each family, with its shortest path, into "
              "this PNG (needs matplotlib).")
@handle_errors
def worlds(family: str, count: int, seed: int, out_dir: str, picture: str | None) -> None:
    """Generate COUNT checked worlds of FAMILY and a mission for each (docs/worlds.md).

    Each world is checked before it is written: start and goal clear for turning in place
    (the footprint's circumscribed radius + 5 cm), a passage for the footprint's width + 10 cm
    by a grid search, and the shortest such path (m) stored in the mission's meta.

    \b
    Examples:
      navfusion worlds door --count 20 --out worlds/door
    """
    from navfusion.worldgen import generate

    _out_dir(out_dir)
    fams = FAMILY_NAMES if family == "all" else (family,)
    firsts = []
    for f in fams:
        out = Path(out_dir) / f if family == "all" else Path(out_dir)
        made = generate(f, count, seed, out)
        firsts.append(made[0])
        for g in made:
            click.echo(f"{g.mission_file}: shortest path {g.check.length_m:.2f} m; "
                       f"{g.layout.notes}")
    if picture:
        from navfusion.worldgen.picture import world_sheet

        world_sheet(firsts if family == "all" else made[:8], picture)
        click.echo(f"picture: {picture}")


def _csv(ctx: click.Context, param: click.Parameter, value: str) -> list[str]:
    items = [v.strip() for v in value.split(",") if v.strip()]
    bad = [v for v in items if v not in FUSION_METHODS]
    if bad or not items:
        raise click.BadParameter(f"expected a comma list of {', '.join(FUSION_METHODS)}; got "
                                 f"{value!r}", ctx=ctx, param=param)
    return items


def _variants(ctx: click.Context, param: click.Parameter, values: tuple[str, ...]) -> list:
    from navfusion.mission_loader import parse_law

    out: list[tuple[str, ...]] = [()]
    for v in values:
        laws = tuple(s.strip() for s in v.split(";") if s.strip())
        for law in laws:
            try:
                parse_law(law)
            except ValueError as exc:
                raise click.BadParameter(str(exc), ctx=ctx, param=param) from None
        out.append(laws)
    return out


@click.command()
@click.argument("targets", nargs=-1, required=True, metavar="MISSION|DIR|FAMILY|MAP[:GOALS]...")
@click.option("--out", "out_dir", type=click.Path(file_okay=False), required=True,
              help="Results folder: results.csv, results.md, failures.png, worlds/ (resumable).")
@click.option("--methods", default=",".join(FUSION_METHODS), show_default=True, callback=_csv,
              help="Fusion methods, comma separated.")
@click.option("--seeds", type=click.IntRange(1, 1000), default=1, show_default=True,
              help="Simulator seeds 0..K-1 per mission and method.")
@click.option("--preset", "presets", multiple=True,
              type=click.Choice(["file", "default", "seed", "flow", "flow_corridor"]),
              help="Fusion preset(s); `file` = the mission file's own fusion section. Repeat "
              "for a side-by-side table. [default: file]")
@click.option("--law", "laws", multiple=True, callback=_variants,
              metavar="CONTROLLER=LAW[:P=V,...][;...]",
              help="An ablation variant (several laws joined by ';'), run besides the "
              "unmodified missions. Repeatable.")
@click.option("--count", type=click.IntRange(1, 10000), default=20, show_default=True,
              help="Worlds per FAMILY target (generated into OUT/worlds/FAMILY).")
@click.option("--world-seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Generator seed of FAMILY targets.")
@click.option("--jobs", type=click.IntRange(min=1), help="Local worker processes "
              "[default: the cores].")
@click.option("--scheduler", metavar="tcp://HOST:8786",
              help="Run on this Dask distributed scheduler instead (pip install "
              "'navfusion[cluster]').")
@click.option("--sim-cap", type=finite(min=1.0), default=600.0, show_default=True,
              help="Simulated-time cap per run (s); the mission's timeout if smaller.")
@click.option("--wall-cap", type=finite(min=1.0), default=120.0, show_default=True,
              help="Wall-clock cap per run (s); past it the row's outcome is wall_cap.")
@click.option("--report", "report_path", type=click.Path(dir_okay=False),
              help="Also write the results.md page here (e.g. docs/results.md).")
@handle_errors
def sweep(
    targets: tuple[str, ...], out_dir: str, methods: list[str], seeds: int,
    presets: tuple[str, ...], laws: list, count: int, world_seed: int, jobs: int | None,
    scheduler: str | None, sim_cap: float, wall_cap: float, report_path: str | None,
) -> None:
    """Run every mission of MISSION|DIR|FAMILY|MAP[:GOALS]... x --methods x --seeds (x --preset
    x --law) on the mock in simulated time, through the same code as `navfusion sim`.

    MAP[:GOALS] is a .map file or the built-in office with place names (office:room1,lab;
    all its goals when none are given): one mission per goal, from the map's home.

    Rows go to OUT/results.csv as they finish; run again with the same arguments to continue
    an interrupted sweep (finished runs are skipped). At the end, in OUT: the results.md page
    (family x method, as docs/results.md) and failures.png (the failed runs). Exit 0 when
    every run has a row (whatever its outcome), 130 if interrupted, 2 for invalid input.

    \b
    Examples:
      navfusion sweep door trap --seeds 3 --out sw
      navfusion sweep worlds/door --methods dif,kf --out sw-door
    """
    from navfusion.mission_loader import MissionError, load_mission
    from navfusion.sweep import expand, read_rows, run_sweep
    from navfusion.sweep.report import contact_sheet, write_results_md
    from navfusion.sweep.run import Progress, load_traces

    out = _out_dir(out_dir)  # an existing folder is resumed in (results.csv is appended)
    try:
        specs = expand(targets, methods=methods, seeds=seeds, presets=presets or ("file",),
                       law_variants=laws, sim_cap_s=sim_cap, wall_cap_s=wall_cap,
                       worlds_dir=out / "worlds", count=count, world_seed=world_seed)
    except (ValueError, MissionError) as exc:
        click.echo(f"Error: {exc}", err=True)
        sys.exit(EXIT_USAGE)
    for mission in sorted({s.mission for s in specs}):
        try:
            load_mission(mission)
        except MissionError as exc:
            for line in exc.errors:
                click.echo(line, err=True)
            sys.exit(EXIT_USAGE)
    click.echo(f"sweep: {len(specs)} runs ({len({s.mission for s in specs})} missions x "
               f"{len(methods)} methods x {seeds} seeds x {len(presets or ['file'])} presets x "
               f"{len(laws)} variants) -> {out}"
               + (f" on {scheduler}" if scheduler else f", {jobs or 'all'} local jobs"))
    interrupted = False
    with stop_on_signals():
        try:
            stats = run_sweep(specs, out, jobs=jobs, scheduler=scheduler,
                              progress=Progress(len(specs), sys.stdout))
        except KeyboardInterrupt:
            interrupted = True
    rows = read_rows(out / "results.csv")
    args = sys.argv[1:]
    command = ("navfusion " + shlex.join(args[args.index("sweep"):])) if "sweep" in args else ""
    write_results_md(rows, out / "results.md", methods, command)
    if report_path:
        write_results_md(rows, report_path, methods, command)
    n = contact_sheet(load_traces(out), out / "failures.png")
    if interrupted:
        click.echo(f"interrupted: {len(rows)} of {len(specs)} runs in {out / 'results.csv'}; "
                   "run the same command again to continue", err=True)
        sys.exit(EXIT_INTERRUPTED)
    ok = sum(r["outcome"] == "goal_reached" for r in rows)
    click.echo(f"done: {stats.ran} runs now, {stats.skipped} already done, {len(rows)} rows, "
               f"{ok} reached the goal; {stats.wall_s:.1f} s "
               f"({60 * stats.ran / max(stats.wall_s, 1e-9):.0f} runs/min)")
    click.echo(f"results: {out / 'results.csv'}, {out / 'results.md'}"
               + (f", {out / 'failures.png'} ({n} failed runs drawn)" if n else ""))
