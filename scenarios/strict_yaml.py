"""YAML read as a test bench's input must be: whole, unambiguous and bounded.

PyYAML's ``safe_load`` is safe against code execution but not against the other ways a file
can be wrong. :func:`load_yaml` adds what a scenario file needs, each failure a
:class:`YamlInputError` that names the file, the line and the reason:

- the bytes must be UTF-8 (a BOM is allowed) with no NUL byte: a Latin-1, UTF-16 or binary
  file is named as such instead of failing somewhere inside the parser;
- at most :data:`MAX_BYTES`;
- a key may appear once in a mapping (PyYAML silently keeps the last one);
- keys are strings (a number or a list as a key would fail later, in a ``sorted``);
- nesting at most :data:`MAX_DEPTH` deep (the composer recurses: 3000 levels overflow the
  C stack's Python frames);
- at most :data:`MAX_NODES` nodes once anchors are expanded (an "alias bomb" is tiny on disk
  and exponential when anything walks it, printing an error message included);
- integers at most :data:`MAX_INT_DIGITS` digits (Python refuses to parse more than 4300
  and raises ``ValueError`` from inside the constructor; no physical field needs 19).

Excerpts of the input quoted in messages are cut to :data:`EXCERPT_CHARS` characters.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

MAX_BYTES = 1 << 20
"""Largest YAML input accepted, bytes (the bundled scenarios are under 8 kB)."""

MAX_DEPTH = 32
"""Deepest nesting of mappings and sequences accepted (the scenario schema needs 5)."""

MAX_NODES = 100_000
"""Most nodes accepted, counting every use of an anchor in full."""

MAX_INT_DIGITS = 18
"""Longest integer literal accepted, digits (int64 holds 18 in full)."""

EXCERPT_CHARS = 60
"""Longest excerpt of the input quoted in an error message, characters."""


class YamlInputError(ValueError):
    """A YAML input that is not a well-formed, bounded document: names the file and the line."""


def excerpt(value: Any, limit: int = EXCERPT_CHARS) -> str:
    """``repr(value)`` cut to ``limit`` characters, safe for any value (surrogates included).

    Containers are summarised by type and length first, so that a huge or self-referencing
    value never has to be rendered in full.
    """
    if isinstance(value, dict | list | tuple | set):
        return f"<{type(value).__name__} of {len(value)} items>"
    if isinstance(value, int) and not isinstance(value, bool):
        text = str(value) if value.bit_length() < 200 else f"<integer of {value.bit_length()} bits>"
    else:
        try:
            text = repr(value)
        except Exception:  # a broken __repr__ of some plugin object
            text = f"<{type(value).__name__}>"
    text = text.encode("ascii", "backslashreplace").decode("ascii")
    return text if len(text) <= limit else text[: limit - 3] + "..."


def decode(raw: bytes, source: str) -> str:
    """The bytes of a text input as UTF-8, or a :class:`YamlInputError` saying what they are."""
    if len(raw) > MAX_BYTES:
        raise YamlInputError(f"{source}: {len(raw)} bytes, more than the {MAX_BYTES} accepted")
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise YamlInputError(f"{source}: UTF-16 text; save it as UTF-8")
    nul = raw.find(b"\x00")
    if nul >= 0:
        raise YamlInputError(f"{source}: a NUL byte at offset {nul}: a binary file, not YAML text")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise YamlInputError(
            f"{source}: line {line}: byte 0x{raw[exc.start]:02x} is not UTF-8 "
            "(Latin-1 or another legacy encoding?); save the file as UTF-8"
        ) from None


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader with the checks of this module (a fresh instance per document)."""

    def __init__(self, stream: str, source: str) -> None:
        super().__init__(stream)
        self._source = source

    def _fail(self, node: yaml.Node, reason: str) -> YamlInputError:
        return YamlInputError(f"{self._source}: line {node.start_mark.line + 1}: {reason}")

    def _check_keys(self, node: yaml.MappingNode) -> None:
        """String keys, each once per mapping, in ``node`` and in every mapping it merges.

        Merged mappings (``<<: {...}`` or ``<<: [{...}, ...]``) are checked on their own.
        """
        seen: dict[Any, int] = {}
        for key_node, value_node in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                merged = (
                    value_node.value if isinstance(value_node, yaml.SequenceNode) else [value_node]
                )
                for m in merged:
                    if isinstance(m, yaml.MappingNode):
                        self._check_keys(m)
                continue
            if not isinstance(key_node, yaml.ScalarNode) or key_node.tag != (
                "tag:yaml.org,2002:str"
            ):
                shown = key_node.value if isinstance(key_node, yaml.ScalarNode) else "..."
                raise self._fail(
                    key_node,
                    f"key {excerpt(shown)}: keys must be strings, the names of fields "
                    "(quote a key such as 'on', 'yes' or '1')",
                )
            key = key_node.value
            if key in seen:
                raise self._fail(
                    key_node,
                    f"key {excerpt(key)} appears twice in one mapping "
                    f"(first on line {seen[key]}); YAML keeps only the last, so say it once",
                )
            seen[key] = key_node.start_mark.line + 1

    def construct_mapping(self, node: yaml.Node, deep: bool = False) -> dict:
        if isinstance(node, yaml.MappingNode):
            # keys brought in by a "<<" merge may be overridden, as YAML defines; the merged
            # mappings are checked on their own. SafeConstructor flattens the merges afterwards.
            self._check_keys(node)
        return super().construct_mapping(node, deep=deep)

    def construct_object(self, node: yaml.Node, deep: bool = False) -> Any:
        """Any scalar a constructor cannot read (``!!int abc``, ``2001-13-45``) named by line."""
        try:
            return super().construct_object(node, deep=deep)
        except (YamlInputError, yaml.YAMLError, RecursionError):
            raise
        except (ValueError, TypeError, KeyError, AttributeError, OverflowError) as exc:
            value = excerpt(getattr(node, "value", "..."))
            kind = node.tag.rsplit(":", 1)[-1]
            raise self._fail(
                node, f"{value} cannot be read as {kind} ({type(exc).__name__})"
            ) from None

    def construct_yaml_int(self, node: yaml.Node) -> int:
        digits = sum(c.isalnum() for c in str(node.value))
        if digits > MAX_INT_DIGITS:
            raise self._fail(
                node,
                f"an integer of {digits} digits (at most {MAX_INT_DIGITS} accepted): "
                f"{excerpt(node.value)}",
            )
        return super().construct_yaml_int(node)


