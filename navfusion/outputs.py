"""Files a run writes (telemetry log, wire capture, plot): checked before anything connects,
so nothing is overwritten without a word (docs/missions.md, "Files a run writes").

Refused always: an empty name, a NUL byte or an over-long name, a symbolic link, a FIFO, a
device, a socket or a directory (a FIFO would hang the run, ``/dev/full`` would fail it half
way), the mission file itself, and two outputs naming the same file. Refused without
``force``: any existing file; the message says whether it is ours (a log starts with a
``header`` line, a capture with ``P2W``, a plot with the PNG signature) or not. A plot that is
already a PNG is redrawn without ``force``: a picture holds no data a rerun cannot give back.

:func:`default_log_path` is where ``run`` logs when no log is given (``./runs/``).
:func:`check_out_dir` is the same check for a folder a command writes into (``--out``).
"""

from __future__ import annotations

import os
import stat
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from p2dx.yamlsource import name_problem, shown_name

RUNS_DIR = "runs"
"""Folder (relative to the current directory) of the logs ``run`` writes by default."""

_SIGNATURES = {
    "log": (b'{"type":"header"', b'{"type": "header"'),
    "capture": (b"P2W ",),
    "plot": (b"\x89PNG\r\n\x1a\n",),
}
_WHAT = {"log": "a navfusion log", "capture": "a wire capture", "plot": "a PNG picture"}


class OutputRefused(ValueError):
    """An output path is refused; ``str()`` names the option (or file key) and the path and
    says why in a sentence."""


@dataclass(frozen=True, slots=True)
class Output:
    """One file a run will write.

    Attributes:
        what: ``log``, ``capture`` or ``plot``.
        path: the path as given (relative to the current directory).
        source: how the user named it: ``--log``, ``log (in the mission file)``...
    """

    what: str
    path: str
    source: str


def is_ours(path: str | Path, what: str) -> bool:
    """Whether the regular file ``path`` starts as a ``what`` (``log``, ``capture``, ``plot``)
    of ours does (its first bytes; the file is not otherwise read)."""
    try:
        with open(path, "rb") as f:
            head = f.read(32)
    except OSError:
        return False
    return any(head.startswith(sig) for sig in _SIGNATURES[what])


def _kind(mode: int) -> str | None:
    """What a non-regular file is, in words (None for a regular file)."""
    if stat.S_ISREG(mode):
        return None
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def check_output(
    out: Output, *, force: bool = False, protect: Sequence[tuple[Path, str]] = ()
) -> Path:
    """The absolute path ``out`` will be written to, or :class:`OutputRefused` saying why not.

    ``protect``: (file, what it is) pairs never overwritten, even with ``force``: the
    command's inputs (``the mission file``, ``the log to draw``).
    """
    name = out.path
    label = f"{out.source} {shown_name(name)}" if name else out.source
    if not name or not name.strip():
        raise OutputRefused(f"{out.source}: give a file name (the name is empty)"
                            + ("; --no-log records nothing" if out.what == "log" else ""))
    bad = name_problem(name)
    if bad:
        raise OutputRefused(f"{label}: {bad}")
    p = Path(name).expanduser()
    try:
        st = os.lstat(p)
    except FileNotFoundError:
        return Path(os.path.abspath(p))
    except OSError as exc:
        raise OutputRefused(f"{label}: cannot use this path: {exc.strerror or exc}") from None
    if stat.S_ISLNK(st.st_mode):
        raise OutputRefused(f"{label}: is a symbolic link; refusing to write through it "
                            f"(give the path it points to)")
    kind = _kind(st.st_mode)
    if kind:
        raise OutputRefused(f"{label}: is {kind}, not a file; give a file name")
    real = Path(os.path.realpath(p))
    for q, what_q in protect:
        if os.path.exists(q) and os.path.samefile(real, q):
            raise OutputRefused(f"{label}: is {what_q} itself; give another name")
    ours = is_ours(real, out.what)
    if force or (ours and out.what == "plot"):
        return real
    if ours:
        raise OutputRefused(f"{label}: {_WHAT[out.what]} from an earlier run is there; give "
                            f"--force to overwrite it, or another name")
    raise OutputRefused(f"{label}: the file exists and is not {_WHAT[out.what]}; refusing to "
                        f"overwrite it (--force overwrites it anyway)")


def check_outputs(
    outputs: Sequence[Output], *, force: bool = False, protect: Sequence[tuple[Path, str]] = ()
) -> list[Path]:
    """:func:`check_output` for each, then refuse two outputs that name one file (``--log X
    --capture X`` would interleave both in it). Returns the absolute paths, in order."""
    paths = [check_output(o, force=force, protect=protect) for o in outputs]
    for i, (a, pa) in enumerate(zip(outputs, paths, strict=True)):
        for b, pb in zip(outputs[i + 1:], paths[i + 1:], strict=True):
            if os.path.realpath(pa) == os.path.realpath(pb):
                raise OutputRefused(f"{a.source} and {b.source} name the same file "
                                    f"{shown_name(a.path)}; give each its own")
    return paths


def check_out_dir(name: str, source: str = "--out") -> Path:
    """The folder ``name`` a command writes into, made if missing (with its parents), or
    :class:`OutputRefused` saying why not: an empty or bad name, something there that is not
    a folder (a file, a FIFO, a device, a link to one), a folder that cannot be made or is not
    writable. An existing folder is accepted as it is (``sweep --out`` resumes in it)."""
    label = f"{source} {shown_name(name)}" if name else source
    if not name or not name.strip():
        raise OutputRefused(f"{source}: give a folder name (the name is empty)")
    bad = name_problem(name)
    if bad:
        raise OutputRefused(f"{label}: {bad}")
    p = Path(name).expanduser()
    if p.exists() and not p.is_dir():
        kind = _kind(os.stat(p).st_mode)
        raise OutputRefused(f"{label}: is {kind or 'a file'}, not a folder; give a folder name")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputRefused(f"{label}: cannot make the folder: {exc.strerror or exc}") from None
    if not os.access(p, os.W_OK | os.X_OK):
        raise OutputRefused(f"{label}: the folder is not writable")
    return Path(os.path.abspath(p))


def default_log_path(mission_name: str, now: float | None = None, folder: str = RUNS_DIR) -> str:
    """``runs/<mission>-YYYYmmdd-HHMMSS.jsonl`` (local time), with ``-2``, ``-3``... if a run
    in the same second already took the name; never an existing file."""
    stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(now))
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in mission_name)[:60] or "run"
    base = Path(folder) / f"{safe}-{stamp}"
    p, n = base.with_suffix(".jsonl"), 1
    while os.path.lexists(p):
        n += 1
        p = Path(f"{base}-{n}.jsonl")
    return str(p)
