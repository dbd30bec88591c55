"""What a sweep runs: one :class:`RunSpec` per (mission, method, seed, preset, law variant).

:func:`expand` turns the command line's targets (mission files, folders of them, family names
generated on the fly) into the run list, in a fixed order, each with a stable ``run_id`` (the key
that makes a sweep resumable). The shortest path (m) comes from the mission's ``meta`` (written
by ``navfusion worlds``) or, for a hand-written mission, from the same grid search.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from navfusion.sweep.map_family import map_missions, split_target
from navfusion.worldgen import FAMILIES

DEFAULT_WALL_CAP_S = 120.0
"""Wall-clock cap of one run (s): past it the run is a row with outcome ``wall_cap``."""


@dataclass(frozen=True)
class RunSpec:
    """One run: the mission file, the overrides, the caps (s) and where it belongs.

    ``preset`` is ``file`` for the mission file's own fusion section, else a preset name
    (``default``, ``seed``); ``laws`` are ``--law`` texts; ``sim_cap_s`` caps the simulated time
    (the mission's timeout if smaller), ``wall_cap_s`` the wall-clock time.
    """

    run_id: str
    family: str
    world: str
    mission: str
    method: str
    seed: int
    preset: str
    laws: tuple[str, ...]
    shortest_path_m: float | None
    sim_cap_s: float
    wall_cap_s: float


def mission_files(target: str) -> list[Path]:
    """The mission files of a target: the file itself, or the ``*.yaml`` files in a folder and
    its sub-folders (``navfusion worlds all`` writes one per family) that are not worlds
    (``*.world.yaml``), sorted.

    Raises:
        ValueError: a folder without missions.
    """
    p = Path(target)
    if p.is_dir():
        found = sorted(f for f in p.rglob("*.yaml") if not f.name.endswith(".world.yaml"))
        if not found:
            raise ValueError(f"{target}: no mission files (*.yaml) in this folder")
        return found
    return [p]


def read_meta(path: Path) -> dict:
    """The mission's ``meta`` mapping ({} if none or unreadable: loading reports problems)."""
    import yaml

    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError):
        return {}
    meta = data.get("meta") if isinstance(data, dict) else None
    return meta if isinstance(meta, dict) else {}


def measure_shortest(mission: str) -> float | None:
    """Shortest footprint path (m) of a mission without ``meta`` (None if none is found):
    the world's obstacles inside their bounding box grown by 1 m."""
    import numpy as np

    from firmware_mock.world import load_world
    from navfusion.mission_loader import load_mission
    from navfusion.worldgen.generate import radii
    from navfusion.worldgen.grid import check_passage

    m = load_mission(mission)
    w = load_world(m.world) if m.world else None
    pts = [(m.start.x, m.start.y), (m.goal.x, m.goal.y)]
    if w is not None:
        pts += [(s[0], s[1]) for s in w.segments] + [(s[2], s[3]) for s in w.segments]
        pts += [(c[0] - c[2], c[1] - c[2]) for c in w.circles]
        pts += [(c[0] + c[2], c[1] + c[2]) for c in w.circles]
    xs, ys = [p[0] for p in pts], [p[1] for p in pts]
    segs = w.segments if w is not None else np.zeros((0, 4))
    circs = w.circles if w is not None else np.zeros((0, 3))
    pass_r, _ = radii(m.robot.forced_model or "p2dx")  # auto: the mock reports p2dx
    chk = check_passage(segs, circs, pts[0], pts[1], pass_radius=pass_r, turn_radius=0.0,
                        bounds=(min(xs) - 1, min(ys) - 1, max(xs) + 1, max(ys) + 1))
    return chk.length_m


POOL_WORLDS = 20
"""Fewest worlds to generate for which :func:`expand` starts a pool (a spawned worker costs
~1 s to start; a world ~0.15 s to generate and check)."""


def _family_missions(family: str, count: int, seed: int, out: str) -> list[str]:
    """The mission files (paths) of ``count`` worlds of ``family`` generated into ``out``."""
    from navfusion.worldgen import generate

    return [str(g.mission_file) for g in generate(family, count, seed, Path(out))]


