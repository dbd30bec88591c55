"""Write the fault table of docs/reliability.md from a run of every case of the suite.

``python -m tests.faults.table`` runs every case of :data:`tests.faults.harness.CASES`
(simulated time, about half a minute) and replaces the block between the ``fault-table``
markers in docs/reliability.md with the measured table: fault, outcome (exit code), the
event that names it, time to stop after the fault began, time to recover after it ended, the
largest slip of the logged pose against the true one. Nothing in the table is typed by hand.
"""

from __future__ import annotations

import argparse
import platform
import sys
import tempfile
from pathlib import Path

from tests.faults.harness import CASES, CaseRun, run_case

BEGIN = "<!-- fault-table:begin (python -m tests.faults.table) -->"
END = "<!-- fault-table:end -->"
DOC = Path(__file__).resolve().parents[2] / "docs" / "reliability.md"


def _s(x: float | None) -> str:
    return "—" if x is None else f"{x:.2f} s"


def row(run: CaseRun) -> str:
    """One table row (markdown)."""
    res = run.result
    if res is None:
        why = (run.error or "").split(":")[0]
        return f"| {run.case.name} | connect failed (exit 3): {why} | — | — | — | — |"
    outcome = f"{res.outcome} (exit {run.exit_code})"
    if res.outcome != "goal_reached" and res.reason:
        why = res.reason.split(":")[0]
        outcome += f": {why}"
    named = run.case.event or "none (no fault event)"
    rec = run.time_to_recover()
    recon = run.time_to_reconnect()
    if rec is not None:
        recover = _s(rec)
    elif recon is None:
        recover = "—"
    elif recon < 0:
        recover = "reconnected during the fault"
    else:
        recover = f"reconnected after {recon:.2f} s"
    return (f"| {run.case.name} | {outcome} | `{named}` | {_s(run.time_to_stop())} | "
            f"{recover} | {run.max_pose_slip():.3f} m |")


def table(runs: list[CaseRun]) -> str:
    """The whole block, markers included."""
    head = ("| fault (from t = 3 s) | outcome | named by | time to stop | time to recover | "
            "pose slip |\n|---|---|---|---|---|---|")
    body = "\n".join(row(r) for r in runs)
    note = (f"\n\nMeasured by `python -m tests.faults.table` on {platform.machine()}, Python "
            f"{platform.python_version()}, mission `paper` (preset `default`) with goal (8, 0), "
            "seed 3, simulated time.")
    return f"{BEGIN}\n{head}\n{body}{note}\n{END}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--doc", type=Path, default=DOC)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as d:
        runs = [run_case(c, Path(d)) for c in CASES]
    block = table(runs)
    text = args.doc.read_text(encoding="utf-8")
    if BEGIN not in text or END not in text:
        print(f"{args.doc}: no fault-table markers", file=sys.stderr)
        return 2
    pre, rest = text.split(BEGIN, 1)
    _, post = rest.split(END, 1)
    args.doc.write_text(pre + block + post, encoding="utf-8")
    print(block)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
