"""YAML files with line numbers, for messages of the form `file:line: field: what is wrong`.

Robot descriptions and pipeline files both read this way, so their errors look alike.
"""

from __future__ import annotations

import re
from pathlib import Path

import yaml


# Far beyond any robot or pipeline file; caps what the parser is asked to read.
MAX_BYTES = 4 * 1024 * 1024


class YamlFileError(Exception):
    """Unreadable file or invalid YAML; the message names the file (and the line when known)."""


def read_text(path: Path, what: str = "file") -> str:
    try:
        size = Path(path).stat().st_size
        if size > MAX_BYTES:
            raise YamlFileError(f"{path}: {size} bytes, more than the {MAX_BYTES} a cdprkit YAML file may have")
        return Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise YamlFileError(f"{path}: cannot read {what}: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise YamlFileError(f"{path}: not a UTF-8 text file") from None


class _NoAliasLoader(yaml.SafeLoader):
    """SafeLoader that refuses aliases (`*name`, and `<<: *name` merges).

    An alias reuses a node without copying it, so a few lines can describe millions of entries
    (a "billion laughs" file) that every later walk over the data would visit. cdprkit files have
    no need for them, and refusing them at the first one costs nothing.
    """

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.composer.ComposerError(
                None, None,
                f"YAML aliases (*{event.anchor}) are not allowed in cdprkit files; write the values out",
                event.start_mark,
            )
        return super().compose_node(parent, index)


def parse_with_lines(text: str, path) -> tuple[object, dict[str, int]]:
    """The loaded data and the 1-based line of every field path (see `line_index`)."""
    if len(text) > MAX_BYTES:
        raise YamlFileError(f"{path}: {len(text)} characters, more than the {MAX_BYTES} a cdprkit YAML file may have")
    try:
        loader = _NoAliasLoader(text)
        try:
            node = loader.get_single_node()
            data = loader.construct_document(node) if node is not None else None
        finally:
            loader.dispose()
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = f":{mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise YamlFileError(f"{path}{line}: invalid YAML: {problem}") from None
    return data, (line_index(node) if node is not None else {})


def line_index(node, path: str = "") -> dict[str, int]:
    """Map each field path (`cables[3].anchor`) to its 1-based line in the YAML text."""
    lines = {path: node.start_mark.line + 1}
    if isinstance(node, yaml.MappingNode):
        for key, value in node.value:
            child = f"{path}.{key.value}" if path else str(key.value)
            lines[child] = key.start_mark.line + 1
            lines.update({k: v for k, v in line_index(value, child).items() if k != child})
    elif isinstance(node, yaml.SequenceNode):
        for i, value in enumerate(node.value):
            lines.update(line_index(value, f"{path}[{i}]"))
    return lines


class Reporter:
    """Collects problems as `file:line: field: message`."""

    def __init__(self, path: Path, lines: dict[str, int]):
        self.path, self.lines, self.problems = path, lines, []

    def __call__(self, field_path: str, message: str) -> None:
        probe = field_path
        while probe and probe not in self.lines:  # fall back to the nearest enclosing field
            probe = re.sub(r"(\.[^.\[]*|\[\d+\])$", "", probe)
        line = self.lines.get(probe)
        where = f"{self.path}:{line}" if line else str(self.path)
        self.problems.append(f"{where}: {field_path}: {message}" if field_path else f"{where}: {message}")
