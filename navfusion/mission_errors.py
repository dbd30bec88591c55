"""Where a mission's problems are: :class:`MissionError` and the :class:`ProblemLog` that
locates each problem at ``file:line`` of its key (or at the command-line option that set it),
plus the two checks every section of the loader shares (:func:`mapping_of`, :func:`fill`)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from navfusion.fields import Field, closest, describe, problem_text
from p2dx.yamlsource import PathKey, YamlDoc


class MissionError(ValueError):
    """The mission is invalid. ``errors`` holds one ``where: message`` line per problem."""

    def __init__(self, errors: Sequence[str]) -> None:
        self.errors = list(errors)
        super().__init__("\n".join(self.errors))


class ProblemLog:
    """Collects problems, each at ``file:line`` of its path (or the option it came from)."""

    def __init__(self, doc: YamlDoc) -> None:
        self.doc = doc
        self.options: dict[PathKey, str] = {}
        self._found: list[tuple[int, str]] = []  # (sort key: -1 option, else line), text
        self._trapped: dict[PathKey, bool] = {}  # path of a trap -> it is in a key
        for p in doc.problems:  # traps and duplicate keys found while parsing (keep_going)
            self._found.append((p.line or 0, str(p)))
            if p.trap and p.path is not None:
                self._trapped[tuple(p.path)] = p.on_key

    def where(self, path: PathKey) -> tuple[int, str]:
        for n in range(len(path), 0, -1):
            opt = self.options.get(tuple(path[:n]))
            if opt is not None:
                return -1, opt
        line = self.doc.line_of(path)
        return (line, f"{self.doc.file}:{line}") if line is not None else (0, self.doc.file)

    def err(self, path: PathKey, message: str, *, named: bool = True) -> None:
        """A problem at ``path``; ``named`` prefixes the message with the dotted path. Nothing
        more is said about a value already reported as a YAML 1.1 trap (one line per mistake),
        except that its key is unknown, unless the trap is the key itself (``on:``)."""
        for n in range(len(path), 0, -1):
            on_key = self._trapped.get(tuple(path[:n]))
            if on_key is not None and (on_key or not message.startswith("unknown key")):
                return
        key, where = self.where(path)
        self._found.append((key, f"{where}: {problem_text(path, message) if named else message}"))

    @property
    def errors(self) -> list[str]:
        """Every problem, options first, then by line (stable)."""
        return [text for _, text in sorted(self._found, key=lambda f: f[0])]


def mapping_of(
    src: ProblemLog, path: PathKey, v: Any, what: str, known: Sequence[str] | None = None
) -> dict | None:
    """``v`` as a mapping ({} for null), its unknown keys reported; None if not a mapping."""
    if v is None:
        return {}
    if not isinstance(v, dict):
        src.err(path, f"{what} must be a mapping (key: value), got {describe(v)}", named=False)
        return None
    for k in v if known is not None else ():
        if k not in known:
            src.err((*path, k), f"unknown key {k!r} in {what}{closest(k, known)} "
                    f"(known: {', '.join(known)})", named=False)
    return v


def fill(
    src: ProblemLog, path: PathKey, m: Mapping, fields: Sequence[Field], check: bool = True
) -> dict[str, Any]:
    """Keyword arguments of a dataclass from the keys of ``m`` that ``fields`` name, converted
    to their attributes' units. With ``check``, a bad value is reported and left out (its
    default stays); without, it goes through as is, for :func:`validate_spec` to report."""
    kw: dict[str, Any] = {}
    for f in fields:
        if f.key in m:
            problem = f.check(m[f.key]) if check else None
            if problem:
                src.err((*path, f.key), problem)
            else:
                kw[f.attr] = f.to_attr(m[f.key])
    return kw
