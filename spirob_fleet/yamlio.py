"""Load a YAML file into a pydantic model, with errors that name the file, line and field, and bounds
that keep a hostile file from taking the process down (size, aliases, depth, duplicate keys)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ValidationError

from spirob_fleet.errors import ConfigError

M = TypeVar("M", bound=BaseModel)


def _node_line(node: yaml.Node | None, loc: tuple[Any, ...]) -> int | None:
    """1-based line of the YAML node at pydantic location `loc` (the deepest one found)."""
    line = None if node is None else node.start_mark.line + 1
    for key in loc:
        if isinstance(node, yaml.MappingNode):
            found = None
            for k_node, v_node in node.value:
                if k_node.value == str(key):
                    found = v_node
                    line = k_node.start_mark.line + 1
                    break
            if found is None and isinstance(key, str):
                continue  # a tagged-union member's tag (e.g. the step type), not a key of the file
            node = found
        elif isinstance(node, yaml.SequenceNode) and isinstance(key, int) and key < len(node.value):
            node = node.value[key]
            line = node.start_mark.line + 1
        else:
            # tagged-union members appear in loc as their tag; skip them
            continue
        if node is None:
            break
    return line


MAX_YAML_BYTES = 1024 * 1024
"""Largest YAML file read (device and mission files are a few kB)."""
MAX_ALIASES = 200
"""Most `*alias` references in one file: anchors are for sharing a block, not for building one."""
MAX_NODES = 200_000
"""Most nodes of a file with every alias expanded (an 'anchor bomb' of a few hundred bytes expands
to billions; this bound refuses it before it is built)."""
MAX_DEPTH = 64
"""Deepest nesting of mappings and lists."""


class _BoundedLoader(yaml.SafeLoader):
    """PyYAML's safe loader, counting aliases as it composes."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self.aliases = 0

    def compose_node(self, parent: yaml.Node | None, index: Any) -> yaml.Node | None:
        if self.check_event(yaml.AliasEvent):
            self.aliases += 1
            if self.aliases > MAX_ALIASES:
                mark = self.peek_event().start_mark
                raise _Refused(f"more than {MAX_ALIASES} aliases", mark.line + 1)
        return super().compose_node(parent, index)


class _Refused(Exception):
    """A YAML file refused by a bound (size of the expansion, depth, duplicate key)."""

    def __init__(self, message: str, line: int | None = None) -> None:
        super().__init__(message)
        self.message, self.line = message, line


def _check_tree(root: yaml.Node) -> None:
    """Refuse an expansion over MAX_NODES, nesting over MAX_DEPTH and duplicate mapping keys
    (PyYAML keeps the last of two `name:` keys without a word). Aliases make the tree a DAG: each
    node is measured once, so a bomb costs its size in the file, not its expansion."""
    sizes: dict[int, tuple[int, int]] = {}

    def measure(node: yaml.Node, depth: int) -> tuple[int, int]:
        known = sizes.get(id(node))
        if known is not None:
            return known
        if depth > MAX_DEPTH:
            raise _Refused(f"nested deeper than {MAX_DEPTH} levels", node.start_mark.line + 1)
        count, deepest = 1, 0
        if isinstance(node, yaml.MappingNode):
            seen: dict[str, int] = {}
            children = []
            for key, value in node.value:
                if isinstance(key, yaml.ScalarNode) and key.tag != "tag:yaml.org,2002:merge":
                    if key.value in seen:
                        raise _Refused(f"duplicate key {key.value!r} (first on line {seen[key.value]})",
                                       key.start_mark.line + 1)
                    seen[key.value] = key.start_mark.line + 1
                children += [key, value]
        elif isinstance(node, yaml.SequenceNode):
            children = list(node.value)
        else:
            children = []
        for child in children:
            n, d = measure(child, depth + 1)
            count += n
            deepest = max(deepest, d + 1)
            if count > MAX_NODES:
                raise _Refused(f"expands to more than {MAX_NODES} nodes (anchors and aliases)",
                               node.start_mark.line + 1)
        sizes[id(node)] = (count, deepest)
        return count, deepest

    measure(root, 0)


def read_yaml(path: str | Path, *, what: str = "file") -> tuple[Any, yaml.Node | None]:
    """(data, root node) of a YAML file, read within bounds: at most MAX_YAML_BYTES of UTF-8 text,
    safe tags only, aliases and their expansion bounded, nesting bounded, no duplicate keys.
    ConfigError naming the file (and line) otherwise."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > MAX_YAML_BYTES:
            raise ConfigError(f"{path}: a {what} is at most {MAX_YAML_BYTES // 1024} KiB, this one is "
                              f"{size / 1024:.0f} KiB", hint="is it the right file?")
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ConfigError(f"{what} not found: {path}") from None
    except IsADirectoryError:
        raise ConfigError(f"{path} is a folder, not a {what}") from None
    except OSError as exc:
        raise ConfigError(f"cannot read {what} {path}: {exc.strerror}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start})",
                          hint=f"a {what} is YAML text in UTF-8; save it as UTF-8") from None
    if "\x00" in text:
        raise ConfigError(f"{path}: contains NUL bytes, so it is not a text file",
                          hint="is it the right file?")
    loader = None
    try:
        loader = _BoundedLoader(text)  # its reader refuses control characters right away
        root = loader.get_single_node()
        if root is None:
            return None, None
        _check_tree(root)
        return loader.construct_document(root), root
    except _Refused as exc:
        where = f"{path}:{exc.line}" if exc.line else str(path)
        raise ConfigError(f"{where}: {exc.message}", hint=f"a {what} needs none of that") from None
    except RecursionError:
        raise ConfigError(f"{path}: nested too deeply to read", hint=f"a {what} needs none of that") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{path}:{mark.line + 1}" if mark else str(path)
        raise ConfigError(f"{where}: not valid YAML: {getattr(exc, 'problem', None) or exc}") from None
    finally:
        if loader is not None:
            loader.dispose()


def load_yaml_model(path: str | Path, model: type[M], *, what: str = "file") -> M:
    """Parse `path` as YAML (within the bounds of `read_yaml`) and validate it as `model`; raise
    ConfigError naming file:line and field."""
    path = Path(path)
    data, root = read_yaml(path, what=what)
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: a {what} must be a mapping of fields, got {type(data).__name__}")
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, path, root)) from None
    except RecursionError:
        raise ConfigError(f"{path}: nested too deeply to check",
                          hint=f"a {what} needs none of that") from None


def format_validation_error(exc: ValidationError, path: Path, root: yaml.Node | None) -> str:
    """One line per problem: `file:line: field.path: what was expected (got …)`."""
    lines = []
    for err in exc.errors():
        loc = tuple(err["loc"])
        field = ".".join(str(p) for p in loc) or "(top level)"
        line = _node_line(root, loc)
        where = f"{path}:{line}" if line else str(path)
        got = err.get("input")
        shown = "" if isinstance(got, dict | list) or got is None else f" (got {got!r})"
        lines.append(f"{where}: {field}: {err['msg']}{shown}")
    return "\n".join(lines)
