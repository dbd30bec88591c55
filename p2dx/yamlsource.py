"""Read a YAML file safely and remember where every value came from.

Used by world files (firmware_mock) and mission files (navfusion) so that every validation
error can say ``file:line: message``. Only :class:`yaml.SafeLoader` is used: nothing in a file
is ever executed. YAML 1.1 traps that PyYAML silently converts (``on``/``off``/``yes``/``no``
as booleans, ``1:30`` as the sexagesimal integer 90, ``0755`` as octal) are refused with a
message that says how to write the value.
"""

from __future__ import annotations

import re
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


def _check_scalar(node: yaml.ScalarNode, file: str) -> None:
    if node.style is not None and node.style != "":
        return  # quoted or block scalar: a string, whatever it looks like
    value = node.value
    line = node.start_mark.line + 1
    if node.tag == "tag:yaml.org,2002:bool" and value.lower() not in _PLAIN_BOOLS:
        raise YamlSourceError(
            file,
            line,
            f"{value!r} is read by YAML 1.1 as a boolean; write true/false, or quote it "
            f'("{value}") if you mean text',
        )
    if node.tag in ("tag:yaml.org,2002:int", "tag:yaml.org,2002:float"):
        if _SEXAGESIMAL.match(value):
            raise YamlSourceError(
                file,
                line,
                f"{value!r} is read by YAML 1.1 as a base-60 number; write durations in "
                f"seconds, or quote it if you mean text",
            )
        if node.tag == "tag:yaml.org,2002:int" and _OCTAL.match(value) and value.strip("+-") != "0":
            raise YamlSourceError(
                file, line, f"{value!r} is read by YAML 1.1 as an octal number; drop the leading 0"
            )


def _walk(node: yaml.Node, path: PathKey, doc: YamlDoc, loader: yaml.SafeLoader) -> Any:
    doc.lines[path] = node.start_mark.line + 1
    if isinstance(node, yaml.ScalarNode):
        _check_scalar(node, doc.file)
        return loader.construct_object(node, deep=True)
    if isinstance(node, yaml.SequenceNode):
        return [_walk(item, (*path, i), doc, loader) for i, item in enumerate(node.value)]
    if isinstance(node, yaml.MappingNode):
        out: dict[Any, Any] = {}
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                raise YamlSourceError(
                    doc.file, key_node.start_mark.line + 1, "keys must be plain text"
                )
            _check_scalar(key_node, doc.file)
            key = loader.construct_object(key_node, deep=True)
            if key in out:
                raise YamlSourceError(
                    doc.file, key_node.start_mark.line + 1, f"duplicate key {key!r}"
                )
            out[key] = _walk(value_node, (*path, key), doc, loader)
            doc.lines[(*path, key)] = key_node.start_mark.line + 1
        return out
    raise YamlSourceError(doc.file, node.start_mark.line + 1, "unsupported YAML node")


def load_yaml_text(text: str, file: str = "<string>") -> YamlDoc:
    """Parse ``text`` (named ``file`` in errors) into a :class:`YamlDoc`.

    Raises:
        YamlSourceError: syntax error, YAML 1.1 trap, duplicate key, anchors/tags that are not
            plain data.
    """
    doc = YamlDoc(data=None, file=file)
    loader = yaml.SafeLoader(text)
    try:
        root = loader.get_single_node()
        if root is None:
            doc.data = None
            return doc
        doc.data = _walk(root, (), doc, loader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else None
        raise YamlSourceError(file, line, f"YAML syntax: {exc.problem or exc.context}") from None
    except yaml.YAMLError as exc:
        raise YamlSourceError(file, None, f"YAML: {exc}") from None
    finally:
        loader.dispose()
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
