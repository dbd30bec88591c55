"""``python -m tests.fuzz TARGET --seconds N``: fuzz one target (tests/fuzz/targets.py) for N
seconds; every input that breaks its contract is saved to ``tests/data/fuzz/TARGET/`` (the
suite runs that corpus: ``tests/fuzz/test_fuzz_corpus.py``), and the exit code is 1 if any.

Engine: atheris (coverage-guided libFuzzer, ``pip install '.[fuzz]'``) when it imports, else
Hypothesis (random bytes and, for missions and worlds, the seeded generator of
``tests/fuzz/gen.py``); ``--engine`` picks one. Prints cases run, failures and the slowest.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import platform
import random
import sys
import tempfile
import time
import traceback
from collections.abc import Callable
from pathlib import Path

from tests.fuzz.gen import mission_case, world_case
from tests.fuzz.targets import TARGETS

CORPUS = Path(__file__).resolve().parents[1] / "data" / "fuzz"
_GENERATED: dict[str, Callable[[random.Random], bytes]] = {
    "mission": mission_case, "world": world_case, "world-in-mission": world_case,
}


def save(target: str, data: bytes) -> Path:
    """Keep a failing input in the corpus (named by its hash: saving twice is harmless)."""
    folder = CORPUS / target
    folder.mkdir(parents=True, exist_ok=True)
    p = folder / f"{hashlib.sha1(data).hexdigest()[:16]}.bin"
    p.write_bytes(data)
    return p


class _Run:
    def __init__(self, target: str) -> None:
        self.target, self.fn = target, TARGETS[target]
        self.cases = self.failures = 0
        self.slowest = 0.0

    def one(self, data: bytes) -> None:
        t0 = time.perf_counter()
        try:
            self.fn(data)
        except Exception:
            self.failures += 1
            p = save(self.target, data)
            print(f"FAIL ({p}):\n{traceback.format_exc(limit=3)}", file=sys.stderr)
        finally:
            self.cases += 1
            self.slowest = max(self.slowest, time.perf_counter() - t0)


def _hypothesis(run: _Run, seconds: float, seed: int) -> None:
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st

    deadline = time.monotonic() + seconds
    gen = _GENERATED.get(run.target)
    rng = random.Random(seed)
    data_st = st.binary(max_size=4096)
    if gen is not None:  # half generated hostile files, half raw bytes
        data_st = st.one_of(st.builds(lambda s: gen(random.Random(s)), st.integers(0, 2**32)),
                            st.binary(max_size=2048))

    @settings(max_examples=10**9, deadline=None, database=None, derandomize=False,
              suppress_health_check=list(HealthCheck))
    @given(data_st)
    def body(data: bytes) -> None:
        if time.monotonic() > deadline:
            raise _TimeUp
        run.one(data)

    try:
        body()
    except _TimeUp:
        pass
    if gen is not None:  # and the generator alone for what is left (much faster per case)
        while time.monotonic() < deadline:
            run.one(gen(rng))


class _TimeUp(Exception):
    pass


def _atheris(run: _Run, seconds: float) -> None:
    import atheris

    with atheris.instrument_imports():
        import firmware_mock.world  # noqa: F401
        import navfusion.mission_loader  # noqa: F401
        import p2dx.decode_stream  # noqa: F401
    deadline = time.monotonic() + seconds

    def body(data: bytes) -> None:
        if time.monotonic() > deadline:  # libFuzzer takes SystemExit for a crash: leave hard
            _report(run, "atheris")
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(1 if run.failures else 0)
        run.one(data)

    # seeds: the corpus and some generated files, in a scratch folder (libFuzzer adds to it)
    seeds = Path(tempfile.mkdtemp(prefix=f"nf-fuzz-{run.target}-"))
    # (small ones only: instrumented, a 2 000-deep nesting takes the fuzzer tens of seconds)
    gen = _GENERATED.get(run.target)
    rng = random.Random(0)
    found = [p.read_bytes() for p in (CORPUS / run.target).glob("*.bin")]
    for i, data in enumerate(found + [gen(rng) for _ in range(100 if gen else 0)]):
        if len(data) <= 2048:
            (seeds / f"seed-{i}.bin").write_bytes(data)
    atheris.Setup([sys.argv[0], "-rss_limit_mb=2048", "-print_final_stats=0", "-max_len=4096",
                   f"-artifact_prefix={tempfile.gettempdir()}/", str(seeds)], body)
    atheris.Fuzz()


def _report(run: _Run, engine: str) -> None:
    print(f"{run.target}: {run.cases} cases, {run.failures} failures, slowest "
          f"{run.slowest * 1000:.0f} ms ({engine}; Python {platform.python_version()}, "
          f"{platform.machine()})")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tests.fuzz", description=__doc__.split("\n")[0])
    ap.add_argument("target", choices=sorted(TARGETS))
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--engine", choices=("auto", "atheris", "hypothesis"), default="auto")
    ap.add_argument("--seed", type=int, default=0, help="generator seed (Hypothesis engine)")
    a = ap.parse_args(argv)
    engine = a.engine
    if engine == "auto":
        try:
            import atheris  # noqa: F401

            engine = "atheris"
        except ImportError:
            print("atheris is not installed (pip install '.[fuzz]'): fuzzing with Hypothesis",
                  file=sys.stderr)
            engine = "hypothesis"
    run = _Run(a.target)
    if engine == "atheris":
        _atheris(run, a.seconds)
    else:
        _hypothesis(run, a.seconds, a.seed)
    _report(run, engine)
    return 1 if run.failures else 0


if __name__ == "__main__":
    sys.exit(main())
