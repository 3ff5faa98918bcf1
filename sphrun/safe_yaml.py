"""YAML parsed safely and strictly: the one parser of scene, sweep and ``--set`` text.

On top of PyYAML's safe loader (no ``!!python`` tags), :func:`parse` refuses

- text longer than :data:`MAX_BYTES`;
- nesting deeper than :data:`MAX_DEPTH` (checked while composing, before
  Python's recursion limit is near);
- more than :data:`MAX_ALIASES` aliases, or a document that expands to more
  than :data:`MAX_NODES` nodes once its aliases are followed (a billion-laughs
  file is refused before anything is built from it);
- a mapping that repeats a key (PyYAML would silently keep the later value);
- integers of more than :data:`MAX_INT_DIGITS` digits.

Every refusal is a :class:`YamlRefused` with the dotted key path (where one
applies) and a one-line message that gives the line.

Numbers in exponent form without a decimal point (``1e-3``, ``2E5``) are
floats, as in YAML 1.2 (PyYAML's YAML 1.1 rules would read them as strings).
"""

from __future__ import annotations

import re
from typing import Any, Optional

import yaml
from yaml.events import AliasEvent
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

MAX_BYTES = 2 * 2**20   # about 60,000 explicit 2D positions; PyYAML reads ~1 MiB in 20 s
MAX_DEPTH = 64
MAX_ALIASES = 1000
MAX_NODES = 1_000_000
MAX_INT_DIGITS = 30


class YamlRefused(ValueError):
    """A YAML text that is not valid or not accepted: ``path`` (the dotted key, or
    None) and a one-line ``message``."""

    def __init__(self, message: str, path: Optional[str] = None):
        super().__init__(message)
        self.message = message
        self.path = path


class StrictLoader(yaml.SafeLoader):
    """SafeLoader with bounds on depth, aliases and integer size, and YAML 1.2 exponent floats."""

    def __init__(self, stream: str):
        super().__init__(stream)
        self._depth = 0
        self._aliases = 0

    def compose_node(self, parent, index):
        if self.check_event(AliasEvent):
            self._aliases += 1
            if self._aliases > MAX_ALIASES:
                raise YamlRefused(f"more than {MAX_ALIASES} aliases (line {self.peek_event().start_mark.line + 1})")
            return super().compose_node(parent, index)
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise YamlRefused(f"nested more than {MAX_DEPTH} levels deep "
                                  f"(line {self.peek_event().start_mark.line + 1})")
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_yaml_int(self, node):
        digits = sum(ch.isdigit() or ch in "abcdefABCDEF" for ch in str(node.value))
        if digits > MAX_INT_DIGITS:
            raise YamlRefused(f"an integer of {digits} digits (at most {MAX_INT_DIGITS}; line {_line(node)})")
        return super().construct_yaml_int(node)


class StrictDumper(yaml.SafeDumper):
    """SafeDumper that quotes the strings :class:`StrictLoader` would read as numbers (``'1e-3'``)."""


_EXPONENT_FLOAT = re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$")
StrictLoader.add_constructor("tag:yaml.org,2002:int", StrictLoader.construct_yaml_int)
for _cls in (StrictLoader, StrictDumper):
    _cls.add_implicit_resolver("tag:yaml.org,2002:float", _EXPONENT_FLOAT, list("-+.0123456789"))


def dump(data: Any) -> str:
    """YAML text of ``data`` (keys in their order) that :func:`parse` reads back as it was."""
    return yaml.dump(data, Dumper=StrictDumper, sort_keys=False)


def _line(node: Node) -> int:
    return node.start_mark.line + 1


def _check_nodes(root: Node) -> None:
    """Duplicate keys (with their path), and the size and depth of the node graph
    with its aliases followed (an alias is the same node object again: memoised)."""
    size: dict[int, tuple[int, int]] = {}  # id -> (nodes, depth), both capped
    open_: set[int] = set()

    def expanded(node: Node) -> tuple[int, int]:
        key = id(node)
        if key in open_:
            raise YamlRefused(f"an alias refers to a node that holds it (a cycle, line {_line(node)})")
        if key not in size:
            open_.add(key)
            if isinstance(node, SequenceNode):
                children = [expanded(c) for c in node.value]
            elif isinstance(node, MappingNode):
                children = [expanded(c) for kv in node.value for c in kv]
            else:
                children = []
            n = 1 + sum(c[0] for c in children)
            depth = 1 + max((c[1] for c in children), default=0)
            if depth > MAX_DEPTH:
                raise YamlRefused(f"nested more than {MAX_DEPTH} levels deep once its aliases are followed "
                                  f"(line {_line(node)})")
            size[key] = (min(n, MAX_NODES + 1), depth)
            open_.discard(key)
        return size[key]

    if expanded(root)[0] > MAX_NODES:
        raise YamlRefused(f"expands to more than {MAX_NODES:,} nodes once its aliases are followed")

    seen: set[int] = set()

    def walk(node: Node, path: tuple) -> None:
        if id(node) in seen:  # an alias of a node already checked
            return
        seen.add(id(node))
        if isinstance(node, SequenceNode):
            for i, child in enumerate(node.value):
                walk(child, path + (str(i),))
        elif isinstance(node, MappingNode):
            first: dict[tuple, Node] = {}
            for k, v in node.value:
                if isinstance(k, ScalarNode):
                    if k.tag == "tag:yaml.org,2002:merge":
                        walk(v, path)
                        continue
                    ident = (k.tag, k.value)
                    name = str(k.value)
                    if ident in first:
                        raise YamlRefused(f"duplicate key (line {_line(k)}; first at line {_line(first[ident])})",
                                          path=".".join(path + (name,)))
                    first[ident] = k
                    walk(v, path + (name,))
                else:
                    walk(v, path + ("?",))

    walk(root, ())


def parse(text: str) -> Any:
    """The content of one YAML document (None for an empty one); raise :class:`YamlRefused`."""
    if len(text) > MAX_BYTES:
        raise YamlRefused(f"larger than {MAX_BYTES // 2**20} MiB")
    try:
        loader = StrictLoader(text)
        try:
            node = loader.get_single_node()
            if node is None:
                return None
            _check_nodes(node)
            return loader.construct_document(node)
        finally:
            loader.dispose()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        where = f"line {mark.line + 1}: " if mark is not None else ""
        raise YamlRefused(f"not valid YAML: {where}{exc.problem or 'syntax error'}") from None
    except yaml.reader.ReaderError as exc:  # bad characters
        raise YamlRefused(f"not valid YAML: unacceptable character #x{exc.character:04x} at position "
                          f"{exc.position}") from None
    except yaml.YAMLError as exc:
        raise YamlRefused(f"not valid YAML: {' '.join(str(exc).split())[:120]}") from None
    except (RecursionError, MemoryError):
        raise YamlRefused("not valid YAML: too deeply nested or too large") from None
    except ValueError as exc:  # a number PyYAML's constructor cannot convert
        if isinstance(exc, YamlRefused):
            raise
        raise YamlRefused(f"not valid YAML: {' '.join(str(exc).split())[:120]}") from None
