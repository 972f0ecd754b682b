"""ROS 2 message definitions in the ``ros2msg`` schema encoding, exactly as rosbag2 writes them.

The complete definition of a type is its own ``.msg`` text, then, for every type it depends on
(depth first, each once, dependencies of one file in sorted order), a line of 80 ``=``, a line
``MSG: pkg/Type`` and that type's ``.msg`` text. The texts are read verbatim from the installed
``share/<pkg>/msg/<Type>.msg`` files, found through the ament index (``AMENT_PREFIX_PATH``) or,
when that is not set, the running interpreter's prefix (the project venv installs them there).

This module needs no ROS beyond the installed ``.msg`` files.
"""

from __future__ import annotations

import os
import re
import sys
from functools import cache
from pathlib import Path

DELIMITER = "=" * 80

# The first token of a line that is not a comment: a field or constant type, with an optional
# array suffix ("foo_msgs/Bar[] bar", "float64[9] covariance", "uint8 OK=0").
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_PRIMITIVES = frozenset(
    {
        "bool",
        "byte",
        "char",
        "float32",
        "float64",
        "int8",
        "uint8",
        "int16",
        "uint16",
        "int32",
        "uint32",
        "int64",
        "uint64",
        "string",
        "wstring",
    }
)
_NAME = r"[a-zA-Z][a-zA-Z0-9_]*"
_TYPE_NAME = re.compile(rf"^({_NAME})/(?:({_NAME})/)?({_NAME})$")


# Message files of packages a Python environment may lack, verbatim from their Jazzy sources,
# so that a recording carries the standard schema wherever it is made: tf2_msgs is not among
# the ROS 2 packages on PyPI, yet a recording holds /tf and /tf_static (ros2/geometry2,
# tf2_msgs/msg/TFMessage.msg). An installed file is preferred.
BUNDLED_MSG_TEXTS = {"tf2_msgs/msg/TFMessage": "geometry_msgs/TransformStamped[] transforms\n"}


class DefinitionNotFound(LookupError):
    """No ``.msg`` file for a type in any searched share directory."""


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """``pkg/msg/Type`` or ``pkg/Type`` -> (pkg, "msg", Type). Raises ValueError otherwise."""
    match = _TYPE_NAME.match(type_name)
    if match is None:
        raise ValueError(f"not a ROS type name: {type_name!r}")
    package, namespace, name = match.groups()
    return package, namespace or "msg", name


def share_directories(package: str) -> list[Path]:
    """Candidate ``share/<package>`` directories: the ament index's, then every prefix of
    ``AMENT_PREFIX_PATH``, then the interpreter's prefix (where the venv installs them)."""
    found: list[Path] = []
    try:
        from ament_index_python.packages import get_package_share_directory

        found.append(Path(get_package_share_directory(package)))
    except (ImportError, LookupError, OSError, ValueError):
        pass  # no index (AMENT_PREFIX_PATH unset) or the package is not registered in it
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    for prefix in prefixes:
        candidate = Path(prefix) / "share" / package
        if candidate not in found:
            found.append(candidate)
    return found


@cache
def msg_file_text(type_name: str) -> str:
    """The verbatim text of the ``.msg`` file defining ``type_name``."""
    package, namespace, name = split_type_name(type_name)
    for share in share_directories(package):
        path = share / namespace / f"{name}.msg"
        if path.is_file():
            return path.read_text(encoding="utf-8")
    bundled = BUNDLED_MSG_TEXTS.get(f"{package}/{namespace}/{name}")
    if bundled is not None:
        return bundled
    raise DefinitionNotFound(
        f"no {namespace}/{name}.msg for {type_name} under "
        f"{', '.join(str(s) for s in share_directories(package))}"
    )


def dependencies(text: str, package: str) -> list[str]:
    """The non-primitive field types of a ``.msg`` text as ``pkg/Type``, sorted, unique."""
    found: set[str] = set()
    for match in _FIELD_TYPE.finditer(text):
        type_name = match.group(1)
        if type_name in _PRIMITIVES:
            continue
        found.add(type_name if "/" in type_name else f"{package}/{type_name}")
    return sorted(found)


@cache
def full_definition(type_name: str) -> str:
    """The complete ``ros2msg`` definition of ``type_name`` (``pkg/msg/Type``), as rosbag2 does."""
    seen: set[str] = set()

    def append(name: str, depth: int) -> str:
        if depth <= 0:
            raise ValueError(f"message definition of {type_name} nests too deeply")
        package, _, _ = split_type_name(name)
        text = msg_file_text(name)
        result = text
        for dep in dependencies(text, package):
            if dep not in seen:
                seen.add(dep)
                result += f"\n{DELIMITER}\nMSG: {dep}\n" + append(dep, depth - 1)
        return result

    return append(type_name, 50)


def parse_full_definition(text: str) -> tuple[str, dict[str, str]]:
    """Split a complete definition into its top-level text and ``{pkg/Type: text}``."""
    parts = re.split(rf"\n?{DELIMITER}\nMSG: ([^\n]+)\n", text)
    top, rest = parts[0], parts[1:]
    return top, {rest[i]: rest[i + 1] for i in range(0, len(rest), 2)}


@cache
def type_hash(type_name: str) -> str:
    """The type's ``RIHS01_...`` description hash from the installed ``.json``, or "" if none."""
    import json

    package, namespace, name = split_type_name(type_name)
    full = f"{package}/{namespace}/{name}"
    for share in share_directories(package):
        path = share / namespace / f"{name}.json"
        if path.is_file():
            try:
                hashes = json.loads(path.read_text(encoding="utf-8")).get("type_hashes", [])
            except ValueError:
                return ""
            for entry in hashes:
                if entry.get("type_name") == full:
                    return str(entry.get("hash_string", ""))
    return ""