def _generate(fams: Sequence[str], count: int, seed: int, worlds_dir: Path | None,
              jobs: int | None) -> dict[str, list[Path]]:
    """Each family's mission files, generated into ``worlds_dir/FAMILY``: on a pool of
    ``jobs`` spawned processes (the sweep's kind) when that pays, else here, in order."""
    assert worlds_dir is not None
    if jobs is None:
        from navfusion.sweep.run import default_jobs

        jobs = default_jobs()
    args = [(f, count, seed, str(worlds_dir / f)) for f in fams]
    if jobs <= 1 or len(fams) < 2 or count * len(fams) < POOL_WORLDS:
        return {f: [Path(m) for m in _family_missions(*a)] for f, a in zip(fams, args, strict=True)}
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(min(jobs, len(fams)), mp_context=mp.get_context("spawn")) as ex:
        out = list(ex.map(_family_missions, *zip(*args, strict=True)))
    return {f: [Path(m) for m in ms] for f, ms in zip(fams, out, strict=True)}


def expand(
    targets: Sequence[str],
    *,
    methods: Sequence[str],
    seeds: int,
    presets: Sequence[str] = ("file",),
    law_variants: Sequence[tuple[str, ...]] = ((),),
    sim_cap_s: float = math.inf,
    wall_cap_s: float = DEFAULT_WALL_CAP_S,
    worlds_dir: Path | None = None,
    count: int = 20,
    world_seed: int = 0,
    jobs: int | None = None,
) -> list[RunSpec]:
    """The run list of a sweep, in a fixed order that keeps a partial sweep balanced: seed,
    then the k-th mission of every target in turn, then preset, variant and method (so the
    first runs already cover every family, preset and method). A target that is neither a
    file nor a folder but a family name is generated (``count`` worlds, ``world_seed``) into
    ``worlds_dir/FAMILY`` first; a map target ``MAP[:GOAL,...]`` gets one mission per goal
    in ``worlds_dir/<map>`` (:mod:`navfusion.sweep.map_family`).

    ``jobs``: processes that generate the families' worlds, one family each at a time
    (default: the cores), when there are at least :data:`POOL_WORLDS` worlds to generate; the
    files are the same either way (each family's generator is seeded on its own).

    Raises:
        ValueError: a target that is none of these.
    """
    fams = [t for t in dict.fromkeys(targets) if not Path(t).exists() and t in FAMILIES]
    if fams and worlds_dir is None:
        raise ValueError(f"family {fams[0]!r} needs a folder to generate its worlds into")
    generated = _generate(fams, count, world_seed, worlds_dir, jobs) if fams else {}
    per_target: list[list[Path]] = []
    for t in targets:
        p = Path(t)
        if p.exists():
            per_target.append(mission_files(t))
        elif t in FAMILIES:
            per_target.append(generated[t])
        elif split_target(t) is not None:  # MAP[:GOAL,...]: a map and its goals
            if worlds_dir is None:
                raise ValueError(f"map target {t!r} needs a folder to write its missions into")
            per_target.append(map_missions(t, worlds_dir))
        else:
            raise ValueError(f"{t}: not a mission file, a folder, a world family "
                             f"({', '.join(FAMILIES)}) or a map (MAP.map[:GOAL,...])")
    files = [fs[k] for k in range(max(map(len, per_target), default=0))
             for fs in per_target if k < len(fs)]
    info = []
    for f in files:
        meta = read_meta(f)
        sp = meta.get("shortest_path_m")
        shortest = float(sp) if isinstance(sp, (int, float)) else measure_shortest(str(f))
        info.append((f, str(meta.get("family") or f.parent.name or "missions"), shortest))
    specs: list[RunSpec] = []
    seen: set[str] = set()
    for seed in range(seeds):
        for f, family, shortest in info:
            for preset in presets:
                for laws in law_variants:
                    for method in methods:
                        rid = "/".join([family, f.stem, method, f"s{seed}", preset,
                                        ";".join(laws) or "-"])
                        if rid in seen:
                            continue
                        seen.add(rid)
                        specs.append(RunSpec(rid, family, f.stem, str(f.resolve()), method,
                                             seed, preset, tuple(laws), shortest, sim_cap_s,
                                             wall_cap_s))
    return specs
