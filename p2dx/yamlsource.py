"""Read a YAML file safely and remember where every value came from.

Used by world files (firmware_mock) and mission files (navfusion) so that every validation
error can say ``file:line: message``. Only :class:`yaml.SafeLoader` is used: nothing in a file
is ever executed. YAML 1.1 traps that PyYAML silently converts (``on``/``off``/``yes``/``no``
as booleans, ``1:30`` as the sexagesimal integer 90, ``0755`` as octal) are refused with a
message that says how to write the value. Every trap and duplicate key of a file is reported at
once (:class:`YamlSourceErrors`); a syntax error stops the parse.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

PathKey = tuple[Any, ...]
"""Where a value sits in the document: a tuple of mapping keys and list indices."""

_PLAIN_BOOLS = {"true", "false"}
_SEXAGESIMAL = re.compile(r"^[-+]?[0-9][0-9_]*(:[0-5]?[0-9])+(\.[0-9_]*)?$")
_OCTAL = re.compile(r"^[-+]?0[0-7_]+$")


class YamlSourceError(ValueError):
    """A file could not be read or is not valid YAML; ``str()`` is ``file:line: message``."""

    def __init__(self, file: str, line: int | None, message: str) -> None:
        self.file = file
        self.line = line
        self.message = message
        where = f"{file}:{line}" if line is not None else file
        super().__init__(f"{where}: {message}")
        self.errors: list[YamlSourceError] = [self]
        """Every problem found (this one alone, or several for :class:`YamlSourceErrors`)."""


class YamlSourceErrors(YamlSourceError):
    """Several problems in one file, in document order: ``errors`` lists them; ``str()`` is
    one ``file:line: message`` per line; ``file``/``line``/``message`` are the first one's."""

    def __init__(self, errors: Sequence[YamlSourceError]) -> None:
        first = errors[0]
        super().__init__(first.file, first.line, first.message)
        self.errors = list(errors)
        self.args = ("\n".join(str(e) for e in self.errors),)


@dataclass
class YamlDoc:
    """A parsed document: plain Python ``data`` plus the line (1-based) of every value."""

    data: Any
    file: str
    lines: dict[PathKey, int] = field(default_factory=dict)

    def line_of(self, path: PathKey) -> int | None:
        """Line of the value at ``path``, or of its nearest located parent."""
        p = tuple(path)
        while p:
            if p in self.lines:
                return self.lines[p]
            p = p[:-1]
        return self.lines.get((), None)

    def error(self, path: PathKey, message: str) -> YamlSourceError:
        """An error located at ``path`` (raise it)."""
        return YamlSourceError(self.file, self.line_of(path), message)


def _check_scalar(node: yaml.ScalarNode) -> str | None:
    """What is wrong with a plain scalar that YAML 1.1 reads unexpectedly (None if nothing)."""
    if node.style is not None and node.style != "":
        return None  # quoted or block scalar: a string, whatever it looks like
    value = node.value
    if node.tag == "tag:yaml.org,2002:bool" and value.lower() not in _PLAIN_BOOLS:
        return (
            f"{value!r} is read by YAML 1.1 as a boolean; write true/false, or quote it "
            f'("{value}") if you mean text'
        )
    if node.tag in ("tag:yaml.org,2002:int", "tag:yaml.org,2002:float"):
        if _SEXAGESIMAL.match(value):
            return (
                f"{value!r} is read by YAML 1.1 as a base-60 number; write durations in "
                f"seconds, or quote it if you mean text"
            )
        if node.tag == "tag:yaml.org,2002:int" and _OCTAL.match(value) and value.strip("+-") != "0":
            return f"{value!r} is read by YAML 1.1 as an octal number; drop the leading 0"
    return None


class _Walker:
    """Builds the plain data and the line table, collecting every trap and duplicate key."""

    def __init__(self, doc: YamlDoc, loader: yaml.SafeLoader) -> None:
        self.doc, self.loader = doc, loader
        self.problems: list[YamlSourceError] = []

    def problem(self, node: yaml.Node, message: str) -> None:
        self.problems.append(YamlSourceError(self.doc.file, node.start_mark.line + 1, message))

    def scalar(self, node: yaml.ScalarNode) -> Any:
        trap = _check_scalar(node)
        if trap:
            self.problem(node, trap)
        return self.loader.construct_object(node, deep=True)

    def walk(self, node: yaml.Node, path: PathKey) -> Any:
        self.doc.lines[path] = node.start_mark.line + 1
        if isinstance(node, yaml.ScalarNode):
            return self.scalar(node)
        if isinstance(node, yaml.SequenceNode):
            return [self.walk(item, (*path, i)) for i, item in enumerate(node.value)]
        if not isinstance(node, yaml.MappingNode):
            raise YamlSourceError(self.doc.file, node.start_mark.line + 1, "unsupported YAML node")
        out: dict[Any, Any] = {}
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                self.problem(key_node, "keys must be plain text")
                continue
            key = self.scalar(key_node)
            if key in out:
                self.problem(key_node, f"duplicate key {key!r}")
                continue  # the first one stays
            out[key] = self.walk(value_node, (*path, key))
            self.doc.lines[(*path, key)] = key_node.start_mark.line + 1
        return out


def load_yaml_text(text: str, file: str = "<string>") -> YamlDoc:
    """Parse ``text`` (named ``file`` in errors) into a :class:`YamlDoc`.

    Raises:
        YamlSourceError: syntax error, YAML 1.1 trap, duplicate key, anchors/tags that are not
            plain data; :class:`YamlSourceErrors` (a subclass) when there are several.
    """
    doc = YamlDoc(data=None, file=file)
    loader = yaml.SafeLoader(text)
    try:
        root = loader.get_single_node()
        if root is None:
            doc.data = None
            return doc
        walker = _Walker(doc, loader)
        doc.data = walker.walk(root, ())
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else None
        raise YamlSourceError(file, line, f"YAML syntax: {exc.problem or exc.context}") from None
    except yaml.YAMLError as exc:
        raise YamlSourceError(file, None, f"YAML: {exc}") from None
    finally:
        loader.dispose()
    if len(walker.problems) == 1:
        raise walker.problems[0]
    if walker.problems:
        raise YamlSourceErrors(walker.problems)
    return doc


def load_yaml(path: str | Path) -> YamlDoc:
    """Read and parse the YAML file at ``path``.

    Raises:
        YamlSourceError: the file is missing or unreadable, or see :func:`load_yaml_text`.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise YamlSourceError(str(p), None, "file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise YamlSourceError(str(p), None, f"cannot read: {exc}") from None
    return load_yaml_text(text, str(p))
