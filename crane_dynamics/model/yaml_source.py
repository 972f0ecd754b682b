"""The one way the package reads YAML: crane files, scenarios, node parameters, file metadata.

Every YAML text the package reads goes through :func:`parse_yaml` (text) or :func:`read_yaml`
(a file), so every reader refuses the same hostile or mistaken inputs with one line:

- a file larger than :data:`MAX_BYTES` (read no further), or bytes that are not UTF-8 (the
  line and byte named);
- aliases (``*name``; anchors alone are harmless), which make "billion laughs" bombs, and
  nesting deeper than :data:`MAX_DEPTH`, checked while composing, before anything is built;
- a key given twice in one mapping (YAML says keys are unique; PyYAML keeps the last silently);
- an integer beyond 64 bits (a 400-digit number has no physical meaning and overflows floats).

Numbers are read as users write them: floats follow YAML 1.2's core schema (:data:`FLOAT_1_2`),
so ``5.9e7``, ``1e10``, ``-2e-3``, ``.5`` and ``.inf`` are floats. YAML 1.1, PyYAML's, wants a dot
and a signed exponent (``5.9e+7``) and reads ``5.9e7`` as a string; a field that needs a number
would then refuse the value the README writes. A string such as ``"5.9e7 N"`` stays a string.

Parsing is PyYAML's ``SafeLoader`` with that float rule; this module only adds the checks.
Errors are :class:`YamlSourceError` (a ``ValueError``) with ``line`` (1-based, or None) and
``reason``.
"""

from __future__ import annotations

import os
import re
import stat
from pathlib import Path
from typing import Any

import yaml
from yaml.composer import ComposerError
from yaml.constructor import ConstructorError
from yaml.nodes import MappingNode, Node

MAX_BYTES = 256 * 1024  # the example crane is 5 kB; a scenario a few hundred bytes
MAX_DEPTH = 32  # the deepest real document nests 5 levels
MAX_INT = 2**63  # int64: beyond it, no field of the package has a meaning
FLOAT_TAG = "tag:yaml.org,2002:float"
# YAML 1.2 core schema floats (spec 10.3.2), as PyYAML's constructor then reads them: digits with
# an optional fraction and an optional exponent of optional sign, or a leading-dot fraction;
# infinities and NaN in the spellings the spec lists. Whole numbers stay integers.
FLOAT_1_2 = re.compile(
    r"""^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""",
    re.X,
)


class YamlSourceError(ValueError):
    """A YAML text was refused: ``reason`` says why, ``line`` where (1-based), if known."""

    def __init__(self, reason: str, line: int | None = None):
        self.reason = reason
        self.line = line
        super().__init__(f"line {line}: {reason}" if line is not None else reason)


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader without aliases, with a depth limit, unique keys and bounded integers."""

    def __init__(self, stream: str):
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent: Node | None, index: Any) -> Node | None:
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()  # type: ignore[no-untyped-call]
            raise ComposerError(None, None, "aliases (*name) are not allowed", event.start_mark)
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise ComposerError(
                    None,
                    None,
                    f"nests deeper than {MAX_DEPTH} levels",
                    self.peek_event().start_mark,  # type: ignore[no-untyped-call]
                )
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node: MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                duplicate = key in seen
            except TypeError:
                raise ConstructorError(
                    None, None, "a mapping key must be a plain value", key_node.start_mark
                ) from None
            if duplicate:
                raise ConstructorError(None, None, f"duplicate key {key!r}", key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)

    def construct_yaml_int(self, node: Node) -> int:
        value = super().construct_yaml_int(node)  # type: ignore[arg-type]
        if abs(value) >= MAX_INT:
            raise ConstructorError(
                None,
                None,
                f"integer {str(node.value)[:20]}... is too large"
                if len(str(node.value)) > 20
                else f"integer {node.value} is too large",
                node.start_mark,
            )
        return int(value)


_StrictLoader.add_constructor("tag:yaml.org,2002:int", _StrictLoader.construct_yaml_int)
# The float rule: YAML 1.1's resolver out, YAML 1.2's in (the class's own copy of the table;
# SafeLoader's stays as it is). An integer (``10``) matches the int resolver, tried first.
_StrictLoader.yaml_implicit_resolvers = {
    first: [(tag, regexp) for tag, regexp in resolvers if tag != FLOAT_TAG]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_StrictLoader.add_implicit_resolver(FLOAT_TAG, FLOAT_1_2, list("-+0123456789."))


def parse_yaml(text: str, what: str = "YAML") -> Any:
    """Parse ``text`` with the checks of the module docstring; raises YamlSourceError."""
    if not isinstance(text, str):
        raise YamlSourceError(f"{what} must be text, not {type(text).__name__}")
    if len(text.encode("utf-8", "surrogatepass")) > MAX_BYTES:
        raise YamlSourceError(f"is larger than {MAX_BYTES // 1024} KiB")
    loader: _StrictLoader | None = None
    try:
        loader = _StrictLoader(text)  # PyYAML's reader refuses control characters here
        return loader.get_single_data()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        reason = exc.problem or exc.context or "syntax"
        raise YamlSourceError(
            f"is not valid YAML ({reason})", None if mark is None else mark.line + 1
        ) from None
    except yaml.reader.ReaderError as exc:
        line = text.count("\n", 0, exc.position) + 1
        raise YamlSourceError(
            f"is not valid YAML (character {exc.character!r} at offset "
            f"{exc.position} is not allowed)",
            line,
        ) from None
    except yaml.YAMLError as exc:
        raise YamlSourceError(f"is not valid YAML ({' '.join(str(exc).split())})") from None
    except RecursionError:
        raise YamlSourceError(f"nests deeper than {MAX_DEPTH} levels") from None
    finally:
        if loader is not None:
            loader.dispose()


def decode_utf8(data: bytes) -> str:
    """``data`` as text; a byte that is not UTF-8 is named with its line. Raises
    YamlSourceError."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise YamlSourceError(
            f"is not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start})", line
        ) from None


def refuse_special_file(path: str | Path) -> None:
    """YamlSourceError if ``path`` exists but is no regular file (a FIFO, a device, a socket):
    reading one blocks or never ends, so it is refused before it is opened. A missing file is
    left to ``open`` (OSError)."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return
    if not stat.S_ISREG(mode) and not stat.S_ISDIR(mode):
        kind = "a FIFO" if stat.S_ISFIFO(mode) else "a device or socket"
        raise YamlSourceError(f"is {kind}, not a regular file")


def read_text(path: str | Path) -> str:
    """The UTF-8 text of a file of at most MAX_BYTES. Raises OSError, YamlSourceError."""
    refuse_special_file(path)
    with open(path, "rb") as handle:
        data = handle.read(MAX_BYTES + 1)
    if len(data) > MAX_BYTES:
        raise YamlSourceError(f"is larger than {MAX_BYTES // 1024} KiB")
    return decode_utf8(data)


def read_yaml(path: str | Path) -> tuple[Any, str]:
    """Read and parse a YAML file: (the parsed value, the text). Raises OSError (cannot be
    read) or YamlSourceError."""
    text = read_text(path)
    return parse_yaml(text), text
