"""Fuzzed missions and worlds through the loaders and ``navfusion validate``: every one ends
as a mission or a refusal whose every line is ``file:line[:col]: message``, with no traceback,
no hang and no echo of a world file's content (the contracts of tests/fuzz/targets.py).

Run: ``python bench/fuzz_loaders.py [--missions N] [--worlds N] [--cli N] [--seed S]``
(defaults 3 000 + 3 000 through the loaders, 300 of each through the command). Prints counts,
refusals, the slowest case and its kind, the peak memory of this process and the machine;
exit 1 if any contract broke (the inputs are saved to tests/data/fuzz/ like the fuzzer's).
Recorded in docs/missions.md ("Limits").
"""

from __future__ import annotations

import argparse
import os
import random
import resource
import sys
import tempfile
import time
from pathlib import Path

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from bench._machine import machine_info  # noqa: E402
from tests.fuzz.__main__ import save  # noqa: E402
from tests.fuzz.gen import mission_case, world_case  # noqa: E402
from tests.fuzz.targets import MARKER, TARGETS, check_located  # noqa: E402


def _cli_case(runner, cli, data: bytes, world: bool) -> None:
    """One file through ``navfusion validate`` (a world through a mission that names it)."""
    with tempfile.TemporaryDirectory(prefix="nf-fuzz-") as tmp:
        p = Path(tmp) / ("w.yaml" if world else "m.yaml")
        p.write_bytes(data)
        m = p
        if world:
            m = Path(tmp) / "m.yaml"
            m.write_text(f"mission: t\nworld: {p.name}\ngoal: {{x: 1, y: 0}}\n")
        r = runner.invoke(cli, ["validate", str(m)])
        if r.exit_code not in (0, 2) or (r.exception and not isinstance(r.exception, SystemExit)):
            raise AssertionError(f"exit {r.exit_code}: {r.exception!r}\n{r.output}")
        if r.exit_code == 2:
            check_located([ln for ln in r.output.splitlines()
                           if not ln.startswith("Error: mission invalid")], str(m))
        if world and MARKER in r.output:
            raise AssertionError(f"the world file's content was echoed:\n{r.output}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--missions", type=int, default=3000)
    ap.add_argument("--worlds", type=int, default=3000)
    ap.add_argument("--cli", type=int, default=300, help="of each kind, through the command")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    from click.testing import CliRunner

    from cli.main import cli

    rng = random.Random(a.seed)
    runner = CliRunner()
    plan = ([("mission", mission_case, "mission")] * a.missions
            + [("world", world_case, "world-in-mission")] * a.worlds
            + [("cli mission", mission_case, None)] * a.cli
            + [("cli world", world_case, None)] * a.cli)
    counts: dict[str, int] = {}
    broken = 0
    slowest = (0.0, "")
    t0 = time.perf_counter()
    for kind, gen, target in plan:
        data = gen(rng)
        t = time.perf_counter()
        try:
            if target is not None:
                TARGETS[target](data)
                if target == "world-in-mission":
                    TARGETS["world"](data)
            else:
                _cli_case(runner, cli, data, world=kind == "cli world")
        except Exception as exc:
            broken += 1
            p = save(target or "mission", data)
            print(f"BROKEN ({kind}, saved {p}): {type(exc).__name__}: {str(exc)[:300]}",
                  file=sys.stderr)
        dt = time.perf_counter() - t
        slowest = max(slowest, (dt, kind))
        counts[kind] = counts.get(kind, 0) + 1
    total = time.perf_counter() - t0
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"cases: {', '.join(f'{k} {n}' for k, n in counts.items())} ({sum(counts.values())} "
          f"in all, seed {a.seed})")
    print(f"contract broken: {broken}; slowest case {slowest[0] * 1000:.0f} ms ({slowest[1]}); "
          f"total {total:.1f} s; peak RSS {rss_mb:.0f} MB")
    print(f"machine: {machine_info()}")
    return 1 if broken else 0


if __name__ == "__main__":
    sys.exit(main())