_StrictLoader.add_constructor("tag:yaml.org,2002:int", _StrictLoader.construct_yaml_int)


def _check_shape(root: yaml.Node, source: str) -> None:
    """Depth and expanded size of a composed node graph (each anchor counted at every use)."""
    sizes: dict[int, int] = {}

    def walk(node: yaml.Node, depth: int) -> int:
        if depth > MAX_DEPTH:
            raise YamlInputError(
                f"{source}: line {node.start_mark.line + 1}: nested more than {MAX_DEPTH} deep"
            )
        key = id(node)
        if key in sizes:
            return sizes[key]
        sizes[key] = MAX_NODES + 1  # a node that contains itself: count it as too many
        if isinstance(node, yaml.MappingNode):
            n = 1 + sum(walk(k, depth + 1) + walk(v, depth + 1) for k, v in node.value)
        elif isinstance(node, yaml.SequenceNode):
            n = 1 + sum(walk(v, depth + 1) for v in node.value)
        else:
            n = 1
        if n > MAX_NODES:
            raise YamlInputError(
                f"{source}: line {node.start_mark.line + 1}: more than {MAX_NODES} values once "
                "its anchors are expanded (an alias bomb?)"
            )
        sizes[key] = n
        return n

    walk(root, 0)


def load_yaml_text(text: str, source: str) -> Any:
    """Parse one YAML document from ``text`` with this module's checks.

    Raises:
        YamlInputError: naming ``source``, the line and the reason.
    """
    loader = None
    try:
        loader = _StrictLoader(text, source)  # its reader refuses control characters at once
        # The depth is checked on the event stream, before the composer (which recurses).
        depth = 0
        docs = 0
        for event in yaml.parse(text, Loader=yaml.SafeLoader):
            if isinstance(event, yaml.CollectionStartEvent):
                depth += 1
                if depth > MAX_DEPTH:
                    raise YamlInputError(
                        f"{source}: line {event.start_mark.line + 1}: nested more than "
                        f"{MAX_DEPTH} deep"
                    )
            elif isinstance(event, yaml.CollectionEndEvent):
                depth -= 1
            elif isinstance(event, yaml.DocumentStartEvent):
                docs += 1
                if docs > 1:
                    raise YamlInputError(
                        f"{source}: line {event.start_mark.line + 1}: a second YAML document "
                        "(---); the file must hold one"
                    )
        node = loader.get_single_node()
        if node is None:
            return None
        _check_shape(node, source)
        return loader.construct_document(node)
    except yaml.YAMLError as exc:
        raise YamlInputError(f"{source}: not valid YAML: {_short_yaml_error(exc)}") from None
    except RecursionError:
        raise YamlInputError(f"{source}: nested too deep to read") from None
    finally:
        if loader is not None:
            loader.dispose()


def _short_yaml_error(exc: yaml.YAMLError) -> str:
    """PyYAML's message without its multi-line source excerpts, with the line number."""
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
    text = f"{where}{problem}".encode("ascii", "backslashreplace").decode("ascii")
    return text if len(text) <= 200 else text[:197] + "..."


def load_yaml(path: str | Path) -> Any:
    """Read and parse a YAML file with this module's checks.

    Raises:
        YamlInputError: the file is missing, unreadable, not UTF-8, too large or ill-formed.
    """
    p = Path(path)
    try:
        size = p.stat().st_size
        if size > MAX_BYTES:
            raise YamlInputError(f"{p}: {size} bytes, more than the {MAX_BYTES} accepted")
        raw = p.read_bytes()
    except FileNotFoundError:
        raise YamlInputError(f"{p}: file not found") from None
    except IsADirectoryError:
        raise YamlInputError(f"{p}: a folder, not a file") from None
    except OSError as exc:
        raise YamlInputError(f"{p}: cannot read: {exc.strerror or exc}") from None
    return load_yaml_text(decode(raw, str(p)), str(p))
